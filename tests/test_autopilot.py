"""The emulated PX4 autopilot's rules, without sockets: sitl_plant.server.Emulator with no
transport (out=: its bytes go nowhere) stepped directly (Emulator.step(), no run()), which
is deterministic and runs ~30x faster than real time. Messages are built as pymavlink
objects and fed to Emulator.handle(), the path a packet takes after it is decoded;
COMMAND_ACKs are captured from the protocol (sitl_plant.protocol) instead of sent.

Times are the emulator's (plant steps of 1 ms; the autopilot's rules tick at 100 Hz).
"""
import math
import os

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported: MAVLink 2

import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard.config import load_scenario  # noqa: E402
from offboard.px4 import ATT_ATTITUDE_IGNORE, ATT_BODY_RATES_IGNORE, ATT_THRUST_IGNORE  # noqa: E402
from sitl_plant import physics, px4  # noqa: E402
from sitl_plant.autopilot import FORCE_DISARM_MAGIC, Setpoint  # noqa: E402
from sitl_plant.server import HOME_ALT_M, PLANT_DT_S, Emulator  # noqa: E402

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED = (
    mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_DENIED, mav.MAV_RESULT_UNSUPPORTED)
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM
SETPOINT_PERIOD_STEPS = 50      # 20 Hz offboard stream (> 2 Hz)
TICK_S = 0.01                   # the autopilot's time rules run at 100 Hz
HOVER_THRUST = 0.393            # MPC_THR_HOVER's default for the X450


class Sim:
    """One Emulator stepped by hand; its acks recorded in self.acks as (command, result)."""

    def __init__(self, scenario="paper-lissajous-calm", **params):
        self.emu = Emulator(load_scenario(scenario), out=_Nowhere())
        self.ap = self.emu.ap
        for name, value in params.items():
            self.emu.params.values[name] = value
        self.acks = []
        self.emu.protocol.ack = lambda msg, command, result: self.acks.append((command, result))
        self.yaw_ned = None  # attitude setpoints hold this heading (NED)
        self.motor_log = []

    @property
    def t(self):
        return self.emu.t_s

    @property
    def z(self):
        """True altitude above home [m]."""
        return self.emu.plant.x[physics.PZ]

    def run(self, seconds, stream=None, until=None):
        """Step `seconds` of emulator time (or until until() is true; returns True then).
        stream: a callable sending one setpoint, called every SETPOINT_PERIOD_STEPS steps
        (starting now). Every motor command is logged."""
        for i in range(int(round(seconds / PLANT_DT_S))):
            if stream is not None and i % SETPOINT_PERIOD_STEPS == 0:
                stream()
            self.emu.step()
            self.motor_log.append(self.ap.motor_cmd)
            if until is not None and until():
                return True
        return until is None

    def command(self, cmd, *params):
        p = list(params) + [0.0] * (7 - len(params))
        self.acks.clear()
        self.emu.handle(mav.MAVLink_command_long_message(1, 1, cmd, 0, *p))
        assert len(self.acks) == 1 and self.acks[0][0] == cmd, self.acks
        return self.acks[0][1]

    def set_mode(self, name):
        main, sub = px4.MODES[name]
        return self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def attitude_setpoint(self, thrust=HOVER_THRUST, type_mask=ATT_BODY_RATES_IGNORE, q=None):
        if q is None:
            yaw = self.yaw_ned if self.yaw_ned is not None else 0.0
            q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self.emu.handle(mav.MAVLink_set_attitude_target_message(
            self.emu.time_boot_ms(), 1, 1, type_mask, list(q), 0.0, 0.0, 0.0, thrust))

    def stream_for(self, seconds, **setpoint):
        """Setpoints every 50 ms from now, the last one exactly `seconds` after the first."""
        n = int(round(seconds / (SETPOINT_PERIOD_STEPS * PLANT_DT_S)))
        self.attitude_setpoint(**setpoint)
        for _ in range(n):
            self.run(SETPOINT_PERIOD_STEPS * PLANT_DT_S)
            self.attitude_setpoint(**setpoint)

    def hover_stream(self):
        self.attitude_setpoint()

    def take_off(self, altitude_m=3.0):
        self.run(1.0)  # GPS fix
        assert self.command(ARM, 1) == ACCEPTED
        assert self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                            HOME_ALT_M + altitude_m) == ACCEPTED
        assert self.run(15.0, until=lambda: self.ap.mode == "AUTO.LOITER"), self.ap.mode
        self.yaw_ned = px4_yaw_ned(self.ap.att[2])

    def fly_offboard(self, altitude_m=3.0):
        """Airborne in OFFBOARD on a hover attitude stream; returns with the stream running."""
        self.take_off(altitude_m)
        self.run(1.2, stream=self.hover_stream)
        assert self.set_mode("OFFBOARD") == ACCEPTED
        assert self.ap.mode == "OFFBOARD"
        self.run(0.5, stream=self.hover_stream)


class _Nowhere:
    def write(self, buf):
        pass


def px4_yaw_ned(yaw_enu):
    return math.pi / 2 - yaw_enu


def motors_finite(log):
    return all(math.isfinite(w) for cmd in log for w in cmd)


# ----------------------------------------------------------------------------- arming

def test_arming_denied_without_gps():
    sim = Sim(SIM_GPS_BLOCK=1)
    sim.run(1.0)
    assert sim.command(ARM, 1) == DENIED
    assert not sim.ap.armed
    assert any("GPS" in text for _, text in sim.ap.events)
    sim.emu.params.values["SIM_GPS_BLOCK"] = 0
    sim.run(0.1)
    assert sim.command(ARM, 1) == ACCEPTED
    assert sim.ap.armed


def test_arming_denied_after_gps_lost():
    sim = Sim()
    sim.run(1.0)
    sim.emu.params.values["SIM_GPS_BLOCK"] = 1
    sim.run(0.1)
    assert sim.command(ARM, 1) == DENIED
    assert not sim.ap.armed


@pytest.mark.parametrize("stream_s,expected", [(0.9, DENIED), (1.1, ACCEPTED)])
def test_arming_in_offboard_needs_one_second_of_setpoints(stream_s, expected):
    sim = Sim()
    sim.emu.params.values["SIM_OF_WARMUP_T"] = 1.0  # PX4's user guide: a second of streaming
    sim.run(1.0)
    assert sim.set_mode("OFFBOARD") == ACCEPTED  # disarmed: the mode may be selected
    assert sim.command(ARM, 1) == DENIED          # no setpoints at all
    sim.stream_for(stream_s)
    assert sim.command(ARM, 1) == expected
    assert sim.ap.armed == (expected == ACCEPTED)


@pytest.mark.parametrize("stream_s,expected", [(0.9, TEMPORARILY_REJECTED), (1.1, ACCEPTED)])
def test_switching_to_offboard_while_armed_needs_one_second_of_setpoints(stream_s, expected):
    sim = Sim()
    sim.emu.params.values["SIM_OF_WARMUP_T"] = 1.0
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED        # in POSCTL
    assert sim.set_mode("OFFBOARD") == TEMPORARILY_REJECTED
    sim.stream_for(stream_s)
    assert sim.set_mode("OFFBOARD") == expected
    assert sim.ap.mode == ("OFFBOARD" if expected == ACCEPTED else "POSCTL")


def test_by_default_a_recent_setpoint_is_enough_as_on_px4():
    """PX4's firmware wants a setpoint from the last 0.5 s, no minimum streaming time
    (MAVSDK's offboard.start() right after its first setpoint relies on it)."""
    sim = Sim()
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED
    assert sim.set_mode("OFFBOARD") == TEMPORARILY_REJECTED  # nothing streamed yet
    sim.stream_for(0.05)
    assert sim.set_mode("OFFBOARD") == ACCEPTED


def test_a_gap_of_half_a_second_restarts_the_warmup():
    sim = Sim()
    sim.emu.params.values["SIM_OF_WARMUP_T"] = 1.0
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED
    sim.stream_for(0.6)
    sim.run(0.5)                                  # gap of 0.5 s: no signal
    sim.stream_for(0.6)                           # 1.7 s since the first, 0.6 s since the gap
    assert sim.set_mode("OFFBOARD") == TEMPORARILY_REJECTED
    sim.stream_for(0.4)
    assert sim.set_mode("OFFBOARD") == ACCEPTED


def test_setpoints_with_thrust_ignored_do_not_count():
    sim = Sim()
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED
    sim.stream_for(2.0, type_mask=ATT_THRUST_IGNORE)
    assert sim.set_mode("OFFBOARD") == TEMPORARILY_REJECTED


# ----------------------------------------------------------------------------- NaN setpoints

NAN_MESSAGES = {
    "nan quaternion": dict(q=(math.nan, 0.0, 0.0, 0.0)),
    "nan thrust": dict(thrust=math.nan),
    "inf thrust": dict(thrust=math.inf),
    "nan quaternion, rates": dict(q=(math.nan,) * 4, type_mask=ATT_ATTITUDE_IGNORE),
}


@pytest.mark.parametrize("fields", NAN_MESSAGES.values(), ids=NAN_MESSAGES.keys())
def test_nan_set_attitude_target_is_ignored_in_flight(fields):
    sim = Sim()
    sim.fly_offboard()
    before = sim.ap.setpoint
    sim.motor_log.clear()
    sim.attitude_setpoint(**fields)
    assert sim.ap.setpoint is before              # dropped at the edge
    sim.run(1.0, stream=sim.hover_stream)
    assert motors_finite(sim.motor_log)
    assert sim.ap.mode == "OFFBOARD" and sim.ap.armed
    assert sim.z > 2.0


NAN_SETPOINTS = {
    "attitude roll": dict(kind="attitude", roll=math.nan, thrust_norm=HOVER_THRUST),
    "attitude thrust": dict(kind="attitude", thrust_norm=math.nan),
    "rates": dict(kind="rates", rates=(math.nan, 0.0, 0.0), thrust_norm=HOVER_THRUST),
    "torque": dict(kind="torque", torque_norm=(0.0, math.nan, 0.0), thrust_norm=HOVER_THRUST),
}


def _nan_setpoint_then_valid_stream(fields):
    sim = Sim()
    sim.fly_offboard()
    sim.motor_log.clear()
    fields = dict(fields)
    kind = fields.pop("kind")
    sim.ap.on_setpoint(Setpoint(kind, sim.t, yaw=sim.ap.att[2], **fields))  # straight to the autopilot
    sim.run(0.04)
    sim.run(2.0, stream=sim.hover_stream)          # valid setpoints again
    return sim


@pytest.mark.parametrize("fields", NAN_SETPOINTS.values(), ids=NAN_SETPOINTS.keys())
def test_nan_setpoint_never_reaches_the_motors(fields):
    sim = _nan_setpoint_then_valid_stream(fields)
    assert sim.motor_log and motors_finite(sim.motor_log)


@pytest.mark.parametrize("fields", [NAN_SETPOINTS["attitude roll"], NAN_SETPOINTS["rates"]],
                         ids=["attitude roll", "rates"])
def test_nan_setpoint_does_not_poison_the_controller(fields):
    sim = _nan_setpoint_then_valid_stream(fields)
    idle = sim.ap.model.motor_min_rad_s
    assert any(w > idle + 1.0 for w in sim.motor_log[-1])
    assert sim.z > 2.0, f"fell to {sim.z:.2f} m"


def test_absurd_rate_setpoint_does_not_wind_up_the_rate_loop():
    sim = Sim()
    sim.fly_offboard()
    for _ in range(3):
        sim.emu.handle(mav.MAVLink_set_attitude_target_message(
            sim.emu.time_boot_ms(), 1, 1, 128, [1.0, 0.0, 0.0, 0.0], 1e30, -1e30, 1e30, HOVER_THRUST))
        sim.run(0.02)
    sim.run(2.0, stream=sim.hover_stream)
    assert motors_finite(sim.motor_log)
    assert sim.z > 1.5, f"fell to {sim.z:.2f} m"


# ----------------------------------------------------------------------------- takeoff, land

@pytest.mark.parametrize("altitude_m", [3.0, 6.0])
def test_takeoff_climbs_to_the_requested_altitude_and_holds(altitude_m):
    sim = Sim()
    sim.take_off(altitude_m)
    assert sim.ap.takeoff_z == pytest.approx(altitude_m)
    worst = 0.0
    for _ in range(500):  # 5 s of hold, sampled every 10 ms
        sim.run(0.01)
        worst = max(worst, abs(sim.z - altitude_m))
    assert worst < 0.3, f"hold error up to {worst:.3f} m"
    assert sim.ap.mode == "AUTO.LOITER" and sim.ap.armed and not sim.ap.landed


def test_takeoff_denied_when_disarmed():
    sim = Sim()
    sim.run(1.0)
    assert sim.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, HOME_ALT_M + 3.0) == DENIED


@pytest.mark.parametrize("disarm_after_s", [2.0, 4.0])
def test_land_then_auto_disarm_after_com_disarm_land(disarm_after_s):
    sim = Sim(COM_DISARM_LAND=disarm_after_s)
    sim.take_off(2.5)
    assert sim.command(mav.MAV_CMD_NAV_LAND) == ACCEPTED
    assert sim.ap.mode == "AUTO.LAND"
    assert sim.run(15.0, until=lambda: sim.ap.landed)
    assert sim.z < 0.15
    landed_at = sim.ap.landed_since_s
    assert sim.run(disarm_after_s + 1.0, until=lambda: not sim.ap.armed)
    assert sim.t - landed_at == pytest.approx(disarm_after_s, abs=TICK_S + 1e-9)
    assert any(text.startswith("Disarmed") for _, text in sim.ap.events)


def test_land_on_the_ground_disarms_as_after_a_landing():
    """A land command before take-off (a companion that aborts on the ground) is PX4's land
    mode there too, and its auto-disarm (it had stayed armed on the ground in Hold)."""
    sim = Sim()
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED
    sim.run(0.5)
    assert sim.command(mav.MAV_CMD_NAV_LAND) == ACCEPTED
    assert sim.ap.mode == "AUTO.LAND"
    assert sim.run(sim.ap.params["COM_DISARM_LAND"] + 1.0, until=lambda: not sim.ap.armed)


def test_no_auto_disarm_with_com_disarm_land_minus_one():
    sim = Sim(COM_DISARM_LAND=-1.0)
    sim.take_off(2.5)
    assert sim.command(mav.MAV_CMD_NAV_LAND) == ACCEPTED
    assert sim.run(15.0, until=lambda: sim.ap.landed)
    sim.run(5.0)
    assert sim.ap.armed


def test_disarm_in_the_air_refused_unless_forced():
    sim = Sim()
    sim.take_off(3.0)
    assert sim.command(ARM, 0) == DENIED
    assert sim.ap.armed
    assert sim.command(ARM, 0, 12345) == DENIED   # only the magic number forces
    assert sim.ap.armed
    assert sim.command(ARM, 0, FORCE_DISARM_MAGIC) == ACCEPTED
    assert not sim.ap.armed
    sim.run(0.05)
    assert sim.ap.motor_cmd == (0.0, 0.0, 0.0, 0.0)


def test_disarm_on_the_ground_accepted():
    sim = Sim()
    sim.run(1.0)
    assert sim.command(ARM, 1) == ACCEPTED
    sim.run(0.5)
    assert sim.command(ARM, 0) == ACCEPTED
    assert not sim.ap.armed


# ----------------------------------------------------------------------------- offboard loss

def _lose_offboard(sim):
    """Stops the stream; returns (time of the last setpoint, time the autopilot reacted)."""
    last = sim.ap.last_setpoint_s
    assert sim.run(10.0, until=lambda: sim.ap.mode != "OFFBOARD" or not sim.ap.armed)
    return last, sim.t


@pytest.mark.parametrize("loss_t_s", [1.0, 0.2])
def test_offboard_loss_after_com_of_loss_t_returns_without_rc(loss_t_s):
    """COM_OBL_RC_ACT 0 with no RC falls through to NAV_RCL_ACT 2 (tests/test_failsafe.py)."""
    sim = Sim(COM_OF_LOSS_T=loss_t_s)
    sim.fly_offboard()
    last, reacted = _lose_offboard(sim)
    assert reacted - last == pytest.approx(0.5 + loss_t_s, abs=TICK_S + 1e-9)
    assert sim.ap.mode == "AUTO.RTL" and sim.ap.armed
    assert any("Failsafe" in text for _, text in sim.ap.events)
    assert sim.run(40.0, until=lambda: not sim.ap.armed)  # returns, lands and disarms by itself
    assert sim.z < 0.15


@pytest.mark.parametrize("action,mode,armed", [(4, "AUTO.LAND", True), (7, "OFFBOARD", False),
                                               (3, "AUTO.RTL", True)])
def test_offboard_loss_action_com_obl_rc_act(action, mode, armed):
    sim = Sim(COM_OBL_RC_ACT=action)
    sim.fly_offboard()
    last, reacted = _lose_offboard(sim)
    assert reacted - last == pytest.approx(1.5, abs=TICK_S + 1e-9)
    assert sim.ap.mode == mode and sim.ap.armed == armed
    if action == 4:  # lands directly: no hold first, then disarms on the ground
        sim.run(0.5)
        assert sim.ap.mode == "AUTO.LAND"
        assert sim.run(20.0, until=lambda: not sim.ap.armed)
        assert sim.z < 0.15


# ----------------------------------------------------------------------------- position setpoints

def position_setpoint(sim, pos_enu, vel_enu=(0.0, 0.0, 0.0), acc_enu=(0.0, 0.0, 0.0), type_mask=None):
    """SET_POSITION_TARGET_LOCAL_NED as `offboard fly --setpoint position` sends it (yaw east)."""
    from offboard import frames
    from offboard.px4 import position_target_mask
    mask = position_target_mask() if type_mask is None else type_mask
    sim.emu.handle(mav.MAVLink_set_position_target_local_ned_message(
        sim.emu.time_boot_ms(), 1, 1, mav.MAV_FRAME_LOCAL_NED, mask, *frames.enu_to_ned(*pos_enu),
        *frames.enu_to_ned(*vel_enu), *frames.enu_to_ned(*acc_enu), px4_yaw_ned(0.0), 0.0))


@pytest.mark.parametrize("type_mask, kept", [(None, True), (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE
                                                             | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
                                                             | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE, False),
                                             (mav.POSITION_TARGET_TYPEMASK_FORCE_SET, False)],
                         ids=["acceleration", "acceleration ignored", "force"])
def test_a_position_setpoint_keeps_its_acceleration_when_its_bits_say_so(type_mask, kept):
    sim = Sim()
    sim.run(0.1)
    position_setpoint(sim, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.5, -0.25, 0.125),
                      type_mask=None if type_mask is None else mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE | type_mask)
    sp = sim.ap.setpoint
    assert sp.kind == "position" and sp.pos == pytest.approx((1.0, 2.0, 3.0)) and sp.vel == pytest.approx((0.1, 0.2, 0.3))
    assert (sp.acc == pytest.approx((0.5, -0.25, 0.125))) if kept else sp.acc is None


def _track_a_sine_in_offboard_position(feedforward):
    """In OFFBOARD on position setpoints (20 Hz), x = sin(t) m (up to 1 m/s^2) at 3 m: the
    rms of the true x error over two periods after one, with the acceleration feedforward
    used or its bits set to ignore."""
    sim = Sim()
    sim.take_off(3.0)
    x0, y0 = sim.emu.plant.x[physics.PX], sim.emu.plant.x[physics.PY]
    t0 = sim.t + 1.5  # start the sine after 1.5 s of hold in OFFBOARD

    def ref(t):
        s = max(t - t0, 0.0)
        return (x0 + math.sin(s), y0, 3.0), (math.cos(s), 0.0, 0.0), (-math.sin(s) if t > t0 else 0.0, 0.0, 0.0)
    mask = None if feedforward else mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE | (
        mav.POSITION_TARGET_TYPEMASK_AX_IGNORE | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
    stream = lambda: position_setpoint(sim, *ref(sim.t), type_mask=mask)  # noqa: E731
    sim.run(1.2, stream=stream)
    assert sim.set_mode("OFFBOARD") == ACCEPTED
    errors = []

    def record():
        if sim.t > t0 + 2 * math.pi:
            errors.append(ref(sim.t)[0][0] - sim.emu.plant.x[physics.PX])
        return False
    sim.run(t0 - sim.t + 6 * math.pi, stream=lambda: (stream(), record()))
    assert sim.ap.mode == "OFFBOARD" and len(errors) > 200
    return math.sqrt(sum(e * e for e in errors) / len(errors))


def test_the_acceleration_feedforward_of_a_position_setpoint_tracks_better():
    """As PX4's multicopter position controller, the onboard cascade adds the setpoint's
    acceleration to the velocity loop's output. Measured (2026-12-15, calm, GPS noise): true x
    rms 0.040 m with it, 0.127 m without (the velocity PID lags a moving reference)."""
    with_ff, without = _track_a_sine_in_offboard_position(True), _track_a_sine_in_offboard_position(False)
    assert with_ff < 0.5 * without, (with_ff, without)


def test_rtl_keeps_descending_over_home_when_a_gust_pushes_it_aside():
    """As PX4's RTL: once over home (within NAV_ACC_RAD's 2 m) it descends and goes on
    descending; before, a push past 0.5 m sent it back up to where the return began."""
    sim = Sim()
    sim.take_off(3.0)
    assert sim.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH) == ACCEPTED
    assert sim.run(3.0, until=lambda: sim.z < 2.5)  # coming down over home
    sim.emu.plant.x[physics.PX] += 1.0              # a gust's push: 1 m aside
    lowest = sim.z
    for _ in range(200):                            # 20 s, in 0.1 s steps
        sim.run(0.1)
        assert sim.z < lowest + 0.2, (sim.z, lowest)  # never back up
        lowest = min(lowest, sim.z)
        if not sim.ap.armed:
            break
    assert not sim.ap.armed and sim.z < 0.15
