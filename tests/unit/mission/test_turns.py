"""Sharp fixed-wing turns at waypoints (mission.turns): left, anticipated, looped, blocked."""

from __future__ import annotations

import itertools
import math

import numpy as np

from mission.geometry import Ellipse, EllipseArray
from mission.turns import flyable_turns

R = 200.0


def _min_value(obstacles: list[Ellipse], route: np.ndarray, step_m: float = 2.0) -> float:
    """eq. (2) sampled every ``step_m`` along the polyline."""
    pts = [route[0]]
    for a, b in itertools.pairwise(route):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step_m))
        pts.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return float(EllipseArray(obstacles).values(np.array(pts)).min())


def _max_turn_deg(route: np.ndarray) -> float:
    d = np.diff(route, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    t = np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)
    return float(np.degrees(t.max())) if len(t) else 0.0


def test_gentle_turns_are_left_to_the_autopilot() -> None:
    route = [(0.0, 0.0), (1000.0, 0.0), (2000.0, 300.0)]  # 17 deg
    t = flyable_turns(route, [Ellipse(1500.0, -600.0, 200.0, 200.0)], turn_radius_m=R)
    assert not t.changed and t.blocked == 0
    assert t.route_m.tolist() == [list(p) for p in route]
    assert t.source == (0, 1, 2) and t.note == ""


def test_a_right_angle_turn_with_room_beyond_the_corner_is_left_alone() -> None:
    route = [(0.0, 1000.0), (0.0, 0.0), (1000.0, 0.0)]
    t = flyable_turns(route, [Ellipse(-600.0, 600.0, 150.0, 150.0)], turn_radius_m=R)
    assert not t.changed and t.blocked == 0


def test_a_right_angle_turn_at_a_tangent_point_is_anticipated() -> None:
    # Coming south onto the top of an obstacle and turning east there (a tangent point):
    # the fly-over turn overshoots south by ~r into it; the fillet stays above it.
    obstacle = Ellipse(0.0, -400.0, 300.0, 350.0)
    route = [(0.0, 1000.0), (0.0, 0.0), (1000.0, 0.0)]
    assert EllipseArray([obstacle]).polyline_min_value(np.array(route)) >= 1.0
    t = flyable_turns(route, [obstacle], turn_radius_m=R)
    assert t.filleted == 1 and t.looped == 0 and t.blocked == 0
    assert t.source[0] == 0 and t.source[-1] == 2
    assert t.source.count(1) == 1 and t.source[-2] == 1  # the fillet's end stands for it
    out = t.route_m
    start, end = out[1], out[-2]
    d = 1.2 * R * math.tan(math.pi / 4)
    assert np.allclose(start, (0.0, d)) and np.allclose(end, (d, 0.0))
    assert _max_turn_deg(out) <= 45.0 + 1e-6
    assert _min_value([obstacle], out) >= 1.0


def test_a_reversal_loops_round_the_clear_side() -> None:
    # Out east along y = 0 and straight back: the short side (right, through y < 0) holds
    # an obstacle, so the loop goes left, above the legs.
    obstacle = Ellipse(900.0, -300.0, 250.0, 200.0)
    route = [(0.0, 0.0), (1000.0, 0.0), (0.0, -20.0)]
    t = flyable_turns(route, [obstacle], turn_radius_m=R)
    assert t.looped == 1 and t.blocked == 0
    out = t.route_m
    loop = out[2:-1]
    assert loop[:, 1].max() > 1.9 * R  # round the top: about one turn diameter
    assert _min_value([obstacle], out) >= 1.0
    assert _max_turn_deg(out) <= 45.0 + 1e-6
    assert t.source == (0, 1, *([-1] * len(loop)), 2)


def test_a_reversal_in_the_open_is_still_made_explicit() -> None:
    t = flyable_turns([(0.0, 0.0), (1000.0, 0.0), (0.0, -1.0)], [], turn_radius_m=R)
    assert t.looped == 1  # its direction is not left to a few metres of cross-track error
    assert t.route_m[2:-1, 1].min() < -1.9 * R  # the short side (right)


def test_blocked_on_both_sides_is_left_and_counted() -> None:
    above, below = Ellipse(1000.0, 250.0, 300.0, 120.0), Ellipse(1000.0, -250.0, 300.0, 120.0)
    route = [(0.0, 0.0), (1000.0, 0.0), (0.0, 0.0)]
    t = flyable_turns(route, [above, below], turn_radius_m=R)
    assert t.blocked == 1 and not t.changed
    assert "blocked on both sides" in t.note


def test_the_turn_from_the_vehicle_course_is_checked_with_a_heading() -> None:
    # Heading east at the origin, the route's first leg goes back west past an obstacle
    # south of the turn: only the heading shows the turn.
    obstacle = Ellipse(100.0, -300.0, 200.0, 150.0)
    route = [(0.0, 0.0), (-1000.0, 0.0)]
    assert not flyable_turns(route, [obstacle], turn_radius_m=R).changed
    t = flyable_turns(route, [obstacle], turn_radius_m=R, heading_rad=0.0)
    assert t.looped == 1
    assert t.route_m[1:-1, 1].min() > 0.0  # round the north
    assert _min_value([obstacle], t.route_m) >= 1.0


def test_a_multirotor_radius_changes_nothing() -> None:
    route = [(0.0, 0.0), (1000.0, 0.0), (0.0, 0.0)]
    t = flyable_turns(route, [], turn_radius_m=0.0)
    assert not t.changed and t.route_m.tolist() == [list(p) for p in route]
