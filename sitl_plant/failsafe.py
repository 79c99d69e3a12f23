"""PX4's failsafe decisions, pure: which action a lost link or a lost offboard signal takes.

Read from PX4's commander (src/modules/commander/failsafe/failsafe.cpp and framework.cpp,
PX4 main of 2026-03): `fromNavDllOrRclActParam` (NAV_DLL_ACT, NAV_RCL_ACT),
`fromOffboardLossActParam` and `checkModeFallback` (COM_OBL_RC_ACT, falling through to
NAV_RCL_ACT when there is no manual control), `isFailsafeIgnored` (COM_RCL_EXCEPT,
COM_DLL_EXCEPT) and the delayed Hold of `checkFailsafe`/`getSelectedAction` (COM_FAIL_ACT_T).
The autopilot (sitl_plant.autopilot) decides when; this module says what.
"""
HOLD, RTL, LAND, TERMINATE, DISARM, POSCTL = "hold", "rtl", "land", "terminate", "disarm", "posctl"

# The mode each action flies (TERMINATE and DISARM stop the motors instead).
ACTION_MODES = {HOLD: "AUTO.LOITER", RTL: "AUTO.RTL", LAND: "AUTO.LAND", POSCTL: "POSCTL"}

# NAV_DLL_ACT, NAV_RCL_ACT: 0 disabled (NAV_RCL_ACT's 0 is gone from PX4 main, min 1; PX4
# still reads it as disabled), 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm; any other: none.
_LINK_LOSS_ACTIONS = {1: HOLD, 2: RTL, 3: LAND, 5: TERMINATE, 6: DISARM}
# COM_OBL_RC_ACT: 0 Position, 1 Altitude, 2 Stabilized (pilot modes), 3 Return, 4 Land, 5 Hold,
# 6 Terminate, 7 Disarm; any other value is Position mode, as PX4's switch default.
_OFFBOARD_LOSS_ACTIONS = {3: RTL, 4: LAND, 5: HOLD, 6: TERMINATE, 7: DISARM}
PILOT_MODE_ACTIONS = (0, 1, 2)

# COM_RCL_EXCEPT / COM_DLL_EXCEPT bits (the emulator flies no mission and no external mode)
EXCEPT_MISSION, EXCEPT_AUTO_MODES, EXCEPT_OFFBOARD = 1, 2, 4

# Only these wait COM_FAIL_ACT_T in Hold first; Hold, Disarm and Terminate act at once.
DELAYABLE = (RTL, LAND)
MIN_DELAY_S = 0.1  # PX4: a COM_FAIL_ACT_T of 0.1 s or less is no delay


def link_loss_action(nav_act):
    """NAV_DLL_ACT's or NAV_RCL_ACT's action, or None (disabled)."""
    return _LINK_LOSS_ACTIONS.get(int(nav_act))


def offboard_loss_action(com_obl_rc_act, manual_control_lost, nav_rcl_act):
    """The action on an offboard loss, or None. The pilot modes need a pilot: without manual
    control (no RC, or COM_RC_IN_MODE 4) PX4 takes NAV_RCL_ACT's action instead. The
    emulator flies POSCTL for all three (with sticks centred, as its POSCTL does)."""
    action = int(com_obl_rc_act)
    if action in _OFFBOARD_LOSS_ACTIONS:
        return _OFFBOARD_LOSS_ACTIONS[action]
    return link_loss_action(nav_rcl_act) if manual_control_lost else POSCTL


def loss_ignored(user_mode, except_mask):
    """A link loss ignored in the mode the user asked for (COM_RCL_EXCEPT, COM_DLL_EXCEPT)."""
    if user_mode == "OFFBOARD":
        return bool(except_mask & EXCEPT_OFFBOARD)
    if user_mode.startswith("AUTO."):
        return bool(except_mask & EXCEPT_AUTO_MODES)
    return False


def hold_first_s(action, com_fail_act_t, delayable):
    """How long PX4 holds before `action` [s]: COM_FAIL_ACT_T for the link-loss actions
    (user takeover 'auto') that can wait, 0 for the rest and for the offboard loss (a mode
    fallback, which PX4 never delays)."""
    return com_fail_act_t if delayable and action in DELAYABLE and com_fail_act_t > MIN_DELAY_S else 0.0
