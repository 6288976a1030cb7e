"""Sharp turns of a fixed wing at waypoints: checked, and changed where they must be.

A fixed wing cannot turn at a waypoint. Both autopilots' waypoint guidance (ArduPlane's L1,
PX4's L1/NPFG) switches to the next leg near the waypoint and turns at no less than the
minimum turning radius ``r``. Its track lies between two extremes: the *fillet* (the
circle of radius ``r`` tangent to both legs, the turn begun ``r tan(dh/2)`` before the
waypoint) inside the corner, and the *fly-over* turn outside it (reach the waypoint on the
incoming course, turn at radius ``r`` until facing the next waypoint, fly straight to it —
a Dubins circle-then-straight), which overshoots the corner by ``r sin(dh)`` along the
incoming course. Near a reversal the fly-over swings out by up to ``2 r``, and which way a
near-reversal goes depends on a few metres of cross-track error, so it is not the
planner's to assume. A route verified as a polyline says nothing about either.

:func:`flyable_turns` walks a route (and, with ``heading_rad``, the turn from the vehicle's
course onto its first leg). At every waypoint that turns by more than ``min_turn_rad``
(smaller turns overshoot by less than ``0.29 r``, inside ``r_safe`` on the shipped worlds):

1. the short-side fly-over track is checked against eq. (2) for every obstacle (the arc
   sampled every :data:`CHECK_STEP_RAD`, then the straight on to the next waypoint); clear,
   and the turn is not a near-reversal (``<= max_free_turn_rad``): left to the autopilot;
2. else the turn is *anticipated*: the waypoint is replaced by a fillet of radius
   ``fillet_factor * r`` (its start, arc points every :data:`~mission.detg_tg.ARC_STEP_RAD`,
   its end standing for the waypoint) when it fits on both legs and is clear;
3. else it is flown as an explicit fly-over arc (arc points from the waypoint on), on the
   short side if that track is clear, else on the long side;
4. else the waypoint is left as it is and the note says so (``blocked``).

Every changed turn is verified with both its arc waypoints and the fine arc samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission.detg_tg import turn_arc_points
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point, wrap_angle_rad
from mission.setg_tg import Bounds, verify_route

__all__ = [
    "CHECK_STEP_RAD",
    "FILLET_FACTOR",
    "MAX_FREE_TURN_RAD",
    "MIN_CHECKED_TURN_RAD",
    "FlyableTurns",
    "fly_over_arc",
    "flyable_turns",
]

#: Angular step of the arc samples a fly-over turn is checked on (a chord of a 200 m circle
#: at this step lies within 0.8 m of the arc).
CHECK_STEP_RAD = math.pi / 32
#: Turns up to this are left to the autopilot unchecked (fly-over overshoot <= 0.29 r).
MIN_CHECKED_TURN_RAD = math.pi / 4.0
#: Turns sharper than this are near-reversals: never left to the autopilot.
MAX_FREE_TURN_RAD = 3.0 * math.pi / 4.0
#: An anticipated turn's radius, in minimum turning radii (room for the autopilot's own
#: small overshoot at the arc's waypoints).
FILLET_FACTOR = 1.2


@dataclass(frozen=True)
class FlyableTurns:
    """A route with its sharp turns checked: ``route_m`` (n, 2); ``source[i]`` is the index
    in the route given of point ``i``, -1 for a point added (a fillet's end stands for the
    waypoint it replaces); ``filleted``, ``looped`` and ``blocked`` count the waypoints
    whose turn was anticipated, flown as an explicit fly-over arc, and left because no way
    round was clear."""

    route_m: FloatArray
    source: tuple[int, ...]
    filleted: int = 0
    looped: int = 0
    blocked: int = 0

    @property
    def changed(self) -> bool:
        """True when points were added or replaced."""
        return bool(self.filleted or self.looped)

    @property
    def note(self) -> str:
        """What was done, for the replan log ("" when nothing)."""
        parts = []
        if self.filleted:
            parts.append(f"{self.filleted} sharp turn(s) anticipated")
        if self.looped:
            parts.append(f"{self.looped} sharp turn(s) flown as arcs")
        if self.blocked:
            parts.append(f"{self.blocked} sharp turn(s) blocked on both sides")
        return "; ".join(parts)


def _course(a: Point, b: Point) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def _turn_rad(heading_rad: float, a: Point, b: Point) -> float:
    return abs(wrap_angle_rad(_course(a, b) - heading_rad))


def _left_of(heading_rad: float, w: Point, nxt: Point) -> bool:
    return math.cos(heading_rad) * (nxt[1] - w[1]) - math.sin(heading_rad) * (nxt[0] - w[0]) \
        >= 0.0


def _flyable(exact: EllipseArray, w: Point, heading_rad: float, nxt: Point, radius_m: float,
             bounds_m: Bounds | None, min_turn_rad: float, max_free_turn_rad: float) -> bool:
    """True when the turn at ``w`` can be left to the autopilot: small, or its short-side
    fly-over track is clear and it is not a near-reversal."""
    turn = _turn_rad(heading_rad, w, nxt)
    if turn <= min_turn_rad or math.dist(w, nxt) <= 0.0:
        return True
    return turn <= max_free_turn_rad and fly_over_arc(
        exact, w, heading_rad, nxt, radius_m, _left_of(heading_rad, w, nxt), bounds_m) is not None


def _clear(exact: EllipseArray, pts: Sequence[Point], bounds_m: Bounds | None) -> bool:
    return verify_route(exact, np.array(pts, dtype=float), bounds_m)


def fly_over_arc(exact: EllipseArray, start: Point, heading_rad: float, target: Point,
                 radius_m: float, left: bool, bounds_m: Bounds | None) -> list[Point] | None:
    """The waypoints (every :data:`~mission.detg_tg.ARC_STEP_RAD`, ``start`` excluded, the
    exit last) of a turn of ``radius_m`` from ``start`` on course ``heading_rad`` until it
    faces ``target``, when that track — the arc sampled every :data:`CHECK_STEP_RAD`, then
    the straight to ``target`` — and the waypoints' own polyline satisfy eq. (2) for
    ``exact`` and stay in the bounds; None otherwise.

    >>> [tuple(round(c, 3) + 0.0 for c in p) for p in fly_over_arc(
    ...     EllipseArray([]), (0.0, 0.0), 0.0, (-5.0, 2.0), 1.0, True, None)]
    [(0.707, 0.293), (1.0, 1.0), (0.707, 1.707), (0.0, 2.0)]
    """
    fine = turn_arc_points(start, heading_rad, target, radius_m, left, step_rad=CHECK_STEP_RAD)
    if fine is None or not _clear(exact, [start, *fine, target], bounds_m):
        return None
    arc = turn_arc_points(start, heading_rad, target, radius_m, left)
    if arc is None or not _clear(exact, [start, *arc, target], bounds_m):
        return None  # the coarse arc's chords cut inside the checked circle
    return arc


def _fillet(exact: EllipseArray, prev: Point, w: Point, nxt: Point, radius_m: float,
            bounds_m: Bounds | None) -> list[Point] | None:
    """The turn at ``w`` anticipated: ``[T1, arc..., T2]`` on the circle of ``radius_m``
    tangent to both legs, when it fits on them and is clear (None otherwise)."""
    h_in = _course(prev, w)
    turn = _turn_rad(h_in, w, nxt)
    d = radius_m * math.tan(turn / 2.0)
    if not (math.isfinite(d) and d < math.dist(prev, w) and d < math.dist(w, nxt)):
        return None
    left = _left_of(h_in, w, nxt)
    t1 = (w[0] - d * math.cos(h_in), w[1] - d * math.sin(h_in))
    arc = turn_arc_points(t1, h_in, nxt, radius_m, left)
    fine = turn_arc_points(t1, h_in, nxt, radius_m, left, step_rad=CHECK_STEP_RAD)
    if arc is None or fine is None or not (_clear(exact, [prev, t1, *fine, nxt], bounds_m)
                                           and _clear(exact, [prev, t1, *arc, nxt], bounds_m)):
        return None
    return [t1, *arc]


def flyable_turns(
    route_m: FloatArray | Sequence[Point],
    obstacles: Sequence[Ellipse],
    *,
    turn_radius_m: float,
    heading_rad: float | None = None,
    bounds_m: Bounds | None = None,
    min_turn_rad: float = MIN_CHECKED_TURN_RAD,
    max_free_turn_rad: float = MAX_FREE_TURN_RAD,
    fillet_factor: float = FILLET_FACTOR,
) -> FlyableTurns:
    """Check and, where needed, change the sharp turns of ``route_m`` (module notes).

    ``obstacles`` are the inflated ellipses the route was planned against; ``heading_rad``
    (radians from +x, counter-clockwise) is the vehicle's course at ``route_m[0]``, None to
    leave the first waypoint's turn alone.

    A reversal beside an obstacle: the short (right) side of the turn at (10, 0) runs into
    the obstacle below, so the turn is flown as arc points round the left:

    >>> from mission.geometry import Ellipse
    >>> t = flyable_turns([(0.0, 0.0), (10.0, 0.0), (0.0, -0.5)],
    ...                   [Ellipse(8.0, -3.0, 2.0, 1.5)], turn_radius_m=2.0)
    >>> t.looped, t.blocked, len(t.route_m), bool(t.route_m[1:-1, 1].max() > 3.0)
    (1, 0, 8, True)

    A right-angle turn at a tangent point, the obstacle beyond the corner: the fly-over
    turn would overshoot into it, so the turn starts before the waypoint:

    >>> t = flyable_turns([(0.0, 10.0), (0.0, 0.0), (10.0, 0.0)],
    ...                   [Ellipse(0.0, -3.0, 2.0, 2.0)], turn_radius_m=2.0)
    >>> t.filleted, t.source[0], t.source[-1], bool(t.route_m[:, 1].min() > -1e-9)
    (1, 0, 2, True)
    """
    pts = [(float(p[0]), float(p[1])) for p in np.asarray(route_m, dtype=float).reshape(-1, 2)]
    src = list(range(len(pts)))
    if turn_radius_m <= 0.0 or len(pts) < 2:
        return FlyableTurns(np.array(pts, dtype=float).reshape(-1, 2), tuple(src))
    exact = EllipseArray(obstacles)
    filleted = looped = blocked = 0
    first = 0 if heading_rad is not None and math.isfinite(heading_rad) else 1
    i = first
    while i < len(pts) - 1:
        w, nxt = pts[i], pts[i + 1]
        h_in = heading_rad if i == 0 and heading_rad is not None else _course(pts[i - 1], w)
        if _flyable(exact, w, h_in, nxt, turn_radius_m, bounds_m, min_turn_rad,
                    max_free_turn_rad):
            i += 1  # the autopilot's own turn: between the fillet and the fly-over
            continue
        short_left = _left_of(h_in, w, nxt)
        fillet = None if i == 0 else _fillet(exact, pts[i - 1], w, nxt,
                                             fillet_factor * turn_radius_m, bounds_m)
        if fillet is not None and i - 1 >= first:
            # the fillet shortens the previous leg: the turn before it must still be flyable
            prev_h = heading_rad if i - 1 == 0 and heading_rad is not None else \
                _course(pts[i - 2], pts[i - 1])
            if not _flyable(exact, pts[i - 1], prev_h, fillet[0], turn_radius_m, bounds_m,
                            min_turn_rad, max_free_turn_rad):
                fillet = None
        if fillet is not None:
            pts[i:i + 1] = fillet
            src[i:i + 1] = [-1] * (len(fillet) - 1) + [src[i]]
            filleted += 1
            i += len(fillet) - 1  # on from the fillet's end, which faces ``nxt``
            continue
        for left in (short_left, not short_left):
            arc = fly_over_arc(exact, w, h_in, nxt, turn_radius_m, left, bounds_m)
            if arc is not None:
                pts[i + 1:i + 1] = arc
                src[i + 1:i + 1] = [-1] * len(arc)
                looped += 1
                i += len(arc)  # on from the arc's exit, which faces ``nxt``
                break
        else:
            blocked += 1
            i += 1
    return FlyableTurns(np.array(pts, dtype=float), tuple(src), filleted, looped, blocked)
