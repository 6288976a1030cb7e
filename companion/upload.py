"""The MAVLink mission protocol, client side: upload, download, verify, set current.

Two pure state machines — :class:`UploadMachine` and :class:`DownloadMachine` — hold the
protocol. They take typed messages (:mod:`companion.messages`) and the caller's clock and
return the messages to send; timeouts are driven by the caller (:attr:`deadline_s`,
:meth:`on_timeout`). No sockets, no asyncio: they are tested message by message.
:class:`MissionClient` drives them over a :class:`~companion.link.Link`.

Protocol (mavlink devguide "Mission Protocol", INTEROP §1, §6):

- Upload: MISSION_COUNT → the vehicle requests each item with MISSION_REQUEST_INT *or*
  the deprecated MISSION_REQUEST (ArduPilot) → we answer MISSION_ITEM_INT → MISSION_ACK.
  Requests and ACKs for another target (e.g. QGC) or another mission type are ignored.
- Timeouts: 1.5 s waiting for the first request and for the final ACK, 0.25 s waiting for
  the next request, at most 5 retries of the last message per step; any valid request
  resets the retry count (the vehicle drives the transfer; it re-requests on its own, and
  gives up itself after 5 s (PX4) or 8 s (ArduPilot)). These are vehicle seconds, as the
  vehicle's timers are: against a SITL running faster than real time they are divided by
  its measured time scale, down to 0.25 s / 0.1 s of wall time (:class:`TransferTiming`);
  otherwise a lost final ACK at x20 is answered 30 vehicle seconds late, after the vehicle
  has forgotten the transfer.
- MISSION_ACK results: ACCEPTED ends the upload once every item has been sent;
  DENIED (another partner is transferring, e.g. QGC downloading on connect) is retried
  after 0.5, 1, 2, 4 s by restarting with MISSION_COUNT; INVALID_SEQUENCE is not fatal
  (ArduPilot sends it for a duplicate item and re-requests the one it wants); every other
  code fails the upload with its MAV_MISSION_RESULT named.
- Download: MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT(i) →
  MISSION_ITEM_INT(i) … → our final MISSION_ACK(ACCEPTED).
- Giving up after the retries, the client cancels the transfer (MISSION_ACK
  OPERATION_CANCELLED, as the devguide says: "cancel and go idle"; PX4 drops the upload).
- A lost final ACK: when every item was sent but no ACCEPTED was seen (the ACK and its
  repeats were lost, or the vehicle, already done, answers a re-sent last item with an
  error), the outcome is unknown and :class:`UploadUnconfirmed` is raised;
  :func:`replace_mission` then reads the mission back and counts the upload as accepted
  when the vehicle holds exactly the new items.

Never half-written (INTEROP §1.10, §6 items 7 and 11): :func:`replace_mission` validates
every item before MISSION_COUNT is sent and never clears first. PX4 (and MAVSDK) switch
to a new mission only after its last item, so a failed upload leaves the old one
active. ArduPilot writes items as they arrive; a failed upload there can leave a mix, so
before uploading :func:`replace_mission` downloads the current list (or takes the caller's
``previous``) and, if the upload fails, re-uploads that previous list at once (ArduPilot
restarts an upload when the same partner sends MISSION_COUNT again). If that restore also
fails the error says so: the vehicle's mission must then be treated as unknown.
"""

from __future__ import annotations

import abc
import asyncio
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

from companion import messages as m
from companion.commands import command_long
from companion.errors import LinkError, LinkTimeoutError, MissionUploadError
from companion.link import Link
from companion.messages import Flavour, MissionItem, MissionResult, MissionType
from companion.mission_items import item_mismatches, validate_items
from companion.readback import Storage, storage_for

__all__ = [
    "CancelledTransfer",
    "DownloadMachine",
    "DownloadResult",
    "MissionClient",
    "ReplaceReport",
    "TransferTiming",
    "UploadMachine",
    "UploadResult",
    "UploadUnconfirmed",
    "replace_mission",
]

log = logging.getLogger(__name__)

_TYPE_NAME = {0: "mission", 1: "fence", 2: "rally"}


def _type_name(mission_type: int) -> str:
    return _TYPE_NAME.get(mission_type, f"mission type {mission_type}")


class UploadUnconfirmed(MissionUploadError):
    """Every item was sent but the vehicle's MISSION_ACK(ACCEPTED) was not seen.

    The vehicle may hold the new mission or the old one (never a mix on an atomic
    autopilot); read it back to know (:func:`replace_mission` does).
    """


@dataclass(frozen=True, slots=True)
class TransferTiming:
    """Timeouts and retries (defaults: the devguide's and QGroundControl's).

    With ``vehicle_time`` (the default) the timeouts are *vehicle* seconds, as the
    vehicle's own protocol timers are: :meth:`at_scale` divides them by the vehicle's
    time scale (a SITL's speed-up, :meth:`~companion.link.Link.vehicle_time_scale`), never
    below the ``min_*`` wall-clock floors (what a round trip on a busy machine takes), and
    never above the spec values. At x1 — a real vehicle — they are the spec values.
    """

    ack_timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    max_retries: int = 5
    denied_backoff_s: tuple[float, ...] = (0.5, 1.0, 2.0, 4.0)
    vehicle_time: bool = True
    min_ack_timeout_s: float = 0.25
    min_item_timeout_s: float = 0.1

    def at_scale(self, scale: float | None) -> TransferTiming:
        """The wall-clock timing for a vehicle whose clock runs ``scale`` times ours.

        >>> t = TransferTiming().at_scale(20.0)
        >>> t.ack_timeout_s, t.item_timeout_s, t.denied_backoff_s
        (0.25, 0.1, (0.25, 0.25, 0.25, 0.25))
        >>> TransferTiming().at_scale(None) == TransferTiming().at_scale(0.5) == TransferTiming()
        True
        """
        if not self.vehicle_time or scale is None or not scale > 1.0:
            return self
        return replace(
            self,
            ack_timeout_s=min(self.ack_timeout_s,
                              max(self.ack_timeout_s / scale, self.min_ack_timeout_s)),
            item_timeout_s=min(self.item_timeout_s,
                               max(self.item_timeout_s / scale, self.min_item_timeout_s)),
            denied_backoff_s=tuple(min(b, max(b / scale, self.min_ack_timeout_s))
                                   for b in self.denied_backoff_s))


class _Phase(Enum):
    START = "start"
    WAIT_FIRST = "wait_first"
    SENDING = "sending"
    BACKOFF = "backoff"
    DONE = "done"
    FAILED = "failed"


class _Machine(abc.ABC):
    """What the two machines share: addressing, deadline, retry and DENIED bookkeeping."""

    def __init__(self, *, mission_type: int, target: tuple[int, int], own: tuple[int, int],
                 timing: TransferTiming) -> None:
        self.mission_type = mission_type
        self.target_system, self.target_component = target
        self.own_system, self.own_component = own
        self.timing = timing
        self.phase = _Phase.START
        self.deadline_s: float | None = None
        self.error: MissionUploadError | None = None
        self.retries = 0
        self.resends = 0
        self.denied = 0
        self.ignored = 0
        self._last: m.Message | None = None
        self._timeout_s = timing.ack_timeout_s

    @property
    def finished(self) -> bool:
        """True once the transfer succeeded or failed."""
        return self.phase in (_Phase.DONE, _Phase.FAILED)

    @property
    def succeeded(self) -> bool:
        """True once the transfer completed."""
        return self.phase is _Phase.DONE

    def _for_us(self, target_system: int, target_component: int, mission_type: int) -> bool:
        ok = (target_system in (self.own_system, 0)
              and target_component in (self.own_component, 0)
              and mission_type == self.mission_type)
        if not ok:
            self.ignored += 1
        return ok

    def _send(self, msg: m.Message, now_s: float, timeout_s: float) -> list[m.Message]:
        self._last = msg
        self._timeout_s = timeout_s
        self.deadline_s = now_s + timeout_s
        return [msg]

    def _fail(self, message: str, *, result: int | None, step: str) -> list[m.Message]:
        self.phase = _Phase.FAILED
        self.deadline_s = None
        self.error = MissionUploadError(message, result=result, step=step)
        return []

    def _done(self) -> None:
        self.phase = _Phase.DONE
        self.deadline_s = None

    @abc.abstractmethod
    def _awaited(self) -> str:
        """What the machine waits for now (named in timeout messages)."""

    @abc.abstractmethod
    def _restart(self, now_s: float) -> list[m.Message]:
        """The messages that start the transfer (again, after a DENIED back-off)."""

    @abc.abstractmethod
    def _step(self) -> str:
        """The current step (named in error reports)."""

    def _busy(self, code: int) -> bool:
        """Whether ``code`` asks for the back-off (:meth:`_on_busy`) rather than a failure."""
        return code == MissionResult.DENIED or (
            code == MissionResult.ERROR and self.phase is _Phase.WAIT_FIRST)

    def _on_busy(self, now_s: float, what: str, code: int) -> list[m.Message]:
        """Back off and start again: DENIED (ArduPilot: another partner's transfer) at any
        step, or MAV_MISSION_ERROR as the answer to the opening message.

        PX4 answers a MISSION_COUNT or MISSION_REQUEST_LIST with MAV_MISSION_ERROR while it
        is busy with a transfer ("IGN MISSION_COUNT: Busy"), a ground station's download of
        its mission included; and an ERROR that arrives before the vehicle asked for
        anything may be its late answer to a stray frame of an earlier transfer (seen in a
        loaded CI run, after a flood had cost a transfer its replies). Neither says the
        transfer itself is wrong, so both get the back-off before the failure is reported.
        """
        self.denied += 1
        if self.denied > len(self.timing.denied_backoff_s):
            if code == MissionResult.DENIED:
                reason = (f"denied {self.denied} times: the vehicle is busy with another "
                          f"partner's transfer ({MissionResult.DENIED.describe()})")
            else:
                reason = (f"refused at {self._step()} {self.denied} times: "
                          f"{MissionResult.describe_code(code)}")
            return self._fail(f"{what} {reason}", result=code, step=self._step())
        wait_s = self.timing.denied_backoff_s[self.denied - 1]
        log.info("%s refused (%s: a transfer in progress?); retrying in %.1f s", what,
                 MissionResult.describe_code(code), wait_s)
        self.phase = _Phase.BACKOFF
        self.deadline_s = now_s + wait_s
        return []

    def on_timeout(self, now_s: float) -> list[m.Message]:
        """The deadline passed: resend the last message, or fail after the retries."""
        if self.finished:
            return []
        if self.phase is _Phase.BACKOFF:
            self.retries = 0
            return self._restart(now_s)
        self.retries += 1
        if self.retries > self.timing.max_retries or self._last is None:
            waited = self._timeout_s * (self.timing.max_retries + 1)
            return self._fail(
                f"no {self._awaited()} within {waited:.2f} s "
                f"({self.timing.max_retries} retries)",
                result=None, step=self._step())
        self.resends += 1
        log.debug("timeout waiting for %s; resending (retry %d)", self._awaited(), self.retries)
        return self._send(self._last, now_s, self._timeout_s)


class UploadMachine(_Machine):
    """Upload ``items`` (already numbered 0..n-1 as the vehicle stores them).

    >>> items = [MissionItem(seq=0, frame=3, command=16, x=470000000, y=80000000, z=50.0)]
    >>> up = UploadMachine(items, target=(1, 1), own=(1, 191))
    >>> [type(x).__name__ for x in up.start(0.0)]
    ['MissionCount']
    >>> [type(x).__name__ for x in up.on_message(m.MissionRequest(1, 191, 0), 0.01)]
    ['MissionItemInt']
    >>> up.on_message(m.MissionAck(1, 191, 0), 0.02), up.succeeded
    ([], True)
    """

    def __init__(self, items: Sequence[MissionItem], *, target: tuple[int, int],
                 own: tuple[int, int], mission_type: int = MissionType.MISSION,
                 timing: TransferTiming = TransferTiming()) -> None:
        super().__init__(mission_type=mission_type, target=target, own=own, timing=timing)
        self.items = tuple(items)
        self.highest_sent = -1
        self.last_sent = -1
        self.opaque_id = 0
        self.requests = 0

    @property
    def all_sent(self) -> bool:
        """True once every item has been sent at least once."""
        return bool(self.items) and self.highest_sent == len(self.items) - 1

    def _count(self) -> m.MissionCount:
        return m.MissionCount(self.target_system, self.target_component, len(self.items),
                              self.mission_type, 0)

    def start(self, now_s: float) -> list[m.Message]:
        """Begin: MISSION_COUNT."""
        return self._restart(now_s)

    def _restart(self, now_s: float) -> list[m.Message]:
        self.phase = _Phase.WAIT_FIRST
        self.highest_sent = self.last_sent = -1
        return self._send(self._count(), now_s, self.timing.ack_timeout_s)

    def _awaited(self) -> str:
        kind = f"{_type_name(self.mission_type)} upload"
        if self.phase is _Phase.WAIT_FIRST:
            return f"MISSION_REQUEST(_INT) for seq 0 or MISSION_ACK after MISSION_COUNT " \
                   f"({len(self.items)} items, {kind})"
        if self.last_sent >= len(self.items) - 1:
            return f"MISSION_ACK after the last item (seq {self.last_sent}, {kind})"
        return f"MISSION_REQUEST(_INT) for seq {self.last_sent + 1} ({kind})"

    def _step(self) -> str:
        if self.last_sent < 0:
            return f"MISSION_COUNT ({len(self.items)} items)"
        item = self.items[self.last_sent]
        return f"item {item.seq} (command {item.command})"

    def on_message(self, msg: m.Message, now_s: float) -> list[m.Message]:
        """Handle one received message; returns what to send."""
        if self.finished or self.phase is _Phase.START:
            return []
        if isinstance(msg, m.MissionRequest | m.MissionRequestInt):
            if not self._for_us(msg.target_system, msg.target_component, msg.mission_type):
                return []
            if not 0 <= msg.seq < len(self.items):
                self.ignored += 1
                log.warning("vehicle requested seq %d of a %d-item upload; ignored",
                            msg.seq, len(self.items))
                return []
            self.requests += 1
            self.phase = _Phase.SENDING
            self.retries = 0
            self.last_sent = msg.seq
            self.highest_sent = max(self.highest_sent, msg.seq)
            last = msg.seq == len(self.items) - 1
            timeout = self.timing.ack_timeout_s if last else self.timing.item_timeout_s
            item = m.MissionItemInt.addressed(self.items[msg.seq], self.target_system,
                                              self.target_component)
            return self._send(item, now_s, timeout)
        if isinstance(msg, m.MissionAck):
            if not self._for_us(msg.target_system, msg.target_component, msg.mission_type):
                return []
            return self._on_ack(msg, now_s)
        return []

    def _on_ack(self, ack: m.MissionAck, now_s: float) -> list[m.Message]:
        code = ack.type
        what = f"{_type_name(self.mission_type)} upload"
        if code == MissionResult.ACCEPTED:
            if self.items and self.highest_sent < len(self.items) - 1:
                self.ignored += 1  # a stale ACK of an earlier transfer
                return []
            self.opaque_id = ack.opaque_id
            self._done()
            return []
        if self._busy(code):
            return self._on_busy(now_s, what, code)
        if code == MissionResult.INVALID_SEQUENCE and self.phase is _Phase.SENDING:
            log.debug("vehicle: %s; waiting for its next request", MissionResult(code).describe())
            return []
        return self._fail(f"vehicle rejected the {what} at {self._step()}: "
                          f"{MissionResult.describe_code(code)}", result=code, step=self._step())


class DownloadMachine(_Machine):
    """Download the vehicle's list of one mission type.

    >>> dl = DownloadMachine(target=(1, 1), own=(1, 191))
    >>> [type(x).__name__ for x in dl.start(0.0)]
    ['MissionRequestList']
    >>> [type(x).__name__ for x in dl.on_message(m.MissionCount(1, 191, 0), 0.01)]
    ['MissionAck']
    >>> dl.succeeded, dl.items
    (True, ())
    """

    def __init__(self, *, target: tuple[int, int], own: tuple[int, int],
                 mission_type: int = MissionType.MISSION,
                 timing: TransferTiming = TransferTiming()) -> None:
        super().__init__(mission_type=mission_type, target=target, own=own, timing=timing)
        self.count = -1
        self.opaque_id = 0
        self._items: list[MissionItem] = []

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The items received so far (all of them once :attr:`succeeded`)."""
        return tuple(self._items)

    def start(self, now_s: float) -> list[m.Message]:
        """Begin: MISSION_REQUEST_LIST."""
        return self._restart(now_s)

    def _restart(self, now_s: float) -> list[m.Message]:
        self.phase = _Phase.WAIT_FIRST
        self.count = -1
        self._items = []
        return self._send(m.MissionRequestList(self.target_system, self.target_component,
                                               self.mission_type), now_s,
                          self.timing.ack_timeout_s)

    def _awaited(self) -> str:
        kind = f"{_type_name(self.mission_type)} download"
        if self.phase is _Phase.WAIT_FIRST:
            return f"MISSION_COUNT after MISSION_REQUEST_LIST ({kind})"
        return f"MISSION_ITEM_INT seq {len(self._items)} of {self.count} ({kind})"

    def _step(self) -> str:
        if self.count < 0:
            return "MISSION_REQUEST_LIST"
        return f"request of item {len(self._items)}"

    def _request_next(self, now_s: float) -> list[m.Message]:
        seq = len(self._items)
        if seq >= self.count:
            self._done()
            return [m.MissionAck(self.target_system, self.target_component,
                                 MissionResult.ACCEPTED, self.mission_type)]
        return self._send(m.MissionRequestInt(self.target_system, self.target_component, seq,
                                              self.mission_type), now_s,
                          self.timing.item_timeout_s)

    def on_message(self, msg: m.Message, now_s: float) -> list[m.Message]:
        """Handle one received message; returns what to send."""
        if self.finished or self.phase is _Phase.START:
            return []
        if isinstance(msg, m.MissionCount):
            if not self._for_us(msg.target_system, msg.target_component, msg.mission_type):
                return []
            if self.phase is not _Phase.WAIT_FIRST:
                self.ignored += 1  # a duplicate answer to a resent REQUEST_LIST
                return []
            self.phase = _Phase.SENDING
            self.count = msg.count
            self.opaque_id = msg.opaque_id
            self.retries = 0
            return self._request_next(now_s)
        if isinstance(msg, m.MissionItemInt):
            if not self._for_us(msg.target_system, msg.target_component, msg.mission_type):
                return []
            if self.phase is not _Phase.SENDING or msg.seq != len(self._items):
                self.ignored += 1
                return []
            self._items.append(msg.item())
            self.retries = 0
            return self._request_next(now_s)
        if isinstance(msg, m.MissionAck):
            if not self._for_us(msg.target_system, msg.target_component, msg.mission_type):
                return []
            what = f"{_type_name(self.mission_type)} download"
            if self._busy(msg.type):
                return self._on_busy(now_s, what, msg.type)
            if msg.type == MissionResult.ACCEPTED:
                self.ignored += 1
                return []
            return self._fail(f"vehicle aborted the {what} at {self._step()}: "
                              f"{MissionResult.describe_code(msg.type)}", result=msg.type,
                              step=self._step())
        return []


# -- async driver ----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class UploadResult:
    """An accepted upload: item count, wall time, MISSION_ACK.opaque_id (0 = unsupported)."""

    mission_type: int
    count: int
    duration_s: float
    opaque_id: int
    resends: int
    denied: int


@dataclass(frozen=True, slots=True)
class DownloadResult:
    """A completed download (items as the vehicle numbers them, home included)."""

    mission_type: int
    items: tuple[MissionItem, ...]
    duration_s: float
    opaque_id: int
    resends: int


@dataclass(frozen=True, slots=True)
class CancelledTransfer:
    """A transfer cut short by a cancellation: its mission type, and whether it was an
    upload (the vehicle's list may then be the old one, or on a non-atomic autopilot a
    mix)."""

    mission_type: int
    upload: bool


_MISSION_MESSAGES = (m.MissionRequest, m.MissionRequestInt, m.MissionAck, m.MissionCount,
                     m.MissionItemInt)


class MissionClient:
    """Mission transfers with one vehicle over a link (after ``link.wait_vehicle``).

    Transfers are serialised (an asyncio lock): a download started while an upload runs
    waits for it. Telemetry subscriptions on the same link are unaffected.
    """

    def __init__(self, link: Link, *, timing: TransferTiming = TransferTiming()) -> None:
        self.link = link
        self.timing = timing
        vehicle = link.vehicle
        if vehicle is None:
            raise LinkError(f"no vehicle identified on {link.url} yet (call wait_vehicle)")
        self.vehicle = vehicle
        self._target = (vehicle.system_id, vehicle.component_id)
        self._own = (link.config.system_id, link.config.component_id)
        # one transfer at a time: two machines on one link would answer each other's traffic
        self._lock = asyncio.Lock()
        #: the transfer a cancellation (Ctrl-C) cut short, if any
        self.cancelled: CancelledTransfer | None = None

    @property
    def flavour(self) -> Flavour:
        """The vehicle's conventions."""
        return self.vehicle.flavour

    @property
    def storage(self) -> Storage:
        """What the vehicle's mission storage keeps of an item (read-back comparison)."""
        return storage_for(self.vehicle.flavour, self.vehicle.mav_type)

    async def _drive(self, machine: UploadMachine | DownloadMachine) -> None:
        async with self._lock:
            await self._drive_locked(machine)

    async def _drive_locked(self, machine: UploadMachine | DownloadMachine) -> None:
        link = self.link
        timed_out = False
        with link.subscribe(*_MISSION_MESSAGES, source=self._target) as sub:
            for out in machine.start(link.now_s()):
                link.send(out)
            try:
                while not machine.finished:
                    assert machine.deadline_s is not None
                    try:
                        packet = await sub.get(machine.deadline_s - link.now_s())
                    except TimeoutError:
                        outgoing = machine.on_timeout(link.now_s())
                        timed_out = True
                    else:
                        outgoing = machine.on_message(packet.message, packet.time_s)
                        timed_out = False
                    for out in outgoing:
                        link.send(out)
            except asyncio.CancelledError:
                self._cancel(machine)
                raise
        if machine.error is None:
            return
        err = machine.error
        if timed_out and isinstance(machine, UploadMachine) and link.is_open:
            # devguide "Timeouts and Retries": after the retries, cancel and go idle
            link.send(m.MissionAck(self._target[0], self._target[1],
                                   MissionResult.OPERATION_CANCELLED, machine.mission_type))
        if isinstance(machine, UploadMachine) and machine.all_sent and \
                err.result != MissionResult.DENIED:
            raise UploadUnconfirmed(
                f"{err}{link.silence_note()} — every item was sent, so the vehicle may have "
                f"accepted the {_type_name(machine.mission_type)} (lost MISSION_ACK)",
                result=err.result, step=err.step)
        raise MissionUploadError(f"{err}{link.silence_note()}", result=err.result,
                                 step=err.step)

    def _cancel(self, machine: UploadMachine | DownloadMachine) -> None:
        """The caller was cancelled (Ctrl-C) mid-transfer: tell the vehicle, per the mission
        protocol (MISSION_ACK with MAV_MISSION_OPERATION_CANCELLED), so it stops waiting at
        once instead of at its own timeout, and remember what was cut short."""
        if machine.finished:
            return
        self.cancelled = CancelledTransfer(machine.mission_type,
                                           isinstance(machine, UploadMachine))
        if self.link.is_open:
            self.link.send(m.MissionAck(self._target[0], self._target[1],
                                        MissionResult.OPERATION_CANCELLED,
                                        machine.mission_type))
        log.info("%s %s cancelled (MISSION_ACK OPERATION_CANCELLED sent)",
                 _type_name(machine.mission_type),
                 "upload" if isinstance(machine, UploadMachine) else "download")

    def _timing(self) -> TransferTiming:
        """This transfer's timeouts: vehicle time at the vehicle's current time scale."""
        timing = self.timing.at_scale(self.link.vehicle_time_scale())
        if timing is not self.timing:
            log.debug("vehicle clock x%.1f: ACK timeout %.2f s, item timeout %.2f s",
                      self.link.vehicle_time_scale() or 1.0, timing.ack_timeout_s,
                      timing.item_timeout_s)
        return timing

    async def upload(self, items: Sequence[MissionItem], *,
                     mission_type: int = MissionType.MISSION) -> UploadResult:
        """Upload the items as numbered for the vehicle (see :func:`replace_mission`)."""
        started = time.perf_counter()
        machine = UploadMachine(items, target=self._target, own=self._own,
                                mission_type=mission_type, timing=self._timing())
        await self._drive(machine)
        result = UploadResult(mission_type, len(items), time.perf_counter() - started,
                              machine.opaque_id, machine.resends, machine.denied)
        log.info("%s upload accepted: %d items in %.3f s (%d resends)",
                 _type_name(mission_type), result.count, result.duration_s, result.resends)
        return result

    async def download(self, *, mission_type: int = MissionType.MISSION) -> DownloadResult:
        """Download the vehicle's list of ``mission_type``."""
        started = time.perf_counter()
        machine = DownloadMachine(target=self._target, own=self._own,
                                  mission_type=mission_type, timing=self._timing())
        await self._drive(machine)
        return DownloadResult(mission_type, machine.items, time.perf_counter() - started,
                              machine.opaque_id, machine.resends)

    async def set_current(self, seq: int, *, timeout_s: float = 1.5, retries: int = 3,
                          confirm: bool = True) -> None:
        """Make vehicle item ``seq`` the current one (ArduPilot numbering includes home).

        Sends MAV_CMD_DO_SET_MISSION_CURRENT (224) and waits for its COMMAND_ACK; falls
        back to MISSION_SET_CURRENT when the command is unsupported. With ``confirm``,
        waits until MISSION_CURRENT reports ``seq`` (the vehicle streams it ~1 Hz and on
        change; request the stream first). After an in-flight re-upload ArduPilot needs
        this to leave its cached item (INTEROP §7).
        """
        link = self.link
        with link.subscribe(m.MissionCurrent, source=self._target) as current:
            ack = await command_long(link, m.MavCmd.DO_SET_MISSION_CURRENT, float(seq),
                                     timeout_s=timeout_s, retries=retries,
                                     what=f"DO_SET_MISSION_CURRENT({seq})")
            if ack.result == m.MavResult.UNSUPPORTED:
                log.info("DO_SET_MISSION_CURRENT unsupported; sending MISSION_SET_CURRENT")
                link.send(m.MissionSetCurrent(*self._target, seq))
            elif ack.result != m.MavResult.ACCEPTED:
                raise MissionUploadError(
                    f"vehicle refused DO_SET_MISSION_CURRENT({seq}): "
                    f"{m.MavResult.describe_code(ack.result)}", result=ack.result,
                    step="set current")
            if not confirm:
                return
            wait_s = max(timeout_s, 2.5)
            deadline = link.now_s() + wait_s
            while True:
                try:
                    packet = await current.get(deadline - link.now_s())
                except TimeoutError:
                    raise LinkTimeoutError(
                        f"no MISSION_CURRENT with seq {seq} on {link.url} within "
                        f"{wait_s:.1f} s after setting it{link.silence_note()}") from None
                msg = packet.message
                if isinstance(msg, m.MissionCurrent) and msg.seq == seq:
                    return


@dataclass(frozen=True, slots=True)
class ReplaceReport:
    """What :func:`replace_mission` did."""

    upload: UploadResult
    verified: bool
    verify_duration_s: float
    backup_count: int | None


async def replace_mission(client: MissionClient, items: Sequence[MissionItem], *,
                          mission_type: int = MissionType.MISSION,
                          previous: Sequence[MissionItem] | None = None,
                          verify: bool = True) -> ReplaceReport:
    """Validate, upload and verify ``items`` (numbered as the vehicle stores them).

    Validation runs before anything is sent. On an autopilot whose uploads are not atomic
    (ArduPilot) the current list is downloaded first unless ``previous`` is given (a
    companion re-planning in flight passes what it uploaded last), and re-uploaded if the
    new upload fails. With ``verify`` the list is downloaded after the ACK and compared
    item by item (:func:`~companion.mission_items.item_mismatches`; ArduPilot's seq 0 is
    home, which it overwrites, and is skipped). Raises
    :class:`~companion.errors.MissionUploadError` on any failure.
    """
    try:
        validate_items(items, mission_type=mission_type)
    except ValueError as exc:
        raise MissionUploadError(f"{_type_name(mission_type)} not uploaded: {exc}",
                                 step="validate") from exc
    backup: tuple[MissionItem, ...] | None = None
    if not client.flavour.atomic_upload:
        if previous is not None:
            backup = tuple(previous)
        else:
            backup = (await client.download(mission_type=mission_type)).items
    skip = 1 if (client.flavour.has_home_at_seq0 and mission_type == MissionType.MISSION) \
        else 0
    try:
        up = await client.upload(items, mission_type=mission_type)
    except UploadUnconfirmed as exc:
        up = await _confirm_by_readback(client, exc, items, skip, mission_type, backup)
    except MissionUploadError as exc:
        if backup is None:
            raise
        raise await _restore(client, exc, backup, mission_type) from exc
    verified, verify_s = False, 0.0
    if verify:
        try:
            got = await client.download(mission_type=mission_type)
        except MissionUploadError as exc:
            name = _type_name(mission_type)
            raise MissionUploadError(
                f"the vehicle accepted the {name} ({len(items)} items, MISSION_ACK received) "
                f"but reading it back to verify failed: {exc}", result=exc.result,
                step=f"verify ({exc.step})") from exc
        verify_s = got.duration_s
        problems = item_mismatches(items[skip:], got.items[skip:], storage=client.storage)
        if problems:
            shown = "; ".join(problems[:5])
            more = f" (and {len(problems) - 5} more)" if len(problems) > 5 else ""
            raise MissionUploadError(
                f"{_type_name(mission_type)} read back from the vehicle differs from the "
                f"upload: {shown}{more}", step="verify")
        verified = True
    return ReplaceReport(up, verified, verify_s, None if backup is None else len(backup))


async def _confirm_by_readback(client: MissionClient, exc: UploadUnconfirmed,
                               items: Sequence[MissionItem], skip: int, mission_type: int,
                               backup: tuple[MissionItem, ...] | None) -> UploadResult:
    """The final ACK was not seen: the read-back decides whether the upload took."""
    name = _type_name(mission_type)
    started = time.perf_counter()
    try:
        got = await client.download(mission_type=mission_type)
    except (MissionUploadError, LinkError) as again:
        raise MissionUploadError(
            f"{exc}; reading the {name} back to find out failed too ({again}) — the vehicle "
            f"holds either the previous {name} or the new one; download it before relying on "
            f"it", result=exc.result, step=exc.step) from again
    if len(got.items) == len(items) and not item_mismatches(
            items[skip:], got.items[skip:], storage=client.storage):
        log.warning("%s upload: final MISSION_ACK lost, but the vehicle holds the new %d items",
                    name, len(items))
        return UploadResult(mission_type, len(items), time.perf_counter() - started, 0, 0, 0)
    if backup is None:
        raise MissionUploadError(f"{exc}; the read-back shows the {name} was not replaced",
                                 result=exc.result, step=exc.step) from exc
    raise await _restore(client, exc, backup, mission_type) from exc


async def _restore(client: MissionClient, exc: MissionUploadError,
                   backup: tuple[MissionItem, ...], mission_type: int) -> MissionUploadError:
    name = _type_name(mission_type)
    log.warning("%s upload failed on a non-atomic autopilot; restoring the previous %d items",
                name, len(backup))
    try:
        await client.upload(backup, mission_type=mission_type)
    except (MissionUploadError, LinkError) as again:
        return MissionUploadError(
            f"{exc}; restoring the previous {name} ({len(backup)} items) failed too "
            f"({again}) — the vehicle's {name} may be incomplete: do not fly it in AUTO "
            f"before uploading a complete one", result=exc.result, step=exc.step)
    return MissionUploadError(f"{exc}; the previous {name} ({len(backup)} items) was "
                              f"restored", result=exc.result, step=exc.step)
