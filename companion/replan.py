"""In-flight replanning: the loop around :mod:`mission.detg_tg` that ``companion fly`` runs.

Three layers (STYLE §22, pure core and thin shell):

* :class:`mission.flight_route.RouteKeeper` is pure geometry: it holds the route the vehicle
  is flying, the obstacles known so far, and decides — from the position and course the
  vehicle *reports* and the mission item it is flying to — whether to replan and what the
  new route is.
* :class:`companion.flight_controller.FlightController` is the pure in-flight state machine
  (events in, commands out, an explicit state, no clock of its own; docs/flight_controller.md):
  it keeps working on a conflict until the vehicle holds a clear mission, measures the time
  to the conflict in vehicle time, commands a clear hold when that runs out, and judges the
  track against every obstacle it knows.
* :class:`Flight` / :func:`fly` here is the asyncio shell: it turns MAVLink messages into
  events and runs the operations the controller commands (upload, set current, launch,
  hold, resume, verify), one at a time (a hold may overlap an upload).

**Strategies.** ``popup`` (the world has known obstacles, Fig. 4): the SETG-TG route over
the known obstacles is flown; a newly sensed obstacle that conflicts with the rest of the
route triggers :func:`mission.detg_tg.replan` of the conflicting sub-path (with its detour
guard: a sub-path over 1.3x the complete planner's optimum is replaced by the optimum). ``unknown``
(nothing known, Fig. 5): :class:`mission.detg_tg.UnknownWorldPlanner` gives legs of at most
``l`` (the profile's ``leg_limit_m``); the mission always holds the next two legs (the
lookahead argument of :mod:`mission.detg_tg`) and ends with a loiter; it is extended by
one leg each time the vehicle starts on the last planned leg, so nothing planned or held
lies more than ``2 l`` (+ the hold radius) ahead of the vehicle. With
``R >= 2 l + hold radius`` (2 turn radii + acceptance radius for a fixed wing: 1.5 km >=
1.45 km in ``fixed_wing_short_sensor.yaml``, 10 km >= 6.45 km in the section V.C profile)
every obstacle that could meet a planned leg or the loiter is sensed before the leg or the
loiter is uploaded. A conflict in the unknown world re-anchors Algorithm 2 at the vehicle.

**Heading.** Replans from the vehicle use its course over ground (from the reported
velocity; the compass heading below 2 m/s), a lead point ``lead_m`` ahead on that course and
an explicit turn arc for turns over 90 deg (:mod:`mission.detg_tg`). ``lead_m`` is the
distance the vehicle flies while the new mission is planned, uploaded and made current:
ground speed x the vehicle's time scale (its ``time_boot_ms`` against our clock, so a SITL
``--speedup`` is accounted for) x 2 x the measured replan latency, plus one turn radius
(or acceptance radius for a multirotor). If, when the upload is acknowledged, the vehicle
has already passed the lead point, the next item is made current instead.

**Replan flow per flavour** (INTEROP §1.6, §1.10, §5, §7). The complete new remaining route
is built (no takeoff item; waypoints; the finish item) and uploaded with
:func:`companion.upload.replace_mission` — never clearing first:

* *ArduPilot*: home placeholder at seq 0, items from seq 1; the upload is not atomic, so the
  previous mission is passed as the backup that is restored if the upload fails. After the
  ACK, MAV_CMD_DO_SET_MISSION_CURRENT(first new item), because ArduPilot otherwise keeps
  flying its cached item; confirmed by MISSION_CURRENT.
* *PX4*: items from seq 0, the first new item flagged ``current = 1`` (PX4 makes it current
  and, in mission mode, flies to it at once); confirmed by MISSION_CURRENT, and
  DO_SET_MISSION_CURRENT is sent if it does not show within 1 s (or the lead point has been
  passed).

After that the mission is downloaded and compared (off the critical path). Each replan is
logged: time, trigger, planning time, time until the vehicle's MISSION_ACK, until
MISSION_CURRENT confirmed the new item.

**Slow links** (a lost message costs 0.5-1.5 s; at a SITL speed-up of 20 that is hundreds
of metres of flight). The item made current after an upload is the first one the vehicle
has not passed, worked out again before each short set-current attempt; items passed since
the last MISSION_CURRENT are skipped before deciding (:func:`first_not_passed`). On
ArduPilot a leg extension keeps the seq of the item the plane flies to (filler copies in
front), so its cached-item hybrid is the new mission and needs no set-current. A fixed
wing's finish orbit passes through the route's end, tangent to its last leg, with its whole
disc clear (:mod:`mission.loiter`); unknown-world routes are cut back to where one exists;
at the end of a mission the next legs go on from the orbit's entry point.

**Flight modes.** ArduPlane switches to RTL when its mission runs out (the hybrid above,
past the new mission's end); the companion makes the item ahead current and restarts the
mission. Any other change away from the mission mode is the pilot's or a failsafe's: the
flight ends with an error and nothing more is commanded.

**Link loss.** No GLOBAL_POSITION_INT for ``link_loss_s``: the companion says so and does
nothing to the vehicle — it flies the mission it last *accepted*, which is always complete
(to the goal with the finish item, or in the unknown world to the last planned point with a
loiter), and the autopilot's own failsafe applies. A loiter is placed where the whole
disc the vehicle may use while settling into it
(:func:`mission.flight_route.hold_radius_m`) is clear of the known obstacles — at the last
point, or back along the route (:func:`mission.detg_tg.hold_point`). An upload that fails half-way
leaves the old mission active (PX4 is atomic; on ArduPilot the previous one is restored);
nothing half-written is ever flown. Replanning resumes when positions come back; after
``give_up_s`` without them, :func:`fly` stops with an error.
"""
from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import signal
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any

from companion import messages as m
from companion import telemetry
from companion.adsb import AdsbDropped, traffic_from_message
from companion.commands import command_int, command_long, require_accepted
from companion.errors import (
    CompanionError,
    ControllerFailed,
    LinkError,
    LinkTimeoutError,
    MissionUploadError,
)
from companion.flight_controller import ControllerOptions, ControllerSetup, FlightController
from companion.flight_events import (
    RESUME_RESEND_S,
    Command,
    Event,
    Finish,
    FinishReason,
    FlightState,
    HoldAt,
    HoldDone,
    HoldMethod,
    Interrupted,
    Launch,
    LaunchDone,
    MissionEndReported,
    Notify,
    ObstaclesSensed,
    Resume,
    ResumeDone,
    SetCurrent,
    SetCurrentDone,
    Tick,
    UploadDone,
    UploadMission,
    UploadOutcome,
    VehicleState,
    VerifyDone,
    VerifyMission,
    resume_attempts,
)
from companion.flight_record import FlightReport, HoldRecord, ReplanRecord, TrackPoint
from companion.frames import LocalFrame, deg_to_e7, e7_to_deg
from companion.launch import launch
from companion.link import Link
from companion.messages import Flavour
from companion.mission_items import Finish as FinishItem
from companion.mission_items import HomeLocation, item_mismatches
from companion.modes import FlightMode, flight_mode
from companion.sensor import SensedObstacle, Sensor
from companion.upload import MissionClient, replace_mission
from mission.detg_tg import FLIGHT_DETOUR_LIMIT
from mission.flight_route import RouteKeeper, RouteReason, Strategy, first_not_passed
from mission.hold_place import hold_radius_m
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = [
    "Flight",
    "FlightEnded",
    "FlightReport",
    "FlyOptions",
    "HoldRecord",
    "ReplanRecord",
    "RouteKeeper",
    "Strategy",
    "TrackPoint",
    "command_hold",
    "first_not_passed",
    "fly",
]

log = logging.getLogger(__name__)

CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
CMD_DO_REPOSITION = 192
#: MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
_REPOSITION_CHANGE_MODE = 1
_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
_LANDED_ON_GROUND = 1
#: the sensor is asked every this many metres of reported track (it costs milliseconds;
#: a SITL speed-up reports hundreds of positions a second, a few metres apart)
_SENSE_SPACING_M = 10.0
#: positions reach the controller at most this often (wall s); the rest are dropped (at a
#: SITL speed-up of 40 the stub reports 400 a second, and each costs the loop milliseconds)
_STATE_PERIOD_S = 0.02
#: how long the operations still running when the flight ends may take to finish
_SETTLE_OPS_S = 5.0
#: how often the controller gets a Tick
_TICK_S = 0.1
#: how long a commanded hold / resume waits for HEARTBEAT to show the mode
_MODE_WAIT_S = 3.0


@dataclass(frozen=True, slots=True)
class FlyOptions:
    """How :func:`fly` behaves."""

    strategy: Strategy = Strategy.AUTO
    finish: FinishItem | None = None
    ready_timeout_s: float = 60.0
    link_loss_s: float = 3.0
    give_up_s: float = 60.0
    timeout_s: float | None = None
    progress_period_s: float = 0.5
    verify_replans: bool = True
    initial_latency_s: float = 0.25
    detour_limit: float | None = FLIGHT_DETOUR_LIMIT

    def for_controller(self) -> ControllerOptions:
        """The part the pure controller needs."""
        return ControllerOptions(
            strategy=self.strategy, finish=self.finish, link_loss_s=self.link_loss_s,
            give_up_s=self.give_up_s, timeout_s=self.timeout_s,
            progress_period_s=self.progress_period_s, verify_replans=self.verify_replans,
            initial_latency_s=self.initial_latency_s, detour_limit=self.detour_limit)


class FlightEnded(CompanionError):
    """The flight ended without reaching the goal; ``reason`` says why."""

    def __init__(self, message: str, *, reason: FinishReason) -> None:
        super().__init__(message)
        self.reason = reason


class _FlightTimeout(FlightEnded, LinkTimeoutError):
    """The flight ended on a timeout (the link gone, the goal not reached in time)."""


def _latest(link: Link, kind: type[Any], *, since_s: float = -math.inf) -> Any:
    """The latest message of ``kind`` from the vehicle received after ``since_s``, or None."""
    packet = link.latest(kind)
    if packet is None or not isinstance(packet.message, kind) or packet.time_s <= since_s:
        return None
    return packet.message


def _home(link: Link, frame: LocalFrame, start_m: tuple[float, float]) -> HomeLocation:
    h = _latest(link, m.HomePosition)
    if h is not None:
        return HomeLocation(e7_to_deg(h.latitude), e7_to_deg(h.longitude), h.altitude / 1000.0)
    lat, lon = frame.to_latlon(*start_m)
    return HomeLocation(lat, lon, frame.alt0_m)


def _classify(flavour: Flavour, exc: Exception) -> UploadOutcome:
    """What a failed upload left on the vehicle (:func:`companion.upload.replace_mission`'s
    messages say it): nothing sent, an atomic autopilot, or a restored backup keep the old
    mission; otherwise it is not known."""
    text = str(exc)
    if isinstance(exc, MissionUploadError) and exc.step == "validate":
        return UploadOutcome.OLD_KEPT
    if "holds either" in text or "failed too" in text:
        return UploadOutcome.UNKNOWN
    if flavour.atomic_upload or "was restored" in text:
        return UploadOutcome.OLD_KEPT
    return UploadOutcome.UNKNOWN


async def command_hold(link: Link, frame: LocalFrame, cmd: HoldAt, *,
                       change_mode: bool = True, timeout_s: float = 0.5,
                       retries: int = 7) -> m.CommandAck:
    """Send the companion's hold: MAV_CMD_DO_REPOSITION as COMMAND_INT in
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT at ``cmd.center_m`` / ``cmd.rel_alt_m``; param1 -1
    (default speed), param2 MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, param3 the loiter radius,
    param4 the direction (0 clockwise, 1 counter-clockwise: MAVLink common.xml, ArduPlane's
    ``loiter_ccw``). Returns the COMMAND_ACK (docs/flight_controller.md)."""
    lat, lon = frame.to_latlon(*cmd.center_m)
    flags = float(_REPOSITION_CHANGE_MODE) if change_mode else 0.0
    return await command_int(
        link, CMD_DO_REPOSITION, frame=_FRAME_GLOBAL_RELATIVE_ALT_INT, x=deg_to_e7(lat),
        y=deg_to_e7(lon), z=cmd.rel_alt_m,
        params=(-1.0, flags, cmd.radius_m, 0.0 if cmd.clockwise else 1.0),
        timeout_s=timeout_s, retries=retries, what="DO_REPOSITION (hold)")


class Flight:
    """One ``companion fly`` run: the asyncio shell round a :class:`FlightController`;
    :attr:`report` holds what happened so far (also after an exception ended the flight)."""

    def __init__(self, link: Link, world: World, vehicle: VehicleProfile, sensor: Sensor,
                 frame: LocalFrame, options: FlyOptions,
                 progress: Callable[[str], None] | None) -> None:
        self.link = link
        self.world = world
        self.vehicle = vehicle
        self.sensor = sensor
        self.frame = frame
        self.options = options
        self.progress = progress
        self.client = MissionClient(link)
        self.flavour = self.client.flavour
        self.report = FlightReport(self.flavour.value, "")
        self.controller: FlightController | None = None
        #: events, and None for "a new position waits in the slot" (Flight._positions)
        self._events: asyncio.Queue[Event | None] = asyncio.Queue()
        self._position: m.Packet | None = None
        self._sensed_at: tuple[float, float] | None = None
        #: obstacles a message-reading sensor found before the controller was made
        self._early: list[SensedObstacle] = []
        self._state_posted_s = -math.inf
        self._ops: set[asyncio.Task[None]] = set()
        self._moving: set[asyncio.Task[None]] = set()
        self._holding: set[asyncio.Task[None]] = set()
        self._finish: Finish | None = None
        self._home_alt_m = 0.0  # home's altitude (AMSL), known once the vehicle is ready

    def say(self, text: str) -> None:
        log.info("%s", text.lstrip("\r\n"))
        if self.progress is not None:
            self.progress(text)

    # -- events in ------------------------------------------------------------------------
    def _post(self, event: Event) -> None:
        self._events.put_nowait(event)

    def _mode(self, *, since_s: float = -math.inf) -> FlightMode | None:
        """The mode of the latest HEARTBEAT received after ``since_s``, or None."""
        beat = _latest(self.link, m.Heartbeat, since_s=since_s)
        if beat is None:
            return None
        return flight_mode(self.flavour, beat.type, beat.custom_mode)

    def _seq(self) -> int | None:
        cur = _latest(self.link, m.MissionCurrent)
        return None if cur is None else int(cur.seq)

    async def _positions(self) -> None:
        """Reported positions, coalesced and thinned: at a SITL speed-up the stub streams
        hundreds a second, and a loop that handled each in turn fell seconds behind on a busy
        machine (and starved the mission transfers of the same loop). The latest position
        waits in a slot; the controller gets it (and the sensor senses at it) when it is
        ready, at most every ``_STATE_PERIOD_S``."""
        link = self.link
        with link.subscribe(m.GlobalPositionInt, source=(link.vehicle_source()[0], None)) as sub:
            while True:
                packet = await sub.get(None)
                if not isinstance(packet.message, m.GlobalPositionInt):
                    continue
                fresh = self._position is None
                self._position = packet
                if fresh and packet.time_s - self._state_posted_s >= _STATE_PERIOD_S:
                    self._state_posted_s = packet.time_s
                    self._events.put_nowait(None)
                elif fresh:
                    self._position = None  # too soon after the last one: the next one goes

    def _state_event(self) -> list[Event]:
        """The latest position as a VehicleState (and what the sensor senses there)."""
        packet, self._position = self._position, None
        if packet is None or not isinstance(packet.message, m.GlobalPositionInt):
            return []
        pos = telemetry.Position.from_message(packet.message, packet.time_s)
        local = self.frame.to_local(pos.lat_deg, pos.lon_deg)
        out: list[Event] = [VehicleState(
            time_s=packet.time_s, boot_s=pos.time_boot_s, position_m=local,
            rel_alt_m=pos.rel_alt_m, velocity_mps=(pos.ve_mps, pos.vn_mps),
            heading_deg=pos.heading_deg, seq=self._seq(), mode=self._mode())]
        last = self._sensed_at
        if last is None or math.dist(last, local) >= _SENSE_SPACING_M:
            self._sensed_at = local
            sensed = self.sensor.sense(local)
            if sensed:
                out.append(ObstaclesSensed(time_s=packet.time_s, obstacles=sensed))
        return out

    async def _sensor_feed(self) -> None:
        """The vehicle's messages a sensor reads (``Sensor.messages``, e.g. OBSTACLE_DISTANCE
        and the positions to place its sweeps at): what they reveal is posted as it comes."""
        link = self.link
        with link.subscribe(*self.sensor.messages, source=(link.vehicle_source()[0], None)) as sub:
            while True:
                packet = await sub.get(None)
                new = self.sensor.hear(packet.message)
                if not new:
                    continue
                if self.controller is None:
                    self._early.extend(new)
                else:
                    self._post(ObstaclesSensed(time_s=packet.time_s, obstacles=new))

    async def _traffic_feed(self) -> None:
        """ADSB_VEHICLE from the vehicle (its ADS-B receiver), as :class:`TrafficHeard`;
        reports whose flags make them unusable are dropped and counted
        (:mod:`companion.adsb`). Each is stamped with the ``time_boot`` of the position
        report just before it on the link (one subscription keeps their order): the
        vehicle time it was sent at, within a position period."""
        link = self.link
        sent_boot_s: float | None = None
        with link.subscribe(m.AdsbVehicle, m.GlobalPositionInt,
                            source=(link.vehicle_source()[0], None)) as sub:
            # ArduPilot forwards its receiver's list only when asked (PX4 and the stub as
            # heard); a vehicle without a receiver may refuse: logged (INFO), not waited for
            try:
                ack = await command_long(link, m.MavCmd.SET_MESSAGE_INTERVAL,
                                         float(telemetry.MSG_ADSB_VEHICLE),
                                         1e6 / telemetry.ADSB_RATE_HZ, timeout_s=1.0,
                                         retries=2, what="SET_MESSAGE_INTERVAL(ADSB_VEHICLE)")
                log.info("SET_MESSAGE_INTERVAL(ADSB_VEHICLE): %s",
                         m.MavResult.describe_code(ack.result))
            except LinkTimeoutError as exc:
                log.info("%s", exc)
            while True:
                packet = await sub.get(None)
                if isinstance(packet.message, m.GlobalPositionInt):
                    sent_boot_s = packet.message.time_boot_ms / 1000.0
                    continue
                if not isinstance(packet.message, m.AdsbVehicle):
                    continue
                heard = traffic_from_message(packet.message, time_s=packet.time_s,
                                             frame=self.frame, home_alt_amsl_m=self._home_alt_m,
                                             sent_boot_s=sent_boot_s)
                if isinstance(heard, AdsbDropped):
                    self.report.traffic_unused += 1
                    if self.report.traffic_unused == 1:
                        self.say(f"\nwarning: ADS-B report of {heard.icao:06X} not used: "
                                 f"{heard.why} (further ones are counted)")
                    continue
                self._post(heard)

    async def _mission_ends(self) -> None:
        link = self.link
        with link.subscribe(m.MissionItemReached, m.StatusText,
                            source=link.vehicle_source()) as sub:
            while True:
                packet = await sub.get(None)
                msg = packet.message
                if isinstance(msg, m.MissionItemReached):
                    self._post(MissionEndReported(time_s=packet.time_s, seq=int(msg.seq)))
                elif isinstance(msg, m.StatusText) and "mission complete" in msg.text.lower():
                    self._post(MissionEndReported(time_s=packet.time_s, seq=None))

    async def _ticks(self) -> None:
        while True:
            await asyncio.sleep(_TICK_S)
            self._post(Tick(time_s=self.link.now_s()))

    # -- commands out ---------------------------------------------------------------------
    def _execute(self, commands: list[Command]) -> None:
        for cmd in commands:
            if isinstance(cmd, Notify):
                self.say(("\r" + cmd.text) if cmd.progress else
                         ("\nwarning: " + cmd.text if cmd.warning else "\n" + cmd.text))
            elif isinstance(cmd, Finish):
                self._finish = cmd
                self.say("\n" + cmd.message)
            elif isinstance(cmd, UploadMission):
                self._start(self._upload(cmd))
            elif isinstance(cmd, SetCurrent):
                self._start(self._set_current(cmd), moves=True)
            elif isinstance(cmd, Launch):
                self._start(self._launch(cmd), moves=True)
            elif isinstance(cmd, HoldAt):
                if cmd.final:
                    # the user's interrupt: nothing of ours may take the vehicle out of it
                    for task in self._moving:
                        task.cancel()
                self._start(self._hold(cmd), holds=True)
            elif isinstance(cmd, Resume):
                # a resume ends the holds commanded before it: a late resend of their
                # DO_REPOSITION would take the vehicle out of its mission again
                for task in self._holding:
                    task.cancel()
                self._start(self._resume(cmd), moves=True)
            elif isinstance(cmd, VerifyMission):
                self._start(self._verify(cmd))

    def _start(self, coro: Coroutine[Any, Any, None], *, moves: bool = False,
               holds: bool = False) -> None:
        """Run an operation; ``moves``: it commands the vehicle's item or mode (set-current,
        resume, launch), and a final hold stops it; ``holds``: a hold, which a resume
        stops."""
        task = asyncio.create_task(coro)
        self._ops.add(task)
        task.add_done_callback(self._ops.discard)
        for flag, tasks in ((moves, self._moving), (holds, self._holding)):
            if flag:
                tasks.add(task)
                task.add_done_callback(tasks.discard)

    async def _upload(self, cmd: UploadMission) -> None:
        link = self.link
        t0 = link.now_s()
        initial = cmd.reason is RouteReason.INITIAL
        try:
            rep = await replace_mission(self.client, cmd.items,
                                        previous=None if initial else cmd.previous,
                                        verify=initial)
        except (MissionUploadError, LinkError) as exc:
            self._post(UploadDone(time_s=link.now_s(), op_id=cmd.op_id,
                                  outcome=_classify(self.flavour, exc),
                                  elapsed_s=link.now_s() - t0, message=str(exc)))
            return
        self._post(UploadDone(time_s=link.now_s(), op_id=cmd.op_id,
                              outcome=UploadOutcome.ACCEPTED,
                              elapsed_s=rep.upload.duration_s if initial else link.now_s() - t0,
                              resends=rep.upload.resends))

    async def _set_current(self, cmd: SetCurrent) -> None:
        link = self.link
        t0 = link.now_s()
        confirmed, refused, message = False, False, ""
        try:
            await self.client.set_current(cmd.seq, timeout_s=cmd.timeout_s, retries=0,
                                          confirm=True)
            confirmed = True
        except LinkTimeoutError as exc:
            message = str(exc)
        except MissionUploadError as exc:
            refused, message = True, str(exc)
        except LinkError as exc:
            message = str(exc)
        self._post(SetCurrentDone(time_s=link.now_s(), op_id=cmd.op_id, seq=cmd.seq,
                                  confirmed=confirmed, elapsed_s=link.now_s() - t0,
                                  refused=refused, message=message))

    async def _launch(self, cmd: Launch) -> None:
        """Arm, take off and start the mission the autopilot's way
        (:func:`companion.launch.launch`; its one call site)."""
        link = self.link
        ok, message = True, ""
        try:
            await launch(link)
        except CompanionError as exc:
            ok, message = False, str(exc)
        self._post(LaunchDone(time_s=link.now_s(), op_id=cmd.op_id, ok=ok, message=message))

    async def _wait_mode(self, want: Callable[[FlightMode], bool], timeout_s: float, *,
                         since_s: float) -> bool:
        """Whether a HEARTBEAT received after ``since_s`` (when the command was first
        sent) shows a mode ``want`` accepts, within ``timeout_s``. An older one says
        nothing about the command: a hold commanded just after a resume was taken as done
        from the hold mode of the heartbeat before the resume (simulated flight: the
        controller judged the vehicle held while it flew its mission into an obstacle).
        Every heartbeat counts, not only the latest: on real ArduCopter beside four CPU
        hogs, GUIDED showed for 46 ms before the companion's own resume ended it, a poll
        missed it, and the hold was taken as not accepted 4.5 s (45 s of flight) later."""
        link = self.link
        deadline = link.now_s() + timeout_s
        with link.subscribe(m.Heartbeat, source=link.vehicle_source()) as beats:
            mode = self._mode(since_s=since_s)
            if mode is not None and want(mode):
                return True
            while (remaining_s := deadline - link.now_s()) > 0.0:
                try:
                    packet = await beats.get(remaining_s)
                except TimeoutError:
                    return False
                beat = packet.message
                if isinstance(beat, m.Heartbeat) and packet.time_s > since_s and want(
                        flight_mode(self.flavour, beat.type, beat.custom_mode)):
                    return True
        return False

    async def _hold(self, cmd: HoldAt) -> None:
        """MAV_CMD_DO_REPOSITION as COMMAND_INT with the change-mode flag (docs/
        flight_controller.md): PX4 Hold, ArduPilot GUIDED. Accepted when the COMMAND_ACK
        accepts it and HEARTBEAT shows the hold mode — or when the hold mode shows although
        the ACK was lost (the command is idempotent: it is resent meanwhile)."""
        link = self.link
        t0 = link.now_s()
        accepted, message = False, ""
        sending = asyncio.create_task(command_hold(link, self.frame, cmd))
        seen = asyncio.create_task(self._wait_mode(lambda mode: mode.hold, 4.5, since_s=t0))
        try:
            done, _pending = await asyncio.wait({sending, seen},
                                                return_when=asyncio.FIRST_COMPLETED)
            if seen in done and seen.result():
                accepted = True
                if not sending.done():
                    message = "hold mode seen before the COMMAND_ACK"
            else:
                ack = await sending
                require_accepted(ack, "DO_REPOSITION (hold)")
                accepted = await seen
                if not accepted:
                    message = "DO_REPOSITION accepted but the vehicle did not show its hold mode"
        except CompanionError as exc:
            mode = self._mode()
            accepted = mode is not None and mode.hold
            message = str(exc) + (" (but the hold mode shows)" if accepted else "")
        finally:
            for t in (sending, seen):
                if not t.done():
                    t.cancel()
            await asyncio.gather(sending, seen, return_exceptions=True)
        self._post(HoldDone(time_s=link.now_s(), op_id=cmd.op_id, accepted=accepted,
                            elapsed_s=link.now_s() - t0, message=message))

    async def _resume(self, cmd: Resume) -> None:
        """Make ``seq`` current, then MAV_CMD_MISSION_START; done when the mission mode
        shows (confirmed when MISSION_CURRENT shows ``seq``)."""
        link = self.link
        t0 = link.now_s()
        accepted, confirmed, message = False, False, ""
        try:
            if cmd.set_current:
                try:
                    # resent often (a lost ACK costs one resend, not a whole wait), waited
                    # for as long as a command takes here (PX4's UNSUPPORTED, and so its
                    # MISSION_SET_CURRENT fallback, comes a round trip later)
                    await self.client.set_current(
                        cmd.seq, timeout_s=RESUME_RESEND_S,
                        retries=resume_attempts(cmd.timeout_s, at_least=3) - 1, confirm=True)
                    confirmed = True
                except LinkTimeoutError:
                    confirmed = False
            attempts = resume_attempts(cmd.timeout_s, at_least=4)
            starting = asyncio.create_task(command_long(
                link, CMD_MISSION_START, 0.0, 0.0, timeout_s=RESUME_RESEND_S,
                retries=attempts - 1, what="MISSION_START"))
            # done when the mission mode shows, ACK or not: until the answer the controller
            # counts the vehicle as holding and measures no conflict, while it already flies
            # its mission (simulated flights 489 and 2372: the ACK 2-7 s of flight after
            # the mode, then a hold from a turn nobody had judged, into an obstacle)
            seen = asyncio.create_task(self._wait_mode(
                lambda mode: mode.mission, attempts * RESUME_RESEND_S + _MODE_WAIT_S,
                since_s=t0))
            try:
                await asyncio.wait({starting, seen}, return_when=asyncio.FIRST_COMPLETED)
                if not (seen.done() and seen.result()):
                    # a late or lost COMMAND_ACK: the mode says whether it took effect
                    with contextlib.suppress(LinkTimeoutError):
                        require_accepted(await starting, "MISSION_START")
                accepted = await seen
            finally:
                for task in (starting, seen):
                    if not task.done():
                        task.cancel()
                await asyncio.gather(starting, seen, return_exceptions=True)
            if not accepted:
                message = f"the vehicle did not return to its mission mode within " \
                          f"{_MODE_WAIT_S:g} s of MISSION_START"
            confirmed = confirmed or self._seq() == cmd.seq
        except CompanionError as exc:
            message = str(exc)
        self._post(ResumeDone(time_s=link.now_s(), op_id=cmd.op_id, seq=cmd.seq,
                              accepted=accepted, confirmed=confirmed,
                              elapsed_s=link.now_s() - t0, message=message))

    async def _verify(self, cmd: VerifyMission) -> None:
        link = self.link
        try:
            got = await self.client.download()
        except (MissionUploadError, LinkError) as exc:
            self._post(VerifyDone(time_s=link.now_s(), op_id=cmd.op_id, mismatches=(),
                                  message=str(exc)))
            return
        skip = 1 if self.flavour.has_home_at_seq0 else 0
        problems = item_mismatches(cmd.items[skip:], got.items[skip:],
                                   storage=self.client.storage)
        self._post(VerifyDone(time_s=link.now_s(), op_id=cmd.op_id,
                              mismatches=tuple(problems)))

    # -- the run --------------------------------------------------------------------------
    async def run(self) -> FlightReport:
        """Plan, upload, launch and fly until the controller finishes (module notes).

        Raises :class:`FlightEnded` (a :class:`~companion.errors.CompanionError`) when the
        flight ended without reaching the goal, except on an interrupt: then the report
        says ``finish_reason`` INTERRUPTED."""
        sensing = [asyncio.create_task(self._sensor_feed())] if self.sensor.messages else []
        try:
            return await self._run(sensing)
        finally:
            for t in sensing:
                t.cancel()
            await asyncio.gather(*sensing, return_exceptions=True)

    async def _run(self, sensing: list[asyncio.Task[None]]) -> FlightReport:
        link, opts = self.link, self.options
        await telemetry.request_streams(link)
        state = await telemetry.wait_ready(link, timeout_s=opts.ready_timeout_s)
        assert state.position is not None
        start = self.frame.to_local(state.position.lat_deg, state.position.lon_deg)
        home = _home(link, self.frame, start)
        self._home_alt_m = home.alt_amsl_m
        ctrl = FlightController(ControllerSetup(
            world=self.world, vehicle=self.vehicle, flavour=self.flavour, frame=self.frame,
            home=home, start_m=start,
            sensor_range_m=self.sensor.range_m, options=opts.for_controller()))
        self.controller = ctrl
        self.report = ctrl.report
        ctrl.sense_at_start(self.sensor.sense(start) + tuple(self._early))
        self._early.clear()
        loop = asyncio.get_running_loop()
        interrupt = False
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.add_signal_handler(signal.SIGINT, lambda: self._post(
                Interrupted(time_s=link.now_s())))
            interrupt = True
        # Positions only once the vehicle is launched: before that the controller has no use
        # for them, and handling hundreds a second (a SITL speed-up) beside the initial
        # transfer made it miss the stub's vehicle-time deadlines on a busy machine.
        feeders = [asyncio.create_task(self._ticks())]
        try:
            try:
                self._execute(ctrl.start(time_s=link.now_s()))
                while self._finish is None:
                    if len(feeders) == 1 and ctrl.state is not FlightState.STARTING:
                        feeders += [asyncio.create_task(self._positions()),
                                    asyncio.create_task(self._mission_ends()),
                                    asyncio.create_task(self._traffic_feed())]
                    done = [t for t in feeders + sensing if t.done()]
                    if done:
                        done[0].result()  # a feeder's error (the link failed) ends the flight
                    item = await self._events.get()
                    events = self._state_event() if item is None else [item]
                    for event in events:
                        if self._finish is None:
                            self._execute(ctrl.handle(event))
            except (CompanionError, asyncio.CancelledError):
                raise
            except Exception as exc:  # a bug: never a traceback, never a flight left unwatched
                raise await self._controller_failed(exc) from exc
        finally:
            if interrupt:
                loop.remove_signal_handler(signal.SIGINT)
            for t in feeders:
                t.cancel()
            await asyncio.gather(*feeders, return_exceptions=True)
            # never cut a transfer short: let the operations running now finish — within
            # _SETTLE_OPS_S, and not at all when the link is gone (a transfer retrying on a
            # dead link would hold the exit); then they are cancelled (the vehicle keeps
            # what it accepted last)
            if self._ops:
                gone = self._finish is not None and self._finish.reason is FinishReason.LINK_GONE
                _done, pending = await asyncio.wait(list(self._ops),
                                                    timeout=0.0 if gone else _SETTLE_OPS_S)
                for t in pending:
                    t.cancel()
                await asyncio.gather(*pending, return_exceptions=True)
                if pending:
                    self.say(f"\nwarning: {len(pending)} operation(s) still running "
                             f"{_SETTLE_OPS_S:g} s after the flight ended were cancelled")
        fin = self._finish
        assert fin is not None
        if fin.wait_landed:
            await self._wait_landed()
        if fin.reason in (FinishReason.GOAL_REACHED, FinishReason.INTERRUPTED):
            return self.report
        if fin.reason in (FinishReason.LINK_GONE, FinishReason.TIMEOUT):
            raise _FlightTimeout(f"{fin.message} on {link.url}{link.silence_note()}",
                                 reason=fin.reason)
        raise FlightEnded(fin.message, reason=fin.reason)

    async def _controller_failed(self, exc: Exception) -> ControllerFailed:
        """The controller (or the shell) raised: the flight is no longer watched, so the
        vehicle, when it flies in the companion's modes, is told to hold where it is
        (DO_REPOSITION at its position: PX4 Hold, ArduPilot GUIDED) and the pilot to take
        over. A pilot's mode is left alone. The traceback goes to the log (DEBUG)."""
        log.debug("the flight controller failed", exc_info=exc)
        what = f"internal error in the flight controller ({type(exc).__name__}: {exc})"
        ctrl = self.controller
        packet = self.link.latest(m.GlobalPositionInt)
        if ctrl is None or ctrl.state is FlightState.STARTING or packet is None \
                or not isinstance(packet.message, m.GlobalPositionInt):
            return ControllerFailed(f"{what}; the vehicle was not launched")
        mode = self._mode()
        if mode is not None and not (mode.mission or mode.hold):
            return ControllerFailed(f"{what}; the vehicle flies in a mode that is not the "
                                    f"companion's: left as it is")
        pos = telemetry.Position.from_message(packet.message, packet.time_s)
        here = self.frame.to_local(pos.lat_deg, pos.lon_deg)
        radius = hold_radius_m(self.vehicle)
        hold = HoldAt(op_id=-1, method=HoldMethod.REPOSITION, center_m=here, radius_m=radius,
                      clockwise=True, rel_alt_m=pos.rel_alt_m,
                      reason="the flight controller failed")
        where = f"({here[0]:.0f}, {here[1]:.0f}) m, radius {radius:.0f} m"
        try:
            require_accepted(await command_hold(self.link, self.frame, hold),
                             "DO_REPOSITION (hold)")
            told = f"the vehicle was told to hold where it is, at {where} (accepted)"
        except CompanionError as err:
            told = f"the hold where it is, at {where}, was NOT accepted ({err})"
        return ControllerFailed(f"{what}; {told}: take over the vehicle (the traceback: "
                                f"--log-level DEBUG)")

    async def _wait_landed(self, timeout_s: float = 60.0) -> None:
        deadline = self.link.now_s() + timeout_s
        while self.link.now_s() < deadline:
            ext = _latest(self.link, m.ExtendedSysState)
            if ext is not None and ext.landed_state == _LANDED_ON_GROUND:
                self.say("\nlanded")
                return
            await asyncio.sleep(0.1)
        self.say("\nwarning: not seen landed within 60 s")


async def fly(link: Link, world: World, vehicle: VehicleProfile, sensor: Sensor,
              frame: LocalFrame, *, options: FlyOptions = FlyOptions(),
              progress: Callable[[str], None] | None = None) -> FlightReport:
    """Plan, upload, arm, start and fly to the goal, replanning with DETG-TG (module notes).

    ``link`` must have identified the vehicle (:meth:`~companion.link.Link.wait_vehicle`).
    Raises :class:`FlightEnded` / other :class:`~companion.errors.CompanionError`
    subclasses on failures that end the flight (no initial route, refused arming, link
    gone for ``give_up_s``, timeout, the pilot's mode change).
    """
    flight = Flight(link, world, vehicle, sensor, frame, options, progress)
    return await flight.run()
