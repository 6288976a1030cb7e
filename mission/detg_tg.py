"""DETG-TG: the dynamic elliptic tangent graph method with target guidance (paper IV.B).

Two conditions, one module, both built on SETG-TG's machinery (:mod:`mission.setg_tg`):

**Pop-up obstacles (Fig. 4)** — :func:`replan`. The vehicle flies a route; obstacles it
senses are added to the known set. When one collides with the *remaining* route, only the
conflicting sub-path is replanned: from the last point before the conflict (the vehicle's
position when its current leg is the one that conflicts, else the last waypoint before the
conflicting leg) to the first waypoint after it that lies outside every known obstacle.
The sub-path is planned with SETG-TG (:func:`mission.setg_tg.plan`) and, if SETG-TG
cycles or dead-ends, with the complete planner (:mod:`mission.optimal`), exactly like
:func:`mission.planner.plan_route`. Further conflicts later on the route are handled the
same way, one after another. The new remaining route is verified against eq. (2) for every
obstacle known at that moment (and the bounds) before it is returned.

**Completely unknown world (Fig. 5, Algorithm 2)** — :class:`UnknownWorldPlanner`. Only
start and goal are known. Each call of :meth:`UnknownWorldPlanner.next_waypoints` is one
pass of Algorithm 2's loop from ``O = Pa[-1]``: the obstacles sensed at ``O`` are added
(lines 3-4), then ``OD`` (``D = Ca[-1]``) is tested against the known obstacles; if it is
free, the vehicle flies along it at most the limited flight distance ``l`` (lines 7-10); if
not, the two sub-paths of the first-collided obstacle and SETG-TG's four rules (with ``Ba``)
give a waypoint ``T`` that goes to ``Ca`` (line 13) and the loop goes on. A call returns as
soon as ``Pa`` has grown by the requested number of legs (or the goal is reached).

Decisions for what the paper leaves open:

* **Sensing** is :func:`mission.sensing.sensed_mask`: an obstacle is sensed when its *real*
  outline is within ``R`` of the position. The planner itself never senses; callers pass
  the obstacles known at that moment (the offline simulation senses at each waypoint ``O``
  as in the paper; the in-flight loop senses at every position the vehicle reports). The
  planner keeps the union of everything it was given.
* **Candidates made stale by new obstacles.** A candidate waypoint in ``Ca`` (other than
  the goal) that falls inside a newly known obstacle is dropped before planning.
* **Dead end, cycle or iteration cap** in a pass: the complete planner is run from ``O`` to
  the goal over the known obstacles and its waypoints replace ``Ca``; Algorithm 2 then
  flies along them (still limited to ``l``, still re-checked as obstacles appear). The step
  says ``planner="optimal (fallback: <reason>)"``.
* **Re-anchoring.** A position that differs from ``Pa[-1]`` (the in-flight loop replanning
  from where the vehicle really is) is appended to ``Pa`` and Algorithm 2 starts again
  from it: ``Ca`` goes back to the goal alone and the rules pick the tangents anew. (Kept
  candidates were chosen from the old origin; a vehicle re-anchored beyond one was sent
  back to it — a reversal next to an obstacle.)
* **Lookahead.** ``legs=2`` returns the next two legs computed with the obstacles known now.
  With ``R >= 2 l`` this loses nothing: an obstacle that meets a leg starting at ``T_k`` is
  within ``l`` of ``T_k``, hence within ``2 l <= R`` of every point of the leg that ends
  at ``T_k``, so it is sensed before the vehicle gets to ``T_k``.
* **Every leg is verified** against the obstacles known when it is returned.

**Rejoin choice (ours; on by default here, not yet in flight; issue 14).** The paper
rejoins the old route at the first waypoint after the conflict outside every known
obstacle. That waypoint is often a tangent point of a known obstacle on the far side of the
pop-up, so the vehicle goes round the pop-up and back to it (tuning world C28 seed 0:
166 km to the goal where 103 km were enough). :func:`replan` also tries the later waypoints
from which the rest of the route is clear (the goal always is one), and, for a first
conflict beyond the current leg, a sub-path from the vehicle itself; the shortest sub-path
plus rest of the route wins (at most :data:`REJOIN_CANDIDATES` sub-paths per start, pruned
by the straight-line bound). ``rejoin_choice=False`` is the paper's rule.

**Detour guard.** SETG-TG's rules can send a sub-path round the far side of a cluster (the
paper's Fig. 8(e) remarks on tortuous paths). With ``detour_limit`` such a sub-path is
replaced by the complete planner's when it is longer than ``detour_limit`` times that one,
at the price of one complete-planner run per sub-path tried. With the rejoin choice it is
:data:`DEFAULT_DETOUR_LIMIT`, 1.05: within 5 % SETG-TG's tangent route is kept (at 1.0 the
complete planner's near-equal route, which follows the inflated outline along its arcs,
replaced it on the default pop-up world and the stub flight ended in an obstacle after two
holds). ``companion fly`` keeps the paper's rejoin rule and ``--detour-limit`` 1.3
(:data:`FLIGHT_REJOIN_CHOICE`, :data:`FLIGHT_DETOUR_LIMIT`). On the tuning family's
pop-up worlds (C27-C29, seeds 6-19) flown length / optimum went from median 1.085, max
1.751 (the paper's rules) to 1.022, max 1.101 with the rejoin choice and this guard
(``python -m bench.popup_compare``; docs/benchmarks.md has the held-out family).

**Heading (fixed-wing, minimum turn radius ``r``)** — :func:`replan` takes the vehicle's
course ``heading_rad`` (radians from +x/east, counter-clockwise). When the leg the vehicle
is flying is replaced (the conflict starts at the vehicle):

1. *Lead point.* With ``lead_m > 0`` the new sub-path starts at ``A = position + lead_m *
   (cos h, sin h)`` — where the vehicle will be, flying on, when the new mission takes
   effect (the in-flight loop passes ground speed x expected latency + a margin). ``A`` is
   the first new waypoint, so the vehicle is never sent back to a point it already passed.
   Skipped (plan from the position) when ``position -> A`` is not free or ``A`` is outside
   the bounds.
2. *Departure turn.* With ``turn_radius_m > 0``, when the first planned leg from ``A`` turns
   more than :data:`TURN_ARC_MIN_RAD` (90 deg) away from the heading, the turn is made
   explicit: waypoints on the circle of radius ``r`` tangent to the heading at ``A``, on the
   side of the target (the other side if the target is inside that circle or the arc is
   blocked), every at most 45 deg, up to the point where the vehicle faces its next
   waypoint (a Dubins circle-then-straight start). The sub-path is re-planned from that
   exit point if the straight part is blocked. The arc is verified like every other leg.
   If neither side's turn is free the plain route is returned and ``heading_note`` says so.
   Smaller turns are left to the autopilot's own turn (the deviation is at most
   ``r (1/cos(dh/2) - 1)``, a fraction of ``r``, well inside ``r_safe`` on the shipped
   worlds).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from mission.geometry import (
    Ellipse,
    EllipseArray,
    FloatArray,
    Point,
    path_length_m,
    wrap_angle_rad,
)
from mission.result import PlanResult
from mission.setg_tg import (
    MAX_ITER_BASE,
    MAX_ITER_PER_OBSTACLE,
    Bounds,
    choose_side,
    endpoint_problem,
    planning_pad_m,
    side_candidate,
    verify_route,
)

__all__ = [
    "ARC_STEP_RAD",
    "DEFAULT_DETOUR_LIMIT",
    "FLIGHT_DECISION_SEARCH",
    "FLIGHT_DETOUR_LIMIT",
    "FLIGHT_REJOIN_CHOICE",
    "REJOIN_CANDIDATES",
    "TURN_ARC_MIN_RAD",
    "Replan",
    "ReplanStatus",
    "Step",
    "StepStatus",
    "UnknownWorldPlanner",
    "departure_turn",
    "first_conflict",
    "hold_point",
    "hold_return",
    "replan",
    "turn_arc_points",
]

#: Turns from the heading larger than this are flown as explicit arc waypoints.
TURN_ARC_MIN_RAD = math.pi / 2
#: Largest angular step between two arc waypoints.
ARC_STEP_RAD = math.pi / 4
_SAME_POINT_M = 1e-6
#: At most this many sub-paths are planned to choose where a replanned sub-path rejoins.
REJOIN_CANDIDATES = 2
#: The detour limit that goes with the rejoin choice (:func:`replan`): a SETG-TG sub-path
#: longer than this times the complete planner's is replaced by that one.
DEFAULT_DETOUR_LIMIT = 1.05
#: What ``companion fly`` uses in flight: the paper's rejoin rule and the 1.3 guard. The
#: rejoin choice with the 1.05 guard is shorter, but over 920 seeded simulated pop-up and
#: enclosed flights it had one real-obstacle entry the old rules do not have (flight 674,
#: 55 m; not yet understood), so flight keeps the old rules until it is.
FLIGHT_REJOIN_CHOICE = False
FLIGHT_DETOUR_LIMIT = 1.3
#: Whether ``companion fly``'s first route runs SETG-TG's decision search
#: (:mod:`mission.setg_tg`). Not yet: over the 1,200 tuning flights of ``bench.sim_flights``
#: the pop-up fixed wings reached the goal less often with it (docs/benchmarks.md). DETG-TG's
#: sub-paths (:func:`replan`) always take SETG-TG's first pass.
FLIGHT_DECISION_SEARCH = False


def _as_points(route: FloatArray | Sequence[Point]) -> list[Point]:
    arr = np.asarray(route, dtype=float).reshape(-1, 2)
    return [(float(x), float(y)) for x, y in arr]


def _readonly(points: Sequence[Point]) -> FloatArray:
    arr = np.array(points, dtype=float).reshape(-1, 2)
    arr.setflags(write=False)
    return arr


def _in_bounds(p: Point, bounds_m: Bounds | None) -> bool:
    return bounds_m is None or (bounds_m[0] <= p[0] <= bounds_m[2]
                                and bounds_m[1] <= p[1] <= bounds_m[3])


def _plan_sub(o: Point, d: Point, obstacles: Sequence[Ellipse],
              bounds_m: Bounds | None, detour_limit: float | None = None) -> PlanResult:
    from mission import optimal
    from mission.planner import plan_route

    sub = plan_route(o, d, obstacles, bounds_m=bounds_m, search=False)
    if detour_limit is None or not sub.ok or sub.planner != "setg-tg":
        return sub
    best = optimal.plan(o, d, obstacles, bounds_m=bounds_m)
    if best.ok and sub.length_m > detour_limit * best.length_m:
        ratio = sub.length_m / best.length_m
        return optimal.as_fallback(best, reason=f"SETG-TG sub-path {ratio:.2f}x the optimum",
                                   iterations=sub.iterations)
    return sub


def _sub_origin(path: Sequence[Point], orig: Sequence[int], i: int, *,
                heading_rad: float | None, lead_m: float, exact: EllipseArray,
                bounds_m: Bounds | None) -> tuple[list[Point], list[int], Point, str]:
    """Where a sub-path replanned from ``path[i]`` starts: (the kept prefix, its indices in
    the old polyline, the sub-path's origin, a note). From the vehicle (``i == 0``) with a
    heading and ``lead_m > 0`` the origin is the lead point, when the way to it is free."""
    pos = path[0]
    if i == 0 and heading_rad is not None and lead_m > 0.0:
        lead = (pos[0] + lead_m * math.cos(heading_rad), pos[1] + lead_m * math.sin(heading_rad))
        if (_in_bounds(lead, bounds_m) and exact.first_hit(pos, lead) < 0
                and not exact.containing(*lead).any()):
            return [pos], [0], lead, f"lead point {lead_m:.0f} m ahead"
    return list(path[:i]), list(orig[:i]), path[i], ""


def _best_rejoin(origin: Point, path: Sequence[Point], first_free: int, exact: EllipseArray,
                 obstacles: Sequence[Ellipse], bounds_m: Bounds | None,
                 detour_limit: float | None, choose: bool
                 ) -> tuple[float, int, PlanResult] | str:
    """Where the replanned sub-path from ``origin`` rejoins ``path``, and the sub-path.

    The paper rejoins at the first waypoint after the conflict that lies outside every
    known obstacle (``first_free``). With ``choose``, every later waypoint outside the
    obstacles from which the rest of the route is clear (the goal always) is a candidate
    too, and the one with the shortest
    sub-path plus rest of the route wins: a pop-up met on a leg that ends at a tangent
    point of a known obstacle otherwise makes the vehicle go round the pop-up *and* back
    to that tangent point (C28 seed 0: 166 km to the goal where 103 km were enough).
    Candidates are tried in the order of their lower bound (straight line plus the rest),
    and the search stops when that bound reaches the best cost found, or after
    :data:`REJOIN_CANDIDATES` sub-path plans. Returns (sub-path plus rest of the route in
    m, the rejoin index, the sub-path), or a message when no sub-path is found.
    """
    pts = np.asarray(path, dtype=float)
    tail = np.concatenate([np.cumsum(np.hypot(*np.diff(pts[::-1], axis=0).T))[::-1], [0.0]])
    cands = [first_free]
    if choose:
        hits = exact.segments_hit_matrix(pts[:-1], pts[1:]).any(axis=1).astype(int)
        clear_after = [*(int(n) == 0 for n in np.cumsum(hits[::-1])[::-1]), True]
        cands += [k for k in range(first_free + 1, len(path))
                  if clear_after[k] and (k == len(path) - 1
                                         or not bool(exact.containing(*path[k]).any()))]
    bound = {k: math.dist(origin, path[k]) + float(tail[k]) for k in cands}
    order = sorted(cands, key=lambda k: bound[k])
    best: tuple[float, int, PlanResult] | None = None
    first_message = ""
    for n, k in enumerate(order):
        if best is not None and (bound[k] >= best[0] or n >= REJOIN_CANDIDATES):
            break
        sub = _plan_sub(origin, path[k], obstacles, bounds_m, detour_limit)
        if not sub.ok:
            first_message = first_message or (
                f"no path from ({origin[0]:g}, {origin[1]:g}) to ({path[k][0]:g}, "
                f"{path[k][1]:g}): {sub.message}")
            continue
        cost = sub.length_m + float(tail[k])
        if best is None or cost < best[0]:
            best = (cost, k, sub)
    if best is None:
        return first_message
    return best


def hold_point(route_m: FloatArray | Sequence[Point], obstacles: Sequence[Ellipse], *,
               radius_m: float, bounds_m: Bounds | None = None,
               step_m: float | None = None) -> Point | None:
    """Where a vehicle that circles with ``radius_m`` can hold at the end of ``route_m``.

    The last point itself when the disc of ``1.1 radius_m`` round it is clear of every
    (inflated) obstacle and inside the bounds; otherwise the first such point found going
    back along the route's legs (every ``step_m``, default ``radius_m / 4``). None when
    there is no such point on the route. A tangent waypoint lies on an obstacle's inflated
    outline, so a loiter right there would circle into it. The vehicle reaches a point
    back on the route by the route itself (:func:`hold_return`), never by a straight
    line from the route's end: that chord is not verified.

    >>> from mission.geometry import Ellipse
    >>> hold_point([(0.0, 0.0), (10.0, 0.0)], [Ellipse(10.0, 1.5, 1.0, 1.0)], radius_m=1.0)
    (8.5, 0.0)
    """
    back = hold_return(route_m, obstacles, radius_m=radius_m, bounds_m=bounds_m,
                       step_m=step_m)
    if back is None:
        return None
    return back[-1] if back else _as_points(route_m)[-1]


def hold_return(route_m: FloatArray | Sequence[Point], obstacles: Sequence[Ellipse], *,
                radius_m: float, bounds_m: Bounds | None = None,
                step_m: float | None = None) -> list[Point] | None:
    """The way from the end of ``route_m`` back along it to :func:`hold_point`: the route's
    vertices passed going back, then the hold point (empty: the route's end is clear to
    hold at; None: no point on the route is). Every leg of it is a leg of the route, so
    it is as clear as the route.

    >>> from mission.geometry import Ellipse
    >>> hold_return([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], [Ellipse(10.0, 5.0, 3.0, 6.5)],
    ...             radius_m=1.0)
    [(10.0, 0.0), (6.75, 0.0)]
    """
    pts = _as_points(route_m)
    if not pts:
        return None
    from mission.sensing import distance_to_ellipses

    need = 1.1 * radius_m
    arr = EllipseArray(obstacles)
    step = step_m if step_m is not None else max(radius_m / 4.0, 1e-9)

    def clear(p: Point) -> bool:
        if bounds_m is not None and not (bounds_m[0] + need <= p[0] <= bounds_m[2] - need
                                         and bounds_m[1] + need <= p[1] <= bounds_m[3] - need):
            return False
        return len(arr) == 0 or float(distance_to_ellipses(arr, p).min()) >= need

    if clear(pts[-1]):
        return []
    for i in range(len(pts) - 1, 0, -1):
        a, b = pts[i], pts[i - 1]
        length = math.dist(a, b)
        n = max(1, math.ceil(length / step))
        for k in range(1, n + 1):
            t = k / n
            p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            if clear(p):
                passed = pts[i:len(pts) - 1][::-1]  # the vertices between the end and p
                return [*passed, p]
    return None


def first_conflict(exact: EllipseArray, path: Sequence[Point]) -> int:
    """Index ``i`` of the first segment ``path[i] -> path[i+1]`` that enters an obstacle, or -1.

    >>> from mission.geometry import Ellipse
    >>> first_conflict(EllipseArray([Ellipse(5, 1, 1, 1)]), [(0, 0), (5, -3), (5, 3)])
    1
    """
    if len(path) < 2 or len(exact) == 0:
        return -1
    pts = np.asarray(path, dtype=float)
    hits = exact.segments_hit_matrix(pts[:-1], pts[1:]).any(axis=1)
    idx = np.flatnonzero(hits)
    return int(idx[0]) if len(idx) else -1


# ---------------------------------------------------------------------------------------
# Pop-up obstacles
# ---------------------------------------------------------------------------------------
class ReplanStatus(Enum):
    """Outcome of :func:`replan`."""

    UNCHANGED = "unchanged"  # the remaining route is still collision-free
    REPLANNED = "replanned"
    NO_PATH = "no_path"


@dataclass(frozen=True, eq=False)
class Replan:
    """The new remaining route after a pop-up obstacle, or why there is none.

    ``route_m`` has shape (n, 2): the vehicle's position first, the goal last, read-only;
    empty when ``status`` is NO_PATH. ``replaced`` lists the spans ``(i, j)`` of the old
    polyline ``[position, *remaining]`` that were replanned (``i`` the point before the
    conflict, ``j`` the first waypoint after it), in order. ``planner`` names the planner of
    each span. ``heading_note`` says what was done for the vehicle's heading.
    """

    status: ReplanStatus
    route_m: FloatArray
    replaced: tuple[tuple[int, int], ...] = ()
    planner: tuple[str, ...] = ()
    message: str = ""
    heading_note: str = ""

    def __post_init__(self) -> None:
        self.route_m.setflags(write=False)

    @property
    def ok(self) -> bool:
        """True when ``route_m`` is a verified route (changed or not)."""
        return self.status is not ReplanStatus.NO_PATH

    @property
    def length_m(self) -> float:
        """Length of the new remaining route."""
        return path_length_m(self.route_m)


def _no_replan(message: str) -> Replan:
    return Replan(ReplanStatus.NO_PATH, _readonly([]), message=message)


#: a target within this angle of dead ahead, past the start of :func:`turn_arc_points`'
#: sweep by rounding, needs no turn
_AHEAD_RAD = 1e-9


def turn_arc_points(start: Point, heading_rad: float, target: Point, radius_m: float,
                    left: bool, *, step_rad: float = ARC_STEP_RAD) -> list[Point] | None:
    """Waypoints of a turn of ``radius_m`` from ``start`` (course ``heading_rad``) until the
    vehicle faces ``target``: the arc's intermediate points, at most ``step_rad`` apart, and
    its exit point (``start`` excluded). None when ``target`` is inside that turning circle.

    >>> [tuple(round(c, 6) + 0.0 for c in p) for p in turn_arc_points(
    ...     (0.0, 0.0), 0.0, (-5.0, 2.0), 1.0, True, step_rad=math.pi / 2)]
    [(1.0, 1.0), (0.0, 2.0)]
    """
    sgn = 1.0 if left else -1.0
    hx, hy = math.cos(heading_rad), math.sin(heading_rad)
    cx, cy = start[0] - sgn * hy * radius_m, start[1] + sgn * hx * radius_m
    wx, wy = target[0] - cx, target[1] - cy
    dist = math.hypot(wx, wy)
    if dist <= radius_m * (1.0 + 1e-9):
        return None
    beta = math.acos(radius_m / dist)
    phi_exit = math.atan2(wy, wx) - sgn * beta
    phi0 = math.atan2(start[1] - cy, start[0] - cx)
    sweep = (sgn * (phi_exit - phi0)) % (2.0 * math.pi)
    if sweep > 2.0 * math.pi - _AHEAD_RAD:
        # the target dead ahead, its exit angle a rounding error behind the start: no
        # turn, not a whole circle (a plane flying straight along its leg was predicted
        # to orbit once, into an obstacle beside the leg, at every other position report)
        sweep = 0.0
    n = max(1, math.ceil(sweep / step_rad - 1e-9))
    return [(cx + radius_m * math.cos(phi0 + sgn * sweep * i / n),
             cy + radius_m * math.sin(phi0 + sgn * sweep * i / n)) for i in range(1, n + 1)]


def _turn_angle(heading_rad: float, p: Point, q: Point) -> float:
    ang = math.atan2(q[1] - p[1], q[0] - p[0]) - heading_rad
    return abs(wrap_angle_rad(ang))


def departure_turn(
    route_m: FloatArray | Sequence[Point],
    heading_rad: float,
    obstacles: Sequence[Ellipse],
    *,
    turn_radius_m: float,
    bounds_m: Bounds | None = None,
    min_turn_rad: float = TURN_ARC_MIN_RAD,
) -> tuple[FloatArray, str]:
    """Make the first turn of ``route_m`` explicit for a vehicle with course ``heading_rad``
    at ``route_m[0]`` (module notes, "Departure turn").

    Returns the new route (verified; ``route_m`` itself when nothing is needed or possible)
    and a note saying what was done.

    >>> r, note = departure_turn([(0.0, 0.0), (-10.0, 0.0)], 0.0, [], turn_radius_m=1.0)
    >>> note, len(r), bool(r[-1][0] == -10.0)
    ('turn arc left, 5 points', 7, True)
    """
    pts = _as_points(route_m)
    if len(pts) < 2 or turn_radius_m <= 0.0 or not math.isfinite(heading_rad):
        return _readonly(pts), ""
    if _turn_angle(heading_rad, pts[0], pts[1]) <= min_turn_rad:
        return _readonly(pts), ""
    exact = EllipseArray(obstacles)
    cross = math.cos(heading_rad) * (pts[1][1] - pts[0][1]) - math.sin(heading_rad) * (
        pts[1][0] - pts[0][0])
    prefer_left = cross >= 0.0
    for left in (prefer_left, not prefer_left):
        arc = turn_arc_points(pts[0], heading_rad, pts[1], turn_radius_m, left)
        if arc is None:
            continue
        head = [pts[0], *arc]
        if not verify_route(exact, np.array(head), bounds_m):
            continue
        exit_pt = arc[-1]
        rest = pts[1:]
        if exact.first_hit(exit_pt, rest[0]) >= 0:
            sub = _plan_sub(exit_pt, rest[0], obstacles, bounds_m)
            if not sub.ok:
                continue
            rest = [*_as_points(sub.waypoints_m)[1:], *rest[1:]]
        cand = [*head, *rest]
        if verify_route(exact, np.array(cand), bounds_m):
            side = "left" if left else "right"
            return _readonly(cand), f"turn arc {side}, {len(arc)} points"
    return _readonly(pts), "turn arc not possible (blocked); the autopilot turns on its own"


def replan(
    position_m: Point,
    remaining_m: FloatArray | Sequence[Point],
    obstacles: Sequence[Ellipse],
    *,
    bounds_m: Bounds | None = None,
    heading_rad: float | None = None,
    turn_radius_m: float = 0.0,
    lead_m: float = 0.0,
    detour_limit: float | None = None,
    rejoin_choice: bool = True,
) -> Replan:
    """Replan only the conflicting sub-paths of the remaining route (pop-up case, Fig. 4).

    ``remaining_m`` (shape (n, 2)) are the waypoints still to fly, goal last; a first row
    equal to ``position_m`` is allowed. ``obstacles`` are every *inflated* obstacle known now.
    See the module notes for ``heading_rad``, ``turn_radius_m`` and ``lead_m``. With
    ``detour_limit`` (off by default: pure DETG-TG) a SETG-TG sub-path longer than
    ``detour_limit`` times the complete planner's optimum for the same sub-path is replaced
    by that optimum (``planner`` says so).

    >>> from mission.geometry import Ellipse
    >>> r = replan((0.0, 0.0), [(10.0, 0.0)], [Ellipse(5.0, 0.0, 2.0, 1.0)])
    >>> r.status.value, r.replaced, len(r.route_m)
    ('replanned', ((0, 1),), 3)
    >>> replan((0.0, 0.0), [(10.0, 0.0)], []).status.value
    'unchanged'
    """
    pos = (float(position_m[0]), float(position_m[1]))
    rem = _as_points(remaining_m)
    if rem and math.dist(rem[0], pos) <= _SAME_POINT_M:
        rem = rem[1:]
    if not rem:
        return _no_replan("the remaining route is empty")
    path = [pos, *rem]
    exact = EllipseArray(obstacles)
    inside = np.flatnonzero(exact.containing(*pos)) if len(exact) else np.zeros(0, np.intp)
    if len(inside):
        return _no_replan(f"the vehicle at ({pos[0]:g}, {pos[1]:g}) is inside inflated "
                          f"obstacle {int(inside[0])}")
    if bool(exact.containing(*path[-1]).any()) if len(exact) else False:
        k = int(np.flatnonzero(exact.containing(*path[-1]))[0])
        return _no_replan(f"the goal ({path[-1][0]:g}, {path[-1][1]:g}) is inside inflated "
                          f"obstacle {k}")

    replaced: list[tuple[int, int]] = []
    planners: list[str] = []
    note = ""
    orig = list(range(len(path)))  # index in the old polyline, -1 for new points
    changed_first_leg = False
    i = first_conflict(exact, path)
    guard = 0
    while i >= 0:
        guard += 1
        if guard > len(orig) + len(obstacles) + 4:
            return _no_replan("replanning did not converge")
        j = i + 1
        while j < len(path) - 1 and bool(exact.containing(*path[j]).any()):
            j += 1
        # The paper replans from the point before the conflict; with rejoin_choice a
        # first conflict further on is also replanned from the vehicle (one sub-path that
        # leaves the route at once can be shorter than flying on to the next waypoint).
        starts = [i, 0] if rejoin_choice and i > 0 and not replaced else [i]
        best: tuple[float, int, list[Point], list[int], str, int, PlanResult] | None = None
        message = ""
        for s_i in starts:
            prefix, prefix_orig, origin, lead_note = _sub_origin(
                path, orig, s_i, heading_rad=heading_rad, lead_m=lead_m, exact=exact,
                bounds_m=bounds_m)
            found = _best_rejoin(origin, path, j, exact, obstacles, bounds_m, detour_limit,
                                 rejoin_choice)
            if isinstance(found, str):
                message = message or found
                continue
            cost = path_length_m(np.array([*prefix, origin])) + found[0]
            if best is None or cost < best[0]:
                best = (cost, s_i, prefix, prefix_orig, lead_note, found[1], found[2])
        if best is None:
            return _no_replan(message)
        _, i, prefix, prefix_orig, lead_note, j, sub = best
        note = lead_note or note
        new_sub = _as_points(sub.waypoints_m)
        replaced.append((max(orig[i], 0), orig[j]))
        planners.append(sub.planner)
        changed_first_leg = changed_first_leg or i == 0
        start_next = len(prefix) + len(new_sub) - 1
        orig = [*prefix_orig, *([-1] * (len(new_sub) - 1)), *orig[j:]]
        path = [*prefix, *new_sub[:-1], *path[j:]]
        rest = first_conflict(exact, path[start_next:])
        i = -1 if rest < 0 else start_next + rest

    if not replaced:
        return Replan(ReplanStatus.UNCHANGED, _readonly(path))
    if changed_first_leg and heading_rad is not None and turn_radius_m > 0.0:
        k = 1 if note else 0  # the turn happens at the lead point when there is one
        head, turned = path[:k], path[k:]
        new_tail, turn_note = departure_turn(turned, heading_rad, obstacles,
                                             turn_radius_m=turn_radius_m, bounds_m=bounds_m)
        path = [*head, *_as_points(new_tail)]
        if turn_note:
            note = f"{note}; {turn_note}" if note else turn_note
    route = np.array(path, dtype=float)
    if not verify_route(exact, route, None) or not all(_in_bounds(p, bounds_m) for p in path[1:]):
        return _no_replan("the replanned route failed verification against eq. (2)")
    return Replan(ReplanStatus.REPLANNED, _readonly(path), tuple(replaced), tuple(planners),
                  heading_note=note)


# ---------------------------------------------------------------------------------------
# Completely unknown world (Algorithm 2)
# ---------------------------------------------------------------------------------------
class StepStatus(Enum):
    """Outcome of one :meth:`UnknownWorldPlanner.next_waypoints` call."""

    OK = "ok"  # new legs, goal not reached yet
    GOAL = "goal"  # the last new waypoint is the goal
    NO_PATH = "no_path"


@dataclass(frozen=True, eq=False)
class Step:
    """The legs added by one call: ``waypoints_m`` (shape (m, 2), read-only) are the new
    points of ``Pa``, in order, each leg at most ``leg_limit_m`` long and verified against
    the obstacles known at the call."""

    status: StepStatus
    waypoints_m: FloatArray
    planner: str = "detg-tg"
    iterations: int = 0
    message: str = ""
    known: int = 0

    def __post_init__(self) -> None:
        self.waypoints_m.setflags(write=False)

    @property
    def ok(self) -> bool:
        """True unless planning failed."""
        return self.status is not StepStatus.NO_PATH


@dataclass
class _State:
    pa: list[Point]
    ca: list[Point]
    ba: list[int] = field(default_factory=list)
    seen: set[tuple[Point, Point, int]] = field(default_factory=set)
    fallbacks: int = 0


class UnknownWorldPlanner:
    """Algorithm 2: step-by-step planning from start to goal over the obstacles sensed so far.

    ``leg_limit_m`` is the limited flight distance ``l``; obstacles are *inflated* ellipses.
    Use it the same way offline and in flight: call :meth:`next_waypoints` with the point
    the next legs start from and the obstacles known at that moment.

    >>> from mission.geometry import Ellipse
    >>> p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=4.0)
    >>> p.next_waypoints((0.0, 0.0), []).waypoints_m.tolist()
    [[4.0, 0.0]]
    >>> s = p.next_waypoints((4.0, 0.0), [Ellipse(7.0, 0.0, 1.0, 1.0)])
    >>> s.status.value, len(s.waypoints_m)
    ('ok', 1)
    """

    def __init__(self, start_m: Point, goal_m: Point, *, leg_limit_m: float,
                 bounds_m: Bounds | None = None, max_iterations: int | None = None) -> None:
        if not (leg_limit_m > 0.0):
            raise ValueError(f"leg_limit_m must be > 0, got {leg_limit_m!r}")
        self._start = (float(start_m[0]), float(start_m[1]))
        self._goal = (float(goal_m[0]), float(goal_m[1]))
        self._leg = float(leg_limit_m)
        self._bounds = bounds_m
        self._max_iter = max_iterations
        self._known: list[Ellipse] = []
        self._known_set: set[Ellipse] = set()
        self._st = _State(pa=[self._start], ca=[self._goal])
        self._pad = planning_pad_m(self._start, self._goal, [], bounds_m)

    # -- read-only views ----------------------------------------------------------------
    @property
    def route_m(self) -> FloatArray:
        """``Pa``: every waypoint so far, start first, shape (n, 2)."""
        return _readonly(self._st.pa)

    @property
    def candidates_m(self) -> FloatArray:
        """``Ca``: candidate waypoints, goal first (bottom of the stack), shape (m, 2)."""
        return _readonly(self._st.ca)

    @property
    def known(self) -> tuple[Ellipse, ...]:
        """Every obstacle the planner has been given, in the order it learnt them."""
        return tuple(self._known)

    @property
    def done(self) -> bool:
        """True once ``Pa`` reached the goal."""
        return not self._st.ca

    # -- planning -------------------------------------------------------------------------
    def learn(self, obstacles: Sequence[Ellipse]) -> int:
        """Add obstacles to the known set (duplicates ignored); returns how many were new."""
        new = 0
        for e in obstacles:
            if e not in self._known_set:
                self._known_set.add(e)
                self._known.append(e)
                new += 1
        return new

    def checkpoint(self) -> object:
        """An opaque copy of the planning state (``Pa``, ``Ca``, ``Ba``), for
        :meth:`rollback` when the legs planned after it were never accepted (an upload that
        failed); the known obstacles are not part of it (what was learnt stays learnt)."""
        st = self._st
        return _State(list(st.pa), list(st.ca), list(st.ba), set(st.seen), st.fallbacks)

    def rollback(self, token: object) -> None:
        """Return to the state of :meth:`checkpoint`.

        >>> p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
        >>> cp = p.checkpoint()
        >>> _ = p.next_waypoints((0.0, 0.0), [], legs=2)
        >>> p.rollback(cp); p.route_m.tolist()
        [[0.0, 0.0]]
        """
        if not isinstance(token, _State):
            raise TypeError("rollback needs a token from checkpoint()")
        self._st = _State(list(token.pa), list(token.ca), list(token.ba), set(token.seen),
                          token.fallbacks)

    def discard_unflown(self, n: int) -> int:
        """Drop the last ``n`` points of ``Pa`` (legs returned but never flown, before
        re-anchoring at the vehicle); the start is always kept. Returns how many were
        dropped.

        >>> p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
        >>> _ = p.next_waypoints((0.0, 0.0), [], legs=2)
        >>> p.discard_unflown(1), p.route_m[:, 0].tolist()
        (1, [0.0, 3.0])
        """
        k = max(0, min(int(n), len(self._st.pa) - 1))
        if k:
            del self._st.pa[-k:]
            if not self._st.ca:
                self._st.ca = [self._goal]
            self._st.seen.clear()
        return k

    def next_waypoints(self, position_m: Point, sensed: Sequence[Ellipse] = (), *,
                       legs: int = 1) -> Step:
        """Run Algorithm 2 from ``position_m`` until ``Pa`` has ``legs`` more points.

        ``sensed`` are the obstacles sensed at ``position_m`` (or all known ones; the planner
        keeps the union). See the module notes for re-anchoring and the fallback.
        """
        st = self._st
        self.learn(sensed)
        pos = (float(position_m[0]), float(position_m[1]))
        if not st.ca and (math.dist(pos, st.pa[-1]) <= _SAME_POINT_M
                          or math.dist(pos, self._goal) <= _SAME_POINT_M):
            return Step(StepStatus.GOAL, _readonly([]), known=len(self._known))
        # (re-anchored away from a goal it had reached — a vehicle held short of it — it
        # plans from there again: answering "goal" left real ArduPlane orbiting its hold
        # 600 m short of the goal, every replan an empty route, for 134 s)
        if math.dist(pos, st.pa[-1]) > _SAME_POINT_M:
            st.pa.append(pos)
            st.seen.clear()
            # Candidates were chosen from the old origin and may lie behind the new one
            # (the vehicle flew past them, or is re-anchored ahead of them): Algorithm 2
            # starts again from here, its rules picking the tangents anew.
            st.ca, st.ba = [self._goal], []
        exact = EllipseArray(self._known)
        problem = endpoint_problem(exact, pos, self._goal, None)
        if problem:
            return Step(StepStatus.NO_PATH, _readonly([]), message=problem,
                        known=len(self._known))
        # Candidates that fell inside a newly known obstacle cannot be reached.
        st.ca = [st.ca[0]] + [c for c in st.ca[1:] if not exact.containing(*c).any()]
        # The start, not the current position: with everything known from the start the pad
        # (and so every tangent) is exactly SETG-TG's.
        pad = max(self._pad, planning_pad_m(self._start, self._goal, self._known, self._bounds))
        padded = EllipseArray([e.inflated(pad) for e in self._known])
        cap = self._max_iter if self._max_iter is not None else (
            MAX_ITER_BASE + MAX_ITER_PER_OBSTACLE * len(self._known))
        new: list[Point] = []
        planner = "detg-tg"
        iterations = 0
        since_fallback = 0
        fell_back = False
        # The rules already judged "O -> T free" for the T they chose (Algorithm 1, line 10);
        # reuse that verdict for the next test of the same segment rather than a second,
        # differently rounded predicate, so that with full knowledge DETG-TG is SETG-TG.
        judged_free: tuple[Point, Point] | None = None
        while st.ca and len(new) < legs:
            iterations += 1
            since_fallback += 1
            o, d = st.pa[-1], st.ca[-1]
            if since_fallback > cap:
                k = -2
            elif judged_free == (o, d):
                k = -1
            else:
                k = exact.first_hit(o, d)
            judged_free = None
            reason = ""
            if k == -2:
                reason = f"DETG-TG reached its iteration cap ({cap})"
            elif k < 0:
                if not _in_bounds(d, self._bounds):
                    reason = "candidate outside the bounds"
                else:
                    dist = math.dist(o, d)
                    if dist > self._leg:
                        f = self._leg / dist
                        t = (o[0] + f * (d[0] - o[0]), o[1] + f * (d[1] - o[1]))
                    else:
                        t = st.ca.pop()
                    st.pa.append(t)
                    new.append(t)
                    continue
            else:
                state = (o, d, k)
                if state in st.seen:
                    reason = f"DETG-TG cycles at obstacle {k}"
                else:
                    st.seen.add(state)
                    sides = [side_candidate(exact, padded, k, o, d, side, self._bounds)
                             for side in (0, 1)]
                    cands = [p for p in sides if p is not None]
                    if len(cands) == 2:
                        idx, free = choose_side(exact, o, d, cands, st.ba[-1] if st.ba else None)
                        st.ca.append(cands[idx])
                        if free:
                            judged_free = (o, cands[idx])
                        st.ba.append(k)
                        continue
                    if len(cands) == 1:
                        st.ca.append(cands[0])
                        st.ba.append(k)
                        continue
                    reason = f"DETG-TG dead end at obstacle {k}: both sub-paths infeasible"
            # Fallback: the complete planner from O over the known obstacles (once per call).
            from mission import optimal

            full = optimal.plan(o, self._goal, self._known, bounds_m=self._bounds)
            if fell_back or not full.ok:
                why = full.message if not full.ok else "needed twice in one step"
                return Step(StepStatus.NO_PATH, _readonly(new), planner, iterations,
                            f"{reason}; complete planner: {why}", len(self._known))
            st.ca = list(reversed(_as_points(full.waypoints_m)[1:]))
            st.seen.clear()
            st.fallbacks += 1
            fell_back = True
            since_fallback = 0
            planner = f"optimal (fallback: {reason})"
        legs_pts = [st.pa[-len(new) - 1], *new] if new else []
        if new and not verify_route(exact, np.array(legs_pts), self._bounds):
            return Step(StepStatus.NO_PATH, _readonly([]), planner, iterations,
                        "a new leg failed verification against eq. (2)", len(self._known))
        status = StepStatus.GOAL if not st.ca else StepStatus.OK
        return Step(status, _readonly(new), planner, iterations, known=len(self._known))
