"""The complete planner: the shortest collision-free path among ellipses.

Among convex obstacles the shortest path is made of tangent segments (start/goal to an
ellipse, and common tangents of two ellipses) and arcs of the ellipses' boundaries. This
module builds exactly that tangent graph and searches it with Dijkstra:

* **nodes**: start, goal, the tangent points from start and goal to every ellipse, and the
  touching points of the outer and inner common tangents of every pair of ellipses (found
  as the roots of the support-function difference ``h_i(n) -/+ h_j(+/-n)``, bracketed on a
  grid of directions and refined by bisection);
* **edges**: every tangent segment that enters no ellipse, and every boundary arc between
  neighbouring nodes of one ellipse that no other ellipse covers, weighted by the exact
  elliptic arc length (Gauss-Legendre).

The graph's shortest path length is the converged optimum (an arc-exact path). The route
returned is a polyline: each arc is replaced by the polygon of tangent lines at steps of at
most ``arc_step_rad`` (in the ellipse's parametric angle), which lies outside the ellipse;
its length exceeds the optimum by about ``arc_step_rad**2 / 12`` of the arc lengths (0.02%
at the default), and the result reports both. With ``arc_leg_m`` (a vehicle's shortest
useful leg) the polygon takes the most steps whose edges are all at least that long (at
least one per :data:`MAX_ARC_STEP_RAD`), so a flyable mission gets no waypoints closer than
the autopilot's acceptance radius along arcs; it falls back to finer steps only where the
coarse polygon's bulge would touch a neighbour.

**Only the obstacles that matter are used.** Any path of length at most ``L`` stays inside
the ellipse with foci start and goal and major axis ``L``; obstacles, nodes and edges
outside it are dropped. ``L`` starts a little above the straight-line distance and grows
until a path no longer than ``L`` is found, which is then optimal for the full world. The
graph lives on tangents to the obstacles grown by the same tiny planning pad SETG-TG uses,
so the analytic check of eq. (2) holds strictly. No path at an unbounded ``L`` means none
exists.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mission.geometry import Ellipse, EllipseArray, FloatArray, Point, path_length_m
from mission.result import PlanResult, PlanStatus
from mission.setg_tg import Bounds, endpoint_problem, planning_pad_m, verify_route

__all__ = ["DEFAULT_ARC_STEP_RAD", "MAX_ARC_STEP_RAD", "ArcSpacing", "OptimalPath", "as_fallback",
           "plan", "preload", "shortest_path"]

DEFAULT_ARC_STEP_RAD = 0.05
#: Largest parametric step of an arc's polygon when a minimum leg asks for long edges.
MAX_ARC_STEP_RAD = math.pi / 2
_GRID = 72
# The search limit starts at this multiple of the straight-line distance; its excess over
# that distance grows by _LIMIT_GROWTH until a path fits.
_FIRST_LIMIT = 1.03
_LIMIT_GROWTH = 2.0
_NEWTON = 5
_GOLDEN = 40
_MAX_ARC_BANS = 50
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
#: Search the tangent graph with A*, building it as the search reaches each ellipse
#: (False: build the whole graph at each limit and run Dijkstra; same optimum).
LAZY = True
#: Fewer relevant obstacles than this are searched eagerly: the lazy graph's batches have a
#: fixed cost that only pays off in large worlds (measured in docs/benchmarks.md, 13.4).
LAZY_MIN_OBSTACLES = 400


@dataclass(frozen=True, slots=True)
class ArcSpacing:
    """How an arc of the optimum becomes waypoints.

    ``step_rad`` is the finest parametric step used without a leg limit (and the default
    polygon), ``leg_m`` the shortest polygon edge wanted (a vehicle's minimum leg or twice
    its acceptance radius; 0 for none).

    >>> ArcSpacing().step_rad, ArcSpacing().leg_m
    (0.05, 0.0)
    """

    step_rad: float = DEFAULT_ARC_STEP_RAD
    leg_m: float = 0.0


@dataclass(frozen=True, eq=False)
class OptimalPath:
    """The optimum found: the flyable polyline and the arc-exact length it approximates."""

    polyline_m: FloatArray
    arc_length_m: float
    nodes: int
    edges: int
    obstacles_used: int


def _shape_terms(e: EllipseArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    a2, b2 = e.a * e.a, e.b * e.b
    mxx = a2 * e.cos**2 + b2 * e.sin**2
    mxy = (a2 - b2) * e.cos * e.sin
    myy = a2 * e.sin**2 + b2 * e.cos**2
    return mxx, mxy, myy


def _support(mxx: FloatArray, mxy: FloatArray, myy: FloatArray, nx: FloatArray,
             ny: FloatArray) -> FloatArray:
    return np.asarray(np.sqrt(np.maximum(mxx * nx * nx + 2 * mxy * nx * ny + myy * ny * ny, 0.0)))


def _param_angle(e: EllipseArray, idx: NDArray[np.intp], x: FloatArray,
                 y: FloatArray) -> FloatArray:
    dx, dy = x - e.cx[idx], y - e.cy[idx]
    u = (dx * e.cos[idx] + dy * e.sin[idx]) * e.inv_a[idx]
    v = (dy * e.cos[idx] - dx * e.sin[idx]) * e.inv_b[idx]
    return np.asarray(np.mod(np.arctan2(v, u), 2 * np.pi))


def _bitangents(e: EllipseArray, pi: NDArray[np.intp], pj: NDArray[np.intp]
                ) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
    """Common tangents of ellipse pairs (pi[p], pj[p]).

    Returns ``(ei, ej, pts_i, pts_j)``: for each tangent found, the two ellipses and the
    touching points, shape (t, 2) each.
    """
    mxx, mxy, myy = _shape_terms(e)
    alpha = np.linspace(0.0, 2 * np.pi, _GRID, endpoint=False)
    nx, ny = np.cos(alpha), np.sin(alpha)
    # The direction grid of the ellipses involved only (u), element for element the same
    # values as a grid over all of e.
    u, inv = np.unique(np.concatenate((pi, pj)), return_inverse=True)
    s_all = _support(mxx[u, None], mxy[u, None], myy[u, None], nx, ny)  # (|u|, G)
    d_all = e.cx[u, None] * nx + e.cy[u, None] * ny
    ri, rj = inv[:len(pi)], inv[len(pi):]
    out_i: list[NDArray[np.intp]] = []
    out_j: list[NDArray[np.intp]] = []
    out_pi: list[FloatArray] = []
    out_pj: list[FloatArray] = []
    common = d_all[ri] - d_all[rj] + s_all[ri]
    rho = np.maximum(e.a, e.b) ** 2 / np.minimum(e.a, e.b)
    bend = (np.hypot(e.cx[pi] - e.cx[pj], e.cy[pi] - e.cy[pj]) + rho[pi] + rho[pj])[:, None]
    s_j = s_all[rj]
    step = 2 * np.pi / _GRID
    for inner in (False, True):
        sgn = 1.0 if inner else -1.0
        f = common + sgn * s_j
        f_next = np.roll(f, -1, axis=1)
        rows, cols = np.nonzero((f > 0) != (f_next > 0))
        lo = alpha[cols]
        hi = lo + step
        f_lo, f_hi = f[rows, cols], f_next[rows, cols]
        # Two roots inside one grid cell leave no sign change: look at the grid points
        # where |f| is small enough for a hidden root pair (|f''| <= |c_i - c_j| + the
        # largest radius of curvature a^2 / b of each ellipse, so a minimum below zero
        # within one step needs |f| <= f''max step^2 / 2) and f has a local extremum toward
        # zero; find the extremum (golden section) and split there if f crosses zero.
        er, ec = np.nonzero(np.abs(f) <= bend * (0.5 * step * step))
        if er.size:
            fe = f[er, ec]
            sg_e = np.where(fe > 0, 1.0, -1.0)
            keep = ((sg_e * fe <= sg_e * f[er, (ec - 1) % _GRID])
                    & (sg_e * fe <= sg_e * f_next[er, ec]))
            er, ec, sg_e = er[keep], ec[keep], sg_e[keep]
        if er.size:
            br, blo, bhi, bflo, bfhi = _split_double_roots(e, pi[er], pj[er], sgn, alpha[ec],
                                                           step, sg_e, mxx, mxy, myy)
            rows = np.concatenate((rows, er[br]))
            lo, hi = np.concatenate((lo, blo)), np.concatenate((hi, bhi))
            f_lo, f_hi = np.concatenate((f_lo, bflo)), np.concatenate((f_hi, bfhi))
        if rows.size == 0:
            continue
        ii, jj = pi[rows], pj[rows]
        dcx, dcy = e.cx[ii] - e.cx[jj], e.cy[ii] - e.cy[jj]
        axx, axy, ayy = mxx[ii], mxy[ii], myy[ii]
        bxx, bxy, byy = mxx[jj], mxy[jj], myy[jj]
        # Start at the secant root of the bracketing cell, then safeguarded Newton steps
        # on f(al) = dc . n + S_i(n) +/- S_j(n), with dS/dal = n^T M n' / S.
        al = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        for _ in range(_NEWTON):
            cx, cy = np.cos(al), np.sin(al)
            si = _support(axx, axy, ayy, cx, cy)
            sj = _support(bxx, bxy, byy, cx, cy)
            fv = dcx * cx + dcy * cy + si + sgn * sj
            same = (fv > 0) == (f_lo > 0)
            lo, f_lo = np.where(same, al, lo), np.where(same, fv, f_lo)
            hi, f_hi = np.where(same, hi, al), np.where(same, f_hi, fv)
            dsi = (-(axx * cx + axy * cy) * cy + (axy * cx + ayy * cy) * cx) / si
            dsj = (-(bxx * cx + bxy * cy) * cy + (bxy * cx + byy * cy) * cx) / sj
            df = -dcx * cy + dcy * cx + dsi + sgn * dsj
            with np.errstate(divide="ignore", invalid="ignore"):
                nxt = al - fv / df
            # (inclusive: a root on a grid point, e.g. identical ellipses in a row, sits
            # exactly on the bracket's end)
            al = np.where(np.isfinite(nxt) & (nxt >= lo) & (nxt <= hi), nxt, 0.5 * (lo + hi))
        f_al = np.abs(_pair_f(e, ii, jj, sgn, al, mxx, mxy, myy))
        al = np.where(np.abs(f_lo) < f_al, lo, al)
        f_al = np.minimum(f_al, np.abs(f_lo))
        al = np.where(np.abs(f_hi) < f_al, hi, al)
        cx, cy = np.cos(al), np.sin(al)
        si = _support(mxx[ii], mxy[ii], myy[ii], cx, cy)
        sj = _support(mxx[jj], mxy[jj], myy[jj], cx, cy)
        p_i = np.column_stack((e.cx[ii] + (mxx[ii] * cx + mxy[ii] * cy) / si,
                               e.cy[ii] + (mxy[ii] * cx + myy[ii] * cy) / si))
        side = -1.0 if inner else 1.0
        p_j = np.column_stack((e.cx[jj] + side * (mxx[jj] * cx + mxy[jj] * cy) / sj,
                               e.cy[jj] + side * (mxy[jj] * cx + myy[jj] * cy) / sj))
        out_i.append(ii)
        out_j.append(jj)
        out_pi.append(p_i)
        out_pj.append(p_j)
    if not out_i:
        empty = np.zeros((0, 2))
        return np.zeros(0, np.intp), np.zeros(0, np.intp), empty, empty
    return (np.concatenate(out_i), np.concatenate(out_j), np.vstack(out_pi), np.vstack(out_pj))


def _pair_f(e: EllipseArray, ii: NDArray[np.intp], jj: NDArray[np.intp], sgn: float,
            al: FloatArray, mxx: FloatArray, mxy: FloatArray, myy: FloatArray) -> FloatArray:
    cx, cy = np.cos(al), np.sin(al)
    return np.asarray(
        (e.cx[ii] - e.cx[jj]) * cx + (e.cy[ii] - e.cy[jj]) * cy
        + _support(mxx[ii], mxy[ii], myy[ii], cx, cy)
        + sgn * _support(mxx[jj], mxy[jj], myy[jj], cx, cy)
    )


def _split_double_roots(
    e: EllipseArray, ii: NDArray[np.intp], jj: NDArray[np.intp], sgn: float,
    centre: FloatArray, step: float, sign: FloatArray, mxx: FloatArray, mxy: FloatArray,
    myy: FloatArray,
) -> tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray, FloatArray]:
    """Brackets of root pairs hidden between two grid points.

    For each candidate (a grid point ``centre`` where ``sign * f`` has a local minimum), the
    minimum of ``sign * f`` on ``[centre - step, centre + step]`` is found by golden section;
    where ``f`` has the other sign there, the two brackets ``[left, min]`` and
    ``[min, right]`` are returned as ``(candidate index, lo, hi, f(lo), f(hi))``.
    """
    a, b = centre - step, centre + step
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc = sign * _pair_f(e, ii, jj, sgn, c, mxx, mxy, myy)
    fd = sign * _pair_f(e, ii, jj, sgn, d, mxx, mxy, myy)
    for _ in range(_GOLDEN):
        left = fc < fd  # the minimum is in [a, d]
        a = np.where(left, a, c)
        b = np.where(left, d, b)
        c_new = np.where(left, b - g * (b - a), d)
        d_new = np.where(left, c, a + g * (b - a))
        fresh = sign * _pair_f(e, ii, jj, sgn, np.where(left, c_new, d_new), mxx, mxy, myy)
        fc, fd = np.where(left, fresh, fd), np.where(left, fc, fresh)
        c, d = c_new, d_new
    at = 0.5 * (a + b)
    f_at = _pair_f(e, ii, jj, sgn, at, mxx, mxy, myy)
    crosses = np.flatnonzero(sign * f_at < 0)
    lo0 = centre[crosses] - step
    hi0 = centre[crosses] + step
    f_left = _pair_f(e, ii[crosses], jj[crosses], sgn, lo0, mxx, mxy, myy)
    f_right = _pair_f(e, ii[crosses], jj[crosses], sgn, hi0, mxx, mxy, myy)
    mid, f_mid = at[crosses], f_at[crosses]
    idx = np.concatenate((crosses, crosses))
    return (idx, np.concatenate((lo0, mid)), np.concatenate((mid, hi0)),
            np.concatenate((f_left, f_mid)), np.concatenate((f_mid, f_right)))


def _arc_lengths(e: EllipseArray, idx: NDArray[np.intp], phi0: FloatArray,
                 dphi: FloatArray) -> FloatArray:
    half = 0.5 * dphi
    t = phi0[:, None] + half[:, None] * (_GL_X[None, :] + 1.0)
    speed = np.sqrt((e.a[idx, None] * np.sin(t)) ** 2 + (e.b[idx, None] * np.cos(t)) ** 2)
    return np.asarray(half * (speed * _GL_W[None, :]).sum(axis=1))


def _arc_points(e: EllipseArray, idx: NDArray[np.intp], phi: FloatArray,
                radius: float | FloatArray = 1.0) -> FloatArray:
    """Points at parametric angles ``phi`` (shape (r, s)) on ellipses idx (shape (r,))."""
    u = e.a[idx, None] * np.cos(phi) * radius
    v = e.b[idx, None] * np.sin(phi) * radius
    c, s = e.cos[idx, None], e.sin[idx, None]
    return np.stack((e.cx[idx, None] + u * c - v * s, e.cy[idx, None] + u * s + v * c), axis=-1)


def _neighbours(e: EllipseArray) -> list[NDArray[np.intp]]:
    """For each ellipse, the others whose bounding circles meet its bounding circle (sorted).

    A KD-tree over the centres finds the candidate pairs (centres closer than twice the
    largest radius) in O(m log m) instead of the m x m distance matrix.
    """
    from scipy.spatial import cKDTree  # lazy: scipy.spatial is a heavy import

    m = len(e)
    centres = np.column_stack((e.cx, e.cy))
    pairs = cKDTree(centres).query_pairs(2.0 * float(e.radius.max()), output_type="ndarray")
    out: list[NDArray[np.intp]] = [np.zeros(0, dtype=np.intp) for _ in range(m)]
    if len(pairs) == 0:
        return out
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(e.cx[i] - e.cx[j], e.cy[i] - e.cy[j])
    near = d < (e.radius[i] + e.radius[j])
    i, j = i[near], j[near]
    rows = np.concatenate((i, j))
    cols = np.concatenate((j, i))
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    cuts = np.searchsorted(rows, np.arange(m + 1))
    for k in range(m):
        out[k] = cols[cuts[k]:cuts[k + 1]].astype(np.intp)
    return out


_PAIR_CHUNK = 20_000


def _sorted_contains(sorted_keys: NDArray[np.int64], query: NDArray[np.int64]
                     ) -> NDArray[np.bool_]:
    """Whether each ``query`` value is in the sorted array ``sorted_keys``."""
    if sorted_keys.size == 0:
        return np.zeros(query.shape, dtype=bool)
    pos = np.minimum(np.searchsorted(sorted_keys, query), sorted_keys.size - 1)
    return np.asarray(sorted_keys[pos] == query)


class _TangentCache:
    """Common tangents of ellipse pairs, computed once per pair across search limits.

    :func:`shortest_path` solves with growing limits; every pair close enough at one limit
    is close enough at the next, so its tangents (which depend on the two ellipses only)
    are kept. Pairs are computed in chunks of :data:`_PAIR_CHUNK` to bound the memory of
    the direction grid.
    """

    def __init__(self, padded: EllipseArray) -> None:
        self.padded = padded
        self.n = len(padded)
        self.keys = np.zeros(0, dtype=np.int64)  # sorted keys of the pairs computed
        self.tkey = np.zeros(0, dtype=np.int64)  # pair key of each tangent
        self.ti = np.zeros(0, dtype=np.intp)
        self.tj = np.zeros(0, dtype=np.intp)
        self.pi = np.zeros((0, 2))
        self.pj = np.zeros((0, 2))
        self._endpoints: tuple[Point, Point, FloatArray, FloatArray] | None = None

    def endpoint_distances(self, start: Point, goal: Point) -> tuple[FloatArray, FloatArray]:
        """Distances from start and from goal to every padded ellipse (computed once)."""
        if self._endpoints is None or self._endpoints[:2] != (start, goal):
            from mission.constraints import ellipse_distance  # (no cycle: a leaf module)

            n = self.n
            every = np.arange(n, dtype=np.intp)
            d_s = ellipse_distance(np.tile(np.asarray(start, dtype=float), (n, 1)),
                                   self.padded, every)
            d_g = ellipse_distance(np.tile(np.asarray(goal, dtype=float), (n, 1)),
                                   self.padded, every)
            self._endpoints = (start, goal, d_s, d_g)
        return self._endpoints[2], self._endpoints[3]

    def tangents(self, rel: NDArray[np.intp], pi: NDArray[np.intp], pj: NDArray[np.intp]
                 ) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
        """:func:`_bitangents` of the pairs ``(rel[pi], rel[pj])``, in local indices."""
        gi, gj = rel[pi].astype(np.int64), rel[pj].astype(np.int64)
        key = gi * self.n + gj
        new = ~_sorted_contains(self.keys, key)
        if new.any():
            ni, nj = gi[new].astype(np.intp), gj[new].astype(np.intp)
            parts = [_bitangents(self.padded, ni[c:c + _PAIR_CHUNK], nj[c:c + _PAIR_CHUNK])
                     for c in range(0, len(ni), _PAIR_CHUNK)]
            ei = np.concatenate([p[0] for p in parts])
            ej = np.concatenate([p[1] for p in parts])
            self.ti = np.concatenate((self.ti, ei))
            self.tj = np.concatenate((self.tj, ej))
            self.pi = np.vstack([self.pi] + [p[2] for p in parts])
            self.pj = np.vstack([self.pj] + [p[3] for p in parts])
            self.tkey = np.concatenate((self.tkey, ei.astype(np.int64) * self.n + ej))
            self.keys = np.union1d(self.keys, key[new])
        sel = _sorted_contains(np.sort(key), self.tkey)
        li = np.searchsorted(rel, self.ti[sel]).astype(np.intp)
        lj = np.searchsorted(rel, self.tj[sel]).astype(np.intp)
        return li, lj, self.pi[sel], self.pj[sel]


class _Grid:
    """A uniform grid over the ellipses' bounding squares, for point-in-ellipse probes."""

    def __init__(self, e: EllipseArray) -> None:
        self.e = e
        x0 = float((e.cx - e.radius).min())
        y0 = float((e.cy - e.radius).min())
        x1 = float((e.cx + e.radius).max())
        y1 = float((e.cy + e.radius).max())
        extent = max(x1 - x0, y1 - y0, 1e-9)
        self.h = max(2.0 * float(np.median(e.radius)), extent / 512.0)
        self.x0, self.y0 = x0, y0
        self.nx = int((x1 - x0) // self.h) + 1
        self.ny = int((y1 - y0) // self.h) + 1
        i0 = ((e.cx - e.radius - x0) // self.h).astype(np.intp)
        i1 = ((e.cx + e.radius - x0) // self.h).astype(np.intp)
        j0 = ((e.cy - e.radius - y0) // self.h).astype(np.intp)
        j1 = ((e.cy + e.radius - y0) // self.h).astype(np.intp)
        wx, wy = i1 - i0 + 1, j1 - j0 + 1
        count = wx * wy
        owner = np.repeat(np.arange(len(e), dtype=np.intp), count)
        local = np.arange(int(count.sum()), dtype=np.intp) - np.repeat(np.cumsum(count) - count,
                                                                        count)
        ci = i0[owner] + local // wy[owner]
        cj = j0[owner] + local % wy[owner]
        cell = ci * self.ny + cj
        order = np.argsort(cell, kind="stable")
        self.members = owner[order]
        self.starts = np.searchsorted(cell[order], np.arange(self.nx * self.ny + 1))

    def inside_any(self, pts: FloatArray) -> NDArray[np.bool_]:
        """Whether each point lies strictly inside some ellipse, shape (n,)."""
        ci = np.clip(((pts[:, 0] - self.x0) // self.h).astype(np.intp), 0, self.nx - 1)
        cj = np.clip(((pts[:, 1] - self.y0) // self.h).astype(np.intp), 0, self.ny - 1)
        cell = ci * self.ny + cj
        lo, hi = self.starts[cell], self.starts[cell + 1]
        count = hi - lo
        owner = np.repeat(np.arange(len(pts), dtype=np.intp), count)
        if owner.size == 0:
            return np.zeros(len(pts), dtype=bool)
        local = np.arange(owner.size, dtype=np.intp) - np.repeat(np.cumsum(count) - count, count)
        k = self.members[lo[owner] + local]
        e = self.e
        dx, dy = pts[owner, 0] - e.cx[k], pts[owner, 1] - e.cy[k]
        u = (dx * e.cos[k] + dy * e.sin[k]) * e.inv_a[k]
        v = (dy * e.cos[k] - dx * e.sin[k]) * e.inv_b[k]
        hit = np.zeros(len(pts), dtype=bool)
        hit[owner[u * u + v * v < 1.0]] = True
        return hit


_MAX_PROBES = 64
_SEGMENT_CHUNK = 100_000


def _van_der_corput(k: int) -> float:
    """The k-th point (k >= 1) of the base-2 van der Corput sequence."""
    x, denom = 0.0, 1.0
    while k:
        denom *= 2.0
        k, bit = divmod(k, 2)
        x += bit / denom
    return x


def _segments_hit_any(e: EllipseArray, grid: _Grid, starts: FloatArray, ends: FloatArray
                      ) -> NDArray[np.bool_]:
    """:meth:`EllipseArray.segments_hit_any` for many segments, in two phases.

    Probe points along each segment (about one per grid cell, at most 64, in rounds) that
    fall inside an ellipse prove the segment blocked at the cost of a grid lookup; only the
    segments no probe blocks get the exact test against every ellipse (so the answer is
    exactly the exact test's).
    """
    n = len(starts)
    out = np.zeros(n, dtype=bool)
    if n == 0 or len(e) == 0:
        return out
    length = np.hypot(ends[:, 0] - starts[:, 0], ends[:, 1] - starts[:, 1])
    probes = np.clip(np.ceil(length / grid.h).astype(np.intp), 1, _MAX_PROBES)
    # Round k probes every segment still open at the k-th point of the van der Corput
    # sequence (1/2, 1/4, 3/4, 1/8, ...): blocked segments mostly drop out in the first
    # rounds, and after p rounds a segment's probes are at most 2/p of it apart.
    # (in chunks of segments: a grid lookup expands each probe to the cell's members)
    for c0 in range(0, n, _SEGMENT_CHUNK):
        active = np.arange(c0, min(n, c0 + _SEGMENT_CHUNK), dtype=np.intp)
        for k in range(1, _MAX_PROBES + 1):
            active = active[(probes[active] >= k) & ~out[active]]
            if active.size == 0:
                break
            t = _van_der_corput(k)
            pts = starts[active] + t * (ends[active] - starts[active])
            out[active[grid.inside_any(pts)]] = True
    rest = np.flatnonzero(~out)
    chunk = max(1, 2_000_000 // len(e))
    for c0 in range(0, len(rest), chunk):
        idx = rest[c0:c0 + chunk]
        out[idx] = e.segments_hit_any(starts[idx], ends[idx])
    return out


def _csr(lists: list[NDArray[np.intp]]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Lists of indices as (flat, starts): list k is ``flat[starts[k]:starts[k + 1]]``."""
    counts = np.array([len(x) for x in lists], dtype=np.intp)
    starts = np.concatenate(([0], np.cumsum(counts))).astype(np.intp)
    flat = np.concatenate(lists).astype(np.intp) if len(lists) else np.zeros(0, np.intp)
    return flat, starts


def _detour_within(start: Point, goal: Point, p_i: FloatArray, p_j: FloatArray,
                   limit_m: float) -> NDArray[np.bool_]:
    """Which tangents ``p_i -> p_j`` (either way round) a route from ``start`` to ``goal``
    within ``limit_m`` can use: the shortest path through both ends is no longer."""
    sx, sy = start
    gx, gy = goal
    between = np.hypot(p_i[:, 0] - p_j[:, 0], p_i[:, 1] - p_j[:, 1])
    one_way = (np.hypot(p_i[:, 0] - sx, p_i[:, 1] - sy) + between
               + np.hypot(p_j[:, 0] - gx, p_j[:, 1] - gy))
    other_way = (np.hypot(p_j[:, 0] - sx, p_j[:, 1] - sy) + between
                 + np.hypot(p_i[:, 0] - gx, p_i[:, 1] - gy))
    return np.asarray(np.minimum(one_way, other_way) <= limit_m)


def _inside_neighbour(e: EllipseArray, nb_flat: NDArray[np.intp], nb_start: NDArray[np.intp],
                      owner: NDArray[np.intp], pts: FloatArray) -> NDArray[np.bool_]:
    """Whether each point (on ellipse ``owner[i]``) lies strictly inside one of that
    ellipse's neighbours (eq. 2 < 1), shape (n,); in chunks of point-neighbour pairs."""
    out = np.zeros(len(pts), dtype=bool)
    if len(pts) == 0:
        return out
    cnt = nb_start[owner + 1] - nb_start[owner]
    cum = np.cumsum(cnt)
    first, total = 0, len(pts)
    while first < total:
        base = int(cum[first - 1]) if first else 0
        last = max(first + 1, int(np.searchsorted(cum, base + 1_000_000, side="right")))
        c = cnt[first:last]
        row = np.repeat(np.arange(first, last, dtype=np.intp), c)
        if row.size:
            local = np.arange(row.size, dtype=np.intp) - np.repeat(np.cumsum(c) - c, c)
            k = nb_flat[nb_start[owner[row]] + local]
            dx, dy = pts[row, 0] - e.cx[k], pts[row, 1] - e.cy[k]
            u = (dx * e.cos[k] + dy * e.sin[k]) * e.inv_a[k]
            v = (dy * e.cos[k] - dx * e.sin[k]) * e.inv_b[k]
            out[row[u * u + v * v < 1.0]] = True
        first = last
    return out


def _solve_bounded(start: Point, goal: Point, exact: EllipseArray, padded: EllipseArray,
                   bounds_m: Bounds | None, limit_m: float, arc: ArcSpacing,
                   cache: _TangentCache | None = None) -> OptimalPath | None:
    """Shortest path no longer than ``limit_m`` (None when there is none)."""
    sx, sy = start
    gx, gy = goal
    # Obstacles that can matter: a path that touches obstacle k is no shorter than
    # dist(S, k) + dist(k, G) (exact point-to-ellipse distances to the padded ellipses, no
    # larger than to the exact ones).
    if cache is None:
        cache = _TangentCache(padded)
    d_s, d_g = cache.endpoint_distances(start, goal)
    rel = np.flatnonzero(d_s + d_g <= limit_m)
    ex = exact.subset(rel)
    pd = padded.subset(rel)
    m = len(rel)

    # ---- nodes ------------------------------------------------------------------------
    node_xy: list[FloatArray] = [np.array([start, goal])]
    node_ell: list[NDArray[np.intp]] = [np.array([-1, -1], dtype=np.intp)]
    seg_u: list[NDArray[np.intp]] = []
    seg_v: list[NDArray[np.intp]] = []
    count = 2
    # start/goal tangents
    for which, p in ((0, start), (1, goal)):
        pts: list[Point] = []
        ells: list[int] = []
        for k in range(m):
            tp = pd.tangent_points(k, p)
            if tp:
                pts.extend(tp)
                ells.extend((k, k))
        if pts:
            node_xy.append(np.array(pts))
            node_ell.append(np.array(ells, dtype=np.intp))
            ids = np.arange(count, count + len(pts), dtype=np.intp)
            seg_u.append(np.full(len(pts), which, dtype=np.intp))
            seg_v.append(ids)
            count += len(pts)
    seg_u.append(np.array([0], dtype=np.intp))
    seg_v.append(np.array([1], dtype=np.intp))
    if m >= 2:
        pi, pj = np.triu_indices(m, k=1)
        # A common tangent of (i, j) is on a path no shorter than S -> circle i ->
        # circle j -> G (bounding circles, either order): drop pairs beyond the limit.
        r = pd.radius
        cs, cg = d_s[rel], d_g[rel]
        cij = np.maximum(np.hypot(pd.cx[pi] - pd.cx[pj], pd.cy[pi] - pd.cy[pj])
                         - r[pi] - r[pj], 0.0)
        pair_lb = np.minimum(cs[pi] + cg[pj], cs[pj] + cg[pi]) + cij
        close = pair_lb <= limit_m
        pi, pj = pi[close], pj[close]
        # Pairs whose bounding circles both meet the focal region: prune on the pair's
        # best possible detour through both.
        ei, ej, p_i, p_j = cache.tangents(rel.astype(np.intp), pi.astype(np.intp),
                                          pj.astype(np.intp))
        if len(ei):
            keep = _detour_within((sx, sy), (gx, gy), p_i, p_j, limit_m)
            ei, ej, p_i, p_j = ei[keep], ej[keep], p_i[keep], p_j[keep]
            t = len(ei)
            node_xy.extend((p_i, p_j))
            node_ell.extend((ei, ej))
            seg_u.append(np.arange(count, count + t, dtype=np.intp))
            seg_v.append(np.arange(count + t, count + 2 * t, dtype=np.intp))
            count += 2 * t
    xy = np.vstack(node_xy)
    ell = np.concatenate(node_ell)
    su = np.concatenate(seg_u)
    sv = np.concatenate(seg_v)

    # ---- node validity: focal bound, bounds, not inside another obstacle ----------------
    focal = np.hypot(xy[:, 0] - sx, xy[:, 1] - sy) + np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)
    valid = focal <= limit_m * (1 + 1e-12) + 1e-9
    valid[:2] = True
    if bounds_m is not None:
        valid &= ((xy[:, 0] >= bounds_m[0]) & (xy[:, 0] <= bounds_m[2])
                  & (xy[:, 1] >= bounds_m[1]) & (xy[:, 1] <= bounds_m[3]))
    neigh = _neighbours(ex) if m else []
    on_ell = np.flatnonzero((ell >= 0) & valid)
    nb_flat, nb_start = _csr(neigh)
    if m:
        valid[on_ell[_inside_neighbour(ex, nb_flat, nb_start, ell[on_ell], xy[on_ell])]] = False

    # ---- segment edges ----------------------------------------------------------------
    good = valid[su] & valid[sv]
    su, sv = su[good], sv[good]
    seg_len = np.hypot(xy[sv, 0] - xy[su, 0], xy[sv, 1] - xy[su, 1])
    to_s = np.hypot(xy[:, 0] - sx, xy[:, 1] - sy)
    to_g = np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)
    lb = np.minimum(to_s[su] + to_g[sv], to_s[sv] + to_g[su]) + seg_len
    good = lb <= limit_m * (1 + 1e-12) + 1e-9
    su, sv, seg_len = su[good], sv[good], seg_len[good]
    if m and len(su):
        free = ~_segments_hit_any(ex, _Grid(ex), xy[su], xy[sv])
        su, sv, seg_len = su[free], sv[free], seg_len[free]

    # ---- arc edges ----------------------------------------------------------------------
    used = np.zeros(len(xy), dtype=bool)
    used[su] = True
    used[sv] = True
    on_ell = np.flatnonzero((ell >= 0) & valid & used)
    phi = _param_angle(pd, ell[on_ell], xy[on_ell, 0], xy[on_ell, 1])
    order = np.lexsort((phi, ell[on_ell]))
    nodes_sorted = on_ell[order]
    phi_sorted = phi[order]
    ell_sorted = ell[nodes_sorted]
    # Each node's successor counter-clockwise on its own ellipse (cyclic within a group).
    n_sorted = len(nodes_sorted)
    first = np.ones(n_sorted, dtype=bool)
    first[1:] = ell_sorted[1:] != ell_sorted[:-1]
    group_start = np.maximum.accumulate(np.where(first, np.arange(n_sorted), 0))
    last = np.ones(n_sorted, dtype=bool)
    last[:-1] = first[1:]
    nxt = np.where(last, group_start, np.arange(n_sorted) + 1)
    multi = nxt != np.arange(n_sorted)  # groups of one node have no arc
    au = nodes_sorted[multi]
    av = nodes_sorted[nxt[multi]]
    ae = ell_sorted[multi]
    a0 = phi_sorted[multi]
    ad = np.mod(phi_sorted[nxt[multi]] - a0, 2 * np.pi)
    if len(au):
        ok = np.ones(len(au), dtype=bool)  # coincident nodes are joined by a 0-length arc
        # An arc covered by another obstacle (overlaps) or leaving the bounds is no edge.
        samples = 12
        frac = (np.arange(samples) + 0.5) / samples
        arc_pts = _arc_points(pd, ae, a0[:, None] + ad[:, None] * frac[None, :])  # (r, s, 2)
        if bounds_m is not None:
            inb = ((arc_pts[..., 0] >= bounds_m[0]) & (arc_pts[..., 0] <= bounds_m[2])
                   & (arc_pts[..., 1] >= bounds_m[1])
                   & (arc_pts[..., 1] <= bounds_m[3])).all(axis=1)
            ok &= inb
        covered = _inside_neighbour(ex, nb_flat, nb_start, np.repeat(ae, samples),
                                    arc_pts.reshape(-1, 2))
        ok &= ~covered.reshape(len(ae), samples).any(axis=1)
        au, av, ae, a0, ad = au[ok], av[ok], ae[ok], a0[ok], ad[ok]
        alen = _arc_lengths(pd, ae, a0, ad)
    else:
        alen = np.zeros(0)

    # ---- search -------------------------------------------------------------------------
    from scipy.sparse import coo_matrix  # lazy: 0.2 s of import, needed only here
    from scipy.sparse.csgraph import dijkstra

    # Arc edges were checked on samples; an arc whose flyable polygon cannot be made free
    # (the arc itself grazes a neighbour between samples) is removed and the search redone.
    n = len(xy)
    arc_ok = np.ones(len(au), dtype=bool)
    for _ in range(_MAX_ARC_BANS):
        rows_all = np.concatenate((su, au[arc_ok]))
        cols_all = np.concatenate((sv, av[arc_ok]))
        w_all = np.maximum(np.concatenate((seg_len, alen[arc_ok])), 1e-12)
        graph = coo_matrix((w_all, (rows_all, cols_all)), shape=(n, n)).tocsr()
        dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
        total = float(dist[1])
        if not math.isfinite(total) or total > limit_m * (1 + 1e-9):
            return None
        path = [1]
        while path[-1] != 0:
            path.append(int(pred[path[-1]]))
        path.reverse()
        # Between two nodes of one ellipse there may be two arcs (both ways round, when the
        # ellipse has only those two nodes): keep the shorter, the one Dijkstra used.
        arcs: dict[tuple[int, int], int] = {}
        for i in np.flatnonzero(arc_ok):
            u, v = int(au[i]), int(av[i])
            other = arcs.get((v, u))
            if other is not None:
                if alen[i] >= alen[other]:
                    continue
                del arcs[(v, u)]
            arcs[(u, v)] = int(i)
        built = _to_polyline(pd, ex, xy, path, arcs, (ae, a0, ad), arc, bounds_m)
        if isinstance(built, int):
            arc_ok[built] = False
            continue
        return OptimalPath(built, total, int(valid.sum()), len(su) + int(arc_ok.sum()), m)
    return None


_Stored = tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp], NDArray[np.intp],
                FloatArray, FloatArray]


class _PairStore(_TangentCache):
    """Common tangents kept per ellipse across search limits, for :class:`_LazyRound`.

    :meth:`tangents_of` returns the tangents of the pairs ``(k, j)`` asked for (global
    indices; each pair is computed as ``(min, max)``, so the values do not depend on which
    ellipse asked), computing in one batch only the pairs each ``k`` has not asked for before.
    """

    def __init__(self, padded: EllipseArray) -> None:
        super().__init__(padded)
        # per ellipse: (partners asked for, then per tangent: partner, ei, ej, p_i, p_j)
        self.per_ellipse: dict[int, _Stored] = {}

    def tangents_of(self, asks: list[tuple[int, NDArray[np.intp]]]
                    ) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]:
        """``(ei, ej, p_i, p_j)`` of the pairs ``(k, j)``, ``j`` in ``partners``, for each
        ``(k, partners)`` in ``asks`` (no pair asked twice)."""
        new: list[tuple[int, NDArray[np.intp]]] = []
        for k, partners in asks:
            had = self.per_ellipse.get(k)
            fresh = partners if had is None else partners[~np.isin(partners, had[0])]
            if len(fresh):
                new.append((k, fresh))
        self._compute(new)
        out: list[tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]] = []
        for k, partners in asks:
            had = self.per_ellipse.get(k)
            if had is not None:
                sel = np.isin(had[1], partners)
                out.append((had[2][sel], had[3][sel], had[4][sel], had[5][sel]))
        if not out:
            return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros((0, 2))
        return (np.concatenate([o[0] for o in out]), np.concatenate([o[1] for o in out]),
                np.vstack([o[2] for o in out]), np.vstack([o[3] for o in out]))

    def _compute(self, asks: list[tuple[int, NDArray[np.intp]]]) -> None:
        """Compute the pairs of ``asks`` in one :func:`_bitangents` batch and file them."""
        if not asks:
            return
        owner = np.concatenate([np.full(len(p), k, dtype=np.intp) for k, p in asks])
        partner = np.concatenate([p for _k, p in asks]).astype(np.intp)
        lo, hi = np.minimum(owner, partner), np.maximum(owner, partner)
        parts = [_bitangents(self.padded, lo[c:c + _PAIR_CHUNK], hi[c:c + _PAIR_CHUNK])
                 for c in range(0, len(lo), _PAIR_CHUNK)]
        ei = np.concatenate([q[0] for q in parts])
        ej = np.concatenate([q[1] for q in parts])
        p_i = np.vstack([q[2] for q in parts])
        p_j = np.vstack([q[3] for q in parts])
        pair_key = lo.astype(np.int64) * self.n + hi
        order = np.argsort(pair_key)
        at = order[np.searchsorted(pair_key[order], ei.astype(np.int64) * self.n + ej)]
        t_owner = owner[at]
        for k, partners in asks:
            sel = np.flatnonzero(t_owner == k)
            other = np.where(ei[sel] == k, ej[sel], ei[sel]).astype(np.intp)
            fresh: _Stored = (partners, other, ei[sel], ej[sel], p_i[sel], p_j[sel])
            had = self.per_ellipse.get(k)
            if had is not None:
                fresh = (np.concatenate((had[0], fresh[0])), np.concatenate((had[1], fresh[1])),
                         np.concatenate((had[2], fresh[2])), np.concatenate((had[3], fresh[3])),
                         np.vstack((had[4], fresh[4])), np.vstack((had[5], fresh[5])))
            self.per_ellipse[k] = fresh


_OPEN_NODE = -1  # node_ell of start and goal
#: Ellipses opened together by :class:`_LazyRound` (the expanded one and the next ones
#: on the heap).
_OPEN_BATCH = 16


class _LazyRound:
    """The tangent graph of :func:`_solve_bounded` at one limit, built as A* reaches it.

    Nodes, segment edges and arcs are exactly those of the eager graph (same formulas,
    same filters, element for element the same floating-point values), but the common
    tangents of an ellipse, their visibility and its arcs are computed only when the
    search first expands a node on that ellipse ("opening" it). Start and goal tangents
    are computed for every relevant ellipse up front. Node ids are local to the round.
    """

    def __init__(self, start: Point, goal: Point, exact: EllipseArray, padded: EllipseArray,
                 bounds_m: Bounds | None, limit_m: float, store: _PairStore) -> None:
        self.start, self.goal, self.bounds_m, self.limit_m = start, goal, bounds_m, limit_m
        self.store = store
        d_s, d_g = store.endpoint_distances(start, goal)
        self.tol_m = limit_m * (1 + 1e-12) + 1e-9
        self.rel = np.flatnonzero(d_s + d_g <= limit_m)
        self.ex, self.pd = exact.subset(self.rel), padded.subset(self.rel)
        self.m = len(self.rel)
        self.cs, self.cg = d_s[self.rel], d_g[self.rel]
        self.nb_flat, self.nb_start = _csr(_neighbours(self.ex) if self.m else [])
        self.grid = _Grid(self.ex) if self.m else None
        self.done = np.zeros((self.m, self.m), dtype=bool)
        self.opened = np.zeros(self.m, dtype=bool)
        self.xs: list[float] = [start[0], goal[0]]
        self.ys: list[float] = [start[1], goal[1]]
        self.ell: list[int] = [_OPEN_NODE, _OPEN_NODE]
        self.h: list[float] = [math.dist(start, goal), 0.0]
        self.adj: list[list[tuple[int, float, int]]] = [[], []]
        self.on_ell: list[list[int]] = [[] for _ in range(self.m)]
        self.arc_k: list[int] = []
        self.arc_phi0: list[float] = []
        self.arc_dphi: list[float] = []
        self.arc_uv: list[tuple[int, int]] = []
        self.segments = 0
        self._endpoint_segments()

    # -- building ---------------------------------------------------------------------
    def _new_nodes(self, pts: FloatArray, owner: NDArray[np.intp]) -> list[int]:
        first = len(self.xs)
        gx, gy = self.goal
        for (x, y), k in zip(pts.tolist(), owner.tolist(), strict=True):
            self.xs.append(x)
            self.ys.append(y)
            self.ell.append(k)
            self.h.append(math.hypot(x - gx, y - gy))
            self.adj.append([])
            self.on_ell[k].append(len(self.xs) - 1)
        return list(range(first, len(self.xs)))

    def _add_segments(self, u: list[int], v: list[int], length_m: FloatArray) -> None:
        for a, b, w in zip(u, v, np.maximum(length_m, 1e-12).tolist(), strict=True):
            self.adj[a].append((b, w, -1))
            self.adj[b].append((a, w, -1))
        self.segments += len(u)

    def _valid(self, pts: FloatArray, owner: NDArray[np.intp]) -> NDArray[np.bool_]:
        """The eager graph's node validity: focal bound, bounds, not inside a neighbour."""
        sx, sy = self.start
        gx, gy = self.goal
        focal = np.hypot(pts[:, 0] - sx, pts[:, 1] - sy) + np.hypot(pts[:, 0] - gx,
                                                                     pts[:, 1] - gy)
        valid = focal <= self.tol_m
        b = self.bounds_m
        if b is not None:
            valid &= ((pts[:, 0] >= b[0]) & (pts[:, 0] <= b[2])
                      & (pts[:, 1] >= b[1]) & (pts[:, 1] <= b[3]))
        idx = np.flatnonzero(valid)
        valid[idx[_inside_neighbour(self.ex, self.nb_flat, self.nb_start, owner[idx],
                                    pts[idx])]] = False
        return np.asarray(valid)

    def _free(self, p_u: FloatArray, p_v: FloatArray, ok: NDArray[np.bool_]
              ) -> tuple[NDArray[np.intp], FloatArray]:
        """Indices of the segments ``p_u -> p_v`` (where ``ok``) that pass the eager graph's
        segment bound and visibility test, and their lengths."""
        sx, sy = self.start
        gx, gy = self.goal
        seg_len = np.hypot(p_v[:, 0] - p_u[:, 0], p_v[:, 1] - p_u[:, 1])
        s_u = np.hypot(p_u[:, 0] - sx, p_u[:, 1] - sy)
        s_v = np.hypot(p_v[:, 0] - sx, p_v[:, 1] - sy)
        g_u = np.hypot(p_u[:, 0] - gx, p_u[:, 1] - gy)
        g_v = np.hypot(p_v[:, 0] - gx, p_v[:, 1] - gy)
        lb = np.minimum(s_u + g_v, s_v + g_u) + seg_len
        idx = np.flatnonzero(ok & (lb <= self.tol_m))
        if self.m and len(idx):
            assert self.grid is not None
            idx = idx[~_segments_hit_any(self.ex, self.grid, p_u[idx], p_v[idx])]
        return idx, seg_len[idx]

    def _endpoint_segments(self) -> None:
        """The start-goal segment and the tangents from start and from goal."""
        ends = np.array([self.start, self.goal])
        idx, length = self._free(ends[:1], ends[1:], np.ones(1, dtype=bool))
        if len(idx):
            self._add_segments([0], [1], length)
        for which, p in ((0, self.start), (1, self.goal)):
            pts: list[Point] = []
            owner: list[int] = []
            for k in range(self.m):
                tp = self.pd.tangent_points(k, p)
                if tp:
                    pts.extend(tp)
                    owner.extend((k, k))
            if not pts:
                continue
            xy = np.array(pts)
            own = np.array(owner, dtype=np.intp)
            idx, length = self._free(np.repeat(ends[which:which + 1], len(xy), axis=0), xy,
                                     self._valid(xy, own))
            ids = self._new_nodes(xy[idx], own[idx])
            self._add_segments([which] * len(ids), ids, length)

    def open(self, ks: list[int]) -> None:
        """Compute the common tangents of ellipses ``ks`` with their candidates (one batch),
        then their arcs."""
        asks: list[tuple[int, NDArray[np.intp]]] = []
        for k in ks:
            self.opened[k] = True
            partner = self._candidates(k)
            if len(partner):
                asks.append((int(self.rel[k]), self.rel[partner]))
        if asks:
            ei, ej, p_i, p_j = self.store.tangents_of(asks)
            li = np.searchsorted(self.rel, ei).astype(np.intp)
            lj = np.searchsorted(self.rel, ej).astype(np.intp)
            self._pair_tangents(li, lj, p_i, p_j)
        for k in ks:
            self._arcs(k)

    def _candidates(self, k: int) -> NDArray[np.intp]:
        """The ellipses whose pair with ``k`` the eager graph keeps and no opening has
        taken yet (local indices); marks those pairs taken."""
        pd, cs, cg = self.pd, self.cs, self.cg
        j = np.flatnonzero(~self.done[k])
        j = j[j != k]
        lo, hi = np.minimum(j, k), np.maximum(j, k)
        r = pd.radius
        cij = np.maximum(np.hypot(pd.cx[lo] - pd.cx[hi], pd.cy[lo] - pd.cy[hi])
                         - r[lo] - r[hi], 0.0)
        pair_lb = np.minimum(cs[lo] + cg[hi], cs[hi] + cg[lo]) + cij
        self.done[k, j] = True
        self.done[j, k] = True
        return np.asarray(j[pair_lb <= self.limit_m], dtype=np.intp)

    def _pair_tangents(self, ei: NDArray[np.intp], ej: NDArray[np.intp], p_i: FloatArray,
                       p_j: FloatArray) -> None:
        keep = _detour_within(self.start, self.goal, p_i, p_j, self.limit_m)
        ei, ej, p_i, p_j = ei[keep], ej[keep], p_i[keep], p_j[keep]
        ok = self._valid(p_i, ei) & self._valid(p_j, ej)
        idx, length = self._free(p_i, p_j, ok)
        u = self._new_nodes(p_i[idx], ei[idx])
        v = self._new_nodes(p_j[idx], ej[idx])
        self._add_segments(u, v, length)

    def _arcs(self, k: int) -> None:
        """The eager graph's arcs of ellipse ``k``: between neighbouring used nodes, not
        covered by a neighbour (12 samples) and inside the bounds."""
        nodes = np.array(self.on_ell[k], dtype=np.intp)
        if len(nodes) < 2:
            return
        xs = np.array([self.xs[i] for i in self.on_ell[k]])
        ys = np.array([self.ys[i] for i in self.on_ell[k]])
        own = np.full(len(nodes), k, dtype=np.intp)
        phi = _param_angle(self.pd, own, xs, ys)
        order = np.argsort(phi, kind="stable")
        nodes, phi = nodes[order], phi[order]
        a0 = phi
        ad = np.mod(np.roll(phi, -1) - a0, 2 * np.pi)
        samples = 12
        frac = (np.arange(samples) + 0.5) / samples
        arc_pts = _arc_points(self.pd, own, a0[:, None] + ad[:, None] * frac[None, :])
        ok = np.ones(len(nodes), dtype=bool)
        b = self.bounds_m
        if b is not None:
            ok &= ((arc_pts[..., 0] >= b[0]) & (arc_pts[..., 0] <= b[2])
                   & (arc_pts[..., 1] >= b[1]) & (arc_pts[..., 1] <= b[3])).all(axis=1)
        covered = _inside_neighbour(self.ex, self.nb_flat, self.nb_start,
                                    np.repeat(own, samples), arc_pts.reshape(-1, 2))
        ok &= ~covered.reshape(len(nodes), samples).any(axis=1)
        idx = np.flatnonzero(ok)
        lengths = _arc_lengths(self.pd, own[idx], a0[idx], ad[idx])
        nxt = np.roll(nodes, -1)
        for i, w in zip(idx.tolist(), np.maximum(lengths, 1e-12).tolist(), strict=True):
            u, v = int(nodes[i]), int(nxt[i])
            a = len(self.arc_k)
            self.arc_k.append(k)
            self.arc_phi0.append(float(a0[i]))
            self.arc_dphi.append(float(ad[i]))
            self.arc_uv.append((u, v))
            self.adj[u].append((v, w, a))
            self.adj[v].append((u, w, a))

    # -- search -----------------------------------------------------------------------
    def search(self, banned: set[int]) -> tuple[float, list[int], list[int]] | None:
        """A* from start to goal (heuristic: distance to the goal), opening ellipses as
        their nodes are expanded; ``(length, nodes, arcs used)`` or None beyond the limit."""
        bound = self.limit_m * (1 + 1e-9)
        g: dict[int, float] = {0: 0.0}
        parent: dict[int, tuple[int, int]] = {}
        heap: list[tuple[float, int]] = [(self.h[0], 0)]
        closed: set[int] = set()
        while heap:
            _f, u = heapq.heappop(heap)
            if u in closed:
                continue
            closed.add(u)
            if u == 1:
                return g[1], *self._trace(parent)
            k = self.ell[u]
            if k >= 0 and not self.opened[k]:
                self.open(self._batch(k, heap))
            gu = g[u]
            for v, w, arc in self.adj[u]:
                if arc in banned:
                    continue
                gv = gu + w
                if gv < g.get(v, math.inf) and gv + self.h[v] <= bound * (1 + 1e-12):
                    g[v] = gv
                    parent[v] = (u, arc)
                    closed.discard(v)
                    heapq.heappush(heap, (gv + self.h[v], v))
        return None

    def _batch(self, k: int, heap: list[tuple[float, int]]) -> list[int]:
        """Ellipse ``k`` and the unopened ellipses of the next nodes on the heap (up to
        :data:`_OPEN_BATCH` in all): opening them together amortises the batch overhead."""
        batch = [k]
        for _f, v in heapq.nsmallest(4 * _OPEN_BATCH, heap):
            e = self.ell[v]
            if e >= 0 and not self.opened[e] and e not in batch:
                batch.append(e)
                if len(batch) == _OPEN_BATCH:
                    break
        return batch

    @staticmethod
    def _trace(parent: dict[int, tuple[int, int]]) -> tuple[list[int], list[int]]:
        path, arcs = [1], []
        while path[-1] != 0:
            u, arc = parent[path[-1]]
            if arc >= 0:
                arcs.append(arc)
            path.append(u)
        path.reverse()
        return path, arcs

    def arc_data(self) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
        """``(ellipse, phi0, dphi)`` of every arc, indexed by arc id."""
        return (np.array(self.arc_k, dtype=np.intp), np.array(self.arc_phi0, dtype=float),
                np.array(self.arc_dphi, dtype=float))


def _solve_lazy(start: Point, goal: Point, exact: EllipseArray, padded: EllipseArray,
                bounds_m: Bounds | None, limit_m: float, arc: ArcSpacing,
                cache: _PairStore) -> OptimalPath | None:
    """:func:`_solve_bounded` by A* over a lazily built graph (:class:`_LazyRound`)."""
    rnd = _LazyRound(start, goal, exact, padded, bounds_m, limit_m, cache)
    banned: set[int] = set()
    for _ in range(_MAX_ARC_BANS):
        found = rnd.search(banned)
        if found is None or found[0] > limit_m * (1 + 1e-9):
            return None
        total, path, used = found
        arcs = {rnd.arc_uv[a]: a for a in used}
        xy = np.column_stack((rnd.xs, rnd.ys))
        built = _to_polyline(rnd.pd, rnd.ex, xy, path, arcs, rnd.arc_data(), arc, bounds_m)
        if isinstance(built, int):
            banned.add(built)
            continue
        return OptimalPath(built, total, len(rnd.xs), rnd.segments + len(rnd.arc_k), rnd.m)
    return None


def _arc_polygon(pd: EllipseArray, k: int, phi0: float, dphi: float, steps: int,
                 reverse: bool) -> FloatArray:
    """The ``steps`` vertices of the tangent polygon of an arc, in flight order.

    Vertex ``i`` is where the tangents at ``phi0 + i delta`` and ``phi0 + (i + 1) delta``
    meet (``delta = dphi / steps``): the polygon circumscribes the arc, so it stays outside
    the (padded) ellipse.
    """
    delta = dphi / steps
    phis = phi0 + (np.arange(steps) + 0.5) * delta
    if reverse:
        phis = phis[::-1]
    pts = _arc_points(pd, np.array([k], dtype=np.intp), np.asarray(phis[None, :], dtype=float),
                      1.0 / math.cos(delta / 2))
    return np.asarray(pts[0], dtype=float)


def _min_edge_m(verts: FloatArray) -> float:
    if len(verts) < 2:
        return math.inf
    return float(np.hypot(*np.diff(verts, axis=0).T).min())


def _arc_step_counts(pd: EllipseArray, k: int, phi0: float, dphi: float,
                     arc: ArcSpacing) -> list[int]:
    """The polygon step counts to try for one arc, coarsest first.

    Without a leg (``arc.leg_m == 0``) the first is the finest allowed step
    ``arc.step_rad``. With one, it is the most steps (at least one per
    :data:`MAX_ARC_STEP_RAD`) whose polygon edges are all at least ``arc.leg_m`` long; the
    count then doubles up to the fine count. Refinements (4, 16 and 64 times the fine
    count) follow for bulges that touch a neighbour.
    """
    fine = max(1, math.ceil(dphi / arc.step_rad))
    counts: list[int] = []
    if arc.leg_m > 0.0 and fine > 1:
        coarse = max(1, math.ceil(dphi / MAX_ARC_STEP_RAD - 1e-12))
        length = float(_arc_lengths(pd, np.array([k], dtype=np.intp), np.array([phi0]),
                                    np.array([dphi]))[0])
        n = min(max(int(length // arc.leg_m), coarse), fine)
        while n > coarse and _min_edge_m(_arc_polygon(pd, k, phi0, dphi, n, False)) < arc.leg_m:
            n -= 1
        while n < fine:
            counts.append(n)
            n *= 2
    counts.extend(max(1, math.ceil(dphi / (arc.step_rad / 4**i))) for i in range(4))
    return counts


def _to_polyline(pd: EllipseArray, ex: EllipseArray, xy: FloatArray, path: list[int],
                 arcs: dict[tuple[int, int], int],
                 arc_data: tuple[NDArray[np.intp], FloatArray, FloatArray],
                 arc: ArcSpacing, bounds_m: Bounds | None) -> FloatArray | int:
    """The flyable polyline of a graph path, or the index of an arc that cannot be flown.

    Each arc becomes a circumscribed polygon of tangent lines (:func:`_arc_step_counts`:
    edges no shorter than ``arc.leg_m`` where that polygon is clear, steps of at most
    ``arc.step_rad`` otherwise, refined up to 64 times where its bulge touches a neighbour).
    """
    ae, a0, ad = arc_data
    pts: list[tuple[float, float]] = [(float(xy[path[0], 0]), float(xy[path[0], 1]))]
    for u, v in itertools.pairwise(path):
        idx = arcs.get((u, v))
        reverse = False
        if idx is None:
            idx = arcs.get((v, u))
            reverse = idx is not None
        if idx is not None:
            k, phi0, dphi = int(ae[idx]), float(a0[idx]), float(ad[idx])
            for steps in _arc_step_counts(pd, k, phi0, dphi, arc):
                verts = _arc_polygon(pd, k, phi0, dphi, steps, reverse)
                chain = np.vstack((pts[-1:], verts, xy[v:v + 1]))
                if verify_route(ex, chain, bounds_m):
                    break
            else:
                return int(idx)
            pts.extend((float(x), float(y)) for x, y in verts)
        pts.append((float(xy[v, 0]), float(xy[v, 1])))
    return _drop_collinear(np.array(pts))


def _drop_collinear(pts: FloatArray) -> FloatArray:
    """Remove interior points that lie on the segment between their neighbours."""
    keep = [0]
    for i in range(1, len(pts) - 1):
        a, b, c = pts[keep[-1]], pts[i], pts[i + 1]
        ab, bc = b - a, c - b
        lab, lbc = math.hypot(*ab), math.hypot(*bc)
        if lab < 1e-9:
            continue
        if lbc < 1e-9:
            continue
        cross = (ab[0] * bc[1] - ab[1] * bc[0]) / (lab * lbc)
        dot = ab[0] * bc[0] + ab[1] * bc[1]
        if abs(cross) < 1e-9 and dot > 0:
            continue
        keep.append(i)
    keep.append(len(pts) - 1)
    return np.asarray(pts[keep], dtype=float)


def _solve(start: Point, goal: Point, exact: EllipseArray, padded: EllipseArray,
           bounds_m: Bounds | None, limit_m: float, arc: ArcSpacing,
           cache: _TangentCache) -> OptimalPath | None:
    """The solver :func:`shortest_path` uses: lazy A* (:data:`LAZY`) from
    :data:`LAZY_MIN_OBSTACLES` relevant obstacles on, the eager graph and Dijkstra below."""
    if LAZY and isinstance(cache, _PairStore):
        d_s, d_g = cache.endpoint_distances(start, goal)
        if int(np.count_nonzero(d_s + d_g <= limit_m)) >= LAZY_MIN_OBSTACLES:
            return _solve_lazy(start, goal, exact, padded, bounds_m, limit_m, arc, cache)
    return _solve_bounded(start, goal, exact, padded, bounds_m, limit_m, arc, cache)


def shortest_path(
    start_m: Point,
    goal_m: Point,
    obstacles: Sequence[Ellipse],
    *,
    bounds_m: Bounds | None = None,
    arc_step_rad: float = DEFAULT_ARC_STEP_RAD,
    arc_leg_m: float = 0.0,
) -> OptimalPath | None:
    """The optimal path, or None when start and goal are not connected.

    Arcs become circumscribed polygons with edges of at least ``arc_leg_m`` where that
    polygon is clear (:class:`ArcSpacing`), else with steps of ``arc_step_rad``.

    Raises nothing for reachable inputs; start and goal must be outside the obstacles.
    """
    start = (float(start_m[0]), float(start_m[1]))
    goal = (float(goal_m[0]), float(goal_m[1]))
    exact = EllipseArray(obstacles)
    pad = planning_pad_m(start, goal, obstacles, bounds_m)
    padded = EllipseArray([e.inflated(pad) for e in obstacles])
    direct = math.dist(start, goal)
    # Past this limit every node and edge of the full tangent graph is in play, so a
    # failure there means start and goal are not connected.
    far = [direct]
    if len(exact):
        far.append(float((np.hypot(exact.cx - start[0], exact.cy - start[1])
                          + np.hypot(exact.cx - goal[0], exact.cy - goal[1])
                          + 2 * padded.radius).max()))
    if bounds_m is not None:
        far.extend(math.dist(start, (bounds_m[i], bounds_m[j])) + math.dist((bounds_m[i],
                   bounds_m[j]), goal) for i in (0, 2) for j in (1, 3))
    full = 3.0 * max(far)
    limit = max(direct * _FIRST_LIMIT, direct + 1e-6)
    cache = _PairStore(padded) if LAZY else _TangentCache(padded)
    while True:
        result = _solve(start, goal, exact, padded, bounds_m, limit,
                                ArcSpacing(arc_step_rad, arc_leg_m), cache)
        if result is not None:
            break
        if limit >= full:
            return None
        limit = min(direct + (limit - direct) * _LIMIT_GROWTH, full)
    # Make sure the polyline is valid; refine the arc steps if a bulge touched something.
    step = arc_step_rad
    for _ in range(6):
        if verify_route(exact, result.polyline_m, bounds_m):
            return result
        step /= 2
        refined = _solve(start, goal, exact, padded, bounds_m,
                                 result.arc_length_m * (1 + 1e-9) + 1e-9,
                                 ArcSpacing(step, arc_leg_m), cache)
        if refined is None:
            break
        result = refined
    return result if verify_route(exact, result.polyline_m, bounds_m) else None


def _no_path(message: str) -> PlanResult:
    return PlanResult(PlanStatus.NO_PATH, "optimal", np.zeros((0, 2)), math.nan, message=message)


def preload() -> None:
    """Import the scipy modules the planner loads on its first call (about 1 s): a process
    that plans in flight calls this before take-off, so its first replan is not slowed."""
    import scipy.sparse.csgraph
    import scipy.spatial  # noqa: F401


def plan(
    start_m: Point,
    goal_m: Point,
    obstacles: Sequence[Ellipse],
    *,
    bounds_m: Bounds | None = None,
    arc_step_rad: float = DEFAULT_ARC_STEP_RAD,
    arc_leg_m: float = 0.0,
) -> PlanResult:
    """The shortest verified polyline as a :class:`PlanResult` (``planner="optimal"``).

    ``arc_leg_m`` asks for arc waypoints at least that far apart (see :func:`shortest_path`).

    >>> from mission.geometry import Ellipse
    >>> r = plan((0.0, 0.0), (10.0, 0.0), [Ellipse(5.0, 0.0, 1.0, 1.0)])
    >>> r.ok, round(r.length_m, 2)
    (True, 10.2)
    """
    exact = EllipseArray(obstacles)
    problem = endpoint_problem(exact, (float(start_m[0]), float(start_m[1])),
                               (float(goal_m[0]), float(goal_m[1])), bounds_m)
    if problem:
        return _no_path(problem)
    found = shortest_path(start_m, goal_m, obstacles, bounds_m=bounds_m,
                          arc_step_rad=arc_step_rad, arc_leg_m=arc_leg_m)
    if found is None:
        return _no_path("no collision-free path exists between start and goal")
    route = found.polyline_m
    return PlanResult(PlanStatus.OK, "optimal", route, path_length_m(route),
                      message=f"arc-exact optimum {found.arc_length_m:.6g} m",
                      raw_waypoints_m=route.copy(), lower_bound_m=found.arc_length_m)


def as_fallback(result: PlanResult, *, reason: str, iterations: int) -> PlanResult:
    """Label a complete-planner result as the fallback after SETG-TG stopped."""
    return replace(result, planner=f"optimal (fallback: {reason})",
                   message=result.message or reason, iterations=iterations)
