"""Elementwise math that works on plain floats (one vehicle) and numpy arrays (a batch).

Every control law and the plant are written once, as arithmetic over per-axis values that
are either Python floats or numpy arrays of shape (N,). Plain float arithmetic is about
twenty times faster than numpy on a single value, and numpy is what makes a batch of
thousands of vehicles fast, so the laws pick their math functions by the type of their
input through this module instead of being written twice.
"""
import math

import numpy as np


def is_batch(x):
    return isinstance(x, np.ndarray)


def sin(x):
    return np.sin(x) if isinstance(x, np.ndarray) else math.sin(x)


def cos(x):
    return np.cos(x) if isinstance(x, np.ndarray) else math.cos(x)


def tan(x):
    return np.tan(x) if isinstance(x, np.ndarray) else math.tan(x)


def tanh(x):
    return np.tanh(x) if isinstance(x, np.ndarray) else math.tanh(x)


def sqrt(x):
    return np.sqrt(x) if isinstance(x, np.ndarray) else math.sqrt(x)


def exp(x):
    return np.exp(x) if isinstance(x, np.ndarray) else math.exp(x)


def atan2(y, x):
    if isinstance(y, np.ndarray) or isinstance(x, np.ndarray):
        return np.arctan2(y, x)
    return math.atan2(y, x)


def asin_clamped(x):
    """asin with its argument clamped to [-1, 1] (rounding can push |x| just past 1)."""
    if isinstance(x, np.ndarray):
        return np.arcsin(np.clip(x, -1.0, 1.0))
    return math.asin(min(1.0, max(-1.0, x)))


def maximum(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.maximum(a, b)
    return a if a > b else b


def minimum(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.minimum(a, b)
    return a if a < b else b


def clip(x, lo, hi):
    """Clamp x to [lo, hi]; lo, hi may be floats or arrays."""
    if isinstance(x, np.ndarray) or isinstance(lo, np.ndarray) or isinstance(hi, np.ndarray):
        return np.minimum(np.maximum(x, lo), hi)
    return lo if x < lo else hi if x > hi else x


def where(cond, a, b):
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b


def wrap_pi(angle):
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def finite(x):
    """True where x is finite (elementwise for arrays)."""
    if isinstance(x, np.ndarray):
        return np.isfinite(x)
    return math.isfinite(x)
