"""Offline DETG-TG simulation (no MAVLink): fly a world, sense, replan, check the ground truth.

Two runs, the two conditions of the paper's section V.C:

* :func:`simulate_popup` (C27-C29): the vehicle follows the SETG-TG route over the world's
  known obstacles. Every ``sense_step_m`` along the way it senses the world's
  ``unknown_obstacles`` (:func:`mission.sensing.sensed_mask`, range ``R``); when a newly
  sensed obstacle conflicts with the rest of the route, :func:`mission.detg_tg.replan`
  replaces the conflicting sub-path from the vehicle's position and course.
* :func:`simulate_unknown` (C30-C32): nothing but start and goal is known. At each waypoint
  ``O`` the vehicle senses every obstacle of the world (known and unknown alike) within
  ``R`` and :class:`mission.detg_tg.UnknownWorldPlanner` gives the next leg (at most ``l``).

Both check the flown polyline against the ground truth — every obstacle of the world,
inflated by ``r_safe`` (eq. 2) and real — and compare its length with the ground-truth
optimum (:mod:`mission.optimal` over all obstacles) and with SETG-TG given the whole world.
The vehicle follows the polyline exactly (the turn radius enters only through the
departure turns of :func:`mission.detg_tg.replan`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission import optimal, setg_tg
from mission.detg_tg import DEFAULT_DETOUR_LIMIT, UnknownWorldPlanner, first_conflict, replan
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point, path_length_m
from mission.planner import plan_route
from mission.sensing import polyline_distance_m, sensed_mask
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = ["ReplanEvent", "SimResult", "format_table", "simulate", "simulate_popup",
           "simulate_unknown", "track_clearance_m"]

@dataclass(frozen=True, slots=True)
class ReplanEvent:
    """One replan: where, why (labels of the obstacles that triggered it), how long."""

    distance_m: float
    position_m: Point
    trigger: tuple[str, ...]
    plan_ms: float
    planner: str
    note: str = ""


@dataclass(frozen=True, eq=False)
class SimResult:
    """What a simulated flight did and how it compares with the ground truth."""

    world: str
    mode: str
    reached_goal: bool
    message: str
    track_m: FloatArray
    length_m: float
    optimum_m: float
    setg_truth_m: float
    collision_free: bool
    min_clearance_inflated_m: float
    min_clearance_real_m: float
    replans: tuple[ReplanEvent, ...]
    sensed: tuple[str, ...]
    never_sensed: tuple[str, ...]
    initial_route_m: FloatArray
    steps: int = 0
    plan_ms_total: float = 0.0

    @property
    def ok(self) -> bool:
        """Goal reached and the track never entered an inflated obstacle of the ground truth."""
        return self.reached_goal and self.collision_free

    @property
    def ratio(self) -> float:
        """Flown length over the ground-truth optimum."""
        return self.length_m / self.optimum_m if self.optimum_m > 0 else math.nan

    @property
    def max_plan_ms(self) -> float:
        """The slowest replan (ms), 0 without replans."""
        return max((e.plan_ms for e in self.replans), default=0.0)


def track_clearance_m(track_m: FloatArray, obstacles: Sequence[Ellipse]) -> float:
    """Smallest distance from the track to the obstacles (0 when the track enters one,
    ``inf`` without obstacles); see :func:`mission.sensing.polyline_distance_m`."""
    return polyline_distance_m(obstacles, track_m)


def _truth(world: World) -> tuple[float, float]:
    every = world.inflated(include_unknown=True)
    opt = optimal.plan(world.start_m, world.goal_m, every, bounds_m=world.bounds_m)
    stg = setg_tg.plan(world.start_m, world.goal_m, every, bounds_m=world.bounds_m)
    return (opt.length_m if opt.ok else math.nan, stg.length_m if stg.ok else math.nan)


def _finish(world: World, mode: str, reached: bool, message: str, track: list[Point],
            replans: list[ReplanEvent], sensed: list[str], initial: FloatArray, steps: int,
            plan_ms_total: float) -> SimResult:
    arr = np.array(track, dtype=float).reshape(-1, 2)
    arr.setflags(write=False)
    every = world.inflated(include_unknown=True)
    real = tuple(o.ellipse for o in world.obstacles + world.unknown_obstacles)
    free = EllipseArray(every).polyline_min_value(arr) >= 1.0 if every else True
    opt_m, stg_m = _truth(world)
    labels = [o.label for o in world.unknown_obstacles]
    return SimResult(
        world=world.name, mode=mode, reached_goal=reached, message=message, track_m=arr,
        length_m=path_length_m(arr), optimum_m=opt_m, setg_truth_m=stg_m, collision_free=free,
        min_clearance_inflated_m=track_clearance_m(arr, every),
        min_clearance_real_m=track_clearance_m(arr, real),
        replans=tuple(replans), sensed=tuple(sensed),
        never_sensed=tuple(lb for lb in labels if lb not in sensed),
        initial_route_m=initial, steps=steps, plan_ms_total=plan_ms_total,
    )


def simulate_popup(world: World, vehicle: VehicleProfile, *, sense_step_m: float = 100.0,
                   rejoin_choice: bool = True,
                   detour_limit: float | None = DEFAULT_DETOUR_LIMIT) -> SimResult:
    """Fly the SETG-TG route over the known obstacles, replanning around sensed pop-ups.

    ``rejoin_choice`` and ``detour_limit`` go to :func:`mission.detg_tg.replan`; the defaults
    are its own (``companion fly`` uses :data:`mission.detg_tg.FLIGHT_REJOIN_CHOICE` and
    :data:`mission.detg_tg.FLIGHT_DETOUR_LIMIT`). ``rejoin_choice=False, detour_limit=None``
    is the paper's DETG-TG."""
    known = list(world.inflated())
    unknown_real = [o.ellipse for o in world.unknown_obstacles]
    unknown_infl = [o.ellipse.inflated(world.r_safe_m) for o in world.unknown_obstacles]
    labels = [o.label for o in world.unknown_obstacles]
    sensed: list[str] = []
    t0 = time.perf_counter()
    first = plan_route(world.start_m, world.goal_m, known, bounds_m=world.bounds_m)
    plan_ms_total = (time.perf_counter() - t0) * 1e3
    if not first.ok:
        return _finish(world, "popup", False, f"initial plan: {first.message}",
                       [world.start_m], [], sensed, np.zeros((0, 2)), 0, plan_ms_total)
    initial = first.waypoints_m
    remaining = [(float(x), float(y)) for x, y in initial[1:]]
    pos = world.start_m
    track: list[Point] = [pos]
    replans: list[ReplanEvent] = []
    flown = 0.0
    heading = math.atan2(remaining[0][1] - pos[1], remaining[0][0] - pos[0])
    steps = 0
    while True:
        steps += 1
        mask: list[bool] = (sensed_mask(unknown_real, pos, vehicle.sensor_range_m).tolist()
                            if unknown_real else [])
        new = [k for k, hit in enumerate(mask) if hit and labels[k] not in sensed]
        if new:
            sensed.extend(labels[k] for k in new)
            known.extend(unknown_infl[k] for k in new)
            if first_conflict(EllipseArray(known), [pos, *remaining]) >= 0:
                t0 = time.perf_counter()
                rp = replan(pos, remaining, known, bounds_m=world.bounds_m, heading_rad=heading,
                            turn_radius_m=vehicle.min_turn_radius_m,
                            rejoin_choice=rejoin_choice, detour_limit=detour_limit)
                ms = (time.perf_counter() - t0) * 1e3
                plan_ms_total += ms
                replans.append(ReplanEvent(flown, pos, tuple(labels[k] for k in new), ms,
                                           ", ".join(rp.planner), rp.heading_note))
                if not rp.ok:
                    return _finish(world, "popup", False, f"replan: {rp.message}", track,
                                   replans, sensed, initial, steps, plan_ms_total)
                remaining = [(float(x), float(y)) for x, y in rp.route_m[1:]]
        if not remaining:
            break
        if flown > vehicle.max_range_m:
            return _finish(world, "popup", False, "maximum range exceeded", track, replans,
                           sensed, initial, steps, plan_ms_total)
        # Advance sense_step_m along the remaining route.
        budget = sense_step_m
        while remaining and budget > 0.0:
            nxt = remaining[0]
            d = math.dist(pos, nxt)
            if d > 1e-9:
                heading = math.atan2(nxt[1] - pos[1], nxt[0] - pos[0])
            if d <= budget:
                pos = nxt
                remaining.pop(0)
                track.append(pos)
                budget -= d
                flown += d
            else:
                f = budget / d
                pos = (pos[0] + f * (nxt[0] - pos[0]), pos[1] + f * (nxt[1] - pos[1]))
                flown += budget
                budget = 0.0
        if track[-1] != pos:
            track.append(pos)
    return _finish(world, "popup", True, "goal reached", _dedupe(track), replans, sensed,
                   initial, steps, plan_ms_total)


def _dedupe(track: list[Point]) -> list[Point]:
    out = [track[0]]
    for p in track[1:]:
        if math.dist(p, out[-1]) > 1e-9:
            out.append(p)
    # Points strictly inside a straight run add nothing; drop them.
    keep = [out[0]]
    for i in range(1, len(out) - 1):
        a, b, c = keep[-1], out[i], out[i + 1]
        cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])
        if abs(cross) > 1e-6 * math.dist(a, c) or dot < 0:
            keep.append(b)
    if len(out) > 1:
        keep.append(out[-1])
    return keep


def simulate_unknown(world: World, vehicle: VehicleProfile) -> SimResult:
    """Algorithm 2 in a world whose every obstacle is unknown until sensed at a waypoint."""
    every_real = [o.ellipse for o in world.obstacles + world.unknown_obstacles]
    every_infl = list(world.inflated(include_unknown=True))
    labels = [o.label for o in world.obstacles + world.unknown_obstacles]
    planner = UnknownWorldPlanner(world.start_m, world.goal_m,
                                  leg_limit_m=vehicle.leg_limit_m, bounds_m=world.bounds_m)
    sensed: list[str] = []
    pos = world.start_m
    replans: list[ReplanEvent] = []
    plan_ms_total = 0.0
    steps = 0
    flown = 0.0
    while not planner.done:
        steps += 1
        mask: list[bool] = (sensed_mask(every_real, pos, vehicle.sensor_range_m).tolist()
                            if every_real else [])
        idx = [k for k, hit in enumerate(mask) if hit]
        new = [labels[k] for k in idx if labels[k] not in sensed]
        sensed.extend(new)
        t0 = time.perf_counter()
        step = planner.next_waypoints(pos, [every_infl[k] for k in idx])
        ms = (time.perf_counter() - t0) * 1e3
        plan_ms_total += ms
        if new or step.planner != "detg-tg":
            replans.append(ReplanEvent(flown, pos, tuple(new), ms, step.planner))
        if not step.ok:
            return _finish(world, "unknown", False, f"step {steps}: {step.message}",
                           [tuple(p) for p in planner.route_m], replans, sensed,
                           np.zeros((0, 2)), steps, plan_ms_total)
        for p in step.waypoints_m:
            q = (float(p[0]), float(p[1]))
            flown += math.dist(pos, q)
            pos = q
        if flown > vehicle.max_range_m:
            return _finish(world, "unknown", False, "maximum range exceeded",
                           [tuple(p) for p in planner.route_m], replans, sensed,
                           np.zeros((0, 2)), steps, plan_ms_total)
    route = [(float(x), float(y)) for x, y in planner.route_m]
    return _finish(world, "unknown", True, "goal reached", route, replans, sensed,
                   np.zeros((0, 2)), steps, plan_ms_total)


def simulate(world: World, vehicle: VehicleProfile) -> SimResult:
    """The pop-up run when the world has known obstacles, else the unknown-world run."""
    if world.obstacles:
        return simulate_popup(world, vehicle)
    return simulate_unknown(world, vehicle)


def format_table(results: Sequence[SimResult], *, unit_m: float = 1000.0) -> str:
    """A plain-text table of results (lengths in ``unit_m``, default km)."""
    head = (f"{'world':<16} {'mode':<8} {'ok':<3} {'flown':>8} {'optimum':>8} {'ratio':>6} "
            f"{'setg*':>8} {'replans':>7} {'max ms':>7} {'tot ms':>7} {'clr infl':>8} "
            f"{'clr real':>8} {'sensed':>6} {'unseen':>6}")
    lines = [head]
    for r in results:
        lines.append(
            f"{r.world:<16} {r.mode:<8} {'yes' if r.ok else 'NO':<3} "
            f"{r.length_m / unit_m:8.2f} {r.optimum_m / unit_m:8.2f} {r.ratio:6.3f} "
            f"{r.setg_truth_m / unit_m:8.2f} {len(r.replans):7d} {r.max_plan_ms:7.1f} "
            f"{r.plan_ms_total:7.1f} {r.min_clearance_inflated_m:8.1f} "
            f"{r.min_clearance_real_m:8.1f} {len(r.sensed):6d} {len(r.never_sensed):6d}")
    return "\n".join(lines)
