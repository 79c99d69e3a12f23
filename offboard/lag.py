"""How late the position a flight flew on was, read off its log: the lag of the logged
position behind the acceleration that the logged attitude and thrust make.

The companion compensates a measurement delay it is told (the scenario's
estimator.position_delay_s: the GPS's delay when it flies on the raw GPS, 0 on an EKF's
output, which is predicted to now), and a delay told short by 0.15 s or more makes the
loops oscillate (docs/robustness.md). This is how a user checks the delay told against a
flight. A position measured d late, y(t) = p(t - d), has the second differences

    y(t + L) - 2 y(t) + y(t - L) = integral over |s| <= L of (L - |s|) p''(t - d + s) ds

and p'' across the world's z is the thrust along the body z axis over the mass, f/m, plus
what wind and drag add. So the lag is the shift d of f's horizontal part that explains the
position's second differences best: a least-squares fit of one scale (1/m, for both axes;
a mass off the model's changes nothing) and a constant per axis (a steady wind), for each
candidate d. Wind and drag that change are left in the fit's residual. A lag is read only
where the fit explains at least R2_MIN of the second differences: a flight whose
acceleration changes quickly against the GPS's noise (manoeuvres; or the loops oscillating,
as a delay told short makes them). A hover, and often a smooth Lissajous, say too little:
their lag is None.
"""
import dataclasses

import numpy as np

from offboard import laws

LAG_MIN_S = -0.1        # candidates from this [s] (a lag of 0, an EKF's output, is then inside them)
LAG_MAX_S = 0.6         # to this: beyond any GPS's delay
LAG_STEP_S = 0.005
HALF_WINDOW_S = 0.3     # L above: long against the GPS noise, short against the motion
FINE_DT_S = 0.002       # the thrust's grid for the integral
DURATION_MIN_S = 4.0    # of a flight, for a lag at all
DURATION_MAX_S = 3600.0  # its fine grid then 1.8 M points; a longer span (a clock that jumped) is not read
SEGMENTS = 4            # the flight cut into these, each fitted alone, for the spread
R2_MIN = 0.3            # less of the second differences explained than this: no lag read
# a lag this far from the delay told is worth a word: 0.15 s short breaks the loops, and reads
# of flights beyond the tuning ranges were off by up to 0.12 s (tools/lag_accuracy.py)
MISMATCH_S = 0.12


COLUMNS = ("t", "x", "y", "roll", "pitch", "yaw", "thrust_n")  # a log's, in position_lag's order


@dataclasses.dataclass(frozen=True)
class PositionLag:
    lag_s: float     # the best shift, over the whole flight
    r2: float        # the share of the position's second differences the fit explains there
    spread_s: float  # half the range of the segments' own best shifts


def position_lag(t_s, x_m, y_m, roll_rad, pitch_rad, yaw_rad, thrust_n):
    """The log's PositionLag (columns: arrays of its rows, in time order), or None when the
    flight is too short or moves too little to tell. Rows with a non-finite value are left
    out."""
    cols = [np.asarray(c, dtype=float) for c in (t_s, x_m, y_m, roll_rad, pitch_rad, yaw_rad, thrust_n)]
    ok = np.logical_and.reduce([np.isfinite(c) for c in cols])
    t, x, y, roll, pitch, yaw, thrust = (c[ok] for c in cols)
    if len(t) < 3 or not DURATION_MIN_S <= t[-1] - t[0] <= DURATION_MAX_S or np.any(np.diff(t) <= 0.0):
        return None
    body_z = laws.thrust_direction(roll, pitch, yaw)
    force = (thrust * body_z[0], thrust * body_z[1])  # the thrust's horizontal part [N]
    lags = np.arange(LAG_MIN_S, LAG_MAX_S + LAG_STEP_S / 2, LAG_STEP_S)
    half = max(HALF_WINDOW_S, 1.5 * float(np.median(np.diff(t))))  # a few samples apart on a slow GPS
    at = t[(t >= t[0] + half + LAG_MAX_S) & (t <= t[-1] - half + LAG_MIN_S)]
    if len(at) < 3 * SEGMENTS:
        return None
    fine = np.arange(t[0], t[-1], FINE_DT_S)
    n = int(round(half / FINE_DT_S))
    kernel = (half - np.abs(np.arange(-n, n + 1) * FINE_DT_S)) * FINE_DT_S
    starts = np.linspace(0, len(at), SEGMENTS + 1).astype(int)[:-1]
    rows = _sums(np.ones(len(at)), starts)
    # per candidate, over each segment and over all: the second differences d and the
    # thrust's integrals k at the candidate's shift, each axis' mean removed (its constant),
    # as sums of d k, k^2 and d^2 over both axes
    num, den, total = np.zeros((3, len(lags), SEGMENTS + 1))
    for pos, f in zip((x, y), force):
        d = np.interp(at + half, t, pos) - 2.0 * np.interp(at, t, pos) + np.interp(at - half, t, pos)
        d -= d.mean()  # the sums below then lose no digits to a large mean
        smoothed = np.convolve(np.interp(fine, t, f), kernel, mode="same")  # the kernel is symmetric
        smoothed -= smoothed.mean()
        s_d = _sums(d, starts)
        total += _sums(d * d, starts) - s_d * s_d / rows
        for j, shift in enumerate(lags):
            k = np.interp(at - shift, fine, smoothed)
            s_k = _sums(k, starts)
            num[j] += _sums(d * k, starts) - s_d * s_k / rows
            den[j] += _sums(k * k, starts) - s_k * s_k / rows
    # the share of the second differences that one scale on the integrals explains (at most 1)
    explained = np.clip(num * num / (np.maximum(den, 1e-300) * np.maximum(total, 1e-300)), 0.0, 1.0)
    whole = explained[:, -1]
    r2 = float(np.max(whole))
    if not r2 >= R2_MIN or np.argmax(whole) in (0, len(lags) - 1):  # at an end: no optimum inside
        return None
    own = [_refined(lags, explained[:, i]) for i in range(SEGMENTS)]
    return PositionLag(lag_s=_refined(lags, whole), r2=r2, spread_s=0.5 * (max(own) - min(own)))


def _sums(values, starts):
    """The sums of values over each segment (from each start to the next) and over all."""
    parts = np.add.reduceat(values, starts)
    return np.append(parts, parts.sum())


def _refined(lags, explained):
    """The candidate that explains most, refined between its neighbours by a parabola."""
    j = int(np.argmax(explained))
    if 0 < j < len(lags) - 1:
        a, b, c = explained[j - 1], explained[j], explained[j + 1]
        curvature = a - 2.0 * b + c
        if curvature < 0.0:
            return float(lags[j] + 0.5 * (a - c) / curvature * (lags[1] - lags[0]))
    return float(lags[j])


def describe(lag, told_s=None):
    """One line on a PositionLag; with the delay the companion was told (told_s), a word on
    what to change where they differ by more than MISMATCH_S."""
    line = (f"position lag behind the attitude and thrust: {lag.lag_s:.3f} s ± {lag.spread_s:.3f} "
            f"(the fit explains {100.0 * lag.r2:.0f}% of the position's second differences)")
    if told_s is not None and abs(lag.lag_s - told_s) > MISMATCH_S:
        line += (f"; the companion was told {told_s:.3f} s: the scenario's estimator.position_delay_s may be off "
                 f"(about {lag.lag_s:.2f} by this flight)")
    return line
