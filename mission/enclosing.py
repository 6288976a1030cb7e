"""Minimum-area enclosing ellipse of a polygon footprint (Algorithm 1, line 1).

Khachiyan's algorithm on the convex hull's vertices, then a verification that every vertex
is inside (scaling the axes up by the tiny amount the iteration's tolerance leaves).
"""

from __future__ import annotations

import math

import numpy as np

from mission.errors import InvalidGeometryError
from mission.geometry import Ellipse, FloatArray

__all__ = ["enclosing_ellipse"]

_TOL = 1e-9
_MAX_ITER = 10_000


def _hull_vertices(points: FloatArray) -> FloatArray:
    if points.shape[0] < 3:
        raise InvalidGeometryError(
            f"a polygon needs at least 3 vertices, got {points.shape[0]}"
        )
    if not np.isfinite(points).all():
        raise InvalidGeometryError("polygon vertices must be finite numbers")
    span = float(np.ptp(points, axis=0).max())
    if span <= 0.0:
        raise InvalidGeometryError("polygon vertices all coincide")
    from scipy.spatial import ConvexHull, QhullError  # lazy: 0.3 s of import, polygons only

    try:
        hull = ConvexHull(points)
    except QhullError as exc:
        raise InvalidGeometryError("polygon is degenerate (its vertices are collinear)") from exc
    if hull.volume <= 1e-12 * span * span:
        raise InvalidGeometryError("polygon is degenerate (zero area)")
    return np.asarray(points[hull.vertices], dtype=float)


def enclosing_ellipse(polygon: FloatArray, *, tol: float = _TOL) -> Ellipse:
    """The minimum-area ellipse containing every vertex of ``polygon`` (shape (n, 2)).

    ``tol`` stops Khachiyan's iteration (a looser one gives a slightly larger ellipse;
    containment is made exact either way).

    >>> square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> e = enclosing_ellipse(square)
    >>> round(e.cx_m, 6), round(e.cy_m, 6), round(e.a_m, 4), round(e.b_m, 4)
    (1.0, 1.0, 1.4142, 1.4142)
    """
    pts = _hull_vertices(np.asarray(polygon, dtype=float).reshape(-1, 2))
    # Work around the centroid, scaled, for conditioning.
    mean = pts.mean(axis=0)
    scale = float(np.abs(pts - mean).max())
    x = (pts - mean) / scale
    n = x.shape[0]
    q = np.vstack((x.T, np.ones(n)))  # (3, n)
    u = np.full(n, 1.0 / n)
    for _ in range(_MAX_ITER):
        xm = q @ (u[:, None] * q.T)
        m = np.einsum("ij,ji->i", q.T, np.linalg.solve(xm, q))
        j = int(np.argmax(m))
        step = (m[j] - 3.0) / (3.0 * (m[j] - 1.0))
        new_u = (1.0 - step) * u
        new_u[j] += step
        done = float(np.linalg.norm(new_u - u)) < tol
        u = new_u
        if done:
            break
    center = x.T @ u
    cov = x.T @ (u[:, None] * x) - np.outer(center, center)
    shape = np.linalg.inv(cov) / 2.0  # (p - c)^T shape (p - c) <= 1
    # Make containment exact: scale so the worst vertex lies on the boundary.
    d = x - center
    worst = float(np.einsum("ij,jk,ik->i", d, shape, d).max())
    shape = shape / max(worst, 1.0)
    evals, evecs = np.linalg.eigh(shape)
    # eigh sorts ascending: the smallest eigenvalue is the major axis.
    a = 1.0 / math.sqrt(evals[0]) * scale
    b = 1.0 / math.sqrt(evals[1]) * scale
    theta = math.atan2(evecs[1, 0], evecs[0, 0])
    # A hair of slack so floating-point round trips keep every vertex inside.
    slack = 1.0 + 1e-9
    c = center * scale + mean
    ellipse = Ellipse(float(c[0]), float(c[1]), a * slack, b * slack, theta)
    vals = [ellipse.value(float(px), float(py)) for px, py in pts]
    if max(vals) > 1.0:
        raise InvalidGeometryError(
            f"enclosing ellipse failed verification (worst vertex value {max(vals):.12g} > 1)"
        )
    return ellipse
