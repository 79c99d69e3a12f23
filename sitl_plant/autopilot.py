"""A PX4-like autopilot, in pure logic: flight modes, arming rules, offboard enforcement and
failsafe, setpoint handling, and the onboard controllers. No sockets, no clocks: the server
feeds it sensor samples, setpoints and commands with the emulator's time t [s].

Frames inside: ENU world, FLU body (the server converts MAVLink's NED/FRD at the edge).

Onboard control is PX4's cascade in PX4's parameters (offboard.px4.CASCADE_PARAMS, PX4's
defaults unless the vehicle's autopilot_params say otherwise, as an airframe file does):
position P -> velocity PID -> thrust/attitude (PX4's PositionControl, the `pid` law's
PidPosition, MPC_*) -> attitude P -> rate PID -> normalized torque (PX4's AttitudeControl
and RateControl, sitl_plant.multicopter, MC_*) -> torque -> mixer.
Normalized thrust t in [0, 1] makes t * T_max of force (T_max = 4 k_t w_max^2: the motors'
thrust is taken as linear in the command, as PX4's THR_MDL_FAC makes it); the autopilot's
own thrust demand is normalized with MPC_THR_HOVER, so a wrong MPC_THR_HOVER mis-scales it
as on PX4 (its integrators then make up the difference). Normalized torques (the rate
loop's, and torque setpoints) are scaled by the torque of one normalized unit of PX4's
control allocation (offboard.config.torque_max_nm).
"""
import math

from offboard.config import ControllerConfig, Limits
from offboard.controllers import AttitudeTarget, Reference, make_controller
from sitl_plant import failsafe, multicopter, physics

MAV_RESULT_ACCEPTED, MAV_RESULT_TEMPORARILY_REJECTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED, \
    MAV_RESULT_FAILED = 0, 1, 2, 3, 4
SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_NOTICE, SEVERITY_INFO = 2, 4, 5, 6
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4

OFFBOARD_STREAM_TIMEOUT_S = 0.5   # PX4: a setpoint older than this is no signal (the 2 Hz proof of life)
FORCE_DISARM_MAGIC = 21196
HOLD_MODES = ("POSCTL", "AUTO.LOITER")
RTL_ARRIVED_M = 2.0  # RTL descends within this of home (PX4's NAV_ACC_RAD default)


class Setpoint:
    """An offboard setpoint, ENU/FLU. kind: attitude | rates | torque | position."""
    __slots__ = ("kind", "t_s", "roll", "pitch", "yaw", "rates", "thrust_norm", "torque_norm",
                 "pos", "vel", "acc", "yaw_rate_ff")

    def __init__(self, kind, t_s, **fields):
        self.kind, self.t_s = kind, t_s
        self.roll = self.pitch = self.yaw = 0.0
        self.rates = self.torque_norm = (0.0, 0.0, 0.0)
        self.thrust_norm = 0.0
        self.pos = self.vel = self.acc = None
        self.yaw_rate_ff = 0.0
        for k, v in fields.items():
            setattr(self, k, v)


# PX4's position-loop parameters -> (axes, field of the pid law's PidPosition)
POSITION_GAIN_PARAMS = {
    "MPC_XY_P": (("x", "y"), "kp_pos"), "MPC_Z_P": (("z",), "kp_pos"),
    **{f"MPC_{name}_VEL_{k}_ACC": (axes, f"k{k.lower()}_vel")
       for name, axes in (("XY", ("x", "y")), ("Z", ("z",))) for k in ("P", "I", "D")},
}


def position_loop_config(params):
    """PX4's position loop as the `pid` law's config: MPC_* in the law's own units (PX4's
    PositionControl works in m/s^2 per m/s too); no attitude law (the autopilot flies PX4's)."""
    position = {axis: {} for axis in ("x", "y", "z")}
    for name, (axes, field) in POSITION_GAIN_PARAMS.items():
        for axis in axes:
            position[axis][field] = params[name]
    limits = Limits(tilt_max_rad=math.radians(params["MPC_TILTMAX_AIR"]), speed_max_m_s=params["MPC_XY_VEL_MAX"],
                    rate_max_rad_s=math.radians(params["MC_ROLLRATE_MAX"]), ang_accel_max_rad_s2=(math.inf,) * 3)
    return ControllerConfig(name="pid", path="", reference_feedforward=True,
                            position=position, attitude=None, limits=limits, origin="PX4's MPC_* parameters")


class Autopilot:
    def __init__(self, vehicle_cfg, params, gps_dt_s, imu_dt_s, gps_delay_s=0.0, compiled=False):
        self.model = physics.vehicle_model(vehicle_cfg)
        self.mixer = physics.mixer_of(self.model)
        self.params = params
        self.gps_dt_s, self.imu_dt_s = gps_dt_s, imu_dt_s
        # PX4's EKF2 fuses the GPS at its delay and predicts to now for its own controllers:
        # the onboard cascade compensates the same known delay (EKF2_GPS_DELAY)
        self.ctrl = make_controller(position_loop_config(params), vehicle_cfg, gps_dt_s, imu_dt_s, gps_delay_s)
        self.attitude_rate = multicopter.AttitudeRateControl(multicopter.AttitudeRateGains(params), imu_dt_s,
                                                             compiled=compiled)
        self.thrust_max_n = vehicle_cfg.thrust_max_n
        self.weight_n = vehicle_cfg.hover_thrust_n
        self.torque_max = vehicle_cfg.torque_max_nm  # the torque of one normalized unit (PX4's allocation)
        self.mode = "POSCTL"
        self.armed = False
        self.landed = True
        self.events = []                 # (severity, text) waiting for STATUSTEXT
        self.setpoint = None
        self.stream_start_s = None
        self.last_setpoint_s = -math.inf
        self.pos = self.vel = None       # estimate from the last GPS sample, ENU
        self.att = (0.0, 0.0, 0.0)
        self.rate = (0.0, 0.0, 0.0)
        self.gps_ok = False
        self.hold_point = (0.0, 0.0, 0.0)
        self.hold_yaw = 0.0
        self.ref_z = 0.0
        self.rtl_descending = False      # AUTO.RTL: over home, coming down
        self.takeoff_z = 0.0
        self.failsafe_since_s = None     # in a failsafe's mode since then (HEARTBEAT: critical)
        self.failsafe_pending = None     # (action, due time [s]): holding first (COM_FAIL_ACT_T)
        self.user_mode = self.mode       # the mode last asked for: the link-loss exceptions go by it
        self.offboard_loss_handled = False
        self.gcs_heartbeat_s = None      # last GCS heartbeat (MAV_TYPE_GCS), None: never one
        self.gcs_lost = True             # as PX4 boots: no ground station until its first heartbeat
        self.manual_control_s = None     # last MANUAL_CONTROL (the emulator's only stick input)
        self.manual_lost_at_arming = True
        self.link_failsafes = set()      # the link losses acted on, until their link is back
        self.landed_since_s = None
        self.ground_since_s = None
        self.motor_cmd = (0.0, 0.0, 0.0, 0.0)
        self._controller_fresh = True

    # ------------------------------------------------------------------ state

    def say(self, severity, text):
        self.events.append((severity, text))

    def landed_state(self):
        if self.landed:
            return LANDED_ON_GROUND
        if self.mode == "AUTO.TAKEOFF":
            return LANDED_TAKEOFF
        if self.mode == "AUTO.LAND":
            return LANDED_LANDING
        return LANDED_IN_AIR

    def stream_ok(self, t):
        """The offboard signal: a setpoint with thrust in the last 0.5 s, from a stream with no
        gap over 0.5 s that has lasted SIM_OF_WARMUP_T. PX4's firmware (its offboard check)
        wants only a recent setpoint, so the default warm-up is 0 and MAVSDK's offboard.start()
        right after the first setpoint works as on PX4; its user guide speaks of a second of
        streaming: SIM_OF_WARMUP_T = 1 enforces that."""
        return (self.stream_start_s is not None and t - self.last_setpoint_s < OFFBOARD_STREAM_TIMEOUT_S
                and t - self.stream_start_s >= self.params["SIM_OF_WARMUP_T"] - 1e-9)

    def _set_mode(self, mode, t, why=""):
        if mode == self.mode:
            return
        self.mode = mode
        self.rtl_descending = False
        if self.pos is not None:
            self.hold_point = self.pos
            self.hold_yaw = self.att[2]
            self.ref_z = self.pos[2]
        self._controller_fresh = True
        self.say(SEVERITY_INFO, f"Mode {mode}{': ' + why if why else ''}")

    def _arm(self, t):
        self.armed = True
        self.landed_since_s = t
        self._controller_fresh = True
        self.attitude_rate.reset()  # PX4 holds its rate integrators at zero while disarmed
        self.say(SEVERITY_INFO, "Armed")

    def _disarm(self, why):
        self.armed = False
        self.say(SEVERITY_INFO, f"Disarmed{': ' + why if why else ''}")
        self._end_failsafe()

    def _end_failsafe(self):
        self.failsafe_since_s = self.failsafe_pending = None

    # ------------------------------------------------------------------ inputs

    def on_setpoint(self, sp):
        """A new offboard setpoint; one with a non-finite field is dropped (no signal)."""
        values = [sp.roll, sp.pitch, sp.thrust_norm, sp.yaw_rate_ff, *sp.rates, *sp.torque_norm,
                  *(sp.pos or ()), *(sp.vel or ()), *(sp.acc or ())] + ([sp.yaw] if sp.yaw is not None else [])
        if not all(map(math.isfinite, values)):
            return
        t = sp.t_s
        self.offboard_loss_handled = False
        if t - self.last_setpoint_s >= OFFBOARD_STREAM_TIMEOUT_S:
            self.stream_start_s = t
        self.last_setpoint_s = t
        self.setpoint = sp

    def on_gcs_heartbeat(self, t):
        """A HEARTBEAT of MAV_TYPE_GCS (PX4 counts no other type for the data link)."""
        if self.gcs_lost and self.gcs_heartbeat_s is not None:
            self.say(SEVERITY_INFO, "GCS connection regained")
        self.gcs_lost = False
        self.gcs_heartbeat_s = t

    def on_manual_control(self, t):
        """A MANUAL_CONTROL message: stick input, when COM_RC_IN_MODE takes MAVLink's (not 0,
        RC only: the emulator has no RC receiver; not 4, disabled). Its sticks are not flown."""
        if self.params["COM_RC_IN_MODE"] not in (0, 4):
            self.manual_control_s = t

    def manual_control_lost(self, t):
        return self.manual_control_s is None or t - self.manual_control_s > self.params["COM_RC_LOSS_T"]

    def on_gps(self, t, pos, vel, valid=True):
        was_ok, self.gps_ok = self.gps_ok, valid
        if not valid:
            if was_ok and self.armed and not self.landed and self.mode != "OFFBOARD":
                # no position: PX4 lands without it; here, level and a little under the hover thrust
                self.say(SEVERITY_CRITICAL, "Failsafe: no position, descending")
                self._set_mode("AUTO.LAND", t, "failsafe: no position")
                self._controller_fresh = False
                hover_n = self.weight_n
                self.ctrl.set_target(AttitudeTarget(0.0, 0.0, self.att[2], 0.9 * hover_n))
            return
        self.pos, self.vel = pos, vel
        if self.landed and self.armed and pos[2] > 0.3:
            self.landed = False
            self.landed_since_s = None
            self.say(SEVERITY_INFO, "Takeoff detected")
        if not self.armed:
            return
        ref = self._position_reference(t)
        if ref is not None:
            if self._controller_fresh:
                self.ctrl.reset(pos, vel, self.att)
                self._controller_fresh = False
            self.ctrl.adapt_thrust = not self.landed  # as PX4's hover thrust estimator, in the air only
            self.ctrl.update_position(pos, vel, ref, t)
            # the autopilot's thrust demand, normalized with MPC_THR_HOVER (see module doc)
            target = self.ctrl.target
            thrust_norm = target.thrust_n / self.weight_n * self.params["MPC_THR_HOVER"]
            target.thrust_n = thrust_norm * self.thrust_max_n

    def _position_reference(self, t):
        """The onboard position reference for the current mode, or None (no position loop)."""
        if self.mode == "OFFBOARD":
            sp = self.setpoint
            if sp is None or sp.kind != "position":
                return None
            pos = sp.pos if sp.pos is not None else self.hold_point
            vel = sp.vel if sp.vel is not None else (0.0, 0.0, 0.0)
            if sp.pos is None and sp.vel is not None:  # velocity only: move the hold point
                self.hold_point = tuple(h + v * self.gps_dt_s for h, v in zip(self.hold_point, vel))
                pos = self.hold_point
            # the acceleration, when given, is the velocity loop's feedforward (PX4's MPC adds it
            # to the velocity PID's output), as the velocity is the position loop's
            acc = sp.acc if sp.acc is not None else (0.0, 0.0, 0.0)
            return Reference(pos, vel, acc, sp.yaw if sp.yaw is not None else self.hold_yaw)
        if self.landed and self.mode != "AUTO.TAKEOFF":
            return None
        hx, hy, hz = self.hold_point
        vz = 0.0
        if self.mode == "AUTO.TAKEOFF":
            speed = self.params["MPC_TKO_SPEED"]
            self.ref_z = min(self.ref_z + speed * self.gps_dt_s, self.takeoff_z)
            vz = speed if self.ref_z < self.takeoff_z else 0.0
            hz = self.ref_z
        elif self.mode in ("AUTO.LAND", "AUTO.RTL"):
            if self.mode == "AUTO.RTL":
                hx, hy = 0.0, 0.0  # home is the origin of the local frame
                # as PX4's RTL: return at altitude, then descend over home and keep descending
                # (a gust that pushes it off does not send it back up)
                self.rtl_descending = self.rtl_descending or math.hypot(self.pos[0], self.pos[1]) <= RTL_ARRIVED_M
            if self.mode == "AUTO.LAND" or self.rtl_descending:
                speed = self.params["MPC_LAND_SPEED"]
                self.ref_z = self.ref_z - speed * self.gps_dt_s
                vz = -speed
                hz = self.ref_z
        return Reference((hx, hy, hz), (0.0, 0.0, vz), (0.0, 0.0, 0.0), self.hold_yaw)

    def on_imu(self, t, att, rate):
        """Attitude/rate loops at the IMU rate; returns the 4 motor speed commands."""
        self.att, self.rate = att, rate
        model = self.model
        if not self.armed:
            self.motor_cmd = (0.0, 0.0, 0.0, 0.0)
            return self.motor_cmd
        idle = (model.motor_min_rad_s,) * 4
        sp = self.setpoint if self.mode == "OFFBOARD" else None
        loops, unit = self.attitude_rate, self.torque_max
        if sp is not None and sp.kind != "position":
            thrust_n = sp.thrust_norm * self.thrust_max_n
            if self._controller_fresh:
                self.ctrl.reset(self.pos or (0.0, 0.0, 0.0), self.vel or (0.0, 0.0, 0.0), att)
                self._controller_fresh = False
            if sp.kind == "torque":
                motors = loops.allocate(sp.torque_norm, thrust_n, unit, self.mixer)
            else:
                if sp.kind == "rates":
                    rate_max = loops.g.rate_max  # as PX4's MC_*RATE_MAX
                    rate_sp = tuple(min(max(r, -lim), lim) for r, lim in zip(sp.rates, rate_max))
                else:
                    self.ctrl.set_target(AttitudeTarget(sp.roll, sp.pitch, sp.yaw, thrust_n))
                    rate_sp = loops.rate_setpoint(att, (sp.roll, sp.pitch, sp.yaw), sp.yaw_rate_ff)
                motors = loops.motors(rate_sp, rate, self.landed, thrust_n, unit, self.mixer)
        elif self.landed and self.mode != "AUTO.TAKEOFF" and not (sp is not None and sp.kind == "position"):
            self._controller_fresh = True
            self.motor_cmd = idle
            return idle
        elif self._controller_fresh or self.pos is None:
            self.motor_cmd = idle if self.landed else self.motor_cmd
            return self.motor_cmd
        else:
            self.ctrl.observe_attitude(att, t)  # the position loop's prediction follows the tilt flown
            target = self.ctrl.target
            rate_sp = loops.rate_setpoint(att, (target.roll, target.pitch, target.yaw))
            motors = loops.motors(rate_sp, rate, self.landed, target.thrust_n, unit, self.mixer)
        if not (math.isfinite(motors[0]) and math.isfinite(motors[1]) and math.isfinite(motors[2])
                and math.isfinite(motors[3])):
            motors = idle  # never let a NaN reach the motors
            self._controller_fresh = True  # and start the loops again from the state
            loops.reset()
        self.motor_cmd = motors
        return motors

    def cascade_params_changed(self, name):
        """A parameter of the onboard cascade was set: its loops fly the new value from now on."""
        if name in multicopter.ATTITUDE_RATE_PARAMS:
            self.attitude_rate.set_gains(multicopter.AttitudeRateGains(self.params))
        elif name in POSITION_GAIN_PARAMS:
            axes, field = POSITION_GAIN_PARAMS[name]
            for axis in axes:  # the law holds these dicts
                self.ctrl.cfg.position[axis][field] = self.params[name]
        elif name == "MPC_TILTMAX_AIR":
            self.ctrl.tilt_max_rad = math.radians(self.params[name])
            self.ctrl.tan_tilt_max = math.tan(self.ctrl.tilt_max_rad)
        elif name == "MPC_XY_VEL_MAX":
            self.ctrl.position.speed_max = self.params[name]

    # ------------------------------------------------------------------ time

    def tick(self, t):
        """Rules that run on time: the failsafes (offboard, RC and data-link loss), landing,
        auto-disarm."""
        p = self.params
        if self.mode == "OFFBOARD" and self.armed and not self.offboard_loss_handled:
            lost_for = t - self.last_setpoint_s - OFFBOARD_STREAM_TIMEOUT_S
            if lost_for > p["COM_OF_LOSS_T"]:
                self._offboard_lost(t)
        self._link_failsafes(t)
        if self.failsafe_pending is not None and t >= self.failsafe_pending[1]:
            action = self.failsafe_pending[0]
            self.failsafe_pending = None
            self._set_mode(failsafe.ACTION_MODES[action], t, "failsafe")
        if self.mode == "AUTO.TAKEOFF" and self.pos is not None and abs(self.pos[2] - self.takeoff_z) < 0.3:
            self._set_mode("AUTO.LOITER", t, "takeoff complete")
            self.user_mode = self.mode  # as PX4: the takeoff hands over to Hold
            self.hold_point = (self.hold_point[0], self.hold_point[1], self.takeoff_z)
        # landed: low and not descending for 1 s in a mode that is trying to come down
        if self.armed and not self.landed and self.pos is not None:
            low = self.pos[2] < 0.15 and abs(self.vel[2]) < 0.3
            descending_mode = self.mode in ("AUTO.LAND", "AUTO.RTL") or self.ctrl.target is None \
                or self.ctrl.target.thrust_n < 0.8 * self.weight_n
            if low and descending_mode:
                self.ground_since_s = self.ground_since_s if self.ground_since_s is not None else t
                if t - self.ground_since_s > 1.0:
                    self.landed = True
                    self.landed_since_s = t
                    self.say(SEVERITY_INFO, "Landing detected")
            else:
                self.ground_since_s = None
        if self.armed and self.landed and self.landed_since_s is not None and p["COM_DISARM_LAND"] >= 0 \
                and self.mode in ("AUTO.LAND", "AUTO.RTL") and t - self.landed_since_s > p["COM_DISARM_LAND"]:
            self._disarm("landed")

    def _offboard_lost(self, t):
        """COM_OBL_RC_ACT, at once (PX4's mode fallback is never delayed); its pilot modes
        fall through to NAV_RCL_ACT without manual control. Acted on once per loss."""
        p = self.params
        self.offboard_loss_handled = True
        action = failsafe.offboard_loss_action(p["COM_OBL_RC_ACT"], self.manual_control_lost(t), p["NAV_RCL_ACT"])
        if action is not None:  # None (NAV_RCL_ACT 0): PX4 does nothing; the last setpoint stays
            self._failsafe(t, action, "offboard lost", delayable=False)

    def _link_failsafes(self, t):
        """RC loss (NAV_RCL_ACT after COM_RC_LOSS_T) and GCS data-link loss (NAV_DLL_ACT after
        COM_DL_LOSS_T without a GCS heartbeat), as PX4's checkStateAndMode: each acts once
        when it begins, and again only after its link came back and was lost again."""
        p = self.params
        manual_lost = self.manual_control_lost(t)
        if not self.armed or not manual_lost:
            self.manual_lost_at_arming = manual_lost  # PX4: lost when arming means optional
        if not self.gcs_lost and self.gcs_heartbeat_s is not None and t - self.gcs_heartbeat_s > p["COM_DL_LOSS_T"]:
            self.gcs_lost = True
            self.say(SEVERITY_INFO, "Connection to ground station lost")
        rc_failed = manual_lost and p["COM_RC_IN_MODE"] != 4 and not self.manual_lost_at_arming \
            and not failsafe.loss_ignored(self.user_mode, p["COM_RCL_EXCEPT"])
        gcs_failed = self.gcs_lost and self.user_mode != "AUTO.LAND" \
            and not failsafe.loss_ignored(self.user_mode, p["COM_DLL_EXCEPT"])
        for cause, failed, nav_act in (("manual control lost", rc_failed, p["NAV_RCL_ACT"]),
                                       ("GCS connection lost", gcs_failed, p["NAV_DLL_ACT"])):
            action = failsafe.link_loss_action(nav_act) if failed and self.armed else None
            if action is None:
                self.link_failsafes.discard(cause)
            elif cause not in self.link_failsafes:
                self.link_failsafes.add(cause)
                self._failsafe(t, action, cause, delayable=True)

    def _failsafe(self, t, action, cause, delayable):
        """Take `action` (sitl_plant.failsafe), first holding COM_FAIL_ACT_T when PX4 would;
        STATUSTEXT as PX4's (its events' longer texts go out as MAVLink events, not here)."""
        if action in (failsafe.DISARM, failsafe.TERMINATE):  # the motors stop: the vehicle falls
            self.say(SEVERITY_CRITICAL, "Failsafe activated")
            self._disarm(f"failsafe: {cause}" if action == failsafe.DISARM else f"flight termination: {cause}")
            return
        hold_s = failsafe.hold_first_s(action, self.params["COM_FAIL_ACT_T"], delayable)
        if hold_s > 0.0:
            self.say(SEVERITY_CRITICAL, f"Failsafe activated: entering Hold for {int(hold_s + 0.5)} seconds")
            self._set_mode("AUTO.LOITER", t, f"failsafe: {cause}")
            self.failsafe_pending = (action, t + hold_s)
        else:
            self.say(SEVERITY_CRITICAL, "Failsafe activated")
            self._set_mode(failsafe.ACTION_MODES[action], t, f"failsafe: {cause}")
        self.failsafe_since_s = t

    # ------------------------------------------------------------------ commands

    def arm_disarm(self, t, arm, force=False):
        if arm:
            if self.armed:
                return MAV_RESULT_ACCEPTED
            if not self.gps_ok or self.pos is None:
                self.say(SEVERITY_CRITICAL, "Arming denied: no GPS position")
                return MAV_RESULT_DENIED
            if self.mode == "OFFBOARD" and not self.stream_ok(t):
                self.say(SEVERITY_CRITICAL, "Arming denied: no offboard signal")
                return MAV_RESULT_DENIED
            if self.gcs_lost and failsafe.link_loss_action(self.params["NAV_DLL_ACT"]) is not None:
                self.say(SEVERITY_WARNING, "Preflight Fail: No connection to the GCS")  # PX4's words
                return MAV_RESULT_DENIED
            self._arm(t)
            return MAV_RESULT_ACCEPTED
        if not self.armed:
            return MAV_RESULT_ACCEPTED
        if not self.landed and not force:
            self.say(SEVERITY_CRITICAL, "Disarming denied: not landed")
            return MAV_RESULT_DENIED
        self._disarm("forced" if force and not self.landed else "")
        return MAV_RESULT_ACCEPTED

    def request_mode(self, t, mode):
        if mode is None:
            return MAV_RESULT_UNSUPPORTED
        if mode == "MANUAL":
            self.say(SEVERITY_CRITICAL, "Mode MANUAL denied: no RC")
            return MAV_RESULT_DENIED
        if mode == "OFFBOARD" and self.armed and not self.stream_ok(t):
            self.say(SEVERITY_CRITICAL, "Switching to OFFBOARD denied: no offboard signal")
            return MAV_RESULT_TEMPORARILY_REJECTED
        if mode == "AUTO.TAKEOFF":
            return self.takeoff(t, math.nan)
        self._user_mode(mode, t)
        return MAV_RESULT_ACCEPTED

    def _user_mode(self, mode, t):
        """A mode the user asked for: it ends a failsafe (PX4's user takeover by mode switch)."""
        self._end_failsafe()
        self.user_mode = mode
        self._set_mode(mode, t)

    def takeoff(self, t, altitude_rel_m):
        if not self.armed:
            self.say(SEVERITY_CRITICAL, "Takeoff denied: disarmed")
            return MAV_RESULT_DENIED
        if self.pos is None:
            return MAV_RESULT_TEMPORARILY_REJECTED
        alt = altitude_rel_m if math.isfinite(altitude_rel_m) and altitude_rel_m > 0.5 else self.params["MIS_TAKEOFF_ALT"]
        self._user_mode("AUTO.TAKEOFF", t)
        self.takeoff_z = alt
        self.ref_z = max(self.pos[2], 0.0)
        self.say(SEVERITY_INFO, f"Takeoff to {alt:.1f} m")
        return MAV_RESULT_ACCEPTED

    def land(self, t):
        """Land mode, in the air or on the ground: there, as PX4, it disarms COM_DISARM_LAND
        after it was last found landed (a companion that aborts before take-off lands)."""
        self._user_mode("AUTO.LAND", t)
        return MAV_RESULT_ACCEPTED
