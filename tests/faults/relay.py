"""A fault-injecting UDP relay for MAVLink links: drop, duplicate, reorder, delay and cut.

The relay sits between two UDP peers on 127.0.0.1::

    peer A --(udpout)--> [listen port]  relay  [own port] --> forward address (peer B)

Peer A (typically the SITL stub, ``--connect udpout:127.0.0.1:LISTEN``) sends to the
relay's listen port; the relay learns A's address from its first datagram and forwards
everything to B (typically the companion, ``--connect udpin:127.0.0.1:FORWARD``). B's
replies arrive on the relay's own socket and go back to A. Each direction — ``a2b``
(vehicle → companion) and ``b2a`` (companion → vehicle) — has its own :class:`Faults`.

Faults per direction, applied to each datagram in this order:

- **cut**: while a cut window of the schedule is open (or :meth:`Relay.cut` was called),
  every datagram is discarded (counted as ``cut``);
- **drop**: discarded with probability ``drop``;
- **duplicate**: sent twice with probability ``duplicate``;
- **reorder**: with probability ``reorder`` held back and sent after the next datagram of
  the same direction (or after ``reorder_hold_s`` when none comes);
- **delay**: sent after ``delay_s`` + uniform(0, ``jitter_s``) seconds (jitter reorders too).

A schedule is a list of :class:`Phase` windows (seconds since the relay started) whose
faults replace the base faults of that direction while they are open — a cut is a phase
with ``cut=True``. Randomness is seeded: every direction and every MAVLink message id has
its own ``random.Random`` stream derived from the seed, so which mission-protocol frames
are lost does not depend on how heartbeats and telemetry happened to interleave. One UDP
datagram is one MAVLink frame for both the companion's link and the stub; a datagram that
is not a MAVLink frame gets the stream of message id -1.

Runnable in-process (``with Relay(...) as relay:`` runs it on a thread with its own event
loop; :attr:`Relay.stats` counts what it did) and as a tool::

    python -m tests.faults.relay --listen 14550 --forward 127.0.0.1:14540 --drop 0.2 \
        --b2a-drop 0.1 --cut 30:40 --seed 7

which prints the counters as JSON on SIGINT/SIGTERM (and every ``--stats-every`` s).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import hashlib
import json
import random
import signal
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["DirectionStats", "Faults", "Phase", "Relay", "RelayStats", "main"]

Address = tuple[str, int]

_MAGIC_V2 = 0xFD
_MAGIC_V1 = 0xFE


@dataclass(frozen=True, slots=True)
class Faults:
    """What to do to the datagrams of one direction (probabilities in [0, 1], seconds)."""

    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    cut: bool = False
    reorder_hold_s: float = 0.05
    #: message ids whose every frame is dropped (e.g. 76: COMMAND_LONG)
    drop_ids: frozenset[int] = frozenset()

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"Faults.{name} must be a probability in [0, 1], got {value}")
        for name in ("delay_s", "jitter_s", "reorder_hold_s"):
            value = getattr(self, name)
            if not value >= 0.0:
                raise ValueError(f"Faults.{name} must be >= 0 s, got {value}")

    @property
    def clean(self) -> bool:
        """True when nothing is done to the datagrams."""
        return self == Faults(reorder_hold_s=self.reorder_hold_s)


@dataclass(frozen=True, slots=True)
class Phase:
    """``faults`` replace a direction's base faults from ``start_s`` to ``end_s``."""

    start_s: float
    end_s: float
    faults: Faults

    def __post_init__(self) -> None:
        if not self.end_s > self.start_s >= 0.0:
            raise ValueError(f"Phase needs 0 <= start_s < end_s, got {self.start_s}..{self.end_s}")


@dataclass(slots=True)
class DirectionStats:
    """Counters of one direction."""

    received: int = 0
    forwarded: int = 0
    dropped: int = 0
    cut: int = 0
    duplicated: int = 0
    reordered: int = 0
    delayed: int = 0
    bytes: int = 0
    unknown_peer: int = 0
    injected: int = 0
    #: Injected datagrams the relay thread has sent on (``injected`` less those still queued).
    injected_sent: int = 0
    #: Datagrams forwarded per MAVLink message id (-1: not a MAVLink frame).
    forwarded_by_msgid: dict[int, int] = field(default_factory=dict)


@dataclass(slots=True)
class RelayStats:
    """Counters of both directions."""

    a2b: DirectionStats = field(default_factory=DirectionStats)
    b2a: DirectionStats = field(default_factory=DirectionStats)

    def as_dict(self) -> dict[str, dict[str, int]]:
        """Plain dict (JSON)."""
        return {"a2b": asdict(self.a2b), "b2a": asdict(self.b2a)}


def frame_msgid(data: bytes) -> int:
    """The MAVLink message id of a datagram holding one frame, else -1.

    >>> frame_msgid(bytes([0xFD, 9, 0, 0, 0, 1, 1, 0, 0, 0]))
    0
    >>> frame_msgid(bytes([0xFE, 9, 0, 1, 1, 44]))
    44
    >>> frame_msgid(b"junk")
    -1
    """
    if len(data) >= 10 and data[0] == _MAGIC_V2:
        return data[7] | data[8] << 8 | data[9] << 16
    if len(data) >= 6 and data[0] == _MAGIC_V1:
        return data[5]
    return -1


class _Direction:
    """Fault decisions and counters for one direction (runs on the relay's loop)."""

    def __init__(self, name: str, base: Faults, schedule: Sequence[Phase], seed: int,
                 stats: DirectionStats) -> None:
        self.name = name
        self.base = base
        self.schedule = tuple(schedule)
        self.seed = seed
        self.stats = stats
        self.manual_cut = False
        self._rngs: dict[int, random.Random] = {}
        self._held: tuple[bytes, asyncio.TimerHandle] | None = None

    def rng(self, msgid: int) -> random.Random:
        rng = self._rngs.get(msgid)
        if rng is None:
            digest = hashlib.sha256(f"{self.seed}/{self.name}/{msgid}".encode()).digest()
            rng = random.Random(int.from_bytes(digest[:8], "little"))
            self._rngs[msgid] = rng
        return rng

    def faults_at(self, t_s: float) -> Faults:
        for phase in self.schedule:
            if phase.start_s <= t_s < phase.end_s:
                return phase.faults
        return self.base


class Relay:
    """The relay; see the module docstring. ``listen_port`` 0 picks a free port.

    >>> with Relay(forward=("127.0.0.1", 9), a2b=Faults(drop=0.5), seed=1) as r:
    ...     r.listen_address[1] > 0, r.stats().a2b.received
    (True, 0)
    """

    def __init__(self, *, forward: Address, listen: Address = ("127.0.0.1", 0),
                 a2b: Faults = Faults(), b2a: Faults = Faults(),
                 a2b_schedule: Sequence[Phase] = (), b2a_schedule: Sequence[Phase] = (),
                 seed: int = 0) -> None:
        self.forward = forward
        self._listen_request = listen
        self._stats = RelayStats()
        self._lock = threading.Lock()
        self._dirs = {
            "a2b": _Direction("a2b", a2b, a2b_schedule, seed, self._stats.a2b),
            "b2a": _Direction("b2a", b2a, b2a_schedule, seed, self._stats.b2a),
        }
        self._peer_a: Address | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._listen_tr: asyncio.DatagramTransport | None = None
        self._forward_tr: asyncio.DatagramTransport | None = None
        self._t0 = time.monotonic()
        self._ready = threading.Event()
        self._stopped: asyncio.Event | None = None
        self._error: BaseException | None = None
        #: Where peer A sends (bound once started).
        self.listen_address: Address = ("127.0.0.1", 0)
        #: The relay's socket towards B (B's replies arrive here).
        self.own_address: Address = ("127.0.0.1", 0)

    # -- control (any thread) -------------------------------------------------------------
    def start(self) -> Relay:
        """Bind the sockets and run the relay on a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("relay already started")
        self._thread = threading.Thread(target=self._thread_main, name="fault-relay",
                                        daemon=True)
        self._thread.start()
        if not self._ready.wait(5.0):
            raise RuntimeError("relay did not start within 5 s")
        if self._error is not None:
            raise RuntimeError(f"relay could not start: {self._error}") from self._error
        return self

    def stop(self) -> None:
        """Close the sockets and end the thread (idempotent)."""
        loop, thread = self._loop, self._thread
        if loop is not None and thread is not None and thread.is_alive():
            stopped = self._stopped
            if stopped is not None:
                with contextlib.suppress(RuntimeError):
                    loop.call_soon_threadsafe(stopped.set)
            thread.join(5.0)
        self._thread = None

    def __enter__(self) -> Relay:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def elapsed_s(self) -> float:
        """Seconds since the relay started (the schedule's clock)."""
        return time.monotonic() - self._t0

    def cut(self, on: bool = True, *, direction: str = "both") -> None:
        """Cut (or restore) a direction (``"a2b"``, ``"b2a"`` or ``"both"``) right now."""
        names = ("a2b", "b2a") if direction == "both" else (direction,)
        for name in names:
            self._dirs[name].manual_cut = on

    def set_faults(self, direction: str, faults: Faults) -> None:
        """Replace a direction's base faults (``"a2b"``, ``"b2a"`` or ``"both"``)."""
        names = ("a2b", "b2a") if direction == "both" else (direction,)
        for name in names:
            self._dirs[name].base = faults

    def stats(self) -> RelayStats:
        """A snapshot of the counters."""
        def copy(st: DirectionStats) -> DirectionStats:
            out = DirectionStats(**asdict(st))
            out.forwarded_by_msgid = dict(st.forwarded_by_msgid)
            return out

        with self._lock:
            return RelayStats(copy(self._stats.a2b), copy(self._stats.b2a))

    def inject(self, direction: str, data: bytes) -> None:
        """Send raw bytes in ``direction`` (``"a2b"``: to B, as if from A; ``"b2a"``: to A,
        as if from B), bypassing the faults — for fuzzing through a live link."""
        loop = self._loop
        if loop is None:
            raise RuntimeError("relay not started")
        with self._lock:
            self._dirs[direction].stats.injected += 1
        loop.call_soon_threadsafe(self._send, direction, bytes(data), False)

    # -- the loop (relay thread) ------------------------------------------------------------
    def _thread_main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._serve())
        except OSError as exc:  # cannot bind: reported by start()
            self._error = exc
        finally:
            self._ready.set()
            loop.close()

    async def _serve(self) -> None:
        loop = asyncio.get_running_loop()
        self._stopped = asyncio.Event()
        listen_tr, _ = await loop.create_datagram_endpoint(
            lambda: _Proto(self, "a2b"), local_addr=self._listen_request)
        forward_tr, _ = await loop.create_datagram_endpoint(
            lambda: _Proto(self, "b2a"), local_addr=("127.0.0.1", 0))
        self._listen_tr, self._forward_tr = listen_tr, forward_tr
        host, port = listen_tr.get_extra_info("sockname")[:2]
        self.listen_address = (str(host), int(port))
        host, port = forward_tr.get_extra_info("sockname")[:2]
        self.own_address = (str(host), int(port))
        self._t0 = time.monotonic()
        self._ready.set()
        try:
            await self._stopped.wait()
        finally:
            listen_tr.close()
            forward_tr.close()

    def _on_datagram(self, name: str, data: bytes, addr: Address) -> None:
        d = self._dirs[name]
        with self._lock:
            d.stats.received += 1
            d.stats.bytes += len(data)
        if name == "a2b":
            self._peer_a = addr
        elif addr != self.forward:
            with self._lock:
                d.stats.unknown_peer += 1
            return
        faults = d.faults_at(self.elapsed_s)
        if d.manual_cut or faults.cut:
            with self._lock:
                d.stats.cut += 1
            return
        if faults.clean and d._held is None:
            self._send(name, data)
            return
        msgid = frame_msgid(data)
        if msgid in faults.drop_ids:
            with self._lock:
                d.stats.dropped += 1
            return
        rng = d.rng(msgid)
        # draw every number on every datagram, so one fault's rate does not shift another's
        u_drop, u_dup, u_reorder, u_delay = (rng.random() for _ in range(4))
        if u_drop < faults.drop:
            with self._lock:
                d.stats.dropped += 1
            return
        copies = 2 if u_dup < faults.duplicate else 1
        if copies == 2:
            with self._lock:
                d.stats.duplicated += 1
        delay = faults.delay_s + u_delay * faults.jitter_s
        held = d._held
        if held is None and u_reorder < faults.reorder:
            assert self._loop is not None
            timer = self._loop.call_later(faults.reorder_hold_s, self._release, name)
            d._held = (data, timer)
            with self._lock:
                d.stats.reordered += 1
            if copies == 2:
                self._later(name, data, delay)
            return
        for _ in range(copies):
            self._later(name, data, delay)
        if held is not None:
            self._release(name, delay)

    def _release(self, name: str, delay: float = 0.0) -> None:
        d = self._dirs[name]
        held = d._held
        if held is None:
            return
        d._held = None
        held[1].cancel()
        self._later(name, held[0], delay)

    def _later(self, name: str, data: bytes, delay: float) -> None:
        if delay <= 0.0:
            self._send(name, data)
            return
        with self._lock:
            self._dirs[name].stats.delayed += 1
        assert self._loop is not None
        self._loop.call_later(delay, self._send, name, data)

    def _send(self, name: str, data: bytes, count: bool = True) -> None:
        if name == "a2b":
            transport, addr = self._forward_tr, self.forward
        else:
            transport, addr = self._listen_tr, self._peer_a  # type: ignore[assignment]
        if transport is None or addr is None or transport.is_closing():
            return
        transport.sendto(data, addr)
        with self._lock:
            st = self._dirs[name].stats
            if not count:
                st.injected_sent += 1
                return
            st.forwarded += 1
            msgid = frame_msgid(data)
            st.forwarded_by_msgid[msgid] = st.forwarded_by_msgid.get(msgid, 0) + 1


class _Proto(asyncio.DatagramProtocol):
    def __init__(self, relay: Relay, direction: str) -> None:
        self.relay = relay
        self.direction = direction

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.relay._on_datagram(self.direction, data, (str(addr[0]), int(addr[1])))

    def error_received(self, exc: Exception) -> None:
        pass  # ICMP port unreachable: the peer is not up (yet); UDP loses it anyway


# -- command line ----------------------------------------------------------------------------
def _address(text: str) -> Address:
    host, _, port = text.rpartition(":")
    return (host or "127.0.0.1", int(port))


def _window(text: str) -> tuple[float, float]:
    a, _, b = text.partition(":")
    return (float(a), float(b))


def _faults(args: argparse.Namespace, prefix: str) -> Faults:
    def pick(name: str) -> Any:
        own = getattr(args, f"{prefix}_{name}")
        return own if own is not None else getattr(args, name)

    return Faults(drop=pick("drop"), duplicate=pick("duplicate"), reorder=pick("reorder"),
                  delay_s=pick("delay"), jitter_s=pick("jitter"))


def build_parser() -> argparse.ArgumentParser:
    """The tool's options."""
    p = argparse.ArgumentParser(prog="python -m tests.faults.relay", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--listen", required=True,
                   help="[HOST:]PORT where peer A (e.g. the stub, udpout) sends")
    p.add_argument("--forward", required=True,
                   help="HOST:PORT of peer B (e.g. the companion, udpin)")
    p.add_argument("--seed", type=int, default=0)
    for name, kind, what in (("drop", float, "loss probability"),
                             ("duplicate", float, "duplication probability"),
                             ("reorder", float, "reorder probability"),
                             ("delay", float, "fixed delay (s)"),
                             ("jitter", float, "extra uniform delay (s)")):
        p.add_argument(f"--{name}", type=kind, default=0.0, help=f"{what}, both directions")
        for d in ("a2b", "b2a"):
            p.add_argument(f"--{d}-{name}", dest=f"{d}_{name}", type=kind, default=None,
                           help=f"{what}, {d} only")
    p.add_argument("--cut", action="append", default=[], metavar="T0:T1",
                   help="cut both directions from T0 to T1 s after start (repeatable)")
    p.add_argument("--stats-every", type=float, default=0.0, metavar="S",
                   help="print the counters every S s (0: only at exit)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the relay until SIGINT/SIGTERM; print the counters as JSON."""
    args = build_parser().parse_args(argv)
    listen = _address(args.listen if ":" in args.listen else f"127.0.0.1:{args.listen}")
    cuts = [Phase(*_window(w), Faults(cut=True)) for w in args.cut]
    relay = Relay(forward=_address(args.forward), listen=listen, a2b=_faults(args, "a2b"),
                  b2a=_faults(args, "b2a"), a2b_schedule=cuts, b2a_schedule=cuts,
                  seed=args.seed)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with relay:
        host, port = relay.listen_address
        fhost, fport = relay.forward
        print(f"relay: A -> {host}:{port} -> B {fhost}:{fport}", flush=True)
        while not stop.wait(args.stats_every or 3600.0):
            if args.stats_every:
                print(json.dumps(relay.stats().as_dict()), flush=True)
    print(json.dumps(relay.stats().as_dict()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
