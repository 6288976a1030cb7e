r"""Cubic uniform B-spline smoothing of a route (paper section IV.C, eqs. 5-6).

The route's waypoints ``P_0 = S, P_1, ..., P_{n-1} = E`` are the control points. Segment ``j``
of a uniform cubic B-spline with control points ``Q_0 .. Q_{N-1}`` is eq. (6),

.. math::

    C_j(t) = \tfrac16 [1\ t\ t^2\ t^3]\, M\, [Q_j\ Q_{j+1}\ Q_{j+2}\ Q_{j+3}]^T,
    \quad t \in [0, 1],

with ``M`` the 4x4 matrix of eq. (6); its columns are the basis functions ``G_{i,3}`` of
eq. (5). Consecutive segments join with continuous position, tangent and curvature (C2).

**End clamping.** A uniform B-spline does not pass through its control points:
``C_j(0) = (Q_j + 4 Q_{j+1} + Q_{j+2}) / 6``. We therefore *repeat each end control point
three times*, ``Q = [S, S, S, P_1, ..., P_{n-2}, E, E, E]`` (``N = n + 4`` control points,
``n + 1`` segments). Then

* ``C_0(0) = (S + 4 S + S) / 6 = S`` and ``C_n(1) = E``: the curve starts exactly at S and
  ends exactly at E;
* the first window ``(S, S, S, P_1)`` is collinear, so ``C_0`` is the straight piece
  ``S + (P_1 - S) t^3 / 6`` on the first leg (its velocity vanishes at ``t = 0``, a
  parametric, not a geometric, singularity: the curve leaves S along the first leg with zero
  curvature); likewise the last segment arrives at E along the last leg;
* by the convex-hull property every segment lies in the hull of its four (real) control
  points, so the curve never leaves the convex hull of the route.

Curvature and turn radius are analytic: every segment is stored in the power basis
``C_j(t) = c_0 + c_1 t + c_2 t^2 + c_3 t^3``, so ``C' = c_1 + 2 c_2 t + 3 c_3 t^2``,
``C'' = 2 c_2 + 6 c_3 t`` and the signed curvature is
``kappa = (C' x C'') / |C'|^3`` with ``C' x C'' = 2 (c_1 x c_2) + 6 (c_1 x c_3) t
+ 6 (c_2 x c_3) t^2``. Samples are equally spaced in arc length (Gauss-Legendre arc length,
Newton inversion), and the minimum turn radius of the *whole* curve (not only at the samples)
is found by a grid search plus golden-section refinement on every segment.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mission.errors import InvalidGeometryError
from mission.geometry import FloatArray, Point

__all__ = [
    "BASIS_MATRIX",
    "DEFAULT_SPACING_M",
    "BSplineCurve",
    "SmoothedPath",
    "clamped_control_points",
    "sample",
    "smooth",
]

#: Eq. (6): ``C(t) = [1 t t^2 t^3] @ BASIS_MATRIX @ [Q_j, Q_j+1, Q_j+2, Q_j+3]``.
BASIS_MATRIX: FloatArray = np.array(
    [[1.0, 4.0, 1.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [3.0, -6.0, 3.0, 0.0], [-1.0, 3.0, -3.0, 1.0]]
) / 6.0
BASIS_MATRIX.setflags(write=False)

#: Default distance between samples of the smoothed curve.
DEFAULT_SPACING_M = 10.0

# Gauss-Legendre rule (5 nodes on [0, 1]) for arc length; exact for polynomial speeds of
# degree <= 9 and accurate to ~1e-12 relative for the smooth speeds of a sub-interval.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_X = (_GL_X + 1.0) / 2.0
_GL_W = _GL_W / 2.0
_SUBDIV = 16  # arc-length table: sub-intervals per segment
_TAU_BLOCK = 8192
_GRID = 64  # curvature search: grid points per segment
_GOLDEN_ITERS = 20
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


def clamped_control_points(control_m: FloatArray) -> FloatArray:
    """The control polygon with each end point repeated three times, shape (n + 4, 2).

    >>> clamped_control_points(np.array([[0.0, 0.0], [1.0, 0.0]])).tolist()
    [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]
    """
    pts = np.asarray(control_m, dtype=float).reshape(-1, 2)
    return np.concatenate((pts[:1], pts[:1], pts, pts[-1:], pts[-1:]))


def _clean_control(control_m: FloatArray) -> FloatArray:
    pts = np.array(control_m, dtype=float).reshape(-1, 2)
    if not np.isfinite(pts).all():
        raise InvalidGeometryError("control points must be finite numbers")
    if len(pts) < 2:
        raise InvalidGeometryError(f"a curve needs at least 2 control points, got {len(pts)}")
    scale = max(float(np.abs(pts).max()), 1.0)
    step = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate(([True], step > 1e-12 * scale))
    pts = pts[keep]
    if len(pts) < 2:
        raise InvalidGeometryError("a curve needs at least 2 distinct control points")
    return pts


def _power_coefficients(padded: FloatArray) -> FloatArray:
    """Power-basis coefficients ``c_0..c_3`` of every segment, shape (N - 3, 4, 2).

    Written with differences so that collinear windows give exactly collinear coefficients
    (e.g. ``c_1 = c_2 = 0`` for the clamped window ``(S, S, S, P_1)``).
    """
    q0, q1, q2, q3 = padded[:-3], padded[1:-2], padded[2:-1], padded[3:]
    d1, d2, d3 = q1 - q0, q2 - q1, q3 - q2
    c0 = q1 + (d2 - d1) / 6.0
    c1 = (d1 + d2) / 2.0
    c2 = (d2 - d1) / 2.0
    c3 = (d3 - 2.0 * d2 + d1) / 6.0
    return np.stack((c0, c1, c2, c3), axis=1)


def _speed_of(c: FloatArray, t: FloatArray) -> FloatArray:
    """``|C'(t)|`` for gathered coefficients ``c`` (..., 4, 2) broadcast against ``t``."""
    vx = c[..., 1, 0] + t * (2.0 * c[..., 2, 0] + t * 3.0 * c[..., 3, 0])
    vy = c[..., 1, 1] + t * (2.0 * c[..., 2, 1] + t * 3.0 * c[..., 3, 1])
    return np.asarray(np.hypot(vx, vy))


def _curvature_of(c: FloatArray, k: FloatArray, t: FloatArray) -> FloatArray:
    """Signed curvature for gathered coefficients ``c`` (..., 4, 2) and cross-product
    coefficients ``k`` (..., 3), broadcast against ``t``; 0 where straight or at rest."""
    cross = k[..., 0] + t * (k[..., 1] + t * k[..., 2])
    sp = _speed_of(c, t)
    out = np.zeros(np.broadcast(cross, sp).shape)
    sp3 = sp**3
    np.divide(cross, sp3, out=out, where=(sp3 > 0.0) & (cross != 0.0))
    return out


def _speed_rows(g: FloatArray, t: FloatArray) -> FloatArray:
    """``|C'(t)|`` from gathered rows ``g`` (6, m) = ``c1x, c1y, 2 c2x, 2 c2y, c3x, c3y``.

    ``t`` has shape (m,) or (k, m). The same operations as :func:`_speed_of` in the same
    order (``2 c2`` is exact), done in place, so the result is bit-identical.
    """
    vx = t * 3.0
    vx *= g[4]
    vx += g[2]
    vx *= t
    vx += g[0]
    vy = t * 3.0
    vy *= g[5]
    vy += g[3]
    vy *= t
    vy += g[1]
    return np.asarray(np.hypot(vx, vy, out=vx))


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


@dataclass(frozen=True, eq=False)
class BSplineCurve:
    """The clamped cubic uniform B-spline of a control polygon (continuous, analytic).

    ``control_m`` has shape (n, 2) (consecutive duplicates removed), ``coeffs`` shape
    (n + 1, 4, 2): the power-basis coefficients of each segment. A curve point is addressed
    by ``(segment, t)`` with ``t`` in [0, 1]; ``segment + t`` is a continuous global
    parameter ``tau`` in ``[0, n + 1]``.

    >>> c = BSplineCurve.from_control(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    >>> c.n_segments, c.point(np.array([0]), np.array([0.0])).tolist()
    (4, [[0.0, 0.0]])
    >>> c.point(np.array([3]), np.array([1.0])).tolist()
    [[10.0, 10.0]]
    """

    control_m: FloatArray
    coeffs: FloatArray
    _cross_coeffs: FloatArray = field(repr=False)

    @classmethod
    def from_control(cls, control_m: FloatArray) -> BSplineCurve:
        """Build the curve of ``control_m`` (shape (n, 2), n >= 2, finite)."""
        pts = _clean_control(control_m)
        coeffs = _power_coefficients(clamped_control_points(pts))
        c1, c2, c3 = coeffs[:, 1], coeffs[:, 2], coeffs[:, 3]
        k = np.stack((2.0 * _cross(c1, c2), 6.0 * _cross(c1, c3), 6.0 * _cross(c2, c3)), axis=1)
        # Cross products that are rounding noise (collinear windows) are exactly zero.
        mag = np.stack(
            (
                2.0 * np.hypot(*c1.T) * np.hypot(*c2.T),
                6.0 * np.hypot(*c1.T) * np.hypot(*c3.T),
                6.0 * np.hypot(*c2.T) * np.hypot(*c3.T),
            ),
            axis=1,
        )
        k = np.where(np.abs(k) <= 1e-12 * mag, 0.0, k)
        for arr in (pts, coeffs, k):
            arr.setflags(write=False)
        return cls(pts, coeffs, k)

    @property
    def n_segments(self) -> int:
        """Number of cubic segments (``n + 1`` for ``n`` control points)."""
        return int(self.coeffs.shape[0])

    def point(self, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
        """Curve points at ``(segment[i], t[i])``, shape (m, 2)."""
        c = self.coeffs[segment]
        tt = np.asarray(t, dtype=float)[:, None]
        return np.asarray(c[:, 0] + tt * (c[:, 1] + tt * (c[:, 2] + tt * c[:, 3])))

    def velocity(self, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
        """First derivative ``dC/dt``, shape (m, 2)."""
        c = self.coeffs[segment]
        tt = np.asarray(t, dtype=float)[:, None]
        return np.asarray(c[:, 1] + tt * (2.0 * c[:, 2] + tt * 3.0 * c[:, 3]))

    def acceleration(self, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
        """Second derivative ``d2C/dt2``, shape (m, 2)."""
        c = self.coeffs[segment]
        tt = np.asarray(t, dtype=float)[:, None]
        return np.asarray(2.0 * c[:, 2] + 6.0 * tt * c[:, 3])

    def speed(self, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
        """``|dC/dt|``, shape (m,)."""
        v = self.velocity(segment, t)
        return np.asarray(np.hypot(v[:, 0], v[:, 1]))

    def curvature(self, segment: NDArray[np.intp], t: FloatArray) -> FloatArray:
        """Signed curvature (1/m, positive = left turn), shape (m,); 0 where the curve is
        straight or its velocity vanishes (the clamped ends)."""
        return _curvature_of(self.coeffs[segment], self._cross_coeffs[segment],
                             np.asarray(t, dtype=float))

    def split(self, tau: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
        """Global parameters ``tau`` in ``[0, n_segments]`` as ``(segment, t)``."""
        tau = np.minimum(np.maximum(np.asarray(tau, dtype=float), 0.0), float(self.n_segments))
        seg = np.minimum(np.floor(tau).astype(np.intp), self.n_segments - 1)
        return seg, tau - seg

    @functools.cached_property
    def _arc_cum(self) -> FloatArray:
        """Cumulative arc length at ``_SUBDIV`` sub-interval boundaries (computed once)."""
        cum = self._arc_table()[1]
        cum.setflags(write=False)
        return cum

    def _arc_table(self) -> tuple[FloatArray, FloatArray]:
        """Cumulative arc length at ``_SUBDIV`` sub-interval boundaries of every segment."""
        m = self.n_segments
        edges = np.arange(m * _SUBDIV + 1) / _SUBDIV  # global tau
        lo = edges[:-1]
        nodes = lo[:, None] + _GL_X[None, :] / _SUBDIV
        seg, t = self.split(nodes.ravel())
        sp = _speed_rows(self._speed_table[:, seg], t).reshape(nodes.shape)
        pieces = (sp * _GL_W[None, :]).sum(axis=1) / _SUBDIV
        cum = np.concatenate(([0.0], np.cumsum(pieces)))
        return edges, cum

    def length_m(self) -> float:
        """Arc length of the whole curve."""
        return float(self._arc_cum[-1])

    def tau_at_arc(self, s_m: FloatArray) -> FloatArray:
        """Global parameters at arc lengths ``s_m`` (clipped to [0, length]), shape (m,).

        Long inputs are inverted in blocks of ``_TAU_BLOCK`` (every element is computed on
        its own, so the blocks only keep the temporaries in cache).
        """
        s_all = np.asarray(s_m, dtype=float).reshape(-1)
        if len(s_all) <= _TAU_BLOCK:
            return self._tau_at_arc(s_all)
        return np.concatenate([self._tau_at_arc(s_all[i:i + _TAU_BLOCK])
                               for i in range(0, len(s_all), _TAU_BLOCK)])

    def _tau_at_arc(self, s_m: FloatArray) -> FloatArray:
        cum = self._arc_cum
        s = np.minimum(np.maximum(s_m, 0.0), cum[-1])
        idx = np.minimum(np.maximum(np.searchsorted(cum, s, side="right") - 1, 0), len(cum) - 2)
        seg, sub = np.divmod(idx, _SUBDIV)
        lo = sub / _SUBDIV
        hi = lo + 1.0 / _SUBDIV
        g = self._speed_table[:, seg]
        base = cum[idx]
        piece = cum[idx + 1] - base
        frac = np.divide(s - base, piece, out=np.zeros_like(s), where=piece > 0.0)
        t = lo + frac / _SUBDIV
        for _ in range(2):  # Newton on s(t) - s = 0, kept inside the sub-interval
            width = t - lo
            nodes = width * _GL_X[:, None]  # the Gauss-Legendre nodes on [lo, t]
            nodes += lo
            sp_nodes = _speed_rows(g[:, None, :], nodes)
            sp_nodes *= _GL_W[:, None]
            arc = np.add.reduce(sp_nodes, axis=0)  # row by row, left to right
            arc *= width
            arc += base
            arc -= s
            sp = _speed_rows(g, t)
            step = np.divide(arc, sp, out=np.zeros_like(s), where=sp > 0.0)
            t = np.minimum(np.maximum(t - step, lo), hi)
        return np.asarray(seg + t)

    @functools.cached_property
    def _speed_table(self) -> FloatArray:
        """Rows ``c1x, c1y, 2 c2x, 2 c2y, c3x, c3y`` per segment, shape (6, n_segments)."""
        c = self.coeffs
        rows = np.stack((c[:, 1, 0], c[:, 1, 1], 2.0 * c[:, 2, 0], 2.0 * c[:, 2, 1],
                         c[:, 3, 0], c[:, 3, 1]))
        rows.setflags(write=False)
        return rows

    def max_curvature(self) -> tuple[float, float]:
        """The largest ``|curvature|`` over the whole curve and its global parameter ``tau``.

        A grid of ``_GRID`` points per segment brackets each segment's maximum, which a
        golden-section search then refines (all segments at once). Computed once per curve.
        """
        return self._max_curvature

    @functools.cached_property
    def _max_curvature(self) -> tuple[float, float]:
        m = self.n_segments
        grid = np.linspace(0.0, 1.0, _GRID + 1)
        c, kc = self.coeffs, self._cross_coeffs
        kap = np.abs(_curvature_of(c[:, None], kc[:, None], grid[None, :]))
        j = np.argmax(kap, axis=1)
        lo = grid[np.maximum(j - 1, 0)]
        hi = grid[np.minimum(j + 1, _GRID)]
        segs = np.arange(m)

        def f(tt: FloatArray) -> FloatArray:
            return np.asarray(-np.abs(_curvature_of(c, kc, tt)))

        x1 = hi - _INV_PHI * (hi - lo)
        x2 = lo + _INV_PHI * (hi - lo)
        f1, f2 = f(x1), f(x2)
        for _ in range(_GOLDEN_ITERS):
            left = f1 < f2  # the maximum curvature lies in [lo, x2]: drop (x2, hi]
            hi = np.where(left, x2, hi)
            lo = np.where(left, lo, x1)
            new = np.where(left, hi - _INV_PHI * (hi - lo), lo + _INV_PHI * (hi - lo))
            f_new = f(new)
            x1, x2 = np.where(left, new, x2), np.where(left, x1, new)
            f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
        best_t = (lo + hi) / 2.0
        refined = -f(best_t)
        gridmax = kap[segs, j]
        use_grid = gridmax > refined
        vals = np.where(use_grid, gridmax, refined)
        ts = np.where(use_grid, grid[j], best_t)
        k = int(np.argmax(vals))
        return float(vals[k]), float(k + ts[k])


@dataclass(frozen=True, eq=False)
class SmoothedPath:
    """A smoothed route sampled at (at most) ``spacing_m`` along its arc length.

    Arrays are read-only: ``points_m`` shape (m, 2) from S to E, ``arc_m`` (m,) the arc length
    at each sample, ``curvature_per_m`` (m,) signed analytic curvature, ``tau`` (m,) the
    curve's global parameter at each sample. ``min_turn_radius_m`` is the minimum over the
    whole continuous curve (inf for a straight one), attained at ``min_radius_point_m``.
    """

    curve: BSplineCurve
    points_m: FloatArray
    arc_m: FloatArray
    tau: FloatArray
    curvature_per_m: FloatArray
    length_m: float
    spacing_m: float
    min_turn_radius_m: float
    min_radius_point_m: Point

    @property
    def control_m(self) -> FloatArray:
        """The control polygon (unpadded), shape (n, 2)."""
        return self.curve.control_m

    @property
    def turn_radius_m(self) -> FloatArray:
        """``1 / |curvature|`` per sample (inf where straight), shape (m,)."""
        kap = np.abs(self.curvature_per_m)
        out = np.full_like(kap, math.inf)
        np.divide(1.0, kap, out=out, where=kap > 0.0)
        return out

    def resampled(self, spacing_m: float) -> SmoothedPath:
        """The same curve sampled at another spacing."""
        return _sample(self.curve, spacing_m)


def _sample(curve: BSplineCurve, spacing_m: float) -> SmoothedPath:
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise InvalidGeometryError(f"spacing_m must be a finite number > 0, got {spacing_m!r}")
    length = curve.length_m()
    n = max(2, math.ceil(length / spacing_m - 1e-9) + 1)
    arc = np.linspace(0.0, length, n)
    tau = curve.tau_at_arc(arc)
    tau[0], tau[-1] = 0.0, float(curve.n_segments)
    seg, t = curve.split(tau)
    pts = curve.point(seg, t)
    # C(0) = S and C(n+1) = E exactly (clamping); write them so rounding cannot shift them.
    pts[0], pts[-1] = curve.control_m[0], curve.control_m[-1]
    kap = curve.curvature(seg, t)
    kmax, tau_k = curve.max_curvature()
    # The search can land a hair below a maximum at a segment's end; a sample never lies
    # above the reported maximum.
    i_k = int(np.argmax(np.abs(kap)))
    if abs(kap[i_k]) > kmax:
        kmax, tau_k = float(abs(kap[i_k])), float(tau[i_k])
    s_k, t_k = curve.split(np.array([tau_k]))
    at = curve.point(s_k, t_k)[0]
    for arr in (pts, arc, tau, kap):
        arr.setflags(write=False)
    return SmoothedPath(
        curve=curve,
        points_m=pts,
        arc_m=arc,
        tau=tau,
        curvature_per_m=kap,
        length_m=length,
        spacing_m=float(spacing_m),
        min_turn_radius_m=(1.0 / kmax) if kmax > 0.0 else math.inf,
        min_radius_point_m=(float(at[0]), float(at[1])),
    )


def sample(curve: BSplineCurve, *, spacing_m: float = DEFAULT_SPACING_M) -> SmoothedPath:
    """Sample an already built curve as :func:`smooth` does (reusing its cached arc-length
    table and maximum curvature).

    >>> c = BSplineCurve.from_control(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]))
    >>> len(sample(c, spacing_m=5.0).points_m) == len(smooth(c.control_m, spacing_m=5.0).points_m)
    True
    """
    return _sample(curve, spacing_m)


def smooth(control_m: FloatArray, *, spacing_m: float = DEFAULT_SPACING_M) -> SmoothedPath:
    """Smooth a route with the clamped cubic uniform B-spline of eqs. (5)-(6).

    Parameters
    ----------
    control_m : ndarray, shape (n, 2)
        Control points in metres, start first and goal last (the route's waypoints, possibly
        with extra points inserted by a repair). Consecutive duplicates are dropped.
    spacing_m : float
        Maximum distance along the curve between consecutive samples.

    Returns
    -------
    SmoothedPath
        Samples equally spaced in arc length, from exactly S to exactly E.

    Raises
    ------
    InvalidGeometryError
        Fewer than two distinct control points, non-finite input or a bad spacing.

    Examples
    --------
    >>> path = smooth(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]), spacing_m=5.0)
    >>> path.points_m[0].tolist(), path.points_m[-1].tolist()
    ([0.0, 0.0], [100.0, 100.0])
    >>> bool(np.all(np.diff(path.arc_m) <= 5.0)), round(path.min_turn_radius_m, 3)
    (True, 35.355)
    """
    return _sample(BSplineCurve.from_control(control_m), spacing_m)
