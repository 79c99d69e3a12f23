"""The mission, as a pure state machine, and its loop rates and the telemetry they need.

`Mission` takes the autopilot's timestamps and positions in and gives phases and references
out: take off along a ramp to the trajectory's first point, settle there, track the
trajectory for duration_s, return along a ramp to the first point, land. It reads no clock
and does no I/O: `offboard fly` feeds it each position sample and sends what it returns, and
tests feed it synthetic samples. The stream rates are shared by `offboard fly` (which asks
for these streams and runs its loops on them) and `offboard check` (which measures them).
"""
import math

from offboard.config import ACCEL_RATE_HZ
from offboard.controllers import Reference

POSITION_RATE_HZ = 50.0    # the position loop runs on each LOCAL_POSITION_NED
ATTITUDE_RATE_HZ = 250.0   # the attitude loop (rates, torque) runs on each ATTITUDE

PHASES = ("takeoff", "settle", "track", "return", "land")
SETTLED_M = 0.1            # settled: within this of the start point ...
SETTLED_FOR_S = 1.0        # ... for this long, after at least settle_s
SETTLE_MAX_S = 20.0        # and tracking starts after this much settling whatever the error
RAMP_MIN_S = 0.1           # a ramp's shortest duration (already at its target)
RAMP_TIME_FACTOR = 1.5     # a ramp takes 1.5 x distance / transit speed (its peak speed is 1.5 x mean)


SETPOINTS = ("attitude", "rates", "torque", "position")  # `fly --setpoint`
# the interfaces whose setpoints go out on each position sample (the others on each attitude sample)
POSITION_RATE_SETPOINTS = ("attitude", "position")
AUTOPILOT_CONTROLLER = "autopilot"  # the controller a `position` flight's log names: PX4's own cascade


def setpoint_rate_hz(setpoint):
    """How often the flight sends setpoints in this interface [Hz]."""
    return POSITION_RATE_HZ if setpoint in POSITION_RATE_SETPOINTS else ATTITUDE_RATE_HZ


def stream_rates(setpoint, accel_aided=False):
    """The telemetry streams the flight asks for [Hz]: position at the position loop's rate,
    attitude at the attitude loop's (rates, torque) or for the log and the position-loss
    clock (attitude, position); in `position`, the autopilot's attitude target too (the log's
    attitude reference: its own cascade makes it); the accelerometer (HIGHRES_IMU) where the
    scenario's estimator is accel_aided. `offboard check` measures these."""
    rates = {"LOCAL_POSITION_NED": POSITION_RATE_HZ, "EXTENDED_SYS_STATE": 5.0, "GPS_RAW_INT": 5.0,
             "ATTITUDE": setpoint_rate_hz(setpoint)}
    if setpoint == "position":
        rates["ATTITUDE_TARGET"] = POSITION_RATE_HZ
    if accel_aided:
        rates["HIGHRES_IMU"] = ACCEL_RATE_HZ
    return rates


def ramp_duration_s(start, target, transit_speed_m_s):
    """How long a ramp from start to target lasts [s]."""
    return max(RAMP_TIME_FACTOR * math.dist(start, target) / transit_speed_m_s, RAMP_MIN_S)


def ramp(start, target, elapsed_s, transit_speed_m_s):
    """Smoothstep from start to target (positions, ENU): (pos, vel, acc, done). Its velocity
    is zero at both ends (no velocity step where it joins a hold); it lasts
    RAMP_TIME_FACTOR x distance / transit speed, at least RAMP_MIN_S."""
    duration = ramp_duration_s(start, target, transit_speed_m_s)
    s = min(elapsed_s / duration, 1.0)
    blend = s * s * (3.0 - 2.0 * s)
    rate = 6.0 * s * (1.0 - s) / duration
    pos = tuple(s0 + (p1 - s0) * blend for s0, p1 in zip(start, target))
    vel = tuple((p1 - s0) * rate for s0, p1 in zip(start, target))
    acc = tuple((p1 - s0) * 6.0 * (1.0 - 2.0 * s) / duration ** 2 * (s < 1.0) for s0, p1 in zip(start, target))
    return pos, vel, acc, s >= 1.0


class Mission:
    """Phases and references from the autopilot's clock [ms] and the position (ENU, m).

    start(t_ms, pos) begins the take-off ramp from where the vehicle is; update(t_ms, pos)
    gives the reference for that sample and advances the phase on time: the reference
    returned belongs to the phase the sample was taken in (`phase` before the call), and
    `phase` after it is the next sample's. Phases: takeoff (ramp to the start point, the
    trajectory's first point), settle (hold there at least settle_s, then until within
    SETTLED_M for SETTLED_FOR_S, at most SETTLE_MAX_S), track (the trajectory for
    duration_s), return (ramp from the trajectory's last point to the start point), land
    (the autopilot's; no reference of ours)."""

    def __init__(self, trajectory, duration_s, settle_s, transit_speed_m_s):
        self.traj = trajectory
        self.duration_s = duration_s
        self.settle_s = settle_s
        self.transit_speed_m_s = transit_speed_m_s
        self.yaw = trajectory.yaw_rad
        self.start_point = trajectory.at(0.0)[0]  # where the mission climbs to and returns to
        self.phase = "takeoff"
        self.phase_start_ms = None
        self.track_start_ms = None
        self.settled_since_ms = None
        self.ramp_from = None

    @property
    def done(self):
        return self.phase == "land"

    def start(self, t_ms, pos):
        """Begin the take-off ramp at t_ms from pos."""
        self.phase = "takeoff"
        self.phase_start_ms = t_ms
        self.ramp_from = tuple(pos)
        self.track_start_ms = self.settled_since_ms = None

    def update(self, t_ms, pos):
        """The position reference at t_ms of the current phase, advancing the phase on time."""
        ref = self.reference_at(t_ms)
        if ref is None:
            raise RuntimeError(f"no reference in phase {self.phase!r}")
        p0 = self.start_point
        elapsed = (t_ms - self.phase_start_ms) / 1000.0
        if self.phase in ("takeoff", "return"):
            if elapsed / ramp_duration_s(self.ramp_from, p0, self.transit_speed_m_s) >= 1.0:
                self._next_phase(t_ms, "settle" if self.phase == "takeoff" else "land")
        elif self.phase == "settle":
            err = math.dist(pos, p0)
            self.settled_since_ms = (self.settled_since_ms or t_ms) if err < SETTLED_M else None
            settled = self.settled_since_ms is not None and t_ms - self.settled_since_ms >= SETTLED_FOR_S * 1000
            if elapsed >= self.settle_s and (settled or elapsed >= SETTLE_MAX_S):
                self._next_phase(t_ms, "track")
                self.track_start_ms = t_ms
        elif (t_ms - self.track_start_ms) / 1000.0 >= self.duration_s:  # track
            self.ramp_from = self.traj.at(self.duration_s)[0]
            self._next_phase(t_ms, "return")
        return ref

    def reference_at(self, t_ms, command=False):
        """The current phase's reference at t_ms (a time ahead: when a command acts), the
        phase left as it is; None once the mission is over. command: in track, the reference
        the controllers fly (the trajectory's entry included: Trajectory.command_at); else
        the trajectory, the one scored."""
        elapsed = (t_ms - self.phase_start_ms) / 1000.0
        if self.phase in ("takeoff", "return"):
            return Reference(*ramp(self.ramp_from, self.start_point, elapsed, self.transit_speed_m_s)[:3], self.yaw)
        if self.phase == "settle":
            return Reference(self.start_point, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), self.yaw)
        if self.phase == "track":
            along = self.traj.command_at if command else self.traj.at
            return Reference(*along(min((t_ms - self.track_start_ms) / 1000.0, self.duration_s)), self.yaw)
        return None

    def _next_phase(self, t_ms, phase):
        self.phase = phase
        self.phase_start_ms = t_ms
