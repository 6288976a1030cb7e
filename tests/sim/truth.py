"""Ground truth of a simulated flight: the real track against every obstacle of the world.

Signed distances come from the stub's own clearance code (:mod:`sitl_stub.clearance`),
negative inside; the real outline and the outline inflated by ``r_safe`` are both measured,
for known and unknown obstacles alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.world import World
from sitl_stub.clearance import signed_distance_ellipse

__all__ = ["Clearance", "track_clearance"]


@dataclass(frozen=True, slots=True)
class Clearance:
    """Smallest signed distance of a track to any obstacle (negative: inside)."""

    real_m: float
    inflated_m: float
    #: label of the obstacle nearest to the track (real outline)
    label: str

    @property
    def intrusion_m(self) -> float:
        """How deep the track went into a real obstacle (0 when it never entered one)."""
        return max(0.0, -self.real_m)

    @property
    def margin_intrusion_m(self) -> float:
        """How deep the track went into an inflated obstacle (the r_safe margin)."""
        return max(0.0, -self.inflated_m)


def track_clearance(world: World, xy_m: np.ndarray) -> Clearance:
    """Clearance of the track ``xy_m`` (shape (n, 2)) to every obstacle of ``world``."""
    obstacles = (*world.obstacles, *world.unknown_obstacles)
    best_real, best_infl, label = math.inf, math.inf, ""
    pts = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return Clearance(math.inf, math.inf, "")
    r = world.r_safe_m
    for o in obstacles:
        e = o.ellipse
        d = signed_distance_ellipse(pts, e.cx_m, e.cy_m, e.a_m, e.b_m, e.theta_rad)
        di = signed_distance_ellipse(pts, e.cx_m, e.cy_m, e.a_m + r, e.b_m + r, e.theta_rad)
        dmin = float(d.min())
        if dmin < best_real:
            best_real, label = dmin, o.label
        best_infl = min(best_infl, float(di.min()))
    return Clearance(best_real, best_infl, label)
