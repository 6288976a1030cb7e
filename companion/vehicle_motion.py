"""The vehicle's turn rate from successive reports: what :func:`mission.motion.predicted_poses`
dead-reckons along to find where the vehicle will be when a command lands.

A command sent now takes effect a round trip (and the report's own age) later; a plane on
an orbit has turned on by then — 70 degrees in 3.5 s on a 250 m circle at 20 m/s. A check
made from the last reported pose judges a pose the vehicle has left (seen in simulated
flights: an item made current from an orbit was judged clear from where the last report
put the plane, and taken 60 degrees further round, from where the way onto it crossed an
obstacle 118 m ahead).
"""

from __future__ import annotations

import math

__all__ = ["TurnRate"]

#: reports further apart than this (vehicle seconds) do not give a turn rate
_MAX_GAP_S = 2.0


class TurnRate:
    """The course's rate of change (rad/s of vehicle time) between the two latest reports,
    in the vehicle's own order (a report older than the latest is ignored: links reorder)."""

    def __init__(self, max_rate_rps: float) -> None:
        self._max_rate_rps = max_rate_rps
        self._last: tuple[float, float] | None = None  # (boot_s, course_rad)
        self.rate_rps = 0.0

    def add(self, boot_s: float, course_rad: float | None) -> None:
        """One report's vehicle time and course (None: no course, the rate is forgotten)."""
        if course_rad is None:
            self._last, self.rate_rps = None, 0.0
            return
        last = self._last
        if last is not None and boot_s <= last[0]:
            return
        if last is not None and boot_s - last[0] <= _MAX_GAP_S:
            turned = math.remainder(course_rad - last[1], math.tau)
            rate = turned / (boot_s - last[0])
            self.rate_rps = max(-self._max_rate_rps, min(self._max_rate_rps, rate))
        else:
            self.rate_rps = 0.0
        self._last = (boot_s, course_rad)
