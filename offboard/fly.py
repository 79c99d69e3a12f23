"""`offboard fly`: the companion flies the mission over MAVLink, fails safe, and logs.

The loop runs on telemetry and the autopilot's own timestamps: the position loop on each
LOCAL_POSITION_NED (50 Hz), the attitude loop (rates and torque interfaces) on each
ATTITUDE (250 Hz), so it flies the emulator at --speed K unchanged. Frames are NED/FRD on
the wire and ENU/FLU inside; offboard.frames converts, here and nowhere else.

Sequence: connect, request streams, check GPS fix, home and position, stream setpoints
for a second, OFFBOARD (confirmed by the heartbeat), arm, take off under our own
controller to the trajectory's first point, settle, track for duration_s, return to the
start point, land (PX4's land mode), confirm disarm. A vehicle found armed and hovering in
POSCTL, ALTCTL or AUTO.LOITER (a pilot's manual take-off, as PX4 users engage OFFBOARD) is
taken over where it is: the setpoint streamed before OFFBOARD holds it level at the hover
thrust, no arming, and the take-off phase is the ramp from there to the first point. The
phases and their references are offboard.mission's (a pure state machine on the
autopilot's timestamps); this module is the link around it: setpoint encoding, fail-safes,
log and statistics. Wall time is read through one injected clock (Flight's `clock`,
time.monotonic by default), so that a test can drive it.

Exit codes: 0 completed, 1 failed (link or autopilot), 2 bad input, 3 aborted (a
failsafe of ours, a mode taken away, a signal: the vehicle was handed to the autopilot).
"""
import collections
import math
import signal
import statistics
import sys
import time
import traceback
from pathlib import Path

from offboard import frames, lag, margins, metrics, px4
from offboard.config import ConfigError
from offboard.controllers import AUTHORITY_BOUNDS, AttitudeTarget, controller_for
from offboard.display import StatusDisplay, say
from offboard.floatmath import wrap_pi
from offboard.link import Link, LinkError, mav
from offboard.logfile import CsvLogWriter, strict_json
from offboard.mission import (ATTITUDE_RATE_HZ, AUTOPILOT_CONTROLLER, POSITION_RATE_HZ, POSITION_RATE_SETPOINTS,
                              Mission, stream_rates)
from offboard.px4 import MAIN_AUTO as PX4_MAIN_AUTO, MAIN_OFFBOARD as PX4_MAIN_OFFBOARD, \
    MAIN_POSCTL as PX4_MAIN_POSCTL, SUB_AUTO_LOITER as PX4_AUTO_LOITER, split_custom_mode
from offboard.trajectory import Trajectory

EXIT_COMPLETED, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_ABORTED = 0, 1, 2, 3
POSITION_LOST_S = 0.5
TIMESYNC_PERIOD_MS = 500        # how often the link's delay is measured (autopilot clock)
LINK_DELAY_SAMPLES = 9          # its median over the last few
LINK_DELAY_MAX_S = 0.25         # beyond this, a link too slow to fly offboard on; not predicted further
LINK_REPLIES_MIN = 3  # the link's delay judged on the median of at least this many (the first can be late)
TRACK_MOTION_ROWS = 60_000  # the last 10 min at 100 Hz: enough for the position's lag, bounded
AUTOPILOT_LOST_S = 0.5
# `rates` and `torque`: the companion closes the attitude loop on ATTITUDE (250 Hz); without
# it for this long its last command would be flown on, PX4's offboard timeout being longer
ATTITUDE_LOST_S = 0.1
# What no multicopter's telemetry says, left out as a glitch (finite values only pass those
# bounds): a velocity that steps by more than this plus 4 g over its sample's interval (one
# sample 20 m/s off had the position loop ask the tilt limit); body rates beyond a gyro's
# 2000 deg/s; a specific force beyond 4 g on any axis (HIGHRES_IMU is PX4's filtered one; 500
# m/s^2 in one sample moved the accelerometer aid's disturbance to the tilt limit)
VELOCITY_STEP_MAX_M_S = 2.0
ACCEL_MAX_M_S2 = 40.0
RATE_MAX_RAD_S = 35.0
ANGLE_SLACK = 1e-3       # rad: an angle at its range's end, rounded
STATUSTEXT_KEPT = 100    # the autopilot's last messages (a flood must not grow without bound)
MODE_BEATS_TO_LEAVE = 2  # heartbeats in another mode before the flight gives OFFBOARD up: one may be a glitch
ATTITUDE_TARGET_STALE_S = 0.5  # `position`: an autopilot attitude target older than this is not logged as the reference
# `rates` and `torque`: roll and pitch swinging about the companion's attitude target by more
# than this rms over the last ATTITUDE_SWING_WINDOW_S of the autopilot's clock: its attitude
# loop has no margin left on this vehicle or link, and the vehicle goes to the autopilot's
# hold. Not in `attitude`, where PX4 closes that loop and a swinging target is the position
# loop's (real PX4 SIH told a delay 0.2 s long: 0.40 rad, and 0.18 m of error). 42 flights against
# sitl-plant (2026-12-24): every one that flew, on plants from the model to a real 450
# frame's arms with 60 ms motors, 1.3 times the mass and inertia, a 5 Hz GPS or 30 ms of link,
# stayed at or below 0.28 rad; every one that shook (`rates` on that frame over 10-30 ms of
# link) swung 0.5-1.2 rad and flew on, rolling up to 1.5 rad, to the geofence or to 1-2.6 m
# of error.
ATTITUDE_SWING_WINDOW_S = 2.0
ATTITUDE_SWING_RMS_MAX_RAD = 0.4
GEOFENCE_ALT_MIN_M = 1.0  # once at the start point, below this is a breach
HOVER_REFINE_MIN_ALT_M = 0.5  # on the ground the observer sees the ground, not the thrust
LOG_COLUMNS = ("t", "phase", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
               "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n", "thrust_norm")


class Aborted(Exception):
    """Hand the vehicle to the autopilot and exit 3; the message says why. land: ask the
    autopilot to land too (geofence, signal), else it holds (PX4 decides from there)."""

    def __init__(self, why, land=False):
        super().__init__(why)
        self.land = land


class AttitudeSwing:
    """The rms [rad] of roll and pitch about their targets over the last window_s of the
    samples' own clock, from running sums over the samples in the window."""

    def __init__(self, window_s):
        self.window_s = window_s
        self._samples = collections.deque()  # (t_s, squared error)
        self._sum_sq = 0.0

    def add(self, t_s, roll_error_rad, pitch_error_rad):
        """One sample; returns the rms over the window once the samples span it (else 0). A
        non-finite error or a sample not newer than the last is left out."""
        e_roll, e_pitch = wrap_pi(roll_error_rad), wrap_pi(pitch_error_rad)
        sq = e_roll * e_roll + e_pitch * e_pitch
        samples = self._samples
        if math.isfinite(sq) and math.isfinite(t_s) and (not samples or t_s > samples[-1][0]):
            samples.append((t_s, sq))
            self._sum_sq += sq
            while t_s - samples[0][0] > self.window_s:
                self._sum_sq -= samples.popleft()[1]
        if not samples or samples[-1][0] - samples[0][0] < self.window_s - 0.1:
            return 0.0
        return math.sqrt(max(self._sum_sq, 0.0) / len(samples))


class Telemetry:
    """The latest state the autopilot reported, ENU/FLU, with its timestamps (the autopilot's)
    and when they arrived (the `clock`'s, wall time)."""

    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.pos = self.vel = None
        self.pos_time_ms = None
        self.pos_wall = None
        self.rx_wall = None
        self.att = (0.0, 0.0, 0.0)
        self.rate = (0.0, 0.0, 0.0)
        self.att_time_ms = None
        self.att_wall = None
        self.att_target = None            # the autopilot's own attitude target (roll, pitch, yaw ENU/FLU)
        self.att_target_thrust_norm = None
        self.att_target_time_ms = None
        self.specific_force = None          # the accelerometer's (HIGHRES_IMU), FLU [m/s^2]
        self.specific_force_time_ms = None
        self.main_mode = self.sub_mode = None
        self.armed = False
        self.heartbeat_wall = None
        self.any_wall = None
        self.landed_state = 0
        self.gps_fix = 0
        self.home = None
        self.statustext = collections.deque(maxlen=STATUSTEXT_KEPT)
        self.link_delays_s = collections.deque(maxlen=LINK_DELAY_SAMPLES)  # sample -> setpoint arrival
        self.mode_beats = 0  # heartbeats in a row in the mode of the last
        # (system, component) of the autopilot once its heartbeat has been heard (Flight.prepare):
        # another system's or component's messages are not the vehicle's
        self.source = None

    def update(self, msg):
        kind = msg.get_type()
        now = self.clock()  # when it arrived: one reading for all it sets
        if self.source is not None and (msg.get_srcSystem(), msg.get_srcComponent()) != self.source:
            return None
        if msg.get_srcComponent() == 1:
            self.any_wall = now
        if kind == "LOCAL_POSITION_NED":
            values = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
            vel = frames.ned_to_enu(msg.vx, msg.vy, msg.vz)
            # bad input never becomes a setpoint
            if all(map(math.isfinite, values)) and self._plausible_position(msg.time_boot_ms, vel, now):
                self.pos = frames.ned_to_enu(msg.x, msg.y, msg.z)
                self.vel = vel
                self.pos_time_ms = msg.time_boot_ms
                self.pos_wall = now
                self.rx_wall = getattr(msg, "rx_wall", self.pos_wall)
                return "position"
        elif kind == "ATTITUDE":
            values = (msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed)
            if all(map(math.isfinite, values)) and _plausible_attitude(values):
                self.att = frames.euler_ned_frd_to_enu_flu(msg.roll, msg.pitch, msg.yaw)
                self.rate = frames.frd_to_flu(msg.rollspeed, msg.pitchspeed, msg.yawspeed)
                self.att_time_ms = msg.time_boot_ms
                self.att_wall = now
                rx_wall = getattr(msg, "rx_wall", None)
                self.rx_wall = now if rx_wall is None else rx_wall
                return "attitude"
        elif kind == "HIGHRES_IMU" and msg.get_srcComponent() == 1:
            values = (msg.xacc, msg.yacc, msg.zacc)
            # finite, and on the autopilot's boot clock as ATTITUDE is (not a UNIX-epoch stamp)
            if all(map(math.isfinite, values)) and max(map(abs, values)) <= ACCEL_MAX_M_S2 \
                    and self.att_time_ms is not None and abs(msg.time_usec / 1000.0 - self.att_time_ms) < 500.0:
                self.specific_force = frames.frd_to_flu(*values)
                self.specific_force_time_ms = msg.time_usec / 1000.0  # since boot, as PX4 stamps it
                return "accel"
        elif kind == "ATTITUDE_TARGET" and msg.get_srcComponent() == 1:
            values = (*msg.q, msg.thrust)
            if not msg.type_mask & px4.ATT_ATTITUDE_IGNORE and all(map(math.isfinite, values)):
                self.att_target = frames.quat_to_euler(frames.quat_ned_frd_to_enu_flu(tuple(msg.q)))
                self.att_target_thrust_norm = msg.thrust
                self.att_target_time_ms = msg.time_boot_ms
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.autopilot != mav.MAV_AUTOPILOT_INVALID:
            mode = split_custom_mode(msg.custom_mode)
            self.mode_beats = self.mode_beats + 1 if mode == (self.main_mode, self.sub_mode) else 1
            self.main_mode, self.sub_mode = mode
            self.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
            self.heartbeat_wall = now
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
        elif kind == "GPS_RAW_INT":
            self.gps_fix = msg.fix_type
        elif kind == "HOME_POSITION":
            self.home = (msg.latitude, msg.longitude, msg.altitude)
        elif kind == "STATUSTEXT":
            self.statustext.append(msg.text)
        elif kind == "TIMESYNC" and msg.get_srcComponent() == 1 and msg.tc1 != 0:
            # our request carried a position sample's timestamp (ts1) right after the setpoint
            # it made; the autopilot's reply says when that request arrived (tc1), on its clock
            delay_s = (msg.tc1 - msg.ts1) / 1e9
            if 0.0 <= delay_s < 1.0:
                self.link_delays_s.append(delay_s)
                return "timesync"
        return None

    def _plausible_position(self, t_ms, vel, now):
        """A position sample of time t_ms stamped no later than POSITION_LOST_S past the
        attitude's clock while that streams (a stamp an hour ahead had the mission jump to its
        end and every later sample dropped as old), whose velocity vel (ENU) steps from the
        last by no more than VELOCITY_STEP_MAX_M_S plus ACCEL_MAX_M_S2 over their interval."""
        attitude_streams = self.att_wall is not None and now - self.att_wall <= POSITION_LOST_S
        if attitude_streams and t_ms - self.att_time_ms > POSITION_LOST_S * 1000.0:
            return False
        if self.vel is None or self.pos_time_ms is None or t_ms <= self.pos_time_ms:
            return True  # the first, or an old one that on_position leaves out itself
        step_max = VELOCITY_STEP_MAX_M_S + ACCEL_MAX_M_S2 * (t_ms - self.pos_time_ms) / 1000.0
        return max(abs(a - b) for a, b in zip(vel, self.vel)) <= step_max


def _plausible_attitude(values):
    """ATTITUDE's (roll, pitch, yaw, and their body rates) within MAVLink's own ranges (roll,
    yaw: +-pi; pitch: +-pi/2) and a gyro's (RATE_MAX_RAD_S)."""
    roll, pitch, yaw = values[:3]
    return (abs(roll) <= math.pi + ANGLE_SLACK and abs(pitch) <= 0.5 * math.pi + ANGLE_SLACK
            and abs(yaw) <= math.pi + ANGLE_SLACK and max(map(abs, values[3:])) <= RATE_MAX_RAD_S)


class Geofence:
    def __init__(self, center_m, radius_m, alt_min_m, alt_max_m):
        self.center, self.radius, self.alt_min, self.alt_max = center_m, radius_m, alt_min_m, alt_max_m

    def breach(self, pos, airborne):
        dx, dy = pos[0] - self.center[0], pos[1] - self.center[1]
        if math.hypot(dx, dy) > self.radius:
            return f"geofence: {math.hypot(dx, dy):.1f} m from the start, limit {self.radius:g} m"
        if pos[2] > self.alt_max:
            return f"geofence: altitude {pos[2]:.1f} m above {self.alt_max:g} m"
        if airborne and pos[2] < self.alt_min:
            return f"geofence: altitude {pos[2]:.1f} m below {self.alt_min:g} m"
        return None


def files_beside_log(log_path):
    """(the .tlog, the .stats.json) fly writes beside its CSV log (cli checks them before)."""
    log_path = Path(log_path)
    return log_path.with_suffix(".tlog"), log_path.with_suffix(".stats.json")


def geofence_for(start_point, args):
    """The mission's geofence: about its start point, by fly's arguments."""
    return Geofence(start_point, args.geofence_radius_m, GEOFENCE_ALT_MIN_M, args.geofence_alt_max_m)


def track_outside_fence(trajectory, duration_s, fence, step_s=0.05):
    """Where the track's reference leaves the geofence, as one line, or None: judged before
    the link opens, so that a trajectory the fence would abort in flight (or a start above
    its ceiling, which the take-off would climb towards) is refused on the ground."""
    for k in range(int(duration_s / step_s) + 2):
        t = min(k * step_s, duration_s)
        breach = fence.breach(trajectory.command_at(t)[0], airborne=True)
        if breach:
            return (f"the trajectory leaves the geofence {t:.2f} s into the track ({breach}): move it, or set "
                    f"--geofence-radius-m / --geofence-alt-max-m")
    return None


class AutopilotCascade:
    """The controller of a `--setpoint position` flight: the autopilot's own cascade tracks
    the mission's reference, the companion computes nothing. What Flight uses of a controller
    (offboard.controllers.CascadeController) with nothing in it: no state to reset, no
    prediction, no internals for the log."""
    name = AUTOPILOT_CONTROLLER

    def __init__(self):
        self.actuation_delay_s = 0.0  # measured (stats) but not predicted over: nothing here predicts
        self.adapt_thrust = False

    def reset(self, pos, vel, att):
        pass

    def observe_attitude(self, att, t_s):
        pass

    def observe_specific_force(self, f, att, t_s):
        pass

    def internals(self):
        return {}


class Flight:
    """The mission flown over a link: the phases and references of offboard.mission, the
    setpoints encoded and sent, the fail-safes, the log and the statistics.

    clock: wall time [s], read wherever the flight needs it (link timeouts, telemetry
    arrival, latency, the display); time.monotonic by default. The loops themselves run on
    the autopilot's timestamps."""

    def __init__(self, args, scenario, controller_cfg, link, log_writer, clock=time.monotonic):
        self.args = args
        self.scenario = scenario
        self.cfg = controller_cfg
        self.link = link
        self.log = log_writer
        self.clock = clock
        self.tel = Telemetry(clock)
        self.traj = Trajectory(scenario.trajectory)
        self.mission = Mission(self.traj, scenario.duration_s, args.settle_s, args.transit_speed_m_s)
        self.yaw_ref = self.mission.yaw
        v = scenario.vehicle
        self.mass_kg = v.mass_kg
        self.weight_n = v.hover_thrust_n
        self.torque_max = v.torque_max_nm  # the torque of one normalized unit (PX4's torque setpoints)
        self.position_setpoint = args.setpoint == "position"  # the autopilot's cascade flies the reference
        self.ctrl = AutopilotCascade() if self.position_setpoint else controller_for(
            controller_cfg, scenario, 1.0 / POSITION_RATE_HZ, 1.0 / ATTITUDE_RATE_HZ)
        self.hover_thrust = None
        self.rate_per_torque = None  # `rates`: rate setpoint offset per N m [rad/s per N m], set in prepare
        self.last_pos_ms = None
        self.last_timesync_ms = None
        # `torque`: the attitude loop's margin over the link, by its round trip
        self.torque_link_margin = margins.link_margin(controller_cfg, v, 1.0 / ATTITUDE_RATE_HZ) \
            if args.setpoint == "torque" and controller_cfg.attitude is not None else None
        self.attitude_swing = AttitudeSwing(ATTITUDE_SWING_WINDOW_S)
        self.start_pos = None
        self.in_the_air = False  # found armed and hovering in a hold mode: taken over there (prepare)
        self.thrust_norm = 0.0
        self.latencies_ms = []
        self.setpoints_sent = 0
        self.attitude_samples = 0
        self.intervals_ms = []
        self.arrivals = []
        self.stop_requested = 0
        self.errors = {a: [] for a in ("x", "y", "z")}
        # (t, x, y, roll, pitch, yaw, thrust) of the track's samples: how late the position is (offboard.lag)
        self.track_motion = collections.deque(maxlen=TRACK_MOTION_ROWS)
        self.error_now_m = self.error_worst_m = None  # |reference - position|, worst over track
        self.display = None  # offboard.display.StatusDisplay, set by fly()
        self.start_point = self.mission.start_point  # where the mission climbs to and returns to
        self.fence = geofence_for(self.start_point, args)

    @property
    def phase(self):
        return self.mission.phase

    @phase.setter
    def phase(self, phase):  # "land": the autopilot lands the vehicle, the mission is over
        self.mission.phase = phase

    @property
    def position_delay_told_s(self):
        """The measurement delay the companion's laws compensate, as the scenario tells it;
        None where the autopilot flies the position."""
        return None if self.position_setpoint else self.scenario.estimator.position_delay_s

    @property
    def track_start_ms(self):
        return self.mission.track_start_ms

    # ------------------------------------------------------------------ helpers

    def pump(self, timeout_s):
        """Receive one message (bounded) and update the telemetry; returns what it was."""
        self.link.heartbeat(self.clock())
        msg = self.link.recv(timeout_s)
        if msg is None:
            return None
        return self.tel.update(msg)

    def wait_for(self, what, predicate, timeout_s):
        deadline = self.clock() + timeout_s
        while self.clock() < deadline:
            self.pump(0.05)
            self._check_autopilot_alive()
            if predicate():
                return
        raise LinkError(f"timed out after {timeout_s:g} s waiting for {what}")

    def _check_autopilot_alive(self):
        """Link or autopilot gone: nothing at all from it for AUTOPILOT_LOST_S (it streams at
        50 Hz and more), or no heartbeat for three of its periods."""
        now = self.clock()
        last, hb = self.tel.any_wall, self.tel.heartbeat_wall
        if last is not None and now - last > AUTOPILOT_LOST_S:
            raise LinkError(f"autopilot lost: no message from it for {AUTOPILOT_LOST_S:g} s")
        if hb is not None and now - hb > 3.0:
            raise LinkError("autopilot heartbeat lost for more than 3 s")

    def _position_lost(self, now):
        """No position sample for POSITION_LOST_S by the autopilot's clock (read off its
        attitude stream, so that it holds at any emulator speed), or of wall time."""
        tel = self.tel
        if tel.pos_wall is None:
            return False
        if tel.att_time_ms is not None and tel.att_time_ms - tel.pos_time_ms > POSITION_LOST_S * 1000.0:
            return True
        return now - tel.pos_wall > POSITION_LOST_S

    def _clock_went_back(self):
        """A position sample stamped more than POSITION_LOST_S before the last one flown: the
        autopilot's clock went back (a reboot), and every later sample would be left out as old
        (on_position) while the autopilot flew the last setpoint on to its own timeout."""
        last, t_ms = self.last_pos_ms, self.tel.pos_time_ms
        return last is not None and t_ms is not None and t_ms < last - POSITION_LOST_S * 1000.0

    def _attitude_lost(self):
        """`rates`/`torque`: no attitude sample for ATTITUDE_LOST_S of the autopilot's clock
        (read off its position stream; the streams both gone is the autopilot lost)."""
        tel = self.tel
        return (self.args.setpoint not in POSITION_RATE_SETPOINTS and tel.att_time_ms is not None
                and tel.pos_time_ms is not None and tel.pos_time_ms - tel.att_time_ms > ATTITUDE_LOST_S * 1000.0)

    def in_offboard(self):
        return self.tel.main_mode == PX4_MAIN_OFFBOARD

    def set_mode(self, main, sub=0, **request):
        """DO_SET_MODE to PX4's custom mode; request: Link.command's timeout_s, retries, on_message."""
        request.setdefault("on_message", self.tel.update)
        return self.link.command(mav.MAV_CMD_DO_SET_MODE, (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub), **request)

    # ------------------------------------------------------------------ preparation

    def prepare(self):
        link, tel = self.link, self.tel
        link.wait_autopilot(10.0, on_message=tel.update)
        tel.source = (link.target_system, link.target_component)  # from here on the autopilot's messages alone
        for name, rate in stream_rates(self.args.setpoint, self.scenario.estimator.accel_aided).items():
            link.set_message_rate(name, rate, on_message=tel.update)
        result = link.command(mav.MAV_CMD_REQUEST_MESSAGE, (mav.MAVLINK_MSG_ID_HOME_POSITION,), on_message=tel.update)
        if result != mav.MAV_RESULT_ACCEPTED:
            raise LinkError(f"the autopilot refused to send HOME_POSITION (MAV_RESULT {result})")
        self.hover_thrust = float(link.read_param("MPC_THR_HOVER", on_message=tel.update))
        if not 0.05 < self.hover_thrust < 0.95:
            raise LinkError(f"MPC_THR_HOVER = {self.hover_thrust:g} is not a usable hover thrust")
        if self.args.setpoint == "rates":
            # w_sp = w + tau alpha = w + (tau / I) torque: the division once, not per attitude sample
            self.rate_per_torque = tuple(tau / i for tau, i in
                                         zip(self._rate_loop_time_constants(), self.scenario.vehicle.inertia_kg_m2))
        self.wait_for("a 3D GPS fix, home and a valid position",
                      lambda: tel.gps_fix >= 3 and tel.home is not None and tel.pos is not None, 15.0)
        if tel.armed:  # on the ground the setpoint before OFFBOARD is zero thrust: not in the air
            self.wait_for("the landed state (EXTENDED_SYS_STATE)",
                          lambda: tel.landed_state != mav.MAV_LANDED_STATE_UNDEFINED, 2.0)
            start, why_not = px4.fly_start(tel.armed, tel.landed_state, tel.main_mode, tel.sub_mode)
            if start is None:
                raise LinkError(f"the vehicle is {why_not}; land it first, or hold it in the air")
            if start == "air" and self.args.no_arm:
                raise LinkError("--no-arm rehearses on the ground, and the vehicle is in the air")
            self.in_the_air = start == "air"
            if self.in_the_air:
                say(f"offboard fly: the vehicle is in the air in {px4.mode_name(tel.main_mode, tel.sub_mode)}: "
                    "taking it over where it is (no take-off)")

    def _rate_loop_time_constants(self):
        """`rates`: the autopilot's rate loop time constants from its own gains (MC_*RATE_P
        and _K), so that an angular acceleration demand becomes the rate setpoint that makes
        it on this autopilot (VehicleConfig.rate_loop_time_constants_s)."""
        gains = {}
        for name in px4.RATE_GAIN_PARAMS:
            value = float(self.link.read_param(name, on_message=self.tel.update))
            if not (math.isfinite(value) and value > 0.0):
                raise LinkError(f"{name} = {value:g}: the rates interface needs a positive rate gain")
            gains[name] = value
        return self.scenario.vehicle.rate_loop_time_constants_s([gains[f"MC_{a}RATE_P"] for a in px4.PARAM_AXES],
                                                                 [gains[f"MC_{a}RATE_K"] for a in px4.PARAM_AXES])

    def arm_into_offboard(self):
        """Stream setpoints for a second, switch to OFFBOARD, confirm it, arm, confirm it (in
        the air: armed already). Returns whether the vehicle is armed for the flight."""
        tel = self.tel
        t_end = self.clock() + 1.2
        while self.clock() < t_end:
            if self.pump(0.05) == "position":
                self._send_idle()
        for attempt in range(3):
            result = self.set_mode(PX4_MAIN_OFFBOARD, timeout_s=0.5, retries=4, on_message=self._keep_streaming)
            if result == mav.MAV_RESULT_ACCEPTED:
                try:
                    self._stream_until(lambda: self.in_offboard(), 3.0, "the heartbeat to show OFFBOARD")
                    break
                except LinkError:
                    continue
        else:
            raise LinkError("the autopilot did not enter OFFBOARD after 3 tries")
        if self.in_the_air:
            return True
        if self.args.no_arm:
            return False
        result = self.link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), timeout_s=0.5, retries=4,
                                   on_message=self._keep_streaming)
        if result != mav.MAV_RESULT_ACCEPTED:
            raise LinkError(f"arming refused (MAV_RESULT {result}): {' / '.join(list(tel.statustext)[-2:])}")
        self._stream_until(lambda: tel.armed, 3.0, "the heartbeat to show armed")
        return True

    def _stream_until(self, predicate, timeout_s, what):
        deadline = self.clock() + timeout_s
        while self.clock() < deadline:
            if self.pump(0.05) == "position":
                self._send_idle()
            if predicate():
                return
        raise LinkError(f"timed out after {timeout_s:g} s waiting for {what}")

    def _keep_streaming(self, msg):
        """While waiting for an ack before take-off: telemetry, and the setpoint stream kept
        alive (PX4 drops OFFBOARD after 0.5 s without setpoints)."""
        if self.tel.update(msg) == "position":
            self._send_idle()

    def _send_idle(self):
        """Before take-off: level at zero thrust, or in `position` the current position held
        (as PX4 users stream before OFFBOARD), at the mission's yaw. In the air: level at the
        hover thrust (MPC_THR_HOVER) and the heading it has, or in `position` where it is,
        until the controllers fly it, a moment after OFFBOARD."""
        tel = self.tel
        yaw = tel.att[2] if self.in_the_air else self.yaw_ref
        if self.position_setpoint:
            self.link.send_position(tel.pos_time_ms or 0, frames.enu_to_ned(*tel.pos), frames.yaw_enu_to_ned(yaw))
            return
        q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(0.0, 0.0, yaw))
        self.link.send_attitude(tel.pos_time_ms or 0, q, self.hover_thrust if self.in_the_air else 0.0)

    # ------------------------------------------------------------------ the flight

    def run(self):
        """Fly from armed on the ground (or hovering: in_the_air) to landed and disarmed."""
        tel = self.tel
        self.start_pos = tel.pos
        self.ctrl.reset(tel.pos, tel.vel, tel.att)
        self.mission.start(tel.pos_time_ms, tel.pos)
        for text in (f"controller {self.ctrl.name}", f"scenario {self.scenario.name}", f"phase {self.phase}"):
            self.link.send_statustext(f"offboard: {text}")  # the tlog names the flight and its phases
        while not self.mission.done:
            kind = self.pump(0.1)
            now = self.clock()
            self._check_autopilot_alive()
            if self._clock_went_back():
                raise Aborted(f"the autopilot's clock went back {(self.last_pos_ms - tel.pos_time_ms) / 1000.0:.1f} s "
                              "(a reboot?)")
            if self._position_lost(now):
                raise Aborted(f"position telemetry lost for more than {POSITION_LOST_S:g} s")
            if self._attitude_lost():
                raise Aborted(f"attitude telemetry lost for more than {ATTITUDE_LOST_S:g} s: --setpoint "
                              f"{self.args.setpoint} flies the companion's attitude loop on it")
            if not self.in_offboard() and tel.mode_beats >= MODE_BEATS_TO_LEAVE:
                raise Aborted(f"the autopilot left OFFBOARD (mode {tel.main_mode}/{tel.sub_mode}): not fighting for it")
            if self.stop_requested:
                raise Aborted("stopped by a signal: landing", land=True)
            if kind == "position":
                self.on_position(now)
            elif kind == "accel":  # the accelerometer: how the disturbance moved (estimator.accel_aided)
                self.ctrl.observe_specific_force(tel.specific_force, tel.att, tel.specific_force_time_ms / 1000.0)
            elif kind == "timesync":  # the link's delay, into the prediction horizon
                round_trip_s = statistics.median(tel.link_delays_s)
                judged = len(tel.link_delays_s) >= LINK_REPLIES_MIN
                if judged and round_trip_s > LINK_DELAY_MAX_S:
                    raise Aborted(f"the link's round trip is {1000.0 * round_trip_s:.0f} ms (at most "
                                  f"{1000.0 * LINK_DELAY_MAX_S:.0f}): too slow to fly offboard on")
                self.ctrl.actuation_delay_s = min(round_trip_s, LINK_DELAY_MAX_S)
                if judged and self.torque_link_margin is not None:
                    self._check_torque_link()
            elif kind == "attitude":
                if self.args.setpoint in POSITION_RATE_SETPOINTS:  # the autopilot flies it; the history hears it
                    self.ctrl.observe_attitude(tel.att, tel.att_time_ms / 1000.0)
                else:  # the companion's attitude loop
                    self._check_attitude_swing()
                    self.on_attitude()
            if self.display is not None:
                self.display.update(self, now)

    def _check_torque_link(self):
        """`torque`: abort (landing) when the link's round trip leaves the attitude loop less
        than margins.TORQUE_LINK_MARGIN_MIN_DEG of phase margin on the vehicle's model."""
        round_trip_s = self.ctrl.actuation_delay_s
        margin = self.torque_link_margin(round_trip_s)
        if margin < margins.TORQUE_LINK_MARGIN_MIN_DEG:
            raise Aborted(f"--setpoint torque: the link's round trip of {1000.0 * round_trip_s:.0f} ms leaves "
                          f"{self.ctrl.name}'s attitude loop {margin:.0f} deg of phase margin on the model (at "
                          f"least {margins.TORQUE_LINK_MARGIN_MIN_DEG:g}): fly --setpoint attitude or rates, whose inner "
                          f"loops the autopilot closes", land=True)

    def _check_attitude_swing(self):
        """`rates`/`torque`: hand the vehicle to the autopilot's hold when roll and pitch swing
        about the companion's attitude target (ATTITUDE_SWING_RMS_MAX_RAD): an attitude loop
        that lost its margin on this vehicle or link flies on, shaking, to the geofence."""
        tel, target = self.tel, self.ctrl.target
        rms = self.attitude_swing.add(tel.att_time_ms / 1000.0, tel.att[0] - target.roll, tel.att[1] - target.pitch)
        if rms > ATTITUDE_SWING_RMS_MAX_RAD:
            raise Aborted(f"roll and pitch swung {rms:.2f} rad rms about the companion's attitude targets over the "
                          f"last {ATTITUDE_SWING_WINDOW_S:g} s (at most {ATTITUDE_SWING_RMS_MAX_RAD:g}; --setpoint "
                          f"{self.args.setpoint}, the link's round trip {1000.0 * self.ctrl.actuation_delay_s:.0f} ms): "
                          f"the loop is not stable on this vehicle; handed to the autopilot's hold")

    def on_position(self, now):
        tel = self.tel
        t_ms = tel.pos_time_ms
        breach = self.fence.breach(tel.pos, airborne=self.phase in ("settle", "track", "return"))
        if breach:
            raise Aborted(breach, land=True)
        if self.last_pos_ms is not None and t_ms <= self.last_pos_ms:
            return  # a duplicate or out-of-order sample
        self.last_pos_ms = t_ms
        phase = self.phase
        # what flies this sample: its phase's reference at when the command acts (our law
        # predicts to then), with the trajectory's entry; asked before update() moves the phase
        ahead_ms = 0.0 if self.position_setpoint else 1000.0 * self.ctrl.actuation_delay_s
        command = self.mission.reference_at(t_ms + ahead_ms, command=True)
        ref = self.mission.update(t_ms, tel.pos)  # the one logged and scored
        if self.phase != phase:
            self.link.send_statustext(f"offboard: phase {self.phase}")  # the tlog's phases (offboard.logs)
        if self.position_setpoint:
            values = command.pos + command.vel + command.acc + (command.yaw,)
            if not all(map(math.isfinite, values)):
                raise Aborted("non-finite position setpoint (not sent)")
            self.link.send_position(t_ms, frames.enu_to_ned(*command.pos), frames.yaw_enu_to_ned(command.yaw),
                                    frames.enu_to_ned(*command.vel), frames.enu_to_ned(*command.acc))
            self.setpoints_sent += 1
            self.latencies_ms.append((self.clock() - tel.rx_wall) * 1000.0)
            target, self.thrust_norm = self._autopilot_target(t_ms)
        else:
            # the hover thrust and the torque authority refined in the air only (the ground holds the vehicle)
            self.ctrl.adapt_thrust = self.ctrl.adapt_authority = tel.pos[2] > HOVER_REFINE_MIN_ALT_M
            target = self.ctrl.update_position(tel.pos, tel.vel, command, t_ms / 1000.0)  # dt from the timestamps
            self.thrust_norm = self._thrust_norm(target.thrust_n)
        if self.args.setpoint == "attitude":
            # checked before the quaternion, whose normalisation refuses a non-finite one itself
            if not all(map(math.isfinite, (target.roll, target.pitch, target.yaw, target.thrust_n))):
                raise Aborted("non-finite attitude setpoint (not sent)")
            q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(target.roll, target.pitch, target.yaw))
            self.link.send_attitude(t_ms, q, self.thrust_norm)
            self.setpoints_sent += 1
            self.latencies_ms.append((self.clock() - tel.rx_wall) * 1000.0)
        if self.arrivals:
            self.intervals_ms.append((now - self.arrivals[-1][0]) * 1000.0)
        self.arrivals.append((now, t_ms))
        self._send_references(t_ms, ref, target)
        if self.last_timesync_ms is None or t_ms - self.last_timesync_ms >= TIMESYNC_PERIOD_MS:
            self.link.mav.timesync_send(0, t_ms * 1_000_000)  # answered with its arrival time
            self.last_timesync_ms = t_ms
        t_s = t_ms / 1000.0
        row = (t_s, phase) + tel.pos + tel.vel + tel.att + ref.pos + (
            target.roll, target.pitch, target.yaw, target.thrust_n, self.thrust_norm)
        internals = self.ctrl.internals()
        self._log_row(list(row) + [float(v) for v in internals.values()])
        self.error_now_m = math.dist(ref.pos, tel.pos)
        if phase == "track":
            for i, a in enumerate("xyz"):
                self.errors[a].append(ref.pos[i] - tel.pos[i])
            self.track_motion.append((t_s, tel.pos[0], tel.pos[1], *tel.att, target.thrust_n))
            self.error_worst_m = max(self.error_worst_m or 0.0, self.error_now_m)

    def _autopilot_target(self, t_ms):
        """`position`: the autopilot's own attitude target as it last reported it (its cascade
        makes it; the log's attitude reference) and its normalized thrust, that thrust in
        newtons through MPC_THR_HOVER as _thrust_norm converts; NaN when none is fresher than
        ATTITUDE_TARGET_STALE_S by the autopilot's clock."""
        tel = self.tel
        if tel.att_target is None or t_ms - tel.att_target_time_ms > ATTITUDE_TARGET_STALE_S * 1000.0:
            return AttitudeTarget(math.nan, math.nan, math.nan, math.nan), math.nan
        norm = tel.att_target_thrust_norm
        return AttitudeTarget(*tel.att_target, norm / self.hover_thrust * self.weight_n), norm

    def _send_references(self, t_ms, ref, target):
        """This sample's position and attitude references on the link (so into the tlog),
        tagged with its time; a non-finite position reference is not sent, a non-finite
        attitude reference goes as 'attitude ignored' (the CSV row shows NaN for either)."""
        values = ref.pos + ref.vel + ref.acc + (ref.yaw,)
        if all(map(math.isfinite, values)):
            attitude = (target.roll, target.pitch, target.yaw, self.thrust_norm)
            q = frames.quat_enu_flu_to_ned_frd(frames.euler_to_quat(*attitude[:3])) \
                if all(map(math.isfinite, attitude)) else None
            self.link.send_references(t_ms, frames.enu_to_ned(*ref.pos), frames.enu_to_ned(*ref.vel),
                                      frames.enu_to_ned(*ref.acc), frames.yaw_enu_to_ned(ref.yaw), q, self.thrust_norm)

    def on_attitude(self):
        tel = self.tel
        self.attitude_samples += 1
        torque = self.ctrl.update_attitude(tel.att, tel.rate, tel.att_time_ms / 1000.0)
        # checked before the limits: min and max pass a NaN on as the limit (min(1.0, nan) is 1.0)
        if not all(map(math.isfinite, torque)):
            raise Aborted(f"non-finite {'torque' if self.args.setpoint == 'torque' else 'rate'} setpoint (not sent)")
        if self.args.setpoint == "torque":
            norm = frames.flu_to_frd(*(max(-1.0, min(1.0, tq / tm)) for tq, tm in zip(torque, self.torque_max)))
            self.link.send_torque(tel.att_time_ms * 1000, norm, self.thrust_norm)
        else:
            rate_sp = [w + k * tq for w, k, tq in zip(tel.rate, self.rate_per_torque, torque)]
            rates_frd = frames.flu_to_frd(*(max(-4.0, min(4.0, r)) for r in rate_sp))
            self.link.send_rates(tel.att_time_ms, rates_frd, self.thrust_norm)
        self.setpoints_sent += 1
        self.latencies_ms.append((self.clock() - tel.rx_wall) * 1000.0)

    def _thrust_norm(self, thrust_n):
        """Newtons to PX4's normalized thrust through the hover thrust (MPC_THR_HOVER); the
        controller's thrust already carries its in-flight refinement (thrust_scale)."""
        norm = thrust_n / self.weight_n * self.hover_thrust
        return min(max(norm, 0.0), 1.0) if math.isfinite(norm) else self.hover_thrust

    # ------------------------------------------------------------------ the end

    def land(self, timeout_s=90.0):
        """PX4's land mode; wait for the disarm (PX4 disarms after landing), bounded."""
        result = self.link.command(mav.MAV_CMD_NAV_LAND, (), on_message=self.tel.update)
        if result != mav.MAV_RESULT_ACCEPTED:
            raise LinkError(f"land refused (MAV_RESULT {result})")
        deadline = self.clock() + timeout_s
        while self.clock() < deadline:
            kind = self.pump(0.1)
            self._check_autopilot_alive()
            if kind == "position":
                self._log_passive("land")
                self.phase, self.error_now_m = "land", None  # the autopilot lands: no reference of ours
            if self.display is not None:
                self.display.update(self, self.clock())
            if not self.tel.armed:
                return
            if self.stop_requested > 1:
                raise Aborted("second signal: exiting at once")
        raise LinkError(f"not disarmed {timeout_s:g} s after the land command")

    def _log_row(self, values):
        """One row of the CSV log. A log that cannot be written (a full disk) ends there, what
        it holds kept, and the vehicle lands: the flight's record is what it flies for."""
        try:
            self.log.write(values)
        except OSError as exc:
            self.log = _NullWriter()
            raise Aborted(f"the log cannot be written ({exc}): the rows before are kept; landing", land=True) from None

    def _log_passive(self, phase):
        tel = self.tel
        row = (tel.pos_time_ms / 1000.0, phase) + tel.pos + tel.vel + tel.att + self.start_point + (
            math.nan, math.nan, self.yaw_ref, math.nan, math.nan)
        self._log_row(list(row) + [math.nan] * len(self.ctrl.internals()))

    def hand_over(self):
        """Stop sending setpoints and ask the autopilot to hold; bounded to about a second."""
        try:
            if self.tel.armed and self.tel.main_mode == PX4_MAIN_OFFBOARD:
                self.set_mode(PX4_MAIN_AUTO, PX4_AUTO_LOITER, timeout_s=0.3, retries=3)
        except LinkError:
            pass

    def stats(self):
        def pct(values, q):
            if not values:
                return None
            values = sorted(values)
            return values[min(len(values) - 1, int(round(q / 100.0 * (len(values) - 1))))]
        # rate by the autopilot's clock (what the loop runs on, at any --speed); jitter of
        # the wall-clock arrivals around their median interval
        span_s = (self.arrivals[-1][1] - self.arrivals[0][1]) / 1000.0 if len(self.arrivals) > 1 else 0.0
        median = statistics.median(self.intervals_ms) if self.intervals_ms else 0.0
        jitter = [abs(i - median) for i in self.intervals_ms]
        out = {
            "position_samples": len(self.arrivals),
            "loop_rate_hz": (len(self.arrivals) - 1) / span_s if span_s > 0 else None,
            "wall_interval_ms_median": median,
            "jitter_ms_p50": pct(jitter, 50), "jitter_ms_p99": pct(jitter, 99),
            "latency_ms_p50": pct(self.latencies_ms, 50), "latency_ms_p99": pct(self.latencies_ms, 99),
            "setpoint_interface": self.args.setpoint,
            # sample timestamp -> setpoint arrival at the autopilot (TIMESYNC), the horizon added
            "link_delay_ms_median": 1000.0 * statistics.median(self.tel.link_delays_s) if self.tel.link_delays_s else None,
            "setpoints_sent": self.setpoints_sent,
            # the loop's own rate against the rate of the telemetry it runs on
            "setpoints_per_sample": self.setpoints_sent / max(
                self.attitude_samples if self.args.setpoint not in POSITION_RATE_SETPOINTS else len(self.arrivals), 1),
        }
        if all(self.errors[a] for a in "xyz"):
            out["track"] = {a: dict(zip(("e_max", "e_mse"), map(float, metrics.e_max_mse(self.errors[a]))))
                            for a in "xyz"}
        out["position_lag"] = lag.position_lag(*zip(*self.track_motion)) if self.track_motion else None
        out["position_delay_told_s"] = self.position_delay_told_s
        if self.args.setpoint in ("rates", "torque") and self.attitude_samples:  # the companion's attitude law flew
            out["torque_authority"] = dict(zip(("roll", "pitch"), map(float, self.ctrl.authority)))
        return out


def fly(args, scenario, controller_cfg, connect=Link, clock=time.monotonic):
    """Run the whole mission; returns the exit code. Everything logged is kept.

    connect(url, signing_key=, tlog_path=): opens the link (offboard.link.Link; a test may
    hand in another with its methods); clock: the flight's wall clock (Flight's)."""
    traj = Trajectory(scenario.trajectory)
    outside = track_outside_fence(traj, scenario.duration_s, geofence_for(traj.at(0.0)[0], args))
    if outside:
        raise ConfigError(f"{scenario.path}: {outside}")
    log_path = Path(args.log) if args.log else None
    link = connect(args.connect, signing_key=args.signing_key,
                   tlog_path=str(files_beside_log(log_path)[0]) if log_path else None)
    flight = None
    writer = None
    code = EXIT_FAILED

    def on_signal(signum, frame):
        if flight is None:
            raise KeyboardInterrupt
        flight.stop_requested += 1
        if flight.stop_requested > 1:
            raise KeyboardInterrupt
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        flight = Flight(args, scenario, controller_cfg, link, _NullWriter(), clock=clock)
        if log_path:  # the laws' internals (observer states, surfaces) follow DESIGN.md's columns
            flight.ctrl.reset((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            columns = list(LOG_COLUMNS) + list(flight.ctrl.internals())
            told = flight.position_delay_told_s  # so that `report` can say when the position was later
            writer = flight.log = CsvLogWriter(log_path, columns, {
                "controller": flight.ctrl.name, "scenario": scenario.name, "source": "fly",
                "setpoint": args.setpoint, **({} if told is None else {"position_delay_s": f"{told:g}"})})
        flight.display = StatusDisplay()
        flight.prepare()
        if not flight.arm_into_offboard():
            flight.set_mode(PX4_MAIN_POSCTL)  # --no-arm: back to POSCTL, as we found it
            say("offboard fly: rehearsal done (--no-arm): link, streams, checks and OFFBOARD all good")
            return EXIT_COMPLETED
        try:
            flight.run()
            flight.land()
            code = EXIT_COMPLETED
        except Aborted as exc:
            code = EXIT_ABORTED
            _abort(flight, str(exc), exc.land)
        return code
    except LinkError as exc:
        say(f"offboard fly: failed: {exc}")
        return EXIT_FAILED
    except KeyboardInterrupt:
        say("offboard fly: interrupted twice, exiting at once")
        return EXIT_ABORTED
    except Exception as exc:  # a fault of ours (or of the log's disk): the vehicle first, then the report
        why = f"{type(exc).__name__}: {exc}"
        if flight is not None and flight.tel.armed:
            _abort(flight, why, land=True)
        else:
            say(f"offboard fly: failed: {why}")
        say("".join(traceback.format_exception(exc)).rstrip(), sys.stderr)
        return EXIT_FAILED
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if writer is not None:
            try:
                writer.close()
            except OSError as exc:
                say(f"offboard fly: the log {log_path} did not close: {exc}", sys.stderr)
        link.close()
        if flight is not None and log_path:
            stats = flight.stats()
            stats_path = files_beside_log(log_path)[1]
            try:
                stats_path.write_text(strict_json(stats, indent=2))
            except OSError as exc:  # the figures are printed below all the same
                say(f"offboard fly: the stats {stats_path} were not written: {exc}", sys.stderr)
            _print_stats(stats)


def _abort(flight, why, land):
    """Hand the vehicle to the autopilot, saying why, and have it land if `land` (bounded:
    Flight.land's own limits)."""
    if flight.display is not None:
        flight.display.detach()
    say(f"offboard fly: aborted: {why}")
    flight.hand_over()
    if land and flight.tel.armed:
        try:
            flight.land()
        except Exception as exc:  # the land command went first: the autopilot lands whatever broke here
            say(f"offboard fly: landing not confirmed: {exc}")


def _print_stats(s):
    def f(v, unit):
        return "n/a" if v is None else f"{v:.3f}{unit}"
    say(f"loop: {s['position_samples']} position samples at {f(s['loop_rate_hz'], ' Hz')}, "
        f"jitter p50 {f(s['jitter_ms_p50'], ' ms')} p99 {f(s['jitter_ms_p99'], ' ms')}, "
        f"telemetry-to-setpoint latency p50 {f(s['latency_ms_p50'], ' ms')} p99 {f(s['latency_ms_p99'], ' ms')}")
    if "track" in s:
        say("track: " + ", ".join(f"{a} e_max {v['e_max']:.4f} e_mse {v['e_mse']:.4f} m" for a, v in s["track"].items()))
    if s.get("position_lag"):
        say(lag.describe(s["position_lag"], s["position_delay_told_s"]))
    if s.get("torque_authority"):
        say(describe_authority(s["torque_authority"], s["setpoint_interface"]))


def describe_authority(authority, setpoint):
    """One line on the torque authority the flight read (controllers.refined_authority), and
    what it means where a bound held it: the vehicle file's arms, inertia or thrust curve
    are not the vehicle's, or in `rates` the link is slow (the autopilot's rate loop answers
    a setpoint made for a rate the vehicle has since left: the model itself reads 1.00 on a
    plain link, 0.75 / 0.64 / 0.55 at 10 / 20 / 30 ms each way against sitl-plant)."""
    text = ("torque authority read: " + ", ".join(f"{axis} {value:.2f}" for axis, value in authority.items())
            + " of the model's angular acceleration")
    low, high = AUTHORITY_BOUNDS
    bound = [axis for axis, value in authority.items() if not low * 1.01 < value < high * 0.99]
    if bound:
        cause = "the vehicle file's arm_length_m, inertia or thrust_coeff is not this vehicle's"
        if setpoint == "rates":
            cause += ", or the link is slow for the rates interface (try --setpoint attitude)"
        text += f" ({' and '.join(bound)} at the bound of {low:g}-{high:g}: {cause}, and the laws fly it with less margin)"
    return text


class _NullWriter:
    def write(self, values):
        pass

    def close(self):
        pass
