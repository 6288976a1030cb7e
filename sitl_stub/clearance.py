"""Clearance of the flown track to the world's obstacles (the ground truth the tests judge by).

Signed distance, in metres, negative inside:

* ellipse (a, b, theta): distance to the nearest point of the ellipse, found with the
  trig-free iteration for the closest point on an ellipse (Chou 2019, 8 iterations; accurate
  to well under 1 mm for the sizes used here); the *inflated* ellipse has semi-axes
  (a + r_safe, b + r_safe) (paper eq. 1-2) and is measured the same way.
* polygon: Euclidean distance to the polygon boundary, negative inside (even-odd rule);
  the inflated region is the polygon buffered by r_safe (Minkowski sum with a disc), whose
  signed distance is exactly ``d_polygon - r_safe``.

:class:`ClearanceMonitor` accumulates track points in a buffer and evaluates them in
vectorised batches, keeping per obstacle the minimum real and inflated clearance, where it
occurred and whether the track ever went inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sitl_stub.world import EllipseObstacle, Obstacle, PolygonObstacle, World

__all__ = [
    "ClearanceMonitor",
    "ObstacleClearance",
    "signed_distance",
    "signed_distance_ellipse",
    "signed_distance_polygon",
]

FloatArray = npt.NDArray[np.float64]
_ITERATIONS = 8


def signed_distance_ellipse(
    points: FloatArray, cx: float, cy: float, a: float, b: float, theta_rad: float
) -> FloatArray:
    """Signed distance of points (shape (n, 2)) to an ellipse; negative inside.

    >>> d = signed_distance_ellipse(np.array([[5.0, 0.0], [0.0, 0.0], [0.0, 3.0]]), 0, 0, 3, 1, 0)
    >>> [round(float(v), 6) for v in d]
    [2.0, -1.0, 2.0]
    """
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    dx = points[:, 0] - cx
    dy = points[:, 1] - cy
    u = dx * c + dy * s
    v = dy * c - dx * s
    px, py = np.abs(u), np.abs(v)
    tx = np.full(px.shape, 0.70710678)
    ty = np.full(px.shape, 0.70710678)
    a2b2 = a * a - b * b
    for _ in range(_ITERATIONS):
        x = a * tx
        y = b * ty
        ex = a2b2 * tx**3 / a
        ey = -a2b2 * ty**3 / b
        rx, ry = x - ex, y - ey
        qx, qy = px - ex, py - ey
        r = np.hypot(rx, ry)
        q = np.maximum(np.hypot(qx, qy), 1e-12)
        tx = np.clip((qx * r / q + ex) / a, 0.0, 1.0)
        ty = np.clip((qy * r / q + ey) / b, 0.0, 1.0)
        t = np.maximum(np.hypot(tx, ty), 1e-12)
        tx, ty = tx / t, ty / t
    dist = np.hypot(px - a * tx, py - b * ty)
    inside = (u / a) ** 2 + (v / b) ** 2 < 1.0
    out: FloatArray = np.where(inside, -dist, dist)
    return out


def signed_distance_polygon(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Signed distance of points (n, 2) to a simple polygon (m, 2); negative inside.

    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> d = signed_distance_polygon(np.array([[1.0, 1.0], [4.0, 1.0]]), sq)
    >>> [round(float(v), 6) for v in d]
    [-1.0, 2.0]
    """
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    ab = b - a  # (m, 2)
    len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-24)
    ap = points[:, None, :] - a[None, :, :]  # (n, m, 2)
    t = np.clip(np.einsum("nmk,mk->nm", ap, ab) / len2, 0.0, 1.0)
    nearest = a[None, :, :] + t[:, :, None] * ab[None, :, :]
    dist = np.min(
        np.hypot(points[:, None, 0] - nearest[:, :, 0], points[:, None, 1] - nearest[:, :, 1]),
        axis=1,
    )
    # even-odd point in polygon
    px, py = points[:, None, 0], points[:, None, 1]
    ay, by = a[None, :, 1], b[None, :, 1]
    ax, bx = a[None, :, 0], b[None, :, 0]
    crosses = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = ax + (py - ay) * (bx - ax) / (by - ay)
    inside = np.count_nonzero(crosses & (px < x_at), axis=1) % 2 == 1
    out: FloatArray = np.where(inside, -dist, dist)
    return out


def signed_distance(points: FloatArray, obstacle: Obstacle, margin_m: float = 0.0) -> FloatArray:
    """Signed distance to an obstacle inflated by ``margin_m`` (0: the real obstacle)."""
    if isinstance(obstacle, EllipseObstacle):
        return signed_distance_ellipse(
            points,
            obstacle.center_x_m,
            obstacle.center_y_m,
            obstacle.a_m + margin_m,
            obstacle.b_m + margin_m,
            obstacle.theta_rad,
        )
    assert isinstance(obstacle, PolygonObstacle)
    return signed_distance_polygon(points, np.asarray(obstacle.vertices_m, dtype=float)) - margin_m


@dataclass(slots=True)
class ObstacleClearance:
    """Running minimum clearance of the track to one obstacle (metres)."""

    label: str
    kind: str
    known: bool
    min_clearance_m: float = float("inf")
    min_clearance_at: tuple[float, float, float] = (float("nan"),) * 3  # t_s, x_m, y_m
    min_inflated_clearance_m: float = float("inf")
    min_inflated_at: tuple[float, float, float] = (float("nan"),) * 3
    entered: bool = False
    entered_inflated: bool = False


class ClearanceMonitor:
    """Collects track points and keeps the minimum clearances to every obstacle."""

    def __init__(self, world: World, *, batch: int = 4096) -> None:
        self._r_safe_m = world.r_safe_m
        self._obstacles: list[tuple[Obstacle, ObstacleClearance]] = []
        for known, group in ((True, world.obstacles), (False, world.unknown_obstacles)):
            for ob in group:
                kind = "ellipse" if isinstance(ob, EllipseObstacle) else "polygon"
                self._obstacles.append((ob, ObstacleClearance(ob.label, kind, known)))
        self._batch = batch
        self._buf: list[tuple[float, float, float]] = []

    def add(self, t_s: float, x_m: float, y_m: float) -> None:
        """Record one track point."""
        self._buf.append((t_s, x_m, y_m))
        if len(self._buf) >= self._batch:
            self.flush()

    def flush(self) -> None:
        """Evaluate the buffered points."""
        if not self._buf or not self._obstacles:
            self._buf.clear()
            return
        arr = np.asarray(self._buf, dtype=float)
        self._buf.clear()
        pts = arr[:, 1:3]
        for ob, acc in self._obstacles:
            real = signed_distance(pts, ob)
            inflated = signed_distance(pts, ob, self._r_safe_m) if self._r_safe_m > 0 else real
            i = int(np.argmin(real))
            if real[i] < acc.min_clearance_m:
                acc.min_clearance_m = float(real[i])
                acc.min_clearance_at = (float(arr[i, 0]), float(arr[i, 1]), float(arr[i, 2]))
            j = int(np.argmin(inflated))
            if inflated[j] < acc.min_inflated_clearance_m:
                acc.min_inflated_clearance_m = float(inflated[j])
                acc.min_inflated_at = (float(arr[j, 0]), float(arr[j, 1]), float(arr[j, 2]))
            acc.entered = acc.entered or bool(real[i] < 0.0)
            acc.entered_inflated = acc.entered_inflated or bool(inflated[j] < 0.0)

    def results(self) -> list[ObstacleClearance]:
        """Per-obstacle results (known obstacles first, in file order), after a flush."""
        self.flush()
        return [acc for _, acc in self._obstacles]
