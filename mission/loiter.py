"""Where a fixed wing holds at the end of a route: an orbit entered on the tangent.

A fixed wing cannot stop. Whenever the mission it holds runs out — the goal reached, or,
in an unknown world, the last planned leg flown before the next one arrives (a slow or
lossy link) — it orbits. An orbit *centred* on the route's end point sweeps a disc of
about two turn radii round it, and the end of a tangent-graph route lies on an inflated
obstacle outline, so such a disc is almost never clear in a dense world (on the SITL
``sitl_unknown_dense`` flights: 4 of 36 route ends). An orbit that *passes through* the end
point, tangent to the last leg, needs only its own circle to be clear: the aircraft
arrives on it with the right heading and the autopilot's loiter controller (ArduPlane's
L1 ``update_loiter``, PX4's loiter setpoint) holds the circle from there. Of the same 36
route ends, one side or the other was clear at every one.

:func:`tangent_loiter` picks that circle: at the end of the route (or, when neither side
is clear there, a little further on along the last leg's line), on the clearer side. The
whole disc is checked against every known (inflated) obstacle with the analytic ellipse
inequality — leaving the orbit, the aircraft flies a chord of it back to the entry point —
inside the bounds and, when the caller passes what has been sensed from where, inside the
region a sensor of range ``R`` has already seen, so an obstacle nobody has sensed yet
cannot lie across it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.setg_tg import Bounds

__all__ = ["Loiter", "circle_enters", "circle_points", "tangent_loiter"]

#: Segments of the polygon a circle is checked as (chord sag = radius x 1.2e-4).
_CIRCLE_SEGMENTS = 288


@dataclass(frozen=True, slots=True)
class Loiter:
    """An orbit: centre, radius, direction (seen from above, north up) and the point on
    it where the route ends and the orbit begins."""

    center_m: Point
    radius_m: float
    clockwise: bool
    entry_m: Point
    #: smallest eq. (2) value of the obstacles on the circle (> 1: clear; larger: further)
    min_value: float

    def points(self, n: int = _CIRCLE_SEGMENTS) -> FloatArray:
        """The circle as a closed polygon of ``n`` segments (shape ``(n + 1, 2)``), the
        first vertex at the entry point."""
        start = math.atan2(self.entry_m[1] - self.center_m[1], self.entry_m[0] - self.center_m[0])
        return circle_points(self.center_m, self.radius_m, n, start_rad=start)


def circle_points(center_m: Point, radius_m: float, n: int = _CIRCLE_SEGMENTS, *,
                  start_rad: float = 0.0, scale: float = 1.0) -> FloatArray:
    """A closed polygon of ``n`` segments with vertices ``scale x radius_m`` from the centre,
    the first at angle ``start_rad`` (``scale = 1``: inscribed in the circle).

    >>> circle_points((0.0, 0.0), 1.0, 4).round(6).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0], [1.0, -0.0]]
    """
    phi = start_rad + np.linspace(0.0, 2.0 * math.pi, n + 1)
    r = radius_m * scale
    return np.column_stack((center_m[0] + r * np.cos(phi), center_m[1] + r * np.sin(phi)))


def circle_enters(arr: EllipseArray, center_m: Point, radius_m: float,
                  entry_rad: float = 0.0) -> bool:
    """Whether the circle enters any of the ellipses (eq. 2 value below 1 somewhere).

    The circle lies between its inscribed polygon and its circumscribed one. A convex
    obstacle that meets the circle but neither polygon would fit inside the band between
    them, ``radius x (1/cos(pi/n) - cos(pi/n))`` wide (4 cm for a 250 m circle), far
    thinner than any inflated obstacle; so the two polygons decide. The inscribed polygon
    has a vertex, the circumscribed one the midpoint of an edge, at ``entry_rad``: at the
    point where the circle touches the route's tangent line, both stay on the circle's
    side of that line.
    """
    if len(arr) == 0:
        return False
    half = math.pi / _CIRCLE_SEGMENTS
    inner = circle_points(center_m, radius_m, start_rad=entry_rad)
    outer = circle_points(center_m, radius_m, start_rad=entry_rad + half,
                          scale=1.0 / math.cos(half))
    return arr.polyline_min_value(inner) < 1.0 or arr.polyline_min_value(outer) < 1.0


def tangent_loiter(route_m: FloatArray | Sequence[Point], obstacles: Sequence[Ellipse], *,
                   radius_m: float, margin_m: float = 0.0, bounds_m: Bounds | None = None,
                   sensed_from_m: Point | None = None, sensed_radius_m: float = math.inf,
                   max_extension_m: float = 0.0) -> Loiter | None:
    """An orbit of ``radius_m`` tangent to the route's last leg, entered at its last point
    or, when neither side is clear there, further on along the last leg's line (up to
    ``max_extension_m``, in steps of a tenth of the radius, while that straight extension
    is clear): the first entry point with a clear side.

    Clear means: no obstacle enters the disc (nor comes within ``margin_m`` of the circle;
    inflated outlines, which the route itself touches), it stays inside ``bounds_m``, and,
    with ``sensed_from_m``, the circle and the extension lie within ``sensed_radius_m``
    of it.
    Of two clear sides the one further from the obstacles (larger eq. 2 value). None when
    nothing is clear, or the route has no last leg.

    >>> from mission.geometry import Ellipse
    >>> lo = tangent_loiter([(0.0, 0.0), (10.0, 0.0)], [Ellipse(10.0, 5.0, 2.0, 2.0)],
    ...                     radius_m=3.0)
    >>> lo.center_m, lo.clockwise, lo.entry_m
    ((10.0, -3.0), True, (10.0, 0.0))
    """
    pts = np.asarray(route_m, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not radius_m > 0.0:
        return None
    end = (float(pts[-1, 0]), float(pts[-1, 1]))
    # the last leg with a length (a route may repeat its last point)
    for k in range(len(pts) - 2, -1, -1):
        dx, dy = end[0] - float(pts[k, 0]), end[1] - float(pts[k, 1])
        length = math.hypot(dx, dy)
        if length > 1e-9:
            break
    else:
        return None
    ux, uy = dx / length, dy / length
    # only obstacles that can reach the circles tried matter
    reach = max(0.0, max_extension_m) + 2.0 * radius_m + max(0.0, margin_m)
    near = [e for e in obstacles
            if math.hypot(e.cx_m - end[0], e.cy_m - end[1]) - max(e.a_m, e.b_m) <= reach]
    obstacles = near
    arr = EllipseArray(obstacles)
    grown = EllipseArray([e.inflated(margin_m) for e in obstacles]) if margin_m > 0.0 else arr
    step = radius_m / 10.0
    for k in range(int(max(0.0, max_extension_m) / step + 1e-9) + 1):
        entry = (end[0] + k * step * ux, end[1] + k * step * uy)
        if k and not _extension_clear(grown, end, entry, bounds_m, sensed_from_m,
                                      sensed_radius_m):
            return None
        best = _best_side(arr, grown, entry, (ux, uy), radius_m, bounds_m, sensed_from_m,
                          sensed_radius_m)
        if best is not None:
            return best
    return None


def _encloses_one(arr: EllipseArray, center_m: Point, radius_m: float) -> bool:
    """Whether an obstacle lies inside the circle (one that does not cross it has its
    centre inside then). The whole disc must be clear: leaving the orbit, the aircraft flies
    a chord of it back to the entry point (``companion.replan``)."""
    return bool(len(arr)) and bool(np.any(np.hypot(arr.cx - center_m[0], arr.cy - center_m[1])
                                          < radius_m))


def _extension_clear(grown: EllipseArray, end: Point, entry: Point, bounds_m: Bounds | None,
                     sensed_from_m: Point | None, sensed_radius_m: float) -> bool:
    if bounds_m is not None and not (bounds_m[0] <= entry[0] <= bounds_m[2]
                                     and bounds_m[1] <= entry[1] <= bounds_m[3]):
        return False
    if sensed_from_m is not None and math.dist(entry, sensed_from_m) > sensed_radius_m:
        return False
    return len(grown) == 0 or grown.first_hit(end, entry) < 0


def _best_side(arr: EllipseArray, grown: EllipseArray, entry: Point, heading: Point,
               radius_m: float, bounds_m: Bounds | None, sensed_from_m: Point | None,
               sensed_radius_m: float) -> Loiter | None:
    ux, uy = heading
    best: Loiter | None = None
    for clockwise in (True, False):
        # the centre is on the right of the heading for a clockwise orbit
        nx, ny = (uy, -ux) if clockwise else (-uy, ux)
        center = (entry[0] + radius_m * nx, entry[1] + radius_m * ny)
        if bounds_m is not None and not (
                bounds_m[0] <= center[0] - radius_m and center[0] + radius_m <= bounds_m[2]
                and bounds_m[1] <= center[1] - radius_m and center[1] + radius_m <= bounds_m[3]):
            continue
        if sensed_from_m is not None and (math.dist(center, sensed_from_m) + radius_m
                                          > sensed_radius_m):
            continue
        start = math.atan2(entry[1] - center[1], entry[0] - center[0])
        if circle_enters(grown, center, radius_m, start) or _encloses_one(grown, center,
                                                                          radius_m):
            continue
        value = arr.polyline_min_value(circle_points(center, radius_m, start_rad=start)) \
            if len(arr) else math.inf
        if best is None or value > best.min_value:
            best = Loiter(center, float(radius_m), clockwise, entry, value)
    return best
