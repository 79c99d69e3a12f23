"""The emulator's transport: its MAVLink connection (UDP or serial), the serial line's
pacing (the UART), and the faults it injects (loss and latency each way).

Nothing here knows the protocol: bytes go out through FaultyLink.write (the connection's
MAVLink object writes there, so every message, from any encoder, meets the same faults),
and parsed messages come back from FaultyLink.receive. The fault model (`Faults`) runs on a
clock it is given: the wall clock for the socket, the emulator's own for a link in memory.
"""
import functools
import os
import random
import select
import time
from collections import deque

from offboard.transport import mavutil, open_connection, read_available

SYSTEM_ID, COMPONENT_ID = 1, 1   # the autopilot's MAVLink identity
DEFAULT_URL = "udpout:127.0.0.1:14540"
DEFAULT_SOURCE_PORT = 14580
UART_TX_BUFFER_S = 0.25   # the serial transmitter's buffer, in seconds of the line
UART_BURST_S = 0.01       # credit the paced writer may bank between two drains [wall s]
MAX_DATAGRAM_B = 1400     # frames sent together stay within one Ethernet frame (1472 B of UDP payload)


class Uart:
    """The Pixhawk's TELEM2 transmitter on a serial line: bytes leave at baud/10 per second of
    emulator time (8N1: ten bits a byte), so at --speed K at K x baud/10 per second of wall
    time. A pseudo-terminal has no baud rate of its own; this pacing makes the line's limit
    real. A packet that does not fit in the transmit buffer (UART_TX_BUFFER_S of the line) is
    dropped whole, and bytes that the other end does not take are lost, as on a wire: the
    writer never blocks the emulator. Only this direction is paced (it carries the streams);
    what the companion sends is counted by `offboard check` against the same capacity."""

    def __init__(self, fd, baud, speed):
        self.fd = fd
        os.set_blocking(fd, False)
        self.rate_b_s = baud / 10.0 * speed          # wall bytes per second
        self.buffer_max = int(baud / 10.0 * UART_TX_BUFFER_S)
        self.burst = max(self.rate_b_s * UART_BURST_S, 300.0)
        self.buf = bytearray()
        self.credit = 0.0
        self.last = time.monotonic()
        self.dropped_packets = self.lost_bytes = 0

    def write(self, data):
        if len(self.buf) + len(data) > self.buffer_max:
            self.dropped_packets += 1
            return
        self.buf += data
        self.drain()

    def drain(self):
        now = time.monotonic()
        self.credit = min(self.credit + (now - self.last) * self.rate_b_s, self.burst)
        self.last = now
        n = min(len(self.buf), int(self.credit))
        if n <= 0:
            return
        try:
            written = os.write(self.fd, self.buf[:n])
        except BlockingIOError:
            written = 0
        except OSError:
            written = 0
        self.lost_bytes += n - written  # on the wire, but nobody took them
        del self.buf[:n]
        self.credit -= n


class Faults:
    """Loss and latency each way on `clock` [s]: each packet out and each message in is
    dropped with probability loss (one seeded random stream for both ways, drawn in the
    order they pass) or else held latency_s before it goes on."""

    def __init__(self, loss_pct=0.0, latency_s=0.0, seed=0, clock=time.monotonic):
        self.loss = loss_pct / 100.0
        self.latency_s = latency_s
        self.rng = random.Random(seed)
        self.clock = clock
        self.out_queue = deque()
        self.in_queue = deque()
        self.dropped_out = self.dropped_in = 0

    def send(self, buf, write):
        """A packet out: dropped, held, or written now with write(buf)."""
        if self.loss and self.rng.random() < self.loss:
            self.dropped_out += 1
            return
        if self.latency_s:
            self.out_queue.append((self.clock() + self.latency_s, bytes(buf)))
        else:
            write(buf)

    def due_out(self):
        """The held packets whose latency has passed, in order."""
        if not self.out_queue:
            return ()
        now = self.clock()
        out = []
        while self.out_queue and self.out_queue[0][0] <= now:
            out.append(self.out_queue.popleft()[1])
        return out

    def arrive(self, items):
        """Messages in (anything): each dropped or held; returns those whose latency has passed."""
        if not items and not self.in_queue:
            return ()  # the common case, at every read of the link
        now = self.clock()
        for item in items:
            if self.loss and self.rng.random() < self.loss:
                self.dropped_in += 1
                continue
            self.in_queue.append((now + self.latency_s, item))
        out = []
        while self.in_queue and self.in_queue[0][0] <= now:
            out.append(self.in_queue.popleft()[1])
        return out

    def next_due(self):
        """When the next held packet or message is due (clock time), or None."""
        times = [q[0][0] for q in (self.out_queue, self.in_queue) if q]
        return min(times) if times else None


class FaultyLink:
    """A pymavlink connection with the emulator's fault injection: loss and latency each way
    (added latency is emulator time: at --speed K it is 1/K of it in wall time).

    Writes go through here (set as the MAVLink object's file), so that every message, from
    any encoder, is subject to the same loss and delay. On a network the frames that pass
    leave together at the next flush (the emulator's clock loop flushes at the end of each
    pass: at --speed 1 after each plant step, faster after the few steps that a pass catches
    up), in as few datagrams as fit MAX_DATAGRAM_B. Loss and latency still act on each frame;
    the system calls are far fewer (a loopback sendto costs about 7 us here, more than any
    other part of a plant step at --speed 50)."""

    def __init__(self, url, loss_pct=0.0, latency_ms=0.0, seed=0, speed=1.0):
        default = url is None
        self.conn = open_connection(url or DEFAULT_URL, SYSTEM_ID, COMPONENT_ID)
        if default:  # like PX4 SITL: from 14580 to 14540, so MAVSDK's udpin://:14540 answers here
            self.conn.port.bind(("127.0.0.1", DEFAULT_SOURCE_PORT))
        self.conn.mav.file = self
        self.conn.mav.robust_parsing = True
        self.mav = self.conn.mav
        self.speed = speed
        self.faults = Faults(loss_pct, latency_ms / 1000.0 / speed, seed)
        self.sent = self.errors = 0
        self.bytes_out = 0  # every byte the emulator encoded, before loss
        self.outgoing = []  # frames for the next flush (network links)
        serial = isinstance(self.conn, mavutil.mavserial)
        self.baud = int(self.conn.baud) if serial else None
        self.uart = Uart(self.conn.port.fileno(), self.baud, speed) if serial else None
        # a UDP socket is asked whether anything came before it is read: far cheaper when
        # nothing did, as at most of the emulator's reads (once per IMU step)
        self.readable = None
        if isinstance(self.conn, mavutil.mavudp):
            poll = select.poll()
            poll.register(self.conn.port.fileno(), select.POLLIN)
            self.readable = functools.partial(poll.poll, 0)

    # the faults, as SIM_LOSS_PCT and SIM_LATENCY_MS set them
    @property
    def loss(self):
        return self.faults.loss

    @loss.setter
    def loss(self, fraction):
        self.faults.loss = fraction

    @property
    def latency_s(self):
        return self.faults.latency_s

    @latency_s.setter
    def latency_s(self, wall_s):
        self.faults.latency_s = wall_s

    def set_latency_ms(self, latency_ms):
        """Added latency [ms of emulator time]."""
        self.latency_s = latency_ms / 1000.0 / self.speed

    @property
    def dropped_out(self):
        return self.faults.dropped_out

    @property
    def dropped_in(self):
        return self.faults.dropped_in

    @property
    def listening_address(self):
        """(host, port) where a UDP server link (udpin:HOST:PORT, PORT 0: the kernel's choice)
        is bound, for clients to connect to; None for a link that sends first or is serial."""
        if isinstance(self.conn, mavutil.mavudp) and self.conn.udp_server:
            return self.conn.port.getsockname()[:2]
        return None

    def write(self, buf):
        self.bytes_out += len(buf)
        self.faults.send(buf, self._write)

    def _write(self, buf):
        if self.uart is not None:
            self.uart.write(bytes(buf))
            self.sent += 1
        else:
            self.outgoing.append(bytes(buf))

    def flush(self):
        """Out with what is due: the held frames whose latency has passed, then every frame
        waiting, in order; the serial line drained at its pace."""
        for buf in self.faults.due_out():
            self._write(buf)
        if self.uart is not None:
            self.uart.drain()
        elif self.outgoing:
            frames, self.outgoing = self.outgoing, []
            start, size = 0, 0
            for i, frame in enumerate(frames):
                if size + len(frame) > MAX_DATAGRAM_B and i > start:
                    self._send(frames, start, i)
                    start, size = i, 0
                size += len(frame)
            self._send(frames, start, len(frames))

    def _send(self, frames, start, end):
        try:
            self.conn.write(b"".join(frames[start:end]))
            self.sent += end - start
        except OSError:
            self.errors += end - start

    def receive(self):
        """Messages that arrived (and whose added latency has passed); never raises."""
        arrived = () if self.readable is not None and not self.readable() else read_available(self.conn)
        return self.faults.arrive(arrived)

    def close(self):
        self.flush()
        try:
            self.conn.close()
        except OSError:
            pass
