"""Command-line argument types and the one-line-error parser, shared by `offboard` and
`sitl-plant`: bad input is one line on stderr naming what is wrong, and exit code 2."""
import argparse
import math
import sys

EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        # one line, not argparse's usage block
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_BAD_INPUT)


def seed(text):
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError("must be a non-negative integer")
    return value


def positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError("must be an integer >= 1")
    return value


def population(text):
    """An optimiser's candidates per iteration: AFOA and CMA-ES both need two at least."""
    value = int(text)
    if value < 2:
        raise argparse.ArgumentTypeError("must be an integer >= 2 (the optimisers compare candidates)")
    return value


def positive(text):
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError("must be a finite number > 0")
    return value


def non_negative(text):
    value = float(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError("must be a finite number >= 0")
    return value


def percent(text):
    value = float(text)
    if not 0.0 <= value <= 100.0:  # NaN fails this too
        raise argparse.ArgumentTypeError("must be within 0-100")
    return value


def signing_key(text):
    """A MAVLink 2 signing key: 64 hex digits (32 bytes)."""
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise argparse.ArgumentTypeError("must be 64 hex digits") from None
    if len(key) != 32:
        raise argparse.ArgumentTypeError(f"must be 64 hex digits (32 bytes), got {len(key)} bytes")
    return key
