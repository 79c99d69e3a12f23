"""offboard.jit: numba's on-disk cache named after the sources a function compiles."""
import importlib.util
import sys

import pytest

from offboard import jit

pytest.importorskip("numba")

VERSION_1 = '''from typing import NamedTuple


class Pair(NamedTuple):
    a: float
    b: float


def total(p):
    return p.a + p.b
'''
# another version of the same file: the type the first one's cache pickled is gone, the
# function is at the same line (as after an upgrade, or an edit above it and below)
VERSION_2 = VERSION_1.replace("Pair", "Couple").replace("p.a + p.b", "p.a - p.b")


def _load(path, monkeypatch):
    """The module at path, importable by its name (as an installed one is: numba's cache
    pickles its types by reference then)."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, path.stem, module)
    spec.loader.exec_module(module)
    return module


def test_a_cache_another_version_of_the_sources_left_is_not_read(tmp_path, monkeypatch):
    source = tmp_path / "twopart.py"
    source.write_text(VERSION_1)
    first = _load(source, monkeypatch)
    assert jit.cached_njit(first.total, (first,))(first.Pair(2.0, 0.5)) == 2.5
    assert list((tmp_path / "__pycache__").glob("twopart.total_*.nbi"))  # it was cached

    source.write_text(VERSION_2)
    second = _load(source, monkeypatch)
    # numba's own name for the cache (function and line) would unpickle the first index,
    # whose Pair is gone, and raise; the digest names another cache
    assert jit.cached_njit(second.total, (second,))(second.Couple(2.0, 0.5)) == 1.5
    assert len(list((tmp_path / "__pycache__").glob("twopart.total_*.nbi"))) == 2

    source.write_text(VERSION_1)
    again = _load(source, monkeypatch)  # the first version back: its cache is found and read
    assert jit.cached_njit(again.total, (again,))(again.Pair(2.0, 0.5)) == 2.5


def test_the_digest_follows_every_source(tmp_path, monkeypatch):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    ma, mb = _load(a, monkeypatch), _load(b, monkeypatch)
    before = jit.sources_digest((ma, mb))
    b.write_text("y = 3\n")
    assert jit.sources_digest((ma, mb)) != before
    b.write_text("y = 2\n")
    assert jit.sources_digest((ma, mb)) == before
