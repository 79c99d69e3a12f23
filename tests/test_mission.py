"""The mission's state machine (offboard.mission.Mission) on synthetic samples: no socket, no
clock but the timestamps it is given. Phase order, the ramps' continuity, the settle rules,
the track's length and the return."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from offboard.config import TrajectoryConfig
from offboard.mission import PHASES, SETTLE_MAX_S, SETTLED_M, Mission, ramp
from offboard.trajectory import Trajectory

PERIOD_MS = 20  # 50 Hz position samples
LISSAJOUS = TrajectoryConfig(type="lissajous", center_m=(0.0, 0.0, 9.5), amplitude_m=(1.0, 1.0, 0.0),
                             omega_rad_s=(0.5, 0.25, 0.0), phase_rad=(0.0, 0.0, 0.0), yaw_rad=0.3, step_time_s=0.0)
GROUND = (0.2, -0.1, 0.05)


def mission(duration_s=20.0, settle_s=3.0, speed=1.0):
    return Mission(Trajectory(LISSAJOUS), duration_s, settle_s, speed)


def fly(m, position=None, t0_ms=1000, start=GROUND, limit_s=200.0):
    """Feed m samples every PERIOD_MS until it lands; position(t_ms, ref_before) gives each
    sample's position (default: where the last reference was). Returns rows of
    (t_ms, phase the sample was taken in, reference)."""
    m.start(t0_ms, start)
    rows, pos, t = [], start, t0_ms
    while not m.done:
        assert t - t0_ms < limit_s * 1000, "the mission did not end"
        phase = m.phase
        ref = m.update(t, pos)
        rows.append((t, phase, ref))
        t += PERIOD_MS
        pos = ref.pos if position is None else position(t, ref)
    return rows


def runs(rows):
    """[(phase, first t_ms, sample count)] in order."""
    out = []
    for t, phase, _ in rows:
        if out and out[-1][0] == phase:
            out[-1][2] += 1
        else:
            out.append([phase, t, 1])
    return [tuple(r) for r in out]


def test_phase_order_and_the_end():
    m = mission()
    assert m.phase == "takeoff" and not m.done
    rows = fly(m)
    assert [r[0] for r in runs(rows)] == ["takeoff", "settle", "track", "return"]
    assert m.phase == "land" and m.done and PHASES[-1] == "land"
    with pytest.raises(RuntimeError):
        m.update(rows[-1][0] + PERIOD_MS, m.start_point)  # no reference of ours while the autopilot lands


def test_the_ramps_are_continuous_and_start_and_end_at_rest():
    m = mission()
    rows = fly(m)
    p0 = m.start_point
    assert p0 == pytest.approx((0.0, 0.0, 9.5))
    takeoff = [r for r in rows if r[1] == "takeoff"]
    ret = [r for r in rows if r[1] == "return"]
    last_track = [r for r in rows if r[1] == "track"][-1][2]
    for ramp_rows, start in ((takeoff, GROUND), (ret, last_track.pos)):
        # the first sample of the return is one period into its ramp, the take-off's at its start
        first, last = ramp_rows[0][2], ramp_rows[-1][2]
        assert first.pos == pytest.approx(start, abs=1e-3) and last.pos == pytest.approx(p0)
        assert math.hypot(*first.vel) < 0.06 and last.vel == pytest.approx((0.0, 0.0, 0.0))
        assert ramp(start, p0, 0.0, 1.0)[:3] == (tuple(start), (0.0, 0.0, 0.0), tuple(
            (p - s0) * 6.0 / (1.5 * math.dist(start, p0)) ** 2 for s0, p in zip(start, p0)))  # at rest
        assert last.acc == (0.0, 0.0, 0.0)  # the hold after it asks for none either
        for (_, _, a), (_, _, b) in zip(ramp_rows, ramp_rows[1:]):
            step = math.dist(a.pos, b.pos)
            mean_vel = [(pa + pb) / 2 for pa, pb in zip(a.vel, b.vel)]
            # the position moves as its velocity says: no jump anywhere along it
            assert step == pytest.approx(math.hypot(*mean_vel) * PERIOD_MS / 1000.0, abs=2e-4)
            assert max(abs(va - vb) for va, vb in zip(a.vel, b.vel)) < 0.05  # no velocity step
        peak = max(math.hypot(*r[2].vel) for r in ramp_rows)
        assert peak == pytest.approx(1.0, rel=0.02)  # 1.5 x the mean of the transit speed, 1 m/s
    # the return ramp starts where the track ended, at the trajectory's last point
    assert last_track.pos == pytest.approx(Trajectory(LISSAJOUS).at(20.0)[0])
    assert all(r[2].yaw == 0.3 for r in rows)


def test_ramp_duration_and_an_empty_ramp():
    pos, vel, acc, done = ramp((0.0, 0.0, 0.0), (0.0, 0.0, 3.0), 2.25, 1.0)  # 1.5 x 3 m / 1 m/s = 4.5 s
    assert pos == pytest.approx((0.0, 0.0, 1.5)) and vel[2] == pytest.approx(1.0) and not done
    assert ramp((0.0, 0.0, 0.0), (0.0, 0.0, 3.0), 4.5, 1.0)[3]
    assert ramp((1.0, 1.0, 1.0), (1.0, 1.0, 1.0), 0.1, 1.0) == ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True)


def test_settle_takes_at_least_settle_s_when_settled_at_once():
    m = mission(settle_s=3.0)
    settle = [r for r in runs(fly(m)) if r[0] == "settle"][0]
    assert settle[2] * PERIOD_MS == 3000  # from the end of the take-off ramp: 3.0 s of samples


def test_settle_waits_to_be_within_tolerance_for_a_second():
    offset_until_ms = {}

    def position(t, ref):
        # 0.3 m off the start point for the first 5 s of settling, then within 0.05 m
        if m.phase != "settle":
            return ref.pos
        start = offset_until_ms.setdefault("t", t)
        off = 0.3 if t - start < 5000 else 0.05
        assert off > SETTLED_M or off < SETTLED_M
        return (ref.pos[0] + off, ref.pos[1], ref.pos[2])

    m = mission(settle_s=3.0)
    settle = [r for r in runs(fly(m, position)) if r[0] == "settle"][0]
    # within tolerance from 5 s on: tracking starts 1 s later
    assert settle[2] * PERIOD_MS == pytest.approx(6000, abs=PERIOD_MS)


def test_settle_is_left_after_at_most_20_s_whatever_the_error():
    def position(t, ref):
        return (ref.pos[0], ref.pos[1] + (0.5 if m.phase == "settle" else 0.0), ref.pos[2])

    m = mission(settle_s=3.0)
    settle = [r for r in runs(fly(m, position)) if r[0] == "settle"][0]
    assert settle[2] * PERIOD_MS == SETTLE_MAX_S * 1000


def test_settle_resets_when_the_vehicle_drifts_out():
    def position(t, ref):
        if m.phase != "settle":
            return ref.pos
        start = seen.setdefault("t", t)
        # in from the start, out for a moment at 2.5 s (before settle_s is up), in again
        off = 0.2 if 2500 <= t - start < 2600 else 0.0
        return (ref.pos[0] + off, ref.pos[1], ref.pos[2])

    seen = {}
    m = mission(settle_s=3.0)
    settle = [r for r in runs(fly(m, position)) if r[0] == "settle"][0]
    assert settle[2] * PERIOD_MS == pytest.approx(3600, abs=2 * PERIOD_MS)  # a second in again after 2.6 s


@pytest.mark.parametrize("duration_s", [20.0, 7.5])
def test_track_lasts_duration_s(duration_s):
    m = mission(duration_s=duration_s)
    rows = fly(m)
    track = [r for r in rows if r[1] == "track"]
    assert len(track) == round(duration_s * 1000 / PERIOD_MS)  # 1000 rows at 50 Hz for 20 s
    traj = Trajectory(LISSAJOUS)
    t0 = m.track_start_ms
    for t, _, ref in track[::97]:
        pos, vel, acc = traj.at((t - t0) / 1000.0)
        assert ref.pos == pytest.approx(pos) and ref.vel == pytest.approx(vel) and ref.acc == pytest.approx(acc)


def test_timestamps_not_sample_counts_drive_it():
    """Samples at 10 Hz with gaps: the phases last as long by the timestamps."""
    m = mission(duration_s=5.0, settle_s=1.0)
    m.start(0, GROUND)
    t, pos, phases = 0, GROUND, {}
    while not m.done:
        phase = m.phase
        ref = m.update(t, pos)
        phases.setdefault(phase, [t, t])[1] = t
        pos = ref.pos
        t += 100 if (t // 100) % 7 else 300  # a gap now and then
    track_start, track_end = phases["track"]
    assert 4700 <= track_end - track_start <= 5000
    assert phases["settle"][1] - phases["settle"][0] >= 1000


def test_reference_at_a_later_time_is_the_phases_own_and_leaves_the_phase():
    """`fly` asks for the reference of when a command acts (the sample's time plus the link's
    delay): the same phase's reference, further on; the phase does not move."""
    m = mission(duration_s=5.0, settle_s=1.0)
    m.start(0, GROUND)
    assert m.reference_at(300).pos == pytest.approx(ramp(GROUND, m.start_point, 0.3, 1.0)[0])
    t, pos = 0, GROUND
    while m.phase != "track":
        pos = m.update(t, pos).pos
        t += PERIOD_MS
    traj = Trajectory(LISSAJOUS)
    ahead = m.reference_at(m.track_start_ms + 1060)
    assert m.phase == "track" and ahead.pos == pytest.approx(traj.at(1.06)[0]) and ahead.vel == pytest.approx(traj.at(1.06)[1])
    assert m.reference_at(m.track_start_ms + 60_000).pos == pytest.approx(traj.at(5.0)[0])  # held at the end
    m.phase = "land"
    assert m.reference_at(t) is None


# ----------------------------------------------------------------------------- the entry (offboard.trajectory)

def _with_entry(accel_m_s2, cfg=LISSAJOUS):
    return Trajectory(dataclasses.replace(cfg, entry_accel_m_s2=accel_m_s2))


def test_the_entry_leaves_the_first_point_at_rest_and_catches_the_trajectory_up():
    """The commanded reference starts where the trajectory does, at rest, with the
    trajectory's own acceleration; it asks at most entry_accel_m_s2 more than the trajectory
    does (the peak is reached); its velocity and acceleration are its position's derivatives;
    and it has joined the trajectory within a few entry time constants."""
    traj = _with_entry(3.0)
    pos0, vel0, acc0 = traj.command_at(0.0)
    assert traj.eases and pos0 == pytest.approx(traj.at(0.0)[0], abs=1e-12)
    assert vel0 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12) and acc0 == pytest.approx(traj.at(0.0)[2], abs=1e-12)
    ts = np.linspace(0.0, 4.0, 40_001)
    eased = np.array([np.concatenate(traj.command_at(t)) for t in ts])
    plain = np.array([np.concatenate(traj.at(t)) for t in ts])
    catch_up = eased - plain
    assert np.linalg.norm(catch_up[:, 6:], axis=1).max() == pytest.approx(3.0, rel=1e-4)
    assert np.linalg.norm(catch_up[:, :3], axis=1).max() == pytest.approx(0.84 * math.hypot(0.5, 0.25) / traj.entry_rad_s,
                                                                          rel=1e-3)
    for deriv in (0, 3):  # velocity from position, acceleration from velocity
        numeric = np.gradient(eased[:, deriv:deriv + 3], ts, axis=0)[1:-1]
        assert np.abs(numeric - eased[1:-1, deriv + 3:deriv + 6]).max() < 1e-5
    assert np.abs(catch_up[ts >= 20.0 / traj.entry_rad_s]).max() < 1e-5


def test_no_entry_or_a_start_at_rest_commands_the_trajectory_itself():
    """At rest includes a start at rest up to rounding: a tiny |v0| would make the entry's
    rate w enormous, and w^2 t^2 overflow to inf against exp(-w t)'s 0 (NaN)."""
    step = dataclasses.replace(LISSAJOUS, type="step", amplitude_m=(1.0, 0.0, 0.0), step_time_s=1.0)
    at_a_turn = dataclasses.replace(LISSAJOUS, amplitude_m=(1e-150, 0.0, 0.0), phase_rad=(math.pi / 2, math.pi / 2, 0.0))
    assert 0.0 < math.hypot(*Trajectory(at_a_turn).at(0.0)[1]) < 1e-9
    for traj in (_with_entry(0.0), _with_entry(3.0, step), _with_entry(3.0, at_a_turn)):
        assert not traj.eases
        for t in (0.0, 0.3, 1.7):
            assert traj.command_at(t) == traj.at(t)


def test_the_mission_commands_the_entry_and_scores_the_trajectory():
    """In track, update() gives the trajectory (what fly logs and scores) and
    reference_at(command=True) the entry's catch-up (what the controllers fly)."""
    traj = _with_entry(3.0)
    m = Mission(traj, 5.0, 1.0, 1.0)
    m.start(0, GROUND)
    t, pos = 0, GROUND
    while m.phase != "track":
        pos = m.update(t, pos).pos
        t += PERIOD_MS
    start = m.track_start_ms
    commanded = m.reference_at(start, command=True)
    assert commanded.pos == pytest.approx(m.start_point) and commanded.vel == pytest.approx((0.0, 0.0, 0.0))
    assert m.update(start + 100, pos).vel == pytest.approx(traj.at(0.1)[1])
    assert m.reference_at(start + 100, command=True).vel == pytest.approx(traj.command_at(0.1)[1])
    assert traj.command_at(0.1)[1][0] < 0.5 * traj.at(0.1)[1][0]  # setting off


def test_a_negative_entry_acceleration_is_refused(tmp_path):
    from offboard.config import ConfigError, load_scenario
    path = tmp_path / "bad.yaml"
    text = (Path(__file__).parents[1] / "configs" / "scenarios" / "paper-lissajous.yaml").read_text()
    path.write_text(text.replace("  yaw_rad: 0.0\n", "  yaw_rad: 0.0\n  entry_accel_m_s2: -1.0\n", 1))
    with pytest.raises(ConfigError, match="trajectory.entry_accel_m_s2"):
        load_scenario(path)
