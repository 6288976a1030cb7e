"""Where a vehicle holds when its mission is about to cross an obstacle (issue 12.2).

Pure geometry: the known obstacles (inflated by ``r_safe``), the vehicle's pose and how far
it flies before the hold command lands. The in-flight controller
(:mod:`companion.flight_controller`) commands the place found here.

* **Fixed wing:** an orbit tangent to the course at the point the vehicle reaches when the
  command lands (``lead_s`` later, along the turn it is in: :mod:`mission.motion`; an
  orbit tangent to the course it had, straight ahead, is joined from outside its circle
  by a plane in a turn, and the capture overshoots), at the loiter radius (the tightest
  orbit a plane holds with margin to correct, 1.25 minimum turn radii), on the side that is
  clear. Grades, best
  first: clear of the obstacles grown by room to settle (``max(r_safe, R_min / 4)``: the
  orbit is captured with an overshoot); clear of the inflated outlines; then an orbit
  *not* tangent to the course, near where the command lands, whose circle and whole
  capture (:func:`mission.orbit_capture.orbit_capture_m`, from the pose where the command
  lands and from the vehicle's pose now) stay clear of the inflated outlines; then
  tangent orbits clear of half the margin, of the real outlines. Failing all of them, the
  orbit that enters the real outlines least (in steps of 25, 50, 100, 200 m), with
  ``clear`` False: the caller decides whether that is better than flying on. (The checked
  capture: in a pocket of an enclosed world, a thorough property run's counterexample,
  no tangent orbit was clear, the least-bad one took the plane 63 m into an obstacle, and
  orbits clear of the inflated outlines had their centres 50 m from the plane.)
* **Multirotor:** a stop point: where it stops braking at ``brake_mps2``, or where it is,
  clear of the obstacles grown by twice the acceptance radius; failing that, where it is
  (``clear`` while its braking path stays out of the real outlines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.geometry import Ellipse, EllipseArray, Point
from mission.loiter import circle_enters, tangent_loiter
from mission.motion import predicted_poses
from mission.orbit_capture import Orbit, orbit_capture_m
from mission.setg_tg import Bounds
from mission.vehicle import VehicleProfile, VehicleType

__all__ = ["HoldPlace", "hold_place", "hold_radius_m"]

#: how deep (m) into the real outlines the least-bad orbit may go, tried in this order
_INTRUSION_STEPS_M = (25.0, 50.0, 100.0, 200.0)
#: where an orbit off the course's tangent may be centred: rings round the landing point
#: (in loiter radii) and directions on each
_OFF_TANGENT_RINGS = (0.0, 0.5, 1.0, 1.5, 2.0)
_OFF_TANGENT_DIRECTIONS = 8


@dataclass(frozen=True, slots=True)
class HoldPlace:
    """A hold: the orbit's (or stop point's) centre and radius, the orbit's direction, what
    it is clear of (``note``) and whether it is clear of the real outlines at least."""

    center_m: Point
    radius_m: float
    clockwise: bool
    note: str
    clear: bool
    #: the best grade: a clear stop, or an orbit clear with room to settle (the capture's
    #: overshoot); the caller may wait for such a place while the conflict is far
    settled: bool = False


def _shrunk(known: tuple[Ellipse, ...], shrink_m: float) -> list[Ellipse]:
    """``known`` with ``shrink_m`` off both semi-axes (negative: grown; at least 1 m left
    of each)."""
    return [Ellipse(e.cx_m, e.cy_m, max(e.a_m - shrink_m, 1.0), max(e.b_m - shrink_m, 1.0),
                    e.theta_rad) for e in known]


def _captured_orbit(exact: EllipseArray, poses: list[tuple[Point, Point]], radius_m: float,
                    turn_radius_m: float, bounds_m: Bounds | None) -> HoldPlace | None:
    """An orbit of ``radius_m`` near the last of ``poses`` (position, unit course), in
    either direction, whose circle and capture from every pose stay out of ``exact`` (the
    inflated outlines), nearest first; None when there is none (module notes)."""
    (ax, ay), _h = poses[-1]
    for k in _OFF_TANGENT_RINGS:
        steps = 1 if k == 0.0 else _OFF_TANGENT_DIRECTIONS
        for j in range(steps):
            a = 2.0 * math.pi * j / steps
            c = (ax + k * radius_m * math.cos(a), ay + k * radius_m * math.sin(a))
            if bounds_m is not None and not (
                    bounds_m[0] <= c[0] - radius_m and c[0] + radius_m <= bounds_m[2]
                    and bounds_m[1] <= c[1] - radius_m and c[1] + radius_m <= bounds_m[3]):
                continue
            if circle_enters(exact, c, radius_m):
                continue
            for clockwise in (True, False):
                orbit = Orbit(c, radius_m, clockwise)
                if all(_capture_clear(exact, p, h, orbit, turn_radius_m) for p, h in poses):
                    return HoldPlace(c, radius_m, clockwise, "clear orbit off the course's "
                                     "tangent, its capture checked", True, settled=True)
    return None


def _capture_clear(exact: EllipseArray, position_m: Point, heading: Point, orbit: Orbit,
                   turn_radius_m: float) -> bool:
    """Whether the way onto ``orbit`` from ``position_m`` on course ``heading`` stays out
    of ``exact`` (checked along its chords)."""
    path = orbit_capture_m(position_m, math.atan2(heading[1], heading[0]), orbit,
                           max(turn_radius_m, 1.0), step_m=20.0)
    return len(path) < 2 or exact.polyline_min_value(np.asarray(path)) >= 1.0


def hold_radius_m(vehicle: VehicleProfile) -> float:
    """The radius a vehicle holds at: a plane's loiter radius (no tighter than its turn), a
    multirotor's acceptance radius (it stops)."""
    if vehicle.type is VehicleType.FIXED_WING:
        return max(vehicle.loiter_radius_m, vehicle.min_turn_radius_m, 1.0)
    return vehicle.acceptance_radius_m


def hold_place(known: tuple[Ellipse, ...], vehicle: VehicleProfile, *, position_m: Point,
               velocity_mps: Point, heading_rad: float | None, lead_s: float,
               r_safe_m: float, bounds_m: Bounds | None,
               brake_mps2: float, turn_rate_rps: float = 0.0) -> HoldPlace:
    """The hold for a vehicle at ``position_m`` (module notes). ``lead_s``: the time until
    the command takes effect (vehicle seconds); ``turn_rate_rps``: the rate the vehicle's
    course turns at meanwhile (counter-clockwise positive)."""
    pos = (float(position_m[0]), float(position_m[1]))
    ve, vn = velocity_mps
    hx, hy = ((math.cos(heading_rad), math.sin(heading_rad)) if heading_rad is not None
              else (1.0, 0.0))
    ahead = (pos[0] + ve * lead_s, pos[1] + vn * lead_s)
    ahead_h = (hx, hy)
    if heading_rad is not None and turn_rate_rps and vehicle.type is VehicleType.FIXED_WING:
        # a plane in a turn (on an orbit) is round it when the command lands: the orbit is
        # tangent to the course it then has, where it then is
        pose = predicted_poses(pos, heading_rad, math.hypot(ve, vn), turn_rate_rps,
                               from_s=lead_s, to_s=lead_s)[0]
        ahead = pose.position_m
        ahead_h = (math.cos(pose.course_rad), math.sin(pose.course_rad))
    exact = EllipseArray(known)
    if len(exact) and exact.first_hit(pos, ahead) >= 0:
        ahead, ahead_h = pos, (hx, hy)
    if vehicle.type is not VehicleType.FIXED_WING:
        speed = math.hypot(ve, vn)
        stop = speed * speed / (2.0 * brake_mps2)
        brake = (pos[0] + hx * stop, pos[1] + hy * stop)
        disc = 2.0 * vehicle.acceptance_radius_m
        grown = EllipseArray([e.inflated(disc) for e in known])
        for p in (brake, pos):
            if not len(grown) or (not grown.containing(*p).any()
                                  and grown.first_hit(pos, p) < 0):
                return HoldPlace(p, hold_radius_m(vehicle), True, "clear stop", True,
                                 settled=True)
        # it brakes along its course all the same: clear of the real outlines unless that
        # braking path enters one (stopping beats flying on into a conflict)
        real = EllipseArray(_shrunk(known, r_safe_m))
        return HoldPlace(pos, hold_radius_m(vehicle), True,
                         "stop where it is (not clear)",
                         not len(real) or real.first_hit(pos, brake) < 0)
    loiter_r = hold_radius_m(vehicle)
    # first with room to settle: the command lands where the vehicle is a latency later,
    # maybe in a turn, and the orbit is captured with an overshoot (seen on the stub: 65 m
    # outside a 200 m orbit, into an obstacle 51 m beyond it)
    settle = max(r_safe_m, 0.25 * vehicle.min_turn_radius_m)
    grades: list[tuple[float, str, bool]] = [
        (-settle, "clear orbit with room to settle", True), (0.0, "clear orbit", True),
        (0.5 * r_safe_m, "orbit clear of half the margin", True),
        (r_safe_m, "orbit clear of the real outlines only", True)]
    grades += [(r_safe_m + d, f"NO clear orbit found: the least bad enters the real "
                              f"outlines by up to {d:.0f} m", False)
               for d in _INTRUSION_STEPS_M]
    # where to orbit from: where the command lands, where the vehicle is, and a little
    # further along its course if the way there is clear (the orbits round the first two
    # may all be blocked in a dense pocket)
    places = [(ahead, ahead_h), (pos, (hx, hy))]
    for k in (1, 2, 3):
        q = (ahead[0] + ahead_h[0] * 0.5 * k * loiter_r,
             ahead[1] + ahead_h[1] * 0.5 * k * loiter_r)
        if len(exact) and (exact.first_hit(ahead, q) >= 0 or exact.containing(*q).any()):
            break
        places.append((q, ahead_h))
    # the loiter radius only: a plane holds no tighter orbit with margin to correct (the
    # SITL stub flies a 200 m request at its 250 m loiter radius; an orbit chosen at the
    # minimum turn radius as "clear of half the margin" took the plane 23 m into the
    # obstacle on every lap of a simulated flight)
    for grade, (shrink, note, clear) in enumerate(grades):
        if grade == 2 and len(exact):
            off = _captured_orbit(exact, [(pos, (hx, hy)), (ahead, ahead_h)], loiter_r,
                                  vehicle.min_turn_radius_m, bounds_m)
            if off is not None:
                return off
        obstacles = list(known) if shrink == 0.0 else _shrunk(known, shrink)
        for p, (ux, uy) in places:
            back = (p[0] - ux * loiter_r, p[1] - uy * loiter_r)
            loiter = tangent_loiter([back, p], obstacles, radius_m=loiter_r,
                                    bounds_m=bounds_m, max_extension_m=0.0)
            if loiter is not None:
                return HoldPlace(loiter.center_m, loiter_r, loiter.clockwise, note, clear,
                                 settled=grade == 0)
    # nothing at all: the side away from the nearest obstacle, said as such
    left = (pos[0] - hy * loiter_r, pos[1] + hx * loiter_r)
    right = (pos[0] + hy * loiter_r, pos[1] - hx * loiter_r)
    if not len(exact):
        return HoldPlace(left, loiter_r, False, "orbit on the left", True, settled=True)
    vals = [float(exact.values(np.array([c])).min()) for c in (left, right)]
    if vals[0] >= vals[1]:
        return HoldPlace(left, loiter_r, False, "NO clear orbit found: orbiting on the left",
                         False)
    return HoldPlace(right, loiter_r, True, "NO clear orbit found: orbiting on the right",
                     False)
