"""A* on a uniform 8-connected grid (the paper's A* baseline, 1 km x 1 km cells).

Grid nodes sit at ``bounds_min + (i, j) * cell_m``. A node is blocked when it lies within
``cell_m * sqrt(2) / 2`` (times :data:`BLOCK_MARGIN`) of an inflated obstacle (exact
point-ellipse distance): every point of an edge between two neighbouring nodes is within
that distance of one of its ends, so an edge between two free nodes never enters an
obstacle. (Growing the semi-axes by that distance would not do: for an elongated ellipse
the grown ellipse does not contain every point within the distance.) Start and goal are
joined to the free nodes within ``connect_cells`` cells whose straight segment to them is
collision-free (exact test). The search uses the octile-distance heuristic (admissible
and consistent on this grid). The route is the node sequence as found, with collinear
nodes merged (length unchanged), and is verified like every route.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bench.baselines._common import Bounds, drop_collinear, finish, no_path
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.result import PlanResult
from mission.sensing import outside_distance_local

__all__ = ["BLOCK_MARGIN", "AStarParams", "blocked_mask", "plan"]

#: Safety factor on the node blocking distance.
BLOCK_MARGIN = 1.01
_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True, slots=True)
class AStarParams:
    """Grid A* parameters: cell size (m) and how far start/goal may be joined (cells)."""

    cell_m: float = 1000.0
    connect_cells: int = 3


def blocked_mask(obstacles: Sequence[Ellipse], x_m: NDArray[np.float64],
                 y_m: NDArray[np.float64], grow_m: float) -> NDArray[np.bool_]:
    """Mask, shape (len(y_m), len(x_m)), of grid nodes within ``grow_m`` of an obstacle.

    Exact: with ``sE = E + (s - 1) E`` and ``disc((s - 1) b) <= (s - 1) E <= disc((s - 1) a)``,
    the ellipse scaled by ``1 + grow_m / a`` holds only points within ``grow_m`` (blocked)
    and the one scaled by ``1 + grow_m / b`` holds all of them; nodes in the ring between
    the two get their exact distance (Eberly's bisection, batched over every ring node of
    every ellipse). For circles the ring is empty.
    """
    mask = np.zeros((len(y_m), len(x_m)), dtype=bool)
    ring_idx: list[tuple[NDArray[np.intp], NDArray[np.intp]]] = []
    ring_local: list[tuple[FloatArray, FloatArray, float, float]] = []
    for e in obstacles:
        scale = 1.0 + grow_m / min(e.a_m, e.b_m)
        r = max(e.a_m, e.b_m) * scale
        i0, i1 = np.searchsorted(x_m, [e.cx_m - r, e.cx_m + r])
        j0, j1 = np.searchsorted(y_m, [e.cy_m - r, e.cy_m + r])
        if i0 >= i1 or j0 >= j1:
            continue
        xx, yy = np.meshgrid(x_m[i0:i1], y_m[j0:j1])
        c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
        dx, dy = xx - e.cx_m, yy - e.cy_m
        lu, lv = dx * c + dy * s, dy * c - dx * s
        val = (lu / e.a_m) ** 2 + (lv / e.b_m) ** 2
        inner = 1.0 + grow_m / max(e.a_m, e.b_m)
        mask[j0:j1, i0:i1] |= val < inner * inner
        ring = (val < scale * scale) & (val >= inner * inner)
        if ring.any():
            jj, ii = np.nonzero(ring)
            ring_idx.append((jj + j0, ii + i0))
            ring_local.append((np.abs(lu[ring]), np.abs(lv[ring]), e.a_m, e.b_m))
    if ring_local:
        y0 = np.concatenate([t[0] for t in ring_local])
        y1 = np.concatenate([t[1] for t in ring_local])
        ea = np.concatenate([np.full(len(t[0]), t[2]) for t in ring_local])
        eb = np.concatenate([np.full(len(t[0]), t[3]) for t in ring_local])
        near = outside_distance_local(y0, y1, ea, eb) < grow_m
        jj = np.concatenate([t[0] for t in ring_idx])
        ii = np.concatenate([t[1] for t in ring_idx])
        mask[jj[near], ii[near]] = True
    return mask


def _joins(exact: EllipseArray, p: Point, x: NDArray[np.float64], y: NDArray[np.float64],
           free: NDArray[np.bool_], cell: float, reach: int) -> list[tuple[int, float]]:
    """Free nodes (flat index, distance) within ``reach`` cells of p, visible from p."""
    i = round((p[0] - x[0]) / cell)
    j = round((p[1] - y[0]) / cell)
    ii = np.arange(max(0, i - reach), min(len(x), i + reach + 1))
    jj = np.arange(max(0, j - reach), min(len(y), j + reach + 1))
    if not len(ii) or not len(jj):
        return []
    mi, mj = np.meshgrid(ii, jj)
    gi, gj = mi.ravel(), mj.ravel()
    ok = free[gj, gi]
    gi, gj = gi[ok], gj[ok]
    if not len(gi):
        return []
    ends = np.column_stack((x[gi], y[gj]))
    starts = np.repeat(np.array([p], dtype=float), len(ends), axis=0)
    if len(exact):
        vis = ~exact.segments_hit_matrix(starts, ends).any(axis=1)
        gi, gj, ends = gi[vis], gj[vis], ends[vis]
    d = np.hypot(ends[:, 0] - p[0], ends[:, 1] - p[1])
    return [(int(b) * len(x) + int(a), float(dd)) for a, b, dd in zip(gi, gj, d, strict=True)]


def plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *, bounds_m: Bounds,
         params: AStarParams | None = None) -> PlanResult:
    """Grid A* from start to goal around the inflated ``obstacles`` inside ``bounds_m``.

    >>> r = plan((500.0, 5000.0), (9500.0, 5000.0), [Ellipse(5000.0, 5000.0, 2000.0, 2000.0)],
    ...          bounds_m=(0.0, 0.0, 10000.0, 10000.0), params=AStarParams(cell_m=500.0))
    >>> r.ok, r.length_m > 9000.0 + 1000.0
    (True, True)
    """
    prm = params or AStarParams()
    h = prm.cell_m
    x = np.arange(bounds_m[0], bounds_m[2] + 1e-9, h)
    y = np.arange(bounds_m[1], bounds_m[3] + 1e-9, h)
    nx = len(x)
    exact = EllipseArray(obstacles)
    free = ~blocked_mask(obstacles, x, y, h * _SQRT2 / 2.0 * BLOCK_MARGIN)
    src = _joins(exact, start_m, x, y, free, h, prm.connect_cells)
    dst = dict(_joins(exact, goal_m, x, y, free, h, prm.connect_cells))
    if not src or not dst:
        return no_path("a*", "start or goal cannot be joined to a free grid node")
    gx, gy = goal_m
    flat_free = free.ravel()
    n = flat_free.size
    g = np.full(n + 1, np.inf)
    parent = np.full(n + 1, -1, dtype=np.int64)
    goal_id = n
    heap: list[tuple[float, float, int]] = []

    def heur(node: int) -> float:
        dx = abs(x[node % nx] - gx)
        dy = abs(y[node // nx] - gy)
        return float(max(dx, dy) + (_SQRT2 - 1.0) * min(dx, dy))

    for node, d in src:
        if d < g[node]:
            g[node] = d
            parent[node] = -2  # joined to the start
            heapq.heappush(heap, (d + heur(node), d, node))
    moves = [(1, 0, h), (-1, 0, h), (0, 1, h), (0, -1, h), (1, 1, h * _SQRT2),
             (1, -1, h * _SQRT2), (-1, 1, h * _SQRT2), (-1, -1, h * _SQRT2)]
    ny = len(y)
    closed = np.zeros(n + 1, dtype=bool)
    expanded = 0
    while heap:
        _f, gc, node = heapq.heappop(heap)
        if closed[node]:
            continue
        closed[node] = True
        if node == goal_id:
            break
        expanded += 1
        if node in dst:
            cand = gc + dst[node]
            if cand < g[goal_id]:
                g[goal_id] = cand
                parent[goal_id] = node
                heapq.heappush(heap, (cand, cand, goal_id))
        i, j = node % nx, node // nx
        for di, dj, cost in moves:
            a, b = i + di, j + dj
            if a < 0 or b < 0 or a >= nx or b >= ny:
                continue
            nb = b * nx + a
            if not flat_free[nb] or closed[nb]:
                continue
            ng = gc + cost
            if ng < g[nb]:
                g[nb] = ng
                parent[nb] = node
                heapq.heappush(heap, (ng + heur(nb), ng, nb))
    if not closed[goal_id]:
        return no_path("a*", "the grid does not connect start and goal", expanded)
    nodes: list[int] = []
    cur = int(parent[goal_id])
    while cur >= 0:
        nodes.append(cur)
        cur = int(parent[cur])
    nodes.reverse()
    pts = [start_m] + [(float(x[k % nx]), float(y[k // nx])) for k in nodes] + [goal_m]
    route = drop_collinear(np.array(pts, dtype=float))
    return finish("a*", route, exact, bounds_m, iterations=expanded,
                  message=f"{expanded} nodes expanded on a {nx} x {ny} grid")
