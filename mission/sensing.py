"""The sensing rule DETG-TG runs on: which obstacles a sensor of range ``R`` sees.

Decision (issue 5, "obstacles whose boundary is within R"): an obstacle is **sensed** from a
position when the Euclidean distance from the position to the obstacle's *real* (not
inflated) ellipse is at most ``R`` — zero when the position is inside it. A sensor detects
the physical object; ``r_safe`` is the planner's margin, not something a radar sees. Sensing
on the real boundary is the later (more conservative) of the two choices: an obstacle is
never "known" earlier than a real sensor could know it. Callers that hold inflated ellipses
pass ``r_safe_m`` and the rule deflates them first.

The distance is exact: in each ellipse's own frame the closest boundary point of an
outside point ``(y0, y1)`` is ``x_i = e_i^2 y_i / (t + e_i^2)`` where ``t >= 0`` is the root of
``F(t) = sum (e_i y_i / (t + e_i^2))^2 - 1`` (Eberly, "Distance from a point to an
ellipse"); ``F`` is decreasing, ``F(0) > 0`` outside and ``F(sqrt(sum e_i^2 y_i^2)) <= 0``, so
a vectorised bisection over all obstacles at once finds it to float precision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.geometry import Ellipse, EllipseArray, FloatArray, Point

__all__ = ["SensedObstacle", "distance_to_ellipses", "outside_distance_local",
           "polyline_distance_m", "sensed_mask"]

_BISECT = 80
_GOLDEN = 60


@dataclass(frozen=True, slots=True)
class SensedObstacle:
    """One sensed obstacle: its label, real ellipse and the inflated one the planner avoids."""

    label: str
    real: Ellipse
    inflated: Ellipse


def distance_to_ellipses(ellipses: EllipseArray | Sequence[Ellipse],
                         point_m: Point | FloatArray) -> FloatArray:
    """Distance from ``point_m`` to each ellipse (0 inside or on it), shape (K,).

    ``point_m`` may also be an array of m points, shape (m, 2); the result then has shape
    (m, K).

    >>> from mission.geometry import Ellipse
    >>> d = distance_to_ellipses([Ellipse(0, 0, 2, 1), Ellipse(10, 0, 1, 1, 0.3)], (5.0, 0.0))
    >>> [round(float(x), 9) for x in d]
    [3.0, 4.0]
    """
    arr = ellipses if isinstance(ellipses, EllipseArray) else EllipseArray(ellipses)
    pts = np.asarray(point_m, dtype=float)
    many = pts.ndim == 2
    pts = pts.reshape(-1, 2)
    if len(arr) == 0:
        return np.zeros((len(pts), 0)) if many else np.zeros(0)
    dist = _distance(arr.cx, arr.cy, arr.cos, arr.sin, arr.a, arr.b, pts[:, :1], pts[:, 1:2])
    return dist if many else dist[0]


def _distance(cx: FloatArray, cy: FloatArray, cos: FloatArray, sin: FloatArray,
              a: FloatArray, b: FloatArray, px: FloatArray, py: FloatArray, *,
              iterations: int = _BISECT) -> FloatArray:
    """Point-ellipse distance, every argument broadcast together (module notes);
    ``iterations`` of the bisection (each halves the bracket ``[0, |e y|]``)."""
    dx = px - cx
    dy = py - cy
    y0 = np.abs(dx * cos + dy * sin)
    y1 = np.abs(dy * cos - dx * sin)
    outside = (y0 / a) ** 2 + (y1 / b) ** 2 - 1.0 > 0.0
    return np.asarray(np.where(outside, outside_distance_local(y0, y1, a, b,
                                                               iterations=iterations), 0.0))


def outside_distance_local(y0: FloatArray, y1: FloatArray, a: FloatArray,
                           b: FloatArray, *, iterations: int = _BISECT) -> FloatArray:
    """Distance from points outside ellipses, given in the ellipses' own axes as
    ``(|x|, |y|) = (y0, y1)``, to ellipses of semi-axes ``(a, b)`` (broadcast together).

    The closest point is ``x_i = e_i^2 y_i / (t + e_i^2)`` with ``t`` the root of the
    decreasing ``F(t) = sum (e_i y_i / (t + e_i^2))^2 - 1`` on ``[0, |e y|]`` (Eberly),
    found by bisection.
    """
    lo = np.zeros_like(y0)
    hi = np.sqrt((a * y0) ** 2 + (b * y1) ** 2)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f = (a * y0 / (mid + a * a)) ** 2 + (b * y1 / (mid + b * b)) ** 2 - 1.0
        pos = f > 0.0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    t = 0.5 * (lo + hi)
    return np.asarray(np.hypot(a * a * y0 / (t + a * a) - y0, b * b * y1 / (t + b * b) - y1))


def polyline_distance_m(ellipses: EllipseArray | Sequence[Ellipse], points_m: FloatArray) -> float:
    """Smallest distance from a polyline (shape (n, 2)) to the ellipses; 0 when it enters
    one, ``inf`` without ellipses. Exact to ~1e-9 of the segment lengths: the distance to a
    convex set is convex along a segment, so a golden-section search per (segment, ellipse)
    pair, vectorised over all pairs, finds its minimum.

    >>> from mission.geometry import Ellipse
    >>> round(polyline_distance_m([Ellipse(0, 0, 1, 1)], np.array([[-5.0, 3.0], [5.0, 3.0]])), 9)
    2.0
    """
    arr = ellipses if isinstance(ellipses, EllipseArray) else EllipseArray(ellipses)
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    if len(arr) == 0 or len(pts) == 0:
        return math.inf
    if len(pts) == 1:
        return float(distance_to_ellipses(arr, pts).min())
    if arr.polyline_min_value(pts) < 1.0:
        return 0.0
    p, q = pts[:-1, None, :], pts[1:, None, :]

    def at(t: FloatArray) -> FloatArray:
        x = p[..., 0] + t * (q[..., 0] - p[..., 0])
        y = p[..., 1] + t * (q[..., 1] - p[..., 1])
        return _distance(arr.cx, arr.cy, arr.cos, arr.sin, arr.a, arr.b, x, y)

    shape = (len(pts) - 1, len(arr))
    lo, hi = np.zeros(shape), np.ones(shape)
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(_GOLDEN):
        m1 = hi - inv_phi * (hi - lo)
        m2 = lo + inv_phi * (hi - lo)
        left = at(m1) <= at(m2)
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    best = np.minimum(at(0.5 * (lo + hi)), np.minimum(at(np.zeros(shape)), at(np.ones(shape))))
    return float(best.min())


def sensed_mask(ellipses: EllipseArray | Sequence[Ellipse], point_m: Point, range_m: float,
                *, r_safe_m: float = 0.0) -> NDArray[np.bool_]:
    """Mask of the obstacles a sensor at ``point_m`` with range ``range_m`` senses.

    ``ellipses`` are inflated by ``r_safe_m`` (pass 0 for real outlines); the rule measures to
    the real outline (module notes).

    >>> from mission.geometry import Ellipse
    >>> sensed_mask([Ellipse(0, 0, 1, 1), Ellipse(20, 0, 1, 1)], (5.0, 0.0), 4.0).tolist()
    [True, False]
    """
    if not math.isfinite(range_m) or range_m < 0.0:
        raise ValueError(f"range_m must be a finite number >= 0, got {range_m!r}")
    seq = ellipses.ellipses if isinstance(ellipses, EllipseArray) else tuple(ellipses)
    if r_safe_m > 0.0:
        seq = tuple(
            Ellipse(e.cx_m, e.cy_m, max(e.a_m - r_safe_m, 1e-9), max(e.b_m - r_safe_m, 1e-9),
                    e.theta_rad)
            for e in seq
        )
    return np.asarray(distance_to_ellipses(seq, point_m) <= range_m)
