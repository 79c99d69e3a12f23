"""Flight logs for the report: our CSV logs, MAVLink .tlog files (ours or any ground
station's) and PX4 .ulg files, recognised by their content, each returned in the shape of
read_csv_log: (meta, {column: numpy array}, phases), one row per position sample, ENU, SI,
radians, DESIGN.md's column names. Frames are converted by offboard.frames.

What each format gives (the reference minus the measurement is eq. (46)'s l_i):

- CSV: the rows as the companion wrote them (logfile.read_csv_log).
- .tlog: a row per LOCAL_POSITION_NED of the autopilot (component 1) with a time later than
  any before it (fly drops the others too); t = its time_boot_ms / 1000, as in our CSV.
  Attitude: the last ATTITUDE of the autopilot before it in the stream (what a companion
  reading the stream had at that sample; our CSV logs the same). Reference: the companion's
  POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET (source component other than 1), which carry
  the time_boot_ms of the sample they were computed from and are matched to it exactly;
  without them (a ground station's tlog), the autopilot's own, the last at or before the
  sample's time and not older than REFERENCE_STALE_S. Phases: the companion's STATUSTEXT
  "offboard: phase NAME"; without them, `track` while the PX4 heartbeat's custom main mode
  is OFFBOARD, else the main mode's name. A packet whose CRC fails is skipped and counted.
- .ulg (pyulog): a row per vehicle_local_position sample (NED, invalid xy/z are NaN);
  t = seconds since the log's start (the ULog header's timestamp). Attitude from
  vehicle_attitude, reference from trajectory_setpoint (position) and
  vehicle_attitude_setpoint (q_d), each the last sample at or before the row's timestamp
  and not older than REFERENCE_STALE_S (PX4 logs setpoints at 5 Hz and more, and stops
  publishing trajectory_setpoint where nothing controls position). Phase: `track` where
  vehicle_status.nav_state is OFFBOARD, else the nav state's name. thrust_n is NaN.
  A ULog of a `fly` flight: PX4 logs the STATUSTEXTs of its own system, so the companion's
  "offboard: phase NAME" (and controller, scenario) are in it, at PX4's time of arrival.
  Then the phases are the companion's, as in its tlog (PX4's nav state stays OFFBOARD from
  the climb to the landing and returns to it after the disarm). In an attitude or rate
  flight PX4 logs no trajectory_setpoint, and in a `position` flight of a trajectory with an
  entry (offboard.trajectory) its setpoint is the catch-up, not the reference scored: the
  position reference of the track phase is then the announced scenario's trajectory from
  the "phase track" text's time, as `fly` flies it
  (`fly` starts the trajectory at the sample whose setpoint carried that text, so the text
  arrives within a few ms of it; at 0.5 m/s, 4 ms is 2 mm).
"""
import contextlib
import io
import math
import re
from pathlib import Path

import numpy as np

from offboard import frames, px4
from offboard.config import refuse_special_file
from offboard.logfile import LogError, read_csv_log

ULOG_MAGIC = b"ULog\x01\x12\x35"
MAVLINK_STX = (0xFD, 0xFE)  # MAVLink 2, MAVLink 1
REFERENCE_STALE_S = 1.0
PHASE_TEXT = "offboard: phase "
PAD = 288  # zero bytes after a tlog's data: a packet's header, 255 payload bytes, CRC and signature
COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
           "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n")


def read_log(path):
    """(meta, columns, phases) of a CSV, .tlog or .ulg log, told apart by content."""
    path = Path(path)
    refuse_special_file(path, LogError)
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None
    if head.startswith(ULOG_MAGIC):
        return read_ulog(path)
    if len(head) > 8 and head[8] in MAVLINK_STX:  # a tlog record: 8-byte timestamp, then a packet
        return read_tlog(path)
    return read_csv_log(path)


def _hold(t_src, values, t, stale_s=REFERENCE_STALE_S):
    """values of the last t_src at or before each t (zero-order hold); NaN before the first
    and where that sample is older than stale_s. t_src ascending."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    ok = idx >= 0
    idx = np.maximum(idx, 0)
    if len(t_src):
        ok &= t - t_src[idx] <= stale_s
    else:
        ok[:] = False
    out = np.asarray(values, dtype=float)[idx] if len(t_src) else np.full(len(t), math.nan)
    return np.where(ok, out, math.nan)


def _row_columns(t, pos_ned, vel_ned, att_enu, ref_pos_ned, ref_att_enu):
    cols = {"t": t}
    cols["x"], cols["y"], cols["z"] = frames.ned_to_enu_arrays(*pos_ned)
    cols["vx"], cols["vy"], cols["vz"] = frames.ned_to_enu_arrays(*vel_ned)
    cols["roll"], cols["pitch"], cols["yaw"] = att_enu
    cols["x_ref"], cols["y_ref"], cols["z_ref"] = frames.ned_to_enu_arrays(*ref_pos_ned)
    cols["roll_ref"], cols["pitch_ref"], cols["yaw_ref"] = ref_att_enu
    cols["thrust_n"] = np.full(len(t), math.nan)
    return {k: np.asarray(v, dtype=float) for k, v in cols.items()}


# ----------------------------------------------------------------------------- .tlog

def _dialect():
    import os
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import common
    return common


_STRUCT_TO_NUMPY = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4", "Q": "<u8", "q": "<i8",
                    "f": "<f4", "d": "<f8", "c": "S1"}


def _payload_dtype(msg_class):
    """numpy dtype of a message's wire payload, from pymavlink's struct format and field order."""
    fields = []
    for name, (count, code) in zip(msg_class.ordered_fieldnames,
                                   re.findall(r"(\d*)([a-zA-Z])", msg_class.unpacker.format[1:])):
        if code == "s":
            fields.append((name, f"S{count}"))
        elif count:
            fields.append((name, _STRUCT_TO_NUMPY[code], (int(count),)))
        else:
            fields.append((name, _STRUCT_TO_NUMPY[code]))
    dtype = np.dtype(fields)
    assert dtype.itemsize == msg_class.unpacker.size, msg_class  # the layout is pymavlink's
    return dtype


def _x25_crc(rows, lengths):
    """MAVLink's CRC-16/MCRF4XX (X.25) of each row's first `lengths` bytes, all rows at once."""
    crc = np.full(len(rows), 0xFFFF, dtype=np.uint32)
    for j in range(rows.shape[1]):
        tmp = (rows[:, j].astype(np.uint32) ^ crc) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        new = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
        crc = np.where(j < lengths, new, crc)
    return crc


class _Packets:
    """The packets of one message id in a tlog: order (byte offset), system, component and
    the decoded payload (a numpy record array), CRC checked."""

    def __init__(self, buf, starts, msg_class):
        """buf: the file's bytes followed by PAD zero bytes (rows are read as whole windows)."""
        starts = np.asarray(starts, dtype=np.int64)
        windows = np.lib.stride_tricks.sliding_window_view(buf, PAD)
        v2 = buf[starts] == 0xFD
        header = np.where(v2, 10, 6)  # STX .. message id
        plen = buf[starts + 1].astype(np.int64)
        size = msg_class.unpacker.size
        # CRC over the header after STX, the payload, then the message's crc_extra byte
        n_crc = header - 1 + plen
        width = int(n_crc.max(initial=0)) + 1
        cols = np.arange(width)
        rows = np.where(cols[None, :] < n_crc[:, None], windows[starts + 1, :width], 0).astype(np.uint8)
        rows[np.arange(len(starts)), n_crc] = msg_class.crc_extra
        crc_at = starts + header + plen
        sent = buf[crc_at].astype(np.uint32) | (buf[crc_at + 1].astype(np.uint32) << 8)
        good = _x25_crc(rows, n_crc + 1) == sent
        self.bad_crc = int(np.count_nonzero(~good))
        starts, v2, header, plen = starts[good], v2[good], header[good], plen[good]
        # MAVLink 2 drops trailing zero bytes of the payload: pad them back
        cols = np.arange(size)
        raw = np.where(cols[None, :] < plen[:, None], windows[starts + header, :size], 0).astype(np.uint8)
        self.order = starts
        self.system = np.where(v2, buf[starts + 5], buf[starts + 3])
        self.component = np.where(v2, buf[starts + 6], buf[starts + 4])
        self.data = np.ascontiguousarray(raw).view(_payload_dtype(msg_class)).reshape(-1)

    def select(self, mask):
        out = object.__new__(_Packets)
        out.order, out.system, out.component, out.data = self.order[mask], self.system[mask], \
            self.component[mask], self.data[mask]
        out.bad_crc = self.bad_crc
        return out


def _scan_tlog(buf, path, wanted):
    """Walk the tlog's records (an 8-byte timestamp, then one MAVLink packet); returns
    {msg id: offsets of its packets} for the wanted ids. A record that does not start a
    packet, or that ends past the end of the file, is an error naming its byte offset.

    The walk is one step per record, but done on arrays: every offset whose byte 8 later is
    a start byte (0xFD, 0xFE) is a candidate record, its successor's offset computed for all
    candidates at once from the packet's length field; only following the chain from byte 0
    is a Python loop, one list lookup per record (a 20-minute tlog holds a million)."""
    n = len(buf) - PAD
    pad = buf
    cand = np.flatnonzero((buf == 0xFD) | (buf == 0xFE)) - 8
    cand = cand[(cand >= 0) & (cand + 8 < n)]
    p = cand + 8
    v2 = pad[p] == 0xFD
    plen = pad[p + 1].astype(np.int64)
    end = np.where(v2, p + 12 + plen + 13 * (pad[p + 2] & 1), p + 8 + plen)
    end = np.where(p + np.where(v2, 10, 6) <= n, end, n + 1)  # a header cut by the end of the file
    where = np.searchsorted(cand, end)
    is_cand = (where < len(cand)) & (cand[np.minimum(where, len(cand) - 1)] == end)
    NEXT_END, NEXT_BAD, NEXT_CUT = -1, -2, -3
    nxt = np.where(end == n, NEXT_END, np.where(end > n, NEXT_CUT, np.where(is_cand, where, NEXT_BAD))).tolist()
    if n == 0:
        return {m: [] for m in wanted}
    if not len(cand) or cand[0] != 0:
        raise LogError(f"{path}: byte 8 does not start a MAVLink packet (a corrupt tlog, or not one)")
    path_idx = []
    k = 0
    while k >= 0:
        path_idx.append(k)
        k = nxt[k]
    last = path_idx[-1]
    if k == NEXT_CUT:
        raise LogError(f"{path}: truncated: the packet at byte {int(p[last])} ends past the end of the file "
                       f"({n} bytes)")
    if k == NEXT_BAD and end[last] + 9 > n:
        raise LogError(f"{path}: truncated: the record at byte {int(end[last])} is cut short (the file ends at "
                       f"byte {n})")
    if k == NEXT_BAD:
        raise LogError(f"{path}: byte {int(end[last]) + 8} does not start a MAVLink packet (a corrupt tlog)")
    rec = np.asarray(path_idx)
    p, v2 = p[rec], v2[rec]
    msg_id = np.where(v2, pad[p + 7].astype(np.int64) | (pad[p + 8].astype(np.int64) << 8)
                      | (pad[p + 9].astype(np.int64) << 16), pad[p + 5])
    return {m: p[msg_id == m] for m in wanted}


def read_tlog(path):
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None
    mav = _dialect()
    kinds = {"LOCAL_POSITION_NED": mav.MAVLink_local_position_ned_message, "ATTITUDE": mav.MAVLink_attitude_message,
             "POSITION_TARGET_LOCAL_NED": mav.MAVLink_position_target_local_ned_message,
             "ATTITUDE_TARGET": mav.MAVLink_attitude_target_message, "HEARTBEAT": mav.MAVLink_heartbeat_message,
             "STATUSTEXT": mav.MAVLink_statustext_message}
    buf = np.frombuffer(data + bytes(PAD), dtype=np.uint8)
    found = _scan_tlog(buf, path, {cls.id for cls in kinds.values()})
    pk = {name: _Packets(buf, found[cls.id], cls) for name, cls in kinds.items()}
    bad_crc = sum(p.bad_crc for p in pk.values())

    lpn = pk["LOCAL_POSITION_NED"]
    from_ap = lpn.component == 1
    if not from_ap.any():
        raise LogError(f"{path}: no LOCAL_POSITION_NED from an autopilot (component 1) in this tlog")
    vehicle = lpn.system[from_ap][0]  # the first vehicle seen; others (a ground station's swarm) are left out
    lpn = lpn.select(from_ap & (lpn.system == vehicle))
    t_ms = lpn.data["time_boot_ms"].astype(np.int64)
    later = t_ms > np.maximum.accumulate(np.concatenate(([-1], t_ms[:-1])))  # later than every one before
    lpn, t_ms = lpn.select(later), t_ms[later]
    t = t_ms / 1000.0
    d = lpn.data
    pos = (d["x"], d["y"], d["z"])
    vel = (d["vx"], d["vy"], d["vz"])

    att = pk["ATTITUDE"]
    att = att.select((att.system == vehicle) & (att.component == 1))
    i = np.searchsorted(att.order, lpn.order) - 1  # the last one before the sample in the stream
    have = i >= 0
    i = np.maximum(i, 0)
    euler = frames.euler_ned_frd_to_enu_flu_arrays(att.data["roll"], att.data["pitch"], att.data["yaw"])
    if len(att.order):
        have &= t_ms - att.data["time_boot_ms"][i].astype(np.int64) <= REFERENCE_STALE_S * 1000
        att_enu = tuple(np.where(have, a[i], math.nan) for a in euler)
    else:
        att_enu = (np.full(len(t), math.nan),) * 3

    # references: the companion's (matched to their sample), else the autopilot's (held)
    pt = pk["POSITION_TARGET_LOCAL_NED"]
    pt = pt.select((pt.system == vehicle) & (pt.data["coordinate_frame"] == mav.MAV_FRAME_LOCAL_NED))
    pos_ignored = (pt.data["type_mask"] & 0b111) != 0
    ref_pos = _reference(pt, t_ms, [np.where(pos_ignored, math.nan, pt.data[k]) for k in ("x", "y", "z")])
    at = pk["ATTITUDE_TARGET"]
    at = at.select(at.system == vehicle)
    q = at.data["q"].astype(float)
    q[(at.data["type_mask"] & mav.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE) != 0] = math.nan
    ref_att = _reference(at, t_ms, list(frames.quat_ned_frd_to_euler_enu_flu_arrays(*q.T)))

    columns = _row_columns(t, pos, vel, att_enu, ref_pos, ref_att)
    phases = _tlog_phases(pk["STATUSTEXT"], pk["HEARTBEAT"], vehicle, lpn.order, mav)
    meta = {"source": "tlog"}
    meta.update(_announced(pk["STATUSTEXT"], vehicle))
    if bad_crc:
        meta["skipped"] = f"{bad_crc} packets with a bad CRC"
    return meta, columns, phases


def _reference(packets, t_ms, values):
    """Reference values at the samples t_ms: from the companion (component != 1), the target
    tagged with the sample's own time_boot_ms (NaN where none); if the companion sent none,
    the autopilot's, held from the last at or before the sample (REFERENCE_STALE_S)."""
    companion = packets.component != 1
    source = companion if companion.any() else packets.component == 1
    tags = packets.data["time_boot_ms"][source].astype(np.int64)
    order = np.argsort(tags, kind="stable")
    tags = tags[order]
    values = [np.asarray(v, dtype=float)[source][order] for v in values]
    if companion.any():
        i = np.searchsorted(tags, t_ms, side="right") - 1
        ok = (i >= 0) & (tags[np.maximum(i, 0)] == t_ms) if len(tags) else np.zeros(len(t_ms), bool)
        return [np.where(ok, v[np.maximum(i, 0)], math.nan) for v in values]
    return [_hold(tags / 1000.0, v, t_ms / 1000.0) for v in values]


def _texts(statustext, vehicle):
    st = statustext.select(statustext.system == vehicle)
    texts = [bytes(s).split(b"\0", 1)[0].decode("utf-8", "replace") for s in st.data["text"]]
    return st, texts


def _announced(statustext, vehicle):
    """controller and scenario as the companion announced them ("offboard: controller NAME")."""
    out = {}
    st, texts = _texts(statustext, vehicle)
    for comp, text in zip(st.component, texts):
        for key in ("controller", "scenario"):
            if comp != 1 and text.startswith(f"offboard: {key} "):
                out[key] = text[len(f"offboard: {key} "):].strip()
    return out


def _tlog_phases(statustext, heartbeat, vehicle, row_order, mav):
    st, texts = _texts(statustext, vehicle)
    marks = [(o, txt[len(PHASE_TEXT):].strip()) for o, c, txt in zip(st.order, st.component, texts)
             if c != 1 and txt.startswith(PHASE_TEXT)]
    if marks:
        names = ["other"] + [name for _, name in marks]
        i = np.searchsorted(np.array([o for o, _ in marks]), row_order)
    else:  # a ground station's tlog: the autopilot's mode
        hb = heartbeat.select((heartbeat.system == vehicle) & (heartbeat.component == 1)
                              & (heartbeat.data["autopilot"] == mav.MAV_AUTOPILOT_PX4))
        main, _ = px4.split_custom_mode(hb.data["custom_mode"])
        names = ["other"] + ["track" if m == px4.MAIN_OFFBOARD else px4.MAIN_MODE_NAMES.get(int(m), "other").lower()
                             for m in main]
        i = np.searchsorted(hb.order, row_order)
    return [names[k] for k in i]


# ----------------------------------------------------------------------------- .ulg

ULOG_TOPICS = ("vehicle_local_position", "vehicle_attitude", "trajectory_setpoint", "vehicle_attitude_setpoint",
               "vehicle_status")
NAV_STATE_OFFBOARD = 14
# vehicle_status.nav_state names that are the same in PX4 1.12 to 1.15 (6-9 changed meaning)
NAV_STATES = {0: "manual", 1: "altctl", 2: "posctl", 3: "auto_mission", 4: "auto_loiter", 5: "auto_rtl",
              10: "acro", 12: "descend", 13: "termination", 15: "stab", 17: "auto_takeoff", 18: "auto_land",
              19: "auto_follow_target", 20: "auto_precland", 21: "orbit"}


def _ulog_cut_at(path):
    """The offset of a ULog message that the end of the file cuts, or None. pyulog stops
    quietly there; the report refuses such a log. One step per message: (uint16 size,
    uint8 type, payload) from byte 16 to the end."""
    data = path.read_bytes()
    n, off, last = len(data), 16, 16
    while off + 3 <= n:
        last = off
        off += 3 + (data[off] | (data[off + 1] << 8))
    if off == n:
        return None
    return last if off > n else off  # a message cut, or a header of 1-2 bytes left


def read_ulog(path):
    path = Path(path)
    try:
        from pyulog import ULog
    except ImportError:
        raise LogError(f"{path}: a ULog; reading it needs pyulog (pip install pyulog)") from None
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its warnings
            ulog = ULog(str(path), message_name_filter_list=list(ULOG_TOPICS))
    except Exception as exc:  # noqa: BLE001 - whatever pyulog raises, one line
        raise LogError(f"{path}: not a readable ULog ({type(exc).__name__}: {exc})") from None
    if ulog.file_corruption:
        raise LogError(f"{path}: corrupt ULog (pyulog found data it could not parse)")
    cut = _ulog_cut_at(path)
    if cut is not None:
        raise LogError(f"{path}: truncated: the ULog message at byte {cut} is cut by the end of the file")
    topics = {}
    for d in ulog.data_list:
        if d.multi_id == 0:
            topics[d.name] = d.data
    lp = topics.get("vehicle_local_position")
    if lp is None:
        raise LogError(f"{path}: this ULog has no vehicle_local_position (no position estimate to score)")

    ts = lp["timestamp"].astype(np.int64)
    t = (ts - ulog.start_timestamp) / 1e6
    pos = [lp[k].astype(float) for k in ("x", "y", "z")]
    vel = [lp[k].astype(float) for k in ("vx", "vy", "vz")]
    for values, flag in ((pos[:2], "xy_valid"), (pos[2:], "z_valid"), (vel[:2], "v_xy_valid"), (vel[2:], "v_z_valid")):
        if flag in lp:
            for v in values:
                v[lp[flag] == 0] = math.nan

    def held(topic, fields):
        data = topics.get(topic)
        if data is None or not all(f in data for f in fields):
            return [np.full(len(t), math.nan) for _ in fields]
        src = (data["timestamp"].astype(np.int64) - ulog.start_timestamp) / 1e6
        order = np.argsort(src, kind="stable")
        return [_hold(src[order], data[f].astype(float)[order], t) for f in fields]

    att = frames.quat_ned_frd_to_euler_enu_flu_arrays(*held("vehicle_attitude", [f"q[{i}]" for i in range(4)]))
    sp = topics.get("trajectory_setpoint") or {}
    names = [f"position[{i}]" for i in range(3)] if "position[0]" in sp else ["x", "y", "z"]  # PX4 >= 1.14 / older
    ref_pos = held("trajectory_setpoint", names)
    ref_att = frames.quat_ned_frd_to_euler_enu_flu_arrays(
        *held("vehicle_attitude_setpoint", [f"q_d[{i}]" for i in range(4)]))
    nav = np.full(len(t), math.nan)
    if "vehicle_status" in topics:  # published on change: it holds however old, no staleness
        st = topics["vehicle_status"]
        src = (st["timestamp"].astype(np.int64) - ulog.start_timestamp) / 1e6
        nav = _hold(src, st["nav_state"].astype(float), t, stale_s=math.inf)
    phases = ["track" if n == NAV_STATE_OFFBOARD else NAV_STATES.get(int(n), "other") if n == n else "other"
              for n in nav]
    meta = {"source": "ulg"}
    if ulog.msg_info_dict.get("sys_name"):
        meta["autopilot"] = ulog.msg_info_dict["sys_name"]
    texts = [((m.timestamp - ulog.start_timestamp) / 1e6, m.message.strip()) for m in ulog.logged_messages
             if m.message.startswith("offboard: ")]
    marks = [(ts, text[len(PHASE_TEXT):].strip()) for ts, text in texts if text.startswith(PHASE_TEXT)]
    for _, text in texts:
        for key in ("controller", "scenario"):
            if text.startswith(f"offboard: {key} "):
                meta[key] = text[len(f"offboard: {key} "):].strip()
    if marks:  # the companion's phases, as in its tlog
        names = ["other"] + [name for _, name in marks]
        phases = [names[k] for k in np.searchsorted(np.array([ts for ts, _ in marks]), t, side="right")]
        _mission_reference(ref_pos, t, phases, marks, meta.get("scenario"))
    return meta, _row_columns(t, pos, vel, att, ref_pos, ref_att), phases


def _mission_reference(ref_pos, t, phases, marks, scenario):
    """Where PX4 logged no position reference in the track phase (an attitude or rate
    flight), fill it in place (NED) from the announced scenario's trajectory, timed from the
    "phase track" text; left NaN when the scenario is not a shipped one. Where PX4 logged
    its own (a `position` flight), that is kept, unless the trajectory has an entry: PX4
    then flew the entry's catch-up, and the trajectory is the reference scored, as `fly`
    scores it."""
    track = np.array([p == "track" for p in phases])
    starts = [ts for ts, name in marks if name == "track"]
    if not starts or not track.any() or not scenario:
        return
    from offboard.config import ConfigError, load_scenario
    from offboard.trajectory import Trajectory
    try:
        sc = load_scenario(scenario)
    except ConfigError:
        return
    traj = Trajectory(sc.trajectory)
    if np.isfinite(ref_pos[0][track]).any() and not traj.eases:
        return
    starts = np.array(starts)
    for i in np.nonzero(track)[0]:  # each row from the latest "phase track" at or before it
        since = starts[max(np.searchsorted(starts, t[i], side="right") - 1, 0)]
        ned = frames.enu_to_ned(*traj.at(min(max(t[i] - since, 0.0), sc.duration_s))[0])
        for axis in range(3):
            ref_pos[axis][i] = ned[axis]
