"""The MAVLink link: transport, codec, identity, heartbeat, signing and the .tlog.

This is the only module of the companion that touches pymavlink. It uses the generated
MAVLink 2 codec (``pymavlink.dialects.v20.ardupilotmega``, a superset of common.xml that
also knows ArduPilot's EKF_STATUS_REPORT) purely as a codec — ``parse_buffer`` in,
``pack`` out — over asyncio transports, so nothing blocks the event loop and no
environment variable (``MAVLINK20``) is needed: every frame sent is MAVLink 2.

Messages cross this edge as the typed dataclasses of :mod:`companion.messages`; a received
message is delivered as a :class:`~companion.messages.Packet` to every matching
:class:`Subscription` (an async iterator with its own bounded queue).

URLs follow pymavlink's ``mavlink_connection`` forms:

- ``udpin:HOST:PORT`` (default ``udpin:0.0.0.0:14540``) binds and answers the address of
  the last packet received (PX4 SITL's offboard link sends to 14540);
- ``udpout:HOST:PORT`` sends first (the autopilot learns our address from our heartbeat);
- ``tcp:HOST:PORT`` connects (ArduPilot SITL: ``tcp:127.0.0.1:5762``); ``tcpin:HOST:PORT``
  listens for one client.

Identity (INTEROP §3.7): HEARTBEAT at 1 Hz with type MAV_TYPE_ONBOARD_CONTROLLER (18),
autopilot MAV_AUTOPILOT_INVALID (8), the vehicle's system id and component 191. System id
255 is refused because ArduPilot takes it for the ground station.

Signing (INTEROP §3.6): with a 32-byte key every outgoing frame is signed (link id
``signing_link_id``, timestamp = 10 µs units since 2015-01-01 from the wall clock, so it
only grows while the clock does) and inbound frames without a valid signature are
rejected and counted in :attr:`Link.stats`, unless ``accept_unsigned`` is set;
RADIO_STATUS (from SiK radios) is always let through.

Every frame sent or received (valid ones) is appended to the .tlog: an 8-byte big-endian
µs Unix timestamp followed by the raw packet — what QGroundControl, MAVProxy, MAVExplorer
and ``pymavlink.mavutil.mavlink_connection(path)`` read.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import struct
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, fields
from enum import Enum
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self

from pymavlink.dialects.v20 import ardupilotmega as _wire

from companion import messages as m
from companion.errors import ConfigError, LinkError, LinkTimeoutError, OutputError
from companion.vehicle_clock import VehicleClock

__all__ = [
    "COMPANION_COMPONENT_ID",
    "DEFAULT_URL",
    "UDP_RECEIVE_BUFFER_BYTES",
    "Endpoint",
    "Link",
    "LinkConfig",
    "LinkStats",
    "Scheme",
    "Subscription",
    "VehicleInfo",
    "parse_signing_key",
]

log = logging.getLogger(__name__)

DEFAULT_URL = "udpin:0.0.0.0:14540"
#: MAV_COMP_ID_ONBOARD_COMPUTER.
COMPANION_COMPONENT_ID = 191
#: A vehicle HEARTBEAT older than this (1 Hz heartbeats, one missed) is worth mentioning.
_SILENCE_NOTE_S = 1.2
_MSG_ID_RADIO_STATUS = 109
#: Seconds from the Unix epoch to the MAVLink signing epoch (2015-01-01 UTC).
_SIGNING_EPOCH_S = 1_420_070_400
#: SO_RCVBUF asked for on UDP links (see :meth:`Link._grow_receive_buffer`).
UDP_RECEIVE_BUFFER_BYTES = 4 << 20
#: HEARTBEAT types that are never a vehicle (GCS, onboard controller, gimbal, ADSB, ...).
_NOT_VEHICLE_TYPES = frozenset({6, 18, 26, 27, 30, 31, 32, 33, 34, 35, 36})


class Scheme(Enum):
    """The transport a URL names."""

    UDPIN = "udpin"
    UDPOUT = "udpout"
    TCP = "tcp"
    TCPIN = "tcpin"
    SERIAL = "serial"


#: The baud rate of a serial link when neither the URL nor ``--baud`` gives one (SiK
#: telemetry radios and most flight-controller TELEM ports).
DEFAULT_BAUD = 57600
_SERIAL_PREFIXES = ("/dev/", "serial:")


@dataclass(frozen=True, slots=True)
class Endpoint:
    """A parsed connection URL.

    >>> Endpoint.parse("udpin:0.0.0.0:14540")
    Endpoint(scheme=<Scheme.UDPIN: 'udpin'>, host='0.0.0.0', port=14540)
    >>> Endpoint.parse("udp:127.0.0.1:14550").scheme
    <Scheme.UDPIN: 'udpin'>
    """

    scheme: Scheme
    host: str
    port: int

    @property
    def baud(self) -> int:
        """A serial link's baud rate (its ``port`` field)."""
        return self.port

    @classmethod
    def parse(cls, url: str, *, baud: int | None = None) -> Endpoint:
        """Parse ``SCHEME:HOST:PORT`` (``udp:`` is pymavlink's legacy name for ``udpin:``)
        or a serial device: ``/dev/ttyUSB0``, ``/dev/ttyUSB0,921600`` (MAVProxy),
        ``serial:/dev/ttyUSB0:921600`` or MAVSDK's ``serial:///dev/ttyUSB0:921600``.

        ``baud`` (``--baud``) applies when the URL names none; a URL's own rate must agree.

        >>> Endpoint.parse("/dev/ttyUSB0", baud=921600)
        Endpoint(scheme=<Scheme.SERIAL: 'serial'>, host='/dev/ttyUSB0', port=921600)
        >>> str(Endpoint.parse("serial:///dev/serial0:57600"))
        'serial:/dev/serial0:57600'
        """
        if url.startswith(_SERIAL_PREFIXES):
            return cls._parse_serial(url, baud)
        parts = url.split(":")
        expected = "expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or tcpin:HOST:PORT"
        if "://" in url:
            raise ConfigError(f"connection URL {url!r}: {expected} (pymavlink form; MAVSDK's "
                              f"udpin://HOST:PORT is written udpin:HOST:PORT here)")
        if len(parts) != 3:
            raise ConfigError(f"connection URL {url!r}: {expected}")
        name, host, port_text = parts
        name = "udpin" if name == "udp" else name
        try:
            scheme = Scheme(name)
        except ValueError:
            raise ConfigError(f"connection URL {url!r}: unknown scheme {name!r}; {expected}") \
                from None
        try:
            port = int(port_text)
        except ValueError:
            raise ConfigError(f"connection URL {url!r}: port {port_text!r} is not a number") \
                from None
        if not 0 <= port <= 65535 or not host:
            raise ConfigError(f"connection URL {url!r}: {expected}")
        return cls(scheme, host, port)

    @classmethod
    def _parse_serial(cls, url: str, baud: int | None) -> Endpoint:
        rest = url
        for prefix in ("serial://", "serial:"):
            if rest.startswith(prefix):
                rest = rest[len(prefix):]
                break
        device, rate_text = rest, ""
        for sep in (",", ":"):
            if sep in rest:
                device, rate_text = rest.rsplit(sep, 1)
                break
        expected = ("expected a serial device such as /dev/ttyUSB0, /dev/ttyUSB0,57600 or "
                    "serial:/dev/ttyUSB0:921600")
        if not device or device.endswith("/"):
            raise ConfigError(f"connection URL {url!r}: {expected}")
        rate = baud
        if rate_text:
            try:
                rate = int(rate_text)
            except ValueError:
                raise ConfigError(f"connection URL {url!r}: baud rate {rate_text!r} is not a "
                                  f"number; {expected}") from None
            if baud is not None and baud != rate:
                raise ConfigError(f"connection URL {url!r} says {rate} baud but --baud says "
                                  f"{baud}: give one")
        rate = DEFAULT_BAUD if rate is None else rate
        if not 50 <= rate <= 12_000_000:
            raise ConfigError(f"connection URL {url!r}: baud rate {rate} out of range "
                              f"(50..12000000; usual: 57600, 115200, 921600)")
        return cls(Scheme.SERIAL, device, rate)

    def __str__(self) -> str:
        return f"{self.scheme.value}:{self.host}:{self.port}"


@dataclass(frozen=True, slots=True)
class LinkConfig:
    """How to open a :class:`Link`.

    ``system_id`` and ``component_id`` are ours; ``target_system`` is the vehicle's (None:
    the same as ours — a companion shares its vehicle's system id); ``baud`` is a serial
    link's rate when the URL gives none; ``signing_key`` is 32 bytes or None;
    ``tlog_path`` None writes no log.
    """

    url: str = DEFAULT_URL
    system_id: int = 1
    component_id: int = COMPANION_COMPONENT_ID
    target_system: int | None = None
    baud: int | None = None
    heartbeat_period_s: float = 1.0
    signing_key: bytes | None = None
    signing_link_id: int = 0
    accept_unsigned: bool = False
    tlog_path: Path | None = None
    queue_size: int = 512

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 254:
            raise ConfigError(
                f"system id must be in 1..254 (255 is the ground station's), got {self.system_id}"
            )
        if self.target_system is not None and not 1 <= self.target_system <= 255:
            raise ConfigError(f"target system id must be in 1..255, got {self.target_system}")
        if not 1 <= self.component_id <= 255:
            raise ConfigError(f"component id must be in 1..255, got {self.component_id}")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ConfigError(
                f"signing key must be 32 bytes, got {len(self.signing_key)}"
            )
        if not 0 <= self.signing_link_id <= 255:
            raise ConfigError(f"signing link id must be in 0..255, got {self.signing_link_id}")


@dataclass(frozen=True, slots=True)
class VehicleInfo:
    """The autopilot this link talks to, from its HEARTBEAT."""

    system_id: int
    component_id: int
    autopilot: int
    mav_type: int

    @property
    def flavour(self) -> m.Flavour:
        """ArduPilot, PX4 or generic conventions."""
        return m.Flavour.from_autopilot(self.autopilot)


@dataclass(slots=True)
class LinkStats:
    """Counters of one link (mutable, owned by the link; read :meth:`Link.stats`)."""

    packets_received: int = 0
    packets_sent: int = 0
    bytes_received: int = 0
    bytes_sent: int = 0
    bad_frames: int = 0
    unsigned_rejected: int = 0
    bad_signatures: int = 0
    unknown_messages: int = 0
    queue_overflows: int = 0
    send_without_peer: int = 0
    transport_errors: int = 0

    def copy(self) -> LinkStats:
        """A snapshot."""
        return LinkStats(*(getattr(self, f.name) for f in fields(self)))


def parse_signing_key(text: str) -> bytes:
    """A signing key from 64 hex digits or from a file holding 32 raw bytes or 64 hex digits.

    >>> len(parse_signing_key("00" * 32))
    32
    """
    candidate = text.strip()
    try:
        key = bytes.fromhex(candidate)
    except ValueError:
        key = b""
    if len(key) == 32:
        return key
    path = Path(text)
    if not path.is_file():
        raise ConfigError(
            f"signing key {text!r}: expected 64 hex digits (32 bytes) or a key file"
        )
    raw = path.read_bytes()
    if len(raw) == 32:
        return raw
    try:
        key = bytes.fromhex(raw.decode("ascii").strip())
    except (UnicodeDecodeError, ValueError):
        key = b""
    if len(key) != 32:
        raise ConfigError(
            f"signing key file {path}: expected 32 raw bytes or 64 hex digits, "
            f"got {len(raw)} bytes"
        )
    return key


# -- codec conversion ------------------------------------------------------------------------
_WIRE_NAME: dict[type[Any], str] = {
    m.Heartbeat: "HEARTBEAT",
    m.MissionCount: "MISSION_COUNT",
    m.MissionRequest: "MISSION_REQUEST",
    m.MissionRequestInt: "MISSION_REQUEST_INT",
    m.MissionItemInt: "MISSION_ITEM_INT",
    m.MissionAck: "MISSION_ACK",
    m.MissionRequestList: "MISSION_REQUEST_LIST",
    m.MissionSetCurrent: "MISSION_SET_CURRENT",
    m.MissionCurrent: "MISSION_CURRENT",
    m.MissionItemReached: "MISSION_ITEM_REACHED",
    m.CommandLong: "COMMAND_LONG",
    m.CommandInt: "COMMAND_INT",
    m.CommandAck: "COMMAND_ACK",
    m.GlobalPositionInt: "GLOBAL_POSITION_INT",
    m.GpsRawInt: "GPS_RAW_INT",
    m.SysStatus: "SYS_STATUS",
    m.HomePosition: "HOME_POSITION",
    m.ExtendedSysState: "EXTENDED_SYS_STATE",
    m.EkfStatusReport: "EKF_STATUS_REPORT",
    m.ObstacleDistance: "OBSTACLE_DISTANCE",
    m.AdsbVehicle: "ADSB_VEHICLE",
    m.StatusText: "STATUSTEXT",
}
_FROM_WIRE: dict[str, type[Any]] = {name: cls for cls, name in _WIRE_NAME.items()}
_WIRE_CLASS: dict[str, Any] = {
    msg_cls.msgname: msg_cls for msg_cls in _wire.mavlink_map.values()
}
#: Field names per dataclass, restricted to the fields this pymavlink's XML knows (the
#: 2.4.50 definitions predate e.g. MISSION_ACK.opaque_id; those stay at their default).
_FIELDS: dict[type[Any], tuple[str, ...]] = {
    cls: tuple(f.name for f in fields(cls) if f.name in _WIRE_CLASS[name].fieldnames)
    for cls, name in _WIRE_NAME.items()
}


def _encode(msg: m.Message) -> Any:
    cls = type(msg)
    wire_cls = _WIRE_CLASS[_WIRE_NAME[cls]]
    kwargs = {name: getattr(msg, name) for name in _FIELDS[cls]}
    if cls is m.StatusText:
        kwargs["text"] = msg.text.encode("utf-8")[:50]  # type: ignore[union-attr]
    elif cls is m.AdsbVehicle:
        kwargs["callsign"] = msg.callsign.encode("ascii", errors="replace")[:9]  # type: ignore[union-attr]
    return wire_cls(**kwargs)


def _decode(wire: Any) -> m.Message | None:
    cls = _FROM_WIRE.get(wire.get_type())
    if cls is None:
        return None
    kwargs = {name: getattr(wire, name) for name in _FIELDS[cls]}
    if cls is m.StatusText and isinstance(kwargs["text"], bytes | bytearray):
        kwargs["text"] = bytes(kwargs["text"]).decode("utf-8", errors="replace")
    if cls is m.AdsbVehicle and isinstance(kwargs["callsign"], bytes | bytearray):
        kwargs["callsign"] = bytes(kwargs["callsign"]).decode("ascii", errors="replace")
    if cls is m.ObstacleDistance:
        kwargs["distances"] = tuple(int(d) for d in kwargs["distances"])
    msg: m.Message = cls(**kwargs)
    return msg


# -- tlog ------------------------------------------------------------------------------------
class _Tlog:
    """Appends ``>Q`` µs Unix timestamp + raw frame records."""

    def __init__(self, path: Path) -> None:
        # no folder is created: the caller checked the path (companion.outputs)
        self.path = path
        try:
            self._file: IO[bytes] | None = path.open("wb")
        except OSError as exc:
            raise OutputError(f"tlog {path}: cannot write ({exc.strerror or exc})") from exc

    def write(self, frame: bytes | bytearray) -> None:
        if self._file is not None:
            self._file.write(struct.pack(">Q", int(time.time() * 1e6)))
            self._file.write(frame)

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


# -- subscriptions ---------------------------------------------------------------------------
class Subscription:
    """Packets that match a filter, in arrival order; an async iterator and a context manager.

    The queue is bounded: when it is full the oldest packet is dropped (counted in
    ``LinkStats.queue_overflows``), so a slow consumer of telemetry never stalls the link.
    :meth:`get` raises :class:`~companion.errors.LinkError` once the link is closed or lost.
    """

    def __init__(self, link: Link, types: frozenset[type[Any]] | None,
                 source: tuple[int, int | None] | None, maxsize: int) -> None:
        self._link = link
        self.types = types
        self.source = source
        self._queue: asyncio.Queue[m.Packet | None] = asyncio.Queue(maxsize)
        self._closed = False

    def matches(self, packet: m.Packet) -> bool:
        """True when the packet passes the type and source filters."""
        if self.types is not None and type(packet.message) not in self.types:
            return False
        if self.source is not None:
            sysid, compid = self.source
            if packet.src_system != sysid:
                return False
            if compid is not None and packet.src_component != compid:
                return False
        return True

    def _push(self, item: m.Packet | None) -> None:
        if self._queue.full():
            self._queue.get_nowait()
            self._link._stats.queue_overflows += 1
        self._queue.put_nowait(item)

    async def get(self, timeout_s: float | None = None) -> m.Packet:
        """The next packet; :class:`TimeoutError` after ``timeout_s`` (None waits forever)."""
        if self._closed:
            raise LinkError(f"subscription on {self._link.url} is closed")
        if timeout_s is None:
            item = await self._queue.get()
        else:
            async with asyncio.timeout(max(timeout_s, 0.0)):
                item = await self._queue.get()
        if item is None:
            self._queue.put_nowait(None)  # keep the "closed" marker for later calls
            raise self._link.failure()
        return item

    def close(self) -> None:
        """Stop receiving (idempotent)."""
        if not self._closed:
            self._closed = True
            self._link._unsubscribe(self)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __aiter__(self) -> AsyncIterator[m.Packet]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[m.Packet]:
        try:
            while True:
                yield await self.get()
        finally:
            self.close()


# -- transports ----------------------------------------------------------------------------
class _Datagram(asyncio.DatagramProtocol):
    def __init__(self, link: Link) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        link = self.link
        link._datagram_addr = addr
        if not link._peer_locked:
            link._peer = addr  # answer whoever spoke, until the vehicle has
        link._new_datagram()
        self.link._on_bytes(data)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable on a connected (udpout) socket: the peer is not up (yet).
        self.link._stats.transport_errors += 1
        log.debug("%s: transport error %s", self.link.url, exc)


class _Stream(asyncio.Protocol):
    def __init__(self, link: Link) -> None:
        self.link = link

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.link._stream_connected(transport)

    def data_received(self, data: bytes) -> None:
        self.link._on_bytes(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self.link._stream_lost(exc)


class Link:
    """An open MAVLink 2 link to one autopilot; see the module docstring.

    Use ``async with await Link.open(config) as link:`` (or ``async with Link.connect(...)``).
    """

    def __init__(self, config: LinkConfig, endpoint: Endpoint) -> None:
        self.config = config
        self.endpoint = endpoint
        self.url = str(endpoint)
        self._loop = asyncio.get_running_loop()
        self._mav = _wire.MAVLink(None, config.system_id, config.component_id)
        self._mav.robust_parsing = True
        self._stats = LinkStats()
        self._subs: list[Subscription] = []
        self._latest: dict[type[Any], m.Packet] = {}
        self._transport: asyncio.BaseTransport | None = None
        self._server: asyncio.Server | None = None
        self._peer: tuple[str | Any, int] | None = None
        # udpin: where the last datagram came from; once the identified vehicle has sent
        # one, replies go to the vehicle's address only (a stray datagram from elsewhere
        # no longer redirects them)
        self._datagram_addr: tuple[str | Any, int] | None = None
        self._peer_locked = False
        self._failure: LinkError | None = None
        self._heartbeat_task: asyncio.Task[None] | None = None
        self._vehicle: VehicleInfo | None = None
        self._vehicle_heartbeat_s: float | None = None
        self._opened_s = self._loop.time()
        #: The UDP socket receive buffer the kernel granted (0 for TCP or before opening).
        self.receive_buffer_bytes = 0
        self._vehicle_clock = VehicleClock()
        self._tlog = _Tlog(config.tlog_path) if config.tlog_path is not None else None
        if config.signing_key is not None:
            signing = self._mav.signing
            signing.secret_key = config.signing_key
            signing.link_id = config.signing_link_id
            signing.sign_outgoing = True
            signing.timestamp = int((time.time() - _SIGNING_EPOCH_S) * 100_000)
            accept_all = config.accept_unsigned
            signing.allow_unsigned_callback = (
                lambda _mav, msg_id: accept_all or msg_id == _MSG_ID_RADIO_STATUS
            )

    # -- lifecycle ----------------------------------------------------------------------------
    @classmethod
    async def open(cls, config: LinkConfig) -> Link:
        """Open the transport and start the heartbeat; errors name the URL."""
        endpoint = Endpoint.parse(config.url, baud=config.baud)
        link = cls(config, endpoint)
        try:
            await link._open_transport()
        except OSError as exc:  # serial.SerialException is an OSError too
            link._close_tlog()
            raise LinkError(f"cannot open {link.url}: {exc.strerror or exc}") from exc
        link._heartbeat_task = asyncio.create_task(link._heartbeat_loop(),
                                                   name=f"heartbeat {link.url}")
        log.info("link %s open as %d/%d%s", link.url, config.system_id, config.component_id,
                 " (signed)" if config.signing_key else "")
        return link

    @classmethod
    @contextlib.asynccontextmanager
    async def connect(cls, config: LinkConfig) -> AsyncIterator[Link]:
        """``async with Link.connect(config) as link:`` — open, and close on exit."""
        link = await cls.open(config)
        try:
            yield link
        finally:
            await link.close()

    async def __aenter__(self) -> Self:
        return self

    async def __aexit__(self, exc_type: type[BaseException] | None,
                        exc: BaseException | None, tb: TracebackType | None) -> None:
        await self.close()

    async def _open_transport(self) -> None:
        ep = self.endpoint
        if ep.scheme is Scheme.UDPIN:
            transport, _ = await self._loop.create_datagram_endpoint(
                lambda: _Datagram(self), local_addr=(ep.host, ep.port))
            self._transport = transport
            self._grow_receive_buffer(transport)
        elif ep.scheme is Scheme.UDPOUT:
            transport, _ = await self._loop.create_datagram_endpoint(
                lambda: _Datagram(self), remote_addr=(ep.host, ep.port))
            self._transport = transport
            self._peer = (ep.host, ep.port)
            self._grow_receive_buffer(transport)
        elif ep.scheme is Scheme.TCP:
            await self._loop.create_connection(lambda: _Stream(self), ep.host, ep.port)
        elif ep.scheme is Scheme.SERIAL:
            import serial_asyncio_fast

            await serial_asyncio_fast.create_serial_connection(
                self._loop, lambda: _Stream(self), ep.host, baudrate=ep.baud)
        else:
            self._server = await self._loop.create_server(lambda: _Stream(self), ep.host, ep.port)

    def _grow_receive_buffer(self, transport: asyncio.BaseTransport) -> None:
        """Ask for a :data:`UDP_RECEIVE_BUFFER_BYTES` socket receive buffer.

        The kernel's default (about 200 kB, a few hundred small datagrams) is what a
        vehicle streaming telemetry at a SITL speed-up fills while this process waits for
        a core; the datagrams after that are dropped — a lost MISSION_ACK costs a 1.5 s
        timeout. Linux caps the request at ``net.core.rmem_max``; the size granted is
        in :attr:`receive_buffer_bytes` and logged.
        """
        sock = transport.get_extra_info("socket")
        if sock is None:
            return
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
            self.receive_buffer_bytes = int(sock.getsockopt(socket.SOL_SOCKET,
                                                            socket.SO_RCVBUF))
        except OSError as exc:
            log.warning("%s: cannot set the UDP receive buffer: %s", self.url, exc)
            return
        level = logging.INFO if self.receive_buffer_bytes >= UDP_RECEIVE_BUFFER_BYTES \
            else logging.WARNING
        log.log(level, "%s: UDP receive buffer %d kB (asked for %d kB%s)", self.url,
                self.receive_buffer_bytes // 1024, UDP_RECEIVE_BUFFER_BYTES // 1024,
                "" if level == logging.INFO else "; raise net.core.rmem_max for more")

    async def close(self) -> None:
        """Stop the heartbeat, close the transport and the tlog (idempotent)."""
        if self._heartbeat_task is not None:
            self._heartbeat_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._heartbeat_task
            self._heartbeat_task = None
        if self._failure is None:
            self._failure = LinkError(f"link {self.url} is closed")
        for sub in list(self._subs):
            sub._push(None)
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None
        self._close_tlog()

    def _close_tlog(self) -> None:
        if self._tlog is not None:
            self._tlog.close()
            log.info("tlog written to %s", self._tlog.path)

    @property
    def local_address(self) -> tuple[str, int] | None:
        """The bound (host, port) of a UDP or listening TCP endpoint (for port 0)."""
        if self._server is not None and self._server.sockets:
            host, port = self._server.sockets[0].getsockname()[:2]
            return (str(host), int(port))
        if self._transport is not None:
            sockname = self._transport.get_extra_info("sockname")
            if sockname:
                return (str(sockname[0]), int(sockname[1]))
        return None

    @property
    def tlog_path(self) -> Path | None:
        """Where this link's .tlog is written, if anywhere."""
        return self.config.tlog_path

    def failure(self) -> LinkError:
        """The error that ended the link (or a "closed" error)."""
        return self._failure or LinkError(f"link {self.url} is closed")

    @property
    def is_open(self) -> bool:
        """True until the link is closed or its stream transport is lost."""
        return self._failure is None

    # -- sending ------------------------------------------------------------------------------
    def send(self, msg: m.Message) -> None:
        """Pack, sign if configured, send and log one message (never blocks)."""
        if self._failure is not None:
            raise self._failure
        wire = _encode(msg)
        frame = wire.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        transport = self._transport
        if transport is None:
            self._stats.send_without_peer += 1
            return
        if self.endpoint.scheme in (Scheme.UDPIN, Scheme.UDPOUT):
            if self._peer is None:
                self._stats.send_without_peer += 1
                return
            datagram: Any = transport
            if self.endpoint.scheme is Scheme.UDPOUT:
                datagram.sendto(frame)
            else:
                datagram.sendto(frame, self._peer)
        else:
            stream: Any = transport
            stream.write(frame)
        self._stats.packets_sent += 1
        self._stats.bytes_sent += len(frame)
        if self._tlog is not None:
            self._tlog.write(frame)
        log.debug("-> %s", msg)

    async def _heartbeat_loop(self) -> None:
        beat = m.Heartbeat(type=m.MAV_TYPE_ONBOARD_CONTROLLER, autopilot=m.MAV_AUTOPILOT_INVALID,
                           base_mode=0, custom_mode=0, system_status=m.MAV_STATE_ACTIVE)
        while self._failure is None:
            try:
                self.send(beat)
            except LinkError:
                return  # the link is gone; whoever waits on it gets the error
            if self._tlog is not None:
                self._tlog.flush()
            await asyncio.sleep(self.config.heartbeat_period_s)

    # -- receiving ----------------------------------------------------------------------------
    def _stream_connected(self, transport: asyncio.BaseTransport) -> None:
        if self._transport is not None:  # tcpin: one client at a time
            transport.close()
            return
        self._transport = transport

    def _stream_lost(self, exc: Exception | None) -> None:
        self._transport = None
        if self._server is not None and self._failure is None:
            log.warning("%s: client disconnected (%s)", self.url, exc or "closed")
            return
        if self._failure is None:
            reason = f": {exc}" if exc else ""
            self._failure = LinkError(f"link {self.url} lost: connection closed{reason}")
            for sub in list(self._subs):
                sub._push(None)

    def _new_datagram(self) -> None:
        """A UDP datagram holds whole frames: drop what a previous one left unfinished.

        Otherwise a truncated (or hostile) datagram's partial frame would swallow the start
        of the next datagram — a valid frame from the vehicle — and both would be lost.
        """
        mav = self._mav
        if mav.buf_len() > 0:
            self._stats.bad_frames += 1
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = _wire.HEADER_LEN_V1 + 2

    def _on_bytes(self, data: bytes) -> None:
        self._stats.bytes_received += len(data)
        try:
            wires = self._mav.parse_buffer(data) or []
        except _wire.MAVError as exc:  # robust_parsing returns bad data; this is a backstop
            self._stats.bad_frames += 1
            log.debug("%s: undecodable bytes (%s)", self.url, exc)
            return
        now = self._loop.time()
        for wire in wires:
            self._on_wire(wire, now)

    def _on_wire(self, wire: Any, now: float) -> None:
        kind = wire.get_type()
        if kind == "BAD_DATA":
            reason = str(getattr(wire, "reason", ""))
            if "signature" in reason:
                self._stats.unsigned_rejected = self._mav.signing.reject_count
                self._stats.bad_signatures = self._mav.signing.badsig_count
            else:
                self._stats.bad_frames += 1
            log.debug("%s: bad frame (%s)", self.url, reason)
            return
        self._stats.packets_received += 1
        if self._tlog is not None:
            self._tlog.write(wire.get_msgbuf())
        msg = _decode(wire)
        if msg is None:
            self._stats.unknown_messages += 1
            return
        header = wire.get_header()
        packet = m.Packet(msg, header.srcSystem, header.srcComponent, wire.get_signed(), now)
        log.debug("<- %d/%d %s", header.srcSystem, header.srcComponent, msg)
        vehicle = self._vehicle
        if (vehicle is not None and header.srcSystem == vehicle.system_id
                and header.srcComponent == vehicle.component_id):
            if self._datagram_addr is not None:
                self._peer, self._peer_locked = self._datagram_addr, True
            # only the autopilot's own: a camera or gimbal of the same system sends
            # heartbeats (custom_mode 0) and status of its own
            self._latest[type(msg)] = packet
            if isinstance(msg, m.Heartbeat) and header.srcComponent == vehicle.component_id:
                self._vehicle_heartbeat_s = now
            elif isinstance(msg, m.GlobalPositionInt):
                self._vehicle_clock.add(boot_s=msg.time_boot_ms / 1000.0, wall_s=now)
        for sub in list(self._subs):
            if sub.matches(packet):
                sub._push(packet)

    # -- subscriptions ----------------------------------------------------------------------
    def subscribe(self, *types: type[Any], source: tuple[int, int | None] | None = None,
                  maxsize: int | None = None) -> Subscription:
        """A new subscription to messages of ``types`` (all when empty) from ``source``.

        ``source`` is ``(system_id, component_id)``; a component of None accepts any
        component of that system. Subscribe *before* sending the request whose answer
        you wait for.
        """
        if self._failure is not None:
            raise self._failure
        sub = Subscription(self, frozenset(types) if types else None, source,
                           maxsize or self.config.queue_size)
        self._subs.append(sub)
        return sub

    def _unsubscribe(self, sub: Subscription) -> None:
        with contextlib.suppress(ValueError):
            self._subs.remove(sub)

    def vehicle_source(self) -> tuple[int, int]:
        """``(system_id, component_id)`` of the autopilot; needs :meth:`wait_vehicle` first."""
        if self._vehicle is None:
            raise LinkError(f"no vehicle identified on {self.url} yet (call wait_vehicle)")
        return (self._vehicle.system_id, self._vehicle.component_id)

    async def recv(self, *types: type[Any], what: str, timeout_s: float,
                   condition: Callable[[m.Message], bool] | None = None,
                   source: tuple[int, int | None] | None = None) -> m.Packet:
        """The first packet of ``types`` satisfying ``condition`` within ``timeout_s``.

        Raises :class:`~companion.errors.LinkTimeoutError` naming ``what`` and the URL.
        Only packets arriving after the call are seen.
        """
        with self.subscribe(*types, source=source) as sub:
            deadline = self._loop.time() + timeout_s
            while True:
                try:
                    packet = await sub.get(deadline - self._loop.time())
                except TimeoutError:
                    raise LinkTimeoutError(
                        f"no {what} on {self.url} within {timeout_s:.1f} s"
                        f"{self.silence_note()}") from None
                if condition is None or condition(packet.message):
                    return packet

    def latest(self, kind: type[Any]) -> m.Packet | None:
        """The last packet of this message type from the vehicle (the autopilot's system
        and component id), if any."""
        return self._latest.get(kind)

    # -- the vehicle --------------------------------------------------------------------------
    @property
    def target_system(self) -> int:
        """The vehicle's system id this link waits for (ours unless configured apart)."""
        target = self.config.target_system
        return self.config.system_id if target is None else target

    @property
    def vehicle(self) -> VehicleInfo | None:
        """The identified autopilot, once :meth:`wait_vehicle` returned."""
        return self._vehicle

    async def wait_vehicle(self, timeout_s: float = 10.0) -> VehicleInfo:
        """Wait for the HEARTBEAT of an autopilot of our system id and lock onto it.

        A vehicle is a heartbeat with ``autopilot != MAV_AUTOPILOT_INVALID`` and a vehicle
        type (not a GCS, gimbal or onboard controller). Raises
        :class:`~companion.errors.LinkTimeoutError` naming the URL.
        """
        others: set[tuple[int, int, int]] = set()

        def is_ours(packet: m.Packet) -> bool:
            beat = packet.message
            assert isinstance(beat, m.Heartbeat)
            if beat.autopilot == m.MAV_AUTOPILOT_INVALID or beat.type in _NOT_VEHICLE_TYPES:
                return False
            if packet.src_system != self.target_system:
                others.add((packet.src_system, packet.src_component, beat.autopilot))
                return False
            return True

        with self.subscribe(m.Heartbeat) as sub:
            deadline = self._loop.time() + timeout_s
            while True:
                try:
                    packet = await sub.get(deadline - self._loop.time())
                except TimeoutError:
                    seen = ""
                    if others:
                        ids = ", ".join(f"{s}/{c} (autopilot {a})" for s, c, a in sorted(others))
                        seen = (f"; saw autopilot heartbeats only from {ids} — "
                                f"use --sysid to pick one")
                    raise LinkTimeoutError(
                        f"no autopilot HEARTBEAT from system {self.target_system} on "
                        f"{self.url} within {timeout_s:.1f} s "
                        f"({self._stats.packets_received} packets received){seen}"
                    ) from None
                if is_ours(packet):
                    break
        beat = packet.message
        assert isinstance(beat, m.Heartbeat)
        self._vehicle = VehicleInfo(packet.src_system, packet.src_component, beat.autopilot,
                                    beat.type)
        self._vehicle_heartbeat_s = packet.time_s
        log.info("vehicle %d/%d on %s: autopilot %d (%s), type %d", packet.src_system,
                 packet.src_component, self.url, beat.autopilot,
                 self._vehicle.flavour.value, beat.type)
        return self._vehicle

    def heartbeat_age_s(self) -> float | None:
        """Seconds since the vehicle's last HEARTBEAT (None before one was seen)."""
        if self._vehicle_heartbeat_s is None:
            return None
        return self._loop.time() - self._vehicle_heartbeat_s

    def silence_note(self) -> str:
        """``"; last vehicle HEARTBEAT 4.2 s ago"`` when the vehicle went quiet, else ``""``."""
        age = self.heartbeat_age_s()
        if age is not None and age > _SILENCE_NOTE_S:
            return f"; last vehicle HEARTBEAT {age:.1f} s ago — link lost?"
        if self._failure is not None:
            return f"; {self._failure}"
        return ""

    def vehicle_time_scale(self) -> float | None:
        """Vehicle seconds per second of our clock (a SITL's speed-up; 1 for a real
        vehicle), from the autopilot's GLOBAL_POSITION_INT boot times over the last 2 s;
        None while there are too few (see :mod:`companion.vehicle_clock`)."""
        return self._vehicle_clock.scale()

    def stats(self) -> LinkStats:
        """A snapshot of the counters."""
        self._stats.unsigned_rejected = self._mav.signing.reject_count
        self._stats.bad_signatures = self._mav.signing.badsig_count
        return self._stats.copy()

    def now_s(self) -> float:
        """The link's clock (the event loop's monotonic time), as in ``Packet.time_s``."""
        return self._loop.time()

