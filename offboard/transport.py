"""The MAVLink transport, shared by the companion's link and the emulator's endpoint: a
connection string opened as a pymavlink connection (UDP, TCP, serial), and what has arrived
read without blocking. Nothing here knows who is at either end.

Connection strings are pymavlink's (udpin:HOST:PORT, udpout:HOST:PORT, tcp:, tcpin:) and
serial as DEVICE or DEVICE,BAUD (MAVProxy's form, e.g. /dev/ttyAMA0,921600).
`udpin:HOST:0` listens on a port of the kernel's choice that no other socket holds; the
port is `local_port(conn)`.
"""
import os
import socket

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink is imported: MAVLink 2 throughout
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402

SERIAL_DEFAULT_BAUD = 921600
NETWORK_SCHEMES = ("udp", "udpin", "udpout", "udpbcast", "tcp", "tcpin")


def serial_baud(url, default=SERIAL_DEFAULT_BAUD):
    """The baud rate of a serial connection string (DEVICE or DEVICE,BAUD), None for a network one."""
    if url.split(":", 1)[0] in NETWORK_SCHEMES:
        return None
    if "," in url:
        try:
            return int(url.rsplit(",", 1)[1])
        except ValueError:
            return None
    return default


def open_connection(url, source_system, source_component, baud=SERIAL_DEFAULT_BAUD):
    """A pymavlink connection for a connection string (see the module's docstring)."""
    if "," in url and url.split(":", 1)[0] not in NETWORK_SCHEMES:
        url, baud_text = url.rsplit(",", 1)
        try:
            baud = int(baud_text)
        except ValueError:
            raise ValueError(f"bad baud rate '{baud_text}' in the serial connection string") from None
    conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                      baud=baud, dialect="common", autoreconnect=True)
    if isinstance(conn, mavutil.mavudp) and conn.udp_server and url.rsplit(":", 1)[-1] == "0":
        _rebind_exclusive(conn)
    return conn


def _rebind_exclusive(conn):
    """pymavlink binds a UDP server with SO_REUSEADDR, and with it Linux may give port 0 a
    port that another SO_REUSEADDR socket already holds (two emulators, one port). A socket
    bound without it gets a port nobody holds; it replaces pymavlink's."""
    host = conn.port.getsockname()[0]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, 0))
        sock.setblocking(False)
        mavutil.set_close_on_exec(sock.fileno())
    except OSError:
        sock.close()
        raise
    conn.port.close()
    conn.port = sock
    conn.fd = sock.fileno()


def local_port(conn):
    """The local port of a network connection (None for serial, or an unbound UDP client)."""
    sock = getattr(conn, "port", None)
    if not isinstance(sock, socket.socket):
        return None
    try:
        return sock.getsockname()[1] or None
    except OSError:
        return None


def read_available(conn, limit=200):
    """The messages that have arrived, without blocking; malformed input is dropped.

    On UDP each datagram is parsed on its own and the parser reset after it, so that a
    malformed datagram cannot swallow the valid ones after it (pymavlink's recv_msg treats
    UDP as one byte stream); serial and TCP are byte streams and are read as such."""
    out = []
    if isinstance(conn, mavutil.mavudp):
        mav_obj = conn.mav
        for _ in range(limit):
            try:
                data = conn.recv()
            except OSError:
                break
            if not data:
                break
            try:
                msgs = mav_obj.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - whatever the bytes, the link goes on
                msgs = []
            mav_obj.buf = bytearray()
            mav_obj.buf_index = 0
            mav_obj.expected_length = mav.HEADER_LEN_V1 + 2
            out.extend(m for m in msgs if m.get_type() != "BAD_DATA")
        return out
    if isinstance(conn, mavutil.mavserial):
        # a byte stream: what has arrived in one read, parsed in one go (message by message,
        # pymavlink's recv_msg reads a few bytes at a time and falls behind 250 Hz telemetry)
        try:
            data = conn.port.read(max(conn.port.in_waiting, 0))
        except (OSError, ValueError):  # the device gone: silence, which the flight notices in 0.5 s
            return out
        if not data:
            return out
        try:
            msgs = conn.mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - whatever the bytes, the link goes on
            msgs = []
        return [m for m in msgs if m.get_type() != "BAD_DATA"]
    for _ in range(limit):
        try:
            msg = conn.recv_msg()
        except Exception:  # noqa: BLE001
            continue
        if msg is None:
            break
        if msg.get_type() != "BAD_DATA":
            out.append(msg)
    return out
