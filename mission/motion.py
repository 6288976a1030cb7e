"""A vehicle's poses dead-reckoned along a constant turn: where it will be when a command
sent now lands (the in-flight controller's checks, :mod:`mission.hold_place`).

A command takes effect a round trip (and the report's own age) later; a plane on an orbit
has turned on by then — 70 degrees in 3.5 s on a 250 m circle at 20 m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.geometry import Point

__all__ = ["Pose", "predicted_poses"]


@dataclass(frozen=True, slots=True)
class Pose:
    """A position and course (radians, counter-clockwise from east)."""

    position_m: Point
    course_rad: float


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
