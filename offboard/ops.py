"""Elementwise math that works on plain floats (one vehicle) and numpy arrays (a batch).

Every control law and the plant are written once, as arithmetic over per-axis values that
are either Python floats or numpy arrays of shape (N,). Plain float arithmetic is about
twenty times faster than numpy on a single value, and numpy is what makes a batch of
thousands of vehicles fast, so the laws pick their math functions by the type of their
input through this module instead of being written twice.

The dispatch is `type(x) is ndarray` (not isinstance): it halves the cost of each call on
the float path. numpy scalars (np.float64) take the math path, which accepts them.

A controller's hot loop picks once instead of at every call: `math_for(values)` gives the
namespace FLOAT (the math module's functions themselves, no dispatch) when every value is
a float, else ARRAY (numpy's), and the laws take it as their `m` argument (default: this
module, which dispatches per call). The functions are the same either way, so a law is
still written once.
"""
import types
import math

import numpy as np

from offboard import floatmath

_ND = np.ndarray
_sin, _cos, _tan, _tanh, _sqrt, _exp, _atan2 = (math.sin, math.cos, math.tan, math.tanh, math.sqrt,
                                                math.exp, math.atan2)
_nsin, _ncos, _ntan, _ntanh, _nsqrt, _nexp, _natan2, _nasin = (np.sin, np.cos, np.tan, np.tanh, np.sqrt,
                                                               np.exp, np.arctan2, np.arcsin)
_nmax, _nmin, _nclip, _nwhere, _nfinite = np.maximum, np.minimum, np.clip, np.where, np.isfinite


def is_batch(x):
    return type(x) is _ND


def sin(x):
    return _nsin(x) if type(x) is _ND else _sin(x)


def cos(x):
    return _ncos(x) if type(x) is _ND else _cos(x)


def tan(x):
    return _ntan(x) if type(x) is _ND else _tan(x)


def tanh(x):
    return _ntanh(x) if type(x) is _ND else _tanh(x)


def sqrt(x):
    return _nsqrt(x) if type(x) is _ND else _sqrt(x)


def exp(x):
    return _nexp(x) if type(x) is _ND else _exp(x)


def atan2(y, x):
    if type(y) is _ND or type(x) is _ND:
        return _natan2(y, x)
    return _atan2(y, x)


def asin_clamped(x):
    """asin with its argument clamped to [-1, 1] (rounding can push |x| just past 1)."""
    return _asin_clamped_array(x) if type(x) is _ND else floatmath.asin_clamped(x)


def maximum(a, b):
    if type(a) is _ND or type(b) is _ND:
        return _nmax(a, b)
    return a if a > b else b


def minimum(a, b):
    if type(a) is _ND or type(b) is _ND:
        return _nmin(a, b)
    return a if a < b else b


def clip(x, lo, hi):
    """Clamp x to [lo, hi]; lo, hi may be floats or arrays."""
    if type(x) is _ND or type(lo) is _ND or type(hi) is _ND:
        return _nmin(_nmax(x, lo), hi)
    return lo if x < lo else hi if x > hi else x


def where(cond, a, b):
    if type(cond) is _ND:
        return _nwhere(cond, a, b)
    return a if cond else b


wrap_pi = floatmath.wrap_pi  # arithmetic alone: floats and arrays alike


def finite(x):
    """True where x is finite (elementwise for arrays)."""
    return _nfinite(x) if type(x) is _ND else math.isfinite(x)


# ----------------------------------------------------------------------------- picked once

def _clip_array(x, lo, hi):
    return _nmin(_nmax(x, lo), hi)


def _asin_clamped_array(x):
    return _nasin(_nclip(x, -1.0, 1.0))


FLOAT = floatmath  # the math module's functions themselves and float helpers: no dispatch
ARRAY = types.SimpleNamespace(sin=_nsin, cos=_ncos, tan=_ntan, tanh=_ntanh, sqrt=_nsqrt, exp=_nexp, atan2=_natan2,
                              clip=_clip_array, minimum=_nmin, maximum=_nmax, where=_nwhere, wrap_pi=wrap_pi,
                              finite=_nfinite, asin_clamped=_asin_clamped_array)


def math_for(values):
    """FLOAT if every value is a plain number, else ARRAY (any numpy array among them)."""
    return ARRAY if any(type(v) is _ND for v in values) else FLOAT
