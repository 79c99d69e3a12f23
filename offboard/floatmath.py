"""The math functions for plain floats, as a module: offboard.ops.FLOAT, the `m` a law is
handed when every value is a float (one vehicle). A module, not a namespace object, so that
numba can take it as a law's `m` too and compile the laws from their one source
(offboard.compiled): every function here is plain float arithmetic or the math module's."""
import math

sin, cos, tan, tanh, sqrt, exp, atan2 = math.sin, math.cos, math.tan, math.tanh, math.sqrt, math.exp, math.atan2
finite = math.isfinite
_PI = math.pi
_TWO_PI = 2.0 * math.pi


def clip(x, lo, hi):
    return lo if x < lo else hi if x > hi else x


def minimum(a, b):
    return a if a < b else b


def maximum(a, b):
    return a if a > b else b


def where(cond, a, b):
    return a if cond else b


def wrap_pi(angle):
    """Wrap an angle to [-pi, pi)."""
    return (angle + _PI) % _TWO_PI - _PI


def asin_clamped(x):
    """asin with its argument clamped to [-1, 1] (rounding can push |x| just past 1)."""
    return math.asin(1.0 if x > 1.0 else -1.0 if x < -1.0 else x)
