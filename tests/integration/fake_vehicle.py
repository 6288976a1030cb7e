"""A small hand-made autopilot for failure injection: real UDP sockets, pymavlink codec.

It deliberately shares no code with ``companion`` (nor with ``sitl_stub``), so a codec or
protocol bug cannot cancel out. It answers HEARTBEAT, SET_MESSAGE_INTERVAL, the mission
protocol (upload and download, per mission type) and streams position telemetry, in a PX4
or an ArduPilot flavour (MISSION_REQUEST vs MISSION_REQUEST_INT, home at seq 0 overwritten,
non-atomic writes, INVALID_SEQUENCE on duplicates). Faults are injected by fields:

- ``reject``: ``{seq: MAV_MISSION_RESULT}`` — answer that item with an error ACK (once);
- ``readback_z``: ``{seq: z}`` — serve a different altitude for that item on download;
- ``drop_requests``: indices (0-based, counted over the whole run) of item requests whose
  first transmission is lost;
- ``silent_after_item``: stop answering anything (link dropped) after receiving that item;
- ``deny_first``: answer the first N MISSION_COUNTs with DENIED;
- ``signing_key``: sign everything sent and drop every unsigned or wrongly signed frame;
- ``refuse_count``: ``{mission_type: MAV_MISSION_RESULT}`` — answer that type's MISSION_COUNT
  with an error ACK (e.g. NO_SPACE for a fence larger than the vehicle stores);
- ``stall_at_item``: when that item of an upload arrives, drop it and ask for it again
  every 0.1 s (a vehicle that keeps the transfer open, so it can be interrupted);
- ``unanswered_commands``: COMMAND_LONG ids never ACKed (a lost answer); every COMMAND_LONG
  is counted in ``commands`` all the same.

A MISSION_ACK from the uploader during an upload (a cancel) ends the upload and is kept in
``cancels`` (its MAV_MISSION_RESULT).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl_stub.mission_store import MissionItem as StubItem
from sitl_stub.storage import ardupilot_stored, px4_stored

ACCEPTED, INVALID_SEQUENCE, DENIED, CANCELLED = 0, 13, 14, 15


@dataclass
class Item:
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    p1: float
    p2: float
    p3: float
    p4: float
    x: int
    y: int
    z: float
    mission_type: int


@dataclass
class FakeVehicle(asyncio.DatagramProtocol):
    flavour: str = "px4"
    sysid: int = 1
    compid: int = 1
    lat_deg: float = 47.3977
    lon_deg: float = 8.5456
    alt_m: float = 488.0
    reject: dict[int, int] = field(default_factory=dict)
    drop_requests: set[int] = field(default_factory=set)
    silent_after_item: int | None = None
    deny_first: int = 0
    readback_z: dict[int, float] = field(default_factory=dict)
    stall_at_item: int | None = None
    refuse_count: dict[int, int] = field(default_factory=dict)
    unanswered_commands: set[int] = field(default_factory=set)
    commands: dict[int, int] = field(default_factory=dict)
    cancels: list[int] = field(default_factory=list)
    ready: bool = True
    heartbeat_period_s: float = 0.2
    #: message id -> MAV_RESULT answered to SET_MESSAGE_INTERVAL for it (PX4: 42 -> 4)
    refuse_intervals: dict[int, int] = field(default_factory=dict)
    #: message ids never sent
    omit: set[int] = field(default_factory=set)
    # observed state
    plans: dict[int, list[Item]] = field(default_factory=lambda: {0: [], 1: [], 2: []})
    received_uploads: list[list[Item]] = field(default_factory=list)
    acks_sent: list[int] = field(default_factory=list)
    requested_intervals: dict[int, float] = field(default_factory=dict)
    item_requests: int = 0
    silent: bool = False
    signing_key: bytes | None = None
    current_seq: int = 0
    seen: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.codec = mav.MAVLink(None, self.sysid, self.compid)
        self.codec.robust_parsing = True
        if self.signing_key is not None:
            self.codec.signing.secret_key = self.signing_key
            self.codec.signing.sign_outgoing = True
            self.codec.signing.timestamp = int((time.time() - 1_420_070_400) * 100_000)
            self.codec.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
        self.transport: asyncio.DatagramTransport | None = None
        self.peer: Any = None
        self._upload: dict[str, Any] | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self.port = 0
        self._fixed_peer = False
        if self.flavour == "ardupilot":
            self.plans[0] = [self._home_item()]

    def _home_item(self) -> Item:
        return Item(0, 0, 16, 0, 1, 0, 0, 0, 0, round(self.lat_deg * 1e7),
                    round(self.lon_deg * 1e7), self.alt_m, 0)

    # -- lifecycle -------------------------------------------------------------------------
    async def start(self, *, bind_port: int = 0, send_to: tuple[str, int] | None = None) -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(
            lambda: self, local_addr=("127.0.0.1", bind_port))
        self.transport = transport
        self.port = transport.get_extra_info("sockname")[1]
        self.peer = send_to
        self._fixed_peer = send_to is not None
        self._tasks.append(asyncio.create_task(self._heartbeat()))
        self._tasks.append(asyncio.create_task(self._telemetry()))

    async def stop(self) -> None:
        for t in self._tasks:
            t.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await t
        if self.transport is not None:
            self.transport.close()

    # -- sending ---------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        if self.silent or self.transport is None or self.peer is None:
            return
        self.transport.sendto(msg.pack(self.codec), self.peer)
        self.codec.seq = (self.codec.seq + 1) % 256

    async def _heartbeat(self) -> None:
        autopilot = 3 if self.flavour == "ardupilot" else 12
        while True:
            self.send(mav.MAVLink_heartbeat_message(1, autopilot, 0, 0, 3, 3))
            await asyncio.sleep(self.heartbeat_period_s)

    async def _telemetry(self) -> None:
        boot = time.monotonic()
        while True:
            await asyncio.sleep(0.05)
            if not self.requested_intervals:
                continue
            t_ms = int((time.monotonic() - boot) * 1000)
            lat = round(self.lat_deg * 1e7) if self.ready else 0
            lon = round(self.lon_deg * 1e7) if self.ready else 0
            msgs = [mav.MAVLink_global_position_int_message(
                t_ms, lat, lon, int(self.alt_m * 1000), 0, 0, 0, 0, 9000),
                mav.MAVLink_gps_raw_int_message(
                t_ms * 1000, 3 if self.ready else 1, lat, lon, int(self.alt_m * 1000),
                100, 100, 0, 0, 12)]
            prearm = 0x10000000
            msgs.append(mav.MAVLink_sys_status_message(
                prearm, prearm, prearm if self.ready else 0, 0, 12000, 0, 90, 0, 0, 0, 0, 0, 0))
            if self.flavour == "ardupilot":
                msgs.append(mav.MAVLink_ekf_status_report_message(
                    0x10 | 0x20 if self.ready else 0x80, 0, 0, 0, 0, 0))
            msgs.append(mav.MAVLink_mission_current_message(self.current_seq,
                                                            len(self.plans[0]), 0, 0))
            for msg in msgs:
                if msg.get_msgId() not in self.omit:
                    self.send(msg)

    # -- receiving -------------------------------------------------------------------------
    def datagram_received(self, data: bytes, addr: Any) -> None:
        if self.silent:
            return
        if not self._fixed_peer:
            self.peer = addr  # answer the last sender, as ArduPilot and pymavlink udpin do
        for msg in self.codec.parse_buffer(data) or []:
            if msg.get_type() == "BAD_DATA":
                continue
            self.seen.append(msg)
            self.handle(msg)

    def _ack(self, src: Any, result: int, mission_type: int) -> None:
        self.acks_sent.append(result)
        self.send(mav.MAVLink_mission_ack_message(src[0], src[1], result, mission_type))

    def _request(self, src: Any, seq: int, mission_type: int) -> None:
        index = self.item_requests
        self.item_requests += 1
        if index in self.drop_requests:
            return
        if self.flavour == "ardupilot" and mission_type == 0:
            self.send(mav.MAVLink_mission_request_message(src[0], src[1], seq, mission_type))
        else:
            self.send(mav.MAVLink_mission_request_int_message(src[0], src[1], seq, mission_type))

    def handle(self, msg: Any) -> None:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "COMMAND_LONG":
            result = 0
            if msg.command == 511:
                self.requested_intervals[int(msg.param1)] = msg.param2
                result = self.refuse_intervals.get(int(msg.param1), 0)
            if msg.command == 224:
                self.current_seq = int(msg.param1)
            self.commands[msg.command] = self.commands.get(msg.command, 0) + 1
            if msg.command in self.unanswered_commands:
                return
            self.send(mav.MAVLink_command_ack_message(msg.command, result, 0, 0, src[0], src[1]))
        elif kind == "MISSION_COUNT":
            if msg.mission_type in self.refuse_count:
                self._ack(src, self.refuse_count[msg.mission_type], msg.mission_type)
                return
            if self.deny_first > 0:
                self.deny_first -= 1
                self._ack(src, DENIED, msg.mission_type)
                return
            self._upload = {"src": src, "type": msg.mission_type, "count": msg.count,
                            "items": [], "next": 0}
            if self.flavour == "ardupilot":
                # not atomic: the new list is written over the old one as it arrives
                self.plans[msg.mission_type] = self.plans[msg.mission_type][:msg.count]
            if msg.count == 0:
                self._finish_upload()
            else:
                self._request(src, 0, msg.mission_type)
        elif kind == "MISSION_ACK":
            up = self._upload
            if up is not None and src == up["src"] and msg.mission_type == up["type"]:
                self.cancels.append(msg.type)
                self._upload = None
        elif kind == "MISSION_ITEM_INT":
            up = self._upload
            if up is None or src != up["src"] or msg.mission_type != up["type"]:
                return
            if self.stall_at_item is not None and msg.seq == self.stall_at_item:
                seq, mt = msg.seq, up["type"]

                def again() -> None:
                    if self._upload is up:
                        self._request(src, seq, mt)

                asyncio.get_running_loop().call_later(0.1, again)
                return
            if msg.seq != up["next"]:
                if self.flavour == "ardupilot":
                    self._ack(src, INVALID_SEQUENCE, up["type"])
                self._request(src, up["next"], up["type"])
                return
            if msg.seq in self.reject:
                self._ack(src, self.reject.pop(msg.seq), up["type"])
                if self.flavour != "ardupilot":
                    self._upload = None
                return
            item = Item(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue,
                        msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z,
                        msg.mission_type)
            up["items"].append(item)
            if self.flavour == "ardupilot":
                plan = self.plans[up["type"]]
                stored = self._home_item() if (item.seq == 0 and up["type"] == 0) else item
                if item.seq < len(plan):
                    plan[item.seq] = stored
                else:
                    plan.append(stored)
            up["next"] += 1
            if self.silent_after_item is not None and msg.seq >= self.silent_after_item:
                self.silent = True
                return
            if up["next"] == up["count"]:
                self._finish_upload()
            else:
                self._request(src, up["next"], up["type"])
        elif kind == "MISSION_REQUEST_LIST":
            items = self.plans.get(msg.mission_type, [])
            self.send(mav.MAVLink_mission_count_message(src[0], src[1], len(items),
                                                        msg.mission_type))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            items = self.plans.get(msg.mission_type, [])
            if msg.seq < len(items):
                it = items[msg.seq]
                frame = {5: 0, 6: 3}.get(it.frame, it.frame)
                back = StubItem(it.seq, frame, it.command, 0, it.autocontinue, it.p1, it.p2,
                                it.p3, it.p4, it.x, it.y, self.readback_z.get(it.seq, it.z),
                                it.mission_type)
                if self.flavour == "ardupilot" and not (msg.seq == 0 and msg.mission_type == 0):
                    # what real ArduPlane (HEARTBEAT type 1) keeps of each command
                    back = ardupilot_stored(back, fixed_wing=True)
                elif self.flavour == "px4":
                    back = px4_stored(back)  # what real PX4 keeps of each command
                self.send(mav.MAVLink_mission_item_int_message(
                    src[0], src[1], back.seq, back.frame, back.command, 0, back.autocontinue,
                    back.param1, back.param2, back.param3, back.param4, back.x, back.y, back.z,
                    back.mission_type))

    def _finish_upload(self) -> None:
        up = self._upload
        assert up is not None
        self._upload = None
        self.received_uploads.append(list(up["items"]))
        if self.flavour == "ardupilot" and up["type"] == 0:
            plan = [self._home_item(), *up["items"][1:]]
        else:
            plan = list(up["items"])
        self.plans[up["type"]] = plan
        self._ack(up["src"], ACCEPTED, up["type"])
