"""The path a fixed wing flies from its pose onto an orbit (a loiter item, a hold).

A loiter controller (ArduPlane's L1 ``update_loiter``, PX4's NPFG loiter) steers onto the
circle from wherever the aircraft is: the course it asks for points along the circle,
tilted towards it by the radial error; the turn is limited by the aircraft's minimum turn
radius. An aircraft that meets the circle on its tangent is on the orbit at once; one that
meets it on another course, or from inside, swings out. On the wrong heading the swing is
a reversal at the minimum turn radius: a plane 18 m inside a clockwise 250 m orbit, heading
against it, went 335 m outside the circle (this model; the SITL stub flew the same and,
in a simulated flight, 104 m into an obstacle the companion had never checked there).

:func:`orbit_capture_m` dead-reckons that swing in steps of distance, so the in-flight
controller can check what the aircraft will really sweep on its way onto an orbit. The
course field's width is half the turn radius (the stub's and ArduPlane's L1 distance are
about one turn radius); the swing's size is set by the turn radius, whatever the exact
law.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.geometry import Point, wrap_angle_rad

__all__ = ["Orbit", "orbit_capture_m"]

#: on the orbit: radial error at most this share of the radius (plus 2 m) ...
_SETTLED_RADIAL = 0.02
#: ... and the course within this of the circle's tangent
_SETTLED_COURSE_RAD = math.radians(5.0)


@dataclass(frozen=True, slots=True)
class Orbit:
    """A circle flown in one direction (seen from above, north up)."""

    center_m: Point
    radius_m: float
    clockwise: bool


def orbit_capture_m(position_m: Point, course_rad: float, orbit: Orbit, turn_radius_m: float,
                    *, step_m: float = 10.0) -> list[Point]:
    """The points a fixed wing at ``position_m`` on ``course_rad`` (counter-clockwise from
    east) flies until it is on ``orbit`` (module notes), every ``step_m``; the first point
    is ``position_m``. Stops after three circumferences and four turn circles of flight if
    it has not settled (the orbit is then flown as it is)."""
    if not (turn_radius_m > 0.0 and orbit.radius_m > 0.0 and step_m > 0.0):
        raise ValueError(f"turn_radius_m, orbit.radius_m and step_m must be > 0, got "
                         f"{turn_radius_m!r}, {orbit.radius_m!r}, {step_m!r}")
    cx, cy = orbit.center_m
    r = orbit.radius_m
    sign = -1.0 if orbit.clockwise else 1.0
    width = 0.5 * turn_radius_m
    max_curvature = 1.0 / turn_radius_m
    x, y = float(position_m[0]), float(position_m[1])
    psi = course_rad
    out: list[Point] = [(x, y)]
    budget_m = 2.0 * math.pi * (3.0 * r + 4.0 * turn_radius_m)
    flown = 0.0
    while flown < budget_m:
        rx, ry = x - cx, y - cy
        d = math.hypot(rx, ry)
        err = d - r
        theta = math.atan2(ry, rx)
        tangent = theta + sign * math.pi / 2.0
        heading_err = wrap_angle_rad(theta + sign * (math.pi / 2.0 + math.atan(err / width)) - psi)
        if abs(err) <= _SETTLED_RADIAL * r + 2.0 and abs(wrap_angle_rad(tangent - psi)) \
                <= _SETTLED_COURSE_RAD:
            break
        feed_forward = sign / r if abs(err) < width else 0.0
        k = max(-max_curvature, min(max_curvature, feed_forward + 4.0 * heading_err
                                    / turn_radius_m))
        if abs(k) < 1e-12:
            x += step_m * math.cos(psi)
            y += step_m * math.sin(psi)
        else:
            new = psi + k * step_m
            x += (math.sin(new) - math.sin(psi)) / k
            y -= (math.cos(new) - math.cos(psi)) / k
            psi = new
        flown += step_m
        out.append((x, y))
    return out
