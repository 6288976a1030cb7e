"""Plan, smooth, repair and check: the reusable pipeline behind ``companion plan``.

:func:`plan_and_check` plans a world (SETG-TG with its complete fallback, or the optimal
planner), proposes a flyable smoothed curve (:func:`mission.repair.flyable_path`), verifies
it against every inflated obstacle (metric clearance and eq. 2 on the sampled curve) and runs
the section III checks. :func:`check_route` does the same for a route planned elsewhere.

**Never a failure where the complete planner's route passes.** When a SETG-TG route fails
a check (range, turn radius, a smoothing it cannot repair), :func:`check_or_fallback` plans
the world again with the optimal planner and checks that route; if it passes, the report is
the optimal one and its ``planner`` says ``optimal (fallback: SETG-TG route failed ...)``.
Only when the optimal route fails too is the status FAILED; the message then names what the
optimal route fails, and when that is the range it says that the shortest collision-free
route itself (the arc-exact optimum, :attr:`~mission.result.PlanResult.lower_bound_m`) is
over the range: then no route at all can pass.

**A wider route where the shortest has no room to turn.** When the optimal route fails
only the turn radius or a smoothing it cannot repair (its corners hug sharply curved
outlines), the optimal route round the obstacles grown by 0.25, 0.5, 1 and 2 minimum turn
radii more is checked, against the world's own obstacles, in that order; the first that
passes is the report, its ``planner`` saying how much more clearance it took.

A curve whose continuous clearance is >= 0 but one of whose sample chords fails eq. (2)
(a chord spanning a corner that grazes an obstacle cuts it by up to spacing x turn / 4) is
sampled again at half the spacing, at most four times, and verified again.

The smoothed curve is exposed (:attr:`RouteReport.smoothed`) only when it is verified
collision-free; otherwise it is ``None`` and the report says where the proposal failed.
The pipeline is pure and does no timing: callers time it at the edge.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum

from mission.constraints import Check, Clearance, curve_clearance, dense_samples, flight_checks
from mission.geometry import EllipseArray, FloatArray
from mission.optimal import as_fallback
from mission.planner import plan_world
from mission.repair import Flyable, flyable_path
from mission.result import PlannerKind, PlanResult
from mission.smoothing import DEFAULT_SPACING_M, SmoothedPath
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile
from mission.world import World

__all__ = ["COLLISION_CHECKS", "RouteReport", "RouteStatus", "arc_leg_m", "check_or_fallback",
           "check_route", "plan_and_check"]

#: The checks that make a smoothed curve collision-free.
COLLISION_CHECKS = frozenset({"min_clearance_m", "eq2_min_value"})
#: How many times a clear curve whose sample chords are not is sampled at half the spacing.
_FINER_TRIES = 4


class RouteStatus(Enum):
    """Outcome of the pipeline."""

    OK = "ok"
    NO_PATH = "no_path"
    FAILED = "failed"  # a route exists but a check failed


@dataclass(frozen=True, eq=False)
class RouteReport:
    """Everything the pipeline found for one world.

    ``plan`` is the planner's verified route. ``flyable`` is the smoothing proposal (None
    without a route); ``smoothed`` is its curve only when verified collision-free (None
    otherwise). ``checks`` are :func:`mission.constraints.flight_checks` in their fixed
    order; ``message`` explains a NO_PATH or FAILED status.
    """

    status: RouteStatus
    plan: PlanResult
    flyable: Flyable | None
    smoothed: SmoothedPath | None
    clearance: Clearance | None
    checks: tuple[Check, ...]
    message: str = ""

    @property
    def ok(self) -> bool:
        """True when the route and its smoothed curve pass every check."""
        return self.status is RouteStatus.OK

    @property
    def waypoints_m(self) -> FloatArray:
        """The planned route, shape (n, 2), start to goal (empty without a route)."""
        return self.plan.waypoints_m

    @property
    def failed(self) -> tuple[Check, ...]:
        """The checks that failed."""
        return tuple(c for c in self.checks if not c.ok)


def _check_text(c: Check) -> str:
    detail = f": {c.detail}" if c.detail else ""
    return f"{c.name} = {c.value:.6g} (limit {c.limit:g}){detail}"


def check_route(
    world: World,
    vehicle: VehicleProfile,
    plan: PlanResult,
    *,
    spacing_m: float = DEFAULT_SPACING_M,
) -> RouteReport:
    """Smooth, repair and check a planned route of ``world`` (see module docstring).

    Examples
    --------
    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 3000, 2000], "r_safe": 50,
    ...     "start": [200, 1000], "goal": [2800, 1000],
    ...     "obstacles": [{"center": [1500, 1000], "a": 400, "b": 250}]})
    >>> r = check_route(w, DEFAULT_VEHICLE, plan_world(w))
    >>> r.status.value, r.smoothed is not None, r.clearance.clearance_m >= 0.0
    ('ok', True, True)
    """
    if not plan.ok:
        return RouteReport(RouteStatus.NO_PATH, plan, None, None, None, (),
                           plan.message or "no collision-free route exists")
    obstacles = EllipseArray(world.inflated())
    labels = tuple(o.label for o in world.obstacles)
    fly = flyable_path(plan.waypoints_m, obstacles, min_turn_radius_m=vehicle.min_turn_radius_m,
                       spacing_m=spacing_m, bounds_m=world.bounds_m)
    for _ in range(_FINER_TRIES + 1):
        dense = dense_samples(fly.path)
        clearance = curve_clearance(fly.path, obstacles, dense=dense)
        checks = flight_checks(plan.waypoints_m, fly.path, vehicle, obstacles,
                               bounds_m=world.bounds_m, labels=labels, clearance=clearance,
                               dense=dense)
        collision_free = all(c.ok for c in checks if c.name in COLLISION_CHECKS)
        if collision_free or clearance.clearance_m < 0.0:
            break
        # the curve is clear but a chord between its samples is not: one that spans a
        # corner grazing an obstacle cuts it by up to spacing x turn / 4 (a 0.05 degree
        # corner 1 mm off an ellipse, 10 m samples); the same curve, sampled finer
        fly = replace(fly, path=fly.path.resampled(fly.path.spacing_m / 2.0))
    failed = [c for c in checks if not c.ok]
    status = RouteStatus.FAILED if failed else RouteStatus.OK
    message = "; ".join(_check_text(c) for c in failed)
    if not collision_free:
        message = f"the smoothed curve could not be repaired ({message})"
    return RouteReport(status, plan, fly, fly.path if collision_free else None, clearance,
                       checks, message)


def arc_leg_m(vehicle: VehicleProfile) -> float:
    """The shortest leg wanted between arc waypoints: ``max(min_leg_m, 2 x acceptance)``.

    A waypoint closer than the acceptance radius to the previous one is accepted on arrival
    at that one; the autopilot then skips it.

    >>> arc_leg_m(DEFAULT_VEHICLE)
    100.0
    """
    return max(vehicle.min_leg_m, 2.0 * vehicle.acceptance_radius_m)


def _is_optimal(plan: PlanResult) -> bool:
    return plan.planner.startswith("optimal")


def _length_text(length_m: float, world: World) -> str:
    return f"{length_m / world.unit_m:.6g} {world.units}"


def _no_route_message(report: RouteReport, world: World, vehicle: VehicleProfile,
                      setg_failed: str) -> str:
    """The FAILED message when the optimal route fails too."""
    bound = report.plan.lower_bound_m
    names = {c.name for c in report.failed}
    if "route_length_m" in names and bound > vehicle.max_range_m:
        head = (f"no route can pass: the shortest collision-free route is "
                f"{_length_text(bound, world)}, over the {_length_text(vehicle.max_range_m, world)}"
                f" range")
    else:
        head = "the shortest route fails too"
    if setg_failed:
        head = f"SETG-TG's route failed ({setg_failed}); {head}"
    return f"{head}: {report.message}"


def check_or_fallback(
    world: World,
    vehicle: VehicleProfile,
    plan: PlanResult,
    *,
    spacing_m: float = DEFAULT_SPACING_M,
) -> RouteReport:
    """:func:`check_route`, then the optimal planner's route where a SETG-TG route fails.

    A route that already comes from the optimal planner (``--planner optimal`` or the
    planner's own fallback) is not planned again. See the module docstring.

    Examples
    --------
    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 3000, 2000], "r_safe": 50,
    ...     "start": [200, 1000], "goal": [2800, 1000],
    ...     "obstacles": [{"center": [1500, 1000], "a": 400, "b": 250}]})
    >>> short = VehicleProfile(max_range_m=2000.0)
    >>> r = check_or_fallback(w, short, plan_world(w))
    >>> r.status.value, r.plan.planner
    ('failed', 'optimal (fallback: SETG-TG route failed route_length_m, smoothed_length_m)')
    >>> r.message.split(":")[0]
    "SETG-TG's route failed (route_length_m, smoothed_length_m); no route can pass"
    """
    report = check_route(world, vehicle, plan, spacing_m=spacing_m)
    if report.status is not RouteStatus.FAILED:
        return report
    if _is_optimal(plan):
        wider = _wider_route(world, vehicle, report, spacing_m=spacing_m)
        return wider or replace(report, message=_no_route_message(report, world, vehicle, "")
                                + _no_wider_note(report, vehicle))
    failed = ", ".join(c.name for c in report.failed)
    optimum = plan_world(world, planner=PlannerKind.OPTIMAL, arc_leg_m=arc_leg_m(vehicle))
    fallback = as_fallback(optimum, reason=f"SETG-TG route failed {failed}",
                           iterations=plan.iterations)
    alternative = check_route(world, vehicle, fallback, spacing_m=spacing_m)
    if alternative.status is RouteStatus.OK:
        return alternative
    if alternative.status is RouteStatus.NO_PATH:  # cannot happen when SETG-TG found one
        return report
    wider = _wider_route(world, vehicle, alternative, spacing_m=spacing_m)
    return wider or replace(alternative,
                            message=_no_route_message(alternative, world, vehicle, failed)
                            + _no_wider_note(alternative, vehicle))


#: Extra clearance (multiples of the minimum turn radius) tried, in order, when the
#: shortest route's corners leave no room for the vehicle's turns.
WIDER_MARGINS = (0.25, 0.5, 1.0, 2.0)
#: The failed checks a wider route can cure (not the range: a wider route is longer).
_CURABLE = frozenset({"min_turn_radius_m"}) | COLLISION_CHECKS


def _curable(report: RouteReport, vehicle: VehicleProfile) -> frozenset[str]:
    """The failed checks when a wider route may cure them all, else none."""
    names = frozenset(c.name for c in report.failed)
    if names <= _CURABLE and vehicle.min_turn_radius_m > 0.0:
        return names
    return frozenset()


def _no_wider_note(report: RouteReport, vehicle: VehicleProfile) -> str:
    if not _curable(report, vehicle):
        return ""
    return (f"; nor does a route with {WIDER_MARGINS[0]:g}-{WIDER_MARGINS[-1]:g} turn radii "
            f"more clearance (or that margin closes the way)")


def _wider_route(world: World, vehicle: VehicleProfile, failing: RouteReport, *,
                 spacing_m: float) -> RouteReport | None:
    """A route with room for the vehicle's turns, where the shortest one has none: the
    optimal route round the obstacles grown by an extra margin (:data:`WIDER_MARGINS`),
    checked against the world's own (every check, as any route), the first that passes;
    None when the failure is one a wider route cannot cure or none passes.

    The tangent routes hug the inflated outlines, so a corner next to a sharply curved
    outline (a thin ellipse's end, a building's corner) has no room for a fillet at the
    turn radius; round the grown outlines every corner has the margin's room."""
    names = _curable(failing, vehicle)
    if not names:
        return None
    for factor in WIDER_MARGINS:
        extra_m = factor * vehicle.min_turn_radius_m
        grown = replace(world, r_safe_m=world.r_safe_m + extra_m)
        plan = plan_world(grown, planner=PlannerKind.OPTIMAL, arc_leg_m=arc_leg_m(vehicle))
        if not plan.ok:
            return None  # the margin closes the way; a larger one cannot open it
        reason = (f"{failing.plan.planner}'s route failed {', '.join(sorted(names))}; "
                  f"{_length_text(extra_m, world)} more clearance")
        report = check_route(world, vehicle, replace(plan, planner=f"optimal ({reason})",
                                                     lower_bound_m=failing.plan.lower_bound_m),
                             spacing_m=spacing_m)
        if report.ok:
            return report
    return None


def plan_and_check(
    world: World,
    vehicle: VehicleProfile = DEFAULT_VEHICLE,
    *,
    planner: PlannerKind = PlannerKind.SETG_TG,
    shorten: bool = False,
    spacing_m: float = DEFAULT_SPACING_M,
) -> RouteReport:
    """Plan ``world`` and run :func:`check_or_fallback` on the result.

    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 10, 10], "units": "km", "r_safe": 0.1,
    ...     "start": [1, 5], "goal": [9, 5],
    ...     "obstacles": [{"center": [5, 5], "a": 2, "b": 1, "theta_deg": 30}]})
    >>> report = plan_and_check(w, planner=PlannerKind.OPTIMAL)
    >>> report.ok, [c.name for c in report.checks][:3]
    (True, ['route_length_m', 'smoothed_length_m', 'min_leg_m'])
    """
    plan = plan_world(world, planner=planner, shorten=shorten, arc_leg_m=arc_leg_m(vehicle))
    return check_or_fallback(world, vehicle, plan, spacing_m=spacing_m)
