"""numba's on-disk cache, named after the sources a compiled function comes from.

numba names a function's cache files by the function's name and first line, and keys them on
the stamp of that function's own file. Two things go wrong with that here:

- a compiled function calls laws from other files (offboard.compiled flies offboard.laws,
  sitl_plant.physics, ...): an edit to one of them would fly the old compiled code;
- numba unpickles a cache's whole index before it looks at the stamp, so an index that
  another version of the sources left under the same name and line (after an upgrade, or an
  edit that moved the function), whose pickled argument types have since moved or gone,
  raises (AttributeError: Can't get attribute ...) instead of being compiled again.

So each cached function gets the digest of every source it compiles in its name: another
version of the sources uses other cache files, whatever lines it is at.
"""
import hashlib
import types
from pathlib import Path


def sources_digest(modules):
    """A short digest of the modules' source files, in the order given."""
    h = hashlib.sha256()
    for module in modules:
        h.update(Path(module.__file__).read_bytes())
    return h.hexdigest()[:16]


def cached_njit(fn, sources, **options):
    """numba.njit(cache=True, **options) of fn, its cache named after fn and the digest of
    `sources` (the modules whose functions it compiles, fn's own among them). Needs numba."""
    import numba
    named = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
    named.__kwdefaults__ = fn.__kwdefaults__
    named.__qualname__ = f"{fn.__qualname__}_{sources_digest(sources)}"
    named.__doc__ = fn.__doc__
    return numba.njit(cache=True, **options)(named)
