"""The main loop: fixed simulated time step, wall-clock pacing, message dispatch.

Simulated time advances in steps of ``dt_s`` and is paced to ``speedup`` x wall time. After
every step the sockets are polled (without waiting) and every received message is handled
at the current simulated time, so a request is answered within one step's work, however
far behind the loop is. Everything the autopilot does is a function of simulated time
only, so a run is deterministic given the same input at the same simulated times.

Pacing when the process is starved (a busy machine, or a speed-up beyond what one core
does): simulated time never jumps and never runs faster than ``speedup``. A backlog of at
most :data:`MAX_BACKLOG_WALL_S` of wall time (the scheduler's usual hiccups; at least two
step) is caught up; beyond that the owed time is dropped, so the vehicle's clock runs *slower* than
requested while starved, as a lock-stepped SITL does, instead of catching up in a burst —
a burst is a vehicle flying several times faster for a moment and a flood of telemetry
that overruns its peers' receive buffers. The achieved speed-up (simulated / wall time)
and the wall time dropped are in the report (``speedup``, ``pacing``); a client reads the
vehicle's time scale from ``time_boot_ms``.

Telemetry rates, warm-up and boot times are simulated time. The mission-protocol timers
(re-request, upload timeout) are simulated time too, but stretched by
``max(1, speedup / max_protocol_speedup)`` so that, at high speedup, a client whose own
timeouts are in wall time still has at least ``1 / max_protocol_speedup`` of the nominal
wall time to answer (default 10: PX4's 250 ms re-request is then never shorter than 25 ms).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sitl_stub.autopilot import Autopilot, CommandRequest, HomeChanged, Reached, Text
from sitl_stub.dialect import (
    AUTOPILOT_COMPID,
    SEVERITY_WARNING,
    MavMessage,
    Outgoing,
    Peer,
    mavlink,
    statustext,
)
from sitl_stub.endpoint import Channel, Endpoints, LinkSpec
from sitl_stub.flavour import Flavour, traits_for
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_protocol import MissionProtocol
from sitl_stub.mission_store import MissionStore
from sitl_stub.modes import param_int
from sitl_stub.profile import VehicleProfile
from sitl_stub.range_sensor import RangeSensorConfig, RangeSensorSim
from sitl_stub.recorder import Recorder, write_json_atomic
from sitl_stub.telemetry import (
    MSG_AUTOPILOT_VERSION,
    MSG_HOME_POSITION,
    REQUESTABLE,
    Streams,
    TelemetryBuilder,
)
from sitl_stub.traffic import AdsbConfig, TrafficClock, TrafficSim
from sitl_stub.world import World

__all__ = ["SimConfig", "Simulation"]

log = logging.getLogger(__name__)

_MISSION_MESSAGES = frozenset(
    {
        "MISSION_WRITE_PARTIAL_LIST",
        "MISSION_REQUEST_PARTIAL_LIST",
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_ACK",
        "MISSION_CLEAR_ALL",
    }
)
#: Wall seconds of owed simulation caught up after a stall; more is dropped (module notes).
MAX_BACKLOG_WALL_S = 0.05
#: Longest wait for input while no step is due (keeps the report and stop flag responsive).
_MAX_WAIT_S = 0.05
_INT32_MAX = 2**31 - 1

# MAV_CMD handled here because they concern a link rather than the vehicle
_CMD_GET_HOME_POSITION = 410
_CMD_GET_MESSAGE_INTERVAL = 510
_CMD_SET_MESSAGE_INTERVAL = 511
_CMD_REQUEST_MESSAGE = 512
_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
_RESULT_ACCEPTED = 0
_RESULT_UNSUPPORTED = 3
_RESULT_FAILED = 4
_CMD_SET_MODE_MESSAGE = 11  # ArduPilot ACKs the SET_MODE message with command id 11


@dataclass(frozen=True, slots=True)
class SimConfig:
    """Everything a run needs (validated by the CLI)."""

    world: World
    profile: VehicleProfile
    flavour: Flavour
    links: tuple[LinkSpec, ...]
    sysid: int = 1
    speedup: float = 1.0
    dt_s: float = 0.05
    warmup_s: float | None = None
    boot_s: float | None = None
    max_protocol_speedup: float = 10.0
    track_path: Path | None = None
    report_path: Path | None = None
    report_period_s: float = 1.0
    #: a simulated range sensor publishing OBSTACLE_DISTANCE (None: none)
    range_sensor: RangeSensorConfig | None = None
    #: ADSB_VEHICLE of the world's traffic (rate, noise, seed)
    adsb: AdsbConfig = field(default_factory=AdsbConfig)


class Simulation:
    """One stub vehicle with its links."""

    def __init__(self, cfg: SimConfig) -> None:
        self.cfg = cfg
        traits = traits_for(cfg.flavour)
        self.traits = traits
        world = cfg.world
        frame = LocalFrame(world.origin)
        store = MissionStore(traits, fixed_wing=cfg.profile.is_fixed_wing)
        (sx, sy), (gx, gy) = world.start_m, world.goal_m
        heading = math.atan2(gy - sy, gx - sx) if (gx, gy) != (sx, sy) else math.pi / 2.0
        warmup = traits.default_warmup_s if cfg.warmup_s is None else cfg.warmup_s
        boot = traits.default_boot_s if cfg.boot_s is None else cfg.boot_s
        self.ap = Autopilot(
            traits=traits,
            profile=cfg.profile,
            frame=frame,
            store=store,
            start_xy_m=(sx, sy),
            initial_heading_rad=heading,
            warmup_s=warmup,
            boot_s=boot,
        )
        scale = max(1.0, cfg.speedup / cfg.max_protocol_speedup)
        self.protocol = MissionProtocol(
            traits, store, self.ap, sysid=cfg.sysid, compid=AUTOPILOT_COMPID, timeout_scale=scale
        )
        self.telemetry = TelemetryBuilder(self.ap, sysid=cfg.sysid)
        self.range_sensor = (None if cfg.range_sensor is None else RangeSensorSim(
            cfg.range_sensor, world.obstacles + world.unknown_obstacles))
        self.traffic_clock = TrafficClock()
        self.traffic = TrafficSim(cfg.adsb, world.traffic, frame) if world.traffic else None
        self.recorder = Recorder(world, frame, acceptance_radius_m=cfg.profile.acceptance_radius_m)
        self.endpoints = Endpoints(list(cfg.links), sysid=cfg.sysid)
        self._streams: dict[int, Streams] = {}
        self._steps = 0
        self.internal_errors = 0
        self._snapshots = 0
        self._mission_key: tuple[int, int, int, int] | None = None
        self._wall_start = time.monotonic()
        self._starved_count = 0
        self._starved_wall_s = 0.0
        log.info(
            "%s %s stub, sysid %d, warm-up %.1f s, boot %.1f s, speedup %g, dt %.3f s",
            cfg.flavour.value,
            cfg.profile.type.value,
            cfg.sysid,
            warmup,
            boot,
            cfg.speedup,
            cfg.dt_s,
        )

    @property
    def backlog_wall_s(self) -> float:
        """Wall time of owed simulation caught up after a stall (two steps at least)."""
        return max(MAX_BACKLOG_WALL_S, 2.0 * self.cfg.dt_s / self.cfg.speedup)

    @property
    def t_s(self) -> float:
        """Simulated time (s)."""
        return self._steps * self.cfg.dt_s

    # -- main loop --------------------------------------------------------------------------------
    def run(self, should_stop: Callable[[], bool], flush_requested: Callable[[], bool]) -> None:
        """Run until ``should_stop()``; write outputs on ``flush_requested()`` and at the end."""
        cfg = self.cfg
        dt = cfg.dt_s
        wall0, sim0 = time.monotonic(), self.t_s
        backlog_s = self.backlog_wall_s
        next_report = time.monotonic() + cfg.report_period_s
        self.write_outputs(final=False, track=False)  # a first snapshot right away
        try:
            while not should_stop():
                now = time.monotonic()
                behind_s = (sim0 + (now - wall0) * cfg.speedup - self.t_s) / cfg.speedup
                if behind_s > backlog_s:
                    # starved: drop what is owed beyond the backlog instead of bursting
                    self._note_starved(behind_s - backlog_s)
                    wall0 += behind_s - backlog_s
                    behind_s = backlog_s
                step_due = behind_s * cfg.speedup + 1e-9 >= dt
                if step_due:
                    self._step()
                wait = 0.0 if step_due else min(_MAX_WAIT_S, dt / cfg.speedup - behind_s)
                for channel, msg in self.endpoints.poll(wait):
                    self._handle(channel, msg)
                if flush_requested():
                    self.write_outputs(final=False, track=True)
                if cfg.report_period_s > 0 and time.monotonic() >= next_report:
                    next_report = time.monotonic() + cfg.report_period_s
                    self.write_outputs(final=False, track=False)
        finally:
            self.endpoints.close()
        self.write_outputs(final=True, track=True)

    def _note_starved(self, dropped_wall_s: float) -> None:
        if self._starved_count == 0:
            log.warning(
                "cannot hold speedup %g (%.0f ms behind): simulated time runs slower, "
                "it does not catch up; the achieved speedup is in the report",
                self.cfg.speedup,
                1000.0 * dropped_wall_s,
            )
        self._starved_count += 1
        self._starved_wall_s += dropped_wall_s

    def write_outputs(self, *, final: bool, track: bool) -> None:
        """Write the report (and the track) where configured."""
        wall = time.monotonic() - self._wall_start
        self._snapshots += 1
        if self.cfg.report_path is not None:
            report = self.recorder.report(
                self.ap,
                final=final,
                wall_s=wall,
                speedup=self.cfg.speedup,
                internal_errors=self.internal_errors,
                snapshot=self._snapshots,
            )
            report["pacing"] = {
                "max_backlog_wall_s": round(self.backlog_wall_s, 4),
                "starved": self._starved_count,
                "dropped_wall_s": round(self._starved_wall_s, 3),
            }
            write_json_atomic(self.cfg.report_path, report)
        if track and self.cfg.track_path is not None:
            self.recorder.write_track(self.cfg.track_path)

    # -- one step ------------------------------------------------------------------------------
    def _step(self) -> None:
        self._steps += 1
        t = self.t_s
        self.ap.tick(t, self.cfg.dt_s)
        self.traffic_clock.observe(t, self.ap.armed)
        self._send(self.protocol.tick(t))
        self.recorder.record(t, self.ap, traffic_t_s=self.traffic_clock.time_s(t))
        self._broadcast_changes()
        self._sweep()
        self._adsb()
        for channel in self.endpoints.channels():
            if not channel.has_peer:
                continue
            streams = self._streams_for(channel)
            for msg_id in streams.due(t):
                msg = self.telemetry.build(msg_id)
                if msg is not None:
                    channel.send(msg)

    def _sweep(self) -> None:
        """The range sensor's OBSTACLE_DISTANCE when a sweep is due (to every link with a
        peer, whatever its streams: the sensor is not an autopilot stream)."""
        sensor, ap = self.range_sensor, self.ap
        if sensor is None or not ap.position_ok or not sensor.due(ap.now_s):
            return
        v = ap.vehicle
        self._send([Outgoing(sensor.message(ap.now_s, v.x_m, v.y_m, v.heading_rad))])

    def _adsb(self) -> None:
        """The traffic's ADSB_VEHICLE when due, once the vehicle has armed (to every link
        with a peer, whatever its streams, like the range sensor)."""
        if self.traffic is None or not self.traffic_clock.started:
            return
        t = self.traffic_clock.time_s(self.ap.now_s)
        self._send([Outgoing(msg) for msg in self.traffic.due(t)])

    def _streams_for(self, channel: Channel) -> Streams:
        streams = self._streams.get(channel.id)
        if streams is None:
            streams = Streams(self.traits, self.t_s)
            self._streams[channel.id] = streams
        return streams

    def _broadcast_changes(self) -> None:
        out: list[Outgoing] = []
        for notice in self.ap.drain():
            if isinstance(notice, Text):
                out.append(Outgoing(statustext(notice.severity, notice.text)))
            elif isinstance(notice, Reached):
                out.append(Outgoing(mavlink.MAVLink_mission_item_reached_message(notice.seq)))
            elif isinstance(notice, HomeChanged):
                home = self.telemetry.home_position()
                if home is not None:
                    out.append(Outgoing(home))
        key = self.telemetry.mission_current_key()
        if key != self._mission_key:
            self._mission_key = key
            out.append(Outgoing(self.telemetry.mission_current()))
        self._send(out)

    def _send(self, out: list[Outgoing]) -> None:
        for o in out:
            if o.link_id is None:
                for channel in self.endpoints.channels():
                    channel.send(o.msg)
            else:
                target = self.endpoints.channel(o.link_id)
                if target is not None:
                    target.send(o.msg)

    # -- received messages ---------------------------------------------------------------------
    def _handle(self, channel: Channel, msg: MavMessage) -> None:
        """Dispatch one message. A bug triggered by a peer's message must not take the
        vehicle down: it is logged with its traceback and counted (``internal_errors`` in
        the report, which the tests require to be 0)."""
        try:
            self._dispatch(channel, msg)
        except Exception:
            self.internal_errors += 1
            log.exception("internal error while handling %s", msg.get_type())
        self.traffic_clock.observe(self.t_s, self.ap.armed)

    def _dispatch(self, channel: Channel, msg: MavMessage) -> None:
        sysid, compid = int(msg.get_srcSystem()), int(msg.get_srcComponent())
        if (sysid, compid) == (self.cfg.sysid, AUTOPILOT_COMPID):
            return  # our own messages echoed back by a router
        peer = Peer(channel.id, sysid, compid)
        kind = msg.get_type()
        t = self.t_s
        if kind in _MISSION_MESSAGES:
            self._send(self.protocol.handle(msg, peer, t))
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(channel, peer, msg)
        elif kind == "SET_MODE":
            if int(msg.target_system) == self.cfg.sysid:
                result = self.ap.set_mode_from_custom(int(msg.custom_mode))
                if self.traits.ack_set_mode_message:
                    self._ack(channel, peer, _CMD_SET_MODE_MESSAGE, result)
        elif kind == "MISSION_SET_CURRENT":
            if self._targets_us(msg) and not self.ap.set_current(int(msg.seq)):
                self._send(
                    [
                        Outgoing(
                            statustext(SEVERITY_WARNING, f"Mission seq {int(msg.seq)} is invalid")
                        )
                    ]
                )
        elif kind == "REQUEST_DATA_STREAM":
            if self.traits.flavour is Flavour.ARDUPILOT and self._targets_us(msg):
                self._streams_for(channel).request_data_stream(
                    int(msg.req_stream_id), float(msg.req_message_rate), bool(msg.start_stop), t
                )
        elif kind == "TIMESYNC":
            if int(msg.tc1) == 0:
                channel.send(mavlink.MAVLink_timesync_message(int(t * 1e9), int(msg.ts1)))
        elif kind != "HEARTBEAT":
            log.debug("ignored %s from %d/%d", kind, sysid, compid)
        self._broadcast_changes()

    def _targets_us(self, msg: MavMessage) -> bool:
        ts = int(getattr(msg, "target_system", 0))
        tc = int(getattr(msg, "target_component", 0))
        return ts in (0, self.cfg.sysid) and tc in (0, AUTOPILOT_COMPID)

    def _ack(self, channel: Channel, peer: Peer, command: int, result: int) -> None:
        channel.send(
            mavlink.MAVLink_command_ack_message(command, result, 0, 0, peer.sysid, peer.compid)
        )

    def _command(self, channel: Channel, peer: Peer, msg: MavMessage) -> None:
        if not self._targets_us(msg):
            return
        cmd = int(msg.command)
        req = _command_request(msg)
        t = self.t_s
        refused = self.traits.refused_result
        payload: MavMessage | None = None
        if cmd == _CMD_SET_MESSAGE_INTERVAL:
            msg_id = param_int(req.param1, -1)
            if msg_id in self.traits.fixed_rate_streams:
                result = _RESULT_FAILED  # real PX4: MISSION_CURRENT keeps its own rate
            else:
                ok = self._streams_for(channel).set_interval(msg_id, req.param2, t)
                result = _RESULT_ACCEPTED if ok else refused
        elif cmd == _CMD_GET_MESSAGE_INTERVAL:
            msg_id = param_int(req.param1, -1)
            payload = mavlink.MAVLink_message_interval_message(
                msg_id, self._streams_for(channel).interval_us(msg_id)
            )
            result = _RESULT_ACCEPTED
        elif cmd in (
            _CMD_REQUEST_MESSAGE,
            _CMD_REQUEST_AUTOPILOT_CAPABILITIES,
            _CMD_GET_HOME_POSITION,
        ):
            msg_id = {
                _CMD_REQUEST_AUTOPILOT_CAPABILITIES: MSG_AUTOPILOT_VERSION,
                _CMD_GET_HOME_POSITION: MSG_HOME_POSITION,
            }.get(cmd, param_int(req.param1, -1))
            if msg_id in REQUESTABLE:
                payload = self.telemetry.build(msg_id)
            result = _RESULT_ACCEPTED if payload is not None else refused
            if cmd == _CMD_REQUEST_MESSAGE and msg_id not in REQUESTABLE:
                result = _RESULT_UNSUPPORTED
        else:
            result = self.ap.command(cmd, req)
        log.debug("command %d from %d/%d -> result %d", cmd, peer.sysid, peer.compid, result)
        self._ack(channel, peer, cmd, result)
        if payload is not None:
            channel.send(payload)


def _command_request(msg: MavMessage) -> CommandRequest:
    if msg.get_type() == "COMMAND_INT":
        frame = int(msg.frame)
        x, y = int(msg.x), int(msg.y)
        lat = math.nan if x == _INT32_MAX or (x == 0 and y == 0) else x / 1e7
        lon = math.nan if y == _INT32_MAX or (x == 0 and y == 0) else y / 1e7
        return CommandRequest(
            int(msg.command),
            float(msg.param1),
            float(msg.param2),
            float(msg.param3),
            float(msg.param4),
            lat,
            lon,
            float(msg.z),
            frame,
        )
    lat, lon = float(msg.param5), float(msg.param6)
    if lat == 0.0 and lon == 0.0:
        lat = lon = math.nan  # 0/0 means "not given"
    return CommandRequest(
        int(msg.command),
        float(msg.param1),
        float(msg.param2),
        float(msg.param3),
        float(msg.param4),
        lat,
        lon,
        float(msg.param7),
    )
