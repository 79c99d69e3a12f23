"""A minimal ULog writer (PX4's ULog file format, docs.px4.io dev_log/ulog_file_format), so
that tests and benchmarks can make .ulg files of flights whose numbers are known: the
header (magic, version, start timestamp), the flag bits ('B'), one format ('F'), an info
('I') and a subscription ('A') per topic, then data ('D') messages. Little endian, no
padding; the first field of every topic is `uint64_t timestamp` (microseconds), as PX4's.
"""
import re
import struct

import numpy as np

from offboard import frames

MAGIC = b"ULog\x01\x12\x35"
_CODES = {"uint64_t": "Q", "int64_t": "q", "uint32_t": "I", "int32_t": "i", "uint16_t": "H", "int16_t": "h",
          "uint8_t": "B", "int8_t": "b", "float": "f", "double": "d", "bool": "?"}


def _message(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


class ULogWriter:
    def __init__(self, path, start_us, topics, sys_name="offboard-tests"):
        """topics: {name: ["uint64_t timestamp", "float x", "float[4] q", ...]}."""
        self.file = open(path, "wb")
        self.file.write(MAGIC + b"\x01" + struct.pack("<Q", start_us))
        self.file.write(_message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0)))
        key = f"char[{len(sys_name)}] sys_name".encode()
        self.file.write(_message("I", bytes([len(key)]) + key + sys_name.encode()))
        self.ids, self.packers = {}, {}
        for name, fields in topics.items():
            assert fields[0] == "uint64_t timestamp", name
            self.file.write(_message("F", f"{name}:{';'.join(fields)};".encode()))
            codes = ""
            for field in fields:
                kind, count = re.fullmatch(r"(\w+)(?:\[(\d+)\])? \w+", field).groups()
                codes += (count or "") + _CODES[kind]
            self.packers[name] = struct.Struct("<" + codes)
        for msg_id, name in enumerate(topics):
            self.ids[name] = msg_id
            self.file.write(_message("A", struct.pack("<BH", 0, msg_id) + name.encode()))

    def write(self, name, *values):
        """One sample of a topic, its fields in the order of the format (arrays flattened)."""
        self.file.write(_message("D", struct.pack("<H", self.ids[name]) + self.packers[name].pack(*values)))

    def log_message(self, timestamp_us, text, level=b"6"):
        """A logged message ('L'), as PX4 writes its own and the STATUSTEXTs of its system
        (level '6', info)."""
        self.file.write(_message("L", level + struct.pack("<Q", timestamp_us) + text.encode()))

    def close(self):
        self.file.close()


FLIGHT_TOPICS = {
    "vehicle_local_position": ["uint64_t timestamp", "float x", "float y", "float z", "float vx", "float vy",
                               "float vz", "bool xy_valid", "bool z_valid"],
    "vehicle_attitude": ["uint64_t timestamp", "float[4] q"],
    "trajectory_setpoint": ["uint64_t timestamp", "float[3] position", "float yaw"],
    "vehicle_attitude_setpoint": ["uint64_t timestamp", "float[4] q_d"],
    "vehicle_status": ["uint64_t timestamp", "uint8_t nav_state"],
}


def write_flight_ulog(path, columns, start_us=1_000_000, nav_state=14, topics=FLIGHT_TOPICS, texts=()):
    """A ULog of a log's rows (columns as read_csv_log gives them, ENU): each row becomes a
    vehicle_local_position, vehicle_attitude, trajectory_setpoint and
    vehicle_attitude_setpoint sample at t (NED/FRD, as PX4 logs them; each only if in
    `topics`); one vehicle_status with nav_state at the first row. The header's timestamp is
    the first row's, so the report's t (seconds since the log's start) is the log's t minus
    its first t. texts: (row index, text) logged messages, as PX4 logs the companion's
    STATUSTEXTs, each just before that row's samples."""
    t_us = start_us + np.round((columns["t"] - columns["t"][0]) * 1e6).astype(np.int64)
    w = ULogWriter(path, int(t_us[0]), topics)
    if "vehicle_status" in topics:
        w.write("vehicle_status", int(t_us[0]), nav_state)
    texts = sorted(texts)
    for i, ts in enumerate(t_us):
        ts = int(ts)
        for _, text in [x for x in texts if x[0] == i]:
            w.log_message(ts, text)
        c = {k: float(v[i]) for k, v in columns.items()}
        if "vehicle_local_position" in topics:
            w.write("vehicle_local_position", ts, *frames.enu_to_ned(c["x"], c["y"], c["z"]),
                    *frames.enu_to_ned(c["vx"], c["vy"], c["vz"]), True, True)
        if "vehicle_attitude" in topics:
            w.write("vehicle_attitude", ts,
                    *frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(c["roll"], c["pitch"], c["yaw"])))
        if "trajectory_setpoint" in topics:
            w.write("trajectory_setpoint", ts, *frames.enu_to_ned(c["x_ref"], c["y_ref"], c["z_ref"]),
                    frames.yaw_enu_to_ned(c["yaw_ref"]))
        if "vehicle_attitude_setpoint" in topics:
            w.write("vehicle_attitude_setpoint", ts, *frames.quat_enu_flu_to_ned_frd(
                frames.euler_to_quat(c["roll_ref"], c["pitch_ref"], c["yaw_ref"])))
    w.close()
    return path
