"""Ground truth for range-sensor tests: where rays from a point first meet ellipses.

Written apart from both implementations under test (:mod:`mission.range_map` takes returns,
:mod:`sitl_stub.range_sensor` casts its own rays), so each is checked against this one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mission.geometry import Ellipse


def ray_ranges(ellipses: Sequence[Ellipse], origin: tuple[float, float],
               bearings_rad: np.ndarray, max_range_m: float) -> np.ndarray:
    """Range along each bearing (CCW from east) to the first ellipse boundary; NaN when
    none lies within ``max_range_m``. Solves eq. (2) = 1 along the ray (a quadratic)."""
    best = np.full(len(bearings_rad), np.inf)
    dx, dy = np.cos(bearings_rad), np.sin(bearings_rad)
    for e in ellipses:
        c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
        ox, oy = origin[0] - e.cx_m, origin[1] - e.cy_m
        u0, v0 = (ox * c + oy * s) / e.a_m, (oy * c - ox * s) / e.b_m
        du, dv = (dx * c + dy * s) / e.a_m, (dy * c - dx * s) / e.b_m
        qa, qb, qc = du * du + dv * dv, 2 * (u0 * du + v0 * dv), u0 * u0 + v0 * v0 - 1
        disc = qb * qb - 4 * qa * qc
        t = np.where(disc >= 0, (-qb - np.sqrt(np.maximum(disc, 0))) / (2 * qa), np.inf)
        best = np.minimum(best, np.where(t >= 0, t, np.inf))
    return np.where(best <= max_range_m, best, np.nan)
