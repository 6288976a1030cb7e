"""Where the vehicle will be when a command lands: its turn rate from successive reports,
and its poses dead-reckoned along that turn.

A command sent now takes effect a round trip (and the report's own age) later; a plane on
an orbit has turned on by then — 70 degrees in 3.5 s on a 250 m circle at 20 m/s. A check
made from the last reported pose judges a pose the vehicle has left (seen in simulated
flights: an item made current from an orbit was judged clear from where the last report
put the plane, and taken 60 degrees further round, from where the way onto it crossed an
obstacle 118 m ahead).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.geometry import Point

__all__ = ["Pose", "TurnRate", "predicted_poses"]

#: reports further apart than this (vehicle seconds) do not give a turn rate
_MAX_GAP_S = 2.0


@dataclass(frozen=True, slots=True)
class Pose:
    """A position and course (radians, counter-clockwise from east)."""

    position_m: Point
    course_rad: float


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


def predicted_poses(position_m: Point, course_rad: float, speed_mps: float,
                    rate_rps: float, *, from_s: float, to_s: float,
                    samples: int = 5) -> list[Pose]:
    """The vehicle's poses ``from_s`` to ``to_s`` (vehicle seconds after the report) on a
    constant turn at ``rate_rps`` and ground speed ``speed_mps``: ``samples`` poses, evenly
    spaced, both ends included."""
    if samples < 2 or to_s <= from_s:
        times = [max(from_s, 0.0)]
    else:
        times = [from_s + (to_s - from_s) * k / (samples - 1) for k in range(samples)]
    x0, y0 = position_m
    out: list[Pose] = []
    for t in times:
        turned = rate_rps * t
        if abs(turned) < 1e-9:
            dist = speed_mps * t
            out.append(Pose((x0 + dist * math.cos(course_rad),
                             y0 + dist * math.sin(course_rad)), course_rad))
            continue
        radius = speed_mps / rate_rps  # signed: positive turns left
        end = course_rad + turned
        out.append(Pose((x0 + radius * (math.sin(end) - math.sin(course_rad)),
                         y0 - radius * (math.cos(end) - math.cos(course_rad))), end))
    return out
