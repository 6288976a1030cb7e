"""Where the vehicle holds (mission.hold_place): clear when it can be, else the orbit that
enters the real outlines least, said as such."""

from __future__ import annotations

import math

import numpy as np

from mission.geometry import Ellipse, EllipseArray
from mission.hold_place import HoldPlace, hold_place
from mission.loiter import circle_enters
from mission.orbit_capture import Orbit, orbit_capture_m
from mission.vehicle import VehicleProfile, VehicleType

R_SAFE = 50.0
PLANE = VehicleProfile(min_turn_radius_m=200.0)
COPTER = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10.0,
                        min_turn_radius_m=0.0)


def _corridor(half_width_m: float) -> tuple[Ellipse, ...]:
    """Two long walls (inflated by R_SAFE) with ``half_width_m`` between y = 0 and each
    real outline."""
    return tuple(Ellipse(0.0, s * (half_width_m + 300.0), 3000.0, 300.0).inflated(R_SAFE)
                 for s in (1.0, -1.0))


def _place(known: tuple[Ellipse, ...], vehicle: VehicleProfile = PLANE) -> HoldPlace:
    speed = vehicle.cruise_speed_mps
    return hold_place(known, vehicle, position_m=(0.0, 0.0), velocity_mps=(speed, 0.0),
                      heading_rad=0.0, lead_s=2.0, r_safe_m=R_SAFE, bounds_m=None,
                      brake_mps2=3.0)


def test_in_the_open_the_orbit_has_room_to_settle() -> None:
    place = _place(_corridor(2000.0))
    assert place.clear and place.note == "clear orbit with room to settle"
    assert place.radius_m >= PLANE.min_turn_radius_m
    grown = EllipseArray([e.inflated(R_SAFE) for e in _corridor(2000.0)])
    assert not circle_enters(grown, place.center_m, place.radius_m)
    # tangent to the course, 40 m ahead (2 s at 20 m/s)
    assert math.isclose(abs(place.center_m[1]), place.radius_m, abs_tol=1e-6)


def test_a_corridor_narrower_than_the_orbit_gives_the_least_bad_one_said_so() -> None:
    # 320 m from the course to each real outline, with a 100 m margin: 220 m to each
    # inflated one, so no 250 m orbit fits even on the corridor's axis; an orbit tangent to
    # the course at the 250 m loiter radius is 500 m across: 180 m in (a 200 m one at the
    # minimum turn radius would enter less, but a plane does not hold it: the stub flies
    # it at 250 m)
    r_safe = 100.0
    real = [Ellipse(0.0, s * 620.0, 3000.0, 300.0) for s in (1.0, -1.0)]
    known = tuple(e.inflated(r_safe) for e in real)
    place = hold_place(known, PLANE, position_m=(0.0, 0.0), velocity_mps=(20.0, 0.0),
                       heading_rad=0.0, lead_s=2.0, r_safe_m=r_safe, bounds_m=None,
                       brake_mps2=3.0)
    assert not place.clear and "NO clear orbit" in place.note
    assert place.radius_m == PLANE.loiter_radius_m
    assert circle_enters(EllipseArray(real), place.center_m, place.radius_m)
    depth = float(place.note.split("up to ")[1].split(" m")[0])
    shrunk = [Ellipse(e.cx_m, e.cy_m, e.a_m - depth, e.b_m - depth) for e in real]
    assert not circle_enters(EllipseArray(shrunk), place.center_m, place.radius_m)
    assert depth == 200.0  # the first step over 180 m


def test_a_corridor_wide_enough_on_its_axis_holds_there_off_the_courses_tangent() -> None:
    """270 m from the course to each inflated outline: no orbit tangent to the course fits
    (500 m across), one centred on the axis does (20 m to spare), and the plane's way onto
    it from the corridor's axis, checked by mission.orbit_capture, stays clear."""
    known = _corridor(320.0)
    place = _place(known)
    assert place.clear and place.note.startswith("clear orbit off the course's tangent")
    assert abs(place.center_m[1]) < 1e-6
    exact = EllipseArray(list(known))
    assert not circle_enters(exact, place.center_m, place.radius_m)
    orbit = Orbit(place.center_m, place.radius_m, place.clockwise)
    capture = orbit_capture_m((0.0, 0.0), 0.0, orbit, PLANE.min_turn_radius_m)
    assert exact.values(np.asarray(capture)).min() >= 1.0


def test_a_multirotor_stops_clear_or_says_it_is_not() -> None:
    assert _place(_corridor(200.0), COPTER).clear
    # in a margin, the real outline 30 m ahead: stopping is clear of it (10 m/s: braking 17 m) ...
    margin = (Ellipse(530.0, 0.0, 500.0, 500.0).inflated(R_SAFE),)
    place = _place(margin, COPTER)
    assert place.clear and place.center_m == (0.0, 0.0) and "not clear" in place.note
    # ... 10 m ahead, it is not
    place = _place((Ellipse(510.0, 0.0, 500.0, 500.0).inflated(R_SAFE),), COPTER)
    assert not place.clear and place.center_m == (0.0, 0.0)


def test_a_turning_plane_gets_the_orbit_tangent_where_its_turn_takes_it() -> None:
    # turning left at 0.08 rad/s (a 250 m circle at 20 m/s) for the 2 s until the hold
    # lands: the plane is then 9.2 degrees round, and the orbit is tangent to that course
    # at that point (tangent to the course it had, 40 m straight ahead, it would be joined
    # from outside its circle: the capture overshoots)
    speed, rate, lead = PLANE.cruise_speed_mps, 0.08, 2.0
    place = hold_place((), PLANE, position_m=(0.0, 0.0), velocity_mps=(speed, 0.0),
                       heading_rad=0.0, lead_s=lead, r_safe_m=R_SAFE, bounds_m=None,
                       brake_mps2=3.0, turn_rate_rps=rate)
    course = rate * lead
    radius = speed / rate
    at = (radius * math.sin(course), radius * (1.0 - math.cos(course)))
    normal = (-math.sin(course), math.cos(course))  # left of the course
    side = 1.0 if not place.clockwise else -1.0  # counter-clockwise orbits lie on the left
    expect = (at[0] + side * normal[0] * place.radius_m, at[1] + side * normal[1] * place.radius_m)
    assert math.dist(place.center_m, expect) < 1e-6
    straight = _place(())
    assert math.dist(straight.center_m, place.center_m) > 10.0


def test_in_a_pocket_an_orbit_off_the_courses_tangent_with_a_checked_capture() -> None:
    """A property run's counterexample (enclosed world, ArduPilot plane, 1.2 s latency): the
    plane turns left towards a ring of obstacles (inflated, as the keeper has them). No
    orbit tangent to its course is clear, and the least-bad one took it 63 m into an
    obstacle; orbits clear of the inflated outlines lie 50 m from it. One of those is
    chosen, and the way onto it from the plane's pose is clear too."""
    ring = tuple(Ellipse(cx, cy, 440.5, 440.5) for cx, cy in (
        (6031.3, 5874.6), (5712.6, 6193.3), (6432.9, 5670.0), (5508.0, 6594.9),
        (6878.0, 5599.5), (5437.5, 7040.0), (7323.2, 5670.0), (5508.0, 7485.1),
        (5712.6, 7886.7), (6031.3, 8205.4), (6432.9, 8410.0)))
    plane = VehicleProfile(sensor_range_m=1500.0, leg_limit_m=500.0)
    pos, vel, course = (4824.2, 7539.4), (18.19, 8.32), 0.4292
    place = hold_place(ring, plane, position_m=pos, velocity_mps=vel, heading_rad=course,
                       lead_s=4.8, r_safe_m=R_SAFE, bounds_m=(0.0, 0.0, 8000.0, 8000.0),
                       brake_mps2=3.0, turn_rate_rps=0.0656)
    assert place.clear and place.note.startswith("clear orbit off the course's tangent")
    exact = EllipseArray(list(ring))
    assert not circle_enters(exact, place.center_m, place.radius_m)
    orbit = Orbit(place.center_m, place.radius_m, place.clockwise)
    capture = orbit_capture_m(pos, course, orbit, plane.min_turn_radius_m)
    assert exact.values(np.asarray(capture)).min() >= 1.0
