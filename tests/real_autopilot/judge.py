"""Judging a flown track against a world: the real obstacle outlines, known and unknown."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from companion.frames import LocalFrame
from mission.world import World
from tests.real_autopilot.observer import TrackSample

__all__ = ["TrackJudgement", "judge_track"]


@dataclass(frozen=True, slots=True)
class TrackJudgement:
    """A flown track against a world: real outlines (not inflated), known and unknown."""

    samples: int
    duration_sim_s: float
    distance_m: float
    closest_goal_m: float
    #: label -> smallest distance of the track to the real outline (negative: inside)
    clearance_m: dict[str, float]
    #: label -> smallest distance to the inflated outline (a + r_safe, b + r_safe)
    inflated_clearance_m: dict[str, float]

    @property
    def min_clearance_m(self) -> float:
        """Smallest clearance to any real obstacle (inf without obstacles)."""
        return min(self.clearance_m.values(), default=math.inf)

    @property
    def min_inflated_clearance_m(self) -> float:
        """Smallest clearance to any inflated obstacle."""
        return min(self.inflated_clearance_m.values(), default=math.inf)

    @property
    def entered(self) -> list[str]:
        """Labels of the real obstacles the track entered."""
        return [k for k, v in self.clearance_m.items() if v < 0.0]

    def summary(self) -> str:
        """One line for the test output and docs."""
        return (f"{self.samples} positions over {self.duration_sim_s:.0f} s vehicle time, "
                f"{self.distance_m:.0f} m flown, closest to the goal {self.closest_goal_m:.1f}"
                f" m, min clearance real {self.min_clearance_m:.1f} m, inflated "
                f"{self.min_inflated_clearance_m:.1f} m")


def _signed_distance(points: np.ndarray, ellipse: Any) -> float:
    """Smallest distance from ``points`` (dense polyline) to the ellipse outline, negative
    when a point is inside (the outline sampled at 1000 points: error < 5e-6 of a)."""
    outline = ellipse.boundary(1000)
    d = np.sqrt(((points[:, None, :] - outline[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    inside = np.array([ellipse.contains(float(x), float(y)) for x, y in points])
    return float(np.where(inside, -d, d).min())


def _densify(points: np.ndarray, step_m: float = 2.0) -> np.ndarray:
    out = [points[:1]]
    for p, q in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.hypot(*(q - p))) / step_m))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(p + t * (q - p))
    return np.vstack(out)


def judge_track(track: Sequence[TrackSample], world: World, *,
                min_alt_m: float = 0.0) -> TrackJudgement:
    """Clearance of the track (positions above ``min_alt_m`` relative altitude, the
    straight lines between them included) to every real obstacle of ``world``."""
    if world.origin is None:
        raise ValueError(f"world {world.name!r} has no origin: cannot place a geodetic track")
    frame = LocalFrame.from_origin(world.origin)
    flying = [s for s in track if s.rel_alt_m >= min_alt_m]
    if not flying:
        return TrackJudgement(0, 0.0, 0.0, math.inf, {}, {})
    local = frame.to_local_array(np.array([[s.lat_deg, s.lon_deg] for s in flying]))
    dense = _densify(local) if len(local) > 1 else local
    clearance: dict[str, float] = {}
    inflated: dict[str, float] = {}
    for obstacle in (*world.obstacles, *world.unknown_obstacles):
        clearance[obstacle.label] = _signed_distance(dense, obstacle.ellipse)
        inflated[obstacle.label] = _signed_distance(
            dense, obstacle.ellipse.inflated(world.r_safe_m))
    gx, gy = world.goal_m
    closest = float(np.hypot(dense[:, 0] - gx, dense[:, 1] - gy).min())
    distance = float(np.hypot(*np.diff(local, axis=0).T).sum()) if len(local) > 1 else 0.0
    return TrackJudgement(len(flying), flying[-1].time_boot_s - flying[0].time_boot_s,
                          distance, closest, clearance, inflated)
