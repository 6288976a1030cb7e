"""mission.world (validation messages, pinned) and mission.enclosing (min-area ellipse)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from mission.enclosing import enclosing_ellipse
from mission.errors import InvalidGeometryError, InvalidWorldError
from mission.world import world_from_mapping

BASE: dict[str, Any] = {
    "bounds": [0, 0, 1000, 1000],
    "r_safe": 10,
    "start": [100, 100],
    "goal": [900, 900],
    "obstacles": [{"center": [500, 500], "a": 100, "b": 50}],
}


def _with(**changes: Any) -> dict[str, Any]:
    out = {**BASE, **changes}
    return {k: v for k, v in out.items() if v is not None}


@pytest.mark.parametrize(
    ("data", "field", "message"),
    [
        (_with(goal=None), "goal", "goal: missing (required)"),
        (_with(colour="red"), "world",
         "world: unknown key 'colour' (allowed: bounds, goal, name, obstacles, origin, r_safe, "
         "start, traffic, units, unknown_obstacles)"),
        (_with(obstacles=[{"center": [500, 500], "a": 100, "b": 50, "c": 1}]), "obstacles[0]",
         "obstacles[0]: unknown key 'c' (allowed: a, b, center, theta_deg)"),
        (_with(obstacles=[{"center": [500, 500], "a": 100}]), "obstacles[0].b",
         "obstacles[0].b: missing (required)"),
        (_with(r_safe="ten"), "r_safe", "r_safe: expected a number, got 'ten'"),
        (_with(r_safe=True), "r_safe", "r_safe: expected a number, got True"),
        (_with(obstacles=[{"center": [500, math.nan], "a": 100, "b": 50}]),
         "obstacles[0].center[1]", "obstacles[0].center[1]: expected a finite number, got nan"),
        (_with(bounds=[0, 0, math.inf, 1000]), "bounds[2]",
         "bounds[2]: expected a finite number, got inf"),
        (_with(obstacles=[{"center": [500, 500], "a": 0, "b": 50}]), "obstacles[0].a",
         "obstacles[0].a: expected a semi-axis > 0, got 0.0"),
        (_with(obstacles=[{"center": [500, 500], "a": 100, "b": -5}]), "obstacles[0].b",
         "obstacles[0].b: expected a semi-axis > 0, got -5.0"),
        (_with(r_safe=-1), "r_safe", "r_safe: expected a margin >= 0, got -1"),
        (_with(start=[-5, 100]), "start",
         "start: [-5, 100] is outside the bounds [0, 0, 1000, 1000]"),
        (_with(goal=[550, 500]), "goal",
         "goal: [550, 500] is inside the inflated obstacle obstacles[0] (r_safe = 10 m)"),
        (_with(goal=[605, 500]), "goal",
         "goal: [605, 500] is inside the inflated obstacle obstacles[0] (r_safe = 10 m)"),
        (_with(obstacles=[{"polygon": [[0, 0], [10, 10], [20, 20]]}]), "obstacles[0].polygon",
         "obstacles[0].polygon: polygon is degenerate (its vertices are collinear)"),
        (_with(obstacles=[{"polygon": [[0, 0], [10, 10]]}]), "obstacles[0].polygon",
         "obstacles[0].polygon: a polygon needs at least 3 vertices, got 2"),
        (_with(obstacles=[{"polygon": [[5, 5], [5, 5], [5, 5]]}]), "obstacles[0].polygon",
         "obstacles[0].polygon: polygon vertices all coincide"),
        (_with(units="ft"), "units", "units: expected one of m, km, got 'ft'"),
        (_with(bounds=[0, 0, -1, 1000]), "bounds",
         "bounds: expected xmin < xmax and ymin < ymax, got [0, 0, -1, 1000]"),
        (_with(start=[1, 2, 3]), "start", "start: expected [x, y], got [1, 2, 3]"),
        (_with(origin={"lat_deg": 95, "lon_deg": 8}), "origin.lat_deg",
         "origin.lat_deg: expected a latitude in [-90, 90], got 95.0"),
        ([1, 2], "world", "world: expected a mapping at the top level, got [1, 2]"),
    ],
)
def test_error_messages(data: Any, field: str, message: str) -> None:
    with pytest.raises(InvalidWorldError) as err:
        world_from_mapping(data)
    assert str(err.value) == message
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_km_world_is_converted_to_metres() -> None:
    w = world_from_mapping({"units": "km", "bounds": [0, 0, 10, 10], "r_safe": 0.1,
                            "start": [1, 1], "goal": [9, 9],
                            "obstacles": [{"center": [5, 5], "a": 2, "b": 1, "theta_deg": 90}]})
    assert w.unit_m == 1000.0 and w.r_safe_m == 100.0
    e = w.obstacles[0].ellipse
    assert (e.cx_m, e.a_m, e.b_m) == (5000.0, 2000.0, 1000.0)
    assert e.theta_rad == pytest.approx(math.pi / 2)
    assert w.inflated()[0].a_m == 2100.0


# -- enclosing ellipse ---------------------------------------------------------------------
def _area(e: Any) -> float:
    return math.pi * e.a_m * e.b_m


def _inside_all(e: Any, pts: np.ndarray) -> bool:
    return all(e.value(float(x), float(y)) <= 1.0 for x, y in pts)


def test_square_gets_its_circumscribed_circle() -> None:
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    e = enclosing_ellipse(square)
    assert (e.cx_m, e.cy_m) == pytest.approx((1.0, 1.0), abs=1e-6)
    assert e.a_m == pytest.approx(math.sqrt(2), rel=1e-6)
    assert e.b_m == pytest.approx(math.sqrt(2), rel=1e-6)
    assert _inside_all(e, square)


def test_rectangle_gets_the_scaled_circle() -> None:
    # The min-area ellipse of a w x h rectangle has semi-axes w / sqrt(2), h / sqrt(2).
    rect = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 2.0], [0.0, 2.0]])
    rot = np.array([[math.cos(0.4), -math.sin(0.4)], [math.sin(0.4), math.cos(0.4)]])
    pts = rect @ rot.T + [100.0, -50.0]
    e = enclosing_ellipse(pts)
    assert e.a_m == pytest.approx(8 / math.sqrt(2), rel=1e-5)
    assert e.b_m == pytest.approx(2 / math.sqrt(2), rel=1e-5)
    assert math.tan(e.theta_rad) == pytest.approx(math.tan(0.4), rel=1e-5)
    assert _inside_all(e, pts)


def test_triangle_gets_the_steiner_circumellipse() -> None:
    # Min-area enclosing ellipse of a triangle: area 4 pi / (3 sqrt 3) x triangle area.
    tri = np.array([[0.0, 0.0], [10.0, 0.0], [3.0, 4.0]])
    e = enclosing_ellipse(tri)
    tri_area = 20.0
    assert _area(e) == pytest.approx(4 * math.pi / (3 * math.sqrt(3)) * tri_area, rel=1e-5)
    assert _inside_all(e, tri)
    # Its centre is the centroid.
    assert (e.cx_m, e.cy_m) == pytest.approx(tuple(tri.mean(axis=0)), abs=1e-5)


def test_random_polygons_are_enclosed_near_minimal() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        pts = rng.normal(size=(12, 2)) * rng.uniform(1, 100, 2) + rng.uniform(-1e3, 1e3, 2)
        e = enclosing_ellipse(pts)
        assert _inside_all(e, pts)
        # Shrinking the ellipse by 0.1% leaves some vertex outside: it is tight.
        smaller = type(e)(e.cx_m, e.cy_m, e.a_m * 0.999, e.b_m * 0.999, e.theta_rad)
        assert not _inside_all(smaller, pts)


def test_degenerate_polygons_raise() -> None:
    with pytest.raises(InvalidGeometryError, match="collinear"):
        enclosing_ellipse(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]))
