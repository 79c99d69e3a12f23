"""The layers, enforced: every module's imports of ours (at its top and inside its functions),
read with `ast`, against what its layer may import.

    core      offboard/ ops, floatmath (ops.FLOAT), frames, laws, controllers, prediction (the controllers' delay
              compensation), config, trajectory, metrics, arguments (CLI argument types), px4
              (PX4's codes on the wire), transport (the MAVLink transport: connection strings,
              non-blocking reads), jit (numba's cache named after its sources), shares (work
              cut into contiguous shares, threads for GIL-free loops), margins (the attitude
              laws' linear responses and phase margins: the tuner asks them of candidates,
              `fly` of the torque interface's link), lag (how late a log's position is behind its
              attitude and thrust): imports nothing else of ours
    emulator  sitl_plant/*: the core and itself
    bench     offboard/ sim, tuning, sweep, afoa, figures, parallel (where the batches are flown:
              this process, local processes, a Dask cluster): the core, itself, and the
              emulator's physics and environment (its estimate too: the Plant's published
              position; never its autopilot or its endpoint)
    runtime   offboard/ link, fly, check, display, logs, logfile, mission: the core and itself,
              never the emulator nor the bench; the mission (fly) is its top, which no other
              runtime module imports (check learns the stream rates from `mission`)
    command   offboard/cli: the core, the bench and the runtime (it starts them), not the emulator

The transport is in the core because both the companion's link and the emulator's endpoint
need it and neither may import the other. A new module must be given a layer here.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("offboard", "sitl_plant")

CORE = {"offboard", "offboard.ops", "offboard.floatmath", "offboard.frames", "offboard.laws", "offboard.controllers",
        "offboard.prediction", "offboard.config", "offboard.trajectory", "offboard.metrics", "offboard.arguments", "offboard.px4", "offboard.transport",
        "offboard.jit", "offboard.shares", "offboard.margins", "offboard.lag"}
BENCH = {"offboard.sim", "offboard.compiled", "offboard.tuning", "offboard.sweep", "offboard.afoa", "offboard.figures",
         "offboard.parallel"}
RUNTIME = {"offboard.link", "offboard.fly", "offboard.check", "offboard.display", "offboard.logs",
           "offboard.logfile", "offboard.mission"}
COMMAND = {"offboard.cli"}
EMULATOR_PHYSICS = {"sitl_plant.physics", "sitl_plant.environment", "sitl_plant.estimate"}
MISSION = "offboard.fly"
# the control laws and what they are built on know nothing of MAVLink, sockets, files or clocks;
# nor does the mission's state machine (runtime, but fed the autopilot's timestamps)
PURE = {"offboard.ops", "offboard.floatmath", "offboard.frames", "offboard.laws", "offboard.controllers", "offboard.prediction",
        "offboard.trajectory", "offboard.metrics", "offboard.px4", "offboard.mission", "offboard.lag"}
IO_MODULES = {"pymavlink", "serial", "socket", "subprocess", "time", "os", "io", "pathlib", "yaml", "sys"}


def module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def all_modules():
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


MODULES = all_modules()


def layer_of(name):
    if name.startswith("sitl_plant"):
        return "emulator"
    for layer, members in (("core", CORE), ("bench", BENCH), ("runtime", RUNTIME), ("command", COMMAND)):
        if name in members:
            return layer
    return None


def allowed(importer, imported):
    """Whether module `importer` may import module `imported` (both ours)."""
    layer, target = layer_of(importer), layer_of(imported)
    if layer == "core":
        return target == "core"
    if layer == "emulator":
        return target in ("core", "emulator")
    if layer == "bench":
        return target in ("core", "bench") or imported in EMULATOR_PHYSICS
    if layer == "runtime":
        return target == "core" or (target == "runtime" and (imported != MISSION or importer == MISSION))
    if layer == "command":
        return target in ("core", "bench", "runtime")
    return False


def imports_of(path, name):
    """(line, module) for every import in the file, top-level or nested; `from a import b`
    names a.b when that is a module of ours, else a. Relative imports are resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                out.append((node.lineno, full if full in MODULES else base))
        elif isinstance(node, ast.Call) and isinstance(node.func, (ast.Attribute, ast.Name)):
            func = node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id
            if func in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
                out.append((node.lineno, str(node.args[0].value)))
    return out


def ours(module):
    """The module of ours an imported name refers to (its longest known prefix), or None."""
    parts = module.split(".")
    for i in range(len(parts), 0, -1):
        candidate = ".".join(parts[:i])
        if candidate in MODULES:
            return candidate
    return None


def crossings():
    found = []
    for name, path in MODULES.items():
        for line, imported in imports_of(path, name):
            target = ours(imported)
            if target is None or target == name:
                continue
            if not allowed(name, target) and f"{path.relative_to(ROOT)}:{line}: " not in "".join(found):
                found.append(f"{path.relative_to(ROOT)}:{line}: {name} ({layer_of(name)}) imports "
                             f"{target} ({layer_of(target)})")
    return found


def test_every_module_has_a_layer():
    missing = [str(p.relative_to(ROOT)) for n, p in MODULES.items() if layer_of(n) is None]
    assert not missing, f"modules with no layer (give them one in tests/test_layers.py): {missing}"


def test_no_import_crosses_a_layer():
    found = crossings()
    assert not found, "imports across the layers:\n" + "\n".join(found)


def test_the_control_laws_do_no_io():
    found = []
    for name in sorted(PURE):
        path = MODULES[name]
        for line, imported in imports_of(path, name):
            if imported.split(".")[0] in IO_MODULES:
                found.append(f"{path.relative_to(ROOT)}:{line}: {name} imports {imported}")
    assert not found, "I/O in the pure core:\n" + "\n".join(found)


# ----------------------------------------------------------------------------- the checker itself

@pytest.mark.parametrize("source, name, expected", [
    ("import sitl_plant.server\n", "offboard.link", ["sitl_plant.server"]),
    ("def f():\n    from offboard.sim import simulate\n", "sitl_plant.autopilot", ["offboard.sim"]),
    ("from offboard import fly, px4\n", "offboard.check", ["offboard.fly", "offboard.px4"]),
    ("from . import physics\n", "sitl_plant.server", ["sitl_plant.physics"]),
    ("import importlib\nimportlib.import_module('offboard.fly')\n", "offboard.display", ["importlib", "offboard.fly"]),
])
def test_imports_are_found_wherever_they_are(tmp_path, source, name, expected):
    path = tmp_path / "m.py"
    path.write_text(source)
    assert [m for _, m in imports_of(path, name)] == expected


@pytest.mark.parametrize("importer, imported, ok", [
    ("sitl_plant.server", "offboard.link", False),
    ("sitl_plant.server", "offboard.transport", True),
    ("sitl_plant.autopilot", "offboard.sim", False),
    ("offboard.check", "offboard.fly", False),
    ("offboard.check", "offboard.mission", True),
    ("offboard.fly", "sitl_plant.physics", False),
    ("offboard.sim", "sitl_plant.physics", True),
    ("offboard.sim", "sitl_plant.server", False),
    ("offboard.sim", "offboard.logfile", False),
    ("offboard.laws", "offboard.link", False),
    ("offboard.cli", "offboard.fly", True),
    ("offboard.cli", "sitl_plant.server", False),
])
def test_the_rules(importer, imported, ok):
    assert allowed(importer, imported) == ok
