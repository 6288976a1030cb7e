"""The in-flight controller: a pure state machine from events to commands.

``FlightController.handle(event)`` takes one :mod:`companion.flight_events` event and returns
the commands to execute; it never reads a clock, a socket or a file (the time is in every
event). It plans with :class:`mission.flight_route.RouteKeeper` and builds the mission items
with :mod:`companion.mission_items`. ``docs/flight_controller.md`` has the states, the
transitions and the per-autopilot hold; :mod:`companion.replan` is the asyncio shell.

The policies (issue 12):

* **A conflict is never dropped.** While the mission the vehicle holds crosses a known
  obstacle (``FlightState.RESOLVING``), every failure — an upload not accepted, a mission the
  vehicle may hold only in part, a set-current not confirmed — is followed at once by the
  next attempt, planned again from the vehicle's latest state; from the third attempt on the
  upload holds only the next legs and a clear hold at their end.
* **Time to conflict, in vehicle time.** The distance along the held path to the first
  known (inflated) obstacle is compared with what one more attempt and a hold cost at the
  vehicle's ground speed and time scale (measured latencies); below it the controller
  commands a hold at a place that is itself clear (``FlightState.HOLDING``), and resumes
  the mission once a clear route is uploaded.
* **The pilot.** A mode the companion did not command ends the flight; its own hold mode
  (``FlightMode.hold``) while it holds does not.
"""

from __future__ import annotations

import logging
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from companion.flight_events import (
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
    TrafficHeard,
    UploadDone,
    UploadMission,
    UploadOutcome,
    VehicleState,
    VerifyDone,
    VerifyMission,
)
from companion.flight_record import (
    FlightReport,
    HoldRecord,
    ReplanRecord,
    TrackPoint,
    TrafficConflict,
    record_position,
)
from companion.frames import LocalFrame
from companion.messages import Flavour, MavCmd, MissionItem
from companion.mission_items import (
    Finish as FinishItem,
)
from companion.mission_items import (
    HomeLocation,
    MissionOptions,
    build_mission,
    for_vehicle,
    tail_fillers,
    with_current,
    with_fillers,
)
from companion.stay_watch import StayWatch
from companion.traffic_guard import TrafficGuard
from companion.vehicle_motion import TurnRate
from mission.detg_tg import FLIGHT_DETOUR_LIMIT, hold_return
from mission.flight_route import (
    Decision,
    ReplanFailure,
    RouteKeeper,
    RouteReason,
    Strategy,
    conflict_distance_m,
    first_not_passed,
    hold_radius_m,
)
from mission.geometry import EllipseArray, Point, path_length_m
from mission.hold_place import HoldPlace, hold_place
from mission.loiter import Loiter
from mission.motion import Pose, predicted_poses
from mission.orbit_capture import Orbit
from mission.sensing import SensedObstacle
from mission.track_check import ClearanceTracker, TrackVerdict
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World

__all__ = ["ControllerOptions", "ControllerSetup", "FlightController", "HeldMission",
           "VehicleClock"]

log = logging.getLogger(__name__)

_MIN_COURSE_SPEED_MPS = 2.0
#: one DO_SET_MISSION_CURRENT attempt (short: the item is worked out again before each)
_SET_CURRENT_TIMEOUT_S = 0.5
#: attempts at confirming the item of a leg extension (a conflict is retried for ever)
_SET_CURRENT_ATTEMPTS = 12
#: PX4 takes the upload's current flag; wait this long for MISSION_CURRENT to show it
_FLAGGED_CURRENT_WAIT_S = 1.0
#: most filler items put in front of an extension to keep its numbering
_MAX_FILLERS = 16
#: the mission items a vehicle flies to (their x, y are a place)
_POSITIONED = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_UNLIM, MavCmd.NAV_LAND})
#: spacing of the points along a leg from which an ArduCopter restart is checked
_RESTART_STEP_M = 25.0
#: how many times the cached loiter's stay (two crossings of its circle's time) a vehicle
#: stays round one place far from the waypoint it reports before that is made current again
_STAY_WINDOWS = 2.0
#: how long (vehicle time) a mode change waits for the autopilot's word that its mission
#: ended. ArduPlane sends "Mission complete" (and the last MISSION_ITEM_REACHED) before it
#: switches to RTL, so the word is normally in before the first HEARTBEAT showing RTL; this
#: only covers the two streams' ordering. Vehicle time, not wall: at a speed-up of 20 a
#: 1.5 s wall grace was 30 s of the pilot's RTL turn counted as the companion's flight.
_MODE_GRACE_S = 1.5
#: how far apart (our clock) ArduPlane's "Mission complete" and the first state showing
#: its RTL may come and still be one event: both are sent in the same autopilot tick, the
#: mode only with the next HEARTBEAT (1 Hz), which a lossy link may drop once or twice
_MISSION_END_MATCH_S = 4.0
#: a position older (vehicle time) than the last one arrived out of order and is dropped:
#: its mode and seq are stale too (a late pre-hold state read as a pilot's mode change).
#: Only older positions for this long (our clock) means the vehicle's clock restarted.
_CLOCK_RESTART_AFTER_S = 2.0
#: from this attempt at one conflict on, the upload is only the next legs and a hold
_SHORT_UPLOAD_ATTEMPT = 3
#: how many legs a shortened upload keeps
_SHORT_LEGS = 2
#: a multirotor's braking deceleration for the hold budget (m/s^2)
_BRAKE_MPS2 = 2.5
#: a fixed wing's hold with no orbit that has room to settle waits while the conflict is
#: further than this many times the hold's own cost (``_budget_m``)
_HOLD_DEFER_FACTOR = 2.0
#: wall seconds between a failed upload and the next attempt (stray answers drain): as long
#: as the failed attempt took, at least this, at most _MAX_SETTLE_S
_UPLOAD_SETTLE_S = 0.5
_MAX_SETTLE_S = 3.0
#: attempts at the initial upload (the vehicle is on the ground)
_INITIAL_ATTEMPTS = 5
#: latency samples kept per operation kind
_LATENCY_SAMPLES = 5
#: vehicle seconds between two holds asked for by the same traffic picture (a step aside
#: that is not clear of every prediction is not asked for again at every report)
_TRAFFIC_REHOLD_S = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerOptions:
    """How the controller behaves (the ``fly`` options it needs)."""

    strategy: Strategy = Strategy.AUTO
    finish: FinishItem | None = None
    link_loss_s: float = 3.0
    give_up_s: float = 60.0
    timeout_s: float | None = None
    progress_period_s: float = 0.5
    verify_replans: bool = True
    #: the latency assumed before any was measured (upload, set-current, hold), wall s
    initial_latency_s: float = 0.25
    detour_limit: float | None = FLIGHT_DETOUR_LIMIT


@dataclass(frozen=True, slots=True, kw_only=True)
class ControllerSetup:
    """Everything the controller is built from."""

    world: World
    vehicle: VehicleProfile
    flavour: Flavour
    frame: LocalFrame
    home: HomeLocation
    start_m: Point
    sensor_range_m: float
    options: ControllerOptions = ControllerOptions()


@dataclass(frozen=True, slots=True)
class HeldMission:
    """The mission the vehicle holds, as the keeper's route maps onto its items."""

    route: tuple[Point, ...]
    takeoff: bool
    home_shift: int
    items: tuple[MissionItem, ...]
    fillers: int = 0  # copies of route[1]'s item in front of it

    def target_index(self, vehicle_seq: int) -> int:
        """The route index of the item at ``vehicle_seq``."""
        plan_seq = vehicle_seq - self.home_shift - self.fillers
        if self.takeoff and plan_seq <= 0:
            return 1
        return max(1, min(plan_seq - (1 if self.takeoff else 0) + 1, len(self.route)))

    def vehicle_seq(self, route_index: int) -> int:
        """The vehicle seq of ``route[route_index]``."""
        return route_index - 1 + (1 if self.takeoff else 0) + self.home_shift + self.fillers

    @property
    def in_takeoff_seq(self) -> int | None:
        """The take-off item's seq (None: no take-off item)."""
        return self.home_shift if self.takeoff else None

    def tail_items(self, vehicle_seq: int | None) -> tuple[MissionItem, ...]:
        """The waypoints after the route's last one, from ``vehicle_seq`` on when the
        vehicle already flies them: the way back along the route to the hold place at the
        end of a partial route (:func:`mission.detg_tg.hold_return`), the entry of a
        finish orbit."""
        first = self.vehicle_seq(len(self.route) - 1) + 1
        if vehicle_seq is not None:
            first = max(first, vehicle_seq)
        return tuple(it for it in self.items[first:] if it.command == MavCmd.NAV_WAYPOINT)

    def tail_m(self, frame: LocalFrame, vehicle_seq: int | None) -> list[Point]:
        """:meth:`tail_items` in local metres."""
        return [item_m(frame, it) for it in self.tail_items(vehicle_seq)]

    def path_from_m(self, frame: LocalFrame, position_m: Point, index: int,
                    vehicle_seq: int | None) -> list[Point]:
        """From ``position_m`` straight to ``route[index]``, on along the route and the
        mission's straight legs past it (:meth:`tail_m`)."""
        return [position_m, *self.route[index:], *self.tail_m(frame, vehicle_seq)]

    def end_orbit(self, frame: LocalFrame) -> Orbit | None:
        """The loiter the mission ends on past the route, if any (param3: the radius,
        negative counter-clockwise, on both autopilots)."""
        return first_loiter(self.items[self.vehicle_seq(len(self.route) - 1) + 1:], frame)


def item_m(frame: LocalFrame, item: MissionItem) -> Point:
    """Where a positioned item is, in local metres (its x/y are degE7)."""
    return frame.to_local(item.x / 1e7, item.y / 1e7)


def first_loiter(items: Sequence[MissionItem], frame: LocalFrame) -> Orbit | None:
    """The first NAV_LOITER_UNLIM of ``items`` as an orbit (param3: the radius, negative
    counter-clockwise, on both autopilots), if any."""
    for it in items:
        if it.command == MavCmd.NAV_LOITER_UNLIM:
            return Orbit(item_m(frame, it), abs(it.param3),
                         clockwise=it.param3 >= 0.0)
    return None


class VehicleClock:
    """The vehicle's time scale: its ``time_boot`` against our clock (SITL speed-up).

    ``scale`` is the rate over the last 3 s; ``peak`` the fastest rate over any 0.3 s
    within them — a loaded SITL runs in bursts (x12 one second, x39 the next), and a
    budget in vehicle time must hold for the fast ones."""

    def __init__(self) -> None:
        self._samples: list[tuple[float, float]] = []
        self.scale = 1.0
        self.peak = 1.0

    def add(self, boot_s: float, now_s: float) -> None:
        """One (vehicle time, our time) pair."""
        if self._samples and boot_s < self._samples[-1][0]:
            self._samples.clear()  # the vehicle rebooted
        self._samples.append((boot_s, now_s))
        while len(self._samples) > 2 and now_s - self._samples[0][1] > 3.0:
            self._samples.pop(0)
        b0, t0 = self._samples[0]
        if now_s - t0 > 0.5 and boot_s > b0:
            self.scale = max(0.1, (boot_s - b0) / (now_s - t0))
            peak = self.scale
            j = 0
            for i in range(len(self._samples)):
                bi, ti = self._samples[i]
                while j < len(self._samples) and self._samples[j][1] - ti < 0.3:
                    j += 1
                if j >= len(self._samples):
                    break
                bj, tj = self._samples[j]
                peak = max(peak, (bj - bi) / (tj - ti))
            self.peak = peak


class _Latency:
    """Recent latencies of one operation kind (wall seconds); the estimate is the larger
    of their median and the latest (a loaded machine gets slower before it gets faster)."""

    def __init__(self, initial_s: float) -> None:
        self._samples: list[float] = []
        self._estimate_s = initial_s

    def add(self, seconds: float) -> None:
        if math.isfinite(seconds) and seconds >= 0.0:
            self._samples.append(seconds)
            del self._samples[:-_LATENCY_SAMPLES]
            self._estimate_s = max(statistics.median(self._samples), seconds)

    @property
    def estimate_s(self) -> float:
        return self._estimate_s


@dataclass(frozen=True, slots=True)
class _Pending:
    """A route being uploaded: the decision, where and when it was planned, the mission
    items and the numbering."""

    decision: Decision
    position_m: Point
    boot_s: float
    started_s: float
    items: tuple[MissionItem, ...]
    loiter: Loiter | None
    fillers: int
    first_seq: int
    attempt: int
    checkpoint: object
    #: the fillers put the route's first item at the vehicle's current seq (an aligned
    #: extension: nothing to make current); else they only make the landing safe
    aligned: bool = False


@dataclass(frozen=True, slots=True)
class _Confirming:
    """An accepted route whose first item is being made current."""

    pending: _Pending
    ack_s: float
    resends: int
    attempts: int = 0
    flagged_until_s: float | None = None  # PX4's flagged current: wait for it until then
    current_ok: bool = False  # in the hold: the first item is current, Resume when clear
    #: the seq MISSION_CURRENT showed when the upload was accepted: on ArduPilot that item
    #: is cached from the old mission, so showing it again confirms nothing
    seq_at_accept: int | None = None
    #: the mission whose item the vehicle flies until the new item is current (ArduPilot:
    #: its cached item of the old one)
    flown_items: tuple[MissionItem, ...] = ()


class FlightController:
    """One flight's decisions (module notes; ``docs/flight_controller.md``)."""

    def __init__(self, setup: ControllerSetup) -> None:
        self.setup = setup
        self.world = setup.world
        self.vehicle = setup.vehicle
        self.flavour = setup.flavour
        self.options = setup.options
        self.home_shift = 1 if setup.flavour.has_home_at_seq0 else 0
        self.finish_item = self.options.finish or FinishItem.default_for(setup.vehicle)
        self.keeper = RouteKeeper(setup.world, setup.vehicle, strategy=self.options.strategy,
                                  start_m=setup.start_m, detour_limit=self.options.detour_limit,
                                  sensor_range_m=setup.sensor_range_m)
        self.report = FlightReport(setup.flavour.value, self.keeper.strategy.value)
        self.state = FlightState.STARTING
        self.clock = VehicleClock()
        self.mission: HeldMission | None = None
        self._clearance = ClearanceTracker()
        for o in setup.world.obstacles:
            self._clearance.add_obstacle(o.label, o.ellipse, o.ellipse.inflated(
                setup.world.r_safe_m))
        initial = self.options.initial_latency_s
        self._upload_lat = _Latency(initial)
        self._current_lat = _Latency(initial)
        self._hold_lat = _Latency(initial)
        self._next_op = 1
        self._op: Command | None = None  # the outstanding operation (one at a time) ...
        self._hold_op: HoldAt | None = None  # ... but a hold may overlap an upload
        self._hold_op_started_s = 0.0
        self._hold_budget = (math.inf, math.inf)
        self._op_started_s = 0.0
        self._pending: _Pending | None = None
        self._confirming: _Confirming | None = None
        self._verify_items: tuple[MissionItem, ...] | None = None
        self._last: VehicleState | None = None
        self._last_time_s: float | None = None
        self._older_since_s: float | None = None
        self._resumed: tuple[int, float] | None = None  # an unconfirmed resume's (seq, since)
        #: ArduPilot after an upload: the old mission's items (its cached item may be a
        #: loiter that never completes) and when a set-current was last sent for it
        self._cached_from: tuple[tuple[MissionItem, ...], float, int | None] | None = None
        self._cached_stay: tuple[int, float] | None = None  # (seq, since boot_s) round it
        #: ArduPilot: (seq, the missions the vehicle may have loaded that item from) — the
        #: mission held when it took that seq (it reached the item before, a set-current, a
        #: resume; also an upload on its way or just accepted, whose landing may have come
        #: first). Uploads not made current since do not change it.
        self._loaded: tuple[int, tuple[tuple[MissionItem, ...], ...]] | None = None
        self._accepted: tuple[float, tuple[MissionItem, ...]] | None = None  # (when, old)
        stay_m = self._loiter_stay_m()
        #: a vehicle staying round one place while its item is a waypoint far from there
        self._stay = StayWatch(radius_m=stay_m, window_s=_STAY_WINDOWS * (
            2.0 * stay_m / max(self.vehicle.cruise_speed_mps, 0.1) + 2.0))
        #: where a hold worse than flying on was declined
        self._hold_declined_at: Point | None = None
        self._hold_deferred = False  # a hold waits for an orbit with room (said once)
        self._t_start: float | None = None
        self._lost_since: float | None = None
        self._state_before_loss = FlightState.FLYING
        self._last_progress = -math.inf
        self._retry_after = -math.inf
        self._finish_item_since_s: float | None = None
        self._seen_mission_mode = False
        #: vehicle time (boot_s) of the first state out of the mission mode, not ours
        self._left_mode_since: float | None = None
        self._left_mode_at_s: float | None = None  # ... and when it came (our clock)
        #: when (our clock) the autopilot said the mission it held ran out; None if not
        self._mission_ended_s: float | None = None
        self._mission_since_s = -math.inf
        self._rebase_due = False
        self._mission_unknown = False  # the vehicle may hold a part of some mission
        self._flying_to_m: Point | None = None  # the cached item it flies to, not the route's
        #: the vehicle seq it flies the cached item as, when no set-current follows (an
        #: item not made current): then it goes on to the new mission's next seq
        self._cached_then: int | None = None
        # (vehicle seq, where it was) of an item taken on a resume: its leg starts there
        self._resumed_leg: tuple[int, Point] | None = None
        self._attempt = 0  # attempts at the current conflict
        self._holding: HoldAt | None = None
        self._last_hold: HoldAt | None = None  # the last hold sent, until a resume
        self._interrupted = False
        self._resume_kind = ""  # "hold" or "rtl": what a Resume is taking the vehicle out of
        self._conflict_m = math.inf
        self._initial_retry: tuple[Decision, float] | None = None
        self._resume_wait_since = 0.0
        self._settle_s = _UPLOAD_SETTLE_S
        self._sent_current_seq = -1
        v = setup.vehicle
        self._turn = TurnRate(1.5 * v.cruise_speed_mps / v.min_turn_radius_m
                              if v.type is VehicleType.FIXED_WING and v.min_turn_radius_m > 0
                              else 1.5)
        #: boot_s since which a set-current waits for the moment of its orbit when the way
        #: onto the item is clear (None: not waiting)
        self._current_wait_since: float | None = None
        #: boot_s of the last report when the hold was taken as done: later reports show
        #: whether the vehicle is in it
        self._hold_seen_s: float | None = None
        #: ADS-B traffic (docs/traffic.md) and the vehicle time of the last hold it asked for
        self.traffic = TrafficGuard(setup.vehicle, bounds_m=setup.world.bounds_m)
        self._traffic_hold_s = -math.inf

    # -- helpers --------------------------------------------------------------------------
    def _op_id(self) -> int:
        k = self._next_op
        self._next_op += 1
        return k

    def _t(self, time_s: float) -> float:
        return time_s - (self._t_start if self._t_start is not None else time_s)

    @property
    def holding(self) -> bool:
        """True while the companion's own hold is commanded or held."""
        return self._holding is not None or self._hold_op is not None

    def verdict(self) -> TrackVerdict:
        """The reported track so far against every obstacle known (known and sensed)."""
        return self._clearance.verdict()

    @property
    def conflict_m(self) -> float:
        """Distance along the held path to the first known obstacle (inf: clear)."""
        return self._conflict_m

    def _finish(self, reason: FinishReason, message: str, time_s: float) -> list[Command]:
        self.state = FlightState.DONE
        self.report.finish_reason = reason
        self.report.reached_goal = reason is FinishReason.GOAL_REACHED
        self.report.message = message
        self._close_report(time_s)
        return [Finish(reason=reason, message=message,
                       wait_landed=(reason is FinishReason.GOAL_REACHED
                                    and self.finish_item is FinishItem.LAND))]

    def _close_report(self, time_s: float) -> None:
        r = self.report
        r.wall_s = self._t(time_s)
        r.sensed = [s.label for s in self.keeper.sensed]
        r.sensed_real = [(s.label, s.real) for s in self.keeper.sensed]
        r.unsensed = [o.label for o in self.world.unknown_obstacles if o.label not in r.sensed]
        r.time_scale = self.clock.scale
        r.verdict = self._clearance.verdict()
        r.traffic = list(self.traffic.logs.values())

    # -- the mission ----------------------------------------------------------------------
    def _items(self, route: Sequence[Point], *, takeoff: bool,
               sensed_from_m: Point | None = None
               ) -> tuple[tuple[MissionItem, ...], Loiter | None, list[str]]:
        """The mission for ``route`` (``route[0]`` where it was planned from; the unknown
        world's sensed disc round ``sensed_from_m``, None: ``route[0]``), ending in the
        finish item — a loiter where its circle is clear — and the fixed wing's finish orbit
        when it has one; warnings to say."""
        finish = self.finish_item
        if math.dist(route[-1], self.world.goal_m) > 1e-6:
            finish = FinishItem.LOITER  # hold at the end of a partial route, never land there
        pts = list(route)
        options = MissionOptions(takeoff=takeoff, finish=finish)
        loiter = None
        notes: list[str] = []
        if finish is FinishItem.LOITER:
            loiter = self.keeper.loiter_for(route, sensed_from_m=sensed_from_m)
            if loiter is not None:
                if math.dist(loiter.entry_m, route[-1]) > 1e-6:
                    pts.append(loiter.entry_m)
                options = replace(options, loiter_radius_m=loiter.radius_m,
                                  loiter_center_m=loiter.center_m,
                                  loiter_clockwise=loiter.clockwise)
            else:
                radius = hold_radius_m(self.vehicle)
                back = hold_return(route, self.keeper.known, radius_m=radius,
                                   bounds_m=self.world.bounds_m)
                if back is None:
                    notes.append(f"no clear place to hold at the end of the route (no clear "
                                 f"tangent orbit, no {radius:.0f} m disc on the route); the "
                                 f"vehicle loiters at its end if the next upload is late")
                else:  # back along the route's own legs, never the unverified chord
                    pts += back
        items = build_mission(np.array(pts), self.setup.frame, self.vehicle, options)
        return for_vehicle(items, self.flavour, self.setup.home), loiter, notes

    def _aligned_fillers(self, decision: Decision, items: Sequence[MissionItem],
                         seq: int | None) -> int:
        """How many filler items put an extension's first item at the vehicle's current
        seq on ArduPilot (its cached-item hybrid is then the new mission itself)."""
        if (not self.flavour.has_home_at_seq0 or decision.reason is not RouteReason.EXTEND
                or self.mission is None or len(items) <= self.home_shift or seq is None
                or not 0 <= seq < len(self.mission.items)):
            return 0
        pad = seq - self.home_shift
        cached, first = self.mission.items[seq], items[self.home_shift]
        if not 0 < pad <= _MAX_FILLERS or (cached.command, cached.x, cached.y) != (
                first.command, first.x, first.y):
            return 0
        return pad

    def _landing_fillers(self, decision: Decision, items: Sequence[MissionItem],
                         seq: int | None, aligned: int = 0) -> int:
        """Filler items that make the moment an ArduPilot upload lands safe (``aligned``:
        the :meth:`_aligned_fillers`, kept when they are safe).

        ArduPilot takes a new mission when its last item arrives — seconds before the
        MISSION_ACK reaches us on a slow link — and flies its cached item, then the *new*
        mission's next seq (INTEROP §7). When that next item is not where the new route
        goes on clear of the known obstacles from the cached item, copies of the route's
        first item in front of it put that first item at the next seq: the vehicle goes on
        from the cached item to the new route's start whether or not the set-current
        comes. The vehicle flies on while the upload is on its way, so each later item of
        the held mission it can reach in that time (:meth:`_lead_m`) is such a cached item
        too. (Simulated flight 9748: the upload was accepted after 20.8 s; the multirotor
        had gone on from item 5 of the old mission to item 6, then flew the new mission's
        item 7, the goal, 16 m into an obstacle.) 0 on PX4 (it takes the upload's current
        flag)."""
        st = self._last
        if (not self.flavour.has_home_at_seq0 or self.mission is None or seq is None
                or st is None or not self.home_shift <= seq < len(self.mission.items)):
            return aligned
        later = self._reachable_seqs(st, seq)
        hs = self.home_shift
        # the new route's first item at a seq the vehicle may hold, or at the one after it
        pads = sorted({p for s in (seq, *later) for p in (s - hs, s + 1 - hs)
                       if aligned < p <= _MAX_FILLERS})
        for pad in (aligned, *pads):
            padded = with_fillers(items, hs, pad) if pad else items
            held_clear = (bool(aligned) and pad == aligned) or not math.isfinite(
                self._landing_conflict_m(st, decision.route_m, padded, pad))
            if held_clear and not any(math.isfinite(self._on_from_cached_m(s, padded))
                                      for s in later):
                return pad
        # no numbering is safe from every item it may hold: the one it holds now
        if aligned or not math.isfinite(self._landing_conflict_m(st, decision.route_m,
                                                                 items, 0)):
            return aligned
        pad = seq + 1 - hs
        return pad if 0 < pad <= _MAX_FILLERS else 0

    def _reachable_seqs(self, st: VehicleState, seq: int) -> list[int]:
        """The held mission's waypoints after ``seq`` the vehicle can reach while an upload
        is on its way (:meth:`_lead_m` along the mission from where it is)."""
        assert self.mission is not None
        items = self.mission.items
        reach_m = self._lead_m(max(math.hypot(*st.velocity_mps), self.vehicle.cruise_speed_mps))
        out: list[int] = []
        at = self._waypoint_m(items, seq)
        if at is None:
            return out
        flown_m = math.dist(st.position_m, at)
        for s in range(seq + 1, len(items)):
            nxt = self._waypoint_m(items, s)
            if nxt is None or flown_m > reach_m:
                break  # a loiter (it stays there) or out of reach
            out.append(s)
            flown_m += math.dist(at, nxt)
            at = nxt
        return out

    def _on_from_cached_m(self, seq: int, items: Sequence[MissionItem]) -> float:
        """Distance to the first known obstacle on the way the vehicle flies when ``items``
        land while it flies waypoint ``seq`` of the held mission, from the waypoint before
        it (:meth:`_hybrid_paths`)."""
        assert self.mission is not None
        held = self.mission.items
        at = self._waypoint_m(held, seq)
        before = self._waypoint_m(held, seq - 1)
        assert at is not None and before is not None
        heading = (math.atan2(at[1] - before[1], at[0] - before[0])
                   if math.dist(before, at) > 1e-6 else None)
        orbit = first_loiter(items[seq:], self.setup.frame)
        return min(self._flown_conflict_m(start, heading, path, orbit=orbit)
                   for _offset, start, path in self._hybrid_paths(before, seq, items))

    def _tail_fillers(self, items: Sequence[MissionItem], seq: int | None) -> int:
        """Copies of the final orbit that keep an ArduPilot mission going past the
        vehicle's cached seq; 0 on PX4."""
        if not self.flavour.has_home_at_seq0 or self.mission is None:
            return 0
        held = self.mission.items
        n = len(held)
        while n >= 2 and (held[n - 1].command, held[n - 1].x, held[n - 1].y) == (
                held[n - 2].command, held[n - 2].x, held[n - 2].y):
            n -= 1
        return tail_fillers(items, max(seq or 0, n if n < len(held) else n - 1),
                            max_count=_MAX_FILLERS)

    def _passed_items(self, route: Sequence[Point]) -> int:
        """How many of ``route[1:]`` the vehicle has reached or passed by its latest
        position (it flew on while we planned and uploaded)."""
        if self._last is None:
            return 0
        acc = self.vehicle.acceptance_radius_m
        return first_not_passed(route, self._last.position_m, 1, acc,
                                self.keeper.pass_reach_m(acc)) - 1

    # -- geometry of the vehicle ------------------------------------------------------------
    @staticmethod
    def _course(st: VehicleState) -> float | None:
        ve, vn = st.velocity_mps
        if math.hypot(ve, vn) >= _MIN_COURSE_SPEED_MPS:
            return math.atan2(vn, ve)
        if st.heading_deg is not None:
            return math.radians(90.0 - st.heading_deg)
        return None

    def _lead_m(self, speed_mps: float) -> float:
        margin = (self.vehicle.min_turn_radius_m if self.vehicle.type is VehicleType.FIXED_WING
                  else self.vehicle.acceptance_radius_m)
        latency = self._upload_lat.estimate_s + self._current_lat.estimate_s
        return speed_mps * self.clock.scale * 2.0 * latency + margin

    def _target_index(self, st: VehicleState) -> int:
        assert self.mission is not None
        seq = st.seq if st.seq is not None else 0
        return self.keeper.target_ahead(st.position_m, self.mission.target_index(seq),
                                        self.vehicle.acceptance_radius_m)

    def _budget_m(self, st: VehicleState) -> tuple[float, float]:
        """(what one more upload and set-current cost, what the hold costs) in metres of
        flight at the vehicle's ground speed and time scale (module notes)."""
        speed = math.hypot(*st.velocity_mps)
        v = speed * self.clock.peak
        attempt = v * (self._upload_lat.estimate_s + self._current_lat.estimate_s
                       + self._settle_s)
        if self.vehicle.type is VehicleType.FIXED_WING:
            turn = hold_radius_m(self.vehicle)
        else:
            turn = speed * speed / (2.0 * _BRAKE_MPS2) + 2.0 * self.vehicle.acceptance_radius_m
        return attempt, v * self._hold_lat.estimate_s + turn

    def _measure_conflict(self, st: VehicleState) -> float:
        """Distance along the path the vehicle flies to the first known obstacle (into its
        margin by more than a graze: :data:`mission.flight_route.GRAZE_FRACTION`)."""
        d = self._path_conflict_m(st, self.keeper.conflict_array, None)
        if self._mission_unknown and self.mission is not None and self.keeper.route:
            # Beyond the item it flies to, what it holds is not known.
            path = self._held_path(st, resumed=False)
            d = min(d, math.dist(st.position_m, path[1]) if len(path) > 1 else 0.0)
        return d

    def _held_path(self, st: VehicleState, *, resumed: bool = True) -> list[Point]:
        """The path the vehicle flies on the held mission (:meth:`RouteKeeper.held_path`):
        on ArduPilot, to its cached item first while that is what it flies; after an item
        not made current, on from the new mission's next seq (INTEROP §7)."""
        r = self._target_index(st)
        if self._cached_then is not None:
            if st.seq != self._cached_then:  # it took the cached item and went on
                self._flying_to_m = self._cached_then = None
            else:
                assert self.mission is not None
                r = self.mission.target_index(self._cached_then + 1)
        return self.keeper.held_path(st.position_m, r, self._flying_to_m,
                                     leg_from_m=self._resumed_leg_from(st) if resumed
                                     else None)

    def _path_conflict_m(self, st: VehicleState, legs: EllipseArray,
                         turns: EllipseArray | None, *, landing: bool = True) -> float:
        """:meth:`_measure_conflict` against ``legs`` for the straight legs and ``turns``
        for a fixed wing's turns (None: the keeper's half-margin obstacles); ``landing``:
        with the way the mission being uploaded is flown should it land now."""
        if self.mission is None or not self.keeper.route:
            return math.inf
        path = self._held_path(st)
        # the straight legs on to the end of the mission, past the route's last point
        tail = self.mission.tail_m(self.setup.frame, st.seq)
        orbit = self.mission.end_orbit(self.setup.frame)
        d, _k = conflict_distance_m(self._onto_loiter([*path, *tail], orbit), legs)
        parts = {"legs": d}
        heading = self._course(st)
        taking_off = st.seq is not None and st.seq == self.mission.in_takeoff_seq
        if heading is not None and (len(path) + len(tail) > 1 or orbit is not None) \
                and not taking_off:
            # the fixed wing's own turns: onto it from its course, at each waypoint (a turn
            # blocked on both sides is flown all the same), and onto the loiter it ends on
            # (past the route's last item: onto that loiter from where it is).
            # Not while it climbs on its take-off item: it turns onto the route at the top,
            # from a course the climb does not tell (checked from the climb-out course,
            # `make demo` held at once)
            parts["turns"] = self.keeper.turn_conflict_m(st.position_m, heading,
                                                         [*path, *tail], turns, orbit=orbit)
            d = min(d, parts["turns"])
        shown = self._resume_may_fly(st)
        if shown is not None:
            # a resume not confirmed yet: its set-current may be lost and the mode change
            # not, and the vehicle flies the item it shows (seen in a simulated flight:
            # PX4 turned back for the item made current in the hold, behind it, 62 m
            # into an obstacle while the controller judged the item it resumed at)
            parts["shown"] = self._flown_conflict_m(st.position_m, heading, shown, legs,
                                                    turns, orbit=orbit)
            d = min(d, parts["shown"])
        if landing and self._pending is not None and isinstance(self._op, UploadMission):
            p = self._pending
            parts["landing"] = self._landing_conflict_m(st, p.decision.route_m, p.items,
                                                        p.fillers, legs, turns)
            d = min(d, parts["landing"])
        late = self.keeper.learnt_since_route
        if late and EllipseArray(list(late)).containing(*path[0]).any():
            d = 0.0  # already in an obstacle the route never knew: not a margin to leave
        if math.isfinite(d) and log.isEnabledFor(logging.DEBUG):
            log.debug("conflict %.0f m from (%.0f, %.0f) course %s seq %s: %s; path %s",
                      d, *st.position_m, "-" if heading is None else
                      f"{math.degrees(heading):.0f} deg", st.seq,
                      {k: round(v) for k, v in parts.items() if math.isfinite(v)},
                      [(round(x), round(y)) for x, y in [*path, *tail]])
        return d

    def _resume_may_fly(self, st: VehicleState) -> list[Point] | None:
        """While a resume is not confirmed and the vehicle shows an earlier item than the
        one resumed at: the path it flies if it flies the item it shows, straight from
        where it is (both autopilots fly from the vehicle to the current item on a mode
        change); None otherwise."""
        if self._resumed is None or st.seq is None or self.mission is None \
                or st.seq >= self._resumed[0]:
            return None
        return self.mission.path_from_m(self.setup.frame, st.position_m,
                                        self.mission.target_index(st.seq), st.seq)

    def _resumed_leg_from(self, st: VehicleState) -> Point | None:
        """Where the leg the vehicle flies starts, when it took its item on a resume: the
        autopilot tracks the line from there, not the route's (a plane resumed onto a short
        last leg from its hold overshot that line and flew into an obstacle the route's leg
        cleared). Forgotten once it flies another item."""
        leg = self._resumed_leg
        if leg is None or st.seq != leg[0]:
            self._resumed_leg = None
            return None
        return leg[1]

    def _landing_paths(self, st: VehicleState, route: Sequence[Point],
                       items: Sequence[MissionItem], fillers: int
                       ) -> tuple[list[tuple[float, Point, list[Point]]], Orbit | None]:
        """What the vehicle flies if the mission being uploaded lands now, before we hear of
        it (the vehicle takes it with its last item; the MISSION_ACK can be seconds late):
        PX4 from where it is to the item flagged current; ArduPilot the hybrid of
        :meth:`_hybrid_paths` — and the loiter it ends on. Each path with how far along
        the vehicle's way it starts."""
        new = HeldMission(tuple(route), False, self.home_shift, tuple(items), fillers)
        orbit = new.end_orbit(self.setup.frame)
        if not self.flavour.has_home_at_seq0 or self.mission is None or st.seq is None:
            return [(0.0, st.position_m, [st.position_m, *route[1:]])], orbit
        return self._hybrid_paths(st.position_m, st.seq, items), orbit

    def _hybrid_paths(self, from_m: Point, seq: int, items: Sequence[MissionItem]
                      ) -> list[tuple[float, Point, list[Point]]]:
        """The ways ArduPilot may fly when ``items`` land while it flies item ``seq`` of the
        held mission from ``from_m`` (INTEROP §7): on to its cached item, then the new
        mission's next seq. ArduCopter instead restarts a waypoint whose item at that index
        changed, at once, from wherever on the leg it is ("Auto mission changed, restarted
        command"): that way from points along the leg. Each (distance along the leg, where
        it starts, the path)."""
        assert self.mission is not None
        held = self.mission
        cached = self._waypoint_m(self._items_at(seq), seq)
        if cached is not None and self._restarts(seq, items):
            on = self._item_points(items, seq)
            steps = max(1, min(8, math.ceil(math.dist(from_m, cached) / _RESTART_STEP_M)))
            out: list[tuple[float, Point, list[Point]]] = []
            for k in range(steps + 1):
                f = k / steps
                p = (from_m[0] + f * (cached[0] - from_m[0]),
                     from_m[1] + f * (cached[1] - from_m[1]))
                out.append((math.dist(from_m, p), p, [p, *on]))
            return out
        if cached is None:
            cached = held.route[min(held.target_index(seq), len(held.route) - 1)]
        return [(0.0, from_m, [from_m, cached, *self._item_points(items, seq + 1)])]

    def _restarts(self, seq: int, items: Sequence[MissionItem]) -> bool:
        """Whether ArduCopter restarts waypoint ``seq`` of the held mission when ``items``
        land (their item ``seq`` is another one); ArduPlane has no such check."""
        held = self._items_at(seq)
        if (self.vehicle.type is not VehicleType.MULTIROTOR or not 0 < seq < len(held)
                or seq >= len(items) or held[seq].command != MavCmd.NAV_WAYPOINT):
            return False
        old, new = held[seq], items[seq]
        return (old.command, old.x, old.y, old.z) != (new.command, new.x, new.y, new.z)

    def _item_points(self, items: Sequence[MissionItem], first: int) -> list[Point]:
        """Where the items from ``first`` on send the vehicle (repeats once)."""
        frame = self.setup.frame
        out: list[Point] = []
        for it in items[first:]:
            if it.command in _POSITIONED and (it.x or it.y):
                p = item_m(frame, it)
                if not out or out[-1] != p:
                    out.append(p)
        return out

    def _landing_conflict_m(self, st: VehicleState, route: Sequence[Point],
                            items: Sequence[MissionItem], fillers: int,
                            legs: EllipseArray | None = None,
                            turns: EllipseArray | None = None) -> float:
        """Distance along :meth:`_landing_paths` to their first known obstacle (their legs,
        and a fixed wing's turns on them; the conflict and half-margin outlines unless
        ``legs`` / ``turns`` say otherwise)."""
        paths, orbit = self._landing_paths(st, route, items, fillers)
        heading = self._course(st)
        return min(offset + self._flown_conflict_m(start, heading, path, legs, turns,
                                                   orbit=orbit)
                   for offset, start, path in paths)

    def _flown_conflict_m(self, position_m: Point, heading_rad: float | None,
                          path: Sequence[Point], legs: EllipseArray | None = None,
                          turns: EllipseArray | None = None, *,
                          orbit: Orbit | None = None) -> float:
        """Distance along ``path`` (from ``position_m``) to its first entry into ``legs``
        (default: the conflict outlines), or into ``turns`` (default: half the margin) on
        a fixed wing's turns flown from ``heading_rad`` (onto ``orbit`` at the end)."""
        d, _k = conflict_distance_m(self._onto_loiter(list(path), orbit),
                                    self.keeper.conflict_array if legs is None else legs)
        if heading_rad is not None:
            d = min(d, self.keeper.turn_conflict_m(position_m, heading_rad, path, turns,
                                                   orbit=orbit))
        return d

    def _hold_place(self, st: VehicleState) -> HoldPlace:
        """A hold that is itself clear (:func:`mission.hold_place.hold_place`), tangent
        where the vehicle is twice the measured hold latency from now: an orbit tangent to
        the course at a point the vehicle has not reached when the command lands is joined
        from inside its tangent; one whose point it has passed is joined from outside, and
        at the minimum turn radius a plane cannot turn in onto it (70 m outside a 200 m
        orbit was seen)."""
        return hold_place(self.keeper.known, self.vehicle, position_m=st.position_m,
                          velocity_mps=st.velocity_mps, heading_rad=self._course(st),
                          lead_s=2.0 * self.clock.peak * self._hold_lat.estimate_s,
                          r_safe_m=self.world.r_safe_m, bounds_m=self.world.bounds_m,
                          brake_mps2=_BRAKE_MPS2, turn_rate_rps=self._turn.rate_rps)

    # -- entry points -----------------------------------------------------------------------
    def start(self, *, time_s: float) -> list[Command]:
        """The first commands: the initial route's upload (or Finish when there is none)."""
        first = self.keeper.initial_route()
        if isinstance(first, ReplanFailure):
            return self._finish(FinishReason.OVER_RANGE if first.over_range
                                else FinishReason.NO_ROUTE, f"no initial route: {first.message}",
                                time_s)
        return self._upload(first, self.setup.start_m, 0.0, time_s, takeoff=True)

    def sense_at_start(self, obstacles: Sequence[SensedObstacle]) -> None:
        """Obstacles sensed from the start position, before :meth:`start`."""
        self._learn(obstacles)

    def handle(self, event: Event) -> list[Command]:
        """One event in; the commands to execute out (module notes)."""
        if self.state is FlightState.DONE:
            return []
        if isinstance(event, VehicleState):
            return [] if self._out_of_order(event) else self._on_state(event)
        if isinstance(event, ObstaclesSensed):
            return self._on_sensed(event)
        if isinstance(event, TrafficHeard):
            return self._on_traffic(event)
        if isinstance(event, MissionEndReported):
            if self.mission is not None and event.time_s >= self._mission_since_s and (
                    event.seq is None or event.seq >= len(self.mission.items) - 1):
                self._mission_ended_s = event.time_s
            return []
        if isinstance(event, UploadDone):
            return self._on_upload(event)
        if isinstance(event, SetCurrentDone):
            return self._on_set_current(event)
        if isinstance(event, LaunchDone):
            return self._on_launch(event)
        if isinstance(event, HoldDone):
            return self._on_hold(event)
        if isinstance(event, ResumeDone):
            return self._on_resume(event)
        if isinstance(event, VerifyDone):
            return self._on_verify(event)
        if isinstance(event, Tick):
            return self._on_tick(event.time_s)
        if isinstance(event, Interrupted):
            return self._on_interrupt(event.time_s)
        raise TypeError(f"not a flight event: {event!r}")

    # -- events -----------------------------------------------------------------------------
    def _learn(self, obstacles: Sequence[SensedObstacle]) -> list[str]:
        new = self.keeper.learn(obstacles)
        for s in obstacles:
            if s.label in new:
                self._clearance.add_obstacle(s.label, s.real, s.inflated)
        return new

    def _on_sensed(self, ev: ObstaclesSensed) -> list[Command]:
        new = self._learn(ev.obstacles)
        if not new:
            return []
        where = ""
        if self._last is not None:
            where = f" at ({self._last.position_m[0]:.0f}, {self._last.position_m[1]:.0f}) m"
        out: list[Command] = [Notify(text=f"sensed {', '.join(new)}{where}")]
        if self._last is not None and self.state is not FlightState.STARTING:
            out += self._on_state(self._last, fresh=False)
        return out

    def _on_traffic(self, ev: TrafficHeard) -> list[Command]:
        """An ADS-B report, kept as a track; acted on at the next position report. Before
        the first position report none is kept (a report stamped by arrival cannot be
        placed in vehicle time yet; the aircraft's next one, half a second later, is)."""
        st = self._last
        if st is None:
            return []
        text = self.traffic.hear(ev, boot_s=st.boot_s, state_time_s=st.time_s,
                                 scale=self.clock.scale)
        return [] if text is None else [Notify(text=text)]

    def _traffic_check(self, st: VehicleState) -> list[Command]:
        """Whether the vehicle keeps its separation from the traffic on the path it flies
        (on its mission, or to and round its hold); if not, a hold stepped aside
        (:meth:`TrafficGuard.escape`). A new hold is asked for at most every
        :data:`_TRAFFIC_REHOLD_S` of vehicle time while one is not clear. Not while a
        resume runs: its answer would take the vehicle for out of the hold it had just
        entered (simulated traffic flight heldout 150: a hold accepted 0.6 s before the
        resume's answer, the vehicle in it taken for a pilot's); the check is made again
        at the first report after the answer."""
        if len(self.traffic.map) == 0 or self._hold_op is not None \
                or isinstance(self._op, Resume):
            return []
        hold = self._holding
        if hold is not None:
            path = [st.position_m, hold.center_m]
        else:
            path = [st.position_m, *self._held_path(st)]
        enc = self.traffic.conflict(path, st.boot_s, st.rel_alt_m, holding=hold is not None)
        if enc is None or st.boot_s - self._traffic_hold_s < _TRAFFIC_REHOLD_S:
            return []
        self._traffic_hold_s = st.boot_s
        place = self.traffic.escape(
            st.position_m, st.velocity_mps, st.boot_s, st.rel_alt_m,
            known=self.keeper.known_array,
            lead_s=2.0 * self.clock.peak * self._hold_lat.estimate_s, goal_m=self.world.goal_m)
        op = self._hold_at(st, place.center_m, self.vehicle.loiter_radius_m, clockwise=True,
                           reason=f"traffic {enc.icao:06X}", budget=(0.0, 0.0))
        self.report.traffic_holds += 1
        c = place.center_m
        self.traffic.logs[enc.icao].conflicts.append(TrafficConflict(
            st.boot_s, enc.time_s, enc.traffic_m, enc.own_m, enc.separation_m, enc.required_m,
            c))
        return [Notify(text=f"traffic {enc.icao:06X}: separation {enc.separation_m:.0f} m "
                            f"< {enc.required_m:.0f} m predicted in "
                            f"{enc.time_s - st.boot_s:.0f} s; stepping aside to "
                            f"({c[0]:.0f}, {c[1]:.0f}) m ({place.note})",
                       warning=True), op]

    def _on_tick(self, now: float) -> list[Command]:
        out: list[Command] = []
        if self.state is FlightState.STARTING:
            retry = self._initial_retry
            if retry is not None and now >= retry[1] and self._op is None:
                self._initial_retry = None
                if self._interrupted:
                    return self._finish(FinishReason.INTERRUPTED,
                                        "interrupted before the vehicle was launched", now)
                return self._upload(retry[0], self.setup.start_m, 0.0, now, takeoff=True)
            return out
        if self.options.timeout_s is not None and self._t_start is not None \
                and now - self._t_start > self.options.timeout_s:
            return self._finish(FinishReason.TIMEOUT,
                                f"goal not reached within {self.options.timeout_s:.0f} s", now)
        if self._last_time_s is not None and now - self._last_time_s > self.options.link_loss_s:
            if self.state is not FlightState.LINK_LOST:
                self._state_before_loss = self.state
                self.state = FlightState.LINK_LOST
                self._lost_since = self._last_time_s
                self.report.link_losses += 1
                out.append(Notify(
                    text=f"link lost: no position for {self.options.link_loss_s:.0f} s; the "
                         f"vehicle flies its last accepted (complete) mission"
                         + (" or holds where the companion put it" if self.holding else "")
                         + " under its own failsafe; no uploads until the link is back",
                    warning=True))
            if self._interrupted:
                return out + self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                    "the link is lost"), now)
            assert self._lost_since is not None
            if now - self._lost_since > self.options.give_up_s:
                return out + self._finish(
                    FinishReason.LINK_GONE,
                    f"no position from the vehicle for {self.options.give_up_s:.0f} s; "
                    f"giving up (the vehicle keeps its mission and failsafe)", now)
            return out
        c = self._confirming
        if (c is not None and c.flagged_until_s is not None and now >= c.flagged_until_s
                and self._op is None):
            self._confirming = replace(c, flagged_until_s=None)
            out += self._set_current(now)
        return out

    def _out_of_order(self, st: VehicleState) -> bool:
        """Whether ``st`` is older (vehicle time) than the last state taken: dropped, unless
        nothing but older states has come for _CLOCK_RESTART_AFTER_S (a restarted clock)."""
        if self._last is None or st.boot_s >= self._last.boot_s:
            self._older_since_s = None
            return False
        if self._older_since_s is None:
            self._older_since_s = st.time_s
        if st.time_s - self._older_since_s < _CLOCK_RESTART_AFTER_S:
            return True
        self._older_since_s = None
        return False

    def _on_state(self, st: VehicleState, *, fresh: bool = True) -> list[Command]:
        out: list[Command] = []
        now = st.time_s
        if fresh:
            self.clock.add(st.boot_s, now)
            self._turn.add(st.boot_s, self._course(st))
            self._last, self._last_time_s = st, now
            if self.state is FlightState.STARTING:
                return out
            self._clearance.add_point(st.position_m)
            if (st.seq is not None and self.mission is not None
                    and (self._loaded is None or self._loaded[0] != st.seq)):
                self._loaded = (st.seq, self._loadable(now))  # it went on to another item
            seq = st.seq if st.seq is not None else 0
            record_position(self.report.track, TrackPoint(
                t_s=self._t(now), boot_s=st.boot_s, x_m=st.position_m[0],
                y_m=st.position_m[1], rel_alt_m=st.rel_alt_m, seq=seq))
            self.report.closest_goal_m = min(self.report.closest_goal_m,
                                             math.dist(st.position_m, self.world.goal_m))
            if self.state is FlightState.LINK_LOST:
                assert self._lost_since is not None
                out.append(Notify(text=f"link back after {now - self._lost_since:.1f} s"))
                self.state = self._state_before_loss
                self._lost_since = None
            out += self._progress(st)
        if self.state in (FlightState.STARTING, FlightState.DONE, FlightState.LINK_LOST):
            return out
        assert self.mission is not None
        if self.options.timeout_s is not None and self._t_start is not None \
                and now - self._t_start > self.options.timeout_s:
            return out + self._finish(
                FinishReason.TIMEOUT, f"goal not reached within {self.options.timeout_s:.0f} s",
                now)
        mode = st.mode
        if mode is not None and mode.mission:
            self._seen_mission_mode = True
        # -- the mode: whose change was it? --------------------------------------------
        if mode is not None and not mode.mission and self._seen_mission_mode \
                and not isinstance(self._op, Resume):
            ours = mode.hold and (self.holding or self._last_hold is not None)
            if ours and self._holding is None and self.state is not FlightState.HOLDING:
                # a hold we commanded whose answer is lost or late: it took effect
                held = self._last_hold if self._last_hold is not None else self._hold_op
                assert held is not None  # ours: one of them is set
                self._holding = held
                self.state = FlightState.HOLDING
                out.append(Notify(text="the vehicle is in the companion's hold (its answer "
                                       "was lost); planning a clear route from there"))
            rtl_item = bool(self.mission.items) and \
                self.mission.items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
            if not ours and not (mode.rtl and rtl_item):
                if self._left_mode_since is None or st.boot_s < self._left_mode_since:
                    self._left_mode_since, self._left_mode_at_s = st.boot_s, now
                # a mission-end report excuses an RTL at once (ArduPlane's own, resumed),
                # no other mode: that waits for the grace like any change (simulated flight
                # 5046 stood down on a position report older than the resume's answer, in
                # the hold mode, 2.7 s after the old mission's end was reported)
                if (mode.rtl and self._rtl_is_missions()) \
                        or st.boot_s - self._left_mode_since >= _MODE_GRACE_S:
                    return out + self._left_mission_mode(st, now)
                return out
        self._left_mode_since = self._left_mode_at_s = None
        if (fresh and self.state is FlightState.HOLDING and self._holding is not None
                and mode is not None and mode.mission and not mode.hold
                and not isinstance(self._op, Resume) and self._hold_seen_s is not None
                and st.boot_s > self._hold_seen_s):
            out += self._hold_lost(st)
        # -- finished? ---------------------------------------------------------------------
        if not self.holding and self._finished(st):
            return out + self._finish(
                FinishReason.GOAL_REACHED,
                f"goal reached ({self.finish_item.value} there) after {self._t(now):.1f} s; "
                f"closest approach to the goal {self.report.closest_goal_m:.0f} m", now)
        if self._interrupted:
            return out
        # -- the conflict ------------------------------------------------------------------
        self._conflict_m = d = (math.inf if self.state is FlightState.HOLDING
                                else self._measure_conflict(st))
        conflict = math.isfinite(d) or self._mission_unknown
        if conflict and self.state is FlightState.FLYING:
            self.state = FlightState.RESOLVING
            self._attempt = 0
        if (self.state is FlightState.RESOLVING and not conflict and self._op is None
                and self._confirming is None and self._pending is None):
            self.state = FlightState.FLYING
            self._hold_deferred = False
            out.append(Notify(text="the vehicle holds a clear mission"))
        if self.state is FlightState.RESOLVING and not self.holding:
            attempt_m, hold_m = self._budget_m(st)
            if d <= attempt_m + hold_m:
                out += self._hold(st, reason="time to conflict below the cost of another "
                                  "attempt", budget=(attempt_m, hold_m),
                                  instead_of_flying_on=True)
        out += self._traffic_check(st)
        c = self._confirming
        if (c is not None and isinstance(self._op, SetCurrent) and st.seq is not None
                and st.seq == self._sent_current_seq and self.state is not FlightState.HOLDING
                and not (self.flavour.has_home_at_seq0 and st.seq == c.seq_at_accept)):
            # MISSION_CURRENT shows the item: that confirms the attempt whose own answer is
            # late (round trips over the attempt's timeout) — unless ArduPilot showed that
            # seq before: its cached item of the old mission (seen in simulated flights: a
            # multirotor loitered on at the old route's end, the new item never loaded)
            self._current_lat.add(now - self._op_started_s)
            return out + self._confirmed(st.seq, now)
        if self._op is not None or self._hold_op is not None:
            return out
        if self._confirming is not None and self.state is FlightState.HOLDING:
            if self._confirming.current_ok:
                return out + self._resume_when_clear(st, now)
            if now >= self._retry_after:
                out += self._set_current(now)
            return out
        if self._confirming is not None:
            c = self._confirming
            if c.flagged_until_s is not None:
                if st.seq is not None and st.seq == c.pending.first_seq:
                    return out + self._confirmed(st.seq, now)
                if now < c.flagged_until_s:
                    return out
                self._confirming = replace(c, flagged_until_s=None)
            if now >= self._retry_after:
                out += self._set_current(now)
            return out
        if now < self._retry_after:
            return out
        if self._resumed is not None:
            out += self._check_resumed(st, now)
            if self._op is not None:
                return out
        if self._cached_from is not None and self._confirming is None:
            out += self._check_cached_loiter(st, now)
            if self._op is not None:
                return out
        out += self._check_stayed(st, now)
        if self._op is not None:
            return out
        # -- what to upload next -----------------------------------------------------------
        if self.mission.in_takeoff_seq == st.seq and self.state is FlightState.FLYING:
            return out
        heading = self._course(st)
        r = self._target_index(st)
        lead_m = self._lead_m(math.hypot(*st.velocity_mps))
        # before the decision: a failed upload rolls the planner back to here (taken after
        # it, the rollback kept the legs the vehicle never held)
        checkpoint = self.keeper.checkpoint()
        decision: Decision | ReplanFailure | None
        if self.state is FlightState.HOLDING:
            # no heading: the vehicle orbits, its course now is not the one it leaves on
            # (a turn arc for it would only be points inside the orbit it cannot face)
            decision = self.keeper.rebase(st.position_m, None, r, lead_m=0.0,
                                          reason=RouteReason.HOLD)
        elif self._rebase_due:
            self._rebase_due = False
            decision = self.keeper.rebase(st.position_m, heading, r, lead_m=lead_m)
        elif self.state is FlightState.RESOLVING:
            decision = self.keeper.decide(st.position_m, heading, r, lead_m=lead_m)
            if decision is None or (isinstance(decision, Decision)
                                    and decision.reason is RouteReason.EXTEND):
                decision = self.keeper.rebase(st.position_m, heading, r, lead_m=lead_m,
                                              reason=RouteReason.CONFLICT)
        else:
            decision = self.keeper.decide(st.position_m, heading, r, lead_m=lead_m)
        if decision is None:
            return out + self._verify(now)
        if isinstance(decision, Decision) and len(decision.route_m) < 2:
            # nothing to fly from here (seen once in 300 simulated unknown-world flights:
            # the planner's next legs were empty): a failure to plan, never an upload
            decision = ReplanFailure(reason=decision.reason, message="the new route has no "
                                     "leg from the vehicle's position", trigger=decision.trigger)
        if isinstance(decision, ReplanFailure):
            self._log_failure(decision.reason, decision.trigger, st, 0.0, decision.message,
                              now)
            out.append(Notify(text=f"replan ({decision.reason.value}) failed: "
                                   f"{decision.message}; the vehicle keeps its mission",
                              warning=True))
            self._retry_after = now + (0.2 if self.state is FlightState.RESOLVING else 1.0)
            return out
        if self.state is FlightState.RESOLVING:
            self._attempt += 1
            if self._attempt >= _SHORT_UPLOAD_ATTEMPT:
                decision = self._shortened(decision)
        return out + self._upload(decision, st.position_m, st.boot_s, now, takeoff=False,
                                  checkpoint=checkpoint)

    def _resume_when_clear(self, st: VehicleState, now: float) -> list[Command]:
        """In the hold with a clear route uploaded: Resume when the way from here onto it is
        clear — from where the vehicle is now and from where it will be when the command
        lands (round its orbit) — or plan again after two orbits without such a moment."""
        c = self._confirming
        assert c is not None and self.mission is not None
        target = c.pending.first_seq
        idx = self.mission.target_index(target)
        hold = self._holding
        route = self.mission.route
        if hold is not None:
            # items within the orbit (and a turn radius) are not for a vehicle on it
            near = hold.radius_m + self.vehicle.min_turn_radius_m
            while idx < len(route) - 1 and math.dist(route[idx], hold.center_m) < near:
                idx += 1
            target = self.mission.vehicle_seq(idx)
        enc = self.traffic.conflict([st.position_m, *route[idx:]], st.boot_s, st.rel_alt_m)
        if enc is not None or st.boot_s - self._traffic_hold_s < _TRAFFIC_REHOLD_S:
            # the traffic has not passed, or a traffic hold was asked for a moment ago (its
            # DO_REPOSITION resends may land after the resume's MISSION_START: simulated
            # traffic flight heldout 108 resumed 0.2 s after such a hold was accepted, a
            # resend put the vehicle back in the hold, taken for a pilot's): wait (not
            # counted as an orbit without a moment)
            self._resume_wait_since = st.boot_s
            return []
        if self._way_clear(st, idx, now):
            self._resume_kind = "hold"
            return self._issue(Resume(op_id=self._op_id(), seq=target,
                                      set_current=not c.current_ok
                                      or target != c.pending.first_seq,
                                      timeout_s=self._command_timeout_s()), now)
        if st.boot_s - self._resume_wait_since > 2.0 * self._orbit_s():
            self._confirming = None
            rec = self._record(c.pending, c.ack_s, math.nan, target, c.resends, now)
            return [rec, Notify(text=f"new mission uploaded; not resumed: in two orbits the "
                                     f"way onto item {target} was never clear; planning "
                                     f"again from the hold")]
        return []

    def _check_resumed(self, st: VehicleState, now: float) -> list[Command]:
        """After a Resume whose item MISSION_CURRENT did not show: once the vehicle shows
        it (or a later one) all is well; while it shows an earlier one after a command's
        latency, the item is made current again. (A resume's set-current lost on PX4 left
        the plane turning back for the item behind it, into an obstacle, while the
        controller judged the item it meant.)"""
        assert self._resumed is not None
        seq, since_s = self._resumed
        if st.seq is None:
            return []
        if st.seq >= seq:
            self._resumed = None
            return []
        if now - since_s < max(1.0, 1.5 * self._current_lat.estimate_s):
            return []
        self._resumed = (seq, now)
        self._cached_from = None
        return self._make_current_again(
            seq, f"the vehicle flies item {st.seq}, not item {seq} it resumed at; making "
                 f"item {seq} current again", now)

    def _make_current_again(self, seq: int, why: str, now: float) -> list[Command]:
        """Item ``seq`` of the held mission, which the vehicle should be flying and is not,
        made current again (a retry, counted in the report), with the warning ``why``."""
        self.report.set_current_retries += 1
        self._sent_current_seq = seq
        return [Notify(text=why, warning=True),
                *self._issue(SetCurrent(op_id=self._op_id(), seq=seq,
                                        timeout_s=self._command_timeout_s()), now)]

    def _check_cached_loiter(self, st: VehicleState, now: float) -> list[Command]:
        """ArduPilot flies its cached item of the old mission after an upload, then the new
        mission's next item; a cached NAV_LOITER_UNLIM (the end of a partial route) never
        completes, and MISSION_CURRENT shows the same seq either way. While the vehicle
        shows a seq that was such a loiter in the old mission and is another item in the
        new one, and the vehicle stays round the old loiter (two crossings of its circle's
        time: a vehicle that went on to the new item leaves it), that item is made current
        (reloaded), at most once a command's latency. (Seen in simulated flights: a
        multirotor reached the old route's end just before the extension landed and loitered
        there to the end, flying to no goal. Without the stay, a plane that had gone on to
        the new item was made to restart it from where it was, off its leg, and flew 32 m
        into an obstacle on the stub.)"""
        assert self._cached_from is not None and self.mission is not None
        old, sent_s, at_accept = self._cached_from
        seq, new = st.seq, self.mission.items
        if seq is None:
            return []
        if at_accept is not None and seq > at_accept + 1:
            self._cached_from = None  # it went on: no cached item of that mission is left
            return []
        if not 0 < seq < len(old) or old[seq].command != MavCmd.NAV_LOITER_UNLIM or (
                at_accept is not None and seq < at_accept):
            self._cached_stay = None
            return []  # not a loiter it can have been flying when the upload landed
        if seq < len(new) and (new[seq].command, new[seq].x, new[seq].y) == (
                old[seq].command, old[seq].x, old[seq].y):
            return []  # the same loiter in the new mission: nothing to reload
        v = self.vehicle
        stay_m = self._loiter_stay_m()
        centre = item_m(self.setup.frame, old[seq])
        if math.dist(st.position_m, centre) > stay_m:
            self._cached_stay = None
            return []
        if self._cached_stay is None or self._cached_stay[0] != seq:
            self._cached_stay = (seq, st.boot_s)
        stay_s = 2.0 * stay_m / max(v.cruise_speed_mps, 0.1) + 2.0
        if st.boot_s - self._cached_stay[1] < stay_s:
            return []
        if now - sent_s < max(1.0, 1.5 * self._current_lat.estimate_s):
            return []
        target = min(seq, len(new) - 1)
        if not self._clear_onto(st, target, now):
            return self._wait_for_the_moment(st, target, now)
        self._current_wait_since = None
        self._cached_from = (old, now, at_accept)
        return self._make_current_again(
            target, f"the vehicle loiters on item {seq} of the old mission (its cached item); "
                    f"making item {target} of the new one current", now)

    def _check_stayed(self, st: VehicleState, now: float) -> list[Command]:
        """A vehicle in the mission mode whose item is a waypoint, that has stayed round one
        place far from it for :data:`_STAY_WINDOWS` times the cached loiter's stay: it is not
        flying that item (ArduPilot's cached loiter of an older mission, which
        :meth:`_check_cached_loiter` cannot see when MISSION_CURRENT shows another seq, or
        a command ArduCopter failed to restart: module :mod:`companion.stay_watch`). The
        item is made current again once the way onto it is clear; the watch then starts
        again."""
        assert self.mission is not None
        items, seq, mode = self.mission.items, st.seq, st.mode
        if (self.state is not FlightState.FLYING or self._confirming is not None
                or self._resumed is not None or seq is None or mode is None
                or not mode.mission or not 0 < seq < len(items)
                or items[seq].command != MavCmd.NAV_WAYPOINT
                or seq == self.mission.in_takeoff_seq):
            self._stay.reset()
            return []
        centre = self._stay.add(st.boot_s, st.position_m, key=(self._mission_since_s, seq))
        if centre is None:
            return []
        item = item_m(self.setup.frame, items[seq])
        away_m = math.dist(centre, item)
        if away_m <= self._stay.radius_m + self.vehicle.acceptance_radius_m:
            return []  # round its own waypoint (one it cannot capture): the autopilot's
        if not self._clear_onto(st, seq, now):
            return self._wait_for_the_moment(st, seq, now)
        self._current_wait_since = None
        self._stay.reset()
        return self._make_current_again(
            seq, f"the vehicle has stayed round ({centre[0]:.0f}, {centre[1]:.0f}) m for "
                 f"{self._stay.window_s:.0f} s, {away_m:.0f} m from item {seq} it reports (a "
                 f"cached loiter, or a command not restarted); making item {seq} current "
                 f"again", now)

    def _resumed_conflict_m(self, position_m: Point, heading_rad: float | None,
                            index: int) -> float:
        """The time to conflict (metres) the vehicle would have once resumed from
        ``position_m`` onto ``route[index]``, measured as in flight (:meth:`_measure_conflict`):
        a resume into a conflict nearer than the budget is only a hold again, and each hold
        is an orbit captured with an overshoot."""
        assert self.mission is not None
        held = self.mission
        frame = self.setup.frame
        return self._flown_conflict_m(position_m, heading_rad,
                                      held.path_from_m(frame, position_m, index, None),
                                      orbit=held.end_orbit(frame))

    def _shortened(self, decision: Decision) -> Decision:
        """Only the next legs of ``decision`` (the vehicle then holds at their end, on the
        finish loiter): fewer items, so a lossy link gets it through sooner."""
        keep = 1 + _SHORT_LEGS
        if len(decision.route_m) <= keep + 1:
            return decision
        if self.vehicle.type is VehicleType.FIXED_WING and self.keeper.loiter_for(
                decision.route_m[:keep + 1], sensed_from_m=decision.sensed_from_m) is None:
            return decision
        note = "; ".join(x for x in (decision.note, f"shortened to {_SHORT_LEGS} legs") if x)
        return replace(decision, route_m=decision.route_m[:keep + 1],
                       is_pa=decision.is_pa[:keep + 1], note=note)

    def _progress(self, st: VehicleState) -> list[Command]:
        now = st.time_s
        if now - self._last_progress < self.options.progress_period_s or self.mission is None:
            return []
        self._last_progress = now
        pos = st.position_m
        r = self.mission.target_index(st.seq if st.seq is not None else 0)
        ahead = [pos, *self.mission.route[r:]]
        to_go = path_length_m(np.array(ahead)) if len(ahead) > 1 else 0.0
        if not self.keeper.at_goal_route:
            to_go = math.dist(pos, self.world.goal_m)
        conflict = (f"  conflict in {self._conflict_m:.0f} m"
                    if math.isfinite(self._conflict_m) else "")
        return [Notify(text=f"t {self._t(now):6.1f} s  pos ({pos[0] / 1000:7.2f}, "
                            f"{pos[1] / 1000:7.2f}) km  to go {to_go / 1000:7.2f} km  item "
                            f"{st.seq}  replans {sum(1 for x in self.report.replans if x.ok)}"
                            f"  sensed {len(self.keeper.sensed)}  x{self.clock.scale:.0f}  "
                            f"{self.state.value}{conflict}", progress=True)]

    def _finished(self, st: VehicleState) -> bool:
        """The autopilot moved on from the goal waypoint to the finish item, and the vehicle
        has been within the acceptance radius of the goal — or has flown one full finish
        orbit since (a fixed wing moves on when it passes the waypoint's finish line)."""
        assert self.mission is not None
        seq = st.seq if st.seq is not None else 0
        # not while a new mission is on its way or its first item not yet current: the
        # seq the vehicle reports is still the old mission's (simulated flight 1085: an
        # old seq past the end of a new, shorter mission claimed the goal 354 m short)
        if not self.keeper.at_goal_route or self.mission.target_index(seq) < len(
                self.mission.route) or self._pending is not None \
                or self._confirming is not None:
            self._finish_item_since_s = None
            return False
        if self._finish_item_since_s is None:
            self._finish_item_since_s = st.boot_s
        if self.report.closest_goal_m <= self.vehicle.acceptance_radius_m:
            return True
        if self.vehicle.type is not VehicleType.FIXED_WING:
            return False  # a multirotor gets there (simulated flight 573: claimed 274 m off)
        radius = max(self.vehicle.loiter_radius_m, self.vehicle.acceptance_radius_m)
        orbit_s = 2.0 * math.pi * radius / max(self.vehicle.cruise_speed_mps, 0.1)
        return (self.report.closest_goal_m <= radius + self.vehicle.acceptance_radius_m
                and st.boot_s - self._finish_item_since_s >= orbit_s)

    def _rtl_is_missions(self) -> bool:
        """Whether the mode change is ArduPlane's RTL at the end of a mission: the autopilot
        said a mission ran out within _MISSION_END_MATCH_S (our clock) of the first state out
        of the mission mode, in either order. An upload does not clear the report: it does
        not change the mode, so a mission that ran out while a replan was on its way still
        explains the RTL (the controller once stood down there, exit 7)."""
        return (self._mission_ended_s is not None and self._left_mode_at_s is not None
                and abs(self._left_mode_at_s - self._mission_ended_s) <= _MISSION_END_MATCH_S)

    def _left_mission_mode(self, st: VehicleState, now: float) -> list[Command]:
        """ArduPlane's RTL at the end of a mission that ran out is ours to undo (Resume);
        any other mode change is the pilot's or a failsafe's: the flight ends."""
        mode = st.mode
        assert mode is not None and self.mission is not None
        if mode.rtl and self._rtl_is_missions() and self.flavour is Flavour.ARDUPILOT \
                and self._op is None:
            seq = self.mission.vehicle_seq(1) + self._passed_items(self.mission.route)
            self._resume_kind = "rtl"
            return [Notify(text=f"the vehicle went to {mode.describe()} at the end of its "
                                f"mission (the new mission was not current yet); taking it "
                                f"back into AUTO"), *self._issue(Resume(
                                    op_id=self._op_id(), seq=seq,
                                    timeout_s=self._command_timeout_s()), now)]
        if mode.rtl and self._rtl_is_missions() and self.flavour is Flavour.ARDUPILOT:
            return []  # after the outstanding operation
        return self._finish(
            FinishReason.PILOT_TOOK_OVER,
            f"the vehicle left its mission for {mode.describe()} without finishing it: the "
            f"pilot or a failsafe has it; the companion stops commanding it", now)

    def _issue(self, op: Command, now: float) -> list[Command]:
        if self._interrupted and isinstance(op, (SetCurrent, Resume, UploadMission, Launch)):
            return []  # after the user's interrupt only the hold and the finish go out
        self._op = op
        self._op_started_s = now
        return [op]

    # -- uploads ----------------------------------------------------------------------------
    def _upload(self, decision: Decision, pos: Point, boot_s: float, now: float, *,
                takeoff: bool, checkpoint: object = None) -> list[Command]:
        """Upload ``decision``; ``checkpoint`` is the planning state before it was made
        (None: now), restored if the upload fails."""
        # a new mission renumbers the items: a resume's seq to follow up means nothing in
        # it (made current again in the new mission, it sent the plane to the finish item)
        self._resumed = None
        if checkpoint is None:
            checkpoint = self.keeper.checkpoint()
        items, loiter, notes = self._items(decision.route_m, takeoff=takeoff,
                                           sensed_from_m=decision.sensed_from_m)
        seq = self._last.seq if self._last is not None else None
        aligned = 0 if takeoff else self._aligned_fillers(decision, items, seq)
        pad = 0 if takeoff else self._landing_fillers(decision, items, seq, aligned)
        aligned = aligned if pad == aligned else 0
        if pad:
            items = with_fillers(items, self.home_shift, pad)
        tail = 0 if takeoff else self._tail_fillers(items, seq)
        if tail:
            items = with_fillers(items, len(items) - 1, tail)
        first = self.home_shift + pad + (1 if takeoff else 0)
        if not takeoff and not self.flavour.has_home_at_seq0:
            items = with_current(items, first)
        self._pending = _Pending(decision, pos, boot_s, now, items, loiter, pad, first,
                                 max(self._attempt, 1), checkpoint, aligned=bool(aligned))
        op = UploadMission(op_id=self._op_id(), reason=decision.reason, items=items,
                           previous=self.mission.items if self.mission is not None else (),
                           route_m=decision.route_m, first_seq=first,
                           attempt=max(self._attempt, 1))
        return [Notify(text=n, warning=True) for n in notes] + self._issue(op, now)

    def _on_upload(self, ev: UploadDone) -> list[Command]:
        if not isinstance(self._op, UploadMission) or ev.op_id != self._op.op_id:
            return []
        self._op = None
        p = self._pending
        assert p is not None
        self._upload_lat.add(ev.elapsed_s)
        d = p.decision
        if d.reason is RouteReason.INITIAL:
            self._pending = None
            if ev.outcome is not UploadOutcome.ACCEPTED:
                if p.attempt >= _INITIAL_ATTEMPTS or self._interrupted:
                    return self._finish(
                        FinishReason.UPLOAD_FAILED,
                        f"the initial mission was not accepted ({p.attempt} attempts): "
                        f"{ev.message}", ev.time_s)
                # on the ground nothing is at stake: upload the same mission again, once
                # the failed transfer's last messages have drained (module notes)
                self._attempt = p.attempt + 1
                self._initial_retry = (d, ev.time_s + _UPLOAD_SETTLE_S)
                return [Notify(text=f"initial upload attempt {p.attempt} failed: "
                                    f"{ev.message}; trying again", warning=True)]
            self._attempt = 0
            self.mission = HeldMission(d.route_m, True, self.home_shift, p.items)
            self._mission_since_s, self._mission_ended_s = ev.time_s, None
            self.keeper.accept(d, hold=p.loiter)
            self.report.initial_route_m = list(d.route_m)
            self.report.routes_m.append(list(d.route_m))
            return [Notify(text=f"mission: {len(p.items)} items uploaded in "
                                f"{ev.elapsed_s:.3f} s ({d.planner}, "
                                f"{path_length_m(np.array(d.route_m)) / 1000:.2f} km, plan "
                                f"{d.plan_ms:.1f} ms)"),
                    *self._issue(Launch(op_id=self._op_id()), ev.time_s)]
        if ev.outcome is not UploadOutcome.ACCEPTED:
            self._pending = None
            self.keeper.rollback(p.checkpoint)
            if ev.outcome is UploadOutcome.UNKNOWN:
                self._mission_unknown = True
                if self.state is FlightState.FLYING:
                    self.state = FlightState.RESOLVING
            what = ("the vehicle's mission is not known now (treated as a conflict)"
                    if ev.outcome is UploadOutcome.UNKNOWN else "old mission kept")
            self._log_failure(d.reason, d.trigger, self._last, d.plan_ms,
                              f"upload failed, {what}: {ev.message}", ev.time_s,
                              attempt=p.attempt)
            out: list[Command] = [Notify(
                text=f"replan ({d.reason.value}, attempt {p.attempt}) failed: upload failed, "
                     f"{what}: {ev.message}; trying again from where the vehicle is",
                warning=True)]
            # A retry waits for the failed transfer's stray answers to drain: started at
            # once, its MISSION_COUNT met the vehicle's MISSION_ACK(ERROR) to the old
            # transfer's late items and failed too (seen on the SITL stub under load).
            self._settle_s = min(max(_UPLOAD_SETTLE_S, ev.elapsed_s), _MAX_SETTLE_S)
            self._retry_after = ev.time_s + (
                self._settle_s if self.state in (FlightState.RESOLVING, FlightState.HOLDING)
                else max(1.0, self._settle_s))
            if self._last is not None:
                out += self._on_state(self._last, fresh=False)
            return out
        # accepted
        old = self.mission
        if old is not None:
            self._accepted = (ev.time_s, old.items)
        loaded = self._loaded_now()
        if loaded is not None:
            # ArduPilot flies the item it loaded, from whichever mission it took it from
            # (uploads since not made current do not change it; simulated flight 10: three
            # transitions in a row were judged from the loiter of a mission the plane never
            # flew, none was made current, and the goal was not reached in time)
            items, seq = loaded
            if items[seq].command != MavCmd.NAV_LOITER_UNLIM:
                self._cached_from = None
            elif self._cached_from is None or self._cached_from[0] is not items:
                self._cached_from = (items, -math.inf, seq)
        # (a vehicle still on the cached loiter of an earlier mission keeps it through
        # later uploads: that earlier mission is the one to compare with)
        elif (self._cached_from is None and self.flavour.has_home_at_seq0 and old is not None
                and old.items and old.items[-1].command == MavCmd.NAV_LOITER_UNLIM):
            self._cached_from = (old.items, -math.inf,
                                 self._last.seq if self._last is not None else None)
        flown = (loaded[0] if loaded is not None
                 else self._cached_from[0] if self._cached_from is not None
                 else old.items if old is not None else ())
        if loaded is not None and self.vehicle.type is not VehicleType.FIXED_WING:
            items, seq = loaded
            now_at = p.items[seq] if seq < len(p.items) else None
            if items[seq].command == MavCmd.NAV_WAYPOINT and now_at is not None and (
                    now_at.command, now_at.x, now_at.y, now_at.z) != (
                    items[seq].command, items[seq].x, items[seq].y, items[seq].z):
                # ArduCopter restarts a waypoint whose item the upload changed, from the
                # new mission ("Auto mission changed, restarted command")
                self._loaded = (seq, (p.items,))
        self.mission = HeldMission(d.route_m, False, self.home_shift, p.items, p.fillers)
        self._mission_since_s = p.started_s
        self._mission_unknown = False
        self.keeper.accept(d, hold=p.loiter)
        self.report.routes_m.append(list(d.route_m))
        self._pending = None
        self._confirming = _Confirming(p, ev.elapsed_s, ev.resends, seq_at_accept=(
            self._last.seq if self._last is not None else None), flown_items=flown)
        st = self._last
        target = p.first_seq + self._passed_items(d.route_m)
        if self._interrupted:
            # the user's Ctrl-C came while this upload was on its way: the mission is the
            # vehicle's now, but nothing makes it current or resumes it (seen on real
            # ArduPlane under load: the upload's MISSION_ACK landed just after the hold,
            # its set-current and MISSION_START put the plane back in AUTO, and `fly`
            # exited saying it held)
            self._confirming = None
            if self._holding is not None:
                return self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                    f"the vehicle holds at ({self._holding.center_m[0]:.0f}, "
                    f"{self._holding.center_m[1]:.0f}) m"), ev.time_s)
            return []  # the hold's answer finishes the flight
        if self.state is FlightState.HOLDING:
            # the first item made current while holding, then resumed (MISSION_START) from
            # the point of the orbit where the way onto the route is clear (checked at
            # every position, _resume_when_clear); planned again after two orbits without
            self._resume_wait_since = st.boot_s if st is not None else 0.0
            return self._set_current(ev.time_s)
        if (d.reason is not RouteReason.HOLD and st is not None
                and not (self.flavour.has_home_at_seq0 and self._orbiting(st, flown))
                and not self._clear_onto(st, target, ev.time_s)):
            # judged from where the vehicle is when the item would take effect, for every
            # reason: a transition planned before a 40 s upload (a lossy link at x1) was
            # made current 800 m on, 16 m short of an obstacle's margin (simulated flight)
            return self._not_made_current(st, target, ev.time_s)
        if (not self.flavour.has_home_at_seq0 or p.aligned) and target == p.first_seq:
            # PX4 takes the upload's current flag; ArduPilot's aligned extension goes on
            # from the item it flies to: wait a moment for MISSION_CURRENT to show it.
            self._confirming = replace(self._confirming,
                                       flagged_until_s=ev.time_s + _FLAGGED_CURRENT_WAIT_S)
            if st is not None and st.seq == target:
                return self._confirmed(target, ev.time_s)
            return []
        if self.flavour.has_home_at_seq0:
            # ArduPilot flies its cached item until the new one is current
            self._flying_to_m, self._cached_then = self._cached_target(), None
        return self._set_current(ev.time_s)

    def _items_at(self, seq: int) -> tuple[MissionItem, ...]:
        """The mission whose item ``seq`` the vehicle flies: at the seq it reports, the one
        it loaded that item from when known (ArduPilot, :meth:`_loaded_now`), else the held
        one. (Of the landing checks, 4.5 % had judged a cached waypoint from the held
        mission that the vehicle was not flying, in eight simulated ArduPilot flights.)"""
        assert self.mission is not None
        loaded = self._loaded_now()
        if loaded is not None and loaded[1] == seq:
            return loaded[0]
        return self.mission.items

    def _loadable(self, now: float) -> tuple[tuple[MissionItem, ...], ...]:
        """The missions a vehicle that has just taken another seq may have loaded it from:
        the one held, the one before it when that was replaced within a report's and a
        command's latency (the upload may have landed after the vehicle went on), and the
        one on its way (it may have landed already)."""
        assert self.mission is not None
        out = [self.mission.items]
        window_s = 1.0 + 1.5 * self._current_lat.estimate_s
        if self._accepted is not None and now - self._accepted[0] <= window_s:
            out.append(self._accepted[1])
        if self._pending is not None:
            out.append(self._pending.items)
        return tuple(out)

    def _loaded_now(self) -> tuple[tuple[MissionItem, ...], int] | None:
        """ArduPilot: (items, seq) of the mission the vehicle loaded the item it reports
        from (kept through later uploads), when that is known: the only candidate, or the
        only one whose item there is a loiter the vehicle circles."""
        ld, st = self._loaded, self._last
        if not self.flavour.has_home_at_seq0 or ld is None or st is None or st.seq != ld[0]:
            return None
        seq = ld[0]
        cands = [items for items in ld[1] if 0 < seq < len(items)]
        if len(cands) > 1:
            cands = [items for items in cands
                     if items[seq].command == MavCmd.NAV_LOITER_UNLIM
                     and math.dist(st.position_m, item_m(self.setup.frame, items[seq]))
                     <= self._loiter_stay_m()]
        if len({(c[seq].command, c[seq].x, c[seq].y) for c in cands}) != 1:
            return None
        return cands[0], seq

    def _command_timeout_s(self) -> float:
        """How long a command waits for its COMMAND_ACK (a SetCurrent's one attempt, a
        Resume's resends in all): 1.5 x what a command took here (the first measure is the
        launch's), at least _SET_CURRENT_TIMEOUT_S. (A resume's fixed 0.5 s x 3 ran out at
        1.5 s one-way latency before PX4's MISSION_SET_CURRENT fallback could show:
        simulated flight 981, 72 m into an obstacle.)"""
        return max(_SET_CURRENT_TIMEOUT_S, 1.5 * self._hold_lat.estimate_s)

    def _waypoint_m(self, items: Sequence[MissionItem], seq: int | None) -> Point | None:
        """Where item ``seq`` of ``items`` is, when it is a waypoint (a cached loiter is
        another matter: :meth:`_check_cached_loiter`)."""
        if seq is None or not 0 < seq < len(items) or items[seq].command != MavCmd.NAV_WAYPOINT:
            return None
        return item_m(self.setup.frame, items[seq])

    def _onto_loiter(self, path: list[Point], orbit: Orbit | None) -> list[Point]:
        """``path`` with a multirotor's straight way to the centre of the loiter it ends
        on (a fixed wing's way onto it is its own: ``RouteKeeper.turn_conflict_m``)."""
        if orbit is None or self.vehicle.type is VehicleType.FIXED_WING or not path \
                or math.dist(path[-1], orbit.center_m) < 1e-6:
            return path
        return [*path, orbit.center_m]

    def _cached_target(self) -> Point | None:
        """Where ArduPilot's cached item is (the previous route's target), if known."""
        if self._last is None or len(self.report.routes_m) < 2:
            return None
        prev = self.report.routes_m[-2]
        seq = self._last.seq
        if seq is None:
            return None
        # the previous mission's numbering: seq -> route index (no take-off after the first)
        takeoff = len(self.report.routes_m) == 2
        idx = seq - self.home_shift - (1 if takeoff else 0) + 1
        if 1 <= idx < len(prev):
            return prev[idx]
        return None

    def _set_current(self, now: float) -> list[Command]:
        c = self._confirming
        assert c is not None
        target = c.pending.first_seq
        if self.state is not FlightState.HOLDING:  # in the hold the route starts here
            target += self._passed_items(c.pending.decision.route_m)
            st = self._last
            if (st is not None and c.pending.decision.reason is not RouteReason.HOLD
                    and not self._clear_onto(st, target, now)):
                if self.flavour.has_home_at_seq0 and self._orbiting(st, c.flown_items):
                    return self._wait_for_the_moment(st, target, now)
                return self._not_made_current(st, target, now)
        self._current_wait_since = None
        timeout_s = self._command_timeout_s()
        self._sent_current_seq = target
        self._cached_from = None  # a set-current reloads the nav item from the new mission
        return self._issue(SetCurrent(op_id=self._op_id(), seq=target, timeout_s=timeout_s),
                           now)

    def _not_made_current(self, st: VehicleState, seq: int, now: float, *,
                          why: str = "") -> list[Command]:
        """The accepted route's item ``seq`` is not made current (the way onto it from
        where the vehicle will be is not clear): a new route from there, at once."""
        c = self._confirming
        assert c is not None
        self._rebase_due = True
        # ArduPilot flies its cached item, then the new mission's next seq: a plane that
        # went from there straight onto the new route's end loiter, off its tangent,
        # swung 104 m into an obstacle while that path was never checked (simulated flight)
        self._flying_to_m = (self._waypoint_m(c.flown_items, st.seq)
                             if self.flavour.has_home_at_seq0 else None)
        self._cached_then = st.seq if self._flying_to_m is not None else None
        self._confirming = None
        self._current_wait_since = None
        rec = self._record(c.pending, c.ack_s, math.nan, seq, c.resends, now)
        why = why or (f"the vehicle at ({st.position_m[0]:.0f}, {st.position_m[1]:.0f}) m "
                      f"cannot turn onto it clear of the obstacles")
        return [rec, Notify(text=f"new mission uploaded; item {seq} not made current: {why}; "
                                 f"replanning from there")]

    def _orbiting(self, st: VehicleState, items: Sequence[MissionItem]) -> bool:
        """Whether the vehicle circles item ``st.seq`` of ``items`` (the mission it flies:
        on ArduPilot after an upload, the old one's cached item), a NAV_LOITER_UNLIM,
        within a loiter's stay of its centre."""
        if st.seq is None:
            return False
        if not 0 <= st.seq < len(items) or items[st.seq].command != MavCmd.NAV_LOITER_UNLIM:
            return False
        it = items[st.seq]
        centre = item_m(self.setup.frame, it)
        return math.dist(st.position_m, centre) <= self._loiter_stay_m()

    def _orbit_s(self) -> float:
        """One orbit's time at the loiter radius (vehicle seconds)."""
        radius = max(self.vehicle.loiter_radius_m, self.vehicle.acceptance_radius_m)
        return 2.0 * math.pi * radius / max(self.vehicle.cruise_speed_mps, 0.1)

    def _loiter_stay_m(self) -> float:
        """How far from a loiter's centre a vehicle circling it can be."""
        v = self.vehicle
        if v.type is VehicleType.FIXED_WING:
            return 1.25 * max(v.loiter_radius_m, v.acceptance_radius_m) + v.acceptance_radius_m
        return 2.0 * v.acceptance_radius_m

    def _clear_onto(self, st: VehicleState, seq: int, now: float) -> bool:
        """Whether the way onto item ``seq`` of the held mission is clear (:meth:`_way_clear`)."""
        assert self.mission is not None
        return self._way_clear(st, self.mission.target_index(seq), now)

    def _way_clear(self, st: VehicleState, index: int, now: float) -> bool:
        """Whether the way onto ``route[index]`` of the held mission is clear from every pose
        the vehicle takes until a command sent now lands: the transition check, and no
        conflict nearer than the budget once on it. A set-current and a resume from the
        hold are judged alike."""
        heading = self._course(st)
        poses: list[tuple[Point, float | None]] = [(st.position_m, None)]
        if heading is not None:
            poses = [(p.position_m, p.course_rad)
                     for p in self._poses_until_landed(st, heading, now)]
        budget_m = sum(self._budget_m(st))
        return all(self.keeper.transition_ok(position_m, course_rad, index)
                   and self._resumed_conflict_m(position_m, course_rad, index) > budget_m
                   for position_m, course_rad in poses)

    def _poses_until_landed(self, st: VehicleState, heading_rad: float,
                            now: float) -> list[Pose]:
        """The vehicle's poses from its last report until a command sent now lands (the
        report's age plus twice the measured command latency, at the clock's peak rate),
        :func:`mission.motion.predicted_poses`: on its hold's orbit while it holds one,
        otherwise along the turn its reports show (:class:`companion.vehicle_motion.TurnRate`)."""
        speed_mps = math.hypot(*st.velocity_mps)
        ahead_s = self.clock.peak * (max(0.0, now - st.time_s) + 2.0 * max(
            self._current_lat.estimate_s, self._hold_lat.estimate_s))
        hold = self._holding
        rate_rps = self._turn.rate_rps
        if hold is not None and hold.radius_m > 0.0:
            rate_rps = speed_mps / hold.radius_m * (-1.0 if hold.clockwise else 1.0)
        return predicted_poses(st.position_m, heading_rad, speed_mps, rate_rps,
                               from_s=0.0, to_s=ahead_s)

    def _wait_for_the_moment(self, st: VehicleState, seq: int, now: float) -> list[Command]:
        """A vehicle circling a clear loiter whose way onto item ``seq`` is not clear now:
        the set-current waits for the moment of the orbit when it is (checked at every
        report); after two orbits without one, a new route is planned from where the
        vehicle is."""
        if self._current_wait_since is None or st.boot_s < self._current_wait_since:
            self._current_wait_since = st.boot_s
            return [Notify(text=f"item {seq} not made current yet: from the vehicle's orbit "
                                f"the way onto it is not clear now; waiting for the moment "
                                f"when it is")]
        if st.boot_s - self._current_wait_since <= 2.0 * self._orbit_s():
            return []
        self._current_wait_since = None
        why = "in two orbits the way onto it was never clear"
        if self._confirming is None:  # the reload of a cached loiter (_check_cached_loiter)
            self._rebase_due = True
            self._cached_from = None
            return [Notify(text=f"item {seq} not made current: {why}; replanning from there")]
        return self._not_made_current(st, seq, now, why=why)

    def _on_set_current(self, ev: SetCurrentDone) -> list[Command]:
        if not isinstance(self._op, SetCurrent) or ev.op_id != self._op.op_id:
            return []
        self._op = None
        c = self._confirming
        if ev.confirmed:
            self._cached_from = None  # the new item reloaded from storage
            if self.mission is not None:
                self._loaded = (ev.seq, (self.mission.items,))
        if c is None:
            return []
        if ev.confirmed:
            self._current_lat.add(ev.elapsed_s)
            if self.state is FlightState.HOLDING:
                # the item is current while the vehicle holds; MISSION_START alone at the
                # moment of the orbit where the way onto the route is clear
                self._confirming = replace(c, current_ok=True)
                return self._resume_when_clear(self._last, ev.time_s) if self._last else []
            return self._confirmed(ev.seq, ev.time_s)
        self.report.set_current_retries += 1
        c = replace(c, attempts=c.attempts + 1)
        self._confirming = c
        out: list[Command] = []
        if ev.refused:
            out.append(Notify(text=f"item {ev.seq} was not made current: {ev.message}",
                              warning=True))
            self._retry_after = ev.time_s + 0.2
        if self.state is not FlightState.RESOLVING and c.attempts >= _SET_CURRENT_ATTEMPTS:
            self._confirming = None
            self._flying_to_m = None
            self._cached_then = None
            rec = self._record(c.pending, c.ack_s, math.nan, ev.seq, c.resends, ev.time_s)
            return [*out, rec, Notify(text=f"new mission uploaded but item {ev.seq} was "
                                           f"not confirmed current after {c.attempts} "
                                           f"attempts", warning=True)]
        if ev.time_s >= self._retry_after:
            out += self._set_current(ev.time_s)
        return out

    def _confirmed(self, seq: int, now: float) -> list[Command]:
        c = self._confirming
        assert c is not None
        self._confirming = None
        self._flying_to_m = None
        self._cached_then = None
        if self.mission is not None:
            self._loaded = (seq, (self.mission.items,))  # a set-current reloads the item
        current_s = now - c.pending.started_s
        out: list[Command] = [self._record(c.pending, c.ack_s, current_s, seq, c.resends, now)]
        st = self._last
        if st is not None and st.seq != seq:
            # MISSION_CURRENT showed the item: the vehicle flies it, though the latest
            # position report came with the item before. (Simulated flight 7324: the next
            # extension, planned at once, judged its landing from that stale item — the
            # held mission's end loiter, after which nothing is reachable — while the
            # multirotor flew item 1 and then 2; the upload landed on item 2 and
            # ArduCopter restarted it straight through an obstacle.)
            st = replace(st, seq=seq)
            self._last = st
        if (st is not None and self.mission is not None
                and c.pending.decision.reason is not RouteReason.TRANSITION
                and not self.keeper.transition_ok(st.position_m, self._course(st),
                                                  self.mission.target_index(seq))):
            # checked again where the vehicle is when the item took effect (a slow
            # confirmation: the vehicle turned on round its orbit meanwhile): its own turn
            # onto the item is not clear — plan again from here at once
            self._rebase_due = True
            out.append(Notify(text=f"item {seq} is current, but from ({st.position_m[0]:.0f}, "
                                   f"{st.position_m[1]:.0f}) m the turn onto it is not clear "
                                   f"of the obstacles; replanning from there", warning=True))
        if st is not None:
            out += self._on_state(st, fresh=False)
        if self._op is None and self._hold_op is None:
            out += self._verify(now)
        return out

    def _record(self, p: _Pending, ack_s: float, current_s: float, seq: int, resends: int,
                now: float) -> Notify:
        d = p.decision
        if self.options.verify_replans:
            # what a read-back compares with: the mission the vehicle holds now, whichever
            # way its record is closed (confirmed, resumed, given up on)
            self._verify_items = p.items
        rec = ReplanRecord(
            index=len(self.report.replans) + 1, t_s=self._t(p.started_s), boot_s=p.boot_s,
            reason=d.reason, trigger=d.trigger, position_m=p.position_m, plan_ms=d.plan_ms,
            ack_ms=ack_s * 1e3, current_ms=current_s * 1e3, verify_ms=0.0,
            planner=d.planner, note=d.note, items=len(p.items), first_seq=seq,
            message=f"{resends} resends", attempt=p.attempt)
        self.report.replans.append(rec)
        trig = f" by {', '.join(d.trigger)}" if d.trigger else ""
        log.info("replan %d (%s%s) attempt %d: ACK %.0f ms, current %.0f ms", rec.index,
                 d.reason.value, trig, p.attempt, rec.ack_ms, rec.current_ms)
        return Notify(text=(
            f"replan {rec.index} ({d.reason.value}{trig}"
            + (f", attempt {p.attempt}" if p.attempt > 1 else "")
            + f") at t={rec.t_s:.1f} s (vehicle {p.boot_s:.0f} s) from "
              f"({p.position_m[0]:.0f}, {p.position_m[1]:.0f}) m: plan {rec.plan_ms:.1f} ms, "
              f"ACK {rec.ack_ms:.0f} ms, current item {seq} confirmed {rec.current_ms:.0f} ms, "
              f"{len(p.items)} items, {d.planner}" + (f"; {d.note}" if d.note else "")))

    def _log_failure(self, reason: RouteReason, trigger: tuple[str, ...],
                     st: VehicleState | None, plan_ms: float, message: str, now: float, *,
                     attempt: int = 1) -> None:
        pos = st.position_m if st is not None else self.setup.start_m
        boot = st.boot_s if st is not None else 0.0
        self.report.replans.append(ReplanRecord(
            index=len(self.report.replans) + 1, t_s=self._t(now), boot_s=boot, reason=reason,
            trigger=trigger, position_m=pos, plan_ms=plan_ms, ack_ms=math.nan,
            current_ms=math.nan, verify_ms=0.0, planner="", note="", items=0, first_seq=-1,
            ok=False, message=message, attempt=attempt))

    def _verify(self, now: float) -> list[Command]:
        """The read-back of the mission last accepted, when due: flying it, with no
        resume still to follow up (its set-current goes first; a download takes seconds)."""
        items = self._verify_items
        if items is None or self.state is not FlightState.FLYING or self._resumed is not None:
            return []
        self._verify_items = None
        return self._issue(VerifyMission(op_id=self._op_id(), items=items), now)

    def _on_verify(self, ev: VerifyDone) -> list[Command]:
        if not isinstance(self._op, VerifyMission) or ev.op_id != self._op.op_id:
            return []
        self._op = None
        out: list[Command] = []
        if ev.message:
            out.append(Notify(text=f"read-back of the new mission failed: {ev.message}",
                              warning=True))
        elif ev.mismatches:
            out.append(Notify(text=f"mission read back differs: {'; '.join(ev.mismatches[:3])}",
                              warning=True))
        if self._last is not None:
            out += self._on_state(self._last, fresh=False)
        return out

    # -- launch -----------------------------------------------------------------------------
    def _on_launch(self, ev: LaunchDone) -> list[Command]:
        if not isinstance(self._op, Launch) or ev.op_id != self._op.op_id:
            return []
        self._op = None
        if not ev.ok:
            return self._finish(FinishReason.LAUNCH_FAILED, ev.message, ev.time_s)
        self._t_start = ev.time_s
        self.state = FlightState.FLYING
        if self._last_time_s is None:
            self._last_time_s = ev.time_s  # the vehicle answered: the link-loss clock starts
        # two commands (arm, start) with their COMMAND_ACKs: the first measure of what a
        # command costs here, for the hold's and set-current's budgets
        per_command_s = 0.5 * (ev.time_s - self._op_started_s)
        self._hold_lat.add(per_command_s)
        self._current_lat.add(per_command_s)
        if self._interrupted:
            return self._on_interrupt(ev.time_s)
        return [Notify(text=f"armed, mission started ({self.flavour.value}, strategy "
                            f"{self.keeper.strategy.value}, R "
                            f"{self.setup.sensor_range_m / 1000:g} km, l "
                            f"{self.vehicle.leg_limit_m / 1000:g} km)")]

    # -- the hold ---------------------------------------------------------------------------
    def _hold(self, st: VehicleState, *, reason: str, budget: tuple[float, float],
              instead_of_flying_on: bool = False) -> list[Command]:
        """Command a hold. ``instead_of_flying_on``: a hold for a conflict, declined when no
        orbit is clear of the real outlines but the held mission is (an interrupt's hold
        is always commanded)."""
        declined = self._hold_declined_at
        near = declined is not None and math.dist(declined, st.position_m) < 0.5 * max(
            self.vehicle.min_turn_radius_m, self.vehicle.acceptance_radius_m)
        # whether flying on stays clear of the real outlines: judged once, when asked
        held_clear = self._held_clear_of_real(st) if instead_of_flying_on and near else None
        if held_clear:
            return []  # declined here a moment ago, and flying on is still clear
        place = self._hold_place(st)
        d = self._conflict_m
        if instead_of_flying_on and not place.clear and held_clear is None:
            held_clear = self._held_clear_of_real(st)
        if instead_of_flying_on and not place.clear and held_clear:
            # an orbit into an obstacle is worse than a held mission that only enters a
            # margin (seen on the stub: the orbit took the plane 100 m into the obstacle
            # whose margin the mission grazed): fly on and keep resolving
            self._hold_declined_at = st.position_m
            return [Notify(text=f"not holding: {reason} ({d:.0f} m to the conflict), but no "
                                f"orbit here is clear of the real outlines and the held "
                                f"mission is; flying on while the conflict is resolved",
                           warning=True)]
        self._hold_declined_at = None
        if (instead_of_flying_on and not place.settled
                and self.vehicle.type is VehicleType.FIXED_WING
                and d > _HOLD_DEFER_FACTOR * budget[1]):
            # An orbit without room to settle is captured with an overshoot that can reach
            # past it (simulated flights 673 and 1399: holds commanded 1.6 km before the
            # conflict, 61 and 20 m into an obstacle on their capture); with the conflict
            # that far the vehicle flies on, the upload on its way may still land, and the
            # hold is placed again at every position until one has room or the conflict is
            # near.
            if self._hold_deferred:
                return []
            self._hold_deferred = True
            return [Notify(text=f"not holding yet: {reason} ({d:.0f} m to the conflict), but "
                                f"the best orbit here has no room to settle ({place.note}); "
                                f"flying on while that is more than {_HOLD_DEFER_FACTOR:g} x "
                                f"the hold's {budget[1]:.0f} m", warning=True)]
        self._hold_deferred = False
        # the hold replaces what the resume set going (not before: whether flying on is
        # clear is judged on the item the vehicle may fly after a resume not confirmed)
        op = self._hold_at(st, place.center_m, place.radius_m, clockwise=place.clockwise,
                           reason=reason, budget=budget)
        center = place.center_m
        return [Notify(text=f"holding: {reason} ({d:.0f} m to the conflict, budget "
                            f"{budget[0]:.0f} + {budget[1]:.0f} m); {place.note} at "
                            f"({center[0]:.0f}, {center[1]:.0f}) m, radius "
                            f"{place.radius_m:.0f} m", warning=True), op]

    def _hold_at(self, st: VehicleState, center_m: Point, radius_m: float, *, clockwise: bool,
                 reason: str, budget: tuple[float, float]) -> HoldAt:
        """The hold command (DO_REPOSITION) at ``center_m``, as the outstanding hold; it
        replaces what a resume set going."""
        self._resumed = None
        op = HoldAt(op_id=self._op_id(), method=HoldMethod.REPOSITION, center_m=center_m,
                    radius_m=radius_m, clockwise=clockwise, rel_alt_m=st.rel_alt_m,
                    reason=reason, final=self._interrupted)
        self._hold_op = op
        self._last_hold = op
        self._hold_op_started_s = st.time_s
        self._hold_budget = budget
        return op

    def _held_clear_of_real(self, st: VehicleState) -> bool:
        """Whether the path the vehicle flies on the mission it holds (legs and turns)
        stays out of every real outline. The mission being uploaded does not count here:
        that it would turn into a real outline should it land this moment is a chance,
        judged again at every report, where an orbit that enters one is a certainty
        (simulated flights 3120 and 9623, PX4 planes in enclosed pockets: least-bad orbits
        taken because the transition on its way would have turned into an obstacle had it
        landed at once; they entered 8.7 and 1.3 m, and declining them both are clear)."""
        if self._mission_unknown:
            return False
        real = self.keeper.real_array
        return not math.isfinite(self._path_conflict_m(st, real, real, landing=False))

    def _on_hold(self, ev: HoldDone) -> list[Command]:
        op = self._hold_op
        if op is None or ev.op_id != op.op_id:
            return []
        self._close_hold_op(op, accepted=ev.accepted,
                            ack_ms=ev.elapsed_s * 1e3 if ev.accepted else math.nan)
        st = self._last
        if ev.accepted:
            self._hold_lat.add(ev.elapsed_s)
            self._holding = op
            self._hold_seen_s = st.boot_s if st is not None else None
            if self._interrupted:
                return self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                    f"the vehicle holds at ({op.center_m[0]:.0f}, {op.center_m[1]:.0f}) m"),
                    ev.time_s)
            if self.state is not FlightState.LINK_LOST:
                self.state = FlightState.HOLDING
            out: list[Command] = [Notify(text=f"holding at ({op.center_m[0]:.0f}, "
                                              f"{op.center_m[1]:.0f}) m (accepted in "
                                              f"{ev.elapsed_s * 1e3:.0f} ms); planning a "
                                              f"clear route from there")]
            if self._last is not None:
                out += self._on_state(self._last, fresh=False)
            return out
        out = [Notify(text=f"hold not accepted: {ev.message}", warning=True)]
        if self._interrupted:
            if st is None or self.state is FlightState.LINK_LOST:
                return self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                    "the hold was not accepted"), ev.time_s)
            return out + self._hold(st, reason=op.reason, budget=(0.0, 0.0))
        if st is not None:
            out += self._on_state(st, fresh=False)  # decides again: hold, or replan
        return out

    def _close_hold_op(self, op: HoldAt, *, accepted: bool, ack_ms: float) -> None:
        """The outstanding hold ``op`` is over: its record."""
        self._hold_op = None
        st = self._last
        self.report.holds.append(HoldRecord(
            t_s=self._t(self._hold_op_started_s), boot_s=st.boot_s if st else 0.0,
            position_m=st.position_m if st else self.setup.start_m, center_m=op.center_m,
            radius_m=op.radius_m, reason=op.reason, conflict_m=self._conflict_m,
            budget_m=sum(self._hold_budget), accepted=accepted, ack_ms=ack_ms))

    def _hold_lost(self, st: VehicleState) -> list[Command]:
        """The vehicle flies its mission (a report sent after the hold was seen shows the
        mission mode, and no resume of ours runs): the hold is not what it flies — a late
        MISSION_START of a resume taken as failed, or a GCS. Its mission is judged again
        at once, as in flight (conflict, hold)."""
        self._holding = None
        self._hold_seen_s = None
        self._confirming = None
        self._flying_to_m = None
        self._cached_then = None
        self.state = FlightState.RESOLVING
        self._attempt = 0
        return [Notify(text=f"the vehicle flies its mission (item {st.seq}), not the "
                            f"companion's hold; judging that mission again", warning=True)]

    def _on_resume(self, ev: ResumeDone) -> list[Command]:
        if not isinstance(self._op, Resume) or ev.op_id != self._op.op_id:
            return []
        self._op = None
        kind, self._resume_kind = self._resume_kind, ""
        hold = self._hold_op
        if hold is not None and hold.op_id < ev.op_id:
            # a hold commanded before this resume (taken as in effect from the mode while
            # its own answer was late): the shell stopped it when the resume started, so
            # its answer never comes, accepted resume or not. (Real ArduCopter beside CPU
            # hogs: the answer came 45 s of flight later, and until then no conflict was
            # acted on — the copter flew on at a sensed obstacle and entered it.)
            self._close_hold_op(hold, accepted=self._holding is hold, ack_ms=math.nan)
        if not ev.accepted:
            self._resume_kind = kind
            out: list[Command] = [Notify(text=f"could not resume the mission: {ev.message}; "
                                              f"trying again", warning=True)]
            # the item was made current by the first attempt: only MISSION_START again (a
            # DO_SET_MISSION_CURRENT each time pulled a vehicle that had resumed back)
            return out + self._issue(Resume(op_id=self._op_id(), seq=ev.seq,
                                            set_current=False,
                                            timeout_s=self._command_timeout_s()), ev.time_s)
        if kind == "rtl":
            self._mission_ended_s = None
            self.report.mode_recoveries += 1
        out = []
        if self._confirming is not None:
            c = self._confirming
            self._confirming = None
            out.append(self._record(c.pending, c.ack_s, (ev.time_s - c.pending.started_s)
                                    if ev.confirmed else math.nan, ev.seq, c.resends,
                                    ev.time_s))
        self._holding = None
        if self._hold_op is None:  # a hold commanded meanwhile is still ours
            self._last_hold = None
        self._flying_to_m = None
        self._cached_then = None
        self.state = FlightState.FLYING
        self._resumed = None if ev.confirmed else (ev.seq, ev.time_s)
        self._resumed_leg = None if self._last is None else (ev.seq, self._last.position_m)
        self._cached_from = None  # MISSION_START reloaded the item from the new mission
        if self.mission is not None:
            self._loaded = (ev.seq, (self.mission.items,))
        out.append(Notify(text=f"back in AUTO (the mission mode), flying item {ev.seq}"
                               + ("" if ev.confirmed else " (not confirmed)")))
        if self._last is not None:
            out += self._on_state(self._last, fresh=False)
        return out

    # -- interrupt --------------------------------------------------------------------------
    def _interrupt_message(self, what: str) -> str:
        mode = self._last.mode.describe() if self._last and self._last.mode else "unknown"
        return (f"interrupted: {what}; the vehicle is armed and in {mode}, "
                f"last reported item {self._last.seq if self._last else None}")

    def _on_interrupt(self, now: float) -> list[Command]:
        self._interrupted = True
        if self.state is FlightState.STARTING:
            if isinstance(self._op, Launch):
                return []  # answered at LaunchDone
            return self._finish(FinishReason.INTERRUPTED,
                                "interrupted before the vehicle was launched", now)
        if self.state is FlightState.LINK_LOST or self._last is None:
            return self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                "the link is lost; the vehicle keeps its mission"), now)
        if self._holding is not None:
            return self._finish(FinishReason.INTERRUPTED, self._interrupt_message(
                "the vehicle is in the companion's hold"), now)
        if self._hold_op is not None:
            return []
        return self._hold(self._last, reason="interrupted by the user",
                          budget=(0.0, 0.0))

