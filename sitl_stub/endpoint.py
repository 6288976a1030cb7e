"""Sockets: the ``--connect`` URLs, non-blocking, multiplexed with :mod:`selectors`.

URL forms (pymavlink style):

``udpout:HOST:PORT``
    Send to HOST:PORT from an ephemeral local port; replies are accepted from anyone. This
    is how PX4 SITL talks to MAVSDK / a companion listening with ``udpin``.
``udpin:HOST:PORT`` (also ``udp:``)
    Bind HOST:PORT; send to every address that has sent us something (up to 8, most recent).
``tcpin:HOST:PORT``
    Listen; every accepted client is its own channel (own codec, own stream rates).
``tcp:HOST:PORT``
    Connect as a TCP client (once, at start).

Each conversation is a :class:`Channel` with its own MAVLink 2 codec, so sequence numbers
and parser state are per link.
"""

from __future__ import annotations

import errno
import logging
import selectors
import socket
from collections.abc import Callable
from dataclasses import dataclass

from sitl_stub.dialect import MavMessage, drop_partial_frame, new_codec
from sitl_stub.errors import LinkError

__all__ = ["Channel", "Endpoints", "LinkSpec", "parse_url"]

log = logging.getLogger(__name__)

_KINDS = ("udpout", "udpin", "udp", "tcpin", "tcp")
_MAX_UDP_PEERS = 8
_RECV_BYTES = 65536


@dataclass(frozen=True, slots=True)
class LinkSpec:
    """A parsed ``--connect`` URL."""

    kind: str
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> LinkSpec:
    """Parse a pymavlink-style URL.

    >>> parse_url("udpout:127.0.0.1:14540")
    LinkSpec(kind='udpout', host='127.0.0.1', port=14540)
    >>> parse_url("serial:/dev/ttyS0")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    sitl_stub.errors.LinkError: --connect 'serial:/dev/ttyS0': expected ...:HOST:PORT
    """
    expected = "expected (udpout|udpin|tcpin|tcp):HOST:PORT"
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in _KINDS or not parts[1]:
        raise LinkError(f"--connect {url!r}: {expected}")
    try:
        port = int(parts[2])
    except ValueError:
        raise LinkError(f"--connect {url!r}: port must be an integer, got {parts[2]!r}") from None
    if not 0 < port < 65536:
        raise LinkError(f"--connect {url!r}: port must be in 1..65535, got {port}")
    kind = "udpin" if parts[0] == "udp" else parts[0]
    return LinkSpec(kind, parts[1], port)


class Channel:
    """One MAVLink conversation (a UDP socket and its peers, or one TCP connection)."""

    def __init__(
        self, channel_id: int, name: str, sysid: int, send: Callable[[bytes], None]
    ) -> None:
        self.id = channel_id
        self.name = name
        self.codec = new_codec(sysid)
        self._send = send
        self.has_peer = False
        self.closed = False
        self.partial_frames_dropped = 0

    def send(self, msg: MavMessage) -> None:
        """Encode and send one message (dropped while there is nobody to send to)."""
        if self.closed or not self.has_peer:
            return
        self._send(msg.pack(self.codec))

    def feed(self, data: bytes, *, datagram: bool = False) -> list[MavMessage]:
        """Parse received bytes; malformed frames are dropped. A UDP ``datagram`` starts
        with an empty parser: a frame cut short in the previous one is dropped, not
        completed with this one's bytes (which would lose a valid frame too)."""
        if datagram and drop_partial_frame(self.codec):
            self.partial_frames_dropped += 1
        msgs = self.codec.parse_buffer(data) or []
        return [m for m in msgs if m.get_type() != "BAD_DATA"]


class _Udp:
    def __init__(self, spec: LinkSpec, channel_id: int, sysid: int) -> None:
        self.spec = spec
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.peers: list[tuple[str, int]] = []
        try:
            if spec.kind == "udpin":
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self.sock.bind((spec.host, spec.port))
            else:
                self.sock.bind(("0.0.0.0", 0))
                self.peers = [(spec.host, spec.port)]
        except OSError as exc:
            self.sock.close()
            raise LinkError(f"--connect {spec}: cannot bind: {exc.strerror or exc}") from exc
        self.channel = Channel(channel_id, str(spec), sysid, self._send)
        self.channel.has_peer = bool(self.peers)
        self._warned = False

    def _send(self, data: bytes) -> None:
        for addr in self.peers:
            try:
                self.sock.sendto(data, addr)
            except OSError as exc:
                # e.g. ECONNREFUSED from an earlier datagram, or a full buffer: a lost
                # datagram is what UDP does; MAVLink retries what matters
                if not self._warned:
                    log.debug("%s: send to %s failed: %s", self.spec, addr, exc)
                    self._warned = True

    def on_readable(self) -> list[MavMessage]:
        out: list[MavMessage] = []
        for _ in range(64):
            try:
                data, addr = self.sock.recvfrom(_RECV_BYTES)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno not in (errno.ECONNREFUSED, errno.ECONNRESET):
                    log.debug("%s: receive failed: %s", self.spec, exc)
                break
            if self.spec.kind == "udpin" and addr not in self.peers:
                log.info("%s: new peer %s:%d", self.spec, addr[0], addr[1])
                self.peers.append(addr)
                del self.peers[:-_MAX_UDP_PEERS]
                self.channel.has_peer = True
            out.extend(self.channel.feed(data, datagram=True))
        return out

    def close(self) -> None:
        self.channel.closed = True
        self.sock.close()


class _TcpConn:
    def __init__(self, sock: socket.socket, name: str, channel_id: int, sysid: int) -> None:
        self.sock = sock
        self.sock.setblocking(False)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.channel = Channel(channel_id, name, sysid, self._send)
        self.channel.has_peer = True
        self._pending = b""

    def _send(self, data: bytes) -> None:
        buf = self._pending + data
        try:
            sent = self.sock.send(buf)
        except BlockingIOError:
            sent = 0
        except OSError as exc:
            log.info("%s: connection lost: %s", self.channel.name, exc)
            self.channel.closed = True
            return
        self._pending = buf[sent:]
        if len(self._pending) > 1 << 20:
            log.warning(
                "%s: peer is not reading; dropping %d bytes", self.channel.name, len(self._pending)
            )
            self._pending = b""

    def on_readable(self) -> list[MavMessage]:
        try:
            data = self.sock.recv(_RECV_BYTES)
        except BlockingIOError:
            return []
        except OSError as exc:
            log.info("%s: connection lost: %s", self.channel.name, exc)
            self.channel.closed = True
            return []
        if not data:
            log.info("%s: connection closed by peer", self.channel.name)
            self.channel.closed = True
            return []
        return self.channel.feed(data)

    def close(self) -> None:
        self.channel.closed = True
        self.sock.close()


class Endpoints:
    """All links of the stub. Single-threaded: call :meth:`poll` from the main loop."""

    def __init__(self, specs: list[LinkSpec], *, sysid: int) -> None:
        self._sysid = sysid
        self._sel = selectors.DefaultSelector()
        self._next_id = 0
        self._conns: dict[int, _Udp | _TcpConn] = {}
        self._servers: list[tuple[socket.socket, LinkSpec]] = []
        try:
            for spec in specs:
                self._open(spec)
        except LinkError:
            self.close()
            raise

    def _new_id(self) -> int:
        self._next_id += 1
        return self._next_id

    def _open(self, spec: LinkSpec) -> None:
        if spec.kind in ("udpin", "udpout"):
            udp = _Udp(spec, self._new_id(), self._sysid)
            self._conns[udp.channel.id] = udp
            self._sel.register(udp.sock, selectors.EVENT_READ, udp.channel.id)
            log.info("link %s open", spec)
            return
        if spec.kind == "tcpin":
            srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                srv.bind((spec.host, spec.port))
                srv.listen(8)
            except OSError as exc:
                srv.close()
                raise LinkError(f"--connect {spec}: cannot listen: {exc.strerror or exc}") from exc
            srv.setblocking(False)
            self._servers.append((srv, spec))
            self._sel.register(srv, selectors.EVENT_READ, -len(self._servers))
            log.info("link %s listening", spec)
            return
        try:
            sock = socket.create_connection((spec.host, spec.port), timeout=5.0)
        except OSError as exc:
            raise LinkError(f"--connect {spec}: cannot connect: {exc.strerror or exc}") from exc
        conn = _TcpConn(sock, str(spec), self._new_id(), self._sysid)
        self._conns[conn.channel.id] = conn
        self._sel.register(conn.sock, selectors.EVENT_READ, conn.channel.id)

    def channels(self) -> list[Channel]:
        """Open channels (including UDP ones still waiting for a peer)."""
        return [c.channel for c in self._conns.values() if not c.channel.closed]

    def channel(self, channel_id: int) -> Channel | None:
        """A channel by id, or None when it is gone."""
        conn = self._conns.get(channel_id)
        return conn.channel if conn is not None and not conn.channel.closed else None

    def poll(self, timeout_s: float) -> list[tuple[Channel, MavMessage]]:
        """Wait up to ``timeout_s`` for input; return the messages received, per channel."""
        out: list[tuple[Channel, MavMessage]] = []
        for ident in [i for i, c in self._conns.items() if c.channel.closed]:
            self._drop(ident)  # TCP peers that went away while we were sending
        for key, _ in self._sel.select(max(0.0, timeout_s)):
            ident = int(key.data)
            if ident < 0:
                self._accept(self._servers[-ident - 1])
                continue
            conn = self._conns.get(ident)
            if conn is None:
                continue
            out.extend((conn.channel, m) for m in conn.on_readable())
        return out

    def _accept(self, server: tuple[socket.socket, LinkSpec]) -> None:
        srv, spec = server
        try:
            sock, addr = srv.accept()
        except OSError as exc:
            log.debug("%s: accept failed: %s", spec, exc)
            return
        conn = _TcpConn(sock, f"{spec}<-{addr[0]}:{addr[1]}", self._new_id(), self._sysid)
        self._conns[conn.channel.id] = conn
        self._sel.register(sock, selectors.EVENT_READ, conn.channel.id)
        log.info("%s: client %s:%d connected", spec, addr[0], addr[1])

    def _drop(self, ident: int) -> None:
        conn = self._conns.pop(ident)
        self._sel.unregister(conn.sock)
        conn.close()

    def close(self) -> None:
        """Close every socket."""
        for ident in list(self._conns):
            self._drop(ident)
        for srv, _ in self._servers:
            self._sel.unregister(srv)
            srv.close()
        self._servers.clear()
        self._sel.close()
