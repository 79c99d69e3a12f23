"""The `offboard` command: sim, fly, check, report, tune, sweep.

Bad input (unknown controller, malformed or incomplete YAML, a bad log) gets one line on
stderr naming what is wrong and exit code 2, never a traceback.
"""
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

from offboard import lag, metrics
from offboard.arguments import (EXIT_BAD_INPUT, OneLineParser, local_workers, log_path, non_negative, population,
                                positive, positive_int, seed, seeds_per_cell, signing_key, transit_speed)
from offboard.config import (ATTITUDE_LOOPS, PLANT_RATE_HZ, ConfigError, divides_plant_rate, load_controller,
                             load_scenario)
from offboard.logfile import LogError, strict_json, write_sim_log
from offboard.mission import SETPOINTS
from offboard.parallel import ClusterError


def add_pool_arguments(parser):
    """--workers N | --scheduler ADDRESS: where `tune` and `sweep` fly their batches."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--workers", type=local_workers, metavar="N",
                   help="local processes to fly on (default: all cores, os.cpu_count(); 1: this process alone; "
                        "a tuning stage splits its population only into chunks of 64 flights or more); "
                        "the results are the same for any N")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="fly on a Dask cluster instead: its scheduler, tcp://host:port (`dask scheduler`, "
                        "`dask worker ADDRESS`; needs the cluster extra: pip install '.[cluster]')")


def build_parser():
    p = OneLineParser(prog="offboard", description="LADRC-CISM offboard companion controller for PX4")
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    s = sub.add_parser("sim", help="fly a scenario in one process (no MAVLink) and score it")
    s.add_argument("--controller", required=True, help="ladrc-cism | ladrc | pid, or a controller YAML path")
    s.add_argument("--scenario", required=True, help="a name in configs/scenarios/ or a YAML path")
    s.add_argument("--log", type=log_path, help="write the CSV log here")
    s.add_argument("--json", action="store_true", help="print the report as JSON")
    s.add_argument("--seed", type=seed, help="reseed every random process of the scenario")
    s.add_argument("--attitude-loop", choices=ATTITUDE_LOOPS,
                   help="who flies the position loop's attitude target: the controller's own attitude law (as fly "
                        "--setpoint torque) or the autopilot's attitude and rate loops at the vehicle's PX4 "
                        "parameters (as fly --setpoint attitude); default: the scenario's attitude_loop")

    f = sub.add_parser("fly", help="fly the scenario's mission offboard over MAVLink (PX4 or sitl-plant)")
    f.add_argument("--controller", help="ladrc-cism | ladrc | pid, or a controller YAML path (needed for attitude, "
                   "rates, torque; refused with position, where the autopilot's own controller flies)")
    f.add_argument("--scenario", required=True, help="the trajectory to fly and the vehicle model")
    f.add_argument("--connect", metavar="URL", help="pymavlink connection string (default udpin:0.0.0.0:14540); "
                   "serial as DEVICE,BAUD, e.g. /dev/ttyAMA0,921600")
    f.add_argument("--setpoint", choices=SETPOINTS, default="attitude",
                   help="attitude: SET_ATTITUDE_TARGET attitude+thrust; rates: body rates+thrust (CISM on the "
                        "companion); torque: SET_ACTUATOR_CONTROL_TARGET (PX4 <= 1.13, sitl-plant); position: "
                        "SET_POSITION_TARGET_LOCAL_NED of the mission's reference (position, velocity, acceleration, "
                        "yaw), flown by the autopilot's own controller (the baseline; no --controller)")
    f.add_argument("--log", type=log_path, help="CSV log; PATH.tlog and PATH.stats.json are written beside it")
    f.add_argument("--signing-key", type=signing_key, metavar="HEX", help="MAVLink 2 signing key, 64 hex digits")
    f.add_argument("--no-arm", action="store_true", help="rehearse everything short of arming")
    f.add_argument("--geofence-radius-m", type=positive, default=10.0, help="abort beyond this distance from the start point")
    f.add_argument("--geofence-alt-max-m", type=positive, default=30.0, help="abort above this altitude")
    f.add_argument("--settle-s", type=non_negative, default=3.0, help="hold at the start point before tracking")
    f.add_argument("--transit-speed-m-s", type=transit_speed, default=1.0, help="climb and return speed")

    c = sub.add_parser("check", help="go/no-go: the autopilot's failsafe settings and the link's real rates for offboard")
    c.add_argument("--connect", metavar="URL", help="as for fly (default udpin:0.0.0.0:14540); serial as DEVICE,BAUD")
    c.add_argument("--setpoint", choices=SETPOINTS, default="attitude",
                   help="the interface to check for (rates and torque need ATTITUDE at 250 Hz)")
    c.add_argument("--signing-key", type=signing_key, metavar="HEX", help="MAVLink 2 signing key, 64 hex digits")
    c.add_argument("--scenario", metavar="NAME|PATH",
                   help="the scenario `fly` will fly: where its estimator is accel_aided, HIGHRES_IMU is needed too")
    c.add_argument("--controller", metavar="NAME|PATH",
                   help="with --setpoint torque (and --scenario): judge the round trip against its attitude loop")

    r = sub.add_parser("report", help="e_max / e_mse of eq. (46) from flight logs (CSV, .tlog, .ulg); "
                       "two or more: a Table 3 comparison against the first")
    r.add_argument("logs", nargs="+", metavar="LOG", help="our CSV logs, MAVLink .tlog, PX4 .ulg (told apart by content)")
    r.add_argument("--json", action="store_true")
    r.add_argument("--phase", choices=("track", "all"), default="track")
    r.add_argument("--truth", action="store_true", help="score the true position (sim logs)")
    r.add_argument("--from", dest="t_from", type=float, help="start of the scored window [s]")
    r.add_argument("--to", dest="t_to", type=float, help="end of the scored window [s]")
    r.add_argument("--plot", metavar="DIR", help="write figures (PNG) of the scored window here")

    t = sub.add_parser("tune", help="tune a controller's gains on eq. (45), attitude loop first (Section 5.1)")
    t.add_argument("--controller", required=True, help="the start: a name (its shipped gains) or a controller YAML")
    t.add_argument("--scenario", help="a step scenario; its `tuning` section sets the index weights, the "
                   "attitude step, the flight length and the seeds (default paper-step; with --robust paper-lissajous)")
    t.add_argument("--optimizer", choices=("afoa", "cma"), default="afoa",
                   help="afoa: adaptive fruit fly optimisation (the paper's); cma: CMA-ES (the cma package)")
    t.add_argument("--population", type=population, default=30, help="candidates per iteration (one batch)")
    t.add_argument("--iterations", type=positive_int, default=100, help="iterations per loop")
    t.add_argument("--seed", type=seed, default=1, help="the optimiser's seed (the flights' seeds are the scenario's)")
    t.add_argument("--robust", action="store_true",
                   help="all gains at once on the risk (CVaR or worst) of the tracking cost over the draws of the "
                        "scenario's tuning.robust section (default scenario then paper-lissajous)")
    t.add_argument("--out", help="controller YAML to write (default runs/tune/CONTROLLER-OPTIMIZER-seedN.yaml); "
                   "the iteration curves go beside it as .iterations.csv and .iterations.png")
    add_pool_arguments(t)

    w = sub.add_parser("sweep", help="robustness: controllers x gusts x mass mismatch x GPS delay, over seeds")
    w.add_argument("--controllers", nargs="+", default=["ladrc-cism", "ladrc", "pid"], metavar="NAME|PATH")
    w.add_argument("--scenario", default="paper-lissajous", help="the flight each cell varies")
    w.add_argument("--gust-m-s", type=non_negative, nargs="+", default=[0.0, 3.5, 7.0], metavar="V",
                   help="gust bounds gust_max_m_s (turbulence keeps its share)")
    w.add_argument("--mass-scale", type=positive, nargs="+", default=[0.7, 1.0, 1.3], metavar="K",
                   help="plant mass as a share of the model's (the controller knows the model)")
    w.add_argument("--gps-delay-s", type=non_negative, nargs="+", default=[0.05, 0.1, 0.2], metavar="S")
    w.add_argument("--gps-rate-hz", type=positive, nargs="+", metavar="R",
                   help="GPS rates (each must divide the 1000 Hz plant rate; default: the scenario's)")
    w.add_argument("--seeds", type=seeds_per_cell, default=3, help="flights per cell, seeds 1..N")
    w.add_argument("--attitude-loop", choices=ATTITUDE_LOOPS, help="as for sim")
    w.add_argument("--broken-m", type=positive, default=2.0, help="a cell breaks when a flight's error exceeds this")
    w.add_argument("--out", default="runs/sweep", help="directory for sweep.csv and the heatmaps")
    add_pool_arguments(w)
    return p


def _entry(path, controller, scenario, columns):
    t = columns["t"]
    return {"path": str(path) if path else None, "controller": controller, "scenario": scenario,
            "samples": int(len(t)), "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            "axes": None, "position_lag": lag.position_lag(*(columns[c] for c in lag.COLUMNS))}


def _number_or_none(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def check_writable(option, given, path=None):
    """Raise ConfigError, one line, unless `path` (default `given`, the value of `option`) can
    be written, before any work that writing it would lose: its folder made, then the file
    opened for append and closed, which truncates nothing the user has there; a file this
    check made is removed again (the real writer makes it)."""
    path = Path(given if path is None else path)
    where = "it" if str(path) == str(given) else str(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:  # mkdir's "File exists" would not say that it is a file
        raise ConfigError(f"{option} {given}: cannot make the folder {path.parent} (a file is in the way)") from None
    except OSError as exc:
        raise ConfigError(f"{option} {given}: cannot make the folder {path.parent} ({exc.strerror or exc})") from None
    existed = os.path.lexists(path)
    try:
        with open(path, "a"):
            pass
    except OSError as exc:
        raise ConfigError(f"{option} {given}: cannot write {where} ({exc.strerror or exc})") from None
    if not existed:
        path.unlink(missing_ok=True)


def scenario_with_attitude_loop(args):
    """The scenario of --scenario, flown behind --attitude-loop where it is given."""
    scenario = load_scenario(args.scenario)
    return dataclasses.replace(scenario, attitude_loop=args.attitude_loop) if args.attitude_loop else scenario


def cmd_sim(args):
    scenario = scenario_with_attitude_loop(args)
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    controller = load_controller(args.controller)
    if args.log:
        check_writable("--log", args.log)  # before the flight, not after it
    from offboard.sim import simulate  # imported here so that `--help` stays fast
    result = simulate(scenario, controller)
    columns = result.columns
    finite = all(np.all(np.isfinite(v)) for v in columns.values())
    log_failed = None
    if args.log:
        try:
            write_sim_log(args.log, result, {"controller": controller.name, "scenario": scenario.name,
                                             "seed": scenario.wind.seed, "source": "sim",
                                             "position_delay_s": f"{scenario.estimator.position_delay_s:g}"})
        except OSError as exc:  # a full disk, found only now: the result is printed all the same
            log_failed = f"offboard sim: --log {args.log}: the log was not written ({exc.strerror or exc})"
    entry = _entry(None if log_failed else args.log, controller.name, scenario.name, columns)
    entry["axes"] = metrics.axis_metrics(columns)
    truth = metrics.axis_metrics(columns, truth=True)
    if args.json:
        print(strict_json({"logs": [entry]}))
    else:
        print(f"offboard sim: {controller.name} ({controller.path}) on {scenario.name}, seed {scenario.wind.seed}: "
              f"{entry['samples']} samples over {entry['duration_s']:.1f} s")
        print("eq. (46), measured (what the controller received) | true:")
        true_entry = dict(entry, controller="true", axes=truth)
        print(metrics.format_table([dict(entry, controller="measured"), true_entry]))
        if "cism_in_layer" in result.internals:
            inside = {a: 100.0 * float(np.mean(np.abs(result.internals[f"cism_{a}_surface"]) < g["mu"]))
                      for a, g in controller.attitude.items()}
            print(f"CISM: {100.0 * float(np.mean(result.internals['cism_in_layer'])):.1f}% of samples inside the "
                  f"boundary layer |s| < mu on some axis (cism_in_layer); per axis "
                  + ", ".join(f"{a} {v:.1f}%" for a, v in inside.items()))
        if entry["position_lag"]:
            print(lag.describe(entry["position_lag"], scenario.estimator.position_delay_s))
        if args.log and not log_failed:
            print(f"log: {args.log}")
    if log_failed:
        print(log_failed, file=sys.stderr)
    if not finite:
        print("offboard sim: the flight diverged (non-finite state)", file=sys.stderr)
    return 1 if log_failed or not finite else 0


def cmd_fly(args):
    scenario = position_scenario(load_scenario(args.scenario), "a mission needs a position reference")
    controller = fly_controller(args)
    from offboard.fly import files_beside_log, fly
    if args.log:  # before the link opens its .tlog beside it, and long before the flight's stats are written
        check_writable("--log", args.log)
        for beside in files_beside_log(args.log):
            if beside == Path(args.log):  # two writers on one file: neither log would be readable
                raise ConfigError(f"--log {args.log}: fly writes its {beside.suffix} beside the CSV log, here under "
                                  "the same name: give the CSV log another suffix (.csv)")
            check_writable("--log", args.log, beside)
    from offboard.link import LinkError
    try:
        return fly(args, scenario, controller)
    except LinkError as exc:
        print(f"offboard fly: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def position_scenario(scenario, why):
    """The scenario, if it flies a position trajectory; its attitude steps (the collective
    held at hover) are `sim`'s alone: ConfigError saying why."""
    if scenario.trajectory.attitude_step_rad is not None:
        raise ConfigError(f"{scenario.path}: attitude steps (trajectory.attitude_step_rad) are flown by `offboard sim` "
                          f"only: {why}")
    return scenario


def fly_controller(args):
    """The companion's controller for `fly`: --controller, required in attitude, rates and
    torque; refused in position (the autopilot's own cascade flies, and a log that named our
    controller would mislead), rather than silently ignored. None in position."""
    if args.setpoint == "position":
        refuse_controller_in_position(args)
        return None
    if args.controller is None:
        raise ConfigError(f"--setpoint {args.setpoint} needs --controller (ladrc-cism | ladrc | pid, or a YAML path)")
    return load_controller(args.controller)


def refuse_controller_in_position(args):
    """`fly` and `check`: no --controller with --setpoint position, where the autopilot's own
    controller flies the reference (a check or a log that named ours would mislead)."""
    if args.setpoint == "position" and args.controller is not None:
        raise ConfigError(f"--controller {args.controller}: not used with --setpoint position (the autopilot's "
                          "own controller flies the reference); leave it out")


def cmd_check(args):
    from offboard.check import run_check
    from offboard.link import LinkError
    refuse_controller_in_position(args)
    try:
        return run_check(args)
    except LinkError as exc:  # the link could not be opened
        print(f"offboard check: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def cmd_report(args):
    from offboard.logs import read_log
    entries, labels, windows, told = [], [], [], []
    for path in args.logs:
        meta, columns, phases = read_log(path)
        keep = np.ones(len(phases), dtype=bool)
        if args.phase == "track":
            keep &= np.array([p == "track" for p in phases])
            if not keep.any():
                seen = ", ".join(sorted(set(phases)))
                raise LogError(f"{path}: no 'track' samples (phases here: {seen}); use --phase all to score them all")
        if args.t_from is not None:
            keep &= columns["t"] >= args.t_from
        if args.t_to is not None:
            keep &= columns["t"] <= args.t_to
        if not keep.any():
            raise LogError(f"{path}: no samples in the selected phase/window")
        if args.truth and "x_true" not in columns:
            raise LogError(f"{path}: --truth needs x_true, y_true, z_true (a sim log)")
        window = {k: v[keep] for k, v in columns.items()}
        selected = metrics.scorable_rows(window, truth=args.truth)
        unmeasured = metrics.non_finite_measurement_rows(window, truth=args.truth)
        if not len(selected["t"]):
            missing = [c for a in metrics.AXES for c in (a, f"{a}_ref") if not np.isfinite(window[c]).any()]
            what = f" ({', '.join(missing)} never given)" if missing else ""
            raise LogError(f"{path}: no sample with a measurement and a reference on every axis in the "
                           f"selected phase/window{what}")
        if "skipped" in meta:
            print(f"offboard report: {path}: skipped {meta['skipped']}", file=sys.stderr)
        if unmeasured:  # a diverged flight is not to pass for a scored one (rows without a reference are fly's landing)
            print(f"offboard report: {path}: {unmeasured} of {len(window['t'])} rows have a non-finite measurement "
                  "and are left out of the scores", file=sys.stderr)
        entry = _entry(path, meta.get("controller"), meta.get("scenario"), selected)
        entry["axes"] = metrics.axis_metrics(selected, truth=args.truth)
        entry["rows_non_finite"] = unmeasured
        entries.append(entry)
        windows.append(selected)
        name = meta.get("controller") or Path(path).name
        labels.append(f"{name} ({meta['source']})" if "source" in meta else name)
        told.append(_number_or_none(meta.get("position_delay_s")))  # what sim or fly was told, where it says
    if args.json:
        print(strict_json({"logs": entries}))
    else:
        print(metrics.format_table(entries, labels) if len(entries) == 1 else metrics.format_comparison(entries, labels))
        for label, entry, told_s in zip(labels, entries, told):
            if entry["position_lag"]:
                print(f"{label}: {lag.describe(entry['position_lag'], told_s)}")
    if args.plot:
        from offboard.figures import plot_logs
        try:
            written = plot_logs(list(zip(labels, windows)), args.plot)
        except RuntimeError as exc:
            raise LogError(str(exc)) from None
        except FileExistsError:  # the scores above are printed; mkdir's "File exists" would not say it is a file
            raise ConfigError(f"--plot {args.plot}: cannot make the folder for the figures (a file is in the way)") \
                from None
        except OSError as exc:
            raise ConfigError(f"--plot {args.plot}: cannot write the figures there ({exc.strerror or exc})") from None
        print(f"figures: {len(written)} PNG in {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0


class Progress:
    """A progress bar on stderr, redrawn in place on a terminal; elsewhere a line each time
    a tenth more is done. `done` counts the work finished on any worker, in steps of any
    size (a chunk of candidates, a cell), so a tenth is crossed rather than hit; a count
    that falls back starts a new bar (tune's second loop)."""

    def __init__(self, value_label="best F", stream=sys.stderr):
        self.stream = stream
        self.value_label = value_label
        self.tty = stream.isatty()
        self.t0 = time.perf_counter()
        self.done = self.tenth = 0  # the last count, and the tenth it had reached

    def __call__(self, stage, done, total, value):
        bar = "#" * (20 * done // total)
        line = (f"{stage:<8} [{bar:<20}] {done:>4}/{total} {self.value_label} {value:.5g}  "
                f"{time.perf_counter() - self.t0:5.0f} s")
        if done < self.done:
            self.tenth = 0
        tenth = 10 * done // total
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done == total else ""))
        elif tenth > self.tenth or done == total:
            self.stream.write(line + "\n")
        self.done, self.tenth = done, tenth
        self.stream.flush()


def open_pool(args):
    """The pool of `--workers` / `--scheduler` (offboard.parallel); ClusterError if none."""
    from offboard.parallel import open_pool as _open
    return _open(args.workers, args.scheduler)


def cmd_tune(args):
    from offboard.tuning import stage_steps, tune
    scenario = load_scenario(args.scenario or ("paper-lissajous" if args.robust else "paper-step"))
    start = load_controller(args.controller)
    if args.robust:
        if scenario.tuning.robust is None:
            raise ConfigError(f"{scenario.path}: --robust needs a 'tuning.robust' section (its draws' ranges)")
    else:
        try:
            stage_steps(scenario, "position")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    out = Path(args.out or f"runs/tune/{start.name}-{args.optimizer}{'-robust' if args.robust else ''}-seed{args.seed}.yaml")
    if args.optimizer == "cma":
        try:
            import cma  # noqa: F401
        except ImportError:
            raise ConfigError("--optimizer cma needs the cma package: pip install '.[tune]'") from None
    check_writable("--out", out)  # before the tuning, not after it
    if not args.robust:  # the iteration curves beside it
        for suffix in (".iterations.csv", ".iterations.png"):
            check_writable("--out", out, out.with_suffix(suffix))
    with open_pool(args) as pool:
        if args.robust:
            return _tune_robust(args, start, scenario, out, pool)
        print(f"offboard tune: {start.name} from {start.path}, {args.optimizer}, population {args.population} x "
              f"{args.iterations} iterations per loop, on {scenario.name} (seeds {list(scenario.tuning.seeds)}), "
              f"{pool.describe()}", file=sys.stderr)
        cfg, stages = tune(start, scenario, args.optimizer, args.population, args.iterations, args.seed, Progress(),
                           pool=pool)
    for r in stages:
        print(f"{r.stage} loop: index {r.start_cost:.5g} -> {r.best_cost:.5g} ({r.evaluations} candidates; "
              f"{', '.join(r.names)})")
    if not write_tuned(cfg, out):
        return 1
    curves = out.with_suffix(".iterations.csv")
    try:
        with open(curves, "w") as f:
            f.write("iteration," + ",".join(f"{r.stage}_best_index" for r in stages) + "\n")
            for i in range(args.iterations + 1):
                f.write(f"{i}," + ",".join(f"{r.curve[i]:.6g}" for r in stages) + "\n")
    except OSError as exc:  # the gains are written; the curves alone are lost
        print(f"wrote {out}")
        print(f"offboard tune: --out {out}: the iteration curves {curves} were not written ({exc.strerror or exc})",
              file=sys.stderr)
        return 1
    print(f"wrote {out} (fly it: offboard sim --controller {out} --scenario paper-lissajous) and {curves}")
    try:
        from offboard.figures import plot_iteration_curves
        print(f"iteration curves: {plot_iteration_curves([(args.optimizer, stages)], out.with_suffix('.iterations.png'))}")
    except RuntimeError as exc:  # no matplotlib: the tuning stands, the figure is skipped
        print(f"offboard tune: no figure: {exc}", file=sys.stderr)
    return 0


def _tune_robust(args, start, scenario, out, pool):
    from offboard.tuning import tune_robust
    rc = scenario.tuning.robust
    print(f"offboard tune --robust: {start.name} from {start.path}, {args.optimizer}, population {args.population} x "
          f"{args.iterations} iterations, {rc.risk} over {rc.draws} draws"
          f"{f' and {len(rc.corners)} corners' if rc.corners else ''} of {scenario.name}, {pool.describe()}",
          file=sys.stderr)
    cfg, result = tune_robust(start, scenario, args.optimizer, args.population, args.iterations, args.seed,
                              Progress("best risk"), pool=pool)
    print(f"robust: risk {result.start_cost:.5g} -> {result.best_cost:.5g} ({result.evaluations} candidates)")
    if not write_tuned(cfg, out):
        return 1
    print(f"wrote {out}")
    return 0


def write_tuned(cfg, out):
    """Write the tuned controller to `out` (checked before the tuning); where that fails all
    the same (a full disk), print its YAML on stdout so that the tuning is not lost, one line
    on stderr, and False."""
    from offboard.config import controller_yaml, write_controller_yaml
    try:
        write_controller_yaml(cfg, out)
        return True
    except OSError as exc:
        print(controller_yaml(cfg), end="")
        print(f"offboard tune: --out {out}: not written ({exc.strerror or exc}); the tuned controller is the YAML "
              "printed on stdout", file=sys.stderr)
        return False


def cmd_sweep(args):
    import csv

    from offboard.sweep import COLUMNS, sweep
    scenario = position_scenario(scenario_with_attitude_loop(args),
                                 "a sweep scores the position, which these leave to fall")
    configs = [load_controller(c) for c in args.controllers]
    controllers = list(zip(sweep_labels(args.controllers, configs), configs))
    for delay in args.gps_delay_s:
        if delay > 2.0:
            raise ConfigError(f"--gps-delay-s {delay:g}: at most 2 s")
    for rate in args.gps_rate_hz or ():
        if not divides_plant_rate(rate):
            raise ConfigError(f"--gps-rate-hz {rate:g}: must divide {PLANT_RATE_HZ:g} Hz (the plant rate)")
    out = Path(args.out)
    check_writable("--out", args.out, out / "sweep.csv")  # before the cells are flown, not after
    with open_pool(args) as pool:
        cells = len(controllers) * len(args.gust_m_s) * len(args.mass_scale) * len(args.gps_delay_s) * len(
            args.gps_rate_hz or [scenario.gps.rate_hz])
        print(f"offboard sweep: {cells} cells (controllers x gusts x masses x delays x rates), {args.seeds} seeds each, "
              f"{pool.describe()}", file=sys.stderr)
        rows = sweep(controllers, scenario, args.gust_m_s, args.mass_scale, args.gps_delay_s,
                     range(1, args.seeds + 1), args.broken_m, Progress("cell e_mse"), rates=args.gps_rate_hz,
                     pool=pool)
    print(f"{scenario.name}: 3D true e_mse [m], mean over seeds 1-{args.seeds}; 'broke' = diverged or an error over "
          f"{args.broken_m:g} m")
    width = max(14, *(len(label) + 1 for label, _ in controllers))  # labels in full: a/pid and b/pid differ
    print(f"{'controller':<{width}}{'gust m/s':>9}{'mass':>6}{'delay s':>8}{'gps Hz':>7}{'e_mse':>9}{'± std':>8}"
          f"{'e_max':>8}")
    for r in rows:
        e = "broke" if r["broken"] else f"{r['e_mse_xyz_m']:.4f}"
        print(f"{r['controller']:<{width}}{r['gust_max_m_s']:>9g}{r['mass_scale']:>6g}{r['gps_delay_s']:>8g}"
              f"{r['gps_rate_hz']:>7g}{e:>9}"
              f"{r['e_mse_xyz_std_m']:>8.4f}{r['e_max_m']:>8.3f}")
    try:  # after the table is printed: a disk that fills during the sweep loses nothing flown
        with open(out / "sweep.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
    except OSError as exc:
        print(f"offboard sweep: --out {args.out}: {out / 'sweep.csv'} was not written ({exc.strerror or exc})",
              file=sys.stderr)
        return 1
    print(f"table: {out / 'sweep.csv'}")
    try:
        from offboard.figures import plot_sweep
        print(f"heatmaps: {', '.join(str(p) for p in plot_sweep(rows, out))}")
    except RuntimeError as exc:
        print(f"offboard sweep: no figures: {exc}", file=sys.stderr)
    return 0


def sweep_labels(names, configs):
    """A label per --controllers entry, for the sweep's rows and heatmaps: the name, or a
    YAML's stem; where two are alike, the YAMLs' labels take as many of their folders as tell
    them apart (a/ladrc-cism, b/ladrc-cism: the paths as the user gave them), so no row or
    heatmap passes for another's. The same file twice: ConfigError."""
    files = [Path(cfg.path).resolve() for cfg in configs]
    for i, f in enumerate(files):
        if f in files[:i]:
            first = names[files.index(f)]
            raise ConfigError(f"--controllers: {names[i]} is given twice" if names[i] == first else
                              f"--controllers: {first} and {names[i]} are the same file ({f})")
    parts = [files[i].with_suffix("").parts if n.endswith((".yaml", ".yml")) else (n,) for i, n in enumerate(names)]
    depth = [1] * len(names)
    while True:
        labels = ["/".join(p[-d:]) for p, d in zip(parts, depth)]
        alike = [i for i, label in enumerate(labels) if labels.count(label) > 1]
        if not alike:
            return labels
        grow = [i for i in alike if depth[i] < len(parts[i]) - 1]  # parts[0] is the root, "/"
        if not grow:
            raise ConfigError(f"--controllers: {' and '.join(names[i] for i in alike)} would share the label "
                              f"{labels[alike[0]]}")
        for i in grow:
            depth[i] += 1


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return {"sim": cmd_sim, "fly": cmd_fly, "check": cmd_check, "report": cmd_report, "tune": cmd_tune,
                "sweep": cmd_sweep}[args.command](args)
    except (ConfigError, LogError, ClusterError) as exc:
        print(f"offboard {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # `offboard sim ... | head`: the reader has what it wanted (`fly` flies on)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python's exit flush: not again
        return 1


if __name__ == "__main__":
    sys.exit(main())
