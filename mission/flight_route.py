"""The route a vehicle flies and the DETG-TG decisions about it, as pure geometry.

:class:`RouteKeeper` holds the route the vehicle is flying and the obstacles known so far,
and decides — from the position and course the vehicle *reports* and the mission item it is
flying to — whether to replan and what the new route is (pop-up: :func:`mission.detg_tg.replan`
of the conflicting sub-path; unknown world: :class:`mission.detg_tg.UnknownWorldPlanner`'s
legs, extended two legs ahead and cut back to where a fixed wing can hold). It knows nothing
of MAVLink, time or I/O: ``companion.flight_controller`` drives it. The notes on heading,
lead point, holdable route ends and turns are in ``companion/replan.py``'s module docstring
and ``docs/flight_controller.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from mission.detg_tg import (
    FLIGHT_DECISION_SEARCH,
    FLIGHT_REJOIN_CHOICE,
    UnknownWorldPlanner,
    departure_turn,
    first_conflict,
    replan,
    turn_arc_points,
)
from mission.geometry import (
    Ellipse,
    EllipseArray,
    FloatArray,
    Point,
    path_length_m,
    wrap_angle_rad,
)
from mission.loiter import Loiter, tangent_loiter
from mission.orbit_capture import Orbit, orbit_capture_m
from mission.planner import plan_route
from mission.result import PlanResult, PlanStatus
from mission.sensing import SensedObstacle
from mission.turns import fly_over_arc, flyable_turns
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World

__all__ = [
    "GRAZE_FRACTION",
    "Decision",
    "ReplanFailure",
    "RouteKeeper",
    "RouteReason",
    "Strategy",
    "conflict_distance_m",
    "first_not_passed",
    "flown_turn_m",
    "hold_radius_m",
]

#: a path that dips into an obstacle's r_safe margin by less than this share of r_safe is
#: not a conflict: the vehicle's chord from off its leg to a waypoint tangent to an
#: inflated outline dips about a metre (0.3 m seen on the stub), and treating that as a
#: conflict commanded a hold whose orbit was no better
GRAZE_FRACTION = 0.1


class Strategy(Enum):
    """Which DETG-TG condition to fly (``--strategy``)."""

    AUTO = "auto"  # unknown when the world has no known obstacles, else popup
    POPUP = "popup"
    UNKNOWN = "unknown"

    def resolve(self, world: World) -> Strategy:
        """AUTO made concrete for ``world``."""
        if self is Strategy.AUTO:
            return Strategy.POPUP if world.obstacles else Strategy.UNKNOWN
        return self


class RouteReason(Enum):
    """Why a route was planned."""

    INITIAL = "initial"  # the first route, from the start
    CONFLICT = "conflict"  # a sensed obstacle crosses the route the vehicle holds
    EXTEND = "extend"  # the unknown world's next legs
    TRANSITION = "transition"  # a late route could not be joined from where the vehicle was
    HOLD = "hold"  # from the companion's own clear hold (flight_controller)


@dataclass(frozen=True, slots=True)
class Decision:
    """A new route to upload. ``route_m[0]`` is the position it was planned from (not an
    item); ``route_m[1]`` is the first mission item; ``lead`` says whether that item is
    the lead point ahead of the vehicle."""

    reason: RouteReason
    route_m: tuple[Point, ...]
    trigger: tuple[str, ...]
    plan_ms: float
    planner: str
    note: str = ""
    lead: bool = False
    is_pa: tuple[bool, ...] = ()
    #: where the vehicle was when it was planned (the unknown world's sensed disc is
    #: round it); None: ``route_m[0]``
    sensed_from_m: Point | None = None


@dataclass(frozen=True, slots=True)
class ReplanFailure:
    """Replanning failed; the vehicle keeps its mission."""

    reason: RouteReason
    message: str
    trigger: tuple[str, ...]
    #: no route is within the vehicle's range (``max_range_m``): a check failed, not a path
    over_range: bool = False


@dataclass(frozen=True)
class _Legs:
    """A re-anchored route (RouteKeeper._reanchored): points from the vehicle's position,
    which are the planner's, the replan note, the planner, and how many turns on it were
    left blocked on both sides."""

    route: list[Point]
    flags: list[bool]
    note: str
    planner: str
    blocked: int

    @property
    def planner_points(self) -> int:
        """How many points this added to the planner's ``Pa`` (all but the position)."""
        return sum(self.flags[1:])


def _pts(arr: FloatArray | Sequence[Point]) -> list[Point]:
    return [(float(x), float(y)) for x, y in np.asarray(arr, dtype=float).reshape(-1, 2)]


def _split_long_legs(route: list[Point], flags: list[bool], limit_m: float
                     ) -> tuple[list[Point], list[bool]]:
    """``route`` with every leg after the first longer than ``limit_m`` cut into equal
    pieces of at most ``limit_m`` (Algorithm 2's leg limit ``l``); the added points lie on
    the leg (same line, same clearance) and are not the planner's (flag False).

    >>> _split_long_legs([(0.0, 0.0), (1.0, 0.0), (4.0, 0.0)], [True, True, True], 1.5)
    ([(0.0, 0.0), (1.0, 0.0), (2.5, 0.0), (4.0, 0.0)], [True, True, False, True])
    """
    if limit_m <= 0.0 or len(route) < 3:
        return route, flags
    out, out_flags = route[:2], flags[:2]
    for a, b, flag in zip(route[1:], route[2:], flags[2:], strict=False):
        n = math.ceil(math.dist(a, b) / limit_m - 1e-9)
        for k in range(1, n):
            t = k / n
            out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
            out_flags.append(False)
        out.append(b)
        out_flags.append(flag)
    return out, out_flags


class RouteKeeper:
    """The companion's picture of the route and the DETG-TG decisions (pure, no I/O).

    ``route`` is the polyline of the mission the vehicle flies: ``route[0]`` where it was
    planned from, ``route[1:]`` the mission's waypoints, the last one the goal (or, in the
    unknown world, the last planned point). A *target index* ``r`` is the route index of the
    item the vehicle flies to (``len(route)`` once it reached the end).
    """

    def __init__(self, world: World, vehicle: VehicleProfile, *, strategy: Strategy,
                 start_m: Point, detour_limit: float | None = None,
                 sensor_range_m: float | None = None,
                 rejoin_choice: bool = FLIGHT_REJOIN_CHOICE) -> None:
        self.world = world
        self.sensor_range_m = (vehicle.sensor_range_m if sensor_range_m is None
                               else float(sensor_range_m))
        self.detour_limit = detour_limit
        self.rejoin_choice = rejoin_choice
        self.vehicle = vehicle
        self.strategy = strategy.resolve(world)
        self.start_m = (float(start_m[0]), float(start_m[1]))
        self._known: list[Ellipse] = list(world.inflated())
        self.known_labels: list[str] = [o.label for o in world.obstacles]
        self.sensed: list[SensedObstacle] = []
        self.route: list[Point] = []
        self.is_pa: list[bool] = []
        self.hold: Loiter | None = None
        self._fresh: list[int] = []  # indices into known learnt since the route was accepted
        self._planned_with = 0  # how many obstacles were known when the route was planned
        self._arrays: dict[float, EllipseArray] = {}  # _shrunk_array, by shrink
        self._arrays_for = -1  # ... made for this many known obstacles
        self._turn_cache: dict[tuple[Point, Point, Point], list[Point]] = {}
        self._route_known = 0  # ... the route the vehicle flies (accept)
        self._planner: UnknownWorldPlanner | None = None
        # In flight the complete planner runs for the detour guard and every fallback: its
        # first call would import scipy (1 s of wall clock, 20 s of vehicle time at x20).
        from mission import optimal

        optimal.preload()
        if self.strategy is Strategy.UNKNOWN:
            self._planner = UnknownWorldPlanner(self.start_m, world.goal_m,
                                                leg_limit_m=vehicle.leg_limit_m,
                                                bounds_m=world.bounds_m)
            self._planner.learn(self._known)

    # -- state ----------------------------------------------------------------------------
    @property
    def known(self) -> tuple[Ellipse, ...]:
        """Every inflated obstacle known now (world's known ones, then sensed ones)."""
        return tuple(self._known)

    def _shrunk_array(self, shrink_m: float) -> EllipseArray:
        """The known obstacles with ``shrink_m`` off both semi-axes, as one
        :class:`EllipseArray`, kept until an obstacle is added."""
        if self._arrays_for != len(self._known):
            self._arrays.clear()
            self._arrays_for = len(self._known)
        arr = self._arrays.get(shrink_m)
        if arr is None:
            arr = EllipseArray([e.inflated(-shrink_m) if shrink_m else e for e in self._known])
            self._arrays[shrink_m] = arr
        return arr

    @property
    def half_margin_array(self) -> EllipseArray:
        """The known obstacles shrunk by half of ``r_safe`` (the transition and turn checks:
        a choice between flying on and another upload or a hold)."""
        return self._shrunk_array(0.5 * self.world.r_safe_m)

    @property
    def known_array(self) -> EllipseArray:
        """:attr:`known` as one :class:`EllipseArray`."""
        return self._shrunk_array(0.0)

    @property
    def conflict_array(self) -> EllipseArray:
        """The known obstacles shrunk by ``GRAZE_FRACTION`` of ``r_safe``: what the held
        mission must not enter (a conflict)."""
        return self._shrunk_array(GRAZE_FRACTION * self.world.r_safe_m)

    @property
    def real_array(self) -> EllipseArray:
        """The known obstacles' real outlines (shrunk by ``r_safe``)."""
        return self._shrunk_array(self.world.r_safe_m)

    @property
    def learnt_since_route(self) -> tuple[Ellipse, ...]:
        """The inflated obstacles learnt after the route the vehicle flies was planned (the
        only ones it can conflict with)."""
        return tuple(self._known[self._route_known:])

    @property
    def at_goal_route(self) -> bool:
        """True when the route ends at the goal."""
        return bool(self.route) and math.dist(self.route[-1], self.world.goal_m) <= 1e-6

    def learn(self, sensed: Sequence[SensedObstacle]) -> list[str]:
        """Add newly sensed obstacles; returns their labels."""
        new = [s for s in sensed if s.label not in self.known_labels]
        for s in new:
            self._fresh.append(len(self._known))
            self.known_labels.append(s.label)
            self._known.append(s.inflated)
            self.sensed.append(s)
        if new and self._planner is not None:
            self._planner.learn([s.inflated for s in new])
        return [s.label for s in new]

    def initial_route(self) -> Decision | ReplanFailure:
        """The first route from the start (pop-up: SETG-TG with fallback; unknown: two legs)."""
        t0 = time.perf_counter()
        self._planned_with = len(self._known)
        if self._planner is None:
            res = plan_route(self.start_m, self.world.goal_m, self._known,
                             bounds_m=self.world.bounds_m, search=FLIGHT_DECISION_SEARCH)
            found = res.ok
            if found:
                res = self._within_range(res)
            ms = (time.perf_counter() - t0) * 1e3
            if not res.ok:
                return ReplanFailure(reason=RouteReason.INITIAL, message=res.message,
                                     trigger=(), over_range=found)
            route = _pts(res.waypoints_m)
            return Decision(reason=RouteReason.INITIAL, route_m=tuple(route), trigger=(),
                            plan_ms=ms, planner=res.planner, is_pa=tuple([True] * len(route)))
        step = self._planner.next_waypoints(self.start_m, legs=2)
        ms = (time.perf_counter() - t0) * 1e3
        if not step.ok:
            return ReplanFailure(reason=RouteReason.INITIAL, message=step.message,
                                 trigger=())
        route, flags, note = self._holdable([self.start_m, *_pts(step.waypoints_m)],
                                            [True] * (1 + len(step.waypoints_m)))
        return Decision(reason=RouteReason.INITIAL, route_m=tuple(route), trigger=(),
                        plan_ms=ms, planner=step.planner, note=note, is_pa=tuple(flags))

    def _within_range(self, res: PlanResult) -> PlanResult:
        """The first route of a known world, within the vehicle's range (issue 13.1, as
        for ``companion plan``): when SETG-TG's route is longer than ``max_range_m``, the
        optimal planner's route over the same obstacles, said so; when that is longer too,
        a failure that says the shortest route is over the range."""
        from mission import optimal

        limit = self.vehicle.max_range_m
        if res.length_m <= limit or res.planner.startswith("optimal"):
            best = res
        else:
            best = optimal.plan(self.start_m, self.world.goal_m, self._known,
                                bounds_m=self.world.bounds_m)
            if best.ok:
                best = optimal.as_fallback(
                    best, reason=f"SETG-TG's route, {res.length_m / 1e3:.1f} km, is over the "
                                 f"{limit / 1e3:.1f} km range", iterations=res.iterations)
        if not best.ok or best.length_m <= limit:
            return best
        return PlanResult(PlanStatus.NO_PATH, best.planner, np.zeros((0, 2)), 0.0,
                          message=f"no route within the range: the shortest route is "
                                  f"{best.length_m / 1e3:.1f} km, over the vehicle's "
                                  f"{limit / 1e3:.1f} km (max_range_m)")

    def accept(self, decision: Decision, *, hold: Loiter | None = None) -> None:
        """The vehicle now flies ``decision.route_m``, and orbits ``hold`` at its end (a fixed
        wing's finish orbit as uploaded; None: it holds at the route's end)."""
        self.route = list(decision.route_m)
        self.hold = hold
        self.is_pa = list(decision.is_pa) if decision.is_pa else [True] * len(self.route)
        # The new route is verified against everything known when it was planned; only
        # obstacles learnt after that can conflict with it.
        self._fresh = [k for k in self._fresh if k >= self._planned_with]
        self._route_known = self._planned_with

    def checkpoint(self) -> object:
        """The planning state before a decision (:meth:`rollback` when its upload failed:
        the unknown world's planner must not keep legs the vehicle never held)."""
        return (self._planned_with,
                None if self._planner is None else self._planner.checkpoint())

    def rollback(self, token: object) -> None:
        """Undo the planning since :meth:`checkpoint` (obstacles learnt since stay known,
        and stay fresh: they are checked against the route the vehicle still holds)."""
        assert isinstance(token, tuple) and len(token) == 2
        planned_with, planner = token
        self._planned_with = int(planned_with)
        if self._planner is not None and planner is not None:
            self._planner.rollback(planner)

    # -- holding --------------------------------------------------------------------------
    @property
    def sensed_radius_m(self) -> float:
        """How far from the vehicle everything is known in the unknown world: the sensor's
        range less ``r_safe`` (sensing measures to the real outline, the planner keeps
        clear of the inflated one)."""
        return self.sensor_range_m - self.world.r_safe_m

    def loiter_for(self, route: Sequence[Point], *, sensed_from_m: Point | None = None
                   ) -> Loiter | None:
        """The fixed wing's finish orbit for ``route`` (:func:`mission.loiter.tangent_loiter`
        through its end, tangent to the last leg, or up to two loiter radii further on),
        clear of every known obstacle; in the unknown world also inside what the sensor
        has seen from ``sensed_from_m`` (the vehicle when the route was planned; None:
        ``route[0]``), :attr:`sensed_radius_m`. None for a multirotor or when no side is
        clear."""
        radius = self.vehicle.loiter_radius_m
        if self.vehicle.type is not VehicleType.FIXED_WING or radius <= 0.0:
            return None
        unknown = self.strategy is Strategy.UNKNOWN
        centre = route[0] if sensed_from_m is None else sensed_from_m
        return tangent_loiter(route, self._known, radius_m=radius, bounds_m=self.world.bounds_m,
                              sensed_from_m=centre if unknown else None,
                              sensed_radius_m=self.sensed_radius_m,
                              max_extension_m=2.0 * radius)

    def _within_sensed(self, route: list[Point], flags: list[bool], centre_m: Point
                       ) -> tuple[list[Point], list[bool], str]:
        """The unknown world's new route cut where it leaves what the sensor has seen from
        ``centre_m`` (:attr:`sensed_radius_m`), for a fixed wing: the vehicle flies its last
        accepted mission on its own when the link is lost, and beyond that disc nothing is
        known. (In a 10 s link cut at a SITL speed-up of 20 the stub's plane flew a route
        that reached 1.9 km from where it was planned, and its end loiter into an obstacle
        nobody had sensed.) The planner forgets the points cut off and goes on from the
        cut."""
        assert self._planner is not None
        radius = self.sensed_radius_m
        out = next((i for i in range(1, len(route))
                    if math.dist(route[i], centre_m) > radius), None)
        if out is None or math.dist(route[out - 1], centre_m) > radius:
            return route, flags, ""
        a, b = route[out - 1], route[out]
        t = _disc_exit(a, b, centre_m, radius)
        p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
        self._planner.discard_unflown(sum(flags[out:]))
        cut = path_length_m(np.array([p, *route[out:]]))
        note = f"cut {cut:.0f} m short at the edge of what the sensor has seen"
        if math.dist(p, a) < 1.0 and out > 1:
            return route[:out], flags[:out], note
        return [*route[:out], p], [*flags[:out], False], note

    def _holdable(self, route: list[Point], flags: list[bool],
                  sensed_from_m: Point | None = None) -> tuple[list[Point], list[bool], str]:
        """The unknown world's new route, for a fixed wing within what the sensor has seen
        from ``sensed_from_m`` (the vehicle; None: ``route[0]``, :meth:`_within_sensed`) and
        cut back so that it can hold at its end.

        If the next legs are late (a slow link) the vehicle flies to the end of what it has
        and orbits there, so that orbit must be clear. When no tangent orbit at the route's
        end is, the route is cut at the last point back along its legs (every quarter loiter
        radius) where one is; the planner forgets the points cut off and goes on from the
        cut. Unchanged when the end is the goal, or nothing better is found.
        """
        # Not for a multirotor (yet): its profile's R = 300 m < 2 l cut every route short
        # of the goal, and on real ArduCopter a partial route's end loiter then stalled the
        # flight (MISSION_CURRENT showed the new mission's item 1 while the copter hovered
        # at the old mission's cached loiter for 130 s: CI, 24 Dec)
        if (self._planner is None or len(route) < 2
                or self.vehicle.type is not VehicleType.FIXED_WING):
            return route, flags, ""
        centre = route[0] if sensed_from_m is None else sensed_from_m
        route, flags, edge = self._within_sensed(route, flags, centre)
        route, flags, cut = self._holding_orbit(route, flags, centre)
        return route, flags, "; ".join(x for x in (edge, cut) if x)

    def _holding_orbit(self, route: list[Point], flags: list[bool], centre: Point
                       ) -> tuple[list[Point], list[bool], str]:
        """:meth:`_holdable`'s cut back to a clear holding orbit (a fixed wing's)."""
        if (math.dist(route[-1], self.world.goal_m) <= 1e-6
                or self.loiter_for(route, sensed_from_m=centre) is not None):
            return route, flags, ""
        assert self._planner is not None
        step = max(self.vehicle.loiter_radius_m / 4.0, 1.0)
        for i in range(len(route) - 1, 0, -1):
            a, b = route[i - 1], route[i]
            n = max(1, math.ceil(math.dist(a, b) / step))
            for k in range(1, n):
                t = 1.0 - k / n
                p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
                if self.loiter_for([route[0], *route[1:i], p], sensed_from_m=centre) is None:
                    continue
                self._planner.discard_unflown(sum(flags[i:]))
                cut = math.dist(p, route[-1])
                # the cut point is not one of the planner's points (it plans on from it)
                return ([*route[:i], p], [*flags[:i], False],
                        f"cut back {cut:.0f} m to a clear holding orbit")
        return route, flags, ""

    def _turns(self, route: list[Point], flags: list[bool], heading_rad: float | None
               ) -> tuple[list[Point], list[bool], str, int]:
        """A fixed wing's sharp turns (from its course onto the first leg, and at every
        waypoint) checked and, where the autopilot's own turn could run into an obstacle or
        is a near-reversal, anticipated or flown as explicit arcs
        (:func:`mission.turns.flyable_turns`); added points are not the planner's (flag
        False), a fillet's end stands for the waypoint it replaces."""
        if self.vehicle.type is not VehicleType.FIXED_WING or len(route) < 2:
            return route, flags, "", 0
        t = flyable_turns(route, self._known, turn_radius_m=self.vehicle.min_turn_radius_m,
                          heading_rad=heading_rad, bounds_m=self.world.bounds_m)
        if not t.changed:
            return route, flags, t.note, t.blocked
        return (_pts(t.route_m), [k >= 0 and flags[k] for k in t.source], t.note,
                t.blocked)

    # -- decisions ------------------------------------------------------------------------
    def _lead(self, pos: Point, heading_rad: float | None, lead_m: float) -> Point | None:
        if heading_rad is None or lead_m <= 0.0:
            return None
        a = (pos[0] + lead_m * math.cos(heading_rad), pos[1] + lead_m * math.sin(heading_rad))
        exact = EllipseArray(self._known)
        x0, y0, x1, y1 = self.world.bounds_m
        if not (x0 <= a[0] <= x1 and y0 <= a[1] <= y1):
            return None
        if len(exact) and (exact.first_hit(pos, a) >= 0 or exact.containing(*a).any()):
            return None
        return a

    def target_ahead(self, position_m: Point, target_index: int, acceptance_m: float) -> int:
        """The target index corrected for items the vehicle has already passed: the
        vehicle's MISSION_CURRENT comes at 1 Hz and on change, and a lost one leaves the
        companion a second behind (hundreds of metres at a SITL speed-up); a replan built
        from a passed item would send the vehicle back to it. An item counts as passed when
        the vehicle is within ``acceptance_m`` of it or beyond the line through it square
        to its leg (the fixed-wing rule of both autopilots)."""
        return first_not_passed(self.route, position_m, max(1, target_index), acceptance_m,
                                self.pass_reach_m(acceptance_m))

    def pass_reach_m(self, acceptance_m: float) -> float:
        """How far from an item the vehicle may be and still have passed it
        (:func:`first_not_passed`): within the turns a fixed wing flies past an item it
        overshoots (two minimum turn radii), two acceptance radii for a multirotor."""
        turn = (self.vehicle.min_turn_radius_m if self.vehicle.type is VehicleType.FIXED_WING
                else acceptance_m)
        return acceptance_m + 2.0 * turn

    def turn_conflict_m(self, position_m: Point, heading_rad: float, path_m: Sequence[Point],
                        obstacles: EllipseArray | None = None, *,
                        orbit: Orbit | None = None) -> float:
        """Distance along the path a fixed wing flies on ``path_m`` (the held path from
        :meth:`held_path`, which starts at or near the vehicle) to where it enters a known
        obstacle shrunk by half of ``r_safe``; inf when that is clear.

        The legs themselves are checked straight, from the vehicle's projection on them;
        this is the rest of what the vehicle flies (:func:`flown_turn_m` at the minimum turn
        radius): its own turn from its course onto the item it flies to (a new route from
        where it was, an item made current behind it) and its turn at every waypoint after
        that (a sharp turn that could be neither anticipated nor flown as an arc clear of
        the obstacles: the autopilot turns all the same, and overshoots). ``obstacles``:
        others than the half-margin ones (e.g. :attr:`real_array`). ``orbit``: the loiter
        the path ends on; the way onto it from the path's last point, on the last leg's
        course, is flown too (:func:`mission.orbit_capture.orbit_capture_m`: a plane
        resumed onto a partial route's end from off its last leg met the tangent orbit
        there on another course and swung 31 m into an obstacle, a thorough property run's
        counterexample). A path of one point is a vehicle past its route's last item,
        flying the loiter item itself: its capture from the vehicle's pose (ArduPilot,
        its cached item reached, went straight on to a loiter whose tangent point it never
        flew: 580 m from the centre of a 250 m orbit and 104 m into an obstacle)."""
        if self.vehicle.type is not VehicleType.FIXED_WING or not self._known or not path_m:
            return math.inf
        obstacles = self.half_margin_array if obstacles is None else obstacles
        radius = self.vehicle.min_turn_radius_m
        if len(path_m) < 2:
            if orbit is None:
                return math.inf
            d, _k = conflict_distance_m(
                orbit_capture_m(position_m, heading_rad, orbit, radius), obstacles)
            return d
        start, first = path_m[0], path_m[1]
        leg = math.dist(start, first)
        if math.dist(start, position_m) > 1.0 and leg > radius:
            # the path starts at the vehicle's projection on its leg (or at the waypoint it
            # has just reached): the autopilot's track controller steers back onto that
            # line ahead of it (about a turn radius: the L1 distance), not straight for the
            # waypoint. When that point lies inside the turning circle (the course far off
            # the leg), the controller does not orbit it: the point moves on down the line
            # as the vehicle turns (line_join_m)
            t = radius / leg
            aim = (start[0] + t * (first[0] - start[0]), start[1] + t * (first[1] - start[1]))
            if _inside_turn(position_m, heading_rad, aim, radius):
                flown = line_join_m(position_m, heading_rad, start, first, radius)
            else:
                flown = [*flown_turn_m(position_m, heading_rad, aim, radius),
                         (float(first[0]), float(first[1]))]
        else:
            flown = flown_turn_m(position_m, heading_rad, first, radius)
        for k in range(1, len(path_m) - 1):
            a, b, c = path_m[k - 1] if k > 1 else flown[-2], path_m[k], path_m[k + 1]
            turn = self._waypoint_turn(a, b, c, radius)
            flown.extend(turn)
            flown.append((float(c[0]), float(c[1])))
        if orbit is not None:
            a, b = (path_m[-2] if len(path_m) > 2 else flown[-2]), path_m[-1]
            if math.dist(a, b) > 1e-6:
                course = math.atan2(b[1] - a[1], b[0] - a[0])
                flown.extend(orbit_capture_m(b, course, orbit, radius)[1:])
        d, _k = conflict_distance_m(flown, obstacles)
        return d

    def _waypoint_turn(self, a: Point, b: Point, c: Point, radius_m: float) -> list[Point]:
        """The arc points of the turn a fixed wing flies at waypoint ``b`` from the leg
        ``a -> b`` onto ``c`` (none for a turn under 10 degrees); cached per waypoint."""
        key = (a, b, c)
        hit = self._turn_cache.get(key)
        if hit is not None:
            return hit
        h_in = math.atan2(b[1] - a[1], b[0] - a[0])
        h_out = math.atan2(c[1] - b[1], c[0] - b[0])
        if abs(wrap_angle_rad(h_out - h_in)) < math.radians(10.0):
            pts: list[Point] = []
        else:
            pts = flown_turn_m(b, h_in, c, radius_m)[1:-1]
        if len(self._turn_cache) > 4096:
            self._turn_cache.clear()
        self._turn_cache[key] = pts
        return pts

    def transition_ok(self, position_m: Point, heading_rad: float | None,
                      target_index: int) -> bool:
        """Whether the vehicle at ``position_m`` on course ``heading_rad`` can be sent
        straight on to ``route[target_index]``: that leg and, for a fixed wing, its own
        turns onto it and at the next waypoint (:func:`mission.turns.flyable_turns` changes
        nothing) clear of every known obstacle by at least half of ``r_safe``. A new route
        is planned for where the vehicle was; it takes effect where the vehicle is —
        seconds later on a lossy link, kilometres at a SITL speed-up. (Half the margin:
        this is a choice between the route and another upload while the vehicle flies on;
        the routes themselves keep the whole of it.)"""
        r = target_index
        if not self.route or r >= len(self.route) or r < 1:
            return True
        pos = (float(position_m[0]), float(position_m[1]))
        exact = self.half_margin_array
        half = exact.ellipses
        if len(exact) and not exact.containing(*pos).any() and exact.first_hit(
                pos, self.route[r]) >= 0:
            return False
        if self.vehicle.type is not VehicleType.FIXED_WING or heading_rad is None:
            return True
        t = flyable_turns([pos, *self.route[r:r + 2]], half,
                          turn_radius_m=self.vehicle.min_turn_radius_m,
                          heading_rad=heading_rad, bounds_m=self.world.bounds_m)
        return not (t.changed or t.blocked)

    def rebase(self, position_m: Point, heading_rad: float | None, target_index: int, *,
               lead_m: float = 0.0, reason: RouteReason = RouteReason.TRANSITION
               ) -> Decision | ReplanFailure:
        """A new route from the vehicle's pose now (its lead point, turn and all): what
        follows a route whose :meth:`transition_ok` failed when it was to take effect, a
        conflict whose upload failed (the vehicle has flown on), or the companion's hold."""
        pos = (float(position_m[0]), float(position_m[1]))
        r = max(1, min(target_index, len(self.route)))
        if r >= len(self.route) and self._planner is None:
            r = len(self.route) - 1  # at the end: replan the last leg's way to the goal
        return self._replan(pos, heading_rad, r, lead_m, reason=reason)

    def held_path(self, position_m: Point, target_index: int,
                  flying_to_m: Point | None = None, *,
                  leg_from_m: Point | None = None) -> list[Point]:
        """The path the vehicle flies on the route it holds, from its projection on the leg
        it flies (where the autopilot's track controller holds it; a fixed wing's turn
        may take it into a margin, which is not a conflict). ``flying_to_m``: the item it
        really flies to when that is not the route's (ArduPilot's cached item after an
        upload whose new item is not current yet), straight from the vehicle.
        ``leg_from_m``: where the leg to ``route[target_index]`` starts when that is not the
        route's previous point (a mission resumed from a hold: the autopilot tracks the line
        from where the vehicle took the item)."""
        r = max(1, target_index)
        if flying_to_m is not None:
            return [(float(position_m[0]), float(position_m[1])), flying_to_m,
                    *self.route[r:]]
        if not self.route or r >= len(self.route):
            return [(float(position_m[0]), float(position_m[1]))]
        if leg_from_m is not None:
            return [_on_segment(position_m, leg_from_m, self.route[r]), *self.route[r:]]
        return [self.on_route(position_m, r), *self.route[r:]]

    def on_route(self, position_m: Point, target_index: int) -> Point:
        """The vehicle's position projected onto the leg it flies (``route[r-1] -> route[r]``):
        where the autopilot's track controller holds it, and the start of the planned
        remaining route."""
        r = max(1, min(target_index, len(self.route) - 1))
        return _on_segment(position_m, self.route[r - 1], self.route[r])

    def decide(self, position_m: Point, heading_rad: float | None, target_index: int, *,
               lead_m: float = 0.0) -> Decision | ReplanFailure | None:
        """What to do now: a new route, a failure to report, or nothing (None).

        A replan is due when an obstacle learnt since the route was accepted conflicts with
        the planned remaining route (from the vehicle's projection on its current leg).
        Deviations of the vehicle itself from the planned legs (turns of a fixed wing) are
        the autopilot's to correct and never trigger a replan.
        """
        pos = (float(position_m[0]), float(position_m[1]))
        r = max(1, target_index)
        if not self.route:
            return None
        if r >= len(self.route) - 1:
            self._plan_past_a_short_route()
        if r >= len(self.route):
            # At the end of the mission. In the unknown world that is the loiter at the last
            # planned point (the vehicle got there before the next legs were uploaded, e.g.
            # after a link outage): carry on from there.
            if self._planner is not None and not self._planner.done:
                return self._extend_from_hold(pos, heading_rad, lead_m)
            return self._on_to_goal(pos, heading_rad, r, lead_m)
        if self._fresh:
            fresh = EllipseArray([self._known[k] for k in self._fresh])
            planned = [self.on_route(pos, r), *self.route[r:]]
            if first_conflict(fresh, planned) >= 0:
                return self._replan(pos, heading_rad, r, lead_m)
            self._fresh = []
        if (self._planner is not None and not self._planner.done
                and r >= len(self.route) - 1):
            return self._extend(pos, heading_rad, r)
        if r >= len(self.route) - 1:
            return self._on_to_goal(pos, heading_rad, r, lead_m)
        return None

    def _on_to_goal(self, pos: Point, heading_rad: float | None, r: int,
                    lead_m: float) -> Decision | ReplanFailure | None:
        """A known or pop-up world's route that stops short of the goal (only its first
        legs were uploaded, to get a replan through a lossy link), on its last leg or at
        its end loiter: the route on from there to the goal, its conflicts replanned
        (:func:`mission.detg_tg.replan`). None for a route that ends at the goal, or in
        the unknown world (its planner extends the route). (Simulated flight 864, a PX4
        plane in a pop-up world: it orbited such a route's end loiter for 850 s, with
        nothing further planned, to the end of the flight; real PX4 did the same, 1 km
        from the goal, in a CI run on a busy machine.)"""
        if self._planner is not None or self.at_goal_route:
            return None
        return self._replan(pos, heading_rad, r, lead_m, reason=RouteReason.EXTEND,
                            to_goal=True)

    def _origin(self, pos: Point, r: int) -> Point:
        """Where to plan from: the vehicle, or, when it has drifted into an obstacle's
        safety margin (it is never inside the real one there), the nearer clear point of
        its projection on the planned leg and the way straight out of the margin
        (:meth:`_outside`), within ``4 r_safe`` of it. (The projection alone was clamped to
        the leg's end for a vehicle whose leg lay far off — a hold, a route's end passed:
        routes were planned from 500-1200 m ahead of the vehicle, past what it had sensed,
        and in a 10 s link cut the stub's plane flew their end loiter into an obstacle
        sensed only later.)"""
        exact = EllipseArray(self._known)
        if not (len(exact) and exact.containing(*pos).any()):
            return pos
        reach_m = 4.0 * self.world.r_safe_m
        clear = [q for q in (self.on_route(pos, r), self._outside(exact, pos))
                 if math.dist(q, pos) <= reach_m and not exact.containing(*q).any()]
        return min(clear, key=lambda q: math.dist(q, pos)) if clear else pos

    def _outside(self, exact: EllipseArray, pos: Point) -> Point:
        """The nearest point outside every inflated obstacle, straight away from the centre
        of the one(s) containing ``pos`` (a vehicle holding or turning in a safety margin:
        the margin is the planner's, the real outline is still ``r_safe`` further in), in
        steps of a tenth of ``r_safe``; ``pos`` itself when none is found within 4 r_safe."""
        step = max(self.world.r_safe_m / 10.0, 1.0)
        inside = np.flatnonzero(exact.containing(*pos))
        if len(inside) == 0:
            return pos
        e = exact[int(inside[0])]
        dx, dy = pos[0] - e.cx_m, pos[1] - e.cy_m
        norm = math.hypot(dx, dy) or 1.0
        ux, uy = dx / norm, dy / norm
        for k in range(1, 41):
            q = (pos[0] + k * step * ux, pos[1] + k * step * uy)
            if not exact.containing(*q).any():
                return q
        return pos

    def _triggers(self) -> tuple[str, ...]:
        return tuple(s.label for s in self.sensed[-3:]) if self.sensed else ()

    def _replan(self, vehicle_pos: Point, heading_rad: float | None, r: int,
                lead_m: float, *, reason: RouteReason = RouteReason.CONFLICT,
                to_goal: bool = False) -> Decision | ReplanFailure:
        """A new route from the vehicle over the rest of the route (``to_goal``: and on
        from its end to the goal)."""
        t0 = time.perf_counter()
        self._planned_with = len(self._known)
        exact = EllipseArray(self._known)
        ahead = [*self.route[r:], self.world.goal_m] if to_goal else self.route[r:]
        pos = self._origin(vehicle_pos, r)
        # What triggered it: the new obstacles that the planned remaining route enters.
        pts = np.array([self.on_route(vehicle_pos, r), *ahead])
        trigger: tuple[str, ...] = ()
        if len(pts) > 1:
            hits = exact.segments_hit_matrix(pts[:-1], pts[1:]).any(axis=0)
            trigger = tuple(self.known_labels[k] for k in np.flatnonzero(hits)
                            if k in self._fresh)
        turn_r = self.vehicle.min_turn_radius_m if self.vehicle.type is VehicleType.FIXED_WING \
            else 0.0
        if self._planner is None:
            rp = replan(pos, ahead, self._known, bounds_m=self.world.bounds_m,
                        heading_rad=heading_rad, turn_radius_m=turn_r, lead_m=lead_m,
                        detour_limit=self.detour_limit, rejoin_choice=self.rejoin_choice)
            if not rp.ok:
                return ReplanFailure(reason=reason, message=rp.message, trigger=trigger)
            route, flags, tnote, _ = self._turns(_pts(rp.route_m),
                                                 [True] * len(rp.route_m), heading_rad)
            ms = (time.perf_counter() - t0) * 1e3
            lead = rp.heading_note.startswith("lead point")
            note = "; ".join(x for x in (rp.heading_note, tnote) if x)
            return Decision(reason=reason, route_m=tuple(route), trigger=trigger, plan_ms=ms,
                            planner=", ".join(rp.planner), note=note, lead=lead,
                            is_pa=tuple(flags))
        # Unknown world: re-anchor Algorithm 2 at the vehicle (or its lead point).
        planner = self._planner
        planner.discard_unflown(sum(self.is_pa[r:]))
        # No further ahead than R - l: the first leg from the lead point must lie in what
        # the sensor has seen from here (a lead of 2 x a latency EMA swollen by one slow
        # upload was 1.6 km at a SITL speed-up of 20, past the 1.5 km sensor range).
        lead_m = min(lead_m, max(0.0, self.sensor_range_m - self.vehicle.leg_limit_m))
        anchor = self._lead(pos, heading_rad, lead_m)
        built = self._reanchored(pos, heading_rad, anchor)
        if anchor is not None and (isinstance(built, str) or built.blocked):
            # From the lead point the next legs turn back with no clear way round (a lead
            # along the course, while the way on lies behind): plan from the vehicle and
            # turn there instead, if that is better.
            if not isinstance(built, str):
                planner.discard_unflown(built.planner_points)
            alt = self._reanchored(pos, heading_rad, None)
            if not isinstance(alt, str) and (isinstance(built, str)
                                             or alt.blocked < built.blocked):
                built, anchor = alt, None
            elif not isinstance(built, str):
                if not isinstance(alt, str):
                    planner.discard_unflown(alt.planner_points)
                built = self._reanchored(pos, heading_rad, anchor)  # as it was
        if isinstance(built, str):
            return ReplanFailure(reason=reason, message=built, trigger=trigger)
        route, flags, cut = self._holdable(built.route, built.flags, vehicle_pos)
        # a turn arc or a lead point can leave a leg onto the planner's legs longer than l
        # (real PX4 SITL: 671 m against l = 500 m); same line, same clearance
        route, flags = _split_long_legs(route, flags, self.vehicle.leg_limit_m)
        note = "; ".join(x for x in (built.note, cut) if x)
        ms = (time.perf_counter() - t0) * 1e3
        return Decision(reason=reason, route_m=tuple(route), trigger=trigger, plan_ms=ms,
                        planner=built.planner, note=note, lead=anchor is not None,
                        is_pa=tuple(flags), sensed_from_m=vehicle_pos)

    def _reanchored(self, pos: Point, heading_rad: float | None, anchor: Point | None
                    ) -> _Legs | str:
        """Algorithm 2's next two legs from ``anchor`` (a lead point) or the vehicle, with
        the vehicle's turn onto them and their sharp turns made flyable, or the planner's
        failure."""
        assert self._planner is not None
        turn_r = self.vehicle.min_turn_radius_m if self.vehicle.type is VehicleType.FIXED_WING \
            else 0.0
        start = anchor if anchor is not None else pos
        step = self._planner.next_waypoints(start, legs=2)
        if not step.ok:
            return step.message
        legs = _pts(step.waypoints_m)
        route = [pos, *([start] if anchor is not None else []), *legs]
        flags = [True] * len(route)
        note = "lead point" if anchor is not None else ""
        blocked = 0
        if heading_rad is not None and turn_r > 0.0 and legs:
            turned, tnote = departure_turn(route[1:] if anchor is not None else route,
                                           heading_rad, self._known, turn_radius_m=turn_r,
                                           bounds_m=self.world.bounds_m)
            tpts = _pts(turned)
            blocked += "not possible" in tnote
            if tnote.startswith("turn arc") and tpts[-len(legs):] == legs:
                head = [pos] if anchor is not None else []
                extra = len(tpts) - len(legs) - 1
                route = [*head, *tpts]
                flags = [True] * len(head) + [True] + [False] * extra + [True] * len(legs)
                note = f"{note}; {tnote}" if note else tnote
        route, flags, tnote, tblocked = self._turns(route, flags, heading_rad)
        note = "; ".join(x for x in (note, tnote) if x)
        return _Legs(route=route, flags=flags, note=note, planner=step.planner,
                     blocked=blocked + tblocked)

    def _plan_past_a_short_route(self) -> None:
        """The unknown-world planner has reached the goal, but the route the vehicle holds
        stops short of it (only its first legs were uploaded, to get through a lossy link):
        its legs past the held route's end were never flown, so they are dropped and it
        plans on from there. (Simulated flight 507: the multirotor loitered at the end of
        such a route, 54 m short of the goal, to the end of the flight.)"""
        if self._planner is None or not self._planner.done or self.at_goal_route:
            return
        pa = self._planner.route_m
        end = self.route[-1]
        at = [i for i in range(len(pa)) if math.dist((float(pa[i, 0]), float(pa[i, 1])),
                                                     end) <= 1e-6]
        self._planner.discard_unflown(len(pa) - 1 - at[-1] if at else 1)

    def _extend_from_hold(self, pos: Point, heading_rad: float | None,
                          lead_m: float) -> Decision | ReplanFailure:
        """The next legs for a vehicle at the end of its mission.

        A fixed wing orbits its finish circle, whose whole disc is clear: the next legs go
        on from the orbit's entry point. The vehicle flies on round the orbit until it faces
        the first new waypoint and leaves it there (arc waypoints at the loiter radius, in
        the orbit's direction, checked like every turn) — not back to the entry, which is
        a reversal as often as not; when that way is blocked, the chord to the entry (a
        chord of the clear disc, checked all the same). A multirotor, a vehicle that has
        strayed from its orbit, or a blocked chord: Algorithm 2 re-anchored at the vehicle.
        """
        assert self._planner is not None
        hold = self.hold
        if hold is not None and not (self._known and EllipseArray(self._known).first_hit(
                pos, hold.entry_m) >= 0):
            t0 = time.perf_counter()
            self._planned_with = len(self._known)
            step = self._planner.next_waypoints(hold.entry_m, legs=2)
            if not step.ok:
                return ReplanFailure(reason=RouteReason.EXTEND, message=step.message,
                                     trigger=())
            legs = _pts(step.waypoints_m)
            exit_arc = None if heading_rad is None or not legs else fly_over_arc(
                EllipseArray(self._known), pos, heading_rad, legs[0], hold.radius_m,
                not hold.clockwise, self.world.bounds_m)
            if exit_arc is not None:
                # the entry is the planner's, flown already in effect: the arc replaces it
                route, flags = [pos, *exit_arc, *legs], [True, *([False] * len(exit_arc)),
                                                         *([True] * len(legs))]
                # the arc leaves the orbit up to two radii from the entry the legs were
                # planned from: the leg onto them may exceed l, so it is split (same line)
                route, flags = _split_long_legs(route, flags, self.vehicle.leg_limit_m)
                how = "round the holding orbit"
            else:
                route, flags = [pos, hold.entry_m, *legs], [True] * (2 + len(legs))
                how = "from the holding orbit's entry"
            route, flags, tnote, _ = self._turns(route, flags, heading_rad)
            route, flags, note = self._holdable(route, flags)
            note = "; ".join(x for x in (how, tnote, note) if x)
            ms = (time.perf_counter() - t0) * 1e3
            return Decision(reason=RouteReason.EXTEND, route_m=tuple(route), trigger=(),
                            plan_ms=ms, planner=step.planner, note=note, is_pa=tuple(flags))
        return self._replan(pos, heading_rad, len(self.route), lead_m, reason=RouteReason.EXTEND)

    def _extend(self, pos: Point, heading_rad: float | None, r: int
                ) -> Decision | ReplanFailure:
        assert self._planner is not None
        t0 = time.perf_counter()
        self._planned_with = len(self._known)
        step = self._planner.next_waypoints(self.route[-1], legs=1)
        if not step.ok:
            return ReplanFailure(reason=RouteReason.EXTEND, message=step.message,
                                 trigger=())
        legs = _pts(step.waypoints_m)
        route, flags, tnote, _ = self._turns(
            [pos, *self.route[r:], *legs], [True, *self.is_pa[r:], *([True] * len(legs))],
            heading_rad)
        route, flags, note = self._holdable(route, flags)
        route, flags = _split_long_legs(route, flags, self.vehicle.leg_limit_m)
        note = "; ".join(x for x in (tnote, note) if x)
        ms = (time.perf_counter() - t0) * 1e3
        return Decision(reason=RouteReason.EXTEND, route_m=tuple(route), trigger=(),
                        plan_ms=ms, planner=step.planner, note=note, is_pa=tuple(flags))



def first_not_passed(route: Sequence[Point], position_m: Point, start: int,
                     acceptance_m: float, reach_m: float = math.inf) -> int:
    """The first index ``i >= start`` of ``route`` whose point the vehicle at ``position_m``
    has not reached (within ``acceptance_m``) nor passed (beyond the line through it square
    to the leg ``route[i-1] -> route[i]``, the fixed-wing rule of both autopilots, and
    within ``reach_m`` of it); ``len(route)`` when it passed them all.

    ``reach_m`` keeps a route that loops back (round a holding orbit, a turn flown as an
    arc) from counting items as passed that the vehicle is beyond only in the direction of
    their leg, hundreds of metres to the side.

    >>> first_not_passed([(0.0, 0.0), (10.0, 0.0), (20.0, 0.0)], (12.0, 1.0), 1, 1.0)
    2
    >>> first_not_passed([(0.0, 0.0), (10.0, 0.0), (20.0, 0.0)], (12.0, 9.0), 1, 1.0, 5.0)
    1
    """
    i = start
    while i < len(route):
        a, b = route[i - 1], route[i]
        along = (position_m[0] - b[0]) * (b[0] - a[0]) + (position_m[1] - b[1]) * (b[1] - a[1])
        dist = math.dist(position_m, b)
        if dist > acceptance_m and (along <= 0.0 or dist > reach_m):
            break
        i += 1
    return i


def _disc_exit(a: Point, b: Point, centre_m: Point, radius_m: float) -> float:
    """The fraction ``t`` of the segment ``a -> b`` where it leaves the disc of
    ``radius_m`` round ``centre_m`` (``a`` inside), a micrometre inside.

    >>> round(_disc_exit((0.0, 0.0), (10.0, 0.0), (0.0, 0.0), 4.0), 6)
    0.4
    """
    dx, dy = b[0] - a[0], b[1] - a[1]
    fx, fy = a[0] - centre_m[0], a[1] - centre_m[1]
    qa = dx * dx + dy * dy
    if qa <= 0.0:
        return 0.0
    qb = 2.0 * (fx * dx + fy * dy)
    qc = fx * fx + fy * fy - radius_m * radius_m
    root = (-qb + math.sqrt(max(0.0, qb * qb - 4.0 * qa * qc))) / (2.0 * qa)
    return max(0.0, min(1.0, root - 1e-6 / math.sqrt(qa)))


def _on_segment(p: Point, a: Point, b: Point) -> Point:
    """The point of the segment ``a -> b`` nearest to ``p``."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * dx + dy * dy
    t = 0.0 if den <= 0.0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx
                                                  + (p[1] - a[1]) * dy) / den))
    return (a[0] + t * dx, a[1] + t * dy)


def flown_turn_m(position_m: Point, heading_rad: float, target_m: Point,
                 radius_m: float) -> list[Point]:
    """The turn a fixed wing at ``position_m`` on course ``heading_rad`` flies onto
    ``target_m``: an arc of ``radius_m`` on the side the target lies (the shorter turn the
    autopilot's track controller takes), then straight to it. When the target lies inside
    that turning circle, the whole circle (the vehicle orbits past it before it can face
    it). Starts at ``position_m``, ends at ``target_m``.

    >>> [tuple(round(c, 6) + 0.0 for c in p) for p in flown_turn_m(
    ...     (0.0, 0.0), 0.0, (0.0, 5.0), 1.0)][-2:]
    [(0.968246, 1.25), (0.0, 5.0)]
    """
    left, (cx, cy) = _turn_circle(position_m, heading_rad, target_m, radius_m)
    arc = turn_arc_points(position_m, heading_rad, target_m, radius_m, left)
    if arc is None:
        sgn = 1.0 if left else -1.0
        phi0 = math.atan2(position_m[1] - cy, position_m[0] - cx)
        arc = [(cx + radius_m * math.cos(phi0 + sgn * 2.0 * math.pi * i / 24),
                cy + radius_m * math.sin(phi0 + sgn * 2.0 * math.pi * i / 24))
               for i in range(1, 25)]
    return [(float(position_m[0]), float(position_m[1])), *arc,
            (float(target_m[0]), float(target_m[1]))]


def _turn_circle(position_m: Point, heading_rad: float, target_m: Point,
                 radius_m: float) -> tuple[bool, Point]:
    """The side of the shorter turn onto ``target_m`` (True: left) and the centre of that
    turning circle."""
    hx, hy = math.cos(heading_rad), math.sin(heading_rad)
    left = hx * (target_m[1] - position_m[1]) - hy * (target_m[0] - position_m[0]) >= 0.0
    sgn = 1.0 if left else -1.0
    return left, (position_m[0] - sgn * hy * radius_m, position_m[1] + sgn * hx * radius_m)


def _inside_turn(position_m: Point, heading_rad: float, target_m: Point,
                 radius_m: float) -> bool:
    """Whether ``target_m`` lies inside the turning circle on its side (where
    :func:`flown_turn_m` predicts a whole orbit; :func:`turn_arc_points` gives None)."""
    _left, centre = _turn_circle(position_m, heading_rad, target_m, radius_m)
    return math.dist(centre, target_m) <= radius_m * (1.0 + 1e-9)


#: step of :func:`line_join_m` (metres flown)
_JOIN_STEP_M = 10.0
#: :func:`line_join_m` is on the line within this cross-track error and course error
_JOINED_M, _JOINED_RAD = 1.0, math.radians(2.0)


def line_join_m(position_m: Point, heading_rad: float, line_from_m: Point, line_to_m: Point,
                radius_m: float) -> list[Point]:
    """The way a fixed wing at ``position_m`` on course ``heading_rad`` flies onto the line
    ``line_from_m -> line_to_m`` and along it: the track controller (ArduPlane's L1, PX4's
    NPFG) steers for a point a look-ahead (here the turn radius) down the line from the
    vehicle's own projection, a point that moves on with it, turning at most at
    ``radius_m``; once on the line, or a turn radius short of its end, it turns for the end
    itself (:func:`flown_turn_m`). Starts at ``position_m``, ends at ``line_to_m``.
    (Aiming at a fixed point a turn radius down the line instead put that point inside the
    turning circle whenever the course was some 70 degrees off the line, and predicted a
    whole orbit: on real PX4 beside a pop-up, 20 replans in 1.5 s, each route "in
    conflict" as soon as it was held.)

    >>> path = line_join_m((0.0, 0.0), 0.0, (0.0, 0.0), (0.0, 1000.0), 100.0)
    >>> max(x for x, _y in path) < 110.0, path[-1]
    (True, (0.0, 1000.0))
    """
    ax, ay = line_from_m
    length = math.dist(line_from_m, line_to_m)
    end = (float(line_to_m[0]), float(line_to_m[1]))
    if length < 1e-9:
        return [(float(position_m[0]), float(position_m[1])), end]
    ux, uy = (line_to_m[0] - ax) / length, (line_to_m[1] - ay) / length
    bearing = math.atan2(uy, ux)
    x, y, psi = float(position_m[0]), float(position_m[1]), heading_rad
    pts = [(x, y)]
    max_turn = _JOIN_STEP_M / radius_m
    for _ in range(int((length + 4.0 * math.pi * radius_m) / _JOIN_STEP_M) + 1):
        along = (x - ax) * ux + (y - ay) * uy
        cross = (y - ay) * ux - (x - ax) * uy
        if along >= length - radius_m or (abs(cross) <= _JOINED_M and abs(
                wrap_angle_rad(bearing - psi)) <= _JOINED_RAD):
            break
        aim_x, aim_y = ax + (along + radius_m) * ux, ay + (along + radius_m) * uy
        turn = wrap_angle_rad(math.atan2(aim_y - y, aim_x - x) - psi)
        psi += max(-max_turn, min(max_turn, turn))
        x, y = x + _JOIN_STEP_M * math.cos(psi), y + _JOIN_STEP_M * math.sin(psi)
        pts.append((x, y))
    # on the line, or within a turn radius of its end: on for the end itself (a whole
    # orbit when it lies inside the turning circle: a leg of one to two turn radii)
    pts.extend(flown_turn_m((x, y), psi, end, radius_m)[1:])
    return pts


def conflict_distance_m(path_m: Sequence[Point], obstacles: Sequence[Ellipse] | EllipseArray
                        ) -> tuple[float, int]:
    """Distance along ``path_m`` to where it first enters one of ``obstacles``, and that
    obstacle's index; ``(inf, -1)`` when it enters none. An obstacle containing the path's
    first point is not counted (the vehicle is in a margin; it is leaving it).

    >>> from mission.geometry import Ellipse
    >>> conflict_distance_m([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)],
    ...                     [Ellipse(10.0, 6.0, 1.0, 1.0)])
    (15.0, 0)
    """
    arr = obstacles if isinstance(obstacles, EllipseArray) else EllipseArray(obstacles)
    if len(path_m) < 2 or len(arr) == 0:
        return math.inf, -1
    pts = np.asarray(path_m, dtype=float).reshape(-1, 2)
    skip = arr.containing(*pts[0])
    t_in, hit = arr.segments_params(pts[:-1], pts[1:])
    hit &= ~skip
    rows = np.flatnonzero(hit.any(axis=1))
    if len(rows) == 0:
        return math.inf, -1
    i = int(rows[0])
    key = np.where(hit[i], np.maximum(t_in[i], 0.0), np.inf)
    k = int(np.argmin(key))
    seg = np.hypot(*(pts[1:] - pts[:-1]).T)
    return float(seg[:i].sum() + key[k] * seg[i]), k


def hold_radius_m(vehicle: VehicleProfile) -> float:
    """How far from a loiter point the vehicle may stray while it settles into the loiter:
    a fixed wing passing the point must turn round onto its orbit (observed on the SITL
    stub: up to ~1.8 turn radii), so 2 turn radii plus the acceptance radius; a multirotor
    twice its acceptance radius."""
    if vehicle.type is VehicleType.FIXED_WING and vehicle.min_turn_radius_m > 0.0:
        return 2.0 * vehicle.min_turn_radius_m + vehicle.acceptance_radius_m
    return 2.0 * vehicle.acceptance_radius_m
