"""Seeded worlds for simulated-time flights: pop-up, unknown, and enclosed goals.

Scaled to the vehicle: a fixed wing (the short-sensor profile: 20 m/s, 200 m turns,
R = 1.5 km, l = 500 m) flies 8 km maps of 150-550 m obstacles with r_safe 50 m; a multirotor
(10 m/s, R = 300 m, l = 200 m) flies 2 km maps of 30-110 m obstacles with r_safe 10 m.

* **pop-up**: 2-6 known obstacles; 1-3 unknown ones placed across the optimal route over
  the known ones (between 30 % and 80 % of its length), none within ``R`` + its size of
  the start.
* **unknown**: 4-12 obstacles, all unknown.
* **enclosed**: an unknown world whose goal is ringed by overlapping unknown obstacles
  (no path exists; the vehicle must hold clear).

Every obstacle keeps ``gap_m`` between its inflated outline and every other one, the start,
the goal and the map's edge (the turn room: two loiter radii for a fixed wing), so free
space is connected by construction in pop-up and unknown worlds; the full-knowledge
optimum (:mod:`mission.optimal` over all obstacles) is computed as well and is the
denominator of the detour ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from mission.geometry import Ellipse, Point, path_length_m
from mission.planner import plan_route
from mission.result import PlannerKind
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World, world_from_mapping

__all__ = ["FIXED_WING", "MULTIROTOR", "Scale", "WorldKind", "draw_world", "optimum_m",
           "scale_for"]

ORIGIN = {"lat_deg": 47.3977, "lon_deg": 8.5456, "alt_m": 488.0}

#: configs/vehicles/fixed_wing_short_sensor.yaml
FIXED_WING = VehicleProfile(sensor_range_m=1500.0, leg_limit_m=500.0)
#: configs/vehicles/multirotor.yaml
MULTIROTOR = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10.0,
                            min_turn_radius_m=0.0, max_range_m=20_000.0, altitude_m=40.0,
                            acceptance_radius_m=5.0, sensor_range_m=300.0, leg_limit_m=200.0)


class WorldKind(Enum):
    """Which DETG-TG condition a world tests."""

    POPUP = "popup"
    UNKNOWN = "unknown"
    ENCLOSED = "enclosed"


@dataclass(frozen=True, slots=True)
class Scale:
    """Sizes of a world for one airframe (metres)."""

    side_m: float
    r_safe_m: float
    min_axis_m: float
    max_axis_m: float
    gap_m: float


def scale_for(vehicle: VehicleProfile) -> Scale:
    """World sizes that fit the vehicle's sensor range and turns."""
    if vehicle.type is VehicleType.FIXED_WING:
        return Scale(8000.0, 50.0, 150.0, 550.0, 2.0 * vehicle.loiter_radius_m)
    return Scale(2000.0, 10.0, 30.0, 110.0, 40.0)


def _inflated(c: tuple[float, float, float, float, float], r_safe: float) -> Ellipse:
    x, y, a, b, th = c
    return Ellipse(x, y, a + r_safe, b + r_safe, math.radians(th))


def _clear(c: tuple[float, float, float, float, float], placed: list[Any], pts: list[Point],
           s: Scale) -> bool:
    """Conservative: bounding circles (radius a + r_safe) kept ``gap`` apart."""
    x, y, a, _b, _th = c
    r = a + s.r_safe_m
    if min(x - r, y - r, s.side_m - x - r, s.side_m - y - r) < s.gap_m:
        return False
    for px, py in pts:
        if math.hypot(x - px, y - py) < r + s.gap_m:
            return False
    return all(math.hypot(x - q[0], y - q[1]) >= r + q[2] + s.r_safe_m + s.gap_m
               for q in placed)


def _draw(rng: np.random.Generator, s: Scale) -> tuple[float, float, float, float, float]:
    a = float(rng.uniform(s.min_axis_m, s.max_axis_m))
    b = float(a * rng.uniform(0.5, 1.0))
    return (float(rng.uniform(0.0, s.side_m)), float(rng.uniform(0.0, s.side_m)), a, b,
            float(rng.uniform(0.0, 180.0)))


def _entry(c: tuple[float, float, float, float, float]) -> dict[str, Any]:
    return {"center": [c[0], c[1]], "a": c[2], "b": c[3], "theta_deg": c[4]}


def _point_at(route: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray]:
    seg = np.hypot(*np.diff(route, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = frac * cum[-1]
    k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
    d = (route[k + 1] - route[k]) / max(seg[k], 1e-9)
    return route[k] + (s - cum[k]) * d, d


def draw_world(seed: int, kind: WorldKind, vehicle: VehicleProfile) -> World:
    """The world of ``(seed, kind, vehicle)`` (same arguments, same world)."""
    s = scale_for(vehicle)
    rng = np.random.default_rng([seed, list(WorldKind).index(kind)])
    side = s.side_m
    start = (float(0.08 * side + rng.uniform(0, 0.1 * side)), float(0.1 * side))
    goal = (float(0.9 * side - rng.uniform(0, 0.1 * side)), float(0.88 * side))
    pts: list[Point] = [start, goal]
    known: list[tuple[float, float, float, float, float]] = []
    unknown: list[tuple[float, float, float, float, float]] = []
    if kind is WorldKind.POPUP:
        for _ in range(int(rng.integers(2, 7))):
            for _try in range(40):
                c = _draw(rng, s)
                if _clear(c, known, pts, s):
                    known.append(c)
                    break
        route = plan_route(start, goal, [_inflated(c, s.r_safe_m) for c in known],
                           bounds_m=(0.0, 0.0, side, side), planner=PlannerKind.OPTIMAL)
        wp = np.asarray(route.waypoints_m, dtype=float)
        for _ in range(int(rng.integers(1, 4))):
            for _try in range(40):
                p, d = _point_at(wp, float(rng.uniform(0.3, 0.8)))
                c = _draw(rng, s)
                off = float(rng.uniform(-0.5, 0.5)) * c[2]
                cx, cy = p[0] - d[1] * off, p[1] + d[0] * off
                c = (float(cx), float(cy), c[2], c[3], c[4])
                far = math.hypot(cx - start[0], cy - start[1]) > vehicle.sensor_range_m + c[2]
                if far and _clear(c, known + unknown, pts, s):
                    unknown.append(c)
                    break
    elif kind is WorldKind.UNKNOWN:
        for _ in range(int(rng.integers(4, 13))):
            for _try in range(40):
                c = _draw(rng, s)
                if _clear(c, unknown, pts, s):
                    unknown.append(c)
                    break
    else:
        # a ring of overlapping discs around the goal, its inner rim 2 gaps from the goal
        r = float(rng.uniform(s.min_axis_m, s.max_axis_m))
        ring = 2.0 * s.gap_m + r + s.r_safe_m
        ring = min(ring, 0.5 * (side - goal[0]) + 0.4 * side, 0.3 * side)
        n = max(8, math.ceil(2.0 * math.pi * ring / (1.2 * r)))
        for k in range(n):
            ang = 2.0 * math.pi * k / n
            unknown.append((goal[0] + ring * math.cos(ang), goal[1] + ring * math.sin(ang),
                            r, r, 0.0))
    mapping = {
        "name": f"sim-{kind.value}-{seed}", "bounds": [0.0, 0.0, side, side],
        "r_safe": s.r_safe_m, "start": list(start), "goal": list(goal), "origin": ORIGIN,
        "obstacles": [_entry(c) for c in known],
        "unknown_obstacles": [_entry(c) for c in unknown],
    }
    return world_from_mapping(mapping)


def optimum_m(world: World) -> float:
    """Length of the shortest path with every obstacle known (inf when there is none)."""
    every = [o.ellipse.inflated(world.r_safe_m)
             for o in (*world.obstacles, *world.unknown_obstacles)]
    res = plan_route(world.start_m, world.goal_m, every, bounds_m=world.bounds_m,
                     planner=PlannerKind.OPTIMAL)
    if not res.ok:
        return math.inf
    return float(path_length_m(np.asarray(res.waypoints_m, dtype=float)))
