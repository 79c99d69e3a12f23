"""offboard.px4, the one table of PX4's codes, against pymavlink's own (its common dialect and
mavutil's PX4 mode constants), and the encodings it writes once."""
import math
import os

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

from offboard import px4  # noqa: E402


def test_mode_codes_are_px4s():
    for code, name in px4.MAIN_MODE_NAMES.items():
        assert getattr(mavutil, f"PX4_CUSTOM_MAIN_MODE_{name}") == code
    for code, name in px4.AUTO_SUB_MODE_NAMES.items():
        assert getattr(mavutil, f"PX4_CUSTOM_SUB_MODE_AUTO_{name}") == code


@pytest.mark.parametrize("main, sub, name", [
    (px4.MAIN_POSCTL, 0, "POSCTL"), (px4.MAIN_OFFBOARD, 0, "OFFBOARD"), (px4.MAIN_AUTO, px4.SUB_AUTO_LAND, "AUTO.LAND"),
    (px4.MAIN_AUTO, px4.SUB_AUTO_LOITER, "AUTO.LOITER"), (9, 1, "9/1"), (px4.MAIN_AUTO, 42, "4/42"),
])
def test_mode_names_both_ways(main, sub, name):
    assert px4.mode_name(main, sub) == name
    custom = px4.custom_mode(main, sub)
    assert px4.split_custom_mode(custom) == (main, sub)
    if "/" not in name:
        assert px4.mode_code(name) == (main, sub)
        key = name.split(".")[-1]  # pymavlink's table of PX4's modes names AUTO.LAND just LAND
        assert mavutil.px4_map[key][1:] == (main, sub)


@pytest.mark.parametrize("ours, theirs", [
    ("FLAG_CUSTOM_MODE_ENABLED", "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED"), ("FLAG_AUTO_ENABLED", "MAV_MODE_FLAG_AUTO_ENABLED"),
    ("FLAG_GUIDED_ENABLED", "MAV_MODE_FLAG_GUIDED_ENABLED"), ("FLAG_STABILIZE_ENABLED", "MAV_MODE_FLAG_STABILIZE_ENABLED"),
    ("FLAG_MANUAL_INPUT_ENABLED", "MAV_MODE_FLAG_MANUAL_INPUT_ENABLED"), ("FLAG_SAFETY_ARMED", "MAV_MODE_FLAG_SAFETY_ARMED"),
    ("LANDED_STATE_ON_GROUND", "MAV_LANDED_STATE_ON_GROUND"),
    ("ATT_BODY_ROLL_RATE_IGNORE", "ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE"),
    ("ATT_BODY_PITCH_RATE_IGNORE", "ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE"),
    ("ATT_BODY_YAW_RATE_IGNORE", "ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE"),
    ("ATT_THRUST_BODY_SET", "ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET"),
    ("ATT_THRUST_IGNORE", "ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE"),
    ("ATT_ATTITUDE_IGNORE", "ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE"),
    ("POS_X_IGNORE", "POSITION_TARGET_TYPEMASK_X_IGNORE"), ("POS_VZ_IGNORE", "POSITION_TARGET_TYPEMASK_VZ_IGNORE"),
    ("POS_AZ_IGNORE", "POSITION_TARGET_TYPEMASK_AZ_IGNORE"), ("POS_FORCE_SET", "POSITION_TARGET_TYPEMASK_FORCE_SET"),
    ("POS_YAW_IGNORE", "POSITION_TARGET_TYPEMASK_YAW_IGNORE"),
    ("POS_YAW_RATE_IGNORE", "POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE"),
    ("CAP_COMMAND_INT", "MAV_PROTOCOL_CAPABILITY_COMMAND_INT"),
    ("CAP_PARAM_ENCODE_BYTEWISE", "MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE"),
    ("CAP_SET_ATTITUDE_TARGET", "MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET"),
    ("CAP_SET_POSITION_TARGET_LOCAL_NED", "MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED"),
    ("CAP_MAVLINK2", "MAV_PROTOCOL_CAPABILITY_MAVLINK2"),
    ("PARAM_INT32", "MAV_PARAM_TYPE_INT32"), ("PARAM_REAL32", "MAV_PARAM_TYPE_REAL32"),
])
def test_bits_are_mavlinks(ours, theirs):
    newer = {"ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET": 32}  # in MAVLink since 2021, not in every pymavlink
    assert getattr(px4, ours) == getattr(mav, theirs, newer.get(theirs))


def test_set_actuator_target_capability():
    # MAV_PROTOCOL_CAPABILITY_SET_ACTUATOR_TARGET, 256 (gone from newer dialects with the message)
    assert px4.CAP_SET_ACTUATOR_TARGET == getattr(mav, "MAV_PROTOCOL_CAPABILITY_SET_ACTUATOR_TARGET", 256) == 256


@pytest.mark.parametrize("value", [0, 1, 4, 921600, -1, 2 ** 31 - 1])
def test_int32_parameters_travel_as_their_bit_pattern(value):
    field = px4.param_to_wire(px4.PARAM_INT32, value)
    assert isinstance(field, float)
    assert px4.param_from_wire(px4.PARAM_INT32, field) == value
    if value == 1:
        assert field == pytest.approx(1.401298464324817e-45)  # the smallest subnormal float, as PX4 sends 1


def test_real32_parameters_travel_as_themselves():
    assert px4.param_to_wire(px4.PARAM_REAL32, 0.393) == 0.393
    assert px4.param_from_wire(px4.PARAM_REAL32, 0.5) == 0.5
    assert math.isnan(px4.param_from_wire(px4.PARAM_REAL32, math.nan))
