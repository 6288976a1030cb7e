"""Obstacles built from range returns: clustered, enclosed in ellipses, grown as more is seen.

A range sensor (a scanning lidar or a radar with sectors, MAVLink OBSTACLE_DISTANCE) does not
say *which* obstacle it sees, only that something lies at a range along a bearing. This
module turns those returns into the ellipses the planners avoid (issue 16.3), without any
MAVLink: :mod:`companion.range_sensor` converts the messages to :class:`RangeScan`.

The rules, each chosen to err on the side of an obstacle being *bigger* than it is:

- **Returns.** A sector with a finite range gives one point, ``origin + range * (cos b, sin b)``;
  a sector with no return or an unknown one gives nothing (free space is never used to remove
  or shrink an obstacle: obstacles are only ever added, as the in-flight controller assumes).
- **Clusters.** Two points belong to one obstacle when they are closer than the larger of
  their *link radii*, ``max(min_gap_m, gap_factor * range * sector width)``: adjacent sectors
  at a range ``d`` are ``d * width`` apart on a surface square to the rays, so the radius
  grows with the range. Returns of two *adjacent* sectors of one sweep also link when they
  are closer than the adaptive breakpoint distance (Borges and Aldon, 2004)
  ``d_min sin(width) / sin(incidence_deg - width) + min_gap_m``: a surface seen at a grazing
  angle spreads adjacent returns far wider than ``d * width``, and splitting one obstacle
  into two fits would show the planner a gap that is not there. A point that links two
  clusters merges them (single linkage). Two obstacles closer than these distances become
  one: that closes a gap a vehicle could have flown through, never opens one.
- **Known obstacles.** A return within ``pad_m`` of the real outline of an obstacle known
  from the start (the map is given them) is explained by it and dropped: a known obstacle
  is known exactly, and a padded fit over it would only be a larger copy that routes
  planned round the known outline conflict with.
- **Thinning.** A cluster keeps one point per square cell of ``cell_m``, so memory grows
  with the surface seen, not with the number of scans.
- **Fit.** Each point stands for a disc of radius ``pad_m`` (range noise and quantisation,
  and room for what later sweeps reveal);
  the obstacle's real outline is the minimum enclosing ellipse (Khachiyan) of the octagons
  circumscribing those discs, so it is never degenerate (one return, or returns on a straight
  wall, still give an ellipse) and every disc lies inside it. The inflated outline adds
  ``r_safe_m`` (eq. 1).
- **Growth.** When a new point of a cluster lies outside its current fit (eq. 2 > 1), the
  cluster is fitted again and reported as a new obstacle (label ``range[k]`` then
  ``range[k].2``, ``range[k].3`` ...); a merged cluster gets a new ``k``. The earlier
  ellipses stay known: each report only adds.

What a range sensor cannot see stays unknown: the far side of an obstacle is fitted only once
it has been seen (a thin ellipse over the visible face until then), and anything narrower
than the gap between two rays at that range can pass between them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mission.enclosing import enclosing_ellipse
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.sensing import SensedObstacle, distance_to_ellipses

__all__ = ["DEFAULT_PAD_M", "RangeMapConfig", "RangeObstacleMap", "RangeScan"]

#: The default radius of the disc each return stands for (:class:`RangeMapConfig`).
DEFAULT_PAD_M = 15.0
#: Unit offsets of an octagon circumscribing the unit disc (its apothem is 1).
_OCTAGON = (np.stack([np.cos(np.arange(8) * math.pi / 4.0),
                      np.sin(np.arange(8) * math.pi / 4.0)], axis=1)
            / math.cos(math.pi / 8.0))
#: Khachiyan's stopping tolerance for range fits (containment is made exact afterwards):
#: 1e-2 gives an ellipse about 2 % larger in area than 1e-9, in 1 ms instead of 150.
_FIT_TOL = 1e-2


@dataclass(frozen=True, slots=True)
class RangeScan:
    """One sweep of a range sensor in local metres.

    ``bearings_rad`` (shape (n,)) are counter-clockwise from east (+x), ``ranges_m`` the
    measured ranges (NaN: no return in that sector), ``sector_rad`` the angular width of one
    sector, ``origin_m`` the sensor's position when the sweep was taken.
    """

    origin_m: Point
    bearings_rad: FloatArray
    ranges_m: FloatArray
    sector_rad: float

    def __post_init__(self) -> None:
        if self.bearings_rad.shape != self.ranges_m.shape or self.bearings_rad.ndim != 1:
            raise ValueError(f"bearings_rad and ranges_m must have one equal shape (n,), got "
                             f"{self.bearings_rad.shape} and {self.ranges_m.shape}")
        if not (math.isfinite(self.sector_rad) and self.sector_rad > 0.0):
            raise ValueError(f"sector_rad must be a finite number > 0, got {self.sector_rad!r}")

    def points_m(self) -> tuple[FloatArray, FloatArray]:
        """The returns as points, shape (m, 2), and their ranges, shape (m,)."""
        hit = np.isfinite(self.ranges_m)
        r = self.ranges_m[hit]
        b = self.bearings_rad[hit]
        pts = np.stack([self.origin_m[0] + r * np.cos(b), self.origin_m[1] + r * np.sin(b)],
                       axis=1)
        return pts, r

    def without(self, returns: NDArray[np.bool_]) -> RangeScan:
        """This scan with the returns marked in ``returns`` (a mask over :meth:`points_m`)
        turned into "no return"."""
        ranges = self.ranges_m.copy()
        ranges[np.nonzero(np.isfinite(self.ranges_m))[0][returns]] = np.nan
        return RangeScan(self.origin_m, self.bearings_rad, ranges, self.sector_rad)

    def adjacent_hits(self) -> NDArray[np.intp]:
        """Pairs ``(i, j)`` of returns (indices into :meth:`points_m`) of neighbouring
        sectors, shape (p, 2); the last and first sectors are neighbours when the sweep
        closes the circle."""
        idx = np.nonzero(np.isfinite(self.ranges_m))[0]
        pos = np.arange(len(idx))
        pairs = [np.stack([pos[:-1], pos[1:]], axis=1)[np.diff(idx) == 1]]
        n = len(self.ranges_m)
        closes = abs(n * self.sector_rad - 2.0 * math.pi) < 1e-6
        if closes and len(idx) > 1 and idx[0] == 0 and idx[-1] == n - 1:
            pairs.append(np.array([[len(idx) - 1, 0]]))
        return np.vstack(pairs).astype(np.intp).reshape(-1, 2)


@dataclass(frozen=True, slots=True)
class RangeMapConfig:
    """How returns become obstacles (module notes); lengths in metres."""

    r_safe_m: float
    #: radius of the disc each return stands for: range noise and quantisation, and room for
    #: what the next sweeps reveal (each growth past it is a new obstacle the route may
    #: conflict with: 15 m, against 5 m, took simulated multirotor flights 0-49 from 26 to
    #: 35 goals of 45 and from 371 to 313 holds; docs/range_sensing.md)
    pad_m: float = DEFAULT_PAD_M
    #: a cluster keeps one return per square cell of this side
    cell_m: float = 2.0
    #: the smallest link radius of a return
    min_gap_m: float = 10.0
    #: link radius per metre of the width between adjacent rays
    gap_factor: float = 1.5
    #: the most grazing angle (between ray and surface) at which adjacent returns of a
    #: sweep still link (the adaptive breakpoint's lambda)
    incidence_deg: float = 15.0

    def __post_init__(self) -> None:
        for name in ("r_safe_m", "pad_m", "cell_m", "min_gap_m", "gap_factor", "incidence_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not 0.0 < self.incidence_deg <= 90.0:
            raise ValueError(f"incidence_deg must be in (0, 90], got {self.incidence_deg!r}")
        if self.pad_m <= 0.0:
            raise ValueError(f"pad_m must be > 0 (each return stands for a disc), "
                             f"got {self.pad_m!r}")


@dataclass(slots=True, eq=False)
class _Cluster:
    ident: int
    points: FloatArray  # (k, 2)
    link_m: FloatArray  # (k,)
    fit: Ellipse | None = None
    version: int = 0
    lo: FloatArray = field(default_factory=lambda: np.zeros(2))
    hi: FloatArray = field(default_factory=lambda: np.zeros(2))
    #: the thinning grid's cells that hold a point
    cells: set[tuple[int, int]] = field(default_factory=set)

    def bound(self) -> None:
        self.lo = self.points.min(axis=0) - self.link_m.max()
        self.hi = self.points.max(axis=0) + self.link_m.max()


class RangeObstacleMap:
    """Obstacles fitted to the returns of every scan added (module notes).

    >>> rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0))
    >>> b = np.radians(np.arange(-10.0, 11.0, 5.0))  # five rays round east
    >>> new = rmap.add(RangeScan((0.0, 0.0), b, np.full(5, 100.0), math.radians(5.0)))
    >>> [o.label for o in new], rmap.add(RangeScan((0.0, 0.0), b, np.full(5, 100.0),
    ...                                            math.radians(5.0)))
    (['range[0]'], ())
    >>> all(new[0].real.value(100 * math.cos(x), 100 * math.sin(x)) < 1 for x in b)
    True
    """

    def __init__(self, config: RangeMapConfig, *, known: Sequence[Ellipse] = ()) -> None:
        self.config = config
        #: real outlines of the obstacles known from the start (their returns are dropped)
        self.known = tuple(known)
        self._known = EllipseArray(self.known)
        self._clusters: list[_Cluster] = []
        self._next = 0
        #: returns dropped as explained by a known obstacle
        self.explained = 0

    @property
    def obstacle_count(self) -> int:
        """Clusters held now (merged ones count once)."""
        return len(self._clusters)

    @property
    def point_count(self) -> int:
        """Returns kept over all clusters."""
        return sum(len(c.points) for c in self._clusters)

    def add(self, scan: RangeScan) -> tuple[SensedObstacle, ...]:
        """Add one scan's returns; the obstacles new or grown by it."""
        pts, rng = scan.points_m()
        cfg = self.config
        if len(pts) and len(self._known):
            mine = np.asarray((distance_to_ellipses(self._known, pts) <= cfg.pad_m).any(axis=1))
            self.explained += int(mine.sum())
            pts, rng = pts[~mine], rng[~mine]
            scan = scan.without(mine)
        if len(pts) == 0:
            return ()
        link = np.maximum(cfg.min_gap_m, cfg.gap_factor * rng * scan.sector_rad)
        groups = self._link(pts, link, self._breakpoints(scan, rng))
        changed: list[_Cluster] = []
        for new_idx, touched in groups:
            cluster = self._absorb(pts[new_idx], link[new_idx], touched)
            if cluster.fit is None or (
                    EllipseArray([cluster.fit]).values(pts[new_idx]) > 1.0).any():
                changed.append(cluster)
        out = []
        for cluster in changed:
            cluster.fit = self._fit(cluster.points)
            cluster.version += 1
            label = f"range[{cluster.ident}]" + (
                f".{cluster.version}" if cluster.version > 1 else "")
            out.append(SensedObstacle(label, cluster.fit, cluster.fit.inflated(cfg.r_safe_m)))
        return tuple(out)

    # -- clustering -----------------------------------------------------------------------
    def _breakpoints(self, scan: RangeScan, rng: FloatArray
                     ) -> tuple[NDArray[np.intp], FloatArray]:
        """Neighbouring returns of the sweep and the distance under which each pair links
        (the adaptive breakpoint, module notes)."""
        pairs = scan.adjacent_hits()
        cfg = self.config
        width = scan.sector_rad
        lam = math.radians(cfg.incidence_deg)
        factor = math.sin(width) / math.sin(lam - width) if lam > width else math.inf
        d_min = np.minimum(rng[pairs[:, 0]], rng[pairs[:, 1]]) if len(pairs) else np.zeros(0)
        return pairs, d_min * factor + cfg.min_gap_m

    def _link(self, pts: FloatArray, link: FloatArray,
              breakpoints: tuple[NDArray[np.intp], FloatArray]
              ) -> list[tuple[NDArray[np.intp], list[_Cluster]]]:
        """Groups of the new points (index arrays) with the clusters each group touches:
        the connected components of the graph of new points and held clusters."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        n = len(pts)
        d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        near = d <= np.maximum(link[:, None], link[None, :])
        pairs, reach = breakpoints
        near[pairs[:, 0], pairs[:, 1]] |= d[pairs[:, 0], pairs[:, 1]] <= reach
        lo = pts.min(axis=0) - link.max()
        hi = pts.max(axis=0) + link.max()
        candidates = [c for c in self._clusters
                      if not ((c.hi < lo).any() or (c.lo > hi).any())]
        touching = np.zeros((n, len(candidates)), dtype=bool)
        for k, cluster in enumerate(candidates):
            cp = cluster.points
            dc = np.hypot(pts[:, None, 0] - cp[None, :, 0], pts[:, None, 1] - cp[None, :, 1])
            touching[:, k] = (dc <= np.maximum(link[:, None], cluster.link_m[None, :])).any(axis=1)
        k = len(candidates)
        graph = np.zeros((n + k, n + k), dtype=bool)
        graph[:n, :n] = near
        graph[:n, n:] = touching
        _count, label = connected_components(csr_matrix(graph), directed=False)
        out = []
        for comp in np.unique(label[:n]):
            idx = np.nonzero(label[:n] == comp)[0].astype(np.intp)
            touched = [c for j, c in enumerate(candidates) if label[n + j] == comp]
            out.append((idx, touched))
        return out

    def _absorb(self, pts: FloatArray, link: FloatArray, touched: Sequence[_Cluster]
                ) -> _Cluster:
        """The cluster that now holds ``pts``: a new one, the one touched, or the merge."""
        if len(touched) == 1:
            cluster = touched[0]
        else:
            cluster = _Cluster(self._next, np.zeros((0, 2)), np.zeros(0))
            self._next += 1
            for old in touched:
                cluster.points = np.vstack([cluster.points, old.points])
                cluster.link_m = np.concatenate([cluster.link_m, old.link_m])
                cluster.cells |= old.cells
                self._clusters.remove(old)
            self._clusters.append(cluster)
        keep = self._thinned(cluster, pts)
        cluster.points = np.vstack([cluster.points, pts[keep]])
        cluster.link_m = np.concatenate([cluster.link_m, link[keep]])
        cluster.bound()
        return cluster

    def _thinned(self, cluster: _Cluster, pts: FloatArray) -> NDArray[np.bool_]:
        """Mask of the points of ``pts`` to keep: one per square cell of ``cell_m`` (a cell
        the cluster already holds a point in keeps none)."""
        cell = self.config.cell_m
        if cell <= 0.0:
            return np.ones(len(pts), dtype=bool)
        keys = np.floor(pts / cell).astype(np.int64)
        keep = np.zeros(len(pts), dtype=bool)
        for i, (kx, ky) in enumerate(keys.tolist()):
            if (kx, ky) not in cluster.cells:
                cluster.cells.add((kx, ky))
                keep[i] = True
        return keep

    def _fit(self, points: FloatArray) -> Ellipse:
        """The minimum enclosing ellipse of the octagons round every point (module notes)."""
        samples = (points[:, None, :] + self.config.pad_m * _OCTAGON[None, :, :]).reshape(-1, 2)
        return enclosing_ellipse(samples, tol=_FIT_TOL)
