#!/usr/bin/env python3
"""Speed of `offboard sweep --workers 2` against `--workers 1` (issue 13's goal: at least 1.7x),
printed; not a test.

    python tools/bench_parallel.py [--workers 1 2] [--repeats 1] [--tune] [-- SWEEP ARGS ...]

Runs `offboard sweep` with its defaults (3 controllers x 27 cells x 3 seeds of the 20 s
paper-lissajous), or with the sweep arguments after `--`, once per worker count (each as
its own process, the way a user runs it; alternated when repeated; after one untimed run,
so that numba compiling what its cache lacks is not timed for one count), and prints the wall
time of each, the CPU time its processes used, the speedup over the first worker count,
and whether every sweep.csv is byte-identical to the first. With --tune, the same for a
short `offboard tune` (population 30, 3 iterations per loop) and `tune --robust`
(population 16, 2 iterations, the 8 draws of paper-lissajous), their tuned YAML compared.
The load average before and after each run is printed beside it, and after each command
the speedup that N pure-Python processes get at that moment over one (its ceiling): on a
shared machine the others' load takes cores from the workers, so read the speedup with it.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load():
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


SPIN = "x = 0\nfor i in range(20_000_000):\n    x += i\n"


def ceiling(workers):
    """How much faster `workers` CPU-bound processes at once get through work than one, now:
    a pure-Python loop run alone, then `workers` copies of it at once. On a shared machine
    the others' load (and CPUs that share a core) put this below `workers`; a speedup
    measured beside it cannot be more."""
    def spin(n):
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(n)]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0
    one = spin(1)
    return workers * one / spin(workers)


def run(args, workers, out, label):
    """(wall s, CPU s of the command's processes) of one `offboard ...` run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load_before = load()
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "offboard.cli", *args, "--workers", str(workers), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        sys.exit(f"bench_parallel: {label} --workers {workers} failed (exit {r.returncode}): {r.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"  {label} --workers {workers}: {wall:7.1f} s wall, {cpu:7.1f} s CPU "
          f"(load average 1/5/15 min before {load_before}, after {load()})", flush=True)
    return wall, cpu


def bench(label, args, workers_list, repeats, result_file, tmp):
    """Time the command with each worker count: (True if every run wrote the same result file,
    {workers: best wall s})."""
    walls = {w: [] for w in workers_list}
    texts = {w: [] for w in workers_list}
    top = max(workers_list)
    # untimed, once: numba compiles what its cache lacks in the first run, which would
    # otherwise be timed for the first worker count alone
    run(args, workers_list[0], Path(tmp) / f"{label}-warm-up" / ("" if label == "sweep" else result_file),
        f"{label} (warm-up, not timed)")
    before = ceiling(top)
    for k in range(repeats):
        for w in (workers_list if k % 2 == 0 else workers_list[::-1]):
            out = Path(tmp) / f"{label}-w{w}-r{k}"
            wall, _ = run(args, w, out if label == "sweep" else out / result_file, label)
            walls[w].append(wall)
            texts[w].append((out / result_file).read_text())
    reference = texts[workers_list[0]][0]
    print(f"  {top} CPU-bound processes at once did {before:.2f}x the work of one before these runs, "
          f"{ceiling(top):.2f}x after (the ceiling of the speedup on this machine at its load)")
    base = min(walls[workers_list[0]])
    for w in workers_list:
        same = all(t == reference for t in texts[w])
        print(f"{label} --workers {w}: best of {repeats} {min(walls[w]):.1f} s, speedup {base / min(walls[w]):.2f}x "
              f"over --workers {workers_list[0]}; {result_file} {'identical' if same else 'DIFFERENT'}")
    return all(t == reference for w in workers_list for t in texts[w]), {w: min(walls[w]) for w in workers_list}


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--tune", action="store_true", help="also time a short offboard tune")
    ap.add_argument("--json", metavar="PATH", help="also write the figures to PATH as JSON (tools/speed_table.py reads them)")
    args = ap.parse_args(argv)
    print(f"bench_parallel: {os.cpu_count()} cores, load average {load()}; uptime: "
          f"{subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    identical = True
    with tempfile.TemporaryDirectory(prefix="bench_parallel-") as tmp:
        sweep_args = ["sweep", *extra]
        print(f"offboard {' '.join(sweep_args)} (the defaults unless given after --):")
        same, walls = bench("sweep", sweep_args, args.workers, args.repeats, "sweep.csv", tmp)
        identical &= same
        figures = {f"sweep_workers{w}_wall_s": s for w, s in walls.items()}
        figures["sweep_identical"] = same
        if args.tune:
            for label, tune_args in (
                    ("tune", ["tune", "--controller", "ladrc-cism", "--population", "30", "--iterations", "3"]),
                    ("robust", ["tune", "--controller", "ladrc-cism", "--robust", "--population", "16",
                                "--iterations", "2"])):
                print(f"offboard {' '.join(tune_args)}:")
                identical &= bench(label, tune_args, args.workers, args.repeats, "tuned.yaml", tmp)[0]
    print(f"after: load average {load()}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
