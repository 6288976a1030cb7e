"""Shortening pass: drop waypoints whose neighbours see each other, then pull the
remaining corners onto the obstacles' tangents. Every step keeps the route verified."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from mission.geometry import Ellipse, EllipseArray, FloatArray, path_length_m
from mission.result import PlanResult, PlanStatus
from mission.setg_tg import Bounds, planning_pad_m, side_candidate, verify_route

__all__ = ["shorten", "shorten_route"]

_MAX_ROUNDS = 8
_WINDOW = 5


def _drop_visible(exact: EllipseArray, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Greedy string pulling: from each kept point, jump to the farthest visible one."""
    out = [pts[0]]
    i = 0
    n = len(pts)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and exact.first_hit(pts[i], pts[j]) >= 0:
            j -= 1
        out.append(pts[j])
        i = j
    return out


def _pull_corners(exact: EllipseArray, padded: EllipseArray, pts: list[tuple[float, float]],
                  bounds_m: Bounds | None) -> list[tuple[float, float]]:
    """Replace the corners strictly between points i and j (up to :data:`_WINDOW` apart)
    by the single tangent intersection seen from i and j round the obstacle that blocks
    ``i -> j``, on the side the corners lie on, whenever that is shorter and free."""
    out = list(pts)
    i = 0
    while i < len(out) - 2:
        replaced = False
        for j in range(min(len(out) - 1, i + _WINDOW), i + 1, -1):
            p, q = out[i], out[j]
            k = exact.first_hit(p, q)
            if k < 0:
                continue
            mid = out[i + 1:j]
            cross = [(q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0]) for c in mid]
            if not (all(c > 0 for c in cross) or all(c < 0 for c in cross)):
                continue
            side = 0 if cross[0] > 0 else 1
            f = side_candidate(exact, padded, k, p, q, side, bounds_m)
            if f is None:
                continue
            old = sum(math.dist(a, b) for a, b in itertools.pairwise(out[i:j + 1]))
            new = math.dist(p, f) + math.dist(f, q)
            if new < old - 1e-9 * old and exact.first_hit(p, f) < 0 and exact.first_hit(f, q) < 0:
                out[i + 1:j] = [f]
                replaced = True
                break
        if not replaced:
            i += 1
    return out


def shorten_route(route: FloatArray, obstacles: Sequence[Ellipse], *,
                  bounds_m: Bounds | None = None) -> FloatArray:
    """A route no longer than ``route`` with the same ends, verified like the input."""
    exact = EllipseArray(obstacles)
    pts = [(float(x), float(y)) for x, y in np.asarray(route, dtype=float)]
    if len(pts) < 3:
        return np.asarray(route, dtype=float).copy()
    pad = planning_pad_m(pts[0], pts[-1], obstacles, bounds_m)
    padded = EllipseArray([e.inflated(pad) for e in obstacles])
    best = np.asarray(route, dtype=float).copy()
    best_len = path_length_m(best)
    for _ in range(_MAX_ROUNDS):
        pts = _drop_visible(exact, pts)
        pts = _pull_corners(exact, padded, pts, bounds_m)
        cand = np.array(pts)
        cand_len = path_length_m(cand)
        if not verify_route(exact, cand, bounds_m) or cand_len >= best_len - 1e-9 * best_len:
            break
        best, best_len = cand, cand_len
    return best


def shorten(result: PlanResult, obstacles: Sequence[Ellipse], *,
            bounds_m: Bounds | None = None) -> PlanResult:
    """The result with its route shortened; ``raw_length_m`` keeps the planner's length."""
    if result.status is not PlanStatus.OK:
        return result
    route = shorten_route(result.waypoints_m, obstacles, bounds_m=bounds_m)
    return PlanResult(result.status, result.planner, route, result.raw_length_m,
                      message=result.message, iterations=result.iterations,
                      raw_waypoints_m=result.raw_waypoints_m.copy())
