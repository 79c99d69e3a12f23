"""The emulated PX4's failsafes for a lost offboard signal, a lost RC (manual control) and a
lost ground station, one rule per test, as PX4's commander decides them
(sitl_plant/failsafe.py says where in PX4's source). No sockets: the Emulator stepped by
hand on its own clock (tests/test_autopilot.py's Sim)."""
import pytest
from pymavlink.dialects.v20 import common as mav

from sitl_plant import failsafe
from test_autopilot import ACCEPTED, ARM, DENIED, TICK_S, Sim

STREAM_PERIOD_S = 0.05  # Sim.run's stream callable runs every 50 ms


def gcs_heartbeat(sim, mav_type=mav.MAV_TYPE_GCS):
    sim.emu.handle(mav.MAVLink_heartbeat_message(mav_type, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))


def manual_control(sim):
    sim.emu.handle(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0))


def streams(*senders):
    """One Sim.run stream callable sending all of these, each on its own period [s]."""
    state = {"t": 0.0}

    def send():
        for period_s, send_one in senders:
            if int(state["t"] / period_s + 1e-9) != int((state["t"] - STREAM_PERIOD_S) / period_s + 1e-9) \
                    or state["t"] == 0.0:
                send_one()
        state["t"] += STREAM_PERIOD_S
    return send


def texts(sim):
    return [text for _, text in sim.ap.events]


def lose_offboard(sim):
    """Stop the setpoint stream; returns when the autopilot reacts (or 10 s pass)."""
    last = sim.ap.last_setpoint_s
    sim.run(10.0, until=lambda: sim.ap.mode != "OFFBOARD" or not sim.ap.armed)
    return last, sim.t


# ----------------------------------------------------------------------------- offboard loss

@pytest.mark.parametrize("obl_act", failsafe.PILOT_MODE_ACTIONS)
@pytest.mark.parametrize("rcl_act,mode,armed", [(2, "AUTO.RTL", True), (3, "AUTO.LAND", True),
                                                (1, "AUTO.LOITER", True), (6, "OFFBOARD", False)])
def test_offboard_loss_to_a_pilot_mode_without_rc_takes_nav_rcl_act_at_once(obl_act, rcl_act, mode, armed):
    sim = Sim(COM_OBL_RC_ACT=obl_act, NAV_RCL_ACT=rcl_act)
    sim.fly_offboard()
    last, reacted = lose_offboard(sim)
    assert reacted - last == pytest.approx(0.5 + 1.0, abs=TICK_S + 1e-9)  # the stream timeout + COM_OF_LOSS_T
    assert (sim.ap.mode, sim.ap.armed) == (mode, armed)
    assert "Failsafe activated" in texts(sim)


def test_offboard_loss_by_default_returns_home_and_lands():
    sim = Sim()  # COM_OBL_RC_ACT 0 (Position mode), no RC, NAV_RCL_ACT 2 (Return)
    sim.fly_offboard()
    lose_offboard(sim)
    assert sim.ap.mode == "AUTO.RTL"
    assert sim.run(40.0, until=lambda: not sim.ap.armed)
    assert sim.z < 0.15


def test_offboard_loss_to_a_pilot_mode_with_manual_control_flies_posctl():
    sim = Sim(COM_OBL_RC_ACT=0)
    sim.fly_offboard()
    sticks = streams((0.1, lambda: manual_control(sim)))  # a pilot's sticks, no setpoints
    assert sim.run(10.0, stream=sticks, until=lambda: sim.ap.mode != "OFFBOARD")
    assert sim.ap.mode == "POSCTL" and sim.ap.armed


def test_offboard_loss_to_hold_stays_in_hold():
    sim = Sim(COM_OBL_RC_ACT=5)
    sim.fly_offboard()
    lose_offboard(sim)
    sim.run(10.0)
    assert sim.ap.mode == "AUTO.LOITER" and sim.ap.armed


def test_offboard_loss_with_nav_rcl_act_disabled_does_nothing():
    sim = Sim(COM_OBL_RC_ACT=0, NAV_RCL_ACT=0)
    sim.fly_offboard()
    sim.run(3.0)
    assert sim.ap.mode == "OFFBOARD" and sim.ap.armed
    assert "Failsafe activated" not in texts(sim)


# ----------------------------------------------------------------------------- data-link loss

def fly_offboard_with_gcs(sim):
    gcs_heartbeat(sim)
    sim.fly_offboard()
    return streams((STREAM_PERIOD_S, sim.hover_stream), (1.0, lambda: gcs_heartbeat(sim)))


@pytest.mark.parametrize("fail_act_t_s", [5.0, 0.0])
def test_gcs_heartbeat_lost_with_nav_dll_act_2_returns_after_com_fail_act_t(fail_act_t_s):
    sim = Sim(NAV_DLL_ACT=2, COM_FAIL_ACT_T=fail_act_t_s)
    hover_and_gcs = fly_offboard_with_gcs(sim)
    sim.run(3.0, stream=hover_and_gcs)
    assert sim.ap.mode == "OFFBOARD" and not sim.ap.gcs_lost
    last_gcs = sim.ap.gcs_heartbeat_s
    assert sim.run(20.0, stream=sim.hover_stream, until=lambda: sim.ap.mode != "OFFBOARD")
    assert sim.t - last_gcs == pytest.approx(10.0, abs=TICK_S + 1e-9)  # COM_DL_LOSS_T
    assert "Connection to ground station lost" in texts(sim)
    if fail_act_t_s:
        assert sim.ap.mode == "AUTO.LOITER"
        assert "Failsafe activated: entering Hold for 5 seconds" in texts(sim)
        held_from = sim.t
        assert sim.run(6.0, stream=sim.hover_stream, until=lambda: sim.ap.mode != "AUTO.LOITER")
        assert sim.t - held_from == pytest.approx(fail_act_t_s, abs=TICK_S + 1e-9)
    assert sim.ap.mode == "AUTO.RTL" and sim.ap.armed


def test_gcs_heartbeat_lost_with_nav_dll_act_0_does_nothing():
    sim = Sim()  # NAV_DLL_ACT 0: PX4's default
    sim.fly_offboard()  # no GCS heartbeat after the first: lost after 10 s
    gcs_heartbeat(sim)
    sim.run(12.0, stream=sim.hover_stream)
    assert sim.ap.gcs_lost and "Connection to ground station lost" in texts(sim)
    assert sim.ap.mode == "OFFBOARD" and sim.ap.armed


def test_gcs_loss_ignored_in_offboard_with_com_dll_except_4():
    sim = Sim(NAV_DLL_ACT=3, COM_DLL_EXCEPT=failsafe.EXCEPT_OFFBOARD)
    fly_offboard_with_gcs(sim)
    sim.run(12.0, stream=sim.hover_stream)
    assert sim.ap.gcs_lost and sim.ap.mode == "OFFBOARD"


def test_the_companions_onboard_heartbeat_is_no_ground_station():
    sim = Sim(NAV_DLL_ACT=2)
    sim.run(1.0)
    gcs_heartbeat(sim, mav.MAV_TYPE_ONBOARD_CONTROLLER)  # what offboard fly sends (offboard/link.py)
    assert sim.ap.gcs_lost
    assert sim.command(ARM, 1) == DENIED  # PX4: NAV_DLL_ACT > 0 needs a ground station to arm
    assert "Preflight Fail: No connection to the GCS" in texts(sim)
    gcs_heartbeat(sim)
    assert sim.command(ARM, 1) == ACCEPTED


# ----------------------------------------------------------------------------- RC loss

def fly_offboard_with_sticks(sim):
    manual_control(sim)
    sim.fly_offboard()
    return streams((STREAM_PERIOD_S, sim.hover_stream), (0.1, lambda: manual_control(sim)))


def test_rc_lost_takes_nav_rcl_act_after_com_rc_loss_t_and_a_hold():
    sim = Sim(NAV_RCL_ACT=3)
    hover_and_sticks = fly_offboard_with_sticks(sim)
    sim.run(2.0, stream=hover_and_sticks)
    last_sticks = sim.ap.manual_control_s
    assert sim.run(3.0, stream=sim.hover_stream, until=lambda: sim.ap.mode != "OFFBOARD")
    assert sim.t - last_sticks == pytest.approx(0.5, abs=TICK_S + 1e-9)  # COM_RC_LOSS_T
    assert sim.ap.mode == "AUTO.LOITER" and "Failsafe activated: entering Hold for 5 seconds" in texts(sim)
    assert sim.run(6.0, stream=sim.hover_stream, until=lambda: sim.ap.mode != "AUTO.LOITER")
    assert sim.ap.mode == "AUTO.LAND"


@pytest.mark.parametrize("params", [{"COM_RCL_EXCEPT": failsafe.EXCEPT_OFFBOARD}, {"COM_RC_IN_MODE": 4}])
def test_rc_loss_ignored_in_offboard_by_com_rcl_except_or_without_stick_input(params):
    sim = Sim(**params)
    hover_and_sticks = fly_offboard_with_sticks(sim)
    sim.run(2.0, stream=hover_and_sticks)
    sim.run(8.0, stream=sim.hover_stream)
    assert sim.ap.mode == "OFFBOARD" and sim.ap.armed


def test_no_rc_at_arming_means_no_rc_loss_failsafe():
    sim = Sim()  # the emulator's default: nobody sends MANUAL_CONTROL
    sim.fly_offboard()
    sim.run(8.0, stream=sim.hover_stream)
    assert sim.ap.mode == "OFFBOARD" and "Failsafe activated" not in texts(sim)


def test_a_mode_switch_takes_over_from_a_link_loss_failsafe():
    sim = Sim(NAV_RCL_ACT=2)
    hover_and_sticks = fly_offboard_with_sticks(sim)
    sim.run(1.0, stream=hover_and_sticks)
    assert sim.run(3.0, stream=sim.hover_stream, until=lambda: sim.ap.mode == "AUTO.LOITER")
    assert sim.set_mode("AUTO.LAND") == ACCEPTED  # during the hold: the user's mode wins
    sim.run(7.0)
    assert sim.ap.mode == "AUTO.LAND" and sim.ap.failsafe_pending is None
