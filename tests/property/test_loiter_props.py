"""The finish orbit (mission.loiter.tangent_loiter) over random worlds: whatever it returns
is a circle through the route's end (or its straight extension), tangent to the last leg,
that no obstacle enters by the analytic inequality (eq. 2) sampled densely, inside the
bounds and the sensed region; when it returns None, neither side is clear at the end."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.geometry import Ellipse, EllipseArray
from mission.loiter import circle_enters, circle_points, tangent_loiter

BOUNDS = (0.0, 0.0, 4000.0, 4000.0)


@st.composite
def worlds(draw: st.DrawFn) -> tuple[list[Ellipse], list[tuple[float, float]]]:
    n = draw(st.integers(0, 12))
    obstacles = [Ellipse(draw(st.floats(0, 4000)), draw(st.floats(0, 4000)),
                         draw(st.floats(20, 600)), draw(st.floats(20, 600)),
                         draw(st.floats(0, math.pi))) for _ in range(n)]
    route = [(draw(st.floats(500, 3500)), draw(st.floats(500, 3500))) for _ in range(2)]
    return obstacles, route


def dense_min_value(obstacles: list[Ellipse], center: tuple[float, float],
                    radius_m: float) -> float:
    if not obstacles:
        return math.inf
    pts = circle_points(center, radius_m, 20000)
    return float(EllipseArray(obstacles).values(pts).min())


@settings(max_examples=300, deadline=None)
@given(worlds(), st.floats(50, 400), st.sampled_from([0.0, 400.0]),
       st.sampled_from([math.inf, 1500.0]))
def test_a_returned_orbit_is_tangent_clear_and_inside(world, radius_m: float,  # type: ignore[no-untyped-def]
                                                      extension_m: float,
                                                      sensed_m: float) -> None:
    obstacles, route = world
    if math.dist(route[0], route[1]) < 1.0:
        return
    lo = tangent_loiter(route, obstacles, radius_m=radius_m, bounds_m=BOUNDS,
                        sensed_from_m=route[0], sensed_radius_m=sensed_m,
                        max_extension_m=extension_m)
    (x0, y0), (x1, y1) = route
    leg = math.dist(route[0], route[1])
    ux, uy = (x1 - x0) / leg, (y1 - y0) / leg
    if lo is None:
        if extension_m == 0.0 and math.isinf(sensed_m):
            # at the end itself, neither side's circle is clear or inside the bounds
            for sign in (1.0, -1.0):
                c = (x1 + sign * radius_m * uy, y1 - sign * radius_m * ux)
                inside = (BOUNDS[0] <= c[0] - radius_m and c[0] + radius_m <= BOUNDS[2]
                          and BOUNDS[1] <= c[1] - radius_m and c[1] + radius_m <= BOUNDS[3])
                start = math.atan2(y1 - c[1], x1 - c[0])
                enclosed = any(math.dist((e.cx_m, e.cy_m), c) < radius_m for e in obstacles)
                assert not inside or enclosed or circle_enters(EllipseArray(obstacles), c,
                                                               radius_m, start)
        return
    ex, ey = lo.entry_m
    # the entry is on the last leg's line, at or beyond its end, and the way there is clear
    along = (ex - x1) * ux + (ey - y1) * uy
    assert abs((ex - x1) * uy - (ey - y1) * ux) < 1e-6 and -1e-6 <= along <= extension_m + 1e-6
    if along > 1e-6 and obstacles:
        assert EllipseArray(obstacles).first_hit((x1, y1), (ex, ey)) < 0
    # a circle of the radius through the entry, tangent to the leg there, turning the right way
    cx, cy = lo.center_m
    assert abs(math.dist(lo.center_m, lo.entry_m) - radius_m) < 1e-6
    assert abs((ex - cx) * ux + (ey - cy) * uy) < 1e-6
    cross = ux * (cy - ey) - uy * (cx - ex)  # > 0: centre on the left (counter-clockwise)
    assert (cross < 0) == lo.clockwise
    # clear by eq. 2 (sampled every ~6 cm on a 400 m circle), no obstacle inside the disc,
    # inside bounds and sensed area
    assert dense_min_value(obstacles, lo.center_m, radius_m) >= 1.0 - 1e-9
    assert all(math.dist((e.cx_m, e.cy_m), lo.center_m) >= radius_m for e in obstacles)
    assert BOUNDS[0] <= cx - radius_m and cx + radius_m <= BOUNDS[2]
    assert BOUNDS[1] <= cy - radius_m and cy + radius_m <= BOUNDS[3]
    assert math.dist(lo.center_m, route[0]) + radius_m <= sensed_m + 1e-6


def test_the_clear_side_is_chosen_and_an_extension_found_when_both_are_blocked() -> None:
    route = [(0.0, 0.0), (1000.0, 0.0)]
    left = Ellipse(1000.0, 480.0, 300.0, 100.0)  # across the top of the left circle
    lo = tangent_loiter(route, [left], radius_m=250.0)
    assert lo is not None and lo.clockwise and lo.entry_m == (1000.0, 0.0)
    right = Ellipse(1000.0, -480.0, 300.0, 100.0)
    assert tangent_loiter(route, [left, right], radius_m=250.0) is None
    lo = tangent_loiter(route, [left, right], radius_m=250.0, max_extension_m=500.0)
    assert lo is not None and lo.entry_m[0] > 1300.0 and abs(lo.entry_m[1]) < 1e-9
    assert dense_min_value([left, right], lo.center_m, 250.0) >= 1.0
    # an obstacle on the extension stops it
    ahead = Ellipse(1100.0, 0.0, 30.0, 30.0)
    assert tangent_loiter(route, [left, right, ahead], radius_m=250.0,
                          max_extension_m=500.0) is None


def test_the_sensed_region_limits_the_orbit() -> None:
    route = [(0.0, 0.0), (1000.0, 0.0)]
    # the circle reaches sqrt(1000^2 + 250^2) + 250 = 1281 m from the start
    assert tangent_loiter(route, [], radius_m=250.0, sensed_from_m=(0.0, 0.0),
                          sensed_radius_m=1300.0) is not None
    assert tangent_loiter(route, [], radius_m=250.0, sensed_from_m=(0.0, 0.0),
                          sensed_radius_m=1250.0) is None


def test_an_orbit_touching_the_tangent_obstacle_at_the_entry_is_clear() -> None:
    """The route's last leg is tangent to an obstacle at its end: the orbit on the far side
    touches it only there (a tangent-graph route ends like this)."""
    e = Ellipse(1000.0, -200.0, 300.0, 200.0)  # top point (1000, 0)
    lo = tangent_loiter([(0.0, 0.0), (1000.0, 0.0001)], [e], radius_m=250.0)
    assert lo is not None and not lo.clockwise  # the centre above, away from the obstacle
    assert dense_min_value([e], lo.center_m, 250.0) >= 1.0 - 1e-9
    assert np.isfinite(lo.min_value)
