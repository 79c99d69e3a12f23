"""Configs (YAML) loaded into typed, validated, frozen objects.

An unknown key, a missing key or a value out of its bounds is a ConfigError whose message
names the key and the file; the CLI prints it as one line and exits 2.
"""
import dataclasses
import math
import os
import re
from pathlib import Path
from typing import Optional, Tuple

import yaml

from offboard.laws import CISM_RHO, GRAVITY_M_S2, cism_switching_gain
from offboard.px4 import CASCADE_PARAMS, PARAM_AXES, RATE_GAIN_PARAMS, cascade_param_values


def _shipped_configs():
    """The shipped configs: offboard/configs/ in an installed wheel (package data), else the
    top-level configs/ of the source checkout (where they are edited; an editable install)."""
    here = Path(__file__).resolve().parent
    return next((p for p in (here / "configs", here.parent / "configs") if p.is_dir()), here / "configs")


CONFIG_ROOT = Path(os.environ.get("OFFBOARD_CONFIGS") or _shipped_configs())  # OFFBOARD_CONFIGS overrides


class ConfigError(ValueError):
    """A config that cannot be used; the message is one line naming file and key."""


# ----------------------------------------------------------------------------- helpers

def read_text_file(path, error, not_text):
    """A UTF-8 file's text (a byte-order mark dropped), or `error` (an exception class) with
    one line naming the file: not a regular file, unreadable, or binary (then the line says
    `not_text`)."""
    refuse_special_file(path, error)
    try:
        return path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: {not_text}") from None


def refuse_special_file(path, error):
    """`error` with one line where path is a device or a pipe: /dev/zero read on until the
    memory ran out, a FIFO waited for a writer for ever."""
    path = Path(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        raise error(f"{path}: not a regular file (a device or a pipe)")


def _read_yaml(path):
    path = Path(path)
    text = read_text_file(path, ConfigError, "not a text (UTF-8) YAML file")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys at the top level")
    return data


def config_label(path):
    """A config's path as a reader of the repository names it: configs/... for a shipped one."""
    if not path:
        return ""
    try:
        return str(Path(path).resolve().relative_to(CONFIG_ROOT.resolve().parent))
    except ValueError:
        return str(path)


def resolve(kind, name_or_path):
    """A config named by its stem in configs/<kind>/, or given as a path."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        if not candidate.exists():
            raise ConfigError(f"{candidate}: no such {kind[:-1]} file")
        return candidate
    path = CONFIG_ROOT / kind / f"{name_or_path}.yaml"
    if not path.exists():
        known = sorted(p.stem for p in (CONFIG_ROOT / kind).glob("*.yaml"))
        if not known:
            raise ConfigError(f"unknown {kind[:-1]} '{name_or_path}': no {kind} in {CONFIG_ROOT / kind}")
        raise ConfigError(f"unknown {kind[:-1]} '{name_or_path}' (known: {', '.join(known)})")
    return path


def _yaml_text_hint(value):
    """Why YAML gave text where a number was meant: PyYAML reads an exponent without a point
    or a sign (1e9) as a string."""
    match = re.fullmatch(r"([-+]?\d+)(?:\.(\d*))?[eE]([-+]?)(\d+)", value.strip()) if isinstance(value, str) else None
    if match is None:
        return ""
    whole, fraction, sign, exponent = match.groups()
    return f" (YAML reads {value} as text: write it {whole}.{fraction or '0'}e{sign or '+'}{exponent})"


class _Reader:
    """Reads one mapping, tracking which keys were used so unknown ones are reported."""

    def __init__(self, data, path, where=""):
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: '{where or 'top level'}' must be a mapping")
        self.data, self.path, self.where = data, path, where
        self.used = set()

    def _key(self, key):
        return f"{self.where}.{key}" if self.where else key

    def has(self, key):
        return key in self.data

    def raw(self, key, default=dataclasses.MISSING):
        self.used.add(key)
        if key not in self.data:
            if default is dataclasses.MISSING:
                raise ConfigError(f"{self.path}: missing key '{self._key(key)}'")
            return default
        return self.data[key]

    def number(self, key, default=dataclasses.MISSING, lo=None, hi=None, lo_open=False):
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be a finite number, got {value!r}"
                              f"{_yaml_text_hint(value)}")
        value = float(value)
        if lo is not None and (value < lo or (lo_open and value == lo)):
            rel = ">" if lo_open else ">="
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be {rel} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be <= {hi:g}, got {value:g}")
        return value

    def positive(self, key, default=dataclasses.MISSING, hi=None):
        return self.number(key, default, lo=0.0, lo_open=True, hi=hi)

    def vector(self, key, length=3, default=dataclasses.MISSING, lo=None, lo_open=False, hi=None):
        value = self.raw(key, default)
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be a list of {length} numbers")
        sub = _Reader({str(i): v for i, v in enumerate(value)}, self.path, self._key(key))
        return tuple(sub.number(str(i), lo=lo, lo_open=lo_open, hi=hi) for i in range(length))

    def span(self, key, default=dataclasses.MISSING, lo=None, lo_open=False, hi=None):
        """[lo, hi] that a value is drawn uniformly from: both ends within the bounds, lo <= hi."""
        first, last = self.vector(key, length=2, default=default, lo=lo, lo_open=lo_open, hi=hi)
        if last < first:
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be [lo, hi] with lo <= hi, got [{first:g}, {last:g}]")
        return first, last

    def text(self, key, default=dataclasses.MISSING, choices=None):
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be a string")
        if choices is not None and value not in choices:
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be one of {', '.join(choices)}, got '{value}'")
        return value

    def flag(self, key, default=dataclasses.MISSING):
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.path}: '{self._key(key)}' must be true or false")
        return value

    def sub(self, key, default=dataclasses.MISSING):
        value = self.raw(key, default)
        return _Reader(value if value is not None else {}, self.path, self._key(key))

    def done(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ConfigError(f"{self.path}: unknown key '{self._key(unknown[0])}'")


# ----------------------------------------------------------------------------- vehicle

VEHICLE_KEYS = ("mass_kg", "inertia_kg_m2", "arm_length_m", "thrust_coeff", "moment_coeff",
                "drag_coeff", "motor_max_rad_s", "motor_min_rad_s", "motor_time_constant_s",
                "linear_drag_n_per_m_s", "angular_damping_n_m_per_rad_s")
SQRT_HALF = math.sqrt(0.5)


# What follows from a vehicle's parameters, written once: VehicleConfig's properties, and
# sitl_plant.physics.VehicleModel for floats or per-vehicle arrays (a batch), use these.

def motors_thrust_n(thrust_coeff, motor_rad_s):
    """The four motors' thrust at one speed [N]: 4 k_t w^2 (at w_max: the thrust limit)."""
    return 4.0 * thrust_coeff * (motor_rad_s * motor_rad_s)


def roll_pitch_lever(thrust_coeff, arm_length_m):
    """eq. (5): the roll/pitch torque per squared motor speed of one motor on the X frame,
    k_t L sqrt(1/2) [N m s^2]."""
    return SQRT_HALF * thrust_coeff * arm_length_m


def torque_max_nm(thrust_coeff, arm_length_m, moment_coeff, motor_max_rad_s):
    """The torque of one normalized unit (roll, pitch, yaw) [N m], as PX4's control
    allocation makes it on a square X with thrust linear in the command: its normalized
    mix (ControlAllocationPseudoInverse::normalizeControlAllocationMatrix) moves each motor
    by sqrt(1/2) of its range per unit of roll or pitch and by all of it per unit of yaw, so
    a unit is 4 sqrt(1/2) k_t w_max^2 L sqrt(1/2) = 2 k_t L w_max^2 and 4 k_m w_max^2. PX4's
    rate gains and its torque setpoints are in these units. (More than the motors can give:
    two motors full and two off make half of it.)"""
    speed2 = motor_max_rad_s * motor_max_rad_s
    lever = roll_pitch_lever(thrust_coeff, arm_length_m)
    roll_pitch = 4.0 * SQRT_HALF * lever * speed2
    return (roll_pitch, roll_pitch, 4.0 * moment_coeff * speed2)


@dataclasses.dataclass(frozen=True)
class VehicleConfig:
    name: str
    mass_kg: float
    inertia_kg_m2: Tuple[float, float, float]
    arm_length_m: float
    thrust_coeff: float
    moment_coeff: float
    drag_coeff: Tuple[float, float, float]
    motor_max_rad_s: float
    motor_min_rad_s: float
    motor_time_constant_s: float
    # optional, 0 unless a vehicle says otherwise (a linear drag -c v_air per world axis [N/(m/s)],
    # as PX4's SIH has it, beside drag_coeff's quadratic one; a damping torque -c w per body
    # axis [N m/(rad/s)], SIH's SIH_KDW)
    linear_drag_n_per_m_s: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_damping_n_m_per_rad_s: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    # its autopilot's parameters where they differ from PX4's defaults, as a PX4 airframe
    # file sets them: ((name, value), ...), names of offboard.px4.CASCADE_PARAMS
    autopilot_params: Tuple[Tuple[str, float], ...] = ()

    @property
    def thrust_max_n(self):
        """The motors' thrust limit, 4 k_t w_max^2 [N]."""
        return motors_thrust_n(self.thrust_coeff, self.motor_max_rad_s)

    @property
    def thrust_min_n(self):
        """The motors' thrust at their idle speed, 4 k_t w_min^2 [N]."""
        return motors_thrust_n(self.thrust_coeff, self.motor_min_rad_s)

    @property
    def hover_thrust_n(self):
        """The weight, m g [N]."""
        return self.mass_kg * GRAVITY_M_S2

    @property
    def hover_thrust(self):
        """The normalized hover thrust (PX4's MPC_THR_HOVER, thrust taken as linear in the
        command): m g / (4 k_t w_max^2)."""
        return self.hover_thrust_n / self.thrust_max_n

    @property
    def torque_max_nm(self):
        """(roll, pitch, yaw) torque of one normalized unit [N m] (torque_max_nm())."""
        return torque_max_nm(self.thrust_coeff, self.arm_length_m, self.moment_coeff, self.motor_max_rad_s)

    @property
    def ang_accel_per_torque_unit_rad_s2(self):
        """(roll, pitch, yaw) angular acceleration of one normalized unit of torque [rad/s^2]."""
        return tuple(unit / i for unit, i in zip(self.torque_max_nm, self.inertia_kg_m2))

    def autopilot_attitude_gains(self):
        """Its autopilot's attitude P and rate PID (MC_*_P, MC_*RATE_P/I/D/K) as the `pid`
        attitude law's gains, {axis: {kp_att, kp_rate, ki_rate, kd_rate}} in angular
        acceleration (PX4's gains act on normalized torque: K x gain x torque unit / I), and
        its rate limits (MC_*RATE_MAX) [rad/s]. What flies an attitude setpoint in `sim`
        (scenario attitude_loop: autopilot); PX4's gyro filters, MC_*RATE_FF and its
        reduced-attitude yaw weighting are left out: at the position loop's frequencies the
        attitude P's lag is what matters."""
        p = cascade_param_values(self.autopilot_params)
        gains = {}
        for axis, px4_axis, per_unit in zip(ATTITUDE_AXES, PARAM_AXES, self.ang_accel_per_torque_unit_rad_s2):
            per_unit = p[f"MC_{px4_axis}RATE_K"] * per_unit
            gains[axis] = {"kp_att": p[f"MC_{px4_axis}_P"],
                           **{f"k{term.lower()}_rate": per_unit * p[f"MC_{px4_axis}RATE_{term}"]
                              for term in ("P", "I", "D")}}
        rate_max = tuple(math.radians(p[f"MC_{a}RATE_MAX"]) for a in PARAM_AXES)
        return gains, rate_max

    def rate_loop_time_constants_s(self, rate_p, rate_k):
        """(roll, pitch, yaw) time constant [s] of an autopilot's P rate loop with PX4's gains
        MC_*RATE_P and MC_*RATE_K (normalized torque per rad/s): its torque K P (w_sp - w)
        torque_max_nm gives this frame the angular acceleration (w_sp - w) / tau, so
        w_sp = w + tau alpha asks it for alpha. tau = I / (K P torque_max_nm); PX4's defaults
        give 0.029 / 0.029 / 0.34 s on the x450 and 0.059 / 0.059 / 0.375 s on SIH's quadrotor."""
        return tuple(i / (k * p * unit) for i, p, k, unit in
                     zip(self.inertia_kg_m2, rate_p, rate_k, self.torque_max_nm))

    @property
    def hover_ang_accel_max_rad_s2(self):
        """(roll, pitch, yaw) angular acceleration the motors can add while they hold the
        hover thrust [rad/s^2]: each motor's squared-speed headroom at hover, d = min(w_max^2
        - w_h^2, w_h^2 - w_min^2), spread over the four as eq. (5) does (4 d k_t L sqrt(1/2)
        about roll and pitch, 4 d k_m about yaw), per inertia. A demand beyond it makes the
        mixer give up collective thrust (roll and pitch come first, as on PX4)."""
        hover_speed2 = self.hover_thrust_n / (4.0 * self.thrust_coeff)
        headroom = max(min(self.motor_max_rad_s ** 2 - hover_speed2, hover_speed2 - self.motor_min_rad_s ** 2), 0.0)
        roll_pitch = 4.0 * headroom * roll_pitch_lever(self.thrust_coeff, self.arm_length_m)
        yaw = 4.0 * headroom * self.moment_coeff
        ixx, iyy, izz = self.inertia_kg_m2
        return (roll_pitch / ixx, roll_pitch / iyy, yaw / izz)


def _vehicle_from(r, name):
    cfg = VehicleConfig(
        name=name,
        mass_kg=r.positive("mass_kg"),
        inertia_kg_m2=r.vector("inertia_kg_m2", lo=0.0, lo_open=True),
        arm_length_m=r.positive("arm_length_m"),
        thrust_coeff=r.positive("thrust_coeff"),
        moment_coeff=r.positive("moment_coeff"),
        drag_coeff=r.vector("drag_coeff", lo=0.0),
        motor_max_rad_s=r.positive("motor_max_rad_s"),
        motor_min_rad_s=r.number("motor_min_rad_s", lo=0.0),
        motor_time_constant_s=r.positive("motor_time_constant_s"),
        linear_drag_n_per_m_s=r.vector("linear_drag_n_per_m_s", default=(0.0, 0.0, 0.0), lo=0.0),
        angular_damping_n_m_per_rad_s=r.vector("angular_damping_n_m_per_rad_s", default=(0.0, 0.0, 0.0), lo=0.0),
    )
    if cfg.motor_min_rad_s >= cfg.motor_max_rad_s:
        raise ConfigError(f"{r.path}: 'motor_min_rad_s' must be below 'motor_max_rad_s'")
    if cfg.thrust_max_n <= cfg.hover_thrust_n:
        raise ConfigError(f"{r.path}: the motors cannot lift the vehicle (4 k_t w_max^2 <= m g)")
    return cfg


def _autopilot_params(r):
    """autopilot_params: {PX4 name: value}, each a parameter of the onboard cascade within
    its bounds (offboard.px4.CASCADE_PARAMS)."""
    a = r.sub("autopilot_params", {})
    unknown = sorted(set(a.data) - set(CASCADE_PARAMS))
    if unknown:
        raise ConfigError(f"{r.path}: unknown key 'autopilot_params.{unknown[0]}' (not a parameter of the "
                          f"onboard cascade; known: offboard.px4.CASCADE_PARAMS)")
    # MC_*RATE_P and _K > 0: the autopilot's rate loop with no P cannot fly an attitude (`sim
    # --attitude-loop autopilot` divides by K x P; `fly --setpoint rates` refuses it read from
    # the autopilot). CASCADE_PARAMS keeps PX4's 0, which the emulator must take as PX4 does.
    return tuple((name, a.number(name, lo=CASCADE_PARAMS[name][1], hi=CASCADE_PARAMS[name][2],
                                 lo_open=name in RATE_GAIN_PARAMS))
                 for name in a.data)


def load_vehicle(name_or_path):
    path = resolve("vehicles", name_or_path)
    r = _Reader(_read_yaml(path), path)
    r.raw("description", "")
    r.raw("assumptions", None)
    cfg = dataclasses.replace(_vehicle_from(r, path.stem), autopilot_params=_autopilot_params(r))
    r.done()
    return cfg


def apply_overrides(vehicle, overrides, path):
    """The plant's vehicle: the model with plant_overrides applied (the keys of a vehicle)."""
    if not overrides:
        return vehicle
    merged = {k: getattr(vehicle, k) for k in VEHICLE_KEYS}
    for key, value in overrides.items():
        if key not in VEHICLE_KEYS:
            raise ConfigError(f"{path}: unknown key 'plant_overrides.{key}'")
        merged[key] = value
    r = _Reader(merged, path, "plant_overrides")
    cfg = _vehicle_from(r, vehicle.name + "+overrides")
    return cfg


# ----------------------------------------------------------------------------- scenario

PLANT_RATE_HZ = 1000.0
# A flight's (and a tuning flight's) length: longer than a battery of this class lasts (a 450
# frame flies some 15-20 min), short enough that fly's whole log (take-off, settle, track, return)
# stays within the hour the post-flight lag fit reads (offboard.lag.DURATION_MAX_S), and that
# `sim` flies it in about a minute (1e9 s asked it for 373 GiB)
DURATION_MAX_S = 1800.0
ACCEL_RATE_HZ = 50.0  # HIGHRES_IMU where the accelerometer aids the prediction (PX4's onboard default); sim samples it so
TRAJECTORY_TYPES = ("lissajous", "circle", "figure8", "step", "hover")


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    type: str
    center_m: Tuple[float, float, float]
    amplitude_m: Tuple[float, float, float]
    omega_rad_s: Tuple[float, float, float]
    phase_rad: Tuple[float, float, float]
    yaw_rad: float
    step_time_s: float
    attitude_step_rad: object = None  # (roll, pitch, yaw): `sim` flies the attitude loop alone (Fig. 5)
    entry_accel_m_s2: float = 0.0     # > 0: the commanded reference catches the trajectory up from rest at most this hard (offboard.trajectory)


@dataclasses.dataclass(frozen=True)
class WindConfig:
    mean_m_s: Tuple[float, float, float]
    gust_max_m_s: float
    turbulence: str                 # dryden | none
    seed: int
    turbulence_intensity_m_s: float  # sigma of horizontal Dryden turbulence
    turbulence_speed_m_s: float      # airspeed that carries the frozen turbulence field
    gust_rate_hz: float              # mean rate of discrete 1-cosine gusts
    gust_duration_s: Tuple[float, float]


@dataclasses.dataclass(frozen=True)
class GpsConfig:
    rate_hz: float
    noise_std_m: float
    delay_s: float
    velocity_noise_std_m_s: float


POSITION_ESTIMATES = ("gps", "ekf")


@dataclasses.dataclass(frozen=True)
class PositionEstimateConfig:
    """What the autopilot publishes as its position (LOCAL_POSITION_NED): `gps`, the raw GPS
    sample (late by its delay, at its rate); `ekf`, an EKF2-like fusion of the IMU and the
    delayed GPS, predicted to now (sitl_plant/estimate.py), at rate_hz in `offboard sim` (the
    emulator: at each stream's own rate)."""
    type: str = "gps"
    rate_hz: float = 50.0
    position_time_constant_s: float = 0.5
    velocity_time_constant_s: float = 0.5
    accel_noise_std_m_s2: float = 0.0


@dataclasses.dataclass(frozen=True)
class ImuConfig:
    """The attitude and body rates the autopilot's estimator gives. tilt_error_std_rad: the
    slow part of its roll and pitch error (estimate less truth; EKF2's, from its accelerometer),
    a first-order Gauss-Markov process of correlation time tilt_error_time_s; its estimate of
    the position integrates the accelerometer with that attitude too. accel_noise_std_m_s2:
    the white noise on the accelerometer's specific force (HIGHRES_IMU), per axis."""
    rate_hz: float
    attitude_noise_std_rad: float
    gyro_noise_std_rad_s: float
    tilt_error_std_rad: tuple = (0.0, 0.0)
    tilt_error_time_s: float = 2.5
    accel_noise_std_m_s2: float = 0.0


@dataclasses.dataclass(frozen=True)
class LumpedDisturbanceConfig:
    accel_std_m_s2: float
    corr_time_s: float


@dataclasses.dataclass(frozen=True)
class IndexWeights:
    """Weights a1..a4 of eq. (45): ITAE, control effort, settling time, overshoot."""
    itae: float
    effort: float
    settling_time: float
    overshoot: float


ATTITUDE_LOOPS = ("controller", "autopilot")  # ScenarioConfig.attitude_loop

# autopilot_attitude_p: the autopilot's MC_ROLL_P = MC_PITCH_P (its attitude loop's speed) where
# a draw flies behind it (attitude_loop autopilot); start_yaw_error_rad: the heading the vehicle
# starts at less the reference's (a vehicle is armed facing anywhere); drag_scale: the plant's
# drag (linear and quadratic) over what the vehicle file states, which the controllers cancel
# name: (lo, hi, lo_open), the bounds of the quantity a draw sets, as the scenario and the
# vehicle read it (a range or a corner beyond them flies what no scenario may say)
ROBUST_BOUNDS = {
    "gps_delay_s": (0.0, 2.0, False),            # environment.gps.delay_s
    "mass_scale": (0.0, None, True),             # a plant mass > 0
    "inertia_scale": (0.0, None, True),          # inertia_kg_m2 > 0
    "motor_time_constant_s": (0.0, None, True),  # the vehicle's, > 0
    "gust_max_m_s": (0.0, None, False),          # environment.wind.gust_max_m_s
    "arm_length_m": (0.0, None, True),           # the vehicle's, > 0
    "delay_error_s": (-2.0, 2.0, False),         # off the told delay (estimator.position_delay_s, 0-2 s) by its range at most
    "link_latency_s": (0.0, 0.5, False),         # environment.link.latency_s
    "autopilot_attitude_p": CASCADE_PARAMS["MC_ROLL_P"][1:3] + (False,),  # MC_ROLL_P = MC_PITCH_P
    "start_yaw_error_rad": (-math.pi, math.pi, False),  # a heading is off by half a turn at most
    "drag_scale": (0.0, None, False),            # drag_coeff, linear_drag_n_per_m_s >= 0
}
ROBUST_RANGES = tuple(ROBUST_BOUNDS)


@dataclasses.dataclass(frozen=True)
class RobustConfig:
    """`offboard tune --robust`: the risk of the tracking cost over scenario draws.

    Each draw takes every quantity of `ranges` uniformly in its [lo, hi] and a GPS rate from
    `gps_rate_hz`; draw 0 is the scenario itself. The draws fly the scenario's trajectory and
    the `trajectories` in turn (draw j the (j mod (1 + len))-th). risk: `cvar` (the mean over
    the worst `cvar_share` of the draws) or `worst`. validation_draws: that many draws more,
    from a stream of their own, on which the best candidate so far at `checkpoints` evenly
    spaced iterations is judged at the end (early stopping: a run that fits its draws late
    gives back an earlier candidate). corners: fixed draws, each flown on every trajectory
    besides the random ones: the vertices of the ranges where random draws seldom go and a
    law tuned without them breaks (the weakest plant with the slowest motors).
    phase_margin_deg: a candidate whose attitude loop has less phase margin than this
    anywhere in the box of plants the ranges span (offboard.margins) pays for each degree
    short (offboard.tuning.MARGIN_COST_PER_DEG). attitude_loops: each draw flies the
    position loop's attitude target with one of them, drawn (ScenarioConfig.attitude_loop:
    the controller's own attitude law, or the autopilot's, as `fly --setpoint attitude`)."""
    draws: int
    seed: int
    risk: str
    cvar_share: float
    duration_s: float
    gps_rate_hz: Tuple[float, ...]
    ranges: dict  # name (ROBUST_RANGES) -> (lo, hi)
    trajectories: Tuple[TrajectoryConfig, ...] = ()
    validation_draws: int = 0  # > 0: the run's checkpoints are judged on these many more draws
    checkpoints: int = 5       # the best so far at this many evenly spaced iterations
    phase_margin_deg: Optional[float] = None  # the attitude loop's least small-signal phase margin over the ranges' plants
    corners: Tuple[dict, ...] = ()  # fixed draws ({name of ROBUST_RANGES, gps_rate_hz or attitude_loop: value}), each flying every trajectory
    attitude_loops: Tuple[str, ...] = ()  # each draw flies behind one of these (ATTITUDE_LOOPS); none: the scenario's


def _robust(t, path):
    if not t.has("robust"):
        return None
    r = t.sub("robust")
    draws = r.raw("draws", 8)
    seed = r.raw("seed", 1)
    validation_draws = r.raw("validation_draws", 0)
    checkpoints = r.raw("checkpoints", 5)
    for key, value, least in (("draws", draws, 1), ("seed", seed, 0), ("validation_draws", validation_draws, 0),
                              ("checkpoints", checkpoints, 2)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            kind = {0: "a non-negative integer", 1: "a positive integer"}.get(least, f"an integer >= {least}")
            raise ConfigError(f"{path}: 'tuning.robust.{key}' must be {kind}")
    rates = r.raw("gps_rate_hz", [])
    if not isinstance(rates, list) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in rates):
        raise ConfigError(f"{path}: 'tuning.robust.gps_rate_hz' must be a list of rates [Hz]")
    for rate in rates:
        _check_divides_plant_rate(rate, path, "tuning.robust.gps_rate_hz")
    g = r.sub("ranges", {})
    ranges = {}
    for key in ROBUST_RANGES:
        if g.has(key):
            lo, hi, lo_open = ROBUST_BOUNDS[key]
            ranges[key] = g.span(key, lo=lo, lo_open=lo_open, hi=hi)
    g.done()
    listed = r.raw("trajectories", [])
    if not isinstance(listed, list):
        raise ConfigError(f"{path}: 'tuning.robust.trajectories' must be a list of trajectory sections")
    trajectories = tuple(_trajectory(_Reader(item, path, f"tuning.robust.trajectories.{i}"))
                         for i, item in enumerate(listed))
    listed = r.raw("corners", [])
    if not isinstance(listed, list):
        raise ConfigError(f"{path}: 'tuning.robust.corners' must be a list of mappings")
    corners = tuple(_corner(_Reader(item, path, f"tuning.robust.corners.{i}")) for i, item in enumerate(listed))
    loops = r.raw("attitude_loops", [])
    if not isinstance(loops, list) or any(loop not in ATTITUDE_LOOPS for loop in loops):
        raise ConfigError(f"{path}: 'tuning.robust.attitude_loops' must be a list of {' | '.join(ATTITUDE_LOOPS)}")
    cfg = RobustConfig(draws=draws, seed=seed, risk=r.text("risk", default="cvar", choices=("cvar", "worst")),
                       cvar_share=r.number("cvar_share", default=0.25, lo=0.0, lo_open=True, hi=1.0),
                       duration_s=r.positive("duration_s", default=10.0, hi=DURATION_MAX_S),
                       gps_rate_hz=tuple(float(v) for v in rates), ranges=ranges, trajectories=trajectories,
                       validation_draws=validation_draws, checkpoints=checkpoints, corners=corners,
                       attitude_loops=tuple(loops),
                       phase_margin_deg=r.number("phase_margin_deg", lo=0.0, hi=90.0) if r.has("phase_margin_deg") else None)
    r.done()
    return cfg


def divides_plant_rate(rate_hz):
    """True if a sensor at rate_hz samples on whole plant steps (1000 Hz / rate an integer)."""
    steps = PLANT_RATE_HZ / rate_hz if rate_hz > 0 else 0.5
    return rate_hz <= PLANT_RATE_HZ and abs(steps - round(steps)) <= 1e-9


def _check_divides_plant_rate(rate, path, key):
    if not divides_plant_rate(rate):
        raise ConfigError(f"{path}: '{key}' {rate:g} must divide {PLANT_RATE_HZ:g} Hz")
    return rate


def _corner(r):
    """One fixed draw of tuning.robust.corners: values of ROBUST_RANGES' quantities (and a
    gps_rate_hz), each a number, and an attitude_loop; one left out keeps the scenario's."""
    corner = {}
    for key in ROBUST_RANGES:
        if r.has(key):
            lo, hi, lo_open = ROBUST_BOUNDS[key]
            corner[key] = r.number(key, lo=lo, lo_open=lo_open, hi=hi)
    if r.has("gps_rate_hz"):
        corner["gps_rate_hz"] = _check_divides_plant_rate(r.positive("gps_rate_hz"), r.path, r._key("gps_rate_hz"))
    if r.has("attitude_loop"):
        corner["attitude_loop"] = r.text("attitude_loop", choices=ATTITUDE_LOOPS)
    r.done()
    return corner


@dataclasses.dataclass(frozen=True)
class TuningConfig:
    """`offboard tune` (Section 5.1): eq. (45) on step responses, attitude loop first."""
    duration_s: float
    settle_band: float                                # settled: |e| within this share of the step
    seeds: Tuple[int, ...]                            # each candidate flies every seed
    attitude_step_rad: Tuple[float, float, float]
    attitude_weights: IndexWeights
    position_weights: IndexWeights
    robust: object = None                             # RobustConfig, or None: no `robust` section


# Section 5.1: 5 s steps of [60, -60, 30] deg. The weights are ours (the paper prints none):
# errors, overshoot and settling as shares of the step, so that each term counts about
# alike for a fair response; effort per stage in its own units (N^2 m^2 s, m^2 s^-3).
DEFAULT_WEIGHTS = {
    "attitude": {"itae": 1.0, "effort": 0.01, "settling_time": 0.5, "overshoot": 2.0},
    "position": {"itae": 1.0, "effort": 0.001, "settling_time": 0.5, "overshoot": 2.0},
}


def _tuning(r, path):
    t = r.sub("tuning", {})
    seeds = t.raw("seeds", [101])
    if (not isinstance(seeds, list) or not seeds
            or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds)):
        raise ConfigError(f"{path}: 'tuning.seeds' must be a list of non-negative integers")

    def weights(loop, stage):
        w = loop.sub("weights", {})
        out = IndexWeights(**{k: w.number(k, default=v, lo=0.0) for k, v in DEFAULT_WEIGHTS[stage].items()})
        w.done()
        return out

    att = t.sub("attitude", {})
    step = att.vector("step_rad", default=(math.radians(60.0), math.radians(-60.0), math.radians(30.0)))
    att_w = weights(att, "attitude")
    att.done()
    pos = t.sub("position", {})
    pos_w = weights(pos, "position")
    pos.done()
    cfg = TuningConfig(duration_s=t.positive("duration_s", default=5.0, hi=DURATION_MAX_S),
                       settle_band=t.number("settle_band", default=0.05, lo=0.0, lo_open=True, hi=1.0),
                       seeds=tuple(seeds), attitude_step_rad=step,
                       attitude_weights=att_w, position_weights=pos_w, robust=_robust(t, path))
    t.done()
    return cfg


ACCEL_CUTOFF_HZ = 0.6  # the accelerometer disturbance's low-pass: below the position loops' bandwidths


@dataclasses.dataclass(frozen=True)
class EstimatorConfig:
    """What the companion is told of its position measurements (the plant's truth is in
    `environment`): the delay it compensates, and whether the LESO may correct with the
    measured velocity too. A raw GPS is as late as its receiver (environment.gps.delay_s, the
    default) and its Doppler velocity is white noise about the truth (velocity_aided, the
    default); PX4's EKF2 output is already predicted to now (0 on a real PX4), and its
    velocity may carry a slow error of its own, which a velocity-aided LESO would track
    (false, the default with the emulator's EKF-like estimate). drag_known: the controllers
    cancel the drag the vehicle file states (ModelKnowledge.drag_per_mass), as where it is
    known, PX4's SIH; false (the default) leaves it to their observers and integrators, as
    for the X450, whose drag is an estimate (configs/vehicles/x450.yaml). accel_aided: the
    accelerometer (the autopilot's HIGHRES_IMU) tells the controllers how the horizontal
    disturbance has changed since the late measurement's time, low-passed at
    accel_cutoff_hz, so that their prediction to now does not hold it where it was
    (offboard.controllers). Off by default: it helps only over a raw, late GPS (an
    estimate's output is already predicted to now), the gains were tuned without it, and
    the held-out draws fly a little worse with it (docs/robustness.md). thrust_handover:
    each change of the hover-thrust refinement's scale is taken over by the position law's
    own disturbance estimate (PID's integrator, as PX4's PositionControl does; the LESO's
    z3), so that the thrust stays what it was (offboard.controllers.thrust_handover_shift):
    on by default since 2026-12-24; the shipped gains were tuned without it, and fly the
    held-out draws better with it (PID a little worse: docs/robustness.md)."""
    position_delay_s: float
    velocity_aided: bool
    drag_known: bool = False
    accel_aided: bool = False
    accel_cutoff_hz: float = ACCEL_CUTOFF_HZ
    thrust_handover: bool = True


@dataclasses.dataclass(frozen=True)
class ScenarioConfig:
    name: str
    path: str
    duration_s: float
    trajectory: TrajectoryConfig
    wind: WindConfig
    gps: GpsConfig
    imu: ImuConfig
    lumped: LumpedDisturbanceConfig
    vehicle: VehicleConfig          # the model the controller knows
    plant: VehicleConfig            # the vehicle that flies (model + plant_overrides)
    tuning: TuningConfig
    estimator: EstimatorConfig
    position_estimate: PositionEstimateConfig = PositionEstimateConfig()
    link_latency_s: float = 0.0     # one way, each way (sim: a command acts 2 x this after its sample)
    # who flies the position loop's attitude target in `sim`, `tune --robust` and `sweep`:
    # "controller" (its own attitude law, as `fly --setpoint torque`) or "autopilot" (the
    # vehicle's autopilot attitude and rate loops, as `fly --setpoint attitude` on PX4)
    attitude_loop: str = "controller"
    start_yaw_error_rad: float = 0.0  # sim: the vehicle starts turned by this from the trajectory's heading (a tuning draw's)

    def with_seed(self, seed):
        return dataclasses.replace(self, wind=dataclasses.replace(self.wind, seed=int(seed)))


# a trajectory in the local ENU frame of one multicopter flight: beyond these it is not one
# (a center of 1e300 m lost the position's precision, and sim read an e_max of 0)
TRAJECTORY_CENTER_MAX_M = 1.0e4
TRAJECTORY_AMPLITUDE_MAX_M = 1.0e3


def _trajectory(t):
    c, a = TRAJECTORY_CENTER_MAX_M, TRAJECTORY_AMPLITUDE_MAX_M
    traj = TrajectoryConfig(
        type=t.text("type", choices=TRAJECTORY_TYPES),
        center_m=t.vector("center_m", lo=-c, hi=c),
        amplitude_m=t.vector("amplitude_m", default=(0.0, 0.0, 0.0), lo=-a, hi=a),
        omega_rad_s=t.vector("omega_rad_s", default=(0.0, 0.0, 0.0)),
        phase_rad=t.vector("phase_rad", default=(0.0, 0.0, 0.0)),
        yaw_rad=t.number("yaw_rad", default=0.0),
        step_time_s=t.number("step_time_s", default=1.0, lo=0.0),
        attitude_step_rad=t.vector("attitude_step_rad") if t.has("attitude_step_rad") else None,
        entry_accel_m_s2=t.number("entry_accel_m_s2", default=0.0, lo=0.0),
    )
    t.done()
    return traj


def load_scenario(name_or_path):
    path = resolve("scenarios", name_or_path)
    r = _Reader(_read_yaml(path), path)
    r.raw("description", "")
    duration = r.positive("duration_s", hi=DURATION_MAX_S)

    traj = _trajectory(r.sub("trajectory"))

    env = r.sub("environment")
    w = env.sub("wind")
    gust_max = w.number("gust_max_m_s", lo=0.0)
    seed = w.raw("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{path}: 'environment.wind.seed' must be a non-negative integer")
    wind = WindConfig(
        mean_m_s=w.vector("mean_m_s"),
        gust_max_m_s=gust_max,
        turbulence=w.text("turbulence", default="dryden", choices=("dryden", "none")),
        seed=seed,
        turbulence_intensity_m_s=w.number("turbulence_intensity_m_s", default=gust_max / 4.0, lo=0.0),
        turbulence_speed_m_s=w.positive("turbulence_speed_m_s", default=5.0),
        gust_rate_hz=w.number("gust_rate_hz", default=0.2, lo=0.0),
        gust_duration_s=w.span("gust_duration_s", default=(1.0, 3.0), lo=0.0, lo_open=True),
    )
    w.done()
    g = env.sub("gps")
    gps = GpsConfig(rate_hz=g.positive("rate_hz"), noise_std_m=g.number("noise_std_m", lo=0.0),
                    delay_s=g.number("delay_s", lo=0.0, hi=2.0),
                    velocity_noise_std_m_s=g.number("velocity_noise_std_m_s", default=0.05, lo=0.0))
    g.done()
    i = env.sub("imu", {})
    imu = ImuConfig(rate_hz=i.positive("rate_hz", default=250.0),
                    attitude_noise_std_rad=i.number("attitude_noise_std_rad", default=0.002, lo=0.0),
                    gyro_noise_std_rad_s=i.number("gyro_noise_std_rad_s", default=0.005, lo=0.0),
                    tilt_error_std_rad=i.vector("tilt_error_std_rad", length=2, default=(0.0, 0.0), lo=0.0),
                    tilt_error_time_s=i.positive("tilt_error_time_s", default=2.5),
                    accel_noise_std_m_s2=i.number("accel_noise_std_m_s2", default=0.0, lo=0.0))
    i.done()
    ld = env.sub("lumped_disturbance", {})
    lumped = LumpedDisturbanceConfig(accel_std_m_s2=ld.number("accel_std_m_s2", default=0.0, lo=0.0),
                                     corr_time_s=ld.positive("corr_time_s", default=0.5))
    ld.done()
    pe = env.sub("position_estimate", {})
    position_estimate = PositionEstimateConfig(
        type=pe.text("type", default="gps", choices=POSITION_ESTIMATES),
        rate_hz=pe.positive("rate_hz", default=50.0),
        position_time_constant_s=pe.positive("position_time_constant_s", default=0.5),
        velocity_time_constant_s=pe.positive("velocity_time_constant_s", default=0.5),
        accel_noise_std_m_s2=pe.number("accel_noise_std_m_s2", default=0.0, lo=0.0))
    pe.done()
    lk = env.sub("link", {})
    link_latency_s = lk.number("latency_s", default=0.0, lo=0.0, hi=0.5)
    lk.done()
    env.done()

    vehicle = load_vehicle(r.text("vehicle", default="x450"))
    overrides = r.raw("plant_overrides", {}) or {}
    if not isinstance(overrides, dict):
        raise ConfigError(f"{path}: 'plant_overrides' must be a mapping")
    plant = apply_overrides(vehicle, overrides, path)
    tuning = _tuning(r, path)
    e = r.sub("estimator", {})
    known_delay_s = 0.0 if position_estimate.type == "ekf" else gps.delay_s  # an EKF's output is predicted to now
    estimator = EstimatorConfig(position_delay_s=e.number("position_delay_s", default=known_delay_s, lo=0.0, hi=2.0),
                                velocity_aided=e.flag("velocity_aided", default=position_estimate.type == "gps"),
                                drag_known=e.flag("drag_known", default=False),
                                accel_aided=e.flag("accel_aided", default=False),
                                accel_cutoff_hz=e.positive("accel_cutoff_hz", default=ACCEL_CUTOFF_HZ),
                                thrust_handover=e.flag("thrust_handover", default=True))
    e.done()
    attitude_loop = r.text("attitude_loop", default="controller", choices=ATTITUDE_LOOPS)
    r.done()
    for key, rate in (("gps", gps.rate_hz), ("imu", imu.rate_hz)):
        if not divides_plant_rate(rate):
            raise ConfigError(f"{path}: 'environment.{key}.rate_hz' must divide {PLANT_RATE_HZ:g} Hz (the plant rate)")
    per_imu = imu.rate_hz / position_estimate.rate_hz  # the estimate moves on at the IMU's steps
    if position_estimate.type == "ekf" and (per_imu < 1.0 - 1e-9 or abs(per_imu - round(per_imu)) > 1e-9):
        raise ConfigError(f"{path}: 'environment.position_estimate.rate_hz' must divide "
                          f"environment.imu.rate_hz ({imu.rate_hz:g} Hz)")
    return ScenarioConfig(name=path.stem, path=str(path), duration_s=duration, trajectory=traj,
                          wind=wind, gps=gps, imu=imu, lumped=lumped, vehicle=vehicle, plant=plant,
                          tuning=tuning, estimator=estimator, position_estimate=position_estimate,
                          link_latency_s=link_latency_s, attitude_loop=attitude_loop)


def _is_path(value):
    return isinstance(value, str) and (value.endswith(".yaml") or "/" in value)


# ----------------------------------------------------------------------------- controller

CONTROLLER_NAMES = ("ladrc-cism", "ladrc", "pid")
POSITION_AXES = ("x", "y", "z")
ATTITUDE_AXES = ("roll", "pitch", "yaw")

# Gain fields per law, each with its lower bound (exclusive 0 = strictly positive).
LADRC_FIELDS = {"omega_o_rad_s": "positive", "omega_c_rad_s": "positive", "b0": "positive"}
CISM_FIELDS = {"k0": "positive", "k1": "positive", "k": "positive", "mu": "positive"}
PID_POSITION_FIELDS = {"kp_pos": "positive", "kp_vel": "positive", "ki_vel": "nonneg", "kd_vel": "nonneg"}
PID_ATTITUDE_FIELDS = {"kp_att": "positive", "kp_rate": "positive", "ki_rate": "nonneg", "kd_rate": "nonneg"}

LAWS = {
    # controller name: (position law, attitude law)
    "ladrc-cism": (("ladrc", LADRC_FIELDS), ("cism", CISM_FIELDS)),
    "ladrc": (("ladrc", LADRC_FIELDS), ("ladrc", LADRC_FIELDS)),
    "pid": (("pid", PID_POSITION_FIELDS), ("pid", PID_ATTITUDE_FIELDS)),
}


@dataclasses.dataclass(frozen=True)
class Limits:
    tilt_max_rad: float
    speed_max_m_s: float        # PID velocity setpoint limit (as MPC_XY_VEL_MAX)
    rate_max_rad_s: float       # PID rate setpoint limit (as MC_ROLLRATE_MAX)
    ang_accel_max_rad_s2: Tuple[float, float, float]  # attitude-law output limits


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """A controller name and its gains: per axis, a dict of the law's fields."""
    name: str
    path: str
    reference_feedforward: bool
    position: dict              # axis -> {field: value}
    attitude: dict
    limits: Limits
    origin: str

    def to_yaml_dict(self):
        lim = self.limits
        return {
            "controller": self.name,
            "origin": self.origin,
            "reference_feedforward": self.reference_feedforward,
            "position": {a: dict(g) for a, g in self.position.items()},
            "attitude": {a: dict(g) for a, g in self.attitude.items()},
            "limits": {"tilt_max_rad": lim.tilt_max_rad, "speed_max_m_s": lim.speed_max_m_s,
                       "rate_max_rad_s": lim.rate_max_rad_s,
                       "ang_accel_max_rad_s2": list(lim.ang_accel_max_rad_s2)},
        }


def _gains(r, axes, fields):
    out = {}
    for axis in axes:
        a = r.sub(axis)
        out[axis] = {f: (a.positive(f) if kind == "positive" else a.number(f, lo=0.0)) for f, kind in fields.items()}
        if fields is CISM_FIELDS and a.has("disturbance_bound_rad_s2"):
            _check_eq39(a, out[axis])
        a.done()
    r.done()
    return out


def _check_eq39(r, gains):
    """A CISM axis that states its lumped-disturbance bound must have k >= rho + bound (eq. 39)."""
    bound = r.number("disturbance_bound_rad_s2", lo=0.0)
    least = cism_switching_gain(bound)
    if gains["k"] < least - 1e-9:
        raise ConfigError(f"{r.path}: '{r._key('k')}' = {gains['k']:g} is below eq. (39)'s rho + max|Delta| = "
                          f"{CISM_RHO:g} + {bound:g} for the stated 'disturbance_bound_rad_s2'")
    gains["disturbance_bound_rad_s2"] = bound


def load_controller(name_or_path):
    """A bare name means that controller with the gains in configs/controllers/NAME.yaml."""
    if name_or_path not in CONTROLLER_NAMES and not _is_path(name_or_path) and not Path(name_or_path).exists():
        raise ConfigError(f"unknown controller '{name_or_path}' (known: {', '.join(CONTROLLER_NAMES)}, or a controller YAML path)")
    path = resolve("controllers", name_or_path)
    r = _Reader(_read_yaml(path), path)
    name = r.text("controller", choices=CONTROLLER_NAMES)
    (_, pos_fields), (_, att_fields) = LAWS[name]
    lim = r.sub("limits", {})
    limits = Limits(tilt_max_rad=lim.number("tilt_max_rad", default=0.6, lo=0.05, hi=1.4),
                    speed_max_m_s=lim.positive("speed_max_m_s", default=5.0),
                    rate_max_rad_s=lim.positive("rate_max_rad_s", default=3.8),
                    ang_accel_max_rad_s2=lim.vector("ang_accel_max_rad_s2", default=(200.0, 200.0, 20.0), lo=0.0, lo_open=True))
    lim.done()
    cfg = ControllerConfig(
        name=name, path=str(path),
        reference_feedforward=r.flag("reference_feedforward", default=True),
        position=_gains(r.sub("position"), POSITION_AXES, pos_fields),
        attitude=_gains(r.sub("attitude"), ATTITUDE_AXES, att_fields),
        limits=limits,
        origin=str(r.raw("origin", "")),
    )
    r.raw("description", "")
    r.done()
    return cfg


def controller_yaml(cfg):
    """A controller config as the YAML text that load_controller reads (gains to 5 digits)."""
    data = cfg.to_yaml_dict()
    for loop in ("position", "attitude"):
        data[loop] = {a: {k: float(f"{v:.5g}") for k, v in g.items()} for a, g in data[loop].items()}
    return yaml.safe_dump(data, sort_keys=False, width=100)


def write_controller_yaml(cfg, path):
    """Write controller_yaml(cfg) to path, its folder made."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(controller_yaml(cfg))


def controller_from_gains(base, position, attitude, origin):
    """A copy of controller config `base` with other gains (used by the tuner)."""
    return dataclasses.replace(base, position=position, attitude=attitude, origin=origin, path="")
