"""`sitl-plant`: the X450 and its PX4 autopilot, emulated behind a MAVLink 2 link.

Bad input gets one line naming what is wrong and exit code 2; SIGINT or SIGTERM end it
cleanly (exit 0).
"""
import signal
import sys

from offboard.arguments import EXIT_BAD_INPUT, OneLineParser, non_negative, percent, positive, seed, signing_key
from offboard.config import ConfigError, load_scenario
from sitl_plant.launch import listening_line

def build_parser():
    p = OneLineParser(prog="sitl-plant", description="MAVLink PX4 stand-in: X450 physics, wind, GPS at 50 Hz")
    p.add_argument("--scenario", default="paper-lissajous", help="wind, GPS and plant settings (name or YAML path)")
    p.add_argument("--mavlink", metavar="URL",
                   help="pymavlink connection string (default: udp from 127.0.0.1:14580 to 127.0.0.1:14540, as PX4 SITL); "
                        "udpin:HOST:PORT listens there for clients (PORT 0: a free port, printed on stdout)")
    p.add_argument("--speed", type=positive, default=1.0, help="run K times faster than real time")
    p.add_argument("--signing-key", type=signing_key, metavar="HEX", help="MAVLink 2 signing: refuse unsigned commands and setpoints")
    p.add_argument("--loss", type=percent, default=0.0, metavar="PCT", help="drop this percentage of packets each way")
    p.add_argument("--latency-ms", type=non_negative, default=0.0, metavar="MS", help="add this one-way latency (emulator time: at --speed K it is MS/K of wall time)")
    p.add_argument("--seed", type=seed, help="reseed the scenario's random processes")
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ConfigError as exc:
        print(f"sitl-plant: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.seed is not None:
        scenario = scenario.with_seed(args.seed)
    from sitl_plant.server import DEFAULT_URL, Emulator
    try:
        emu = Emulator(scenario, url=args.mavlink, speed=args.speed, signing_key=args.signing_key,
                       loss_pct=args.loss, latency_ms=args.latency_ms)
    except (OSError, ValueError, OverflowError) as exc:  # OverflowError: a port past 65535
        print(f"sitl-plant: cannot open the link {args.mavlink or DEFAULT_URL}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    address = emu.link.listening_address
    if address is not None:  # first on stdout: a client (or sitl_plant.launch) learns the port here
        print(listening_line(*address), flush=True)

    def stop(signum, frame):
        emu.stop = True
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    print(f"sitl-plant: {scenario.vehicle.name} ({scenario.name}) on {args.mavlink or DEFAULT_URL + ' from :14580'}, "
          f"speed x{args.speed:g}{', signing on' if args.signing_key else ''}", flush=True)
    emu.run()
    uart = emu.link.uart
    line = f", serial: {uart.dropped_packets} packets dropped (transmit buffer full), {uart.lost_bytes} bytes " \
        "not taken by the other end" if uart is not None else ""
    print(f"sitl-plant: stopped at t = {emu.t_s:.1f} s (emulator time), {emu.slip_s:.2f} s slipped{line}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
