"""What every baseline shares: the verification of its route and the result it returns."""

from __future__ import annotations

import math

import numpy as np

from mission.geometry import EllipseArray, FloatArray, path_length_m
from mission.result import PlanResult, PlanStatus

__all__ = ["Bounds", "drop_collinear", "finish", "no_path", "verified"]

Bounds = tuple[float, float, float, float]


def verified(exact: EllipseArray, route: FloatArray, bounds_m: Bounds | None) -> bool:
    """True when the polyline satisfies eq. (2) for every obstacle and stays in bounds.

    >>> from mission.geometry import Ellipse
    >>> arr = EllipseArray([Ellipse(5.0, 0.0, 1.0, 1.0)])
    >>> verified(arr, np.array([[0.0, 0.0], [10.0, 0.0]]), None)
    False
    >>> verified(arr, np.array([[0.0, 0.0], [5.0, 2.0], [10.0, 0.0]]), None)
    True
    """
    pts = np.asarray(route, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not np.isfinite(pts).all():
        return False
    if len(exact) and exact.polyline_min_value(pts) < 1.0:
        return False
    if bounds_m is not None:
        x0, y0, x1, y1 = bounds_m
        if not ((pts[:, 0] >= x0).all() and (pts[:, 0] <= x1).all()
                and (pts[:, 1] >= y0).all() and (pts[:, 1] <= y1).all()):
            return False
    return True


def no_path(name: str, message: str, iterations: int = 0) -> PlanResult:
    """A failure result of planner ``name``."""
    return PlanResult(PlanStatus.NO_PATH, name, np.zeros((0, 2)), math.nan, message=message,
                      iterations=iterations)


def finish(name: str, route: FloatArray, exact: EllipseArray, bounds_m: Bounds | None, *,
           message: str = "", iterations: int = 0) -> PlanResult:
    """The verified result of planner ``name``, or NO_PATH when ``route`` fails eq. (2)."""
    pts = np.array(route, dtype=float).reshape(-1, 2)
    if not verified(exact, pts, bounds_m):
        return no_path(name, "route failed verification against eq. (2)", iterations)
    return PlanResult(PlanStatus.OK, name, pts, path_length_m(pts), message=message,
                      iterations=iterations, raw_waypoints_m=pts.copy())


def drop_collinear(pts: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Remove interior points that lie on the straight line through their neighbours."""
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(p) < 3:
        return p.copy()
    keep = [0]
    for i in range(1, len(p) - 1):
        a, b, c = p[keep[-1]], p[i], p[i + 1]
        u, v = b - a, c - b
        cross = u[0] * v[1] - u[1] * v[0]
        if abs(cross) <= tol * (np.hypot(*u) * np.hypot(*v) + 1.0) and float(u @ v) > 0.0:
            continue
        keep.append(i)
    keep.append(len(p) - 1)
    return p[keep]
