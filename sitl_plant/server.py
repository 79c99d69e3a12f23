"""The emulator: the Plant and the Autopilot in (scaled) real time behind a MAVLink 2 link.

Three parts: the transport (sitl_plant.transport: the socket or serial line, the UART's
pacing, loss and latency), the protocol (sitl_plant.protocol: MAVLink decoded into autopilot
calls, streams, acks and parameters encoded, no socket), and here the clock: `step()`
advances the plant by one step, feeding the autopilot its sensor samples at their rates and
sending each telemetry stream when its interval (emulator time) is due; `run()` steps it to
the wall clock times --speed and reads and answers whatever arrived. Emulator time starts at
boot and runs K times faster under --speed K; every timestamp on the wire is emulator time.

`Emulator(scenario, out=FILE)` has no transport at all: its bytes go to FILE.write and the
caller feeds it parsed messages with handle() and time with step() (a link in memory).
"""
import dataclasses
import time

from offboard import frames
from offboard.transport import mav
from sitl_plant import physics, px4
from sitl_plant.autopilot import Autopilot
from sitl_plant.environment import Plant
from sitl_plant.protocol import (  # noqa: F401 - the emulator's constants, where they were
    CAPABILITIES, CLOCK_STREAMS, CONST_RATE_STREAMS, DEFAULT_INTERVALS, EARTH_RADIUS_M, HOME_ALT_M, HOME_LAT_DEG,
    HOME_LON_DEG, MIN_INTERVAL_S, MSG_IDS, MSG_NAMES, SAMPLE_STREAMS, SENSORS, UNSIGNED_ALLOWED, Protocol,
    allow_unsigned)
from sitl_plant.transport import (COMPONENT_ID, DEFAULT_SOURCE_PORT, DEFAULT_URL, SYSTEM_ID,  # noqa: F401
                                  FaultyLink, Uart)

PLANT_DT_S = 0.001
RATE_MULT_PERIOD_STEPS = 100  # PX4 re-derives its stream rate multiplier about 10 times a second
# numba's physics and PX4 loops (where numba is installed) halve a hovering step (20.6 against
# 39.7 us here: x49 against x25 on one core) and cost 100 MB and 0.7 s at start (importing
# numba, loading its cached functions). Slower than this the source's loops take at most 40% of
# a core, and a process that starts in 0.3 s (every MAVLink test starts one or more) wins.
COMPILED_FROM_SPEED = 10.0
Link = FaultyLink  # its name before the transport moved out


class Battery:
    """3S 2200 mAh LiPo (the paper's): voltage linear in charge used, current from thrust."""
    CAPACITY_MAH = 2200.0
    CELLS = 3

    def __init__(self):
        self.used_mah = 0.0
        self.current_a = 0.0

    def step(self, dt_s, thrust_fraction, armed):
        self.current_a = (0.3 + (20.0 * max(thrust_fraction, 0.0) ** 1.5 if armed else 0.0))
        self.used_mah += self.current_a * dt_s / 3.6

    @property
    def remaining(self):
        return max(0.0, 1.0 - self.used_mah / self.CAPACITY_MAH)

    @property
    def cell_v(self):
        return 3.5 + 0.7 * self.remaining - 0.01 * self.current_a


class Emulator:
    """The plant and the autopilot on the emulator's clock, with their MAVLink protocol.

    url, speed, loss_pct, latency_ms: the transport (sitl_plant.transport.FaultyLink), or
    out: a file-like object that takes the encoded bytes instead (no transport, no run())."""

    def __init__(self, scenario, url=None, speed=1.0, signing_key=None, loss_pct=0.0, latency_ms=0.0, out=None):
        self.scenario = scenario
        self.speed = speed
        plant_model = physics.vehicle_model(scenario.plant)
        x0 = physics.hover_state(0.0, 0.0, 0.0, scenario.trajectory.yaw_rad, plant_model)
        for i in (physics.M1, physics.M2, physics.M3, physics.M4):
            x0[i] = 0.0
        # the same flight either way, to the last bit; in memory its caller steps it as fast as it can
        compiled = out is not None or speed >= COMPILED_FROM_SPEED
        self.plant = Plant(scenario, plant_model, scenario.wind.seed, PLANT_DT_S, x0, compiled=compiled, ground=True)
        gps_dt = self.plant.gps.period_steps * PLANT_DT_S
        imu_dt = self.plant.imu.period_steps * PLANT_DT_S
        self.params = px4.Params(px4.param_table(scenario.vehicle.hover_thrust, scenario)
                                 + px4.cascade_param_table(scenario.vehicle.autopilot_params))
        # PX4's own controllers fly EKF2's output, predicted to now; on the raw GPS they
        # compensate its known delay (as EKF2_GPS_DELAY)
        fused = self.plant.estimate is not None
        self.ap = Autopilot(scenario.vehicle, self.params, gps_dt, imu_dt,
                            gps_delay_s=0.0 if fused else scenario.gps.delay_s, compiled=compiled)
        self.params.values["SIM_LOSS_PCT"] = float(loss_pct)
        self.params.values["SIM_LATENCY_MS"] = float(latency_ms)
        self.signing = signing_key is not None
        if out is None:
            self.link = FaultyLink(url, loss_pct, latency_ms, seed=scenario.wind.seed, speed=speed)
            if self.signing:
                self.link.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=allow_unsigned)
            encoder, baud, link_errors = self.link.mav, self.link.baud, lambda: self.link.errors
        else:
            if self.signing:
                raise ValueError("signing needs the emulator's transport")
            self.link = None
            encoder = mav.MAVLink(out, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
            encoder.robust_parsing = True
            baud, link_errors = None, lambda: 0
        if baud:
            self.params.values["SER_TEL2_BAUD"] = baud
        self.battery = Battery()
        self.unix_at_boot = time.time()
        self.gps_valid = False
        self.est_pos = (0.0, 0.0, 0.0)
        self.est_vel = (0.0, 0.0, 0.0)
        self.gps_pos, self.gps_vel = self.est_pos, self.est_vel   # the last GPS sample (GPS_RAW_INT)
        self.att = (0.0, 0.0, 0.0)
        self.rate = (0.0, 0.0, 0.0)
        self.specific_force_frd = (0.0, 0.0, -9.80665)
        self.protocol = Protocol(self, encoder, baud=baud, signing=self.signing, transport_errors=link_errors)
        self.stop = False
        self.slip_s = 0.0

    # ------------------------------------------------------------------ time

    @property
    def t_s(self):
        return self.plant.t_s

    def time_boot_ms(self):
        return int(self.t_s * 1000.0)

    def time_usec(self):
        return int(self.t_s * 1e6)

    def step(self):
        """One plant step, with the autopilot's sensor loops when they are due."""
        p, a = self.plant, self.ap
        t = p.t_s
        fresh = ()
        fused = p.estimate is not None  # the published position: the EKF-like estimate, or the raw GPS
        if p.gps_due():  # at any GPS rate, not only on IMU steps
            self.gps_valid = self.params["SIM_GPS_BLOCK"] == 0
            pos, vel = p.gps_sample(fuse=self.gps_valid)
            if self.gps_valid:
                self.gps_pos, self.gps_vel = pos, vel
                if not fused:
                    self.est_pos, self.est_vel = pos, vel
            a.on_gps(t, *(p.position() if fused else (pos, vel)), valid=self.gps_valid)
            # no fix: no position estimate to publish (PX4 stops it), only the GPS status
            fresh = SAMPLE_STREAMS["gps"] if self.gps_valid and not fused else ("GPS_RAW_INT",)
        if p.imu_due():
            self.att, self.rate = p.imu.sample(p.x)
            self.specific_force_frd = frames.flu_to_frd(*p.imu.specific_force(p.x))
            a.on_imu(t, self.att, self.rate)
            fresh = fresh + SAMPLE_STREAMS["imu"]
            if fused and self.gps_valid:  # the estimate moves on with the IMU: its streams at their own rate
                self.est_pos, self.est_vel = p.position()
                fresh = fresh + SAMPLE_STREAMS["estimate"]
        self.protocol.send_due_streams(fresh, t)
        p.advance(a.motor_cmd)
        if p.step_index % RATE_MULT_PERIOD_STEPS == 0:
            self.protocol.update_rate_mult()
        if p.step_index % 10 == 0:
            a.tick(p.t_s)
            thrust_fraction = sum(w * w for w in a.motor_cmd) * a.model.thrust_coeff / a.thrust_max_n
            self.battery.step(0.01, thrust_fraction, a.armed)

    def run(self, clock=time.monotonic, sleep=time.sleep):
        """Until stop is set (SIGINT/SIGTERM): real time x speed, against the transport.
        clock and sleep: the wall clock and how to wait on it (a test drives its own)."""
        if self.link is None:
            raise RuntimeError("an emulator without a transport is stepped by its caller")
        wall0 = clock()
        max_steps = int(0.05 / PLANT_DT_S * max(self.speed, 1.0))
        while not self.stop:
            elapsed = clock() - wall0
            target = int(elapsed * self.speed / PLANT_DT_S)
            behind = target - self.plant.step_index
            if behind > max_steps:  # cannot keep up: let emulator time slip rather than spiral
                wall0 += (behind - max_steps) * PLANT_DT_S / self.speed
                self.slip_s += (behind - max_steps) * PLANT_DT_S
                behind = max_steps
            for _ in range(behind):
                self.step()
                if self.plant.imu_due():  # read what arrived at least once per control period
                    for msg in self.link.receive():
                        self.handle(msg)
            for msg in self.link.receive():
                self.handle(msg)
            self.announce()
            self.link.flush()  # what this pass encoded: at --speed 1 one step's, faster a few steps'
            next_wall = wall0 + (self.plant.step_index + 1) * PLANT_DT_S / self.speed
            sleep(min(0.002, max(0.0, next_wall - clock())))
        self.link.close()

    # ------------------------------------------------------------------ the protocol's

    def handle(self, msg):
        """A parsed message from a client: into the autopilot (sitl_plant.protocol)."""
        self.protocol.handle(msg)

    def announce(self):
        """The autopilot's events (and refused messages) as STATUSTEXT."""
        self.protocol.announce()

    def send_message(self, name):
        self.protocol.send_message(name)

    def apply_param(self, name):
        """A parameter's effect on the plant and the link (the protocol applies the rest)."""
        v = self.params[name]
        plant = self.plant
        if name == "SIM_WIND_GUST":
            plant.wind.gust_max = v
        elif name in ("SIM_WIND_N", "SIM_WIND_E"):
            north = self.params["SIM_WIND_N"]
            east = self.params["SIM_WIND_E"]
            plant.wind.mean = (east, north, plant.wind.mean[2])
        elif name == "SIM_GPS_NOISE":
            plant.gps.cfg = dataclasses.replace(plant.gps.cfg, noise_std_m=v)
        elif name == "SIM_LOSS_PCT" and self.link is not None:
            self.link.loss = v / 100.0
        elif name == "SIM_LATENCY_MS" and self.link is not None:
            self.link.set_latency_ms(v)
