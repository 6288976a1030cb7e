"""Vehicle side of the MAVLink mission protocol, as a state machine without sockets.

:meth:`MissionProtocol.handle` takes one received message and returns the messages to
send; :meth:`MissionProtocol.tick` runs the timers (re-requests, upload timeout). Times are
simulated seconds; ``timeout_scale`` stretches the protocol timers (see ``--max-protocol-speedup``).

Upload (MISSION_COUNT -> MISSION_REQUEST_INT / MISSION_REQUEST -> MISSION_ITEM_INT ... ->
MISSION_ACK) is locked to the (sysid, compid) that sent MISSION_COUNT and is atomic: the
items are collected aside and the active plan is replaced only when the last one is in,
so an abandoned, failed or interleaved upload leaves the old plan in place. Duplicate items
are ignored and out-of-order ones dropped, the expected item being requested again (the
ArduPilot flavour first answers MISSION_ACK INVALID_SEQUENCE, as ArduPilot does). A second
MISSION_COUNT from the uploader restarts the upload on ArduPilot; PX4 asks for item 0 again
before it has it, and refuses (MISSION_ACK ERROR, the transfer going on) after.
Downloads are served from the active plan at any time (except that a MISSION_REQUEST_LIST
during an upload is refused, as both autopilots do).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Protocol

from sitl_stub.dialect import (
    SEVERITY_INFO,
    SEVERITY_WARNING,
    MavMessage,
    Outgoing,
    Peer,
    mavlink,
    statustext,
)
from sitl_stub.flavour import Flavour, FlavourTraits
from sitl_stub.mission_store import (
    GLOBAL_FRAMES,
    MAX_ITEMS,
    MissionItem,
    MissionResult,
    MissionStore,
    MissionType,
    validate_item,
    validate_plan,
)

__all__ = ["MissionProtocol", "VehicleView"]

log = logging.getLogger(__name__)

_PLAN_TYPES = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
_MISSION_PLANNER_COMPID = 190


class VehicleView(Protocol):
    """What the protocol needs to know about, and tell, the rest of the autopilot."""

    def mission_running(self) -> bool:
        """True while armed and flying the mission (ArduPilot refuses CLEAR_ALL then)."""

    def current_seq(self) -> int:
        """The current mission item (marked ``current = 1`` on a PX4 read-back)."""

    def plan_replaced(self, mission_type: MissionType, current_hint: int | None) -> None:
        """A plan was replaced; ``current_hint`` is the seq an upload flagged ``current = 1``."""


@dataclass(slots=True)
class _Upload:
    partner: Peer
    mission_type: MissionType
    count: int
    last_progress_s: float
    last_request_s: float
    items: list[MissionItem] = field(default_factory=list)

    @property
    def next_seq(self) -> int:
        return len(self.items)


@dataclass(frozen=True, slots=True)
class _Completed:
    partner: Peer
    mission_type: MissionType
    last_seq: int
    time_s: float


def item_from_message(msg: MavMessage) -> MissionItem:
    """A MISSION_ITEM_INT or (float) MISSION_ITEM as a :class:`MissionItem`."""
    frame = int(msg.frame)
    if msg.get_type() == "MISSION_ITEM" and frame in GLOBAL_FRAMES:
        x, y = round(float(msg.x) * 1e7), round(float(msg.y) * 1e7)
    else:
        x, y = round(float(msg.x)), round(float(msg.y))
    return MissionItem(
        seq=int(msg.seq),
        frame=frame,
        command=int(msg.command),
        current=int(msg.current),
        autocontinue=int(msg.autocontinue),
        param1=float(msg.param1),
        param2=float(msg.param2),
        param3=float(msg.param3),
        param4=float(msg.param4),
        x=x,
        y=y,
        z=float(msg.z),
        mission_type=int(getattr(msg, "mission_type", 0)),
    )


class MissionProtocol:
    """Mission, fence and rally transfers for one vehicle."""

    def __init__(
        self,
        traits: FlavourTraits,
        store: MissionStore,
        vehicle: VehicleView,
        *,
        sysid: int,
        compid: int,
        timeout_scale: float = 1.0,
    ) -> None:
        self._traits = traits
        self._store = store
        self._vehicle = vehicle
        self._sysid = sysid
        self._compid = compid
        self._retry_s = traits.item_retry_s * timeout_scale
        self._timeout_s = traits.transfer_timeout_s * timeout_scale
        self._upload: _Upload | None = None
        self._completed: _Completed | None = None

    @property
    def uploading(self) -> bool:
        """True while an upload is in progress."""
        return self._upload is not None

    # -- entry points ---------------------------------------------------------------------
    def handle(self, msg: MavMessage, peer: Peer, now_s: float) -> list[Outgoing]:
        """Process one mission-protocol message; returns what to send."""
        if not self._for_us(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            return self._on_count(msg, peer, now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._on_item(msg, peer, now_s)
        if kind == "MISSION_REQUEST_LIST":
            return self._on_request_list(msg, peer)
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            return self._on_request(msg, peer)
        if kind == "MISSION_ACK":
            return self._on_ack(msg, peer)
        if kind == "MISSION_CLEAR_ALL":
            return self._on_clear(msg, peer)
        if kind in ("MISSION_WRITE_PARTIAL_LIST", "MISSION_REQUEST_PARTIAL_LIST"):
            # not simulated; PX4 ignores them, ArduPilot (which has partial writes) is
            # answered UNSUPPORTED rather than left waiting
            if self._traits.home_at_seq0:
                return [
                    self._ack(peer, MissionResult.UNSUPPORTED, int(getattr(msg, "mission_type", 0)))
                ]
            return []
        return []

    def tick(self, now_s: float) -> list[Outgoing]:
        """Run the upload timers: re-request the expected item, or give the upload up."""
        up = self._upload
        if up is None:
            return []
        if now_s - up.last_progress_s >= self._timeout_s:
            log.info(
                "mission upload from %d/%d timed out at item %d of %d",
                up.partner.sysid,
                up.partner.compid,
                up.next_seq,
                up.count,
            )
            self._upload = None
            text = "Mission upload timeout" if self._traits.home_at_seq0 else "Operation timeout"
            return [
                self._ack(up.partner, MissionResult.OPERATION_CANCELLED, up.mission_type),
                Outgoing(statustext(SEVERITY_WARNING, text)),
            ]
        if now_s - up.last_request_s >= self._retry_s:
            up.last_request_s = now_s
            log.debug("re-requesting item %d", up.next_seq)
            return [self._request(up)]
        return []

    # -- upload ---------------------------------------------------------------------------
    def _on_count(self, msg: MavMessage, peer: Peer, now_s: float) -> list[Outgoing]:
        mt = _plan_type(getattr(msg, "mission_type", 0))
        if mt is None:
            return [self._ack(peer, MissionResult.UNSUPPORTED, int(msg.mission_type))]
        up = self._upload
        if up is not None and not up.partner.same_partner(peer):
            log.info(
                "MISSION_COUNT from %d/%d refused: upload from %d/%d in progress",
                peer.sysid,
                peer.compid,
                up.partner.sysid,
                up.partner.compid,
            )
            return [self._ack(peer, MissionResult(self._traits.busy_result), mt)]
        if up is not None and self._traits.flavour is Flavour.PX4:
            # PX4 (MavlinkMissionManager::handle_mission_count, state GETLIST): the same
            # partner's MISSION_COUNT before item 0 only asks for item 0 again (the count of
            # the transfer stays); after it, MISSION_ACK ERROR and the transfer goes on.
            # ArduPilot restarts the upload for the same partner (handle_mission_count).
            up.last_progress_s = now_s
            if up.next_seq == 0:
                return [self._request(up)]
            log.info("MISSION_COUNT from %d/%d refused: already receiving seq %d",
                     peer.sysid, peer.compid, up.next_seq)
            return [Outgoing(statustext(SEVERITY_WARNING, "WPM: REJ. CMD: Busy")),
                    self._ack(peer, MissionResult.ERROR, mt)]
        count = int(msg.count)
        if count > MAX_ITEMS[mt]:
            self._upload = None
            return [
                self._ack(peer, MissionResult.NO_SPACE, mt),
                Outgoing(statustext(SEVERITY_WARNING, f"Only {MAX_ITEMS[mt]} items are supported")),
            ]
        if count == 0:
            self._upload = None
            self._store.clear(mt)
            self._vehicle.plan_replaced(mt, None)
            log.info("%s cleared by a 0-item upload", mt.name)
            return [self._ack(peer, MissionResult.ACCEPTED, mt)]
        self._upload = _Upload(peer, mt, count, last_progress_s=now_s, last_request_s=now_s)
        log.debug("upload of %d %s items from %d/%d", count, mt.name, peer.sysid, peer.compid)
        return [self._request(self._upload)]

    def _on_item(self, msg: MavMessage, peer: Peer, now_s: float) -> list[Outgoing]:
        item = item_from_message(msg)
        up = self._upload
        if up is None or not up.partner.same_partner(peer):
            if up is not None:
                return [self._ack(peer, MissionResult(self._traits.busy_result), item.mission_type)]
            done = self._completed
            if (
                done is not None
                and done.partner.same_partner(peer)
                and done.mission_type == item.mission_type
                and done.last_seq == item.seq
                and now_s - done.time_s < self._timeout_s
            ):
                # the uploader missed our final ACK and re-sent the last item
                return [self._ack(peer, MissionResult.ACCEPTED, done.mission_type)]
            return [self._ack(peer, MissionResult.ERROR, item.mission_type)]
        if item.mission_type != up.mission_type:
            return self._item_error(up, MissionResult.ERROR)
        if item.seq != up.next_seq:
            out: list[Outgoing] = []
            if item.seq > up.next_seq and self._traits.ack_out_of_order:
                out.append(self._ack(peer, MissionResult.INVALID_SEQUENCE, up.mission_type))
            log.debug("item %d out of sequence (expected %d)", item.seq, up.next_seq)
            up.last_request_s = now_s
            out.append(self._request(up))
            return out
        result = validate_item(item, up.mission_type, self._traits)
        if result is not MissionResult.ACCEPTED:
            log.info(
                "item %d (command %d, frame %d) rejected: %s",
                item.seq,
                item.command,
                item.frame,
                result.name,
            )
            return self._item_error(up, result)
        up.items.append(item)
        up.last_progress_s = now_s
        if up.next_seq < up.count:
            up.last_request_s = now_s
            return [self._request(up)]
        return self._commit(up, now_s)

    def _item_error(self, up: _Upload, result: MissionResult) -> list[Outgoing]:
        if self._traits.error_ends_upload:
            self._upload = None
        return [self._ack(up.partner, result, up.mission_type)]

    def _commit(self, up: _Upload, now_s: float) -> list[Outgoing]:
        self._upload = None
        result = validate_plan(up.items, up.mission_type)
        if result is not MissionResult.ACCEPTED:
            return [self._ack(up.partner, result, up.mission_type)]
        hint: int | None = None
        if not self._traits.home_at_seq0:
            flagged = [it.seq for it in up.items if it.current == 1]
            hint = flagged[0] if flagged else None
        self._store.replace(up.mission_type, up.items)
        self._completed = _Completed(up.partner, up.mission_type, up.count - 1, now_s)
        log.info(
            "%s of %d items accepted from %d/%d",
            up.mission_type.name,
            up.count,
            up.partner.sysid,
            up.partner.compid,
        )
        self._vehicle.plan_replaced(up.mission_type, hint)
        out = [self._ack(up.partner, MissionResult.ACCEPTED, up.mission_type)]
        if self._traits.home_at_seq0 and up.mission_type is MissionType.MISSION:
            out.append(Outgoing(statustext(SEVERITY_INFO, "Flight plan received")))
        return out

    # -- download -------------------------------------------------------------------------
    def _on_request_list(self, msg: MavMessage, peer: Peer) -> list[Outgoing]:
        mt = _plan_type(getattr(msg, "mission_type", 0))
        if mt is None:
            return [self._ack(peer, MissionResult.ERROR, int(msg.mission_type))]
        if self._upload is not None:
            return [self._ack(peer, MissionResult(self._traits.busy_result), mt)]
        count = self._store.count(mt)
        return [
            Outgoing(
                mavlink.MAVLink_mission_count_message(peer.sysid, peer.compid, count, int(mt)),
                peer.link_id,
            )
        ]

    def _on_request(self, msg: MavMessage, peer: Peer) -> list[Outgoing]:
        mt = _plan_type(getattr(msg, "mission_type", 0))
        if mt is None:
            return [self._ack(peer, MissionResult.ERROR, int(msg.mission_type))]
        seq = int(msg.seq)
        if seq >= self._store.count(mt):
            return [self._ack(peer, MissionResult.INVALID_SEQUENCE, mt)]
        it = self._store.readback(mt, seq, self._vehicle.current_seq())
        if msg.get_type() == "MISSION_REQUEST_INT":
            reply = mavlink.MAVLink_mission_item_int_message(
                peer.sysid,
                peer.compid,
                seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                int(mt),
            )
            return [Outgoing(reply, peer.link_id)]
        scale = 1e-7 if it.frame in GLOBAL_FRAMES else 1.0
        reply = mavlink.MAVLink_mission_item_message(
            peer.sysid,
            peer.compid,
            seq,
            it.frame,
            it.command,
            it.current,
            it.autocontinue,
            it.param1,
            it.param2,
            it.param3,
            it.param4,
            it.x * scale,
            it.y * scale,
            it.z,
            int(mt),
        )
        out = [Outgoing(reply, peer.link_id)]
        if self._traits.home_at_seq0 and seq == 0:
            out.append(
                Outgoing(
                    statustext(SEVERITY_WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!"),
                    peer.link_id,
                )
            )
        return out

    def _on_ack(self, msg: MavMessage, peer: Peer) -> list[Outgoing]:
        up = self._upload
        if (
            up is not None
            and self._traits.cancel_by_ack
            and up.partner.same_partner(peer)
            and int(getattr(msg, "mission_type", 0)) == up.mission_type
        ):
            log.info("upload cancelled by the uploader (MISSION_ACK %d)", int(msg.type))
            self._upload = None
        return []

    # -- clear ----------------------------------------------------------------------------
    def _on_clear(self, msg: MavMessage, peer: Peer) -> list[Outgoing]:
        raw = int(getattr(msg, "mission_type", 0))
        if raw == MissionType.ALL:
            types: tuple[MissionType, ...] = _PLAN_TYPES
        else:
            mt = _plan_type(raw)
            if mt is None:
                return [self._ack(peer, MissionResult.ERROR, raw)]
            types = (mt,)
        up = self._upload
        if up is not None and up.mission_type in types and not up.partner.same_partner(peer):
            return [self._ack(peer, MissionResult(self._traits.busy_result), raw)]
        if (
            self._traits.clear_refused_in_mission
            and MissionType.MISSION in types
            and self._vehicle.mission_running()
        ):
            log.info("MISSION_CLEAR_ALL refused: flying the mission")
            return [self._ack(peer, MissionResult.ERROR, raw)]
        if up is not None and up.mission_type in types:
            self._upload = None
        for mt in types:
            self._store.clear(mt)
            self._vehicle.plan_replaced(mt, None)
        log.info("cleared %s", "/".join(t.name for t in types))
        return [self._ack(peer, MissionResult.ACCEPTED, raw)]

    # -- helpers --------------------------------------------------------------------------
    def _for_us(self, msg: MavMessage) -> bool:
        ts = int(getattr(msg, "target_system", 0))
        tc = int(getattr(msg, "target_component", 0))
        return ts in (0, self._sysid) and tc in (0, self._compid, _MISSION_PLANNER_COMPID)

    def _ack(self, peer: Peer, result: MissionResult, mission_type: int) -> Outgoing:
        return Outgoing(
            mavlink.MAVLink_mission_ack_message(
                peer.sysid, peer.compid, int(result), int(mission_type)
            ),
            peer.link_id,
        )

    def _request(self, up: _Upload) -> Outgoing:
        p = up.partner
        if self._traits.request_int:
            msg = mavlink.MAVLink_mission_request_int_message(
                p.sysid, p.compid, up.next_seq, int(up.mission_type)
            )
        else:
            msg = mavlink.MAVLink_mission_request_message(
                p.sysid, p.compid, up.next_seq, int(up.mission_type)
            )
        return Outgoing(msg, p.link_id)


def _plan_type(raw: int) -> MissionType | None:
    try:
        mt = MissionType(int(raw))
    except ValueError:
        return None
    return None if mt is MissionType.ALL else mt
