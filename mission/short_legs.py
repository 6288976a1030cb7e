"""Legs a vehicle can fly: no leg shorter than the vehicle's shortest leg where the
geometry leaves a choice, and where it leaves none, which leg and where (issue 13.5).

An autopilot accepts a waypoint once it is within its acceptance radius; a waypoint closer
than that to the previous one is accepted on arrival there, and skipped. A planned route
can carry such legs: a common tangent between two neighbouring obstacles, the step from
the start onto a tangent, the last piece of an arc. :func:`lengthen_short_legs` removes
them where it can, shortest first, while the route stays verified (eq. 2 on every
segment, :func:`mission.setg_tg.verify_route`, and inside the bounds):

1. **Drop a waypoint** of the leg (never the start or goal) when its two neighbours see
   each other: the route gets shorter.
2. **Merge the leg's two waypoints** into the point where the lines of the legs before and
   after it meet, when that point lies beyond both (a corner cut off the route's outside:
   the route gets a little longer; along a tangent the extended line stays outside the
   convex obstacle it touched).

A leg neither removes is kept and reported as a :class:`ShortLeg` with its ends and the
obstacles nearest to them: the geometry leaves no choice there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.geometry import EllipseArray, FloatArray, Point, path_length_m
from mission.setg_tg import Bounds, intersect_rays, verify_route

__all__ = ["ShortLeg", "lengthen_short_legs"]


@dataclass(frozen=True, slots=True)
class ShortLeg:
    """A leg shorter than wanted that no drop or merge removes: its index in the route
    (waypoint ``index`` -> ``index + 1``), its length, its ends and the obstacles nearest to
    them (indices into the obstacles given; -1 without obstacles)."""

    index: int
    length_m: float
    start_m: Point
    end_m: Point
    near_obstacles: tuple[int, int]

    def describe(self, labels: tuple[str, ...] = ()) -> str:
        """One line: which leg, how long, where, and what it runs between."""
        def name(k: int) -> str:
            if k < 0:
                return "no obstacle"
            return labels[k] if k < len(labels) else f"obstacle {k}"

        a, b = self.near_obstacles
        between = name(a) if a == b else f"{name(a)} and {name(b)}"
        return (f"leg {self.index} (waypoint {self.index} -> {self.index + 1}) is "
                f"{self.length_m:.1f} m, from ({self.start_m[0]:.0f}, {self.start_m[1]:.0f}) "
                f"to ({self.end_m[0]:.0f}, {self.end_m[1]:.0f}) m, next to {between}")


def _legs_m(route: FloatArray) -> FloatArray:
    return np.asarray(np.hypot(*np.diff(route, axis=0).T), dtype=float)


def _clear(exact: EllipseArray, pts: list[FloatArray], bounds_m: Bounds | None) -> bool:
    return verify_route(exact, np.asarray(pts, dtype=float), bounds_m)


def _drop(route: FloatArray, j: int, exact: EllipseArray,
          bounds_m: Bounds | None) -> FloatArray | None:
    """The route without waypoint j or j + 1 (the shorter result), if one can go."""
    best: FloatArray | None = None
    for k in (j, j + 1):
        if not 0 < k < len(route) - 1:
            continue
        if not _clear(exact, [route[k - 1], route[k + 1]], bounds_m):
            continue
        candidate = np.delete(route, k, axis=0)
        if best is None or path_length_m(candidate) < path_length_m(best):
            best = candidate
    return best


def _merge(route: FloatArray, j: int, exact: EllipseArray,
           bounds_m: Bounds | None) -> FloatArray | None:
    """The route with waypoints j and j + 1 replaced by the meeting point of the lines of
    legs j - 1 and j + 1, when it lies beyond both waypoints and the new legs are clear."""
    if j < 1 or j + 2 > len(route) - 1:
        return None
    before, p, q, after = route[j - 1], route[j], route[j + 1], route[j + 2]
    u, w = p - before, after - q  # along the leg before, along the leg after
    sr = intersect_rays((p[0], p[1]), (u[0], u[1]), (q[0], q[1]), (w[0], w[1]))
    if sr is None:
        return None
    s, r = sr  # p + s u = q + r w: beyond p, and before q (r < 0)
    if s <= 0.0 or r >= 0.0:
        return None
    x = p + s * u
    if not _clear(exact, [before, x, after], bounds_m):
        return None
    return np.vstack([route[:j], x[None, :], route[j + 2:]])


def _nearest(exact: EllipseArray, point: FloatArray) -> int:
    if len(exact) == 0:
        return -1
    return int(np.argmin(exact.values(point[None, :])[0]))


def lengthen_short_legs(route_m: FloatArray, exact: EllipseArray, min_leg_m: float, *,
                        bounds_m: Bounds | None = None) -> tuple[FloatArray, tuple[ShortLeg, ...]]:
    """``route_m`` with its legs under ``min_leg_m`` removed where a drop or a merge can
    (module notes), and the legs that remain. ``exact``: the obstacles the route must stay
    out of (eq. 2). The route given must be verified; the one returned is.

    >>> route = np.array([[0.0, 0.0], [500.0, 0.0], [530.0, 0.0], [1000.0, 0.0]])
    >>> out, left = lengthen_short_legs(route, EllipseArray([]), 100.0)
    >>> out.tolist(), left
    ([[0.0, 0.0], [530.0, 0.0], [1000.0, 0.0]], ())
    """
    route = np.asarray(route_m, dtype=float).reshape(-1, 2)
    if min_leg_m <= 0.0 or len(route) < 2:
        return route, ()
    kept: set[tuple[float, float, float, float]] = set()
    for _ in range(2 * len(route)):  # each pass removes a waypoint or keeps a leg
        legs = _legs_m(route)
        order = [int(j) for j in np.argsort(legs) if legs[j] < min_leg_m]
        order = [j for j in order if (*route[j], *route[j + 1]) not in kept]
        if not order:
            break
        j = order[0]
        changed = _drop(route, j, exact, bounds_m)
        if changed is None:
            changed = _merge(route, j, exact, bounds_m)
        if changed is None:
            kept.add((*route[j], *route[j + 1]))
            continue
        route = changed
    legs = _legs_m(route)
    left = tuple(
        ShortLeg(j, float(legs[j]), (float(route[j][0]), float(route[j][1])),
                 (float(route[j + 1][0]), float(route[j + 1][1])),
                 (_nearest(exact, route[j]), _nearest(exact, route[j + 1])))
        for j in range(len(legs)) if legs[j] < min_leg_m and math.isfinite(legs[j]))
    return route, left
