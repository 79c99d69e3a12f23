"""The live status of `offboard fly`: one block redrawn in place when stdout is a terminal
(ANSI cursor-up and clear-line, about 3 times a second of wall time), else plain lines: one
at each phase change and about one a second, for logs and pipes.

It draws only on its wall-clock period or a phase change, so that the control loop pays a
comparison per message and nothing more; the figures are read off the Flight when drawing.
"""
import math
import sys

from offboard import px4

TTY_PERIOD_S = 0.3
PLAIN_PERIOD_S = 1.0
RECENT = 50  # latency figures over the last RECENT setpoints

def mode_name(main, sub):
    return "?" if main is None else px4.mode_name(main, sub)


def position_rate_hz(arrivals):
    """Position samples per second over the last second of the autopilot's clock."""
    if len(arrivals) < 2:
        return None
    last_ms = arrivals[-1][1]
    n = 0
    for _, t_ms in reversed(arrivals[-200:]):
        if last_ms - t_ms >= 1000.0:
            break
        n += 1
    span_ms = last_ms - arrivals[-n][1] if n > 1 else 0.0
    return (n - 1) * 1000.0 / span_ms if span_ms > 0 else None


def say(text, stream=None):
    """Print a line of the flight's own (stdout by default), never raising: a closed pipe or
    terminal must not stop the code that lands the vehicle. Where stdout is gone the line
    goes to stderr, and where that is gone too, nowhere."""
    for out in (stream or sys.stdout, sys.stderr):
        try:
            print(text, file=out, flush=True)
            return
        except (OSError, ValueError):  # ValueError: a closed file
            continue


class StatusDisplay:
    def __init__(self, stream=None, tty=None):
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.period_s = TTY_PERIOD_S if self.tty else PLAIN_PERIOD_S
        self.next_draw = -math.inf
        self.last_phase = None
        self.block_lines = 0  # lines of the block on screen (TTY), 0: start a new block

    def update(self, flight, now):
        """Draw if the period has passed or the phase changed; `now` is wall time [s]."""
        if now < self.next_draw and flight.phase == self.last_phase:
            return
        self.next_draw = now + self.period_s
        self.last_phase = flight.phase
        if self.stream is None:
            return
        try:
            if self.tty:
                self._redraw(self.lines(flight))
            else:
                self.stream.write(self.plain(flight) + "\n")
                self.stream.flush()
        except (OSError, ValueError) as exc:  # a closed pipe, terminal or file: the flight goes on without it
            self.stream = None
            say(f"offboard fly: the status display is off ({type(exc).__name__}: {exc}); the flight goes on",
                sys.stderr)

    def detach(self):
        """Something else was printed: the next block starts below it."""
        self.block_lines = 0

    # ------------------------------------------------------------------ text

    @staticmethod
    def _figures(flight):
        tel = flight.tel
        lat = sorted(flight.latencies_ms[-RECENT:])
        p50 = lat[len(lat) // 2] if lat else None
        p_max = lat[-1] if lat else None
        rate = position_rate_hz(flight.arrivals)
        return tel, p50, p_max, rate

    @staticmethod
    def _left(flight):
        if flight.phase == "track" and flight.track_start_ms is not None and flight.tel.pos_time_ms is not None:
            left = flight.scenario.duration_s - (flight.tel.pos_time_ms - flight.track_start_ms) / 1000.0
            return f"track {max(left, 0.0):.1f} s left of {flight.scenario.duration_s:g} s"
        if flight.phase in ("takeoff", "settle"):
            return f"track ({flight.scenario.duration_s:g} s) after {flight.phase}"
        return "track done"

    @staticmethod
    def _num(v, fmt, unit):
        return "-" if v is None or not math.isfinite(v) else f"{v:{fmt}}{unit}"

    def lines(self, flight):
        tel, p50, p_max, rate = self._figures(flight)
        n = self._num
        return [
            f"offboard fly  phase {flight.phase:<8} mode {mode_name(tel.main_mode, tel.sub_mode):<12} "
            f"armed {'yes' if tel.armed else 'no'}",
            f"  error  now {n(flight.error_now_m, '.3f', ' m')}   worst {n(flight.error_worst_m, '.3f', ' m')} (track)",
            f"  link   position {n(rate, '.1f', ' Hz')}   telemetry-to-setpoint {n(p50, '.2f', ' ms')} median, "
            f"{n(p_max, '.2f', ' ms')} max of the last {RECENT}",
            f"  time   {self._left(flight)}",
        ]

    def plain(self, flight):
        tel, p50, p_max, rate = self._figures(flight)
        n = self._num
        t = n(tel.pos_time_ms / 1000.0 if tel.pos_time_ms is not None else None, ".1f", " s")
        return (f"fly: t {t} {flight.phase} {mode_name(tel.main_mode, tel.sub_mode)} "
                f"{'armed' if tel.armed else 'disarmed'}, error {n(flight.error_now_m, '.3f', ' m')} "
                f"(worst {n(flight.error_worst_m, '.3f', ' m')}), position {n(rate, '.1f', ' Hz')}, "
                f"latency {n(p50, '.2f', ' ms')} ({n(p_max, '.2f', ' ms')} max), {self._left(flight)}")

    def _redraw(self, lines):
        out = []
        if self.block_lines:
            out.append(f"\x1b[{self.block_lines}F")  # to the start of the block
        for line in lines:
            out.append("\x1b[2K" + line + "\n")
        self.stream.write("".join(out))
        self.stream.flush()
        self.block_lines = len(lines)
