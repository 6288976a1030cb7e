"""Dynamic-suite planners for the benchmark (pop-up and unknown worlds, C27-C32).

Each one flies a :class:`~mission.world.World` whose ``unknown_obstacles`` are revealed only
when sensed (range R, the rule of :mod:`mission.sensing`: the real outline within R; VFH
instead casts rays of length R against the inflated ellipses) and returns a
:class:`~mission.result.PlanResult` holding the flown polyline, verified against every
obstacle (known and unknown) like every benchmark route.

* :func:`run_detg_tg`: ours, :func:`bench.detg_sim.simulate` (DETG-TG: pop-up sub-path
  replanning, Algorithm 2 in unknown worlds) with the default vehicle (R = 10 km,
  l = 3 km). Its ``iterations`` is the number of replans; the planning CPU time the
  simulation reports (``plan_ms_total``) is in the message, because the simulation also
  computes ground-truth references that are not part of planning.
* :func:`run_setg_replan`: a simple sense-plan-fly loop for comparison: plan with SETG-TG
  (and its fallback) over what is known, fly at most ``l`` along the route, sense, and
  replan from the current position only when a newly sensed obstacle conflicts with the
  rest of the route.
* :func:`run_vfh` and :func:`run_rrtrw`: the baselines of Table IV (VFH also for C27-C29).

Planning time: DETG-TG, the SETG-TG loop and RRTRW report the time spent planning (message
``plan_ms_total=...``; sensing and flying excluded), which the benchmark uses; VFH's
histogram over the ray casts *is* its planning, so its whole loop is timed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bench.baselines import rrtrw, vfh
from bench.baselines._common import drop_collinear, finish, no_path
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point, path_length_m
from mission.result import PlanResult
from mission.world import World

__all__ = ["DynamicParams", "run_detg_tg", "run_rrtrw", "run_setg_replan", "run_vfh",
           "split_at"]


@dataclass(frozen=True, slots=True)
class DynamicParams:
    """Sensing range R and leg limit l (m), section V.C: 10 km and 3 km."""

    sensor_range_m: float = 10_000.0
    leg_m: float = 3000.0
    max_legs: int = 2000


def split_at(route: FloatArray, length_m: float) -> tuple[FloatArray, FloatArray]:
    """Split a polyline at arc length ``length_m``: (flown part, rest), sharing the cut."""
    pts = np.asarray(route, dtype=float)
    left = length_m
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        seg = float(np.hypot(*(b - a)))
        if seg >= left:
            cut = a + (b - a) * (left / seg) if seg > 0 else b
            return np.vstack([pts[: i + 1], cut]), np.vstack([cut, pts[i + 1:]])
        left -= seg
    return pts.copy(), pts[-1:].copy()


def _split_world(world: World) -> tuple[list[Ellipse], list[Ellipse]]:
    known = list(world.inflated())
    unknown = [o.ellipse.inflated(world.r_safe_m) for o in world.unknown_obstacles]
    return known, unknown


def run_vfh(world: World, params: DynamicParams | None = None, *,
            vfh_params: vfh.VFHParams | None = None) -> PlanResult:
    """VFH over every obstacle: being local (range R) it only ever uses what it senses."""
    prm = params or DynamicParams()
    vp = vfh_params or vfh.VFHParams(sensor_range_m=prm.sensor_range_m)
    return vfh.plan(world.start_m, world.goal_m, world.inflated(include_unknown=True),
                    bounds_m=world.bounds_m, params=vp)


def run_rrtrw(world: World, params: DynamicParams | None = None, *,
              seed: int = 0) -> PlanResult:
    """RRT in rolling windows of radius R, legs of at most l."""
    prm = params or DynamicParams()
    known, unknown = _split_world(world)
    rp = rrtrw.RRTRWParams(sensor_range_m=prm.sensor_range_m, r_safe_m=world.r_safe_m,
                           leg_m=prm.leg_m, seed=seed)
    return rrtrw.plan(world.start_m, world.goal_m, known, unknown, bounds_m=world.bounds_m,
                      params=rp)


def run_setg_replan(world: World, params: DynamicParams | None = None) -> PlanResult:
    """Sense, plan with SETG-TG over the known obstacles, fly up to l, replan on conflict."""
    from mission.planner import plan_route

    prm = params or DynamicParams()
    known, unknown = _split_world(world)
    every = known + unknown
    exact = EllipseArray(every)
    real = rrtrw.sensing_array(every, world.r_safe_m)
    mem = np.zeros(len(every), dtype=bool)
    mem[: len(known)] = True
    p: Point = (float(world.start_m[0]), float(world.start_m[1]))
    goal: Point = (float(world.goal_m[0]), float(world.goal_m[1]))
    rest: FloatArray | None = None
    track: list[FloatArray] = [np.array([p])]
    replans = 0
    plan_s = 0.0
    for _ in range(prm.max_legs):
        new = rrtrw.sensed(real, p, prm.sensor_range_m) & ~mem
        mem |= new
        conflict = rest is not None and bool(new.any()) and \
            exact.subset(np.flatnonzero(new)).polyline_min_value(rest) < 1.0
        if rest is None or conflict:
            seen = [every[int(i)] for i in np.flatnonzero(mem)]
            t0 = time.perf_counter()
            res = plan_route(p, goal, seen, bounds_m=world.bounds_m)
            plan_s += time.perf_counter() - t0
            replans += 1
            if not res.ok:
                return no_path("setg-tg replan", f"replan {replans} failed: {res.message}",
                               replans)
            rest = np.asarray(res.waypoints_m, dtype=float)
        flown, rest = split_at(rest, prm.leg_m)
        track.append(flown[1:])
        p = (float(flown[-1][0]), float(flown[-1][1]))
        if math.dist(p, goal) <= 1e-6:
            route = drop_collinear(np.vstack(track))
            return finish("setg-tg replan", route, exact, world.bounds_m, iterations=replans,
                          message=f"plan_ms_total={plan_s * 1000.0:.3f}; {replans} plans")
    return no_path("setg-tg replan", f"goal not reached in {prm.max_legs} legs", replans)


def run_detg_tg(world: World) -> PlanResult:
    """DETG-TG (:mod:`mission.detg_tg` through :func:`bench.detg_sim.simulate`).

    NO_PATH with a message saying so when the module is unavailable.
    """
    try:
        from bench.detg_sim import simulate
        from mission.vehicle import DEFAULT_VEHICLE
    except ImportError as exc:  # the DETG-TG column is then reported as unavailable
        return no_path("detg-tg", f"bench.detg_sim unavailable: {exc}")
    sim = simulate(world, DEFAULT_VEHICLE)
    every: Sequence[Ellipse] = world.inflated(include_unknown=True)
    if not sim.reached_goal:
        return no_path("detg-tg", sim.message, len(sim.replans))
    route = np.asarray(sim.track_m, dtype=float)
    res = finish("detg-tg", route, EllipseArray(every), world.bounds_m,
                 iterations=len(sim.replans),
                 message=f"plan_ms_total={sim.plan_ms_total:.3f}; {len(sim.replans)} replans")
    if res.ok and not math.isclose(res.length_m, path_length_m(route)):
        raise AssertionError("track length changed in verification")
    return res
