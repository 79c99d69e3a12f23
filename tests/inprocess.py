"""`offboard fly` against the emulator in one process, on the emulator's clock, with no socket.

The companion's side is offboard.link.Link with its connection replaced (InProcessLink: the
same commands, retries, parameters, setpoints and tlog), the emulator's is
sitl_plant.server.Emulator with no transport (its protocol's bytes come here). Every
packet crosses as bytes through pymavlink's parser, both ways, and meets the emulator's own
fault model (sitl_plant.transport.Faults: loss and latency), on emulator time. Whenever the
companion waits (Link._wait), the emulator is stepped until it has sent something or the
wait is over; the companion's clock is the emulator's (fly(clock=...)). So a whole mission
runs faster than real time and gives the same result every run: the companion computes in
zero emulator time, and nothing reads the wall clock but the log writers' flush timers.

A test helper, not part of either package: the companion runtime may not import the
emulator (tests/test_layers.py), and this module needs both.
"""
import os
from collections import deque

os.environ.setdefault("MAVLINK20", "1")

from offboard.cli import build_parser, fly_controller  # noqa: E402
from offboard.config import load_scenario  # noqa: E402
from offboard.fly import fly  # noqa: E402
from offboard.link import COMPANION_COMPONENT_ID, COMPANION_SYSTEM_ID, Link  # noqa: E402
from offboard.transport import mav  # noqa: E402
from sitl_plant.server import Emulator  # noqa: E402
from sitl_plant.transport import Faults  # noqa: E402


class InProcessEmulator:
    """An Emulator and its end of a wire in memory: what it sends waits in `down` (after
    loss and latency) for the companion; what the companion sends is parsed and handled
    (after loss and latency) at the emulator's time."""

    def __init__(self, scenario, loss_pct=0.0, latency_ms=0.0, seed=None):
        self.down = deque()  # packets for the companion, due now
        self.emu = Emulator(scenario, out=self)
        seed = scenario.wind.seed if seed is None else seed
        self.faults = Faults(loss_pct, latency_ms / 1000.0, seed, clock=self.now)
        self.parser = mav.MAVLink(None, srcSystem=COMPANION_SYSTEM_ID, srcComponent=COMPANION_COMPONENT_ID)
        self.parser.robust_parsing = True

    def now(self):
        return self.emu.t_s

    @property
    def params(self):
        return self.emu.params

    def set_param(self, name, value):
        """As a PARAM_SET would, without the wire."""
        self.emu.params.set(name, value)
        self.emu.protocol.apply_param(name)

    # the emulator's side
    def write(self, buf):
        """Bytes the emulator's protocol encoded."""
        self.faults.send(buf, self.down.append)

    def deliver(self, buf):
        """Bytes the companion sent: parsed, and handled when their latency has passed."""
        try:
            msgs = self.parser.parse_buffer(bytes(buf)) or []
        except Exception:  # noqa: BLE001 - as the socket's reader: whatever the bytes, it goes on
            msgs = []
        self._handle(self.faults.arrive([m for m in msgs if m.get_type() != "BAD_DATA"]))

    def _handle(self, msgs):
        for msg in msgs:
            self.emu.handle(msg)

    def step(self):
        """One plant step, then what has become due either way."""
        self.emu.step()
        if self.faults.latency_s:
            self._handle(self.faults.arrive(()))
            self.down.extend(self.faults.due_out())
        self.emu.announce()

    def advance(self, timeout_s):
        """Step until there is something for the companion or timeout_s has passed."""
        end = self.now() + timeout_s - 1e-9
        while not self.down and self.now() < end:
            self.step()


class InProcessLink(Link):
    """offboard.link.Link to an InProcessEmulator: its clock is the emulator's, its waits
    step the emulator, its packets cross in memory. Signing is not offered."""

    def __init__(self, wire, signing_key=None, tlog_path=None):
        if signing_key is not None:
            raise ValueError("the in-process link does not sign (the signing tests use sitl-plant)")
        self.wire = wire
        encoder = mav.MAVLink(None, srcSystem=COMPANION_SYSTEM_ID, srcComponent=COMPANION_COMPONENT_ID)
        self._attach(encoder, wire.deliver, tlog_path, wire.now)

    def _read(self):
        out = []
        while self.wire.down:
            try:
                msgs = self.mav.parse_buffer(self.wire.down.popleft()) or []
            except Exception:  # noqa: BLE001
                msgs = []
            out.extend(m for m in msgs if m.get_type() != "BAD_DATA")
        return out

    def _wait(self, timeout_s):
        self.wire.advance(timeout_s)

    def close(self):
        if self.tlog:
            self.tlog.close()
            self.tlog = None


def fly_args(scenario="paper-lissajous", controller="ladrc-cism", setpoint="attitude", log=None, *extra):
    """The arguments `offboard fly` would have (its parser's defaults)."""
    argv = ["fly", "--scenario", str(scenario), "--setpoint", setpoint] + (
        ["--controller", str(controller)] if controller is not None else [])
    if log is not None:
        argv += ["--log", str(log)]
    return build_parser().parse_args(argv + [str(a) for a in extra])


def fly_in_process(scenario="paper-lissajous", controller="ladrc-cism", setpoint="attitude", log=None, extra=(),
                   wire=None, **faults):
    """`offboard fly` with these arguments against an emulator of the same scenario (or
    `wire`, an InProcessEmulator set up by the caller), in this process (controller None:
    no --controller, as `position` wants). faults: loss_pct, latency_ms (emulator time, each
    way), seed. Returns (exit code, the wire)."""
    args = fly_args(scenario, controller, setpoint, log, *extra)
    scenario_cfg = load_scenario(args.scenario)
    wire = wire or InProcessEmulator(scenario_cfg, **faults)

    def connect(url, signing_key=None, tlog_path=None):
        return InProcessLink(wire, signing_key=signing_key, tlog_path=tlog_path)

    code = fly(args, scenario_cfg, fly_controller(args), connect=connect, clock=wire.now)
    return code, wire
