"""In-flight replanning: the loop around :mod:`mission.detg_tg` that ``companion fly`` runs.

Two layers (STYLE §22, pure core and thin shell):

* :class:`RouteKeeper` is pure: it holds the route the vehicle is flying, the obstacles
  known so far, and decides — from the position and course the vehicle *reports* and the
  mission item it is flying to — whether to replan and what the new route is.
* :func:`fly` is the asyncio shell: plan, upload, arm, start, monitor GLOBAL_POSITION_INT,
  sense, replan, upload the new remaining route, set the current item, confirm, log.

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
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from companion import messages as m
from companion import telemetry
from companion.commands import command_long, require_accepted
from companion.errors import CompanionError, LinkError, LinkTimeoutError, MissionUploadError
from companion.frames import LocalFrame, e7_to_deg
from companion.link import Link
from companion.messages import Flavour
from companion.mission_items import (
    Finish,
    HomeLocation,
    MissionOptions,
    build_mission,
    for_vehicle,
    item_mismatches,
    tail_fillers,
    with_current,
    with_fillers,
)
from companion.modes import FlightMode, flight_mode
from companion.sensor import Sensor
from companion.upload import MissionClient, replace_mission
from mission.detg_tg import hold_point
from mission.flight_route import (
    Decision,
    ReplanFailure,
    RouteKeeper,
    RouteReason,
    Strategy,
    first_not_passed,
    hold_radius_m,
)
from mission.geometry import Point, path_length_m
from mission.loiter import Loiter
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World

__all__ = [
    "Decision",
    "Flight",
    "FlightReport",
    "FlyOptions",
    "ReplanFailure",
    "ReplanRecord",
    "RouteKeeper",
    "Strategy",
    "TrackPoint",
    "first_not_passed",
    "fly",
    "record_position",
]

log = logging.getLogger(__name__)

CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
_LANDED_ON_GROUND = 1
_SAFETY_ARMED = 128
_MIN_COURSE_SPEED_MPS = 2.0
#: DO_SET_MISSION_CURRENT after an in-flight upload: short attempts, the item worked out
#: again before each (Flight._make_current); 12 x 0.5 s, the 6 s of 4 x 1.5 s before.
_SET_CURRENT_ATTEMPTS = 12
_SET_CURRENT_TIMEOUT_S = 0.5
#: the flight record keeps a position every this many metres / vehicle seconds (Flight._record)
_TRACK_SPACING_M = 25.0
_TRACK_PERIOD_S = 5.0
#: most filler items put in front of an extension to keep its numbering (Flight._aligned_fillers)
_MAX_FILLERS = 16
#: how long a mode change waits for the autopilot's word that its mission ended
_MODE_GRACE_S = 1.5



# ---------------------------------------------------------------------------------------
# The asyncio shell
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class FlyOptions:
    """How :func:`fly` behaves."""

    strategy: Strategy = Strategy.AUTO
    finish: Finish | None = None
    ready_timeout_s: float = 60.0
    link_loss_s: float = 3.0
    give_up_s: float = 60.0
    timeout_s: float | None = None
    progress_period_s: float = 0.5
    verify_replans: bool = True
    initial_latency_s: float = 0.25
    detour_limit: float | None = 1.3


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """One reported position: wall seconds since the start command, the vehicle's own
    boot time, local metres, altitude above home, the mission item it flies to."""

    t_s: float
    boot_s: float
    x_m: float
    y_m: float
    rel_alt_m: float
    seq: int


@dataclass(frozen=True, slots=True)
class ReplanRecord:
    """One replan as logged."""

    index: int
    t_s: float
    boot_s: float
    reason: str
    trigger: tuple[str, ...]
    position_m: Point
    plan_ms: float
    ack_ms: float
    current_ms: float
    verify_ms: float
    planner: str
    note: str
    items: int
    first_seq: int
    ok: bool = True
    message: str = ""


@dataclass
class FlightReport:
    """What :func:`fly` did."""

    flavour: str
    strategy: str
    reached_goal: bool = False
    message: str = ""
    initial_route_m: list[Point] = field(default_factory=list)
    routes_m: list[list[Point]] = field(default_factory=list)
    track: list[TrackPoint] = field(default_factory=list)
    replans: list[ReplanRecord] = field(default_factory=list)
    sensed: list[str] = field(default_factory=list)
    unsensed: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    time_scale: float = 1.0
    link_losses: int = 0
    #: times the vehicle was taken back into AUTO after its mission ran out (module notes)
    mode_recoveries: int = 0

    @property
    def flown_m(self) -> float:
        """Length of the reported track."""
        return path_length_m(np.array([(p.x_m, p.y_m) for p in self.track]).reshape(-1, 2))


@dataclass
class _Mission:
    """The mission the vehicle holds, as the keeper's route maps onto its items."""

    route: list[Point]
    takeoff: bool
    home_shift: int
    items: tuple[m.MissionItem, ...]
    fillers: int = 0  # copies of route[1]'s item in front of it (Flight._aligned_fillers)

    def target_index(self, vehicle_seq: int) -> int:
        plan_seq = vehicle_seq - self.home_shift - self.fillers
        if self.takeoff and plan_seq <= 0:
            return 1
        return max(1, min(plan_seq - (1 if self.takeoff else 0) + 1, len(self.route)))

    def vehicle_seq(self, route_index: int) -> int:
        return route_index - 1 + (1 if self.takeoff else 0) + self.home_shift + self.fillers

    @property
    def in_takeoff_seq(self) -> int | None:
        return self.home_shift if self.takeoff else None


class _Clock:
    """The vehicle's time scale: its ``time_boot`` against our clock (SITL speed-up)."""

    def __init__(self) -> None:
        self._samples: list[tuple[float, float]] = []
        self.scale = 1.0

    def add(self, boot_s: float, now_s: float) -> None:
        self._samples.append((boot_s, now_s))
        while len(self._samples) > 2 and now_s - self._samples[0][1] > 3.0:
            self._samples.pop(0)
        b0, t0 = self._samples[0]
        if now_s - t0 > 0.5 and boot_s > b0:
            self.scale = max(0.1, (boot_s - b0) / (now_s - t0))




def record_position(track: list[TrackPoint], point: TrackPoint) -> None:
    """Add a reported position to a flight record, thinned: the latest position is always
    the last entry, and it stays when the next one arrives if it lies ``_TRACK_SPACING_M``
    from the entry before, is ``_TRACK_PERIOD_S`` of vehicle time later, or the item flown
    to changes (10 Hz positions at 20 m/s were ~8 MB per flight hour; about a tenth now).

    >>> track: list[TrackPoint] = []
    >>> for i in range(101):
    ...     record_position(track, TrackPoint(i / 10, i / 10, 2.0 * i, 0.0, 100.0, 1))
    >>> [p.x_m for p in track]
    [0.0, 26.0, 52.0, 78.0, 104.0, 130.0, 156.0, 182.0, 200.0]
    """
    if len(track) >= 2:
        kept, last = track[-2], track[-1]
        if (last.seq == kept.seq == point.seq
                and math.hypot(last.x_m - kept.x_m, last.y_m - kept.y_m) < _TRACK_SPACING_M
                and last.boot_s - kept.boot_s < _TRACK_PERIOD_S):
            track[-1] = point
            return
    track.append(point)




def _course(pos: telemetry.Position) -> float | None:
    """Course over ground in the local frame (radians from east, counter-clockwise)."""
    if pos.ground_speed_mps >= _MIN_COURSE_SPEED_MPS:
        return math.atan2(pos.vn_mps, pos.ve_mps)
    if pos.heading_deg is not None:
        return math.radians(90.0 - pos.heading_deg)
    return None


def _home(link: Link, frame: LocalFrame, start_m: Point) -> HomeLocation:
    packet = link.latest(m.HomePosition)
    if packet is not None and isinstance(packet.message, m.HomePosition):
        h = packet.message
        return HomeLocation(e7_to_deg(h.latitude), e7_to_deg(h.longitude), h.altitude / 1000.0)
    lat, lon = frame.to_latlon(*start_m)
    return HomeLocation(lat, lon, frame.alt0_m)


def _current_seq(link: Link) -> int | None:
    packet = link.latest(m.MissionCurrent)
    if packet is None or not isinstance(packet.message, m.MissionCurrent):
        return None
    return packet.message.seq


async def _wait_current(link: Link, seq: int, timeout_s: float) -> bool:
    try:
        await link.recv(m.MissionCurrent, what=f"MISSION_CURRENT {seq}", timeout_s=timeout_s,
                        condition=lambda msg: isinstance(msg, m.MissionCurrent)
                        and msg.seq == seq, source=link.vehicle_source())
    except LinkTimeoutError:
        return False
    return True


class Flight:
    """One ``companion fly`` run; :attr:`report` holds what happened so far (also after an
    exception ended the flight)."""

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
        self.home_shift = 1 if self.flavour.has_home_at_seq0 else 0
        self.finish = options.finish or Finish.default_for(vehicle)
        self.clock = _Clock()
        self.latency_s = options.initial_latency_s
        self.report = FlightReport(self.flavour.value, "")
        self.keeper: RouteKeeper | None = None
        self.mission: _Mission | None = None
        self.home = HomeLocation(frame.lat0_deg, frame.lon0_deg, frame.alt0_m)
        self.t_start = link.now_s()
        self._last_progress = -math.inf
        self._retry_after = -math.inf
        self._closest_goal_m = math.inf
        self._finish_item_since_s: float | None = None
        self._seen_mission_mode = False
        self._left_mode_since: float | None = None
        self._mission_ended_seen = False
        self._mission_since_s = -math.inf  # when the upload of the mission it holds began
        # The replan being uploaded; positions keep being read and sensed meanwhile.
        self._uploading: asyncio.Task[None] | None = None
        self._rebase_due = False  # the last upload could not take effect from where it was

    def say(self, text: str) -> None:
        log.info("%s", text)
        if self.progress is not None:
            self.progress(text)

    # -- mission building -----------------------------------------------------------------
    def _items(self, route: Sequence[Point], *, takeoff: bool
               ) -> tuple[tuple[m.MissionItem, ...], Loiter | None]:
        """The mission for ``route`` (``route[0]`` where it was planned from), ending in the
        finish item — a loiter where its circle is clear (:meth:`_loiter_options`) — and
        the fixed wing's finish orbit when it has one."""
        finish = self.finish
        if math.dist(route[-1], self.world.goal_m) > 1e-6:
            finish = Finish.LOITER  # hold at the end of a partial route, never land there
        pts = list(route)
        options = MissionOptions(takeoff=takeoff, finish=finish)
        loiter = None
        if finish is Finish.LOITER:
            options, hold, loiter = self._loiter_options(route, options)
            if hold is not None:
                pts.append(hold)
        items = build_mission(np.array(pts), self.frame, self.vehicle, options)
        return for_vehicle(items, self.flavour, self.home), loiter

    def _loiter_options(self, route: Sequence[Point], options: MissionOptions
                        ) -> tuple[MissionOptions, Point | None, Loiter | None]:
        """Where the finish loiter goes. A tangent-graph route ends on an inflated outline,
        so a loiter centred there would circle into the obstacle. A fixed wing orbits on a
        circle through the end point, tangent to the last leg, on a side where the circle
        is clear — or, when neither is, through a point further on along the last leg
        (up to two loiter radii; that point is returned and becomes a waypoint)
        (:func:`mission.loiter.tangent_loiter`; in the unknown world all of it inside
        what the sensor has seen from ``route[0]``). Otherwise (a multirotor, or no side
        clear) the vehicle holds at the first point back along the route where the disc it
        may use settling is clear (:func:`mission.detg_tg.hold_point`), which is returned
        to be appended to the route."""
        known = self.keeper.known if self.keeper is not None else self.world.inflated()
        loiter = self.keeper.loiter_for(route) if self.keeper is not None else None
        if loiter is not None:
            entry = loiter.entry_m if math.dist(loiter.entry_m, route[-1]) > 1e-6 else None
            return replace(options, loiter_radius_m=loiter.radius_m,
                           loiter_center_m=loiter.center_m,
                           loiter_clockwise=loiter.clockwise), entry, loiter
        radius = hold_radius_m(self.vehicle)
        hold = hold_point(route, known, radius_m=radius, bounds_m=self.world.bounds_m)
        if hold is None:
            self.say(f"warning: no clear place to hold at the end of the route (no clear "
                     f"tangent orbit, no {radius:.0f} m disc on the route); the vehicle "
                     f"loiters at its end if the next upload is late")
            return options, None, None
        return options, hold if math.dist(hold, route[-1]) > 1e-6 else None, None

    async def upload_initial(self, decision: Decision) -> None:
        assert self.keeper is not None
        items, loiter = self._items(decision.route_m, takeoff=True)
        rep = await replace_mission(self.client, items, verify=True)
        self.mission = _Mission(list(decision.route_m), True, self.home_shift, items)
        self._mission_since_s, self._mission_ended_seen = self.link.now_s(), False
        self.keeper.accept(decision, hold=loiter)
        self.report.initial_route_m = list(decision.route_m)
        self.report.routes_m.append(list(decision.route_m))
        self.say(f"mission: {len(items)} items uploaded in {rep.upload.duration_s:.3f} s, "
                 f"verified in {rep.verify_duration_s:.3f} s ({decision.planner}, "
                 f"{path_length_m(np.array(decision.route_m)) / 1000:.2f} km, plan "
                 f"{decision.plan_ms:.1f} ms)")

    async def apply(self, decision: Decision, pos_m: Point, boot_s: float) -> None:
        """Upload a replanned remaining route and make its first item current."""
        assert self.keeper is not None and self.mission is not None
        link = self.link
        t0 = link.now_s()
        items, loiter = self._items(decision.route_m, takeoff=False)
        pad = self._aligned_fillers(decision, items)
        if pad:
            items = with_fillers(items, self.home_shift, pad)
        tail = self._tail_fillers(items)
        if tail:
            items = with_fillers(items, len(items) - 1, tail)
        first = self.home_shift + pad  # vehicle seq of route[1]
        if not self.flavour.has_home_at_seq0:
            items = with_current(items, first)
        previous = self.mission.items
        try:
            rep = await replace_mission(self.client, items, previous=previous, verify=False)
        except MissionUploadError as exc:
            self._log_failure(decision.reason.value, decision.trigger, pos_m, boot_s,
                              decision.plan_ms, f"upload failed, old mission kept: {exc}")
            self._retry_after = link.now_s() + 1.0
            return
        t_ack = link.now_s()
        new = _Mission(list(decision.route_m), False, self.home_shift, items, pad)
        self.mission = new
        # from the upload's start: the vehicle may finish the mission it holds (and the
        # hybrid of both) before our ACK arrives, or while a lost ACK is settled
        self._mission_since_s, self._mission_ended_seen = t0, False
        self.keeper.accept(decision, hold=loiter)
        self.report.routes_m.append(list(decision.route_m))
        target = first + self._passed_items(decision.route_m)
        confirmed = False
        pose = self._latest_pose()
        if (decision.reason is not RouteReason.TRANSITION and pose is not None
                and not self.keeper.transition_ok(pose[0], pose[1], new.target_index(target))):
            # Planned for where the vehicle was: from where it is now the way to the item
            # is blocked or its turn is not the autopilot's to fly. Leave the vehicle on what
            # it flies (on ArduPilot the cached item) and plan again from here at once —
            # once: a route planned that way is made current as it is (no thrashing).
            self._rebase_due = True
            self.say(f"new mission uploaded; item {target} not made current: the vehicle at "
                     f"({pose[0][0]:.0f}, {pose[0][1]:.0f}) m cannot turn onto it clear of "
                     f"the obstacles; replanning from there")
        elif (not self.flavour.has_home_at_seq0 or pad) and target == first:
            # PX4 takes the current flag of the upload; on ArduPilot the aligned mission
            # goes on from the item the vehicle is flying to
            confirmed = await _wait_current(link, target, 1.0)
        if not confirmed and not self._rebase_due:
            target, confirmed = await self._make_current(first, decision.route_m)
        t_cur = link.now_s()
        verify_ms = 0.0
        if self.options.verify_replans:
            try:
                got = await self.client.download()
                verify_ms = got.duration_s * 1e3
                skip = self.home_shift
                problems = item_mismatches(items[skip:], got.items[skip:])
                if problems:
                    self.say(f"warning: mission read back differs: {'; '.join(problems[:3])}")
            except (MissionUploadError, LinkError) as exc:
                self.say(f"warning: read-back of the new mission failed: {exc}")
        latency = (t_cur - t0) + decision.plan_ms / 1e3
        self.latency_s = 0.5 * self.latency_s + 0.5 * latency
        rec = ReplanRecord(
            index=len(self.report.replans) + 1, t_s=t0 - self.t_start, boot_s=boot_s,
            reason=decision.reason.value, trigger=decision.trigger, position_m=pos_m,
            plan_ms=decision.plan_ms, ack_ms=(t_ack - t0) * 1e3,
            current_ms=(t_cur - t0) * 1e3 if confirmed else math.nan,
            verify_ms=verify_ms, planner=decision.planner, note=decision.note,
            items=len(items), first_seq=target, message=f"{rep.upload.resends} resends")
        self.report.replans.append(rec)
        trig = f" by {', '.join(decision.trigger)}" if decision.trigger else ""
        self.say(f"replan {rec.index} ({decision.reason.value}{trig}) at t={rec.t_s:.1f} s "
                 f"(vehicle {boot_s:.0f} s) from ({pos_m[0]:.0f}, {pos_m[1]:.0f}) m: plan "
                 f"{rec.plan_ms:.1f} ms, ACK {rec.ack_ms:.0f} ms, current item {target} "
                 f"confirmed {rec.current_ms:.0f} ms, {len(items)} items, {decision.planner}"
                 + (f"; {decision.note}" if decision.note else ""))

    def _aligned_fillers(self, decision: Decision, items: Sequence[m.MissionItem]) -> int:
        """How many filler items put the new route's first item at the vehicle's current seq.

        ArduPilot keeps flying its cached item after an in-flight upload, then takes the
        *new* mission's next seq (INTEROP §7). A leg extension starts with the very item the
        vehicle flies to; numbered at the same seq, that hybrid is the new mission itself,
        so no DO_SET_MISSION_CURRENT is needed (a lost one made the plane skip or run out
        of items; a set one restarts the leg from wherever the plane is, which near a
        tangent point cuts the safety margin). The fillers are copies of that first item.
        0 when not applicable (PX4, a conflict replan, another item, more than
        ``_MAX_FILLERS``)."""
        if (not self.flavour.has_home_at_seq0 or decision.reason is not RouteReason.EXTEND
                or self.mission is None or len(items) <= self.home_shift):
            return 0
        seq = _current_seq(self.link)
        if seq is None or not 0 <= seq < len(self.mission.items):
            return 0
        pad = seq - self.home_shift
        cached, first = self.mission.items[seq], items[self.home_shift]
        if not 0 < pad <= _MAX_FILLERS or (cached.command, cached.x, cached.y) != (
                first.command, first.x, first.y):
            return 0
        return pad

    def _tail_fillers(self, items: Sequence[m.MissionItem]) -> int:
        """Copies of the final orbit that keep an ArduPilot mission going past the vehicle's
        cached seq (:func:`companion.mission_items.tail_fillers`); 0 on PX4. The cached
        item is one of the mission it holds, so its last seq bounds it: MISSION_CURRENT
        comes at 1 Hz and may be lost, and a stale one let a cut-back mission end under a
        plane that then went to RTL."""
        if not self.flavour.has_home_at_seq0 or self.mission is None:
            return 0
        held = self.mission.items
        n = len(held)  # without its own copies of the orbit (one may have been jumped to)
        while n >= 2 and (held[n - 1].command, held[n - 1].x, held[n - 1].y) == (
                held[n - 2].command, held[n - 2].x, held[n - 2].y):
            n -= 1
        seq = max(_current_seq(self.link) or 0, n if n < len(held) else n - 1)
        return tail_fillers(items, seq, max_count=_MAX_FILLERS)

    async def _make_current(self, first: int, route: Sequence[Point]) -> tuple[int, bool]:
        """Make the first item of the new route the vehicle has not passed current (vehicle
        seq ``first`` is ``route[1]``); (the item, confirmed). Every attempt works the item
        out again from the latest position — on a lossy link a lost command or ACK costs an
        attempt's timeout, which at a SITL speed-up is hundreds of metres of flight — and
        the attempts are short (the command is idempotent) so a lost one costs little."""
        target = first
        for _ in range(_SET_CURRENT_ATTEMPTS):
            target = first + self._passed_items(route)
            try:
                await self.client.set_current(target, timeout_s=_SET_CURRENT_TIMEOUT_S,
                                              retries=0, confirm=True)
                return target, True
            except LinkTimeoutError:
                continue
            except (MissionUploadError, LinkError) as exc:
                self.say(f"warning: new mission uploaded but item {target} was not made "
                         f"current: {exc}")
                return target, False
        self.say(f"warning: new mission uploaded but item {target} was not confirmed "
                 f"current after {_SET_CURRENT_ATTEMPTS} attempts of "
                 f"{_SET_CURRENT_TIMEOUT_S:g} s")
        return target, False

    def _latest_pose(self) -> tuple[Point, float | None] | None:
        """The vehicle's latest local position and course (None before any position)."""
        latest = self.link.latest(m.GlobalPositionInt)
        if latest is None or not isinstance(latest.message, m.GlobalPositionInt):
            return None
        pos = telemetry.Position.from_message(latest.message, latest.time_s)
        return self.frame.to_local(pos.lat_deg, pos.lon_deg), _course(pos)

    def _passed_items(self, route: Sequence[Point]) -> int:
        """How many of the new route's items (``route[1:]``) the vehicle has reached or
        passed since the route was planned from ``route[0]``: it kept flying while we
        planned and uploaded (seconds on a lossy link, and far more of flight at a SITL
        speed-up), and sending it back to an item behind it would make a fixed wing turn
        round — through whatever it has just flown past. ``len(route) - 1`` when it passed
        them all: the finish (or hold) item is next."""
        latest = self.link.latest(m.GlobalPositionInt)
        if latest is None or not isinstance(latest.message, m.GlobalPositionInt):
            return 0
        now = self.frame.to_local(e7_to_deg(latest.message.lat), e7_to_deg(latest.message.lon))
        return first_not_passed(route, now, 1, self.vehicle.acceptance_radius_m) - 1

    def _log_failure(self, reason: str, trigger: tuple[str, ...], pos_m: Point, boot_s: float,
                     plan_ms: float, message: str) -> None:
        rec = ReplanRecord(len(self.report.replans) + 1, self.link.now_s() - self.t_start,
                           boot_s, reason, trigger, pos_m, plan_ms, math.nan, math.nan, 0.0,
                           "", "", 0, -1, ok=False, message=message)
        self.report.replans.append(rec)
        self.say(f"warning: replan ({reason}) failed: {message}; the vehicle keeps its mission")

    # -- the loop -------------------------------------------------------------------------
    def _lead_m(self, speed_mps: float) -> float:
        margin = (self.vehicle.min_turn_radius_m if self.vehicle.type is VehicleType.FIXED_WING
                  else self.vehicle.acceptance_radius_m)
        return speed_mps * self.clock.scale * 2.0 * self.latency_s + margin

    def _progress_line(self, now: float, pos_m: Point, seq: int) -> None:
        if self.progress is None or now - self._last_progress < self.options.progress_period_s:
            return
        self._last_progress = now
        assert self.keeper is not None and self.mission is not None
        r = self.mission.target_index(seq)
        ahead = [pos_m, *self.mission.route[r:]]
        to_go = path_length_m(np.array(ahead)) if len(ahead) > 1 else 0.0
        if not self.keeper.at_goal_route:
            to_go = math.dist(pos_m, self.world.goal_m)
        self.progress(f"\rt {now - self.t_start:6.1f} s  pos ({pos_m[0] / 1000:7.2f}, "
                      f"{pos_m[1] / 1000:7.2f}) km  to go {to_go / 1000:7.2f} km  item {seq}  "
                      f"replans {sum(1 for r in self.report.replans if r.ok)}  sensed "
                      f"{len(self.keeper.sensed)}  x{self.clock.scale:.0f}")

    def _finished(self, pos_m: Point, seq: int, boot_s: float) -> bool:
        """The autopilot has moved on from the goal waypoint (to the finish item), and the
        vehicle has been within the acceptance radius of the goal — or, since a fixed wing
        moves on when it passes the waypoint's finish line, possibly well to the side of it,
        has flown one full finish orbit since (its circle passes through the goal or the
        straight extension beyond it, :mod:`mission.loiter`; the message gives the closest
        approach)."""
        assert self.mission is not None and self.keeper is not None
        if not self.keeper.at_goal_route or self.mission.target_index(seq) < len(
                self.mission.route):
            self._finish_item_since_s = None
            return False
        if self._finish_item_since_s is None:
            self._finish_item_since_s = boot_s
        if self._closest_goal_m <= self.vehicle.acceptance_radius_m:
            return True
        radius = max(self.vehicle.loiter_radius_m, self.vehicle.acceptance_radius_m)
        orbit_s = 2.0 * math.pi * radius / max(self.vehicle.cruise_speed_mps, 0.1)
        return boot_s - self._finish_item_since_s >= orbit_s

    async def run(self) -> FlightReport:
        link, opts = self.link, self.options
        await telemetry.request_streams(link)
        state = await telemetry.wait_ready(link, timeout_s=opts.ready_timeout_s)
        assert state.position is not None
        start = self.frame.to_local(state.position.lat_deg, state.position.lon_deg)
        self.home = _home(link, self.frame, start)
        self.keeper = RouteKeeper(self.world, self.vehicle, strategy=opts.strategy,
                                  start_m=start, detour_limit=opts.detour_limit,
                                  sensor_range_m=self.sensor.range_m)
        self.report.strategy = self.keeper.strategy.value
        self.keeper.learn(self.sensor.sense(start))
        first = self.keeper.initial_route()
        if isinstance(first, ReplanFailure):
            raise CompanionError(f"no initial route: {first.message}")
        await self.upload_initial(first)
        ack = await command_long(link, CMD_COMPONENT_ARM_DISARM, 1.0, what="arm")
        require_accepted(ack, "arming")
        ack = await command_long(link, CMD_MISSION_START, 0.0, 0.0, what="MISSION_START")
        require_accepted(ack, "MISSION_START")
        self.t_start = link.now_s()
        self.say(f"armed, mission started ({self.flavour.value}, strategy "
                 f"{self.keeper.strategy.value}, R {self.sensor.range_m / 1000:g} km, l "
                 f"{self.vehicle.leg_limit_m / 1000:g} km)")
        try:
            await self._monitor()
        finally:
            await self._settle_upload()
            self.report.wall_s = link.now_s() - self.t_start
            self.report.sensed = [s.label for s in self.keeper.sensed]
            self.report.unsensed = [o.label for o in self.world.unknown_obstacles
                                    if o.label not in self.report.sensed]
            self.report.time_scale = self.clock.scale
        return self.report

    async def _monitor(self) -> None:
        link, opts = self.link, self.options
        assert self.keeper is not None
        lost_since: float | None = None
        with link.subscribe(m.GlobalPositionInt, source=(link.vehicle_source()[0], None)) as sub:
            while True:
                now = link.now_s()
                if opts.timeout_s is not None and now - self.t_start > opts.timeout_s:
                    raise LinkTimeoutError(f"goal not reached within {opts.timeout_s:.0f} s")
                try:
                    await sub.get(opts.link_loss_s)
                except TimeoutError:
                    if lost_since is None:
                        lost_since = now
                        self.report.link_losses += 1
                        self.say(f"\nlink lost: no position for {opts.link_loss_s:.0f} s; the "
                                 f"vehicle flies its last accepted (complete) mission under "
                                 f"its own failsafe; no uploads until the link is back")
                    if link.now_s() - lost_since > opts.give_up_s:
                        raise LinkTimeoutError(
                            f"no position from the vehicle on {link.url} for "
                            f"{opts.give_up_s:.0f} s; giving up (the vehicle keeps its "
                            f"mission and failsafe){link.silence_note()}") from None
                    continue
                if lost_since is not None:
                    self.say(f"link back after {link.now_s() - lost_since:.1f} s")
                    lost_since = None
                packet = link.latest(m.GlobalPositionInt)
                assert packet is not None and isinstance(packet.message, m.GlobalPositionInt)
                pos = telemetry.Position.from_message(packet.message, packet.time_s)
                if await self._on_position(pos):
                    return

    async def _on_position(self, pos: telemetry.Position) -> bool:
        """Handle one reported position; True when the flight is over."""
        assert self.keeper is not None and self.mission is not None
        link = self.link
        now = link.now_s()
        self.clock.add(pos.time_boot_s, pos.time_s)
        local = self.frame.to_local(pos.lat_deg, pos.lon_deg)
        seq = _current_seq(link)
        seq = seq if seq is not None else 0
        record_position(self.report.track, TrackPoint(
            now - self.t_start, pos.time_boot_s, local[0], local[1], pos.rel_alt_m, seq))
        self._closest_goal_m = min(self._closest_goal_m, math.dist(local, self.world.goal_m))
        new = self.keeper.learn(self.sensor.sense(local))
        if new:
            self.say(f"\nsensed {', '.join(new)} at ({local[0]:.0f}, {local[1]:.0f}) m")
        self._progress_line(now, local, seq)
        self._note_mission_end()
        mode = self._mode()
        if mode is not None and mode.mission:
            self._seen_mission_mode = True
        if self._uploading is not None:
            if not self._uploading.done():
                # A replan is being uploaded (slow on a lossy link): keep sensing; obstacles
                # learnt now stay fresh and are checked against the new route once it is
                # accepted.
                return False
            uploading, self._uploading = self._uploading, None
            uploading.result()  # an unexpected error of the upload ends the flight here
        if (mode is not None and not mode.mission and self._seen_mission_mode
                and now >= self._retry_after
                and not (mode.rtl and self.mission.items
                         and self.mission.items[-1].command == m.MavCmd.NAV_RETURN_TO_LAUNCH)):
            # The autopilot's "mission complete" text and its heartbeat in the new mode come
            # in either order: give the evidence a moment before deciding whose change it was.
            if self._left_mode_since is None:
                self._left_mode_since = now
            if self._mission_ended_seen or now - self._left_mode_since >= _MODE_GRACE_S:
                self._uploading = asyncio.create_task(self._left_mission_mode(mode))
            return False
        self._left_mode_since = None
        if self._finished(local, seq, pos.time_boot_s):
            return await self._finish(local)
        if self.mission.in_takeoff_seq == seq or now < self._retry_after:
            return False
        heading = _course(pos)
        r = self.keeper.target_ahead(local, self.mission.target_index(seq),
                                     self.vehicle.acceptance_radius_m)
        lead_m = self._lead_m(pos.ground_speed_mps)
        if self._rebase_due:
            self._rebase_due = False
            decision: Decision | ReplanFailure | None = self.keeper.rebase(
                local, heading, r, lead_m=lead_m)
        else:
            decision = self.keeper.decide(local, heading, r, lead_m=lead_m)
        if decision is None:
            return False
        if isinstance(decision, ReplanFailure):
            self._log_failure(decision.reason.value, decision.trigger, local, pos.time_boot_s, 0.0,
                              decision.message)
            self._retry_after = now + 1.0
            return False
        self._uploading = asyncio.create_task(self.apply(decision, local, pos.time_boot_s))
        return False

    # -- the flight mode -------------------------------------------------------------------
    def _mode(self) -> FlightMode | None:
        packet = self.link.latest(m.Heartbeat)
        if packet is None or not isinstance(packet.message, m.Heartbeat):
            return None
        return flight_mode(self.flavour, packet.message.type, packet.message.custom_mode)

    def _note_mission_end(self) -> None:
        """Remember whether the vehicle said it finished the mission it holds now: since
        that mission was accepted, MISSION_ITEM_REACHED for a seq at or past its last item
        (the cached item of the hybrid may lie past it), or ArduPlane's "Mission complete"
        (either may be lost). Older messages are about older missions (ours grow and
        shrink) and must not turn the pilot's RTL into one we undo."""
        assert self.mission is not None
        since = self._mission_since_s
        reached = self.link.latest(m.MissionItemReached)
        if (reached is not None and isinstance(reached.message, m.MissionItemReached)
                and reached.time_s >= since
                and reached.message.seq >= len(self.mission.items) - 1):
            self._mission_ended_seen = True
        text = self.link.latest(m.StatusText)
        if (text is not None and isinstance(text.message, m.StatusText)
                and text.time_s >= since and "mission complete" in text.message.text.lower()):
            self._mission_ended_seen = True

    async def _left_mission_mode(self, mode: FlightMode) -> None:
        """The vehicle is no longer in its mission mode.

        ArduPlane switches to RTL when its mission runs out — which happens when a new
        mission was uploaded but not yet made current (it flies its cached item, then the
        new mission's next one; past the new mission's end it is finished). That was our
        doing: the companion makes the item ahead of the vehicle current and starts the
        mission again (MAV_CMD_MISSION_START), confirmed from HEARTBEAT. Any other mode
        change — the pilot's switch, a failsafe — is not ours to undo: the flight ends
        with an error and the companion commands nothing more.
        """
        assert self.mission is not None
        if not (mode.rtl and self._mission_ended_seen and self.flavour is Flavour.ARDUPILOT):
            raise CompanionError(
                f"the vehicle left its mission for {mode.describe()} without finishing it: "
                f"the pilot or a failsafe has it; the companion stops commanding it")
        self.say(f"\nthe vehicle went to {mode.describe()} at the end of its mission (the new "
                 f"mission was not current yet); taking it back into AUTO")
        first = self.mission.vehicle_seq(1)
        target, confirmed = await self._make_current(first, self.mission.route)
        try:
            ack = await command_long(self.link, CMD_MISSION_START, 0.0, 0.0,
                                     what="MISSION_START")
        except LinkError as exc:
            self.say(f"warning: could not restart the mission: {exc}; trying again")
            self._retry_after = self.link.now_s() + 1.0
            return
        require_accepted(ack, "MISSION_START")
        deadline = self.link.now_s() + 5.0
        while self.link.now_s() < deadline:
            now_mode = self._mode()
            if now_mode is not None and now_mode.mission:
                self._mission_ended_seen = False
                self.report.mode_recoveries += 1
                self.say(f"back in AUTO, flying item {target}"
                         + ("" if confirmed else " (not confirmed)"))
                return
            await asyncio.sleep(0.05)
        raise CompanionError("the vehicle did not return to AUTO within 5 s of MISSION_START")

    async def _settle_upload(self) -> None:
        """Let a replan's upload finish (never cut a transfer short) when the flight ends."""
        uploading, self._uploading = self._uploading, None
        if uploading is not None:
            await uploading

    async def _finish(self, pos_m: Point) -> bool:
        self.report.reached_goal = True
        self.report.message = (f"goal reached ({self.finish.value} there) after "
                               f"{self.link.now_s() - self.t_start:.1f} s, closest approach "
                               f"{self._closest_goal_m:.0f} m")
        self.say(f"\n{self.report.message}")
        if self.finish is Finish.LAND:
            await self._wait_landed()
        return True

    async def _wait_landed(self, timeout_s: float = 60.0) -> None:
        deadline = self.link.now_s() + timeout_s
        while self.link.now_s() < deadline:
            ext = self.link.latest(m.ExtendedSysState)
            if ext is not None and isinstance(ext.message, m.ExtendedSysState) \
                    and ext.message.landed_state == _LANDED_ON_GROUND:
                self.say("landed")
                return
            await asyncio.sleep(0.1)
        self.say("warning: not seen landed within 60 s")


async def fly(link: Link, world: World, vehicle: VehicleProfile, sensor: Sensor,
              frame: LocalFrame, *, options: FlyOptions = FlyOptions(),
              progress: Callable[[str], None] | None = None) -> FlightReport:
    """Plan, upload, arm, start and fly to the goal, replanning with DETG-TG (module notes).

    ``link`` must have identified the vehicle (:meth:`~companion.link.Link.wait_vehicle`).
    Raises :class:`~companion.errors.CompanionError` subclasses on failures that end the
    flight (no initial route, refused arming, link gone for ``give_up_s``, timeout).
    """
    flight = Flight(link, world, vehicle, sensor, frame, options, progress)
    return await flight.run()
