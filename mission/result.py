"""What a planner returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from mission.geometry import FloatArray, path_length_m

if TYPE_CHECKING:
    from mission.short_legs import ShortLeg

__all__ = ["PlanResult", "PlanStatus", "PlannerKind"]


class PlanStatus(Enum):
    """Outcome of a planning call."""

    OK = "ok"
    NO_PATH = "no_path"


class PlannerKind(Enum):
    """Which planner to run (``--planner``)."""

    SETG_TG = "setg-tg"
    OPTIMAL = "optimal"


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A verified route (or the reason there is none).

    ``waypoints_m`` has shape (n, 2), start first and goal last, metres, read-only; it is
    empty when ``status`` is NO_PATH. ``planner`` names the planner that produced the
    route (``"setg-tg"``, ``"optimal"``, or ``"optimal (fallback: <reason>)"``).
    ``raw_length_m`` is the length before the optional shortening pass.
    ``lower_bound_m`` is the length no collision-free route between the same start and goal
    can beat: the optimal planner's arc-exact optimum (among the obstacles grown by its
    planning pad of 1e-7 of the world's extent); NaN when the planner does not know it.
    ``short_legs`` are the legs under the vehicle's shortest leg that the geometry leaves
    (:func:`mission.short_legs.lengthen_short_legs`; empty unless a leg length was asked).
    """

    status: PlanStatus
    planner: str
    waypoints_m: FloatArray
    raw_length_m: float
    message: str = ""
    iterations: int = 0
    raw_waypoints_m: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    lower_bound_m: float = math.nan
    short_legs: tuple[ShortLeg, ...] = ()

    def __post_init__(self) -> None:
        for arr in (self.waypoints_m, self.raw_waypoints_m):
            arr.setflags(write=False)

    @property
    def ok(self) -> bool:
        """True when a verified route was found."""
        return self.status is PlanStatus.OK

    @property
    def length_m(self) -> float:
        """Length of the returned route."""
        return path_length_m(self.waypoints_m)
