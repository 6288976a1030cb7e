"""The way a fixed wing flies onto an orbit (mission.orbit_capture)."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.orbit_capture import Orbit, orbit_capture_m

TURN_M = 200.0


def test_on_the_tangent_it_is_on_the_orbit_at_once() -> None:
    assert orbit_capture_m((250.0, 0.0), math.pi / 2, Orbit((0.0, 0.0), 250.0, False),
                           TURN_M) == [(250.0, 0.0)]
    assert orbit_capture_m((250.0, 0.0), -math.pi / 2, Orbit((0.0, 0.0), 250.0, True),
                           TURN_M) == [(250.0, 0.0)]


def test_against_the_orbit_it_reverses_outside_the_circle() -> None:
    """On the circle, course a little off the reverse of the orbit's: a turn of about
    R_min to the outside, a turn circle's diameter beyond the orbit at most."""
    pts = orbit_capture_m((250.0, 0.0), math.radians(100.0), Orbit((0.0, 0.0), 250.0, True),
                          TURN_M)
    reach = max(math.hypot(x, y) for x, y in pts)
    assert 250.0 + TURN_M < reach < 250.0 + 2.0 * TURN_M + 10.0


def test_from_inside_it_swings_out_before_it_settles() -> None:
    """The case of the simulated flight: 18 m inside a clockwise 250 m orbit, heading
    against it (north-west, the centre to the west)."""
    pts = orbit_capture_m((232.0, 11.0), math.radians(117.0), Orbit((0.0, 0.0), 250.0, True),
                          TURN_M)
    assert max(math.hypot(x, y) for x, y in pts) > 500.0
    assert abs(math.hypot(*pts[-1]) - 250.0) <= 0.02 * 250.0 + 2.0


@given(x=st.floats(-2000.0, 2000.0), y=st.floats(-2000.0, 2000.0),
       course=st.floats(-math.pi, math.pi), radius=st.floats(250.0, 600.0),
       clockwise=st.booleans())
def test_it_settles_with_curvature_no_tighter_than_the_turn(
        x: float, y: float, course: float, radius: float, clockwise: bool) -> None:
    step = 10.0
    pts = orbit_capture_m((x, y), course, Orbit((0.0, 0.0), radius, clockwise), TURN_M,
                          step_m=step)
    assert pts[0] == (x, y)
    assert abs(math.hypot(*pts[-1]) - radius) <= 0.02 * radius + 2.0
    for a, b in itertools.pairwise(pts):
        assert math.dist(a, b) == pytest.approx(step, abs=0.01)  # chord of an arc <= step
    for a, b, c in zip(pts, pts[1:], pts[2:], strict=False):
        h1 = math.atan2(b[1] - a[1], b[0] - a[0])
        h2 = math.atan2(c[1] - b[1], c[0] - b[0])
        turn = abs((h2 - h1 + math.pi) % (2.0 * math.pi) - math.pi)
        assert turn <= step / TURN_M + 1e-6


def test_bad_sizes_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="turn_radius_m"):
        orbit_capture_m((0.0, 0.0), 0.0, Orbit((0.0, 0.0), 250.0, True), 0.0)
