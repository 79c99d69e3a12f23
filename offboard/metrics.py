"""Tracking metrics of eq. (46) and the report's table and JSON."""
import math

import numpy as np

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
ANGLE_AXES = ("roll", "pitch", "yaw")


def tracking_errors(ref, measured, angle=False):
    """l_i = reference - measured at each sample (angles wrapped to [-pi, pi))."""
    err = np.asarray(ref, dtype=float) - np.asarray(measured, dtype=float)
    if angle:
        err = (err + math.pi) % (2.0 * math.pi) - math.pi
    return err


def sum_over_samples(values):
    """Sum along axis 0 (the samples). A batch (samples, N) is summed in sample order, so a
    vehicle's sum is the same to the last bit whatever the batch's width N: numpy's own sum
    adds the columns of a (samples, N > 1) array in order but a (samples, 1) one pairwise,
    which differs in the last bits, and a batch split across workers must not. One flight
    (samples,) keeps numpy's pairwise sum."""
    values = np.asarray(values, dtype=float)
    if values.ndim < 2 or values.shape[0] == 0:
        return np.sum(values, axis=0)
    return np.cumsum(values, axis=0)[-1]


def e_max_mse(err):
    """eq. (46): e_max = max |l_i|, e_mse = sqrt(mean(l_i^2)) (a root mean square, though the
    paper calls it mse). Along axis 0, so a batch (samples, N) gives one value per vehicle,
    the same for any N (sum_over_samples)."""
    err = np.asarray(err, dtype=float)
    if err.shape[0] == 0:
        raise ValueError("no samples to score")
    return np.max(np.abs(err), axis=0), np.sqrt(sum_over_samples(err * err) / err.shape[0])


def true_position_errors(columns):
    """Per axis x, y, z of a batch (columns (samples, N)): (e_max, e_mse) arrays (N,) of the
    true position, a NaN error counted as infinite; and the mask of flights whose errors are
    all finite."""
    out, finite = {}, True
    for axis in ("x", "y", "z"):
        err = columns[f"{axis}_ref"] - columns[f"{axis}_true"]
        finite = finite & np.all(np.isfinite(err), axis=0)
        out[axis] = e_max_mse(np.nan_to_num(err, nan=np.inf))
    return out, finite


def true_attitude_errors(columns):
    """Per axis roll, pitch, yaw of a batch: the e_mse arrays (N,) [rad] of the true attitude
    against the attitude loop's reference (yaw wrapped), a NaN error counted as infinite."""
    return {axis: e_max_mse(np.nan_to_num(tracking_errors(columns[f"{axis}_ref"], columns[f"{axis}_true"], angle=True),
                                          nan=np.inf))[1]
            for axis in ANGLE_AXES}


def _referenced(columns):
    """The rows with a finite reference on every axis."""
    keep = np.ones(len(columns["t"]), dtype=bool)
    for axis in AXES:
        keep &= np.isfinite(columns[f"{axis}_ref"])
    return keep


def _measured(columns, truth):
    """The rows with a finite measurement on every axis (with truth, the true columns too,
    where the log has them: what axis_metrics then scores)."""
    keep = np.ones(len(columns["t"]), dtype=bool)
    for axis in AXES:
        keep &= np.isfinite(columns[axis])
        if truth and f"{axis}_true" in columns:
            keep &= np.isfinite(columns[f"{axis}_true"])
    return keep


def scorable_rows(columns, truth=False):
    """The rows where every axis has a finite measurement and reference (fly logs carry no
    reference while the autopilot lands the vehicle); with truth, a finite true one too."""
    keep = _referenced(columns) & _measured(columns, truth)
    return {k: v[keep] for k, v in columns.items()}


def non_finite_measurement_rows(columns, truth=False):
    """How many rows scorable_rows leaves out for a non-finite measurement alone (every
    reference there): a flight that diverged, which the report must say; rows without a
    reference (fly's landing) are left out by design and not counted."""
    return int(np.count_nonzero(_referenced(columns) & ~_measured(columns, truth)))


def axis_metrics(columns, truth=False):
    """{axis: {"e_max": .., "e_mse": ..}} from log columns (arrays by name)."""
    out = {}
    for axis in AXES:
        measured = columns.get(f"{axis}_true") if truth else None
        if measured is None:
            measured = columns[axis]
        e_max, e_mse = e_max_mse(tracking_errors(columns[f"{axis}_ref"], measured, axis in ANGLE_AXES))
        out[axis] = {"e_max": float(e_max), "e_mse": float(e_mse)}
    return out


def format_table(entries, labels=None):
    """Text table: one block of e_max / e_mse columns per log entry (a dict as in the JSON)."""
    labels = labels or [e["controller"] or "?" for e in entries]
    head = f"{'axis':<6}" + "".join(f"{'e_max':>10}{'e_mse':>10}  " for _ in entries)
    names = f"{'':<6}" + "".join(f"{label[:20]:>20}  " for label in labels)
    lines = [names, head]
    for axis in AXES:
        unit = "rad" if axis in ANGLE_AXES else "m"
        cells = "".join(f"{e['axes'][axis]['e_max']:>10.4f}{e['axes'][axis]['e_mse']:>10.4f}  " for e in entries)
        lines.append(f"{axis:<6}{cells}{unit}")
    return "\n".join(lines)


def percent_less(first, other):
    """How much smaller `first` is than `other`, in percent of `other`: 100 (other - first) /
    other ("controller 1's e_max is X% less than controller 2's"; negative when it is more).

    Erratum: the paper's text gives 100 first / other under that name (Table 3, x e_max:
    0.1734 / 0.2562 = 67.68%, which it calls "67.68% less"); its figures are 100 minus ours."""
    return 100.0 * (other - first) / other if other else math.nan


def format_comparison(entries, labels):
    """Table 3 layout: a row per axis and index (e_max, e_mse), a column per log, and after
    each log but the first its "% less": how much less the first log's error is."""
    width = max(12, *(min(len(label), 24) + 2 for label in labels))
    head = f"{'axis':<6}{'index':<7}" + f"{labels[0][:24]:>{width}}" + "".join(
        f"{label[:24]:>{width}}{'% less':>9}" for label in labels[1:])
    lines = [head]
    for axis in AXES:
        unit = "rad" if axis in ANGLE_AXES else "m"
        for index in ("e_max", "e_mse"):
            first = entries[0]["axes"][axis][index]
            cells = f"{first:>{width}.4f}"
            for e in entries[1:]:
                other = e["axes"][axis][index]
                cells += f"{other:>{width}.4f}{percent_less(first, other):>9.2f}"
            lines.append(f"{axis if index == 'e_max' else '':<6}{index:<7}{cells}  {unit}")
    lines.append(f"% less: how much smaller the first log's error is than that log's, 100 (other - first) / other")
    return "\n".join(lines)
