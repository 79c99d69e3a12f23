"""The compiled closed loop (offboard.compiled) flies what the float path and the numpy
batch fly: the same laws, plant and draws, compiled from the same sources. What it does
not fly yet goes to the numpy batch."""
import dataclasses

import numpy as np
import pytest

from offboard import compiled as flights
from offboard.config import apply_overrides, load_controller, load_scenario
from offboard.sim import simulate

pytest.importorskip("numba")

STEP_RAD = (0.6, -0.5, 0.4)


@pytest.fixture
def compiled_calls(monkeypatch):
    """How many flights took the compiled path (so that a parity check cannot pass by both
    sides flying numpy)."""
    calls = []
    fly = flights.fly

    def counted(*args, **kwargs):
        calls.append(1)
        return fly(*args, **kwargs)
    monkeypatch.setattr(flights, "fly", counted)
    return calls


def _scenarios():
    gusty = load_scenario("hover-gust")  # mean wind, Dryden turbulence and discrete gusts
    step = load_scenario("paper-step")   # the lumped disturbance, the tuner's scenario
    # a plant off its model (heavier, slower motors) whose IMU has a slow tilt error
    imu = dataclasses.replace(step.imu, tilt_error_std_rad=(0.02, 0.01), tilt_error_time_s=1.5)
    plant = apply_overrides(step.plant, {"mass_kg": step.vehicle.mass_kg * 1.2, "motor_time_constant_s": 0.06},
                            step.path)
    lissajous = load_scenario("paper-lissajous")
    # the position loop told the drag, with no measurement delay (no prediction horizon)
    told = dataclasses.replace(lissajous.estimator, drag_known=True, position_delay_s=0.0)
    off_model = dataclasses.replace(step, imu=imu, plant=plant, gps=dataclasses.replace(step.gps, delay_s=0.2, rate_hz=10.0))
    return {"hover-gust": gusty, "paper-step": step, "paper-lissajous": lissajous,
            "off-model": off_model,
            # the thrust scale's changes not taken over by the laws' own estimates
            "not-handed-over": dataclasses.replace(off_model, estimator=dataclasses.replace(off_model.estimator,
                                                                                           thrust_handover=False)),
            "drag-told": dataclasses.replace(lissajous, estimator=told),
            "linked": dataclasses.replace(lissajous, link_latency_s=0.03),  # commands on their way up
            "px4-sih": load_scenario("px4-sih-lissajous"),  # the EKF-like estimate, a tilting IMU, the drag told
            "aided": dataclasses.replace(lissajous, link_latency_s=0.02,  # the accelerometer aid, over a link
                                         estimator=dataclasses.replace(lissajous.estimator, accel_aided=True))}


LAWS = ("ladrc-cism", "pid", "ladrc")
FLIGHTS = [(law, name, STEP_RAD) for law in LAWS for name in ("hover-gust", "paper-step", "off-model")] + [
    (law, name, None) for law in LAWS
    for name in ("hover-gust", "paper-step", "paper-lissajous", "off-model", "not-handed-over", "drag-told", "linked",
                 "px4-sih", "aided")]


@pytest.mark.parametrize("law, name, attitude_step_rad", FLIGHTS,
                         ids=[f"{c}-{n}-{'attitude' if a else 'cascade'}" for c, n, a in FLIGHTS])
def test_compiled_flights_fly_what_floats_and_numpy_fly(law, name, attitude_step_rad, compiled_calls, monkeypatch):
    """The attitude loop alone towards a step (the tuner's first stage), and the whole
    cascade (its second stage, sweeps): off its model, at a 10 Hz GPS, told the drag. The
    three vehicles are shared between threads as a larger batch's are (one per core)."""
    monkeypatch.setattr(flights, "MIN_VEHICLES_PER_THREAD", 1)
    scenario = _scenarios()[name]
    cfg = load_controller(law)
    seeds = [5, 6, 7]
    kw = dict(duration_s=2.5, log_internals=False, log_effort=True, attitude_step_rad=attitude_step_rad)
    fast = simulate(scenario, cfg, seeds=seeds, **kw)
    assert compiled_calls == [1]
    batch = simulate(scenario, cfg, seeds=seeds, compiled=False, **kw)
    assert len(compiled_calls) == 1
    assert fast.columns.keys() == batch.columns.keys()
    assert float(np.ptp(fast.columns["roll_true" if attitude_step_rad else "thrust_n"])) > 0.3  # it flew
    for key, value in batch.columns.items():
        # numpy's sin, atan2 are not libm's to the last bit: equal to 1e-12 of the value
        np.testing.assert_allclose(fast.columns[key], value, rtol=1e-12, atol=1e-12, err_msg=key)
    for key, value in batch.effort.items():
        np.testing.assert_allclose(fast.effort[key], value, rtol=1e-12, err_msg=key)
    for i, seed in enumerate(seeds):  # one vehicle on floats: the same libm, the same bits
        one = simulate(scenario, cfg, seeds=seed, **kw)
        for key, value in one.columns.items():
            assert np.array_equal(fast.columns[key][:, i], value), key
        for key, value in one.effort.items():
            assert fast.effort[key][i] == value, key


def test_a_batch_shared_between_threads_flies_what_one_thread_flies(monkeypatch):
    """fly() shares a batch of at least 2 x MIN_VEHICLES_PER_THREAD between threads (one per
    core): the same bits as the whole batch on one."""
    scenario, cfg = load_scenario("paper-lissajous"), load_controller("ladrc-cism")
    kw = dict(seeds=list(range(16)), duration_s=2.0, log_internals=False, log_effort=True)
    monkeypatch.setattr(flights, "MIN_VEHICLES_PER_THREAD", 3)  # 5 threads' worth: one per core
    shared = simulate(scenario, cfg, **kw)
    monkeypatch.setattr(flights, "MIN_VEHICLES_PER_THREAD", 10 ** 6)  # one thread
    whole = simulate(scenario, cfg, **kw)
    assert float(np.ptp(whole.columns["thrust_n"])) > 0.3  # it flew
    for key, value in whole.columns.items():
        assert np.array_equal(shared.columns[key], value, equal_nan=True), key
    for key, value in whole.effort.items():
        assert np.array_equal(shared.effort[key], value), key


def test_what_has_no_compiled_path_flies_the_numpy_batch(compiled_calls):
    scenario = load_scenario("paper-step")
    kw = dict(seeds=[1, 2], duration_s=1.5, attitude_step_rad=STEP_RAD)
    simulate(scenario, load_controller("ladrc-cism"), log_internals=True, **kw)  # internals: not compiled
    simulate(scenario, load_controller("ladrc-cism"), seeds=1, duration_s=1.5, attitude_step_rad=STEP_RAD,
             log_internals=False)                                                # one vehicle: floats
    assert compiled_calls == []


def _read(stream, before, taken, after=0):
    """A stream's rows: `before` by next(), `taken` at once by take(), `after` by next()."""
    def one_by_one(count):
        return np.asarray([stream.next() for _ in range(count)], dtype=float)
    return np.concatenate([one_by_one(before), stream.take(taken)] + ([one_by_one(after)] if after else []))


@pytest.mark.parametrize("seeds", [7, [7, 8, 9]], ids=["one", "batch"])
def test_a_stream_taken_at_once_draws_what_it_draws_one_by_one(seeds):
    """NormalStream.take (the compiled flight's draws) continues the one sequence that next()
    reads, across its blocks and whatever was read before."""
    from sitl_plant.environment import NormalStream
    one_by_one, at_once = NormalStream(seeds, "imu", 6, block=50), NormalStream(seeds, "imu", 6, block=50)
    expected = np.array([np.asarray(one_by_one.next(), dtype=float) for _ in range(180)])
    got = _read(at_once, 7, 120, 53)
    assert got.shape == expected.shape and np.array_equal(got, expected)
    assert not np.array_equal(got[:60], got[60:120])  # draws, not one row repeated


def test_a_batch_drawn_on_threads_draws_what_one_thread_draws(monkeypatch):
    """A big batch's generators fill their rows on one thread per core
    (offboard.shares.in_threads): the same draws, in the same places, as on one."""
    from sitl_plant import environment

    def draws():
        return _read(environment.NormalStream([4, 9, 4, 2, 7, 1, 8, 3, 5], "imu", 6, block=30), 40, 90)
    monkeypatch.setattr(environment, "MIN_DRAWS_PER_THREAD", 1)  # every block on threads
    threaded = draws()
    monkeypatch.setattr(environment, "MIN_DRAWS_PER_THREAD", 10 ** 9)  # on this thread
    assert np.array_equal(threaded, draws())


def test_in_threads_covers_every_index_once_in_contiguous_shares(monkeypatch):
    from offboard import shares
    monkeypatch.setattr(shares.os, "cpu_count", lambda: 2)
    seen = []
    shares.in_threads(lambda first, stop: seen.append((first, stop)), 37, 2)
    assert sorted(i for first, stop in seen for i in range(first, stop)) == list(range(37))
    assert len(seen) == 8  # four shares a thread
    seen.clear()
    shares.in_threads(lambda first, stop: seen.append((first, stop)), 5, 8)  # too few to share
    assert seen == [(0, 5)]


@pytest.mark.parametrize("uniform", [False, True], ids=["normal", "uniform"])
def test_a_seed_that_recurs_in_a_batch_draws_what_it_draws_once(uniform):
    """A tuning population flies every candidate on the same seeds: a recurring seed is drawn
    by one generator and its draws copied, the same numbers for each of its vehicles as a
    batch of distinct seeds gives it, by next() and take() alike."""
    from sitl_plant.environment import NormalStream
    recurring = _read(NormalStream([3, 5, 3, 3, 7], "gusts", 4, uniform=uniform, block=40), 50, 130, 20)
    distinct = _read(NormalStream([3, 5, 7], "gusts", 4, uniform=uniform, block=40), 50, 130, 20)
    assert recurring.shape == (200, 4, 5)
    assert np.array_equal(recurring[:, :, [0, 1, 4]], distinct)
    assert np.array_equal(recurring[:, :, 2], distinct[:, :, 0]) and np.array_equal(recurring[:, :, 3], distinct[:, :, 0])
    assert not np.array_equal(recurring[:, :, 0], recurring[:, :, 1])


def test_the_compiled_flight_is_keyed_on_every_source_it_compiles(tmp_path, monkeypatch):
    """numba's cache sees offboard/compiled.py only: the flight's cache is named after a
    digest of every module whose functions it compiles (offboard.jit), so an edited law
    compiles again (no stale flight), and a cache another version left is never read."""
    from pathlib import Path
    from offboard import jit
    modules = {fn.__module__ for fn in flights._compiled_functions()}
    sources = flights._sources()
    assert modules <= {m.__name__ for m in sources}
    before = jit.sources_digest(sources)
    assert flights._kernel().py_func.__qualname__ == f"_fly_{before}"
    for module in sources:
        edited = tmp_path / f"{module.__name__}.py"
        edited.write_bytes(Path(module.__file__).read_bytes() + b"\n# edited\n")
        with monkeypatch.context() as patch:
            patch.setattr(module, "__file__", str(edited))
            assert jit.sources_digest(sources) != before, module.__name__
    assert jit.sources_digest(sources) == before
