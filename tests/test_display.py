"""The live display of `offboard fly`: a block redrawn in place on a terminal, plain lines
otherwise, drawn only on its wall-clock period or a phase change."""
import io
from types import SimpleNamespace

from offboard.display import PLAIN_PERIOD_S, TTY_PERIOD_S, StatusDisplay, mode_name, position_rate_hz
from offboard.px4 import MAIN_OFFBOARD


def fake_flight(phase="track", t_ms=20000):
    tel = SimpleNamespace(main_mode=MAIN_OFFBOARD, sub_mode=0, armed=True, pos_time_ms=t_ms)
    arrivals = [(0.0, t_ms - 20 * i) for i in range(60)][::-1]  # 50 Hz of autopilot time
    return SimpleNamespace(phase=phase, tel=tel, latencies_ms=[0.2] * 40 + [0.9], arrivals=arrivals,
                           error_now_m=0.0432, error_worst_m=0.181, track_start_ms=t_ms - 7700,
                           scenario=SimpleNamespace(duration_s=20.0))


class Untouchable:
    """A flight whose every attribute but the phase fails: what the loop pays between draws."""
    phase = "track"

    def __getattr__(self, name):
        raise AssertionError(f"read {name} between draws")


def test_plain_lines_once_a_period_and_at_each_phase_change():
    out = io.StringIO()
    d = StatusDisplay(out, tty=False)
    f = fake_flight()
    d.update(f, 100.0)
    d.update(Untouchable(), 100.0 + PLAIN_PERIOD_S / 2)  # nothing read, nothing drawn
    assert out.getvalue().count("\n") == 1
    f.phase = "return"
    d.update(f, 100.0 + PLAIN_PERIOD_S / 2)  # a phase change draws at once
    d.update(f, 100.0 + PLAIN_PERIOD_S * 1.6)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and "\x1b" not in out.getvalue()
    assert lines[0] == ("fly: t 20.0 s track OFFBOARD armed, error 0.043 m (worst 0.181 m), position 50.0 Hz, "
                        "latency 0.20 ms (0.90 ms max), track 12.3 s left of 20 s")
    assert " return " in lines[1] and lines[1].endswith("track done")


def test_terminal_block_is_redrawn_in_place():
    out = io.StringIO()
    d = StatusDisplay(out, tty=True)
    f = fake_flight()
    d.update(f, 0.0)
    first = out.getvalue()
    assert first.count("\n") == 4 and "\x1b[2K" in first and "\x1b[4F" not in first
    d.update(f, TTY_PERIOD_S / 2)
    assert out.getvalue() == first  # within the period: nothing
    d.update(f, TTY_PERIOD_S * 1.01)
    second = out.getvalue()[len(first):]
    assert second.startswith("\x1b[4F") and second.count("\x1b[2K") == 4  # up 4 lines, each cleared
    assert "phase track" in second and "mode OFFBOARD" in second and "armed yes" in second
    assert "now 0.043 m" in second and "worst 0.181 m" in second and "position 50.0 Hz" in second
    assert "12.3 s left" in second
    d.detach()  # something else printed: a new block below it
    d.update(f, 1.0)
    assert not out.getvalue()[len(first) + len(second):].startswith("\x1b[4F")


def test_figures_before_there_are_any():
    f = fake_flight(phase="takeoff")
    f.error_now_m = f.error_worst_m = None
    f.latencies_ms, f.arrivals = [], []
    f.tel.main_mode = None
    line = StatusDisplay(io.StringIO(), tty=False).plain(f)
    assert "error - (worst -)" in line and "position -," in line and "takeoff ?" in line


def test_mode_names_and_rate():
    # PX4's own codes (px4_custom_mode.h), written out on purpose: they check the table
    assert mode_name(4, 6) == "AUTO.LAND" and mode_name(3, 0) == "POSCTL" and mode_name(9, 1) == "9/1"
    assert position_rate_hz([(0.0, t) for t in range(0, 3000, 25)]) == 40.0
    assert position_rate_hz([(0.0, 0)]) is None
