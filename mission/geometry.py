"""Ellipse obstacles and the exact, analytic predicates the planners stand on.

Every obstacle is an ellipse (paper eq. 1): centre ``(cx, cy)``, semi-axes ``a`` (along the
inclination ``theta``) and ``b``. A point ``(x, y)`` is outside or on the obstacle when the
left-hand side of eq. (2),

    ((dx cos t + dy sin t) / a)^2 + ((dy cos t - dx sin t) / b)^2,

is at least 1. All predicates map the ellipse onto the unit circle (an affine map, which keeps
lines, tangency and segment parameters) and solve one quadratic there.

Scalar values (:class:`Ellipse`) are the readable front; :class:`EllipseArray` holds a batch of
ellipses as read-only numpy arrays for the vectorised hot predicates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.errors import InvalidGeometryError

__all__ = [
    "EPS_M",
    "Ellipse",
    "EllipseArray",
    "FloatArray",
    "Point",
    "path_length_m",
    "wrap_angle_rad",
]

FloatArray = NDArray[np.float64]
Point = tuple[float, float]

#: Length tolerance in metres used for "on the boundary" decisions.
EPS_M = 1e-9


@dataclass(frozen=True, slots=True)
class Ellipse:
    """An ellipse: centre, semi-axes and the inclination of ``a_m`` (radians, from +x, CCW).

    >>> e = Ellipse(0.0, 0.0, 2.0, 1.0, 0.0)
    >>> e.value(2.0, 0.0)
    1.0
    >>> e.inflated(1.0).a_m
    3.0
    """

    cx_m: float
    cy_m: float
    a_m: float
    b_m: float
    theta_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("cx_m", "cy_m", "a_m", "b_m", "theta_rad"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise InvalidGeometryError(f"{name} must be a finite number, got {value!r}")
        if self.a_m <= 0.0 or self.b_m <= 0.0:
            raise InvalidGeometryError(
                f"semi-axes must be > 0, got a_m={self.a_m!r}, b_m={self.b_m!r}"
            )

    @property
    def center(self) -> Point:
        """The centre ``(x, y)``."""
        return (self.cx_m, self.cy_m)

    def inflated(self, margin_m: float) -> Ellipse:
        """Return the ellipse with ``margin_m`` added to both semi-axes (eq. 1)."""
        return Ellipse(self.cx_m, self.cy_m, self.a_m + margin_m, self.b_m + margin_m,
                       self.theta_rad)

    def value(self, x_m: float, y_m: float) -> float:
        """Left-hand side of eq. (2): < 1 inside, 1 on the boundary, > 1 outside."""
        c, s = math.cos(self.theta_rad), math.sin(self.theta_rad)
        dx, dy = x_m - self.cx_m, y_m - self.cy_m
        u = (dx * c + dy * s) / self.a_m
        v = (dy * c - dx * s) / self.b_m
        return u * u + v * v

    def contains(self, x_m: float, y_m: float) -> bool:
        """True when the point is strictly inside (eq. 2 violated)."""
        return self.value(x_m, y_m) < 1.0

    def boundary(self, n: int = 64) -> FloatArray:
        """``n`` points on the boundary, shape (n, 2), counter-clockwise."""
        phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        return self.points_at(phi)

    def points_at(self, phi_rad: FloatArray) -> FloatArray:
        """Boundary points at parametric angles ``phi_rad``, shape (len(phi), 2)."""
        c, s = math.cos(self.theta_rad), math.sin(self.theta_rad)
        u = self.a_m * np.cos(phi_rad)
        v = self.b_m * np.sin(phi_rad)
        return np.column_stack((self.cx_m + u * c - v * s, self.cy_m + u * s + v * c))

    def bounding_radius_m(self) -> float:
        """Radius of the smallest centred circle that contains the ellipse."""
        return max(self.a_m, self.b_m)


class EllipseArray:
    """A read-only batch of K ellipses for vectorised predicates.

    >>> arr = EllipseArray([Ellipse(0, 0, 1, 1), Ellipse(5, 0, 1, 1)])
    >>> arr.segment_hits((-3.0, 0.0), (3.0, 0.0)).tolist()
    [True, False]
    """

    __slots__ = ("_ellipses", "a", "b", "cos", "cx", "cy", "inv_a", "inv_b", "radius", "sin")

    def __init__(self, ellipses: Sequence[Ellipse]) -> None:
        self._ellipses = tuple(ellipses)
        k = len(self._ellipses)
        cx = np.fromiter((e.cx_m for e in self._ellipses), float, k)
        cy = np.fromiter((e.cy_m for e in self._ellipses), float, k)
        a = np.fromiter((e.a_m for e in self._ellipses), float, k)
        b = np.fromiter((e.b_m for e in self._ellipses), float, k)
        th = np.fromiter((e.theta_rad for e in self._ellipses), float, k)
        self.cx, self.cy, self.a, self.b = cx, cy, a, b
        self.cos, self.sin = np.cos(th), np.sin(th)
        self.inv_a, self.inv_b = 1.0 / a if k else a, 1.0 / b if k else b
        self.radius = np.maximum(a, b)
        for arr in (self.cx, self.cy, self.a, self.b, self.cos, self.sin, self.inv_a,
                    self.inv_b, self.radius):
            arr.setflags(write=False)

    def __len__(self) -> int:
        return len(self._ellipses)

    def __getitem__(self, k: int) -> Ellipse:
        return self._ellipses[k]

    @property
    def ellipses(self) -> tuple[Ellipse, ...]:
        """The ellipses, in order."""
        return self._ellipses

    def subset(self, indices: Sequence[int] | NDArray[np.intp]) -> EllipseArray:
        """A new batch holding the ellipses at ``indices``, in that order."""
        return EllipseArray([self._ellipses[int(i)] for i in indices])

    # -- points ---------------------------------------------------------------------------
    def _local(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Unit-circle coordinates of points; x, y broadcast against the K ellipses."""
        dx = x - self.cx
        dy = y - self.cy
        u = (dx * self.cos + dy * self.sin) * self.inv_a
        v = (dy * self.cos - dx * self.sin) * self.inv_b
        return u, v

    def values(self, points: FloatArray) -> FloatArray:
        """Eq. (2) left-hand side for each point and ellipse, shape (m, K)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        u, v = self._local(pts[:, :1], pts[:, 1:2])
        return np.asarray(u * u + v * v)

    def containing(self, x_m: float, y_m: float) -> NDArray[np.bool_]:
        """Mask of the ellipses that strictly contain the point."""
        u, v = self._local(np.asarray(x_m), np.asarray(y_m))
        return np.asarray(u * u + v * v < 1.0)

    # -- segments ---------------------------------------------------------------------------
    def segment_params(
        self, p: Point, q: Point
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Entry/exit parameters of segment p->q through each ellipse's interior.

        Returns ``(t_in, t_out, hit)``, each shape (K,): the segment ``p + t (q - p)`` is
        strictly inside ellipse k for ``t`` in ``(t_in[k], t_out[k])`` and ``hit[k]`` says
        that this open interval meets ``(0, 1)``. A segment that only touches the boundary
        (a tangent) does not hit.
        """
        u0, v0 = self._local(np.asarray(p[0]), np.asarray(p[1]))
        du = ((q[0] - p[0]) * self.cos + (q[1] - p[1]) * self.sin) * self.inv_a
        dv = ((q[1] - p[1]) * self.cos - (q[0] - p[0]) * self.sin) * self.inv_b
        return _chord(u0, v0, du, dv)

    def segment_hits(self, p: Point, q: Point) -> NDArray[np.bool_]:
        """Mask of the ellipses whose interior segment p->q enters."""
        return self.segment_params(p, q)[2]

    def first_hit(self, p: Point, q: Point) -> int:
        """Index of the first ellipse segment p->q enters (smallest entry parameter), or -1."""
        if len(self) == 0:
            return -1
        t_in, _t_out, hit = self.segment_params(p, q)
        if not hit.any():
            return -1
        key = np.where(hit, np.maximum(t_in, 0.0), np.inf)
        return int(np.argmin(key))

    def segment_min_values(self, p: Point, q: Point) -> FloatArray:
        """Minimum over the segment of eq. (2)'s left-hand side, per ellipse, shape (K,)."""
        u0, v0 = self._local(np.asarray(p[0]), np.asarray(p[1]))
        du = ((q[0] - p[0]) * self.cos + (q[1] - p[1]) * self.sin) * self.inv_a
        dv = ((q[1] - p[1]) * self.cos - (q[0] - p[0]) * self.sin) * self.inv_b
        return _closest_value(u0, v0, du, dv)

    def segments_hit_counts(self, starts: FloatArray, ends: FloatArray) -> NDArray[np.intp]:
        """For m segments (rows of ``starts``/``ends``, shape (m, 2)) the number of ellipses
        each one enters, shape (m,)."""
        return np.asarray(self.segments_hit_matrix(starts, ends).sum(axis=1), dtype=np.intp)

    def segments_hit_matrix(self, starts: FloatArray, ends: FloatArray) -> NDArray[np.bool_]:
        """Hit mask for m segments against K ellipses, shape (m, K)."""
        s = np.asarray(starts, dtype=float).reshape(-1, 2)
        e = np.asarray(ends, dtype=float).reshape(-1, 2)
        if len(self) == 0:
            return np.zeros((len(s), 0), dtype=bool)
        u0, v0 = self._local(s[:, :1], s[:, 1:2])
        ddx = (e[:, :1] - s[:, :1])
        ddy = (e[:, 1:2] - s[:, 1:2])
        du = (ddx * self.cos + ddy * self.sin) * self.inv_a
        dv = (ddy * self.cos - ddx * self.sin) * self.inv_b
        return _chord_hits(u0, v0, du, dv)

    def segments_params(self, starts: FloatArray, ends: FloatArray
                        ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """:meth:`segment_params`'s entry parameters and hits for m segments against K
        ellipses at once, each shape (m, K)."""
        s = np.asarray(starts, dtype=float).reshape(-1, 2)
        e = np.asarray(ends, dtype=float).reshape(-1, 2)
        if len(self) == 0:
            return np.zeros((len(s), 0)), np.zeros((len(s), 0), dtype=bool)
        u0, v0 = self._local(s[:, :1], s[:, 1:2])
        ddx = (e[:, :1] - s[:, :1])
        ddy = (e[:, 1:2] - s[:, 1:2])
        du = (ddx * self.cos + ddy * self.sin) * self.inv_a
        dv = (ddy * self.cos - ddx * self.sin) * self.inv_b
        t_in, _t_out, hit = _chord(u0, v0, du, dv)
        return t_in, hit

    def near_box(self, points: FloatArray) -> NDArray[np.intp]:
        """Indices of the ellipses whose bounding circles meet the bounding box of
        ``points`` (m, 2): no other ellipse has an eq. (2) value below 1 at any of them, nor
        on a segment between two of them.

        >>> arr = EllipseArray([Ellipse(0, 0, 1, 1), Ellipse(5, 0, 1, 1)])
        >>> arr.near_box(np.array([[-3.0, 0.5], [0.5, 2.0]])).tolist()
        [0]
        """
        x0, y0 = points.min(axis=0)
        x1, y1 = points.max(axis=0)
        gx = np.maximum(np.maximum(x0 - self.cx, self.cx - x1), 0.0)
        gy = np.maximum(np.maximum(y0 - self.cy, self.cy - y1), 0.0)
        return np.nonzero(np.hypot(gx, gy) <= self.radius)[0]

    def segments_hit_any(self, starts: FloatArray, ends: FloatArray) -> NDArray[np.bool_]:
        """For m segments, whether each enters any ellipse, shape (m,).

        Same answer as ``segments_hit_matrix(...).any(axis=1)``; a bounding-box test first
        leaves the exact test to the (segment, ellipse) pairs whose boxes overlap.
        """
        s = np.asarray(starts, dtype=float).reshape(-1, 2)
        e = np.asarray(ends, dtype=float).reshape(-1, 2)
        out = np.zeros(len(s), dtype=bool)
        if len(self) == 0 or len(s) == 0:
            return out
        lo = np.minimum(s, e)
        hi = np.maximum(s, e)
        near = ((lo[:, :1] <= self.cx + self.radius) & (hi[:, :1] >= self.cx - self.radius)
                & (lo[:, 1:2] <= self.cy + self.radius) & (hi[:, 1:2] >= self.cy - self.radius))
        si, ki = np.nonzero(near)
        if si.size == 0:
            return out
        cx, cy, cs, sn = self.cx[ki], self.cy[ki], self.cos[ki], self.sin[ki]
        ia, ib = self.inv_a[ki], self.inv_b[ki]
        px, py = s[si, 0] - cx, s[si, 1] - cy
        dx, dy = e[si, 0] - s[si, 0], e[si, 1] - s[si, 1]
        u0 = (px * cs + py * sn) * ia
        v0 = (py * cs - px * sn) * ib
        du = (dx * cs + dy * sn) * ia
        dv = (dy * cs - dx * sn) * ib
        out[si[_chord_hits(u0, v0, du, dv)]] = True
        return out

    def polyline_min_value(self, points: FloatArray) -> float:
        """Smallest eq. (2) value over every segment of a polyline and every ellipse.

        A polyline is collision-free exactly when this is >= 1 (inf with no ellipses).
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(self) == 0 or len(pts) == 0:
            return math.inf
        if len(pts) == 1:
            return float(self.values(pts).min())
        s, e = pts[:-1, None, :], pts[1:, None, :]
        u0, v0 = self._local(s[..., 0], s[..., 1])
        ddx, ddy = e[..., 0] - s[..., 0], e[..., 1] - s[..., 1]
        du = (ddx * self.cos + ddy * self.sin) * self.inv_a
        dv = (ddy * self.cos - ddx * self.sin) * self.inv_b
        return float(_closest_value(u0, v0, du, dv).min())

    # -- tangents ---------------------------------------------------------------------------
    def tangent_points(self, k: int, p: Point) -> tuple[Point, Point] | tuple[()]:
        """The two points where tangents from ``p`` touch ellipse ``k``.

        Returned as ``(left, right)``: ``left`` lies to the left of the ray from ``p``
        through the centre. ``()`` when ``p`` is inside or on the ellipse.
        """
        c, s = float(self.cos[k]), float(self.sin[k])
        a, b = float(self.a[k]), float(self.b[k])
        dx, dy = p[0] - float(self.cx[k]), p[1] - float(self.cy[k])
        u = (dx * c + dy * s) / a
        v = (dy * c - dx * s) / b
        r2 = u * u + v * v
        if r2 <= 1.0 + 1e-15:
            return ()
        phi0 = math.atan2(v, u)
        delta = math.acos(1.0 / math.sqrt(r2))
        out: list[Point] = []
        # In the unit-circle frame the tangent point at phi0 - delta is to the left of the
        # ray p -> centre (the ray points along phi0 + pi); the affine map keeps orientation
        # because det(diag(a, b)) > 0 and rotations keep it.
        for phi in (phi0 - delta, phi0 + delta):
            uu, vv = a * math.cos(phi), b * math.sin(phi)
            out.append((float(self.cx[k]) + uu * c - vv * s, float(self.cy[k]) + uu * s + vv * c))
        return (out[0], out[1])

    def support_point(self, k: int, nx: float, ny: float) -> Point:
        """The boundary point of ellipse ``k`` farthest along the direction ``(nx, ny)``."""
        c, s = float(self.cos[k]), float(self.sin[k])
        a, b = float(self.a[k]), float(self.b[k])
        # direction in the ellipse's own axes, scaled to the unit circle
        nu = (nx * c + ny * s) * a
        nv = (ny * c - nx * s) * b
        norm = math.hypot(nu, nv)
        uu, vv = a * nu / norm, b * nv / norm
        return (float(self.cx[k]) + uu * c - vv * s, float(self.cy[k]) + uu * s + vv * c)


# A chord whose squared length in an ellipse's unit frame is below this is a point: its
# ``aa`` is subnormal (a chord some 1e-160 long), ``aa * cc`` underflows to zero, and the
# quadratic would call a point outside the disc a hit. Such a chord is 1e-154 of a
# semi-axis long, far below what a double resolves at the outline.
_POINT_CHORD_AA = float(np.finfo(np.float64).tiny)


def _chord_roots(u0: FloatArray, v0: FloatArray, du: FloatArray, dv: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(aa, cc, disc, t_in, t_out)`` of ``|(u0, v0) + t (du, dv)|^2 = 1``; ``aa`` is 0
    for a point chord (see ``_POINT_CHORD_AA``)."""
    aa = du * du + dv * dv
    aa = np.where(aa < _POINT_CHORD_AA, 0.0, aa)
    bb = u0 * du + v0 * dv
    cc = u0 * u0 + v0 * v0 - 1.0
    disc = bb * bb - aa * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        t_in = (-bb - root) / aa
        t_out = (-bb + root) / aa
    return aa, cc, disc, t_in, t_out


def _hits(aa: FloatArray, cc: FloatArray, disc: FloatArray, t_in: FloatArray,
          t_out: FloatArray) -> NDArray[np.bool_]:
    with np.errstate(invalid="ignore"):  # a point chord's inf - inf: decided by aa and cc
        hit = (disc > 0.0) & (t_in < 1.0) & (t_out > 0.0) & (t_out - t_in > 1e-12)
    point = aa <= 0.0
    return np.asarray(np.where(point, cc < 0.0, hit))


def _chord_hits(u0: FloatArray, v0: FloatArray, du: FloatArray, dv: FloatArray
                ) -> NDArray[np.bool_]:
    """Whether each chord ``(u0, v0) + t (du, dv)`` enters the unit disc's interior for
    some ``t`` in (0, 1) (a touching chord does not; a point chord does when inside)."""
    return _hits(*_chord_roots(u0, v0, du, dv))


def _chord(u0: FloatArray, v0: FloatArray, du: FloatArray, dv: FloatArray
           ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Entry/exit parameters of the chord through the unit disc's interior and
    :func:`_chord_hits`; a point chord gets (-inf, inf) inside and (inf, -inf) outside."""
    aa, cc, disc, t_in, t_out = _chord_roots(u0, v0, du, dv)
    hit = _hits(aa, cc, disc, t_in, t_out)
    deg = aa <= 0.0
    t_in = np.where(deg, np.where(cc < 0.0, -np.inf, np.inf), t_in)
    t_out = np.where(deg, np.where(cc < 0.0, np.inf, -np.inf), t_out)
    return np.asarray(t_in), np.asarray(t_out), hit


def _closest_value(u0: FloatArray, v0: FloatArray, du: FloatArray, dv: FloatArray
                   ) -> FloatArray:
    """Smallest ``|(u0, v0) + t (du, dv)|^2`` over ``t`` in [0, 1]."""
    aa = du * du + dv * dv
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(aa >= _POINT_CHORD_AA, -(u0 * du + v0 * dv) / aa, 0.0)
    t = np.clip(t, 0.0, 1.0)
    u = u0 + t * du
    v = v0 + t * dv
    return np.asarray(u * u + v * v)


def path_length_m(points: FloatArray) -> float:
    """Length of a polyline given as rows of an (n, 2) array.

    >>> path_length_m(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]]))
    6.0
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def wrap_angle_rad(angle_rad: float) -> float:
    """``angle_rad`` wrapped into [-pi, pi).

    >>> round(wrap_angle_rad(3.0 * math.pi / 2.0), 6)
    -1.570796
    """
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
