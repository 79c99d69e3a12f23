"""Command-line argument types and the one-line-error parser, shared by `offboard` and
`sitl-plant`: bad input is one line on stderr naming what is wrong, and exit code 2."""
import argparse
import math
import sys

EXIT_BAD_INPUT = 2

# A batch of vehicles is flown as one: 1000 fly a 20 s sweep cell in 7 s and 0.7 GB, a tuning
# iteration in 0.4 GB (sweep --seeds 100000000 took 18 GB; tune --population 10000000 ran out)
SEEDS_MAX = 1000       # sweep's seeds per cell: the mean of 1000 flights is read to 3% of their spread
POPULATION_MAX = 1000  # tune's candidates per iteration (the default flies 30)
# fly's take-off and return ramps peak at 1.5 x this (offboard.mission.RAMP_TIME_FACTOR): 4.5 m/s,
# within the shipped controllers' limits.speed_max_m_s (5 m/s): a climb to 9.5 m at 3 m/s flies
# at 0.57 normalized thrust and 0.03 rad of tilt; 1e6 made the ramp 0.1 s, full thrust and 0.57
# rad of pitch on the ground
TRANSIT_SPEED_MAX_M_S = 3.0
# local processes for tune and sweep: each spawned one costs ~0.8 s of CPU and a Python's
# memory, and more than the cores gain nothing; a bigger pool is a Dask cluster (--scheduler)
LOCAL_WORKERS_MAX = 256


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


def _integer_within(name, lo, hi, why):
    """An argparse type: an integer from lo to hi, `why` said when it is not (name: what
    argparse calls the type in its own message, for text that is no integer)."""
    def parse(text):
        value = int(text)
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be an integer within {lo}-{hi} ({why})")
        return value
    parse.__name__ = name
    return parse


local_workers = _integer_within("local_workers", 1, LOCAL_WORKERS_MAX,
                                "local processes; more: a Dask cluster, --scheduler")
seeds_per_cell = _integer_within("seeds_per_cell", 1, SEEDS_MAX, "a cell's flights fly as one batch")
# AFOA and CMA-ES both need two candidates at least
population = _integer_within("population", 2, POPULATION_MAX,
                             "the optimisers compare candidates; an iteration flies them as one batch")


def positive(text):
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError("must be a finite number > 0")
    return value


def transit_speed(text):
    """fly's climb and return speed [m/s]: > 0, at most TRANSIT_SPEED_MAX_M_S."""
    value = float(text)
    if not 0.0 < value <= TRANSIT_SPEED_MAX_M_S:  # NaN fails this too
        raise argparse.ArgumentTypeError(f"must be a number > 0 and <= {TRANSIT_SPEED_MAX_M_S:g} [m/s] (the ramps "
                                         "peak at 1.5 x it; the controllers' speed limit is 5 m/s)")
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


def log_path(text):
    """A log's path: not empty (--log '' had meant no log, silently)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a path (leave --log out for no log)")
    return text


def signing_key(text):
    """A MAVLink 2 signing key: 64 hex digits (32 bytes)."""
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise argparse.ArgumentTypeError("must be 64 hex digits") from None
    if len(key) != 32:
        raise argparse.ArgumentTypeError(f"must be 64 hex digits (32 bytes), got {len(key)} bytes")
    return key
