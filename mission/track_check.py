"""How close a flown track came to each obstacle: the flight's own verdict.

A track is the polyline of reported positions. For every obstacle — given by a label, its
real ellipse and the inflated one the planner keeps clear of — the smallest distance from the
track to the real outline and to the inflated outline (:func:`mission.sensing.polyline_distance_m`,
0 when the track enters it), and whether the track entered either. Pure geometry: the
companion runs it on what it knows (known and sensed obstacles), the SITL stub has its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.sensing import _distance, polyline_distance_m

_GOLDEN = 60
_BATCH = 256  # positions measured at once (one vectorised pass instead of 256)

__all__ = ["ClearanceTracker", "ObstacleClearance", "TrackVerdict", "depth_inside_m",
           "judge_track", "segment_distances_m"]


@dataclass(frozen=True, slots=True)
class ObstacleClearance:
    """The track against one obstacle (metres; 0 when entered)."""

    label: str
    real_m: float
    inflated_m: float
    #: how deep the track went into the real outline (0 when it did not enter): the
    #: largest shrink of both semi-axes that still holds a reported position
    depth_m: float = 0.0

    @property
    def entered(self) -> bool:
        """The track entered the real outline."""
        return self.real_m <= 0.0

    @property
    def entered_margin(self) -> bool:
        """The track entered the inflated outline (the safety margin)."""
        return self.inflated_m <= 0.0


@dataclass(frozen=True, slots=True)
class TrackVerdict:
    """Every obstacle's clearance, closest first."""

    obstacles: tuple[ObstacleClearance, ...]

    @property
    def closest(self) -> ObstacleClearance | None:
        """The obstacle whose real outline the track came closest to (None: no obstacles)."""
        return self.obstacles[0] if self.obstacles else None

    @property
    def closest_inflated(self) -> ObstacleClearance | None:
        """The obstacle whose inflated outline the track came closest to."""
        return min(self.obstacles, key=lambda o: o.inflated_m, default=None)

    @property
    def entered(self) -> tuple[str, ...]:
        """Labels of the obstacles whose real outline the track entered."""
        return tuple(o.label for o in self.obstacles if o.entered)

    @property
    def entered_margin(self) -> tuple[str, ...]:
        """Labels of the obstacles whose inflated outline the track entered."""
        return tuple(o.label for o in self.obstacles if o.entered_margin)


def judge_track(track_m: Sequence[Point] | FloatArray,
                obstacles: Sequence[tuple[str, Ellipse, Ellipse]]) -> TrackVerdict:
    """The clearance of ``track_m`` from each ``(label, real, inflated)`` obstacle.

    >>> from mission.geometry import Ellipse
    >>> v = judge_track([(-10.0, 3.0), (10.0, 3.0)],
    ...                 [("a", Ellipse(0, 0, 1, 1), Ellipse(0, 0, 2, 2)),
    ...                  ("b", Ellipse(0, 0, 5, 5), Ellipse(0, 0, 6, 6))])
    >>> [(o.label, round(o.real_m, 6), round(o.inflated_m, 6)) for o in v.obstacles]
    [('b', 0.0, 0.0), ('a', 2.0, 1.0)]
    >>> v.entered
    ('b',)
    """
    pts = np.asarray(track_m, dtype=float).reshape(-1, 2)
    rows = []
    for label, real, inflated in obstacles:
        if len(pts) == 0:
            rows.append(ObstacleClearance(label, math.inf, math.inf))
            continue
        real_m = polyline_distance_m([real], pts)
        rows.append(ObstacleClearance(label, real_m, polyline_distance_m([inflated], pts),
                                      depth_inside_m(real, pts) if real_m <= 0.0 else 0.0))
    return TrackVerdict(tuple(sorted(rows, key=lambda o: o.real_m)))


def depth_inside_m(ellipse: Ellipse, points_m: FloatArray | Sequence[Point]) -> float:
    """How deep the points reach into ``ellipse``: the largest ``s`` for which one of them
    is inside the ellipse with ``s`` off both semi-axes (eq. 1 backwards: for a circle the
    distance to its outline); 0 when none is inside.

    >>> round(depth_inside_m(Ellipse(0, 0, 10, 4), [(0.0, 1.0), (20.0, 0.0)]), 6)
    3.0
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return 0.0
    arr = EllipseArray([ellipse])
    inside = pts[arr.values(pts)[:, 0] < 1.0]
    if len(inside) == 0:
        return 0.0
    c, s_ = math.cos(ellipse.theta_rad), math.sin(ellipse.theta_rad)
    dx, dy = inside[:, 0] - ellipse.cx_m, inside[:, 1] - ellipse.cy_m
    u, v = dx * c + dy * s_, dy * c - dx * s_
    lo, hi = 0.0, min(ellipse.a_m, ellipse.b_m)
    for _ in range(40):  # bisection on s: is any point inside the shrunk ellipse?
        mid = 0.5 * (lo + hi)
        a, b = ellipse.a_m - mid, ellipse.b_m - mid
        if bool(((u / a) ** 2 + (v / b) ** 2 < 1.0).any()):
            lo = mid
        else:
            hi = mid
    return lo


def segment_distances_m(ellipses: EllipseArray, p: Point, q: Point) -> FloatArray:
    """Smallest distance from the segment ``p -> q`` to each ellipse (0 where it enters),
    shape (K,): a golden-section search per ellipse, vectorised (the distance to a convex
    set is convex along a segment).

    >>> from mission.geometry import Ellipse
    >>> d = segment_distances_m(EllipseArray([Ellipse(0, 0, 1, 1), Ellipse(0, 10, 1, 1)]),
    ...                         (-5.0, 3.0), (5.0, 3.0))
    >>> [round(float(x), 9) for x in d]
    [2.0, 6.0]
    """
    if len(ellipses) == 0:
        return np.zeros(0)
    arr = ellipses

    def at(t: FloatArray) -> FloatArray:
        x = p[0] + t * (q[0] - p[0])
        y = p[1] + t * (q[1] - p[1])
        return np.asarray(_distance(arr.cx, arr.cy, arr.cos, arr.sin, arr.a, arr.b, x, y))

    k = len(arr)
    lo, hi = np.zeros(k), np.ones(k)
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(_GOLDEN):
        m1 = hi - inv_phi * (hi - lo)
        m2 = lo + inv_phi * (hi - lo)
        left = at(m1) <= at(m2)
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    best = np.minimum(at(0.5 * (lo + hi)), np.minimum(at(np.zeros(k)), at(np.ones(k))))
    _t_in, _t_out, hit = arr.segment_params(p, q)
    return np.where(hit, 0.0, best)


def _track_distance_m(ellipse: Ellipse, track: FloatArray) -> float:
    """The track's distance to one ellipse: 0 when a segment enters it (exact), else the
    smallest distance of its points (the reported positions)."""
    if len(track) == 0:
        return math.inf
    arr = EllipseArray([ellipse])
    if len(track) > 1 and bool(arr.segments_hit_any(track[:-1], track[1:]).any()):
        return 0.0
    return float(np.asarray(_distance(arr.cx, arr.cy, arr.cos, arr.sin, arr.a, arr.b,
                                      track[:, :1], track[:, 1:2])).min())


class _Side:
    """One set of outlines (real or inflated) and the track's smallest distance to each."""

    def __init__(self) -> None:
        self.ellipses: list[Ellipse] = []
        self.arr = EllipseArray([])
        self.min_m = np.zeros(0)
        self.radius = np.zeros(0)

    def add(self, ellipse: Ellipse, track: FloatArray) -> None:
        self.ellipses.append(ellipse)
        self.arr = EllipseArray(self.ellipses)
        self.radius = np.array([max(e.a_m, e.b_m) for e in self.ellipses])
        self.min_m = np.append(self.min_m, _track_distance_m(ellipse, track))

    def extend(self, pts: FloatArray) -> None:
        """The segments of the polyline ``pts`` (shape (m + 1, 2)): exact entry (chord
        parameters), the distance at each segment's end, and at 8 points along a segment
        for an obstacle closer than twice its length (positions come at >= 5 Hz, metres
        apart; a long segment may pass closer than its ends). Obstacles whose lower bound
        (centre distance less the bounding radius) cannot beat their recorded minimum are
        skipped (the cost stays with the near ones)."""
        arr = self.arr
        if len(arr) == 0 or len(pts) < 2:
            return
        p, q = pts[:-1], pts[1:]
        hit = arr.segments_hit_matrix(p, q).any(axis=0)
        self.min_m = np.where(hit, 0.0, self.min_m)
        seg = np.hypot(*(q - p).T)
        lower = (np.hypot(arr.cx - q[:, :1], arr.cy - q[:, 1:2]) - self.radius
                 - seg[:, None]).min(axis=0)
        need = np.flatnonzero(~hit & (lower < self.min_m))
        if len(need) == 0:
            return
        sub = arr.subset(need)
        # the distance at each new position, to 2^-30 of the bisection's bracket (well
        # under a millimetre): shape (m, len(need))
        d = np.asarray(_distance(sub.cx, sub.cy, sub.cos, sub.sin, sub.a, sub.b,
                                 q[:, :1], q[:, 1:2], iterations=30))
        self.min_m[need] = np.minimum(self.min_m[need], d.min(axis=0))
        si, kj = np.nonzero(d < 2.0 * seg[:, None])
        if len(si):
            t = np.linspace(0.125, 1.0, 8)[:, None]
            xs = p[si, 0] + t * (q[si, 0] - p[si, 0])
            ys = p[si, 1] + t * (q[si, 1] - p[si, 1])
            dd = np.asarray(_distance(sub.cx[kj], sub.cy[kj], sub.cos[kj], sub.sin[kj],
                                      sub.a[kj], sub.b[kj], xs, ys, iterations=30)).min(axis=0)
            best = np.full(len(need), np.inf)
            np.minimum.at(best, kj, dd)
            self.min_m[need] = np.minimum(self.min_m[need], best)


class ClearanceTracker:
    """The track's clearance from each obstacle, kept up to date position by position.

    :meth:`add_point` measures the new segment against every obstacle known so far (exact
    entry, the distance at each reported position);
    :meth:`add_obstacle` measures the whole track flown so far against an obstacle learnt
    late (a sensed one: the track before it was sensed counts too).

    >>> from mission.geometry import Ellipse
    >>> t = ClearanceTracker()
    >>> t.add_obstacle("a", Ellipse(0, 0, 1, 1), Ellipse(0, 0, 2, 2))
    >>> t.add_point((-10.0, 3.0)); t.add_point((10.0, 3.0))
    >>> t.add_obstacle("b", Ellipse(0, 0, 5, 5), Ellipse(0, 0, 6, 6))
    >>> [(o.label, round(o.real_m, 6), round(o.inflated_m, 6)) for o in t.verdict().obstacles]
    [('b', 0.0, 0.0), ('a', 2.0, 1.0)]
    """

    def __init__(self) -> None:
        self._labels: list[str] = []
        self._real = _Side()
        self._inflated = _Side()
        self._track: list[Point] = []
        self._done = 0  # how many positions of the track are measured

    @property
    def labels(self) -> tuple[str, ...]:
        """The obstacles judged, in the order they were added."""
        return tuple(self._labels)

    def add_obstacle(self, label: str, real: Ellipse, inflated: Ellipse) -> None:
        """Judge the track (so far and from now on) against one more obstacle."""
        if label in self._labels:
            return
        self._flush()
        self._labels.append(label)
        pts = np.array(self._track, dtype=float).reshape(-1, 2)
        self._real.add(real, pts)
        self._inflated.add(inflated, pts)

    def add_point(self, point_m: Point) -> None:
        """Extend the track by one reported position (measured in batches of
        ``_BATCH`` positions, and whenever a verdict or an obstacle is asked for)."""
        p = (float(point_m[0]), float(point_m[1]))
        self._track.append(p)
        if len(self._track) - self._done >= _BATCH:
            self._flush()

    def _flush(self) -> None:
        """Measure the positions not measured yet (from the last measured one)."""
        if len(self._track) <= self._done:
            return
        first = max(0, self._done - 1)
        pts = np.array(self._track[first:], dtype=float)
        if self._done == 0:
            pts = np.vstack([pts[:1], pts])  # the first position: a segment of length 0
        self._real.extend(pts)
        self._inflated.extend(pts)
        self._done = len(self._track)

    def verdict(self) -> TrackVerdict:
        """Every obstacle's clearance so far, closest first."""
        self._flush()
        pts = (np.array(self._track, dtype=float).reshape(-1, 2)
               if (self._real.min_m <= 0.0).any() else np.zeros((0, 2)))
        rows = [ObstacleClearance(lab, float(r), float(i),
                                  depth_inside_m(e, pts) if r <= 0.0 else 0.0)
                for lab, r, i, e in zip(self._labels, self._real.min_m, self._inflated.min_m,
                                        self._real.ellipses, strict=True)]
        return TrackVerdict(tuple(sorted(rows, key=lambda o: o.real_m)))
