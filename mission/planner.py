"""The planning entry point: SETG-TG with a complete fallback, or the optimal planner."""

from __future__ import annotations

from collections.abc import Sequence

from mission import optimal, setg_tg, shortening
from mission.geometry import Ellipse, Point
from mission.result import PlannerKind, PlanResult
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
) -> PlanResult:
    """Plan a verified collision-free polyline from ``start_m`` to ``goal_m``.

    ``obstacles`` are the *inflated* ellipses (eq. 1) the route must stay outside of (eq. 2);
    waypoints stay inside ``bounds_m`` when given. SETG-TG (Algorithm 1) runs first; if it
    cycles, hits its iteration cap or dead-ends, the complete planner finds the route and
    the result's ``planner`` says so. ``shorten`` runs the shortening pass on the route.
    ``arc_leg_m`` is the shortest leg wanted between the optimal planner's arc waypoints
    (:class:`mission.optimal.ArcSpacing`; 0 keeps its fine default step).
    """
    if planner is PlannerKind.OPTIMAL:
        return optimal.plan(start_m, goal_m, obstacles, bounds_m=bounds_m, arc_leg_m=arc_leg_m)
    result = setg_tg.plan(start_m, goal_m, obstacles, bounds_m=bounds_m)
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
