"""MAVSDK as an independent client of `sitl-plant`.

MAVSDK >= 4 is the native binding (MAVSDK's C++ core in-process through ctypes); its asyncio
API (mavsdk.asyncio) is used here. Coroutines are driven with asyncio.run inside plain test
functions (no pytest-asyncio), and every wait is bounded in wall-clock time: MAVSDK's own
timeouts (heartbeat 3 s, command retries, parameter retries) are wall-clock too, so the
emulator runs at SPEED, not faster.

What MAVSDK needs from a PX4 (the emulator was built for it): MAVLink 2 from component 1;
armed state and flight mode from the heartbeat only; SYS_STATUS with the GPS and the
pre-arm-check bits healthy; HOME_POSITION on MAV_CMD_REQUEST_MESSAGE; GLOBAL_POSITION_INT
and ATTITUDE; a COMMAND_ACK to every command, quickly, addressed back to the sender; the
parameter protocol with PX4's bytewise encoding.

Two problems these tests found are fixed and pinned here: action.arm() sends NaN in the
unused parameters (the emulator must compare param2 with 21196 as a float, as PX4 does), and
offboard.start() right after the first setpoint must be let in (PX4's firmware wants only a
recent setpoint).
"""
import asyncio
import math
import time

import pytest

mavsdk = pytest.importorskip("mavsdk")
if not hasattr(mavsdk, "Vehicle"):  # the old gRPC MAVSDK-Python (< 4) has another API
    pytest.skip("needs the native MAVSDK binding (mavsdk >= 4)", allow_module_level=True)

from mavsdk import Autopilot, Vehicle  # noqa: E402
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync, PositionNedYaw  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError, ParamResult  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync  # noqa: E402

pytestmark = pytest.mark.slow  # MAVSDK against a sitl-plant process

SPEED = 2.0                 # emulator time runs this much faster than the wall clock
SITL_ARGS = ("--speed", SPEED, "--scenario", "paper-lissajous-calm")
HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0  # the emulator's home
HOVER_THRUST = 0.393        # MPC_THR_HOVER: the X450's true hover thrust, normalized
TAKEOFF_ALT_M = 2.5         # MIS_TAKEOFF_ALT's default
CONNECT_TIMEOUT_S = 10.0
CALL_TIMEOUT_S = 8.0        # one MAVSDK call (it retries commands and parameters itself)
TEST_TIMEOUT_S = 90.0       # a whole scenario, wall clock


# ----------------------------------------------------------------------------- helpers

def run(coro_fn, *args):
    """Run coro_fn(*args) on a fresh event loop, bounded by TEST_TIMEOUT_S."""
    async def bounded():
        return await asyncio.wait_for(coro_fn(*args), TEST_TIMEOUT_S)
    return asyncio.run(bounded())


async def call(awaitable, what, timeout=CALL_TIMEOUT_S):
    """Await one MAVSDK call, bounded."""
    try:
        return await asyncio.wait_for(awaitable, timeout)
    except asyncio.TimeoutError:
        raise AssertionError(f"{what}: no answer within {timeout} s") from None


async def wait_for_value(agen, pred, timeout, what):
    """The first value of the subscription `agen` for which pred(value) holds (bounded);
    the subscription is closed afterwards. `what` (a string, or a function giving one at
    the time of failure) names what was awaited."""
    last = []

    async def scan():
        async for value in agen:
            last[:] = [value]
            if pred(value):
                return value

    try:
        return await asyncio.wait_for(scan(), timeout)
    except asyncio.TimeoutError:
        seen = f"; last value: {last[0]}" if last else "; no value at all"
        what = what() if callable(what) else what
        raise AssertionError(f"timed out after {timeout} s waiting for {what}{seen}") from None
    finally:
        await agen.aclose()


async def next_value(agen, what, timeout=6.0):
    return await wait_for_value(agen, lambda _: True, timeout, what)


async def collect(agen, duration_s):
    """Every value of the subscription `agen` during duration_s of wall time."""
    values = []

    async def gather():
        async for value in agen:
            values.append(value)

    try:
        await asyncio.wait_for(gather(), duration_s)
    except asyncio.TimeoutError:
        pass
    finally:
        await agen.aclose()
    return values


def wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


class Client:
    """One MAVSDK instance connected to one emulator, with its plugins and the STATUSTEXTs
    it has seen (for failure messages)."""

    def __init__(self, mav, system, config):
        self.mav, self.system, self.config = mav, system, config
        self.system_id = 1
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.offboard = OffboardAsync(system)
        self.param = ParamAsync(system)
        self.texts = []
        self._texts_task = asyncio.get_running_loop().create_task(self._collect_texts())

    async def _collect_texts(self):
        async for st in self.telemetry.subscribe_status_text():
            self.texts.append(st.text)

    def said(self):
        return f"(vehicle said: {self.texts})"

    async def close(self):
        self._texts_task.cancel()
        try:
            await self._texts_task
        except asyncio.CancelledError:
            pass

    # -- shorthands for the latest telemetry
    async def flight_mode(self):
        return await next_value(self.telemetry.subscribe_flight_mode(), "a flight mode")

    async def wait_mode(self, mode, timeout=6.0):
        return await wait_for_value(self.telemetry.subscribe_flight_mode(), lambda m: m == mode,
                                    timeout, lambda: f"flight mode {mode.name} {self.said()}")

    async def wait_armed(self, armed, timeout=6.0):
        return await wait_for_value(self.telemetry.subscribe_armed(), lambda a: a == armed,
                                    timeout, lambda: f"armed == {armed} {self.said()}")

    async def ned(self):
        pv = await next_value(self.telemetry.subscribe_position_velocity_ned(), "a local position")
        return pv.position

    async def wait_settled(self, max_vd_m_s, timeout, window_s=1.0):
        """Until the mean vertical speed over window_s (emulator time) is under max_vd_m_s
        (a mean: GPS velocity noise is about 0.1 m/s per sample)."""
        deadline = time.monotonic() + timeout
        mean_vd = math.nan
        while time.monotonic() < deadline:
            samples = await collect(self.telemetry.subscribe_position_velocity_ned(), window_s / SPEED)
            if len(samples) >= 5:
                mean_vd = sum(pv.velocity.down_m_s for pv in samples) / len(samples)
                if abs(mean_vd) < max_vd_m_s:
                    return
        raise AssertionError(f"vertical speed did not settle under {max_vd_m_s} m/s within {timeout} s: "
                             f"last mean {mean_vd:.2f} m/s {self.said()}")

    async def wait_healthy(self, timeout=10.0):
        return await wait_for_value(
            self.telemetry.subscribe_health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
            timeout, "health: global position ok, home position ok, armable")


async def connect(p):
    """A ground-station MAVSDK connected to the emulator `p`, and its autopilot."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    mav = Mavsdk(config)
    try:
        await call(mav.add_any_connection(p.mavsdk_url), "add_any_connection")
        system = await call(mav.first_autopilot(timeout_s=CONNECT_TIMEOUT_S), "first_autopilot",
                            CONNECT_TIMEOUT_S + 2.0)
        assert system is not None, (f"no autopilot heartbeat on {p.mavsdk_url} within {CONNECT_TIMEOUT_S} s "
                                    f"(emulator exit code: {p.proc.poll()})")
        client = Client(mav, system, config)
        client.system_id = await system.get_system_id()
        return client
    except BaseException:
        mav.destroy()
        raise


async def disconnect(v):
    await v.close()
    v.mav.destroy()


# ----------------------------------------------------------------------------- tests

def test_telemetry_health_and_params(sitl):
    """Connect; read position, attitude, heading, battery, flight mode, home, health;
    get and set parameters through the param plugin."""
    p = sitl(*SITL_ARGS)

    async def scenario():
        v = await connect(p)
        try:
            assert v.system_id == 1
            assert await v.system.autopilot_type() == Autopilot.PX4
            assert await v.system.vehicle_type() == Vehicle.MULTICOPTER

            pos = await next_value(v.telemetry.subscribe_position(), "a position")
            assert abs(pos.latitude_deg - HOME_LAT_DEG) < 1e-4, pos
            assert abs(pos.longitude_deg - HOME_LON_DEG) < 1e-4, pos
            assert abs(pos.absolute_altitude_m - HOME_ALT_M) < 0.5, pos
            assert abs(pos.relative_altitude_m) < 0.3, pos

            att = await next_value(v.telemetry.subscribe_attitude_euler(), "an attitude")
            assert abs(att.roll_deg) < 3.0 and abs(att.pitch_deg) < 3.0, att
            # the scenario's yaw is 0 in ENU (facing east): 90 deg in NED
            assert abs(wrap_deg(att.yaw_deg - 90.0)) < 5.0, att
            heading = await next_value(v.telemetry.subscribe_heading(), "a heading")
            assert abs(wrap_deg(heading.heading_deg - att.yaw_deg)) < 3.0, (heading, att)

            bat = await next_value(v.telemetry.subscribe_battery(), "a battery status")
            assert 11.0 < bat.voltage_v < 12.7, bat        # 3S LiPo, nearly full
            assert 80.0 <= bat.remaining_percent <= 100.0, bat

            assert await v.flight_mode() == FlightMode.POSCTL  # PX4's mode with no RC
            assert await next_value(v.telemetry.subscribe_armed(), "armed") is False
            assert await next_value(v.telemetry.subscribe_in_air(), "in air") is False
            assert (await next_value(v.telemetry.subscribe_landed_state(), "landed state")
                    == LandedState.ON_GROUND)

            health = await v.wait_healthy()
            assert health.is_local_position_ok, health
            home = await next_value(v.telemetry.subscribe_home(), "a home position")
            assert abs(home.latitude_deg - HOME_LAT_DEG) < 1e-6, home
            assert abs(home.longitude_deg - HOME_LON_DEG) < 1e-6, home
            assert abs(home.absolute_altitude_m - HOME_ALT_M) < 0.01, home
            gps = await next_value(v.telemetry.subscribe_gps_info(), "GPS info")
            assert gps.fix_type >= 3 and gps.num_satellites > 5, gps

            # parameters: PX4's names, types and bytewise encoding of INT32
            hover = await call(v.param.get_param_float("MPC_THR_HOVER"), "get MPC_THR_HOVER")
            assert hover == pytest.approx(HOVER_THRUST, abs=1e-3)
            assert await call(v.param.get_param_int("COM_OBL_RC_ACT"), "get COM_OBL_RC_ACT") == 0
            await call(v.param.set_param_int("COM_OBL_RC_ACT", 4), "set COM_OBL_RC_ACT")
            assert await call(v.param.get_param_int("COM_OBL_RC_ACT"), "get COM_OBL_RC_ACT") == 4
            await call(v.param.set_param_float("MPC_LAND_SPEED", 0.9), "set MPC_LAND_SPEED")
            land_speed = await call(v.param.get_param_float("MPC_LAND_SPEED"), "get MPC_LAND_SPEED")
            assert land_speed == pytest.approx(0.9, abs=1e-6)
            with pytest.raises(ParamError) as err:
                await call(v.param.get_param_int("MPC_THR_HOVER"), "get MPC_THR_HOVER as int")
            assert err.value.result == ParamResult.WRONG_TYPE
            everything = await call(v.param.get_all_params(), "get_all_params", 15.0)
            floats = {q.name: q.value for q in everything.float_params}
            ints = {q.name: q.value for q in everything.int_params}
            assert floats["MPC_THR_HOVER"] == pytest.approx(HOVER_THRUST, abs=1e-3)
            assert floats["MPC_LAND_SPEED"] == pytest.approx(0.9, abs=1e-6)
            assert ints["COM_OBL_RC_ACT"] == 4
            assert ints["MAV_SYS_ID"] == 1
            # the action plugin's take-off altitude is MIS_TAKEOFF_ALT
            alt = await call(v.action.get_takeoff_altitude(), "get_takeoff_altitude")
            assert alt == pytest.approx(TAKEOFF_ALT_M, abs=1e-3)
        finally:
            await disconnect(v)

    run(scenario)


def test_action_arm_and_disarm(sitl):
    """action.arm() on the ground, telemetry armed goes true; action.disarm(), false."""
    p = sitl(*SITL_ARGS)

    async def scenario():
        v = await connect(p)
        try:
            await v.wait_healthy()
            await call(v.action.arm(), "arm")
            await v.wait_armed(True, timeout=3.0)   # from the heartbeat
            await call(v.action.disarm(), "disarm")  # NaN param2 too
            await v.wait_armed(False, timeout=3.0)
        finally:
            await disconnect(v)

    run(scenario)


def test_offboard_start_right_after_first_setpoint(sitl):
    """Armed on the ground: set_position_ned(here), then offboard.start() straight away."""
    p = sitl(*SITL_ARGS)

    async def scenario():
        v = await connect(p)
        try:
            await v.wait_healthy()
            await call(v.action.arm(), "arm")
            await v.wait_armed(True)
            here = await v.ned()
            hold_here = PositionNedYaw(north_m=here.north_m, east_m=here.east_m, down_m=here.down_m, yaw_deg=90.0)
            await call(v.offboard.set_position_ned(hold_here), "set_position_ned")
            await call(v.offboard.start(), "offboard start")
            await v.wait_mode(FlightMode.OFFBOARD, timeout=3.0)
            assert await call(v.offboard.is_active(), "is_active") is True
            await call(v.offboard.stop(), "offboard stop")
            await v.wait_mode(FlightMode.HOLD, timeout=3.0)
        finally:
            await disconnect(v)

    run(scenario)


def test_flight_takeoff_offboard_attitude_and_position_land(sitl):
    """The whole flight: arm, action.takeoff, OFFBOARD on attitude setpoints at the hover
    thrust (altitude roughly holds), then on a NED position a few metres away (reached
    within 0.5 m), offboard.stop (HOLD), action.land, auto-disarm."""
    p = sitl(*SITL_ARGS)

    async def scenario():
        v = await connect(p)
        try:
            await v.wait_healthy()

            await call(v.action.arm(), "arm")
            await v.wait_armed(True)

            # take off to MIS_TAKEOFF_ALT, PX4 then holds (AUTO.LOITER is MAVSDK's HOLD)
            await call(v.action.takeoff(), "takeoff")
            await wait_for_value(v.telemetry.subscribe_position(),
                                 lambda q: q.relative_altitude_m > TAKEOFF_ALT_M - 0.3,
                                 30.0 / SPEED, lambda: f"take-off altitude {v.said()}")
            await v.wait_mode(FlightMode.HOLD, timeout=10.0)
            assert await next_value(v.telemetry.subscribe_in_air(), "in air") is True
            # at the hover thrust nothing damps a vertical speed, so let HOLD settle first
            await v.wait_settled(max_vd_m_s=0.05, timeout=20.0 / SPEED)

            # OFFBOARD, attitude: level, current heading, hover thrust
            att = await next_value(v.telemetry.subscribe_attitude_euler(), "an attitude")
            level = Attitude(roll_deg=0.0, pitch_deg=0.0, yaw_deg=att.yaw_deg, thrust_value=HOVER_THRUST)
            await call(v.offboard.set_attitude(level), "set_attitude")
            await call(v.offboard.start(), "offboard start (attitude)")
            await v.wait_mode(FlightMode.OFFBOARD, timeout=3.0)
            assert await call(v.offboard.is_active(), "is_active") is True
            hold_s = 4.0  # emulator seconds
            track = await collect(v.telemetry.subscribe_position_velocity_ned(), hold_s / SPEED)
            attitudes = await collect(v.telemetry.subscribe_attitude_euler(), 0.5)
            assert len(track) > 30, "local position telemetry stopped during the attitude hold"
            # At the true hover thrust the vertical speed stays what it was on entry (HOLD may
            # still be converging, so the entry speed is not zero and the altitude may creep):
            # compare the mean vertical speed of the first and the last third of the hold. A 1%
            # error in the hover thrust would change it by about 0.26 m/s over those 2.7 s.
            third = len(track) // 3
            vd_first = sum(pv.velocity.down_m_s for pv in track[:third]) / third
            vd_last = sum(pv.velocity.down_m_s for pv in track[-third:]) / third
            assert abs(vd_last - vd_first) < 0.15, \
                f"the vertical speed changed at the hover thrust: {vd_first:+.2f} -> {vd_last:+.2f} m/s"
            downs = [pv.position.down_m for pv in track]
            assert max(downs) - min(downs) < 1.0, \
                f"altitude did not hold at the hover thrust: down {min(downs):.2f}..{max(downs):.2f} m"
            assert all(abs(a.roll_deg) < 5.0 and abs(a.pitch_deg) < 5.0 for a in attitudes), attitudes[-1]
            assert await v.flight_mode() == FlightMode.OFFBOARD, f"left OFFBOARD {v.said()}"

            # OFFBOARD, position: a point a few metres away
            here = await v.ned()
            target = (here.north_m + 3.0, here.east_m + 2.0, -3.0)
            goal = PositionNedYaw(north_m=target[0], east_m=target[1], down_m=target[2], yaw_deg=att.yaw_deg)
            await call(v.offboard.set_position_ned(goal), "set_position_ned")

            def dist(pv):
                q = pv.position
                return math.dist((q.north_m, q.east_m, q.down_m), target)

            await wait_for_value(v.telemetry.subscribe_position_velocity_ned(),
                                 lambda pv: dist(pv) < 0.5, 30.0 / SPEED,
                                 lambda: f"within 0.5 m of NED {target} {v.said()}")
            await asyncio.sleep(3.0 / SPEED)  # past the overshoot: it holds there
            settled = await collect(v.telemetry.subscribe_position_velocity_ned(), 2.0 / SPEED)
            assert len(settled) > 10, "local position telemetry stopped"
            assert max(map(dist, settled)) < 0.5, \
                f"did not hold within 0.5 m of {target}: up to {max(map(dist, settled)):.2f} m"
            assert await v.flight_mode() == FlightMode.OFFBOARD, f"left OFFBOARD {v.said()}"

            # stop OFFBOARD: PX4 (and MAVSDK's doc) say HOLD
            await call(v.offboard.stop(), "offboard stop")
            await v.wait_mode(FlightMode.HOLD, timeout=3.0)
            assert await call(v.offboard.is_active(), "is_active") is False

            # land; the emulator disarms COM_DISARM_LAND = 2 s after touching down
            await call(v.action.land(), "land")
            await v.wait_mode(FlightMode.LAND, timeout=3.0)
            await wait_for_value(v.telemetry.subscribe_landed_state(),
                                 lambda s: s == LandedState.ON_GROUND, 20.0 / SPEED,
                                 lambda: f"landed state ON_GROUND {v.said()}")
            await v.wait_armed(False, timeout=8.0 / SPEED)
            pos = await next_value(v.telemetry.subscribe_position(), "a position")
            assert abs(pos.relative_altitude_m) < 0.3, pos
        finally:
            await disconnect(v)

    run(scenario)
