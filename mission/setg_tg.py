"""SETG-TG: the static elliptic tangent graph method with target guidance (Algorithm 1).

The sets of the paper: ``Pa`` holds the determined waypoints (a collision-free polyline from
S), ``Ca`` the candidate waypoints still to be reached (E at the bottom), ``Ba`` the
obstacles avoided so far, in order. Each iteration takes ``O = Pa[-1]`` and ``D = Ca[-1]``;
if ``OD`` is free, D moves to Pa; otherwise the two origin-tangents (from O) and the two
destination-tangents (from D) of the first-collided obstacle give two sub-paths
``O -> F -> D``, one per side of ``OD``, and the four priority rules pick one, in order:

1. the sub-path whose origin-tangent does not hit the last obstacle in ``Ba``;
2. the one whose origin-tangent ``OF`` hits fewer obstacles;
3. the one whose destination-tangent ``FD`` hits fewer obstacles;
4. the shorter one (``|OF| + |FD|``).

A rule decides only when the two sub-paths differ in it; otherwise the next rule is asked.
The chosen waypoint ``T = F`` goes to ``Pa`` if ``OT`` is free, else to ``Ca``; the
first-collided obstacle is appended to ``Ba``.

Cases the paper leaves open, decided here (each has a test; the ones marked *issue 13*
were added when SETG-TG oscillated on worlds it had not been tuned on -- revisited
waypoints, detours of 2-4x -- and each is tested on the tuning-family world it fixes, with
the failure coming back when it is switched off, ``tests/unit/mission/test_setg_tg_unseen.py``;
the module constants below switch them, for those tests and for ablation only):

* **Tangent geometry.** Tangents are drawn to the obstacle grown by a tiny planning pad
  (:data:`PAD_FRACTION` of the world's extent, at least :data:`PAD_MIN_M`), while every
  collision test uses the true inflated ellipse. A route built from tangents therefore
  clears the inflated ellipses strictly, and the analytic verification (eq. 2) holds
  without a tolerance.
* **Parallel or diverging tangents** (the origin- and destination-tangent of a side do not
  meet ahead of both points, which happens when the obstacle wraps more than half-way
  round), or a meeting point farther than :data:`FAR_FACTOR` times ``|OD|`` + the
  obstacle's size: the side's waypoint is where the origin-tangent meets the obstacle's
  support line parallel to ``OD`` on that side. That point always exists ahead of O, lies
  outside the obstacle, and ``OF`` stays tangent; the remaining wrap is done by later
  iterations.
* **Apex clipping** (*issue 13*, :data:`APEX_CLIP`). Where the tangents do meet but their
  intersection lies more than :data:`APEX_CLIP` times farther from ``OD`` than the
  obstacle (cluster) reaches, the waypoint is taken on the origin-tangent at the support
  line, as above: a wide obstacle seen from close by (a U-trap from inside) otherwise
  gives a far-away apex and a triangle round it (C21: 1.22x the optimum, 1.03x with it).
* **A waypoint inside another obstacle** grows a cluster round the first-collided
  obstacle and the sub-path uses the tangents of the cluster's convex hull (up to
  :data:`MAX_CLUSTER` obstacles); **outside the bounds** it makes that sub-path
  infeasible; the other side is taken without consulting the rules. With both sides
  infeasible SETG-TG stops (dead end) and the caller's complete planner takes over.
* **Overlapping obstacles pass as one** (*issue 13*, :data:`GROW_TOUCHING`). The cluster
  also grows with every obstacle that overlaps it (:class:`Touching`) and that the
  sub-path's legs ``O -> F`` or ``F -> D`` run into: a route cannot squeeze between two
  overlapping ellipses, so going round one of them on a side means going round both.
  Without it the route bounces along walls of overlapping circles (E5) and cycles.
* **Candidates follow the origin** (*issue 13*, :data:`REFRESH_CANDIDATES`). A point of
  ``Ca`` is the waypoint round its obstacle on its side, seen from the origin it was
  computed from. When the origin has moved on (waypoints were added to ``Pa`` to reach
  it), the candidate is re-derived from the new origin towards the candidate below it,
  on the same side of the same obstacle -- or dropped, when that obstacle no longer
  blocks the way to the candidate below. A stale candidate otherwise drags the route back
  to a point computed for an origin it has left (the 3.3x detour of P17 seed 3).
* **The obstacle a point was generated round** (*issue 13*). O (D) is usually the apex of
  two tangents to the obstacle it was generated round, so segments from it graze that
  obstacle by construction: rule 1 does not decide when the last obstacle in ``Ba`` is
  O's own (:data:`RULE1_SKIPS_OWNER`), rule 2 does not count O's own obstacle on the
  origin-tangents (:data:`RULE2_SKIPS_OWNER`) and rule 3 not D's own on the
  destination-tangents (:data:`RULE3_SKIPS_OWNER`). Counted, they send the route back the
  way it came (P15 seed 2: 1.80x, 1.00x without).
* **Start or goal close to an obstacle** is fine as long as it is outside the padded
  ellipse; a start or goal inside an inflated obstacle is reported (NO_PATH) with the
  obstacle's index.
* **Loops** (*issue 13*, :data:`REWIND_LOOPS`). When the route comes back within
  :data:`REVISIT_FRACTION` x ``|OD|`` of an earlier waypoint where a side was chosen for
  the same candidate, after walking more than :data:`REVISIT_LOOP` times that distance,
  the rules have looped: ``Pa``, ``Ca`` and ``Ba`` are set back to that decision and the
  other side is taken there, once. A second loop to the same decision stops SETG-TG
  (cycle).
* **Decision search** (*issue 14*, :data:`SEARCH_BUDGET`). The rules choose a side from
  what O sees. In mazes the two sides are often mirror images (rule 4 decides by metres),
  and the wrong one leads into a pocket the route must leave the long way: C23 and C26
  (cups nested round the start) gave 1.18-1.29x the optimum. After the first pass the
  search takes the other side of an earlier decision, runs Algorithm 1 on from there
  and keeps the shortest verified route. Branches are tried in order of promise (length
  walked to the decision, plus the other side's waypoint, plus the straight line from it
  to the goal), their own decisions are offered too, and a branch stops as soon as its
  length so far plus the straight line to the goal cannot beat the best route. The
  search ends after :data:`SEARCH_BUDGET` times the first pass's iterations (counting at
  most :data:`MAX_ITER_BASE` of those) or :data:`SEARCH_BRANCHES` branches. Where the
  first pass stops (cycle, dead end, cap), a branch may still reach the goal. With a
  budget of 0 the result is the first pass's, bit for bit.
* **Cycling.** A state ``(O, D, first-collided obstacle)`` seen before means the rules loop;
  SETG-TG stops and reports it. So does the iteration cap
  (:data:`MAX_ITER_BASE` + :data:`MAX_ITER_PER_OBSTACLE` per obstacle).

Every route returned is verified against eq. (2) for every obstacle and against the bounds;
an unverified route is never returned.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from mission.geometry import Ellipse, EllipseArray, Point
from mission.result import PlanResult, PlanStatus

__all__ = [
    "APEX_CLIP",
    "FAR_FACTOR",
    "GROW_TOUCHING",
    "MAX_CLUSTER",
    "MAX_ITER_BASE",
    "MAX_ITER_PER_OBSTACLE",
    "PAD_FRACTION",
    "PAD_MIN_M",
    "REFRESH_CANDIDATES",
    "REVISIT_FRACTION",
    "REVISIT_LOOP",
    "REWIND_LOOPS",
    "RULE1_SKIPS_OWNER",
    "RULE2_SKIPS_OWNER",
    "RULE3_SKIPS_OWNER",
    "SEARCH_BRANCHES",
    "SEARCH_BUDGET",
    "Touching",
    "choose_side",
    "plan",
    "planning_pad_m",
]

PAD_FRACTION = 1e-7
PAD_MIN_M = 1e-3
FAR_FACTOR = 50.0
MAX_ITER_BASE = 100
MAX_ITER_PER_OBSTACLE = 8
MAX_CLUSTER = 64
#: Boundary samples per obstacle for the overlap test of :class:`Touching`.
_TOUCH_SAMPLES = 48
# The issue-13 decisions of the module notes (True / a positive value: on).
#: Grow a cluster with overlapping obstacles the sub-path's legs run into.
GROW_TOUCHING = True
#: Clip a tangent apex farther than this many times the cluster's reach (0: off).
APEX_CLIP = 1.25
#: Re-derive (or drop) a candidate of ``Ca`` when the origin has moved on.
REFRESH_CANDIDATES = True
#: Rules 1, 2, 3 ignore the obstacle O (rule 3: D) was generated round.
RULE1_SKIPS_OWNER = True
RULE2_SKIPS_OWNER = True
RULE3_SKIPS_OWNER = True
#: On a loop back to an earlier decision, rewind and take its other side once.
REWIND_LOOPS = True
#: Decision search: extra iterations allowed, as a multiple of the first pass's (at most
#: :data:`MAX_ITER_BASE` of them); 0 is Algorithm 1's single pass.
SEARCH_BUDGET = 4.0
#: ... and at most this many branches.
SEARCH_BRANCHES = 32
#: A loop: back within this fraction of ``|OD|`` of the decision's origin ...
REVISIT_FRACTION = 0.05
#: ... after walking more than this many times that distance.
REVISIT_LOOP = 5.0

Bounds = tuple[float, float, float, float]

log = logging.getLogger(__name__)


def planning_pad_m(start: Point, goal: Point, obstacles: Sequence[Ellipse],
                   bounds_m: Bounds | None) -> float:
    """The tiny growth of each obstacle used to draw tangents (see the module notes)."""
    extent = math.hypot(goal[0] - start[0], goal[1] - start[1])
    if bounds_m is not None:
        extent = max(extent, bounds_m[2] - bounds_m[0], bounds_m[3] - bounds_m[1])
    if obstacles:
        extent = max(extent, max(max(e.a_m, e.b_m) for e in obstacles))
    return max(PAD_MIN_M, PAD_FRACTION * extent)


def _fmt_point(p: Point | None) -> str:
    return "-" if p is None else f"({p[0]:.6g}, {p[1]:.6g})"


def _no_path(message: str, iterations: int = 0) -> PlanResult:
    return PlanResult(PlanStatus.NO_PATH, "setg-tg", np.zeros((0, 2)), math.nan,
                      message=message, iterations=iterations)


def endpoint_problem(exact: EllipseArray, start: Point, goal: Point,
                     bounds_m: Bounds | None) -> str:
    """Why start or goal cannot be planned from/to ('' when both are fine)."""
    for name, (x, y) in (("start", start), ("goal", goal)):
        if bounds_m is not None and not (
            bounds_m[0] <= x <= bounds_m[2] and bounds_m[1] <= y <= bounds_m[3]
        ):
            return f"{name} ({x:g}, {y:g}) is outside the bounds"
        inside = np.flatnonzero(exact.containing(x, y)) if len(exact) else np.zeros(0, np.intp)
        if len(inside):
            return f"{name} ({x:g}, {y:g}) is inside inflated obstacle {int(inside[0])}"
    return ""


def verify_route(exact: EllipseArray, route: np.ndarray, bounds_m: Bounds | None) -> bool:
    """True when every segment satisfies eq. (2) for every obstacle and stays in bounds."""
    if len(exact) and exact.polyline_min_value(route) < 1.0:
        return False
    if bounds_m is not None:
        x0, y0, x1, y1 = bounds_m
        if not ((route[:, 0] >= x0).all() and (route[:, 0] <= x1).all()
                and (route[:, 1] >= y0).all() and (route[:, 1] <= y1).all()):
            return False
    return True


def intersect_rays(o: Point, u: Point, d: Point, w: Point) -> tuple[float, float] | None:
    """Parameters (s, r) with o + s u = d + r w, or None when (nearly) parallel."""
    det = u[0] * (-w[1]) - u[1] * (-w[0])
    scale = math.hypot(*u) * math.hypot(*w)
    if abs(det) <= 1e-12 * scale:
        return None
    rx, ry = d[0] - o[0], d[1] - o[1]
    s = (rx * (-w[1]) - ry * (-w[0])) / det
    r = (u[0] * ry - u[1] * rx) / det
    return s, r


TangentCache = dict[tuple[int, Point], tuple[Point, Point] | tuple[()]]


def _tangent_toward(padded: EllipseArray, cluster: Sequence[int], p: Point, base: Point,
                    sign: float, cache: TangentCache) -> Point | None:
    """The tangent point, over every ellipse of ``cluster``, whose ray from ``p`` turns
    farthest from the direction ``p -> base`` to the side ``sign`` (+1 left, -1 right)."""
    bx, by = base[0] - p[0], base[1] - p[1]
    best: Point | None = None
    best_angle = -math.inf
    for j in cluster:
        tp = cache.get((j, p))
        if tp is None:
            tp = cache[(j, p)] = padded.tangent_points(j, p)
        if not tp:
            return None
        t = tp[0] if sign > 0 else tp[1]
        ux, uy = t[0] - p[0], t[1] - p[1]
        angle = sign * math.atan2(bx * uy - by * ux, bx * ux + by * uy)
        if angle > best_angle:
            best, best_angle = t, angle
    return best


def _support_height(padded: EllipseArray, cluster: Sequence[int], o: Point, nx: float,
                    ny: float) -> float:
    """How far the cluster reaches from ``o`` along the unit direction ``(nx, ny)``."""
    if len(cluster) == 1:
        sp = padded.support_point(cluster[0], nx, ny)
        return nx * (sp[0] - o[0]) + ny * (sp[1] - o[1])
    idx = np.asarray(cluster, dtype=np.intp)
    c, s = padded.cos[idx], padded.sin[idx]
    reach = np.hypot((nx * c + ny * s) * padded.a[idx], (ny * c - nx * s) * padded.b[idx])
    centre = nx * (padded.cx[idx] - o[0]) + ny * (padded.cy[idx] - o[1])
    return float((centre + reach).max())


def side_waypoint(padded: EllipseArray, cluster: Sequence[int], o: Point, d: Point,
                  side: int, cache: TangentCache | None = None) -> Point | None:
    """The waypoint F of the sub-path round ``cluster`` on one side of OD.

    ``side`` is 0 for left of ``O -> D`` and 1 for right. The origin-tangent is the one,
    over the cluster's ellipses, that turns farthest to that side (the tangent to the
    cluster's convex hull), likewise the destination-tangent. None where a tangent cannot
    be drawn (O or D inside a padded obstacle).
    """
    sign = 1.0 if side == 0 else -1.0
    memo: TangentCache = {} if cache is None else cache
    # From D, the side "left of OD" is the right of the ray D -> O.
    t_o = _tangent_toward(padded, cluster, o, d, sign, memo)
    t_d = _tangent_toward(padded, cluster, d, o, -sign, memo)
    if t_o is None or t_d is None:
        return None
    odx, ody = d[0] - o[0], d[1] - o[1]
    od_len = math.hypot(odx, ody)
    size = max(float(padded.radius[j]) for j in cluster)
    u = (t_o[0] - o[0], t_o[1] - o[1])
    w = (t_d[0] - d[0], t_d[1] - d[1])
    sr = intersect_rays(o, u, d, w)
    far = FAR_FACTOR * (od_len + size)
    nx, ny = -ody / od_len * sign, odx / od_len * sign
    height = _support_height(padded, cluster, o, nx, ny)
    nu = nx * u[0] + ny * u[1]
    if sr is not None and sr[0] > 0.0 and sr[1] > 0.0 and sr[0] * math.hypot(*u) < far:
        apex = (o[0] + sr[0] * u[0], o[1] + sr[0] * u[1])
        apex_height = sr[0] * nu
        if (APEX_CLIP <= 0.0 or height <= 0.0 or nu <= 0.0
                or apex_height <= APEX_CLIP * height):
            return apex
        # The apex overshoots the cluster: stop where the origin-tangent meets the
        # support line (module notes, "apex clipping").
        s = height / nu
        return (o[0] + s * u[0], o[1] + s * u[1])
    # Diverging/parallel tangents: meet the support line parallel to OD on this side.
    if nu <= 0.0 or height <= 0.0:
        return None
    s = height / nu
    return (o[0] + s * u[0], o[1] + s * u[1])


class Touching:
    """Which obstacles overlap which, found lazily (boundary sampling, cached).

    Two inflated ellipses overlap when a sampled boundary point of either lies strictly
    inside the other; a lens thinner than the sampling misses is treated as a gap (the
    route is verified either way, so a miss costs length, never safety).
    """

    __slots__ = ("_boundary", "_cache", "_exact")

    def __init__(self, exact: EllipseArray) -> None:
        self._exact = exact
        self._cache: dict[int, frozenset[int]] = {}
        self._boundary: np.ndarray | None = None

    def _points(self) -> np.ndarray:
        """Boundary samples of every obstacle, shape (K, S, 2), computed once."""
        if self._boundary is None:
            ex = self._exact
            phi = np.linspace(0.0, 2.0 * math.pi, _TOUCH_SAMPLES, endpoint=False)
            ca, sa = np.cos(phi)[None, :] * ex.a[:, None], np.sin(phi)[None, :] * ex.b[:, None]
            x = ex.cx[:, None] + ca * ex.cos[:, None] - sa * ex.sin[:, None]
            y = ex.cy[:, None] + ca * ex.sin[:, None] + sa * ex.cos[:, None]
            self._boundary = np.stack((x, y), axis=-1)
        return self._boundary

    def of(self, j: int) -> frozenset[int]:
        """The obstacles overlapping obstacle ``j`` (not ``j`` itself)."""
        got = self._cache.get(j)
        if got is not None:
            return got
        ex = self._exact
        dist = np.hypot(ex.cx - ex.cx[j], ex.cy - ex.cy[j])
        near = np.flatnonzero(dist < ex.radius + ex.radius[j])
        near = near[near != j]
        found: frozenset[int] = frozenset()
        if len(near):
            pts = self._points()
            bj = pts[j]
            dx = bj[:, :1] - ex.cx[near]
            dy = bj[:, 1:] - ex.cy[near]
            u = (dx * ex.cos[near] + dy * ex.sin[near]) * ex.inv_a[near]
            v = (dy * ex.cos[near] - dx * ex.sin[near]) * ex.inv_b[near]
            inside_them = (u * u + v * v < 1.0).any(axis=0)
            other = pts[near]
            dx2 = other[..., 0] - ex.cx[j]
            dy2 = other[..., 1] - ex.cy[j]
            u2 = (dx2 * ex.cos[j] + dy2 * ex.sin[j]) * ex.inv_a[j]
            v2 = (dy2 * ex.cos[j] - dx2 * ex.sin[j]) * ex.inv_b[j]
            inside_me = (u2 * u2 + v2 * v2 < 1.0).any(axis=1)
            found = frozenset(int(i) for i in near[inside_them | inside_me])
        self._cache[j] = found
        return found


def side_candidate(exact: EllipseArray, padded: EllipseArray, k: int, o: Point, d: Point,
                   side: int, bounds_m: Bounds | None,
                   cache: TangentCache | None = None,
                   touching: Touching | None = None) -> Point | None:
    """A feasible waypoint for one side, growing the cluster round ``k`` with each
    obstacle the waypoint falls into (overlapping obstacles), or None. ``cache`` keeps
    tangent points from O and D between calls for the same O and D. With ``touching``,
    the cluster also grows with every obstacle that overlaps it and that the sub-path's
    legs ``O -> F`` or ``F -> D`` run into (see the module notes)."""
    cluster = [k]
    members = {k}
    adjacent: set[int] = set(touching.of(k)) if touching is not None else set()
    memo: TangentCache = {} if cache is None else cache
    for _ in range(MAX_CLUSTER):
        f = side_waypoint(padded, cluster, o, d, side, memo)
        if f is None or not (math.isfinite(f[0]) and math.isfinite(f[1])):
            return None
        if bounds_m is not None and not (
            bounds_m[0] <= f[0] <= bounds_m[2] and bounds_m[1] <= f[1] <= bounds_m[3]
        ):
            return None
        inside = [int(j) for j in np.flatnonzero(exact.containing(f[0], f[1]))]
        if inside:
            new = [j for j in inside if j not in members]
            if not new:
                return None
        elif touching is not None and adjacent - members:
            legs = exact.segments_hit_matrix(np.array([o, f]), np.array([f, d])).any(axis=0)
            new = [int(j) for j in np.flatnonzero(legs) if int(j) in adjacent
                   and int(j) not in members]
            if not new:
                return f
        else:
            return f
        cluster.extend(new)
        members.update(new)
        if touching is not None:
            for j in new:
                adjacent.update(touching.of(j))
    return None


def choose_side(
    exact: EllipseArray, o: Point, d: Point, cands: list[Point], last_avoided: int | None,
    d_owner: int = -1, o_owner: int = -1,
) -> tuple[int, bool]:
    """Apply the four priority rules to two candidate waypoints.

    ``d_owner`` is the obstacle the destination D was generated round (-1 for the goal),
    ``o_owner`` the one the origin O was generated round (-1 for the start); rule 3 does
    not count D's, rule 2 not O's (see the module notes).
    Returns ``(index of the chosen candidate, whether O -> chosen is collision-free)``.
    """
    starts = np.array([o, o, cands[0], cands[1]])
    ends = np.array([cands[0], cands[1], d, d])
    hits = exact.segments_hit_matrix(starts, ends)
    # Rule 1: the origin-tangent must not hit the last obstacle avoided.
    choice = -1
    if last_avoided is not None and not (RULE1_SKIPS_OWNER and last_avoided == o_owner):
        h0, h1 = bool(hits[0, last_avoided]), bool(hits[1, last_avoided])
        if h0 != h1:
            choice = 1 if h0 else 0
    if choice < 0:
        n0, n1 = int(hits[0].sum()), int(hits[1].sum())
        if RULE2_SKIPS_OWNER and o_owner >= 0:
            n0 -= int(hits[0, o_owner])
            n1 -= int(hits[1, o_owner])
        if n0 != n1:  # Rule 2
            choice = 0 if n0 < n1 else 1
    if choice < 0:
        m0, m1 = int(hits[2].sum()), int(hits[3].sum())
        if RULE3_SKIPS_OWNER and d_owner >= 0:
            m0 -= int(hits[2, d_owner])
            m1 -= int(hits[3, d_owner])
        if m0 != m1:  # Rule 3
            choice = 0 if m0 < m1 else 1
    if choice < 0:  # Rule 4
        lengths = [math.dist(o, c) + math.dist(c, d) for c in cands]
        choice = 0 if lengths[0] <= lengths[1] else 1
    return choice, not bool(hits[choice].any())


@dataclass(slots=True)
class _Candidate:
    """A point of ``Ca``: the waypoint round obstacle ``k`` on ``side`` of the line from
    ``origin`` to the candidate below it (the goal has ``k = -1``)."""

    point: Point
    k: int
    side: int
    origin: Point


def _refresh(exact: EllipseArray, padded: EllipseArray, ca: list[_Candidate], o: Point,
             bounds_m: Bounds | None, touching: Touching | None) -> bool:
    """Re-derive the top candidate from the new origin ``o`` (see the module notes).

    Returns True when the candidate was dropped (its obstacle no longer blocks the way
    from ``o`` to the candidate below it), False when it was kept or moved.
    """
    top, below = ca[-1], ca[-2].point
    if not exact.segment_hits(o, below)[top.k]:
        ca.pop()
        return True
    f = side_candidate(exact, padded, top.k, o, below, top.side, bounds_m, None, touching)
    top.origin = o
    if f is not None:
        top.point = f
    return False


@dataclass(slots=True)
class _Decision:
    """A side chosen at origin ``o`` (``Pa[n_pa - 1]``) for the candidate ``key`` (depth of
    ``Ca``, its obstacle, its side): what is needed to come back and take the other side
    (``n_seen`` cycle states had been seen and ``it`` iterations run when it was taken;
    ``queued``: offered to the decision search)."""

    o: Point
    n_pa: int
    key: tuple[int, int, int]
    k: int
    other: Point | None
    other_side: int
    ca: list[_Candidate]
    n_ba: int
    n_seen: int = 0
    it: int = 0
    flipped: bool = False
    queued: bool = False


def _revisited(history: Sequence[_Decision], key: tuple[int, int, int], o: Point, d: Point,
               n_pa: int, walked: Sequence[float]) -> int | None:
    """Index of the latest decision for the same candidate taken at an earlier waypoint
    within :data:`REVISIT_FRACTION` x ``|OD|`` of ``o``, after a loop: the route since has
    walked more than :data:`REVISIT_LOOP` times that radius (see the module notes)."""
    radius = REVISIT_FRACTION * math.dist(o, d)
    for i in range(len(history) - 1, -1, -1):
        r = history[i]
        if r.key != key or r.n_pa >= n_pa:
            continue
        if (math.dist(r.o, o) <= radius
                and walked[n_pa - 1] - walked[r.n_pa - 1] > REVISIT_LOOP * radius):
            return i
    return None


@dataclass(slots=True)
class _Run:
    """The state of one pass of Algorithm 1: ``Pa`` (with the obstacle each point was
    generated round and the length walked up to it), ``Ca``, ``Ba``, the decisions taken
    and the cycle states seen (in the order seen)."""

    pa: list[Point]
    owner: list[int]
    walked: list[float]
    ca: list[_Candidate]
    ba: list[int]
    history: list[_Decision]
    seen: dict[tuple[Point, Point, int], None]
    iterations: int = 0

    def add_waypoint(self, p: Point, k: int) -> None:
        self.walked.append(self.walked[-1] + math.dist(self.pa[-1], p))
        self.pa.append(p)
        self.owner.append(k)


class _Outcome(Enum):
    ROUTE = "route"  # Ca is empty: Pa reaches the goal
    FAILED = "failed"  # the run stopped (message says why)
    PRUNED = "pruned"  # it cannot beat the best route found (decision search)
    SPENT = "spent"  # the decision search's budget ran out


class _Algorithm:
    """Algorithm 1 over one world: passes (:class:`_Run`) advanced to their end, and the
    branches of the decision search (module notes)."""

    def __init__(self, exact: EllipseArray, padded: EllipseArray, goal: Point,
                 bounds_m: Bounds | None, cap: int) -> None:
        self.exact, self.padded, self.goal = exact, padded, goal
        self.bounds_m, self.cap = bounds_m, cap
        self.touching = Touching(exact) if GROW_TOUCHING else None

    def first_run(self, start: Point) -> _Run:
        return _Run([start], [-1], [0.0], [_Candidate(self.goal, -1, 0, start)], [], [], {})

    def _place(self, run: _Run, t: Point, idx: int, k: int, free: bool) -> None:
        """The chosen waypoint ``t`` (side ``idx`` of obstacle ``k``) to Pa or Ca."""
        if free:
            run.add_waypoint(t, k)
        else:
            run.ca.append(_Candidate(t, k, idx, run.pa[-1]))
        run.ba.append(k)

    def _flip(self, run: _Run, r: _Decision) -> None:
        """Take the other side of ``r``; ``run`` is already set back to it."""
        assert r.other is not None
        r.flipped = True
        self._place(run, r.other, r.other_side, r.k, self.exact.first_hit(r.o, r.other) < 0)

    def branch(self, run: _Run, i: int) -> _Run:
        """A new pass: ``run`` set back to its decision ``i``, with the other side taken."""
        r = run.history[i]
        history = [replace(h) for h in run.history[:i + 1]]
        new = _Run(run.pa[:r.n_pa], run.owner[:r.n_pa], run.walked[:r.n_pa],
                   [replace(c) for c in r.ca], run.ba[:r.n_ba], history,
                   dict.fromkeys(list(run.seen)[:r.n_seen]), r.it)
        self._flip(new, history[-1])
        return new

    def advance(self, run: _Run, best_m: float = math.inf,
                limit: float = math.inf) -> tuple[_Outcome, str]:
        """Advance ``run`` until Ca is empty or it stops; with a best length ``best_m``,
        stop as soon as it cannot be beaten (length so far + the straight line to the goal),
        and after ``limit`` iterations of this call."""
        exact, ca, pa = self.exact, run.ca, run.pa
        stop_at = run.iterations + limit
        while ca:
            if run.iterations >= self.cap:
                return _Outcome.FAILED, f"SETG-TG reached its iteration cap ({self.cap})"
            if run.iterations >= stop_at:
                return _Outcome.SPENT, ""
            if run.walked[-1] + math.dist(pa[-1], self.goal) >= best_m * (1.0 - 1e-12):
                return _Outcome.PRUNED, ""
            run.iterations += 1
            o = pa[-1]
            if (REFRESH_CANDIDATES and len(ca) > 1 and ca[-1].origin != o
                    and _refresh(exact, self.padded, ca, o, self.bounds_m, self.touching)):
                continue
            d = ca[-1].point
            k = exact.first_hit(o, d)
            if k < 0:
                reached = ca.pop()
                run.add_waypoint(reached.point, reached.k)
                continue
            state = (o, d, k)
            if state in run.seen:
                return _Outcome.FAILED, f"SETG-TG cycles at obstacle {k}"
            run.seen[state] = None
            key = (len(ca), ca[-1].k, ca[-1].side)
            back = (_revisited(run.history, key, o, d, len(pa), run.walked)
                    if REWIND_LOOPS else None)
            if back is not None:
                r = run.history[back]
                if r.flipped or r.other is None:
                    return _Outcome.FAILED, f"SETG-TG cycles at obstacle {k}"
                # Back where an earlier decision was taken: undo the loop, take the other
                # side.
                del pa[r.n_pa:], run.owner[r.n_pa:], run.walked[r.n_pa:], run.ba[r.n_ba:]
                del run.history[back + 1:]
                ca[:] = [replace(c) for c in r.ca]
                log.debug("it %d revisit near %s: rewound, other side T=%s", run.iterations,
                          _fmt_point(r.o), _fmt_point(r.other))
                self._flip(run, r)
                continue
            memo: TangentCache = {}
            sides = [side_candidate(exact, self.padded, k, o, d, side, self.bounds_m, memo,
                                    self.touching) for side in (0, 1)]
            ok = [p is not None for p in sides]
            if not any(ok):
                return (_Outcome.FAILED,
                        f"SETG-TG dead end at obstacle {k}: both sub-paths infeasible")
            if all(ok):
                cands = [p for p in sides if p is not None]
                idx, free = choose_side(exact, o, d, cands, run.ba[-1] if run.ba else None,
                                        ca[-1].k, run.owner[-1])
            else:
                idx = 0 if ok[0] else 1
                free = False
            t = sides[idx]
            assert t is not None
            if not all(ok):
                free = exact.first_hit(o, t) < 0
            run.history.append(_Decision(o, len(pa), key, k, sides[1 - idx], 1 - idx,
                                         [replace(c) for c in ca], len(run.ba),
                                         len(run.seen), run.iterations))
            if log.isEnabledFor(logging.DEBUG):
                log.debug("it %d O=%s D=%s k=%d sides=%s -> T=%s free=%s", run.iterations,
                          _fmt_point(o), _fmt_point(d), k, [_fmt_point(p) for p in sides],
                          _fmt_point(t), free)
            self._place(run, t, idx, k, free)
        return _Outcome.ROUTE, ""

    def route_of(self, run: _Run) -> np.ndarray | None:
        """The verified polyline of a finished pass, or None (never returned unverified)."""
        route = np.array(run.pa, dtype=float)
        return route if verify_route(self.exact, route, self.bounds_m) else None

    def search(self, first: _Run, best: np.ndarray | None
               ) -> tuple[np.ndarray | None, int, int]:
        """The decision search of the module notes, from a finished first pass and its
        route (None when it failed). Returns the best route, the branches tried and the
        iterations they took."""
        budget = SEARCH_BUDGET * min(first.iterations, MAX_ITER_BASE)
        best_m = math.inf if best is None else float(np.hypot(*np.diff(best, axis=0).T).sum())
        heap: list[tuple[float, int, float, _Run, int]] = []
        order = itertools.count()

        def offer(run: _Run) -> None:
            for i, r in enumerate(run.history):
                if r.queued or r.flipped or r.other is None:
                    continue
                r.queued = True
                walked = run.walked[r.n_pa - 1]
                promise = walked + math.dist(r.o, r.other) + math.dist(r.other, self.goal)
                bound = walked + math.dist(r.o, self.goal)
                heapq.heappush(heap, (promise, next(order), bound, run, i))

        offer(first)
        spent = branches = 0
        while heap and spent < budget and branches < SEARCH_BRANCHES:
            _promise, _, bound, run, i = heapq.heappop(heap)
            if bound >= best_m * (1.0 - 1e-12):
                continue
            new = self.branch(run, i)
            branches += 1
            before = new.iterations
            outcome, _ = self.advance(new, best_m, budget - spent)
            spent += new.iterations - before
            if outcome is _Outcome.ROUTE:
                route = self.route_of(new)
                if route is not None:
                    length = new.walked[-1]
                    if length < best_m * (1.0 - 1e-12):
                        best, best_m = route, length
            offer(new)
        return best, branches, spent


def plan(
    start_m: Point,
    goal_m: Point,
    obstacles: Sequence[Ellipse],
    *,
    bounds_m: Bounds | None = None,
    max_iterations: int | None = None,
    search: bool = True,
) -> PlanResult:
    """Run Algorithm 1 from ``start_m`` to ``goal_m`` around the inflated ``obstacles``.

    ``search`` runs the decision search of the module notes after the first pass (when
    :data:`SEARCH_BUDGET` is positive); False keeps the first pass's result.

    >>> from mission.geometry import Ellipse
    >>> r = plan((0.0, 0.0), (10.0, 0.0), [Ellipse(5.0, 0.0, 2.0, 1.0)])
    >>> r.ok, len(r.waypoints_m), round(r.length_m, 3)
    (True, 3, 10.236)
    """
    start = (float(start_m[0]), float(start_m[1]))
    goal = (float(goal_m[0]), float(goal_m[1]))
    exact = EllipseArray(obstacles)
    problem = endpoint_problem(exact, start, goal, bounds_m)
    if problem:
        return _no_path(problem)
    pad = planning_pad_m(start, goal, obstacles, bounds_m)
    padded = EllipseArray([e.inflated(pad) for e in obstacles])
    cap = max_iterations if max_iterations is not None else (
        MAX_ITER_BASE + MAX_ITER_PER_OBSTACLE * len(obstacles))
    algorithm = _Algorithm(exact, padded, goal, bounds_m, cap)
    first = algorithm.first_run(start)
    outcome, message = algorithm.advance(first)
    route = algorithm.route_of(first) if outcome is _Outcome.ROUTE else None
    if outcome is _Outcome.ROUTE and route is None:
        message = "SETG-TG route failed verification against eq. (2)"
    iterations = first.iterations
    if search and SEARCH_BUDGET > 0.0:
        route, branches, spent = algorithm.search(first, route)
        iterations += spent
        if branches:
            log.debug("decision search: %d branches, %d iterations", branches, spent)
    if route is None:
        return _no_path(message, iterations)
    length = float(np.hypot(*np.diff(route, axis=0).T).sum())
    return PlanResult(PlanStatus.OK, "setg-tg", route, length, iterations=iterations,
                      raw_waypoints_m=route.copy())
