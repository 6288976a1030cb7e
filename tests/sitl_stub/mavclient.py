"""A minimal synchronous MAVLink 2 ground station for the stub tests.

Codec-only pymavlink (``dialects.v20.ardupilotmega``, a superset of common) on our own UDP
socket bound to 127.0.0.1:0; the stub is started with ``--connect udpout:127.0.0.1:<port>`` and
we learn its address from its first datagram. Shares no code with ``sitl_stub`` so that a codec
misuse cannot cancel out. Every wait is bounded and fails loudly (AssertionError naming what
was awaited).
"""

from __future__ import annotations

import math
import select
import socket
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

Msg = Any
_INBOX_MAX = 50000
Cond = Callable[[Msg], bool]

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2


@dataclass(frozen=True)
class Item:
    """A MISSION_ITEM_INT's fields."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    def message(self, target: tuple[int, int]) -> Msg:
        return mavlink.MAVLink_mission_item_int_message(
            target[0],
            target[1],
            self.seq,
            self.frame,
            self.command,
            self.current,
            self.autocontinue,
            self.param1,
            self.param2,
            self.param3,
            self.param4,
            self.x,
            self.y,
            self.z,
            self.mission_type,
        )

    @staticmethod
    def from_message(m: Msg) -> Item:
        return Item(
            int(m.seq),
            int(m.frame),
            int(m.command),
            int(m.current),
            int(m.autocontinue),
            float(m.param1),
            float(m.param2),
            float(m.param3),
            float(m.param4),
            int(m.x),
            int(m.y),
            float(m.z),
            int(m.mission_type),
        )

    def same_as(self, other: Item, *, ignore: Iterable[str] = ("current",)) -> bool:
        """Field-by-field equality, NaN == NaN, float32 tolerance on params/z."""
        skip = set(ignore)
        for name in self.__dataclass_fields__:
            if name in skip:
                continue
            a, b = getattr(self, name), getattr(other, name)
            if isinstance(a, float):
                if math.isnan(a) and math.isnan(b):
                    continue
                if abs(a - b) > 1e-5 * max(1.0, abs(a)):
                    return False
            elif a != b:
                return False
        return True


class MavClient:
    """One GCS on one UDP port."""

    def __init__(self, sysid: int = 245, compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # telemetry at 100x+ is thousands of datagrams per second: a big buffer keeps this
        # slow Python client from losing the replies it waits for
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port: int = self.sock.getsockname()[1]
        self.codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.codec.robust_parsing = True
        self.sysid, self.compid = sysid, compid
        self.peer: tuple[str, int] | None = None
        self.inbox: list[Msg] = []
        self.target = (1, 1)

    @property
    def stub_url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def close(self) -> None:
        self.sock.close()

    # -- I/O ----------------------------------------------------------------------------------
    def _pump(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for data, then read everything pending."""
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        while ready:
            try:
                data, addr = self.sock.recvfrom(65536)
            except BlockingIOError:
                return
            self.peer = addr
            for m in self.codec.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    self.inbox.append(m)

    def send(self, msg: Msg) -> None:
        assert self.peer is not None, "the stub has not sent anything yet"
        self.sock.sendto(msg.pack(self.codec), self.peer)

    def flush(self) -> None:
        """Forget everything received so far (after reading what is pending)."""
        self._pump(0.0)
        self.inbox.clear()

    def recv(
        self, types: str | Sequence[str], timeout_s: float, cond: Cond | None = None
    ) -> Msg | None:
        """First unconsumed message of the given type(s) matching ``cond``, or None."""
        want = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + timeout_s
        if len(self.inbox) > _INBOX_MAX:
            del self.inbox[:-_INBOX_MAX]
        checked = 0
        while True:
            while checked < len(self.inbox):
                m = self.inbox[checked]
                if m.get_type() in want and (cond is None or cond(m)):
                    del self.inbox[checked]
                    return m
                checked += 1
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self._pump(min(remaining, 0.05))

    def expect(
        self,
        types: str | Sequence[str],
        timeout_s: float = 5.0,
        cond: Cond | None = None,
        what: str = "",
    ) -> Msg:
        m = self.recv(types, timeout_s, cond)
        assert m is not None, f"no {types} {what} within {timeout_s} s"
        return m

    def collect(self, duration_s: float) -> list[Msg]:
        """Everything received during ``duration_s`` (inbox emptied first)."""
        self.flush()
        deadline = time.monotonic() + duration_s
        while (remaining := deadline - time.monotonic()) > 0:
            self._pump(remaining)
        out = list(self.inbox)
        self.inbox.clear()
        return out

    def collect_vehicle_s(self, vehicle_s: float, timeout_s: float = 30.0) -> list[Msg]:
        """Everything received while the vehicle's clock advanced ``vehicle_s`` seconds.

        The window is vehicle time — ``time_boot_ms`` of its messages (GLOBAL_POSITION_INT,
        ATTITUDE), from the first one received after the call (inbox emptied first) — so
        rates and distances come out the same whatever speed-up the stub achieves on a
        busy machine (it runs slower when starved). Needs one of those streams on.
        """
        self.flush()
        deadline = time.monotonic() + timeout_s
        out: list[Msg] = []
        t0: float | None = None
        while time.monotonic() < deadline:
            self._pump(0.05)
            pending, self.inbox = self.inbox, []
            for m in pending:
                boot = getattr(m, "time_boot_ms", None)
                if boot is not None:
                    if t0 is None:
                        t0 = boot / 1000.0
                    elif boot / 1000.0 >= t0 + vehicle_s:
                        return out
                if t0 is not None:
                    out.append(m)
        raise AssertionError(
            f"the vehicle clock did not advance {vehicle_s} s within {timeout_s} s of wall time"
        )

    def wait_heartbeat(self, timeout_s: float = 30.0) -> Msg:
        return self.expect("HEARTBEAT", timeout_s, what="from the stub")

    # -- commands -------------------------------------------------------------------------------
    def command(self, cmd: int, *params: float, timeout_s: float = 1.0, tries: int = 3) -> int:
        """COMMAND_LONG, re-sent (confirmation + 1) like a GCS does when no ACK comes."""
        p = [*params, *([0.0] * (7 - len(params)))]
        for confirmation in range(tries):
            self.send(mavlink.MAVLink_command_long_message(*self.target, cmd, confirmation, *p))
            ack = self.recv("COMMAND_ACK", timeout_s, cond=lambda m: int(m.command) == cmd)
            if ack is not None:
                return int(ack.result)
        raise AssertionError(f"no COMMAND_ACK for command {cmd} after {tries} tries")

    def command_int(
        self,
        cmd: int,
        frame: int,
        p1: float = 0,
        p2: float = 0,
        p3: float = 0,
        p4: float = 0,
        x: int = 0,
        y: int = 0,
        z: float = 0,
        timeout_s: float = 3.0,
    ) -> int:
        self.send(
            mavlink.MAVLink_command_int_message(
                *self.target, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z
            )
        )
        ack = self.expect(
            "COMMAND_ACK",
            timeout_s,
            cond=lambda m: int(m.command) == cmd,
            what=f"for COMMAND_INT {cmd}",
        )
        return int(ack.result)

    # -- mission protocol ------------------------------------------------------------------------
    def upload(self, items: Sequence[Item], mission_type: int = 0, timeout_s: float = 5.0) -> int:
        """Full upload loop; answers MISSION_REQUEST_INT and MISSION_REQUEST. Returns ACK type.

        Requests and ACKs already received belong to an earlier transfer (a slow stub
        re-requests and re-acknowledges): they are dropped first, not answered."""
        self._drop_mission_traffic()
        self.send(mavlink.MAVLink_mission_count_message(*self.target, len(items), mission_type))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.recv(
                ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                0.5,
                cond=lambda m: int(m.mission_type) == mission_type,
            )
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            self.send(items[int(m.seq)].message(self.target))
        raise AssertionError(f"upload of {len(items)} items not acknowledged within {timeout_s} s")

    def _drop_mission_traffic(self) -> None:
        self._pump(0.0)
        kinds = {"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_COUNT",
                 "MISSION_ITEM_INT"}
        self.inbox = [m for m in self.inbox if m.get_type() not in kinds]

    def download(self, mission_type: int = 0, timeout_s: float = 5.0) -> list[Item]:
        self._drop_mission_traffic()
        self.send(mavlink.MAVLink_mission_request_list_message(*self.target, mission_type))
        count = self.expect(
            "MISSION_COUNT", timeout_s, cond=lambda m: int(m.mission_type) == mission_type
        )
        out = []
        for seq in range(int(count.count)):
            self.send(mavlink.MAVLink_mission_request_int_message(*self.target, seq, mission_type))
            m = self.expect("MISSION_ITEM_INT", timeout_s, cond=lambda m, s=seq: int(m.seq) == s)
            out.append(Item.from_message(m))
        self.send(mavlink.MAVLink_mission_ack_message(*self.target, 0, mission_type))
        return out

    def clear(self, mission_type: int = 0, tries: int = 3) -> int:
        """MISSION_CLEAR_ALL, re-sent (as a GCS does) when no ACK comes within 3 s."""
        self._drop_mission_traffic()
        for _ in range(tries):
            self.send(mavlink.MAVLink_mission_clear_all_message(*self.target, mission_type))
            ack = self.recv("MISSION_ACK", 3.0, cond=lambda m: int(m.mission_type) == mission_type)
            if ack is not None:
                return int(ack.type)
        raise AssertionError(f"no MISSION_ACK for MISSION_CLEAR_ALL after {tries} tries")

    def set_message_interval(self, msg_id: int, hz: float) -> int:
        return self.command(511, msg_id, 1e6 / hz if hz > 0 else -1)
