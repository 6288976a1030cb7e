"""Probabilistic roadmap (PRM), the classical version: sample, connect k nearest, Dijkstra.

``n_samples`` collision-free configurations are drawn uniformly in the bounds (rejection
sampling against the inflated ellipses) per 100 km x 100 km of map area (the count scales
with the area, so a 200 km map gets four times as many). Start and goal join the roadmap
like any sample. Each node is joined to its ``k_neighbours`` nearest nodes whenever the
straight segment is collision-free (exact segment/ellipse test, vectorised). The route is
the roadmap's shortest path as found, without shortcutting (the paper's classical PRM).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from bench.baselines._common import Bounds, finish, no_path
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.result import PlanResult

__all__ = ["PRMParams", "free_samples", "plan", "segments_free"]

_REF_AREA_M2 = 1e10  # 100 km x 100 km
_CHUNK = 4096


@dataclass(frozen=True, slots=True)
class PRMParams:
    """PRM parameters: samples per 100 km x 100 km, neighbours per node, rng seed."""

    n_samples: int = 1000
    k_neighbours: int = 10
    seed: int = 0


def free_samples(exact: EllipseArray, bounds_m: Bounds, n: int,
                 rng: np.random.Generator) -> FloatArray:
    """``n`` uniform samples in the bounds outside every ellipse, shape (n, 2)."""
    out: list[FloatArray] = []
    have = 0
    while have < n:
        m = max(64, 2 * (n - have))
        pts = np.column_stack((rng.uniform(bounds_m[0], bounds_m[2], m),
                               rng.uniform(bounds_m[1], bounds_m[3], m)))
        if len(exact):
            pts = pts[(exact.values(pts) >= 1.0).all(axis=1)]
        out.append(pts)
        have += len(pts)
    return np.vstack(out)[:n]


def segments_free(exact: EllipseArray, starts: FloatArray, ends: FloatArray) -> np.ndarray:
    """Mask of the segments (rows) that enter no ellipse, computed in chunks."""
    if not len(exact):
        return np.ones(len(starts), dtype=bool)
    out = np.empty(len(starts), dtype=bool)
    for k in range(0, len(starts), _CHUNK):
        out[k:k + _CHUNK] = ~exact.segments_hit_matrix(starts[k:k + _CHUNK],
                                                        ends[k:k + _CHUNK]).any(axis=1)
    return out


def plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *, bounds_m: Bounds,
         params: PRMParams | None = None) -> PlanResult:
    """PRM from start to goal around the inflated ``obstacles``.

    >>> r = plan((500.0, 5000.0), (9500.0, 5000.0), [Ellipse(5000.0, 5000.0, 2000.0, 2000.0)],
    ...          bounds_m=(0.0, 0.0, 10000.0, 10000.0), params=PRMParams(n_samples=20000))
    >>> r.ok
    True
    """
    prm = params or PRMParams()
    rng = np.random.default_rng(prm.seed)
    exact = EllipseArray(obstacles)
    area = (bounds_m[2] - bounds_m[0]) * (bounds_m[3] - bounds_m[1])
    n = max(50, round(prm.n_samples * area / _REF_AREA_M2))
    pts = np.vstack([np.array([start_m, goal_m], dtype=float),
                     free_samples(exact, bounds_m, n, rng)])
    k = min(prm.k_neighbours + 1, len(pts))
    _dist, idx = cKDTree(pts).query(pts, k=k)
    i = np.repeat(np.arange(len(pts)), k - 1)
    j = idx[:, 1:].ravel()
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    pairs = np.unique(np.column_stack((lo, hi)), axis=0)
    ok = segments_free(exact, pts[pairs[:, 0]], pts[pairs[:, 1]])
    pairs = pairs[ok]
    w = np.hypot(*(pts[pairs[:, 0]] - pts[pairs[:, 1]]).T)
    graph = coo_matrix((w, (pairs[:, 0], pairs[:, 1])), shape=(len(pts), len(pts))).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return no_path("prm", f"the roadmap ({len(pts)} nodes, {len(pairs)} edges) does not "
                              "connect start and goal")
    path = [1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    route = pts[path[::-1]]
    return finish("prm", route, exact, bounds_m,
                  message=f"{len(pts)} nodes, {len(pairs)} edges")
