"""Start `sitl-plant` as a child process on a UDP port of its own choosing, and learn the port.

`sitl-plant --mavlink udpin:127.0.0.1:0` binds a port that the kernel picks and nobody else
holds, and says so on its stdout before anything else: `sitl-plant: listening on udp
127.0.0.1:PORT`. Its clients connect to it (pymavlink `udpout:127.0.0.1:PORT`, MAVSDK
`udpout://127.0.0.1:PORT`, `offboard fly --connect udpout:127.0.0.1:PORT`) and it answers
each of them. There is no window between choosing the port and binding it, as there is when
a free port is looked up, closed and handed on. Used by the tests and the tools.
"""
import os
import selectors
import subprocess
import sys
import time

LISTENING = "sitl-plant: listening on udp "
START_TIMEOUT_S = 30.0


def listening_line(host, port):
    """What sitl-plant prints once its UDP server is bound."""
    return f"{LISTENING}{host}:{port}"


def start(args=(), host="127.0.0.1", timeout_s=START_TIMEOUT_S, command=None, **popen):
    """(process, port): sitl-plant listening on HOST and a port of its own, with ARGS.

    command: how to run it (default: this interpreter's `-m sitl_plant.cli`); popen: more
    subprocess.Popen arguments (cwd, env, stderr; stdout is a pipe, its first line read here,
    the rest left for the caller). The process is killed if it does not listen in time."""
    cmd = list(command or [sys.executable, "-m", "sitl_plant.cli"])
    popen.setdefault("stderr", subprocess.PIPE)
    popen.setdefault("text", True)
    proc = subprocess.Popen(cmd + ["--mavlink", f"udpin:{host}:0", *map(str, args)], stdout=subprocess.PIPE,
                            **popen)
    try:
        return proc, read_port(proc, timeout_s)
    except BaseException:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        raise


def read_port(proc, timeout_s=START_TIMEOUT_S):
    """The port from the child's `listening on udp` line. Its stdout is read byte by byte
    from the file descriptor, so nothing after that line is taken from a later communicate()."""
    fd = proc.stdout.fileno()
    line, seen = bytearray(), []
    deadline = time.monotonic() + timeout_s
    with selectors.DefaultSelector() as sel:
        sel.register(fd, selectors.EVENT_READ)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise RuntimeError(f"sitl-plant did not say where it listens within {timeout_s:g} s "
                                   f"(stdout so far: {seen})")
            if not sel.select(min(remaining, 0.5)):
                continue
            byte = os.read(fd, 1)
            if not byte:  # it exited
                err = proc.stderr.read() if proc.stderr is not None and proc.poll() is not None else ""
                raise RuntimeError(f"sitl-plant exited ({proc.wait(timeout=10)}) before it listened: "
                                   f"{''.join(seen)}{err}".strip())
            if byte != b"\n":
                line += byte
                continue
            text = line.decode(errors="replace")
            line.clear()
            if text.startswith(LISTENING):
                return int(text.rsplit(":", 1)[1])
            seen.append(text)
