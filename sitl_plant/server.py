"""The emulator: the Plant and the Autopilot in (scaled) real time behind a MAVLink 2 link.

One loop: advance the plant to the wall clock times --speed, feeding the autopilot its
sensor samples at their rates; send each telemetry stream when its interval (emulator time)
is due; read and answer whatever arrived. Emulator time starts at boot and runs K times
faster under --speed K; every timestamp on the wire is emulator time.
"""
import dataclasses
import math
import os
import random
import time
from collections import deque

from offboard import frames
from offboard.px4 import (ATT_ATTITUDE_IGNORE, ATT_BODY_YAW_RATE_IGNORE, ATT_THRUST_BODY_SET, ATT_THRUST_IGNORE,
                          CAP_COMMAND_INT, CAP_MAVLINK2, CAP_PARAM_ENCODE_BYTEWISE, CAP_SET_ACTUATOR_TARGET,
                          CAP_SET_ATTITUDE_TARGET, CAP_SET_POSITION_TARGET_LOCAL_NED, POS_POSITION_IGNORE,
                          POS_VELOCITY_IGNORE, POS_YAW_IGNORE)
from offboard.transport import mav, mavutil, open_connection, read_available
from sitl_plant import autopilot as ap_mod
from sitl_plant import physics, px4
from sitl_plant.autopilot import Autopilot, Setpoint
from sitl_plant.environment import Plant

PLANT_DT_S = 0.001
SYSTEM_ID, COMPONENT_ID = 1, 1
DEFAULT_URL = "udpout:127.0.0.1:14540"
DEFAULT_SOURCE_PORT = 14580
HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0  # PX4 SITL's default home
EARTH_RADIUS_M = 6378137.0

# Default stream intervals [s] (MAV_1_MODE onboard-like); SET_MESSAGE_INTERVAL changes them.
DEFAULT_INTERVALS = {
    "HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "ATTITUDE": 0.01, "ATTITUDE_QUATERNION": 0.02,
    "LOCAL_POSITION_NED": 0.02, "GLOBAL_POSITION_INT": 0.02, "GPS_RAW_INT": 0.02,
    "HIGHRES_IMU": 0.02, "BATTERY_STATUS": 1.0, "EXTENDED_SYS_STATE": 0.2,
    "HOME_POSITION": 2.0, "ALTITUDE": 0.1, "SYSTEM_TIME": 1.0,
}
MIN_INTERVAL_S = 0.004  # 250 Hz at most
# Streams PX4 sends at their rate whatever the link's budget (its const_rate streams).
CONST_RATE_STREAMS = ("HEARTBEAT",)
UART_TX_BUFFER_S = 0.25   # the serial transmitter's buffer, in seconds of the line
UART_BURST_S = 0.01       # credit the paced writer may bank between two drains [wall s]
RATE_MULT_PERIOD_STEPS = 100  # PX4 re-derives its stream rate multiplier about 10 times a second
# Streams of a sensor's estimate go out with its fresh samples (as PX4 publishes them when
# the estimator updates), the others on the emulator clock.
SAMPLE_STREAMS = {"gps": ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_RAW_INT"),
                  "imu": ("ATTITUDE", "ATTITUDE_QUATERNION", "HIGHRES_IMU")}
CLOCK_STREAMS = tuple(n for n in DEFAULT_INTERVALS if n not in SAMPLE_STREAMS["gps"] + SAMPLE_STREAMS["imu"])
MSG_IDS = {name: getattr(mav, f"MAVLINK_MSG_ID_{name}") for name in DEFAULT_INTERVALS}
MSG_IDS["AUTOPILOT_VERSION"] = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
MSG_NAMES = {v: k for k, v in MSG_IDS.items()}

CAPABILITIES = (CAP_MAVLINK2 | CAP_COMMAND_INT | CAP_PARAM_ENCODE_BYTEWISE | CAP_SET_ATTITUDE_TARGET
                | CAP_SET_POSITION_TARGET_LOCAL_NED | CAP_SET_ACTUATOR_TARGET)
SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
           | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_GPS
           | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
           | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_AHRS | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
UNSIGNED_ALLOWED = {mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_RADIO_STATUS}


class Battery:
    """3S 2200 mAh LiPo (the paper's): voltage linear in charge used, current from thrust."""
    CAPACITY_MAH = 2200.0
    CELLS = 3

    def __init__(self):
        self.used_mah = 0.0
        self.current_a = 0.0

    def step(self, dt_s, thrust_fraction, armed):
        self.current_a = (0.3 + (20.0 * max(thrust_fraction, 0.0) ** 1.5 if armed else 0.0))
        self.used_mah += self.current_a * dt_s / 3.6

    @property
    def remaining(self):
        return max(0.0, 1.0 - self.used_mah / self.CAPACITY_MAH)

    @property
    def cell_v(self):
        return 3.5 + 0.7 * self.remaining - 0.01 * self.current_a


class Uart:
    """The Pixhawk's TELEM2 transmitter on a serial line: bytes leave at baud/10 per second of
    emulator time (8N1: ten bits a byte), so at --speed K at K x baud/10 per second of wall
    time. A pseudo-terminal has no baud rate of its own; this pacing makes the line's limit
    real. A packet that does not fit in the transmit buffer (UART_TX_BUFFER_S of the line) is
    dropped whole, and bytes that the other end does not take are lost, as on a wire: the
    writer never blocks the emulator. Only this direction is paced (it carries the streams);
    what the companion sends is counted by `offboard check` against the same capacity."""

    def __init__(self, fd, baud, speed):
        self.fd = fd
        os.set_blocking(fd, False)
        self.rate_b_s = baud / 10.0 * speed          # wall bytes per second
        self.buffer_max = int(baud / 10.0 * UART_TX_BUFFER_S)
        self.burst = max(self.rate_b_s * UART_BURST_S, 300.0)
        self.buf = bytearray()
        self.credit = 0.0
        self.last = time.monotonic()
        self.dropped_packets = self.lost_bytes = 0

    def write(self, data):
        if len(self.buf) + len(data) > self.buffer_max:
            self.dropped_packets += 1
            return
        self.buf += data
        self.drain()

    def drain(self):
        now = time.monotonic()
        self.credit = min(self.credit + (now - self.last) * self.rate_b_s, self.burst)
        self.last = now
        n = min(len(self.buf), int(self.credit))
        if n <= 0:
            return
        try:
            written = os.write(self.fd, self.buf[:n])
        except BlockingIOError:
            written = 0
        except OSError:
            written = 0
        self.lost_bytes += n - written  # on the wire, but nobody took them
        del self.buf[:n]
        self.credit -= n


class Link:
    """A pymavlink connection with the emulator's fault injection: loss and latency each way.

    Writes go through here (set as the MAVLink object's file), so that every message, from
    any encoder, is subject to the same loss and delay."""

    def __init__(self, url, loss_pct=0.0, latency_ms=0.0, seed=0, speed=1.0):
        default = url is None
        self.conn = open_connection(url or DEFAULT_URL, SYSTEM_ID, COMPONENT_ID)
        if default:  # like PX4 SITL: from 14580 to 14540, so MAVSDK's udpin://:14540 answers here
            self.conn.port.bind(("127.0.0.1", DEFAULT_SOURCE_PORT))
        self.conn.mav.file = self
        self.conn.mav.robust_parsing = True
        self.mav = self.conn.mav
        self.loss = loss_pct / 100.0
        self.speed = speed
        self.latency_s = latency_ms / 1000.0 / speed  # added latency is emulator time: wall = / speed
        self.rng = random.Random(seed)
        self.out_queue = deque()
        self.in_queue = deque()
        self.sent = self.dropped_out = self.dropped_in = self.errors = 0
        self.bytes_out = 0  # every byte the emulator encoded, before loss: the streams' sizes
        serial = isinstance(self.conn, mavutil.mavserial)
        self.baud = int(self.conn.baud) if serial else None
        self.uart = Uart(self.conn.port.fileno(), self.baud, speed) if serial else None

    @property
    def listening_address(self):
        """(host, port) where a UDP server link (udpin:HOST:PORT, PORT 0: the kernel's choice)
        is bound, for clients to connect to; None for a link that sends first or is serial."""
        if isinstance(self.conn, mavutil.mavudp) and self.conn.udp_server:
            return self.conn.port.getsockname()[:2]
        return None

    def write(self, buf):
        self.bytes_out += len(buf)
        if self.loss and self.rng.random() < self.loss:
            self.dropped_out += 1
            return
        if self.latency_s:
            self.out_queue.append((time.monotonic() + self.latency_s, bytes(buf)))
        else:
            self._write(buf)

    def _write(self, buf):
        if self.uart is not None:
            self.uart.write(bytes(buf))
            self.sent += 1
            return
        try:
            self.conn.write(buf)
            self.sent += 1
        except OSError:
            self.errors += 1

    def flush(self):
        now = time.monotonic()
        while self.out_queue and self.out_queue[0][0] <= now:
            self._write(self.out_queue.popleft()[1])
        if self.uart is not None:
            self.uart.drain()

    def receive(self):
        """Messages that arrived (and whose added latency has passed); never raises."""
        now = time.monotonic()
        for msg in read_available(self.conn):
            if self.loss and self.rng.random() < self.loss:
                self.dropped_in += 1
                continue
            self.in_queue.append((now + self.latency_s, msg))
        out = []
        while self.in_queue and self.in_queue[0][0] <= now:
            out.append(self.in_queue.popleft()[1])
        return out

    def close(self):
        try:
            self.conn.close()
        except OSError:
            pass


class Emulator:
    def __init__(self, scenario, url=None, speed=1.0, signing_key=None, loss_pct=0.0, latency_ms=0.0):
        self.scenario = scenario
        self.speed = speed
        plant_model = physics.vehicle_model(scenario.plant)
        x0 = physics.hover_state(0.0, 0.0, 0.0, scenario.trajectory.yaw_rad, plant_model)
        for i in (physics.M1, physics.M2, physics.M3, physics.M4):
            x0[i] = 0.0
        self.plant = Plant(scenario, plant_model, scenario.wind.seed, PLANT_DT_S, x0, ground=True)
        model = physics.vehicle_model(scenario.vehicle)
        gps_dt = self.plant.gps.period_steps * PLANT_DT_S
        imu_dt = self.plant.imu.period_steps * PLANT_DT_S
        self.params = px4.Params(px4.param_table(model.hover_thrust_n / model.thrust_max_n, scenario))
        self.ap = Autopilot(scenario.vehicle, self.params, gps_dt, imu_dt, gps_delay_s=scenario.gps.delay_s)
        self.params.extend(px4.gain_param_table(self.ap.ctrl.cfg))  # the onboard gains, by PX4's names
        self.params.values["SIM_LOSS_PCT"] = float(loss_pct)
        self.params.values["SIM_LATENCY_MS"] = float(latency_ms)
        self.link = Link(url, loss_pct, latency_ms, seed=scenario.wind.seed, speed=speed)
        self.signing = signing_key is not None
        self.refused = 0
        self.refused_announced = 0
        if self.signing:
            self.link.conn.setup_signing(signing_key, sign_outgoing=True,
                                         allow_unsigned_callback=self._allow_unsigned)
        self.intervals = dict(DEFAULT_INTERVALS)
        self.next_due = {name: 0.0 for name in self.intervals}
        self.stream_bytes = {name: 40 for name in self.intervals}  # measured as each is sent
        self.rate_mult = 1.0
        if self.link.baud:
            self.params.values["SER_TEL2_BAUD"] = self.link.baud
        self.battery = Battery()
        self.unix_at_boot = time.time()
        self.gps_valid = False
        self.est_pos = (0.0, 0.0, 0.0)
        self.est_vel = (0.0, 0.0, 0.0)
        self.att = (0.0, 0.0, 0.0)
        self.rate = (0.0, 0.0, 0.0)
        self.prev_vel = (0.0, 0.0, 0.0)
        self.specific_force_frd = (0.0, 0.0, -9.80665)
        self.stop = False
        self.slip_s = 0.0

    # ------------------------------------------------------------------ time

    @property
    def t_s(self):
        return self.plant.t_s

    def time_boot_ms(self):
        return int(self.t_s * 1000.0)

    def time_usec(self):
        return int(self.t_s * 1e6)

    def step(self):
        """One plant step, with the autopilot's sensor loops when they are due."""
        p, a = self.plant, self.ap
        t = p.t_s
        fresh = ()
        if p.gps_due():  # at any GPS rate, not only on IMU steps
            pos, vel = p.gps.sample()
            self.gps_valid = self.params["SIM_GPS_BLOCK"] == 0
            if self.gps_valid:
                self.est_pos, self.est_vel = pos, vel
            a.on_gps(t, pos, vel, valid=self.gps_valid)
            # no fix: no position estimate to publish (PX4 stops it), only the GPS status
            fresh = SAMPLE_STREAMS["gps"] if self.gps_valid else ("GPS_RAW_INT",)
        if p.imu_due():
            self.att, self.rate = p.imu.sample(p.x)
            self._update_specific_force()
            a.on_imu(t, self.att, self.rate)
            fresh = fresh + SAMPLE_STREAMS["imu"]
        self.send_due_streams(fresh)
        p.advance(a.motor_cmd)
        if p.step_index % RATE_MULT_PERIOD_STEPS == 0:
            self.update_rate_mult()
        if p.step_index % 10 == 0:
            a.tick(p.t_s)
            thrust_fraction = sum(w * w for w in a.motor_cmd) * a.model.thrust_coeff / a.thrust_max_n
            self.battery.step(0.01, thrust_fraction, a.armed)

    def _update_specific_force(self):
        x = self.plant.x
        dt = self.plant.imu.period_steps * PLANT_DT_S
        vel = (x[physics.VX], x[physics.VY], x[physics.VZ])
        acc = tuple((v - v0) / dt for v, v0 in zip(vel, self.prev_vel))
        self.prev_vel = vel
        q = (x[physics.QW], x[physics.QX], x[physics.QY], x[physics.QZ])
        f_world = (acc[0], acc[1], acc[2] + 9.80665)
        f_body = frames.quat_rotate(frames.quat_conjugate(q), f_world)
        self.specific_force_frd = frames.flu_to_frd(*f_body)

    def run(self):
        """Until stop is set (SIGINT/SIGTERM): real time x speed."""
        wall0 = time.monotonic()
        max_steps = int(0.05 / PLANT_DT_S * max(self.speed, 1.0))
        while not self.stop:
            elapsed = time.monotonic() - wall0
            target = int(elapsed * self.speed / PLANT_DT_S)
            behind = target - self.plant.step_index
            if behind > max_steps:  # cannot keep up: let emulator time slip rather than spiral
                wall0 += (behind - max_steps) * PLANT_DT_S / self.speed
                self.slip_s += (behind - max_steps) * PLANT_DT_S
                behind = max_steps
            for _ in range(behind):
                self.step()
                if self.plant.imu_due():  # read what arrived at least once per control period
                    for msg in self.link.receive():
                        self.handle(msg)
            for msg in self.link.receive():
                self.handle(msg)
            self.announce()
            self.link.flush()
            next_wall = wall0 + (self.plant.step_index + 1) * PLANT_DT_S / self.speed
            time.sleep(min(0.002, max(0.0, next_wall - time.monotonic())))
        self.link.close()

    # ------------------------------------------------------------------ telemetry

    def data_rate_b_s(self):
        """The link's MAVLink budget [bytes per second of emulator time], as PX4 derives it:
        MAV_1_RATE, or when that is 0 half the line's capacity (baud/20) on a serial line; on
        UDP 0 is no limit (PX4 SITL's onboard link asks for 4 MB/s)."""
        rate = self.params["MAV_1_RATE"]
        if rate > 0:
            return float(rate)
        return self.link.baud / 20.0 if self.link.baud else math.inf

    def update_rate_mult(self):
        """PX4's stream rate multiplier (Mavlink::update_rate_mult): when the configured
        streams need more than the budget, every stream but the constant-rate ones is slowed
        by the same factor, so that they fit."""
        budget = self.data_rate_b_s()
        if math.isinf(budget):
            self.rate_mult = 1.0
            return
        const = sum(self.stream_bytes[n] / self.intervals[n] for n in CONST_RATE_STREAMS if self.intervals[n] > 0)
        scaled = sum(self.stream_bytes[n] / i for n, i in self.intervals.items()
                     if i > 0 and n not in CONST_RATE_STREAMS)
        self.rate_mult = 1.0 if scaled <= 0 else min(1.0, max((budget - const) / scaled, 0.001))

    def send_due_streams(self, fresh=()):
        """Clock streams whose interval is due, and sample streams (`fresh`: a new sample
        has just arrived) whose interval is due. A stream keeps its long-run rate exactly;
        a sample stream slower than its sensor skips samples, one faster sends each once."""
        t = self.t_s
        for names in (CLOCK_STREAMS, fresh):
            for name in names:
                interval = self.intervals[name]
                if self.rate_mult != 1.0 and name not in CONST_RATE_STREAMS:
                    interval /= self.rate_mult
                if interval > 0 and t + 1e-9 >= self.next_due[name]:
                    self.next_due[name] = max(self.next_due[name] + interval, t - interval + 1e-6)
                    before = self.link.bytes_out
                    self.send_message(name)
                    self.stream_bytes[name] = self.link.bytes_out - before

    def send_message(self, name):
        m = self.link.mav
        a = self.ap
        if name == "HEARTBEAT":
            status = mav.MAV_STATE_CRITICAL if a.failsafe_since_s is not None else (
                mav.MAV_STATE_ACTIVE if a.armed else mav.MAV_STATE_STANDBY)
            m.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, px4.base_mode(a.mode, a.armed),
                             px4.custom_mode(a.mode), status)
        elif name == "SYS_STATUS":
            health = SENSORS if self.gps_valid else SENSORS & ~mav.MAV_SYS_STATUS_SENSOR_GPS
            present = SENSORS | mav.MAV_SYS_STATUS_PREARM_CHECK
            if self.gps_valid and a.pos is not None:
                health |= mav.MAV_SYS_STATUS_PREARM_CHECK
            b = self.battery
            m.sys_status_send(present, present, health, 200, int(b.cell_v * b.CELLS * 1000),
                              int(b.current_a * 100), int(b.remaining * 100),
                              0, self.link.errors, 0, 0, 0, 0)
        elif name in ("ATTITUDE", "ATTITUDE_QUATERNION"):
            q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(*self.att))
            rates = frames.flu_to_frd(*self.rate)
            if name == "ATTITUDE":
                m.attitude_send(self.time_boot_ms(), *frames.quat_to_euler(q), *rates)
            else:
                m.attitude_quaternion_send(self.time_boot_ms(), *q, *rates)
        elif name == "LOCAL_POSITION_NED":
            m.local_position_ned_send(self.time_boot_ms(), *frames.enu_to_ned(*self.est_pos),
                                      *frames.enu_to_ned(*self.est_vel))
        elif name in ("GLOBAL_POSITION_INT", "GPS_RAW_INT"):
            lat, lon, alt = self.geodetic(self.est_pos)
            vn, ve, vd = frames.enu_to_ned(*self.est_vel)
            if name == "GLOBAL_POSITION_INT":
                _, _, yaw_ned = frames.euler_enu_flu_to_ned_frd(*self.att)
                hdg = int(round(math.degrees(yaw_ned) % 360.0 * 100)) % 36000
                m.global_position_int_send(self.time_boot_ms(), lat, lon, int(alt * 1000),
                                           int(self.est_pos[2] * 1000), int(vn * 100), int(ve * 100),
                                           int(vd * 100), hdg)
            else:
                fix = 3 if self.gps_valid else 0
                cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) % 36000
                m.gps_raw_int_send(self.time_usec(), fix, lat, lon, int(alt * 1000), 80, 120,
                                   int(math.hypot(vn, ve) * 100), cog, 14 if self.gps_valid else 0)
        elif name == "HIGHRES_IMU":
            fx, fy, fz = self.specific_force_frd
            m.highres_imu_send(self.time_usec(), fx, fy, fz, *frames.flu_to_frd(*self.rate),
                               0.2, 0.0, 0.4, 1013.25 - self.est_pos[2] * 0.12, 0.0,
                               HOME_ALT_M + self.est_pos[2], 25.0, 0x1FFF)
        elif name == "BATTERY_STATUS":
            b = self.battery
            cells = [int(b.cell_v * 1000)] * b.CELLS + [65535] * (10 - b.CELLS)
            m.battery_status_send(0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, 32767, cells,
                                  int(b.current_a * 100), int(b.used_mah), -1, int(b.remaining * 100))
        elif name == "EXTENDED_SYS_STATE":
            m.extended_sys_state_send(mav.MAV_VTOL_STATE_UNDEFINED, a.landed_state())
        elif name == "HOME_POSITION":
            m.home_position_send(int(HOME_LAT_DEG * 1e7), int(HOME_LON_DEG * 1e7), int(HOME_ALT_M * 1000),
                                 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self.time_usec())
        elif name == "ALTITUDE":
            z = self.est_pos[2]
            m.altitude_send(self.time_usec(), HOME_ALT_M + z, HOME_ALT_M + z, z, z, math.nan, -1.0)
        elif name == "SYSTEM_TIME":
            m.system_time_send(int((self.unix_at_boot + self.t_s) * 1e6), self.time_boot_ms())
        elif name == "AUTOPILOT_VERSION":
            m.autopilot_version_send(CAPABILITIES, (1 << 24) | (15 << 16) | (0 << 8) | 0xFF, 0, 0, 0,
                                     [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 0x5E17)

    def geodetic(self, pos_enu):
        """Flat-earth lat/lon [1e7 deg] and altitude AMSL [m] of a local ENU position."""
        lat = HOME_LAT_DEG + math.degrees(pos_enu[1] / EARTH_RADIUS_M)
        lon = HOME_LON_DEG + math.degrees(pos_enu[0] / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))))
        return int(round(lat * 1e7)), int(round(lon * 1e7)), HOME_ALT_M + pos_enu[2]

    def announce(self):
        for severity, text in self.ap.events:
            self.link.mav.statustext_send(severity, text[:50].encode())
        self.ap.events.clear()
        if self.signing:
            refused = self.link.mav.signing.reject_count
            if refused > self.refused_announced:
                self.link.mav.statustext_send(ap_mod.SEVERITY_WARNING,
                                              f"Signing: {refused} unsigned or bad messages refused".encode())
                self.refused_announced = refused

    # ------------------------------------------------------------------ input

    def _allow_unsigned(self, mav_obj, msg_id):
        return msg_id in UNSIGNED_ALLOWED

    def handle(self, msg):
        kind = msg.get_type()
        handler = getattr(self, "on_" + kind.lower(), None)
        if handler is None:
            return
        target = getattr(msg, "target_system", SYSTEM_ID)
        if target not in (0, SYSTEM_ID):
            return
        try:
            handler(msg)
        except Exception:  # noqa: BLE001 - a message we cannot use must never stop the emulator
            self.link.errors += 1

    def ack(self, msg, command, result):
        self.link.mav.command_ack_send(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def on_command_long(self, msg):
        self.command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                        msg.param5, msg.param6, msg.param7))

    def on_command_int(self, msg):
        self.command(msg, msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                        msg.x, msg.y, msg.z))

    def command(self, msg, cmd, p):
        try:
            self._command(msg, cmd, p)
        except (ValueError, OverflowError):  # e.g. int(nan) where a mode or an id is due
            self.ack(msg, cmd, ap_mod.MAV_RESULT_DENIED)

    def _command(self, msg, cmd, p):
        a, t = self.ap, self.t_s
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            # param2 is NaN from MAVSDK: compare as PX4 does, as a float (NaN is never equal)
            result = a.arm_disarm(t, p[0] > 0.5, force=p[1] == float(ap_mod.FORCE_DISARM_MAGIC))
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            result = a.request_mode(t, px4.mode_from_custom(p[1], p[2])) if int(p[0]) & 1 else \
                ap_mod.MAV_RESULT_UNSUPPORTED
        elif cmd == mav.MAV_CMD_NAV_TAKEOFF:
            result = a.takeoff(t, p[6] - HOME_ALT_M if math.isfinite(p[6]) else math.nan)
        elif cmd == mav.MAV_CMD_NAV_LAND:
            result = a.land(t)
        elif cmd == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            result = a.request_mode(t, "AUTO.RTL")
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self.set_interval(int(p[0]), p[1])
        elif cmd == mav.MAV_CMD_REQUEST_MESSAGE:
            name = MSG_NAMES.get(int(p[0]))
            result = ap_mod.MAV_RESULT_ACCEPTED if name else ap_mod.MAV_RESULT_UNSUPPORTED
            self.ack(msg, cmd, result)
            if name:
                self.send_message(name)
            return
        elif cmd == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.ack(msg, cmd, ap_mod.MAV_RESULT_ACCEPTED)
            self.send_message("AUTOPILOT_VERSION")
            return
        else:
            result = ap_mod.MAV_RESULT_UNSUPPORTED
        self.ack(msg, cmd, result)

    def set_interval(self, msg_id, interval_us):
        name = MSG_NAMES.get(msg_id)
        if name is None or name == "AUTOPILOT_VERSION" or not math.isfinite(interval_us):
            return ap_mod.MAV_RESULT_UNSUPPORTED
        if interval_us < 0:
            self.intervals[name] = 0.0  # -1: stop the stream
        elif interval_us == 0:
            self.intervals[name] = DEFAULT_INTERVALS[name]
        else:
            self.intervals[name] = max(interval_us * 1e-6, MIN_INTERVAL_S)
        self.next_due[name] = self.t_s
        return ap_mod.MAV_RESULT_ACCEPTED

    def on_set_attitude_target(self, msg):
        mask = msg.type_mask
        if mask & ATT_THRUST_IGNORE:  # PX4 does not count it as an offboard signal
            return
        if mask & ATT_THRUST_BODY_SET:  # thrust_body: normalized, along FRD -z (a MAVLink extension field)
            body = getattr(msg, "thrust_body", None)
            if body is None:
                return
            thrust = -body[2]
        else:
            thrust = msg.thrust
        values = list(msg.q) + [msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate, thrust]
        if not all(math.isfinite(v) for v in values):
            return
        thrust = min(max(thrust, 0.0), 1.0)
        rates_flu = frames.frd_to_flu(msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
        if mask & ATT_ATTITUDE_IGNORE:  # body rates
            sp = Setpoint("rates", self.t_s, rates=rates_flu, thrust_norm=thrust)
        else:
            q = frames.quat_ned_frd_to_enu_flu(tuple(msg.q))
            roll, pitch, yaw = frames.quat_to_euler(q)
            sp = Setpoint("attitude", self.t_s, roll=roll, pitch=pitch, yaw=yaw, thrust_norm=thrust,
                          yaw_rate_ff=0.0 if mask & ATT_BODY_YAW_RATE_IGNORE else rates_flu[2])
        self.ap.on_setpoint(sp)

    def on_set_position_target_local_ned(self, msg):
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return
        mask = msg.type_mask
        pos = None if mask & POS_POSITION_IGNORE == POS_POSITION_IGNORE else frames.ned_to_enu(msg.x, msg.y, msg.z)
        vel = None if mask & POS_VELOCITY_IGNORE == POS_VELOCITY_IGNORE else frames.ned_to_enu(msg.vx, msg.vy, msg.vz)
        yaw = None if mask & POS_YAW_IGNORE else frames.yaw_ned_to_enu(msg.yaw)
        if pos is None and vel is None:
            return
        if not all(math.isfinite(v) for v in (pos or ()) + (vel or ())):
            return
        self.ap.on_setpoint(Setpoint("position", self.t_s, pos=pos, vel=vel, yaw=yaw))

    def on_set_actuator_control_target(self, msg):
        if msg.group_mlx != 0:
            return
        c = list(msg.controls[:4])
        if not all(math.isfinite(v) for v in c):
            return
        torque = tuple(min(max(v, -1.0), 1.0) for v in frames.frd_to_flu(c[0], c[1], c[2]))
        self.ap.on_setpoint(Setpoint("torque", self.t_s, torque_norm=torque, thrust_norm=min(max(c[3], 0.0), 1.0)))

    def on_timesync(self, msg):
        if msg.tc1 == 0:
            self.link.mav.timesync_send(int(self.t_s * 1e9), msg.ts1)

    def on_param_request_list(self, msg):
        for i in range(len(self.params.table)):
            self.send_param(i)

    def on_param_request_read(self, msg):
        if msg.param_index >= 0:
            if msg.param_index < len(self.params.table):
                self.send_param(msg.param_index)
            return
        name = _param_name(msg.param_id)
        if name in self.params.index:
            self.send_param(self.params.index[name])

    def on_param_set(self, msg):
        name = _param_name(msg.param_id)
        value = self.params.set(name, msg.param_value)
        if value is None:
            return
        self.apply_param(name)
        self.send_param(self.params.index[name])

    def send_param(self, index):
        p = self.params.table[index]
        self.link.mav.param_value_send(p.name.encode(), px4.encode_value(p.kind, self.params[p.name]),
                                       p.kind, len(self.params.table), index)

    def apply_param(self, name):
        v = self.params[name]
        plant = self.plant
        if name in px4.GAIN_PARAMS:  # the laws hold these dicts: the change is live
            loop, axes, field = px4.GAIN_PARAMS[name]
            for axis in axes:
                getattr(self.ap.ctrl.cfg, loop)[axis][field] = v
        if name == "SIM_WIND_GUST":
            plant.wind.gust_max = v
        elif name in ("SIM_WIND_N", "SIM_WIND_E"):
            north = self.params["SIM_WIND_N"]
            east = self.params["SIM_WIND_E"]
            plant.wind.mean = (east, north, plant.wind.mean[2])
        elif name == "SIM_GPS_NOISE":
            plant.gps.cfg = dataclasses.replace(plant.gps.cfg, noise_std_m=v)
        elif name == "SIM_LOSS_PCT":
            self.link.loss = v / 100.0
        elif name == "SIM_LATENCY_MS":
            self.link.latency_s = v / 1000.0 / self.speed
        elif name == "MAV_1_RATE":
            self.update_rate_mult()


def _param_name(raw):
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]
