"""The mission's loop rates and the telemetry they need, shared by `offboard fly` (which asks
for these streams and runs its loops on them) and `offboard check` (which measures them)."""

POSITION_RATE_HZ = 50.0    # the position loop runs on each LOCAL_POSITION_NED
ATTITUDE_RATE_HZ = 250.0   # the attitude loop (rates, torque) runs on each ATTITUDE


def stream_rates(setpoint):
    """The telemetry streams the flight asks for [Hz]: position at the position loop's rate,
    attitude at the attitude loop's (rates, torque) or for the log and the position-loss
    clock (attitude). `offboard check` measures these."""
    return {"LOCAL_POSITION_NED": POSITION_RATE_HZ, "EXTENDED_SYS_STATE": 5.0, "GPS_RAW_INT": 5.0,
            "ATTITUDE": ATTITUDE_RATE_HZ if setpoint != "attitude" else POSITION_RATE_HZ}
