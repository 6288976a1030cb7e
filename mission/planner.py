"""The planning entry point: SETG-TG with a complete fallback, or the optimal planner."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from mission import optimal, setg_tg, shortening
from mission.geometry import Ellipse, EllipseArray, Point
from mission.result import PlannerKind, PlanResult
from mission.short_legs import lengthen_short_legs
from mission.world import World

__all__ = ["plan_route", "plan_world"]


def plan_route(
    start_m: Point,
    goal_m: Point,
    obstacles: Sequence[Ellipse],
    *,
    bounds_m: tuple[float, float, float, float] | None = None,
    planner: PlannerKind = PlannerKind.SETG_TG,
    shorten: bool = False,
    arc_leg_m: float = 0.0,
    search: bool = True,
) -> PlanResult:
    """Plan a verified collision-free polyline from ``start_m`` to ``goal_m``.

    ``obstacles`` are the *inflated* ellipses (eq. 1) the route must stay outside of (eq. 2);
    waypoints stay inside ``bounds_m`` when given. SETG-TG (Algorithm 1) runs first; if it
    cycles, hits its iteration cap or dead-ends, the complete planner finds the route and
    the result's ``planner`` says so. ``shorten`` runs the shortening pass on the route.
    ``arc_leg_m`` is the shortest leg the vehicle flies (the autopilot skips a waypoint
    nearer than its acceptance radius): the optimal planner's arcs are stepped no finer
    (:class:`mission.optimal.ArcSpacing`), and any route's shorter legs are removed where
    the geometry allows (:func:`mission.short_legs.lengthen_short_legs`; the rest are in
    ``short_legs``). 0 keeps the planners' own waypoints. ``search`` is SETG-TG's decision
    search (:func:`mission.setg_tg.plan`).
    """
    result = _plan(start_m, goal_m, obstacles, bounds_m=bounds_m, planner=planner,
                   shorten=shorten, arc_leg_m=arc_leg_m, search=search)
    if arc_leg_m <= 0.0 or not result.ok:
        return result
    route, short = lengthen_short_legs(result.waypoints_m, EllipseArray(obstacles), arc_leg_m,
                                       bounds_m=bounds_m)
    return replace(result, waypoints_m=route, short_legs=short)


def _plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *,
          bounds_m: tuple[float, float, float, float] | None, planner: PlannerKind,
          shorten: bool, arc_leg_m: float, search: bool) -> PlanResult:
    if planner is PlannerKind.OPTIMAL:
        return optimal.plan(start_m, goal_m, obstacles, bounds_m=bounds_m, arc_leg_m=arc_leg_m)
    result = setg_tg.plan(start_m, goal_m, obstacles, bounds_m=bounds_m, search=search)
    if not result.ok:
        fallback = optimal.plan(start_m, goal_m, obstacles, bounds_m=bounds_m,
                                arc_leg_m=arc_leg_m)
        result = optimal.as_fallback(fallback, reason=result.message, iterations=result.iterations)
    if shorten and result.ok:
        result = shortening.shorten(result, obstacles, bounds_m=bounds_m)
    return result


def plan_world(
    world: World, *, planner: PlannerKind = PlannerKind.SETG_TG, shorten: bool = False,
    arc_leg_m: float = 0.0,
) -> PlanResult:
    """Plan from the world's start to its goal around its known, inflated obstacles."""
    return plan_route(world.start_m, world.goal_m, world.inflated(), bounds_m=world.bounds_m,
                      planner=planner, shorten=shorten, arc_leg_m=arc_leg_m)
