"""`--workers N` and `--scheduler ADDRESS` (offboard/parallel.py): a batch split into smaller
batches computes every vehicle to the last bit as the whole batch does, so `offboard sweep`,
`offboard tune` and `tune --robust` give identical results in this process, on N local
processes and on a Dask cluster (a LocalCluster of 2 workers on 127.0.0.1 here); the pools,
their errors and the progress they report. Tiny budgets: short flights, few candidates."""
import dataclasses
import functools
import io
import os
import re
import sys

import numpy as np
import pytest
import yaml

from offboard import cli, metrics, parallel, shares, tuning
from offboard.config import load_controller, load_scenario
from offboard.sim import simulate
from offboard.sweep import sweep

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLUSTER_TIMEOUT_S = 60


def _step_scenario(duration_s=1.5, seeds=(101,)):
    s = load_scenario("paper-step")
    return dataclasses.replace(s, tuning=dataclasses.replace(s.tuning, duration_s=duration_s, seeds=list(seeds)))


def _robust_scenario(draws=3, duration_s=1.0):
    s = load_scenario("paper-lissajous")
    rc = dataclasses.replace(s.tuning.robust, draws=draws, duration_s=duration_s)
    return dataclasses.replace(s, tuning=dataclasses.replace(s.tuning, robust=rc))


# ----------------------------------------------------------------------------- a split batch is the batch

def test_split_covers_the_range_in_near_equal_chunks():
    assert shares.split(7, 3) == [(0, 3), (3, 5), (5, 7)]
    assert shares.split(2, 5) == [(0, 1), (1, 2)]  # never an empty chunk
    assert shares.split(5, 1) == [(0, 5)]
    for n in range(1, 12):
        for parts in range(1, 14):
            chunks = shares.split(n, parts)
            assert chunks[0][0] == 0 and chunks[-1][1] == n and all(a < b for a, b in chunks)
            assert all(b1 == a2 for (_, b1), (a2, _) in zip(chunks, chunks[1:]))
            assert max(b - a for a, b in chunks) - min(b - a for a, b in chunks) <= 1


def test_sums_over_samples_do_not_depend_on_the_batch_width():
    # numpy adds a (samples, 1) column pairwise but the columns of a wider batch in order
    rng = np.random.default_rng(3)
    values = rng.standard_normal((501, 6)) * np.exp(4.0 * rng.standard_normal((501, 6)))
    whole = metrics.sum_over_samples(values)
    for a, b in ((0, 1), (1, 3), (3, 6), (5, 6)):
        assert np.array_equal(metrics.sum_over_samples(values[:, a:b]), whole[a:b])
    e_max, e_mse = metrics.e_max_mse(values)
    for j in range(6):
        one_max, one_mse = metrics.e_max_mse(values[:, j:j + 1])
        assert one_max[0] == e_max[j] and one_mse[0] == e_mse[j]


@pytest.mark.parametrize("controller, compiled, seed_sets", [
    ("ladrc-cism", True, ((101,), (101, 102))), ("ladrc", True, ((101,), (101, 102))),
    ("pid", True, ((101,), (101, 102))),
    ("ladrc-cism", False, ((101,),))],  # numpy's physics rows (no numba), slower: one controller, one seed
    ids=["ladrc-cism-numba", "ladrc-numba", "pid-numba", "ladrc-cism-numpy"])
def test_a_population_split_into_chunks_costs_each_candidate_as_one_batch(monkeypatch, controller, compiled,
                                                                          seed_sets):
    """Each chunk a batch of its own, down to a single vehicle: the same eq. (45) index to the
    last bit as the whole population in one batch, on both stages, one seed and two."""
    monkeypatch.setattr(tuning, "simulate", functools.partial(simulate, compiled=compiled))
    cfg = load_controller(controller)
    rng = np.random.default_rng(7)
    for seeds in seed_sets:
        scenario = _step_scenario(duration_s=1.5 if compiled else 1.2, seeds=seeds)
        for stage in tuning.STAGES:
            space = tuning.GainSpace(cfg, loop=stage)
            x = space.encode(cfg) + rng.normal(0.0, 0.6, (5, space.size))
            whole = tuning.stage_batch(space, scenario, x, stage)
            parts = [tuning.stage_batch(space, scenario, x[a:b], stage) for a, b in ((0, 1), (1, 3), (3, 5))]
            assert np.array_equal(np.concatenate(parts), whole), (seeds, stage)


def test_a_population_split_into_chunks_costs_each_candidate_as_one_batch_on_every_draw():
    scenario = _robust_scenario(draws=3, duration_s=1.5)
    draws = tuning.robust_draws(scenario)
    cfg = load_controller("ladrc-cism")
    space = tuning.GainSpace(cfg)
    x = space.encode(cfg) + np.random.default_rng(5).normal(0.0, 0.4, (4, space.size))
    for draw in draws:  # gusts, mass, inertia, motor lag, arm length, GPS delay and rate vary
        whole = tuning.robust_batch(space, draw, x, [101, 102], 1.5)
        parts = [tuning.robust_batch(space, draw, x[a:b], [101, 102], 1.5) for a, b in ((0, 1), (1, 4))]
        assert np.array_equal(np.concatenate(parts), whole)


class _CountingPool(parallel.InProcess):
    """Runs its tasks in this process as a pool of `slots` would split them, and counts them."""

    def __init__(self, slots):
        self.slots, self.tasks = slots, 0

    def map(self, fn, tasks, done=None):
        tasks = list(tasks)
        self.tasks += len(tasks)
        return super().map(fn, tasks, done)


def test_a_population_too_small_to_split_is_flown_in_this_process(monkeypatch):
    """Chunks below MIN_CHUNK_VEHICLES flights cost nearly what the whole batch does: the
    stage's population stays one batch here, whatever the pool; the same costs either way."""
    scenario = _step_scenario()
    space = tuning.GainSpace(load_controller("pid"))
    x = space.encode(load_controller("pid")) + np.random.default_rng(3).normal(0.0, 0.3, (6, space.size))
    pool = _CountingPool(slots=3)
    small = tuning.stage_cost(space, scenario, x, "attitude", pool)
    assert pool.tasks == 0  # 6 flights < 64: not handed to the pool
    monkeypatch.setattr(tuning, "MIN_CHUNK_VEHICLES", 2)
    split = tuning.stage_cost(space, scenario, x, "attitude", pool)
    assert pool.tasks == 3  # chunks of 2 flights, one per slot
    assert np.array_equal(split, small)


def test_the_pool_keeps_the_order_of_the_tasks_and_reports_each():
    seen = []
    with parallel.open_pool(workers=1) as pool:
        assert isinstance(pool, parallel.InProcess) and pool.slots == 1
        assert pool.map(divmod, [(7, 2), (9, 4)], lambda i, r: seen.append((i, r))) == [(3, 1), (2, 1)]
    assert seen == [(0, (3, 1)), (1, (2, 1))]


@pytest.mark.slow
def test_local_workers_share_the_cores_out_between_their_threads():
    """A big batch flies on a thread per core (shares.in_threads); on N workers each gets
    its share of the cores, not all of them (two workers on two cores had run four threads),
    and this process keeps its own."""
    with parallel.open_pool(workers=2) as pool:
        assert pool.map(shares.threads_available, [(), ()]) == [max(1, (os.cpu_count() or 1) // 2)] * 2
    assert shares.threads_available() == (os.cpu_count() or 1)


def test_progress_writes_a_line_each_tenth_crossed_in_steps_of_any_size():
    stream = io.StringIO()
    progress = cli.Progress("best F", stream=stream)
    for done in (7, 14, 21, 28, 35, 42, 49, 56, 63, 70):  # chunks of 7 of 70: every step crosses a tenth
        progress("attitude", done, 70, 1.0)
    for done in (1, 4, 6, 9, 13):  # of 13, no tenth is hit exactly: 1 crosses none, then 3, 4, 6 tenths, all
        progress("position", done, 13, 1.0)
    lines = stream.getvalue().splitlines()
    assert len([line for line in lines if line.startswith("attitude")]) == 10
    assert [re.search(r"\d+/\d+", line).group() for line in lines if line.startswith("position")] == [
        "4/13", "6/13", "9/13", "13/13"]
    stream = io.StringIO()
    progress = cli.Progress("cell e_mse", stream=stream)
    for done, label in enumerate(["pid"] * 4 + ["ladrc"] + ["pid"] + ["ladrc"] * 4, start=1):  # the sweep's labels
        progress(label, done, 10, 0.1)
    assert len(stream.getvalue().splitlines()) == 10


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("command", [["sweep"], ["tune", "--controller", "pid"], ["tune", "--controller", "pid", "--robust"]])
@pytest.mark.parametrize("workers", ["0", "-2"])
def test_workers_below_one_is_one_line_and_exit_2(run_offboard, command, workers):
    r = run_offboard(*command, "--workers", workers)
    assert r.returncode == 2 and "--workers" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_workers_and_scheduler_together_is_one_line_and_exit_2(run_offboard):
    r = run_offboard("sweep", "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786")
    assert r.returncode == 2 and "--scheduler" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", [["sweep"], ["tune", "--controller", "pid"]])
def test_scheduler_without_distributed_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path, command):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` fails as when not installed
    assert cli.main(command + ["--scheduler", "tcp://127.0.0.1:8786", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "pip install '.[cluster]'" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("address, expected", [
    ("nonsense", "not a scheduler address"), ("tcp://127.0.0.1:notaport", "not a scheduler address"),
    ("tcp://:8786", "not a scheduler address"), ("http://127.0.0.1:8786", "unknown protocol")])
def test_a_malformed_scheduler_address_is_refused_before_connecting(address, expected):
    pytest.importorskip("distributed")
    with pytest.raises(parallel.ClusterError, match=expected):
        parallel.open_pool(scheduler=address, timeout_s=1.0)


def test_a_scheduler_that_does_not_answer_is_one_line():
    pytest.importorskip("distributed")
    with pytest.raises(parallel.ClusterError, match="no Dask scheduler answered") as exc:
        parallel.open_pool(scheduler="tcp://127.0.0.1:9", timeout_s=1.0)  # the discard port: nobody listens
    assert "\n" not in str(exc.value)


# ----------------------------------------------------------------------------- the same on every pool

@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster of 2 single-threaded worker processes on 127.0.0.1, closed after
    the module; its workers import this tree (PYTHONPATH)."""
    distributed = pytest.importorskip("distributed")
    import dask
    saved = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = ROOT + (os.pathsep + saved if saved else "")
    try:
        with dask.config.set({"distributed.comm.timeouts.connect": "20s"}), \
                distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                         scheduler_port=0, dashboard_address=None) as local:
            yield local
    finally:
        if saved is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = saved


def _pools(cluster):
    yield "1 worker", parallel.open_pool(workers=1)
    yield "3 workers", parallel.open_pool(workers=3)
    yield "LocalCluster of 2", parallel.open_pool(scheduler=cluster.scheduler_address, timeout_s=CLUSTER_TIMEOUT_S)


@pytest.mark.slow
def test_tune_tune_robust_and_sweep_are_identical_on_every_pool(cluster, monkeypatch):
    monkeypatch.setattr(tuning, "MIN_CHUNK_VEHICLES", 1)  # split even these few candidates across the pool
    start = load_controller("pid")
    step, robust = _step_scenario(), _robust_scenario()
    calm = dataclasses.replace(load_scenario("paper-lissajous-calm"), duration_s=2.0)
    results, flown = {}, {}
    for name, pool in _pools(cluster):
        with pool:
            assert pool.slots == {"1 worker": 1, "3 workers": 3, "LocalCluster of 2": 2}[name]
            calls = []
            tuned, stages = tuning.tune(start, step, "afoa", population=5, iterations=2, seed=4, pool=pool,
                                        progress=lambda *a: calls.append(a))
            robust_cfg, robust_result = tuning.tune_robust(start, robust, "afoa", population=4, iterations=2, seed=4,
                                                           pool=pool, progress=lambda *a: calls.append(a))
            rows = sweep([("pid", start)], calm, [0.0, 2.0], [1.0], [0.1, 0.2], [1, 2], pool=pool)
        results[name] = (tuned, [(s.start_cost, s.best_cost, s.curve) for s in stages], robust_cfg,
                         (robust_result.start_cost, robust_result.curve), rows)
        flown[name] = {stage: max(d for s, d, _, _ in calls if s == stage) for stage, _, _, _ in calls}
    reference = repr(results["1 worker"])
    for name in results:
        assert repr(results[name]) == reference, name  # every float to the last bit
        # the bars count every candidate flown, on whichever worker
        assert flown[name] == {"attitude": 10, "position": 10, "robust": 8}, name


def _write(path, name, change):
    data = yaml.safe_load(open(os.path.join(ROOT, "configs", "scenarios", f"{name}.yaml")))
    change(data)
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.slow
def test_the_commands_write_identical_files_with_any_workers_or_a_cluster(run_offboard, tmp_path, cluster):
    calm = _write(tmp_path / "calm.yaml", "paper-lissajous-calm", lambda d: d.update(duration_s=2.0))
    step = _write(tmp_path / "step.yaml", "paper-step", lambda d: d["tuning"].update(duration_s=1.0))
    robust = _write(tmp_path / "robust.yaml", "paper-lissajous",
                    lambda d: d["tuning"]["robust"].update(draws=3, duration_s=1.0))
    outputs = {}
    for name, where in (("1", ["--workers", "1"]), ("2", ["--workers", "2"]),
                        ("cluster", ["--scheduler", cluster.scheduler_address])):
        out = tmp_path / name
        r = run_offboard("sweep", "--controllers", "pid", "--scenario", calm, "--gust-m-s", "0", "2", "--mass-scale",
                         "1", "--gps-delay-s", "0.1", "0.2", "--seeds", "2", "--out", out, *where)
        assert r.returncode == 0, r.stderr
        assert "4/4" in r.stderr
        t = run_offboard("tune", "--controller", "pid", "--scenario", step, "--population", "3", "--iterations", "2",
                         "--out", out / "tuned.yaml", *where)
        assert t.returncode == 0, t.stderr
        b = run_offboard("tune", "--controller", "pid", "--robust", "--scenario", robust, "--population", "3",
                         "--iterations", "2", "--out", out / "robust.yaml", *where)
        assert b.returncode == 0, b.stderr
        outputs[name] = [(out / f).read_text() for f in ("sweep.csv", "tuned.yaml", "tuned.iterations.csv",
                                                         "robust.yaml")]
    assert outputs["2"] == outputs["1"] and outputs["cluster"] == outputs["1"]
