"""`offboard sim`: the closed loop in one process, one vehicle or a batch.

Rates: plant 1 kHz (RK4), attitude loop at the IMU rate (250 Hz by default), position loop
on each GPS sample (50 Hz; with an EKF-like position estimate, at its rate), starting in
hover at the trajectory's first point. The same function flies one vehicle (floats) or N
vehicles (numpy arrays) with their own seeds and, for the tuner, their own gains.
"""
import collections

import numpy as np

from offboard import compiled as flights
from offboard.config import ACCEL_RATE_HZ, PLANT_RATE_HZ
from offboard.controllers import ACTS_TOLERANCE_S, AttitudeTarget, Reference, controller_for
from offboard.trajectory import Trajectory
from sitl_plant import physics
from sitl_plant.environment import Plant
from sitl_plant.physics import vehicle_model

PLANT_DT_S = 1.0 / PLANT_RATE_HZ

# Columns of the CSV log (DESIGN.md), in order; internals of the laws follow them.
LOG_COLUMNS = ("t", "phase", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
               "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n",
               "x_true", "y_true", "z_true", "roll_true", "pitch_true", "yaw_true",
               "wind_x", "wind_y", "wind_z")


class SimResult:
    """Logged samples (one row per position-loop sample) as arrays: columns[name] has shape
    (rows,) for one vehicle or (rows, N) for a batch. Text column `phase` is all 'track'."""

    def __init__(self, columns, internals, controller, scenario, seeds, effort):
        self.columns, self.internals = columns, internals
        self.controller, self.scenario, self.seeds = controller, scenario, seeds
        self.effort = effort  # None, or {"torque_nm2_s": integral |torque|^2 dt, "accel_m2_s3": integral |a_demand|^2 dt}

    @property
    def samples(self):
        return len(self.columns["t"])


def simulate(scenario, controller_cfg, seeds=None, duration_s=None, log_internals=True, compiled=True,
             attitude_step_rad=None, log_effort=False):
    """Fly `scenario` with `controller_cfg`.

    seeds: None (the scenario's seed, one vehicle), an int (one vehicle), or a sequence of
    ints (a batch of len(seeds) vehicles). controller_cfg gains may hold arrays (N,).
    compiled: with numba installed, fly a batch compiled (offboard.compiled, where it has
    this flight; the same source), else step its physics compiled.
    attitude_step_rad: (roll, pitch, yaw): fly the attitude loop alone, towards these
    references from the trajectory's step_time_s on (level before), the collective thrust
    held at the model's hover thrust (the tuner's first stage, Section 5.1, and Fig. 5);
    None: the scenario trajectory's attitude_step_rad, if it has one.
    log_effort: integrate the squared torque and acceleration demand (eq. 45's effort term;
    off by default: it is the tuner's, and it costs every attitude step).
    """
    if attitude_step_rad is None:
        attitude_step_rad = scenario.trajectory.attitude_step_rad
    batch = seeds is not None and not isinstance(seeds, (int, np.integer))
    if seeds is None:
        seeds = scenario.wind.seed
    n = len(seeds) if batch else None
    like = np.zeros(n) if batch else 0.0
    duration_s = scenario.duration_s if duration_s is None else duration_s

    plant_model = vehicle_model(scenario.plant)
    autopilot_mixer_model = vehicle_model(scenario.vehicle)   # the mixer knows the model, not the plant

    traj = Trajectory(scenario.trajectory)
    pos0, _, _ = traj.at(0.0)
    yaw0 = traj.yaw_rad
    x = physics.hover_state(pos0[0], pos0[1], pos0[2], yaw0 + scenario.start_yaw_error_rad, plant_model, n=n)
    # a heavier or lighter plant than the model starts at the model's hover motor speed:
    # the mismatch is the controller's to find, as on a real take-off into hover
    w_model = autopilot_mixer_model.hover_motor_rad_s
    for i in (physics.M1, physics.M2, physics.M3, physics.M4):
        x[i] = w_model
    # one vehicle on floats: numba's import would cost `sim` more than its step saves
    plant = Plant(scenario, plant_model, seeds, PLANT_DT_S, x, compiled=compiled and batch)
    x = plant.x  # the state it steps in place
    imu = plant.imu

    position_period = plant.position_period_steps  # the GPS's, or the estimate's
    ctrl = controller_for(controller_cfg, scenario, position_period * PLANT_DT_S, imu.period_steps * PLANT_DT_S,
                          # the attitude steps are the controller's own attitude law's (its tuning, Fig. 5)
                          attitude_loop="controller" if attitude_step_rad is not None else scenario.attitude_loop)
    att0 = physics.euler_from_state(x)
    ctrl.reset((x[physics.PX], x[physics.PY], x[physics.PZ]), (like, like, like), att0)
    # a link: the sample reaches the companion, and its command the autopilot, each
    # link_latency_s late; the companion predicts over the round trip, as `fly` measures it
    round_trip_s = 2.0 * scenario.link_latency_s
    ctrl.actuation_delay_s = round_trip_s
    in_flight = collections.deque()  # (when it acts [s], attitude target) on the way up
    acting = ctrl.target

    steps = int(round(duration_s * PLANT_RATE_HZ))
    rows = steps // position_period + 1
    cols = {c: np.empty((rows, n) if batch else rows) for c in LOG_COLUMNS if c != "phase"}
    internals = {}
    row = 0
    motor_cmd = physics.mix(ctrl.target.thrust_n, 0.0 * like, 0.0 * like, 0.0 * like, autopilot_mixer_model)
    att = att0  # the attitude the controller last received
    if attitude_step_rad is not None:
        step_time_s = scenario.trajectory.step_time_s
        hover = ctrl.target
        stepped = AttitudeTarget(*attitude_step_rad, hover.thrust_n)
    accel_period_steps = imu.period_steps * max(1, int(round(scenario.imu.rate_hz / ACCEL_RATE_HZ)))
    accel_period_s = accel_period_steps * PLANT_DT_S
    if compiled and flights.supported(ctrl, plant, log_internals):
        out, torque_sq, accel_sq = flights.fly(
            plant, ctrl, traj, autopilot_mixer_model, steps, position_period, accel_period_steps,
            *(((hover, stepped), step_time_s) if attitude_step_rad is not None else ()))
        return SimResult(dict(zip((c for c in LOG_COLUMNS if c != "phase"), out)), {}, controller_cfg.name,
                         scenario.name, seeds, {"torque_nm2_s": torque_sq, "accel_m2_s3": accel_sq} if log_effort else None)
    attitude_dt_s = imu.period_steps * PLANT_DT_S
    torque_sq = accel_sq = 0.0 * like
    for i in range(steps + 1):
        if plant.gps_due():
            plant.gps_sample()
        if plant.position_due():  # the position loop on each position sample, at any rate (not only on IMU steps)
            pos, vel = plant.position()
            t = plant.t_s
            rp, rv, ra = traj.at(t)
            if attitude_step_rad is None:
                # the reference of when this sample's command acts (the position loop predicts to
                # then), with the entry's catch-up; the log keeps the trajectory, the one scored
                ref = Reference(*traj.command_at(t + round_trip_s), yaw0)
                target = ctrl.update_position(pos, vel, ref, t)
                if round_trip_s:
                    in_flight.append((t + round_trip_s, AttitudeTarget(target.roll, target.pitch, target.yaw,
                                                                       target.thrust_n)))
                    ctrl.set_target(acting)
                if log_effort:
                    ax, ay, az = ctrl.accel_demand
                    accel_sq = accel_sq + (ax * ax + ay * ay + az * az) * (position_period * PLANT_DT_S)
            else:
                target = stepped if t >= step_time_s - 1e-9 else hover
                ctrl.set_target(target)
            values = (t, pos[0], pos[1], pos[2], vel[0], vel[1], vel[2]) + tuple(att) + (
                rp[0], rp[1], rp[2], target.roll, target.pitch, target.yaw, target.thrust_n,
                x[physics.PX], x[physics.PY], x[physics.PZ]) + physics.euler_from_state(x) + plant.wind.value
            for name, value in zip(cols, values):
                cols[name][row] = value
            if log_internals:
                for name, value in ctrl.internals().items():
                    internals.setdefault(name, np.empty((rows, n) if batch else rows))[row] = value
            row += 1
            if i == steps:
                break
        if plant.imu_due():
            while in_flight and in_flight[0][0] <= plant.t_s + ACTS_TOLERANCE_S:  # arrived at the autopilot
                acting = in_flight.popleft()[1]
                ctrl.set_target(acting)
            att, rate = imu.sample(x)
            if ctrl.accel_aided and i % accel_period_steps == 0:  # at HIGHRES_IMU's rate, as `fly` has it
                ctrl.observe_specific_force(imu.specific_force(x, accel_period_s), att, plant.t_s)
            torque = ctrl.update_attitude(att, rate, plant.t_s)
            if log_effort:
                torque_sq = torque_sq + (torque[0] * torque[0] + torque[1] * torque[1] + torque[2] * torque[2]) * attitude_dt_s
            motor_cmd = physics.mix(ctrl.target.thrust_n, torque[0], torque[1], torque[2], autopilot_mixer_model)
        elif i == steps:
            break
        plant.advance(motor_cmd)
    return SimResult({k: v[:row] for k, v in cols.items()}, {k: v[:row] for k, v in internals.items()},
                     controller_cfg.name, scenario.name, seeds,
                     {"torque_nm2_s": torque_sq, "accel_m2_s3": accel_sq} if log_effort else None)

