"""The CSV telemetry log (DESIGN.md): one row per position-loop sample, ENU, SI, radians.

The first line is a comment naming the controller and the scenario
(`# offboard-log controller=NAME scenario=NAME ...`); the header row follows. Rows are
flushed at least every half second, so a killed process loses at most that much.
"""
import csv
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from offboard.config import read_text_file

REQUIRED_COLUMNS = ("t", "phase", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",
                    "x_ref", "y_ref", "z_ref", "roll_ref", "pitch_ref", "yaw_ref", "thrust_n")


def strict_json(obj, indent=None):
    """obj as strict JSON text (report --json's line, fly's stats): dataclasses as objects,
    numpy scalars as numbers, and a non-finite number (a diverged flight's) as null;
    json.dumps would print NaN or Infinity, which no JSON reader takes."""
    def plain(v):
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            v = dataclasses.asdict(v)
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v
    return json.dumps(plain(obj), indent=indent, allow_nan=False)


class LogError(ValueError):
    """A log that cannot be scored; the message is one line naming the file."""


class CsvLogWriter:
    def __init__(self, path, columns, meta):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = list(columns)
        self._file = open(self.path, "w", newline="")
        meta_text = " ".join(f"{k}={v}" for k, v in meta.items())
        self._file.write(f"# offboard-log {meta_text}\n")
        self._csv = csv.writer(self._file)
        self._csv.writerow(self.columns)
        self._file.flush()
        self._last_flush = time.monotonic()

    def write(self, values):
        self._csv.writerow(v if isinstance(v, str) else f"{v:.6g}" if abs(v) >= 1e5 else f"{v:.6f}" for v in values)
        now = time.monotonic()
        if now - self._last_flush >= 0.5:  # a killed process loses at most the last half second
            self._file.flush()
            self._last_flush = now

    def flush(self):
        self._file.flush()

    def close(self):
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_sim_log(path, result, meta):
    """Write a one-vehicle SimResult as a CSV log (all rows phase 'track')."""
    names = [c for c in result.columns]
    extra = list(result.internals)
    with CsvLogWriter(path, ["t", "phase"] + [c for c in names if c != "t"] + extra, meta) as w:
        data = [result.columns[c] for c in names if c != "t"] + [result.internals[c] for c in extra]
        t = result.columns["t"]
        for i in range(len(t)):
            w.write([float(t[i]), "track"] + [float(col[i]) for col in data])


def read_csv_log(path):
    """(meta dict, {column: numpy array}, phase list). Raises LogError with one clear line. A
    last line cut short (its writer stopped mid-row) is left out, meta['skipped'] saying so."""
    path = Path(path)
    text = read_text_file(path, LogError, "not a log the report reads (binary, but neither a ULog nor a MAVLink tlog)")
    cut = None
    if text and not text.endswith("\n"):  # a disk that filled, a power cut: the rows before it stand
        cut = text.count("\n") + 1
        text = text[:text.rindex("\n") + 1] if "\n" in text else ""
    lines = text.splitlines()
    meta = {}
    if lines and lines[0].startswith("#"):
        for item in lines[0].lstrip("#").split()[1:]:
            key, _, value = item.partition("=")
            meta[key] = value
        lines = lines[1:]
    if not lines:
        raise LogError(f"{path}: empty log (no header row)")
    reader = csv.reader(lines)
    header = next(reader)
    twice = [c for c in dict.fromkeys(header) if header.count(c) > 1]
    if twice:  # the columns are read by name: one of the two would be silently lost
        raise LogError(f"{path}: the header names column '{twice[0]}' {header.count(twice[0])} times")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise LogError(f"{path}: not an offboard CSV log (missing column '{missing[0]}')")
    first = 2 + bool(meta)  # the line number of the first sample
    if cut is not None:
        meta["skipped"] = f"line {cut}, the last, cut short"
    body = [(n, line) for n, line in enumerate(lines[1:], start=first) if line]
    if not body:
        raise LogError(f"{path}: log has a header but no samples")
    phase_idx = header.index("phase")
    for n, line in body:  # our logs quote nothing, so a row has len(header) - 1 commas
        if line.count(",") != len(header) - 1:
            raise LogError(f"{path}: line {n} has {line.count(',') + 1} fields, the header {len(header)} "
                           "(truncated log?)")
    numeric = [i for i in range(len(header)) if i != phase_idx]
    try:  # numpy's C parser: a 20-minute log in a fraction of a second
        arr = np.loadtxt([line for _, line in body], delimiter=",", usecols=numeric, dtype=float, ndmin=2,
                         comments=None)
    except ValueError:
        for n, line in body:
            fields = next(csv.reader([line]))
            try:
                [float(fields[i]) for i in numeric]
            except ValueError:
                raise LogError(f"{path}: line {n} holds a value that is not a number") from None
        raise LogError(f"{path}: a row could not be read as numbers") from None
    phases = [line.split(",", phase_idx + 1)[phase_idx] for _, line in body]
    return meta, {header[i]: arr[:, k] for k, i in enumerate(numeric)}, phases
