"""Short legs removed where the geometry leaves a choice, reported where it does not
(mission.short_legs, issue 13.5)."""

from __future__ import annotations

import numpy as np

from mission.geometry import Ellipse, EllipseArray
from mission.planner import plan_route
from mission.result import PlannerKind
from mission.setg_tg import verify_route
from mission.short_legs import lengthen_short_legs


def _legs(route: np.ndarray) -> np.ndarray:
    return np.hypot(*np.diff(route, axis=0).T)


def test_a_waypoint_whose_neighbours_see_each_other_is_dropped() -> None:
    route = np.array([[0.0, 0.0], [500.0, 0.0], [530.0, 20.0], [1000.0, 0.0]])
    out, left = lengthen_short_legs(route, EllipseArray([]), 100.0)
    assert left == ()
    assert len(out) == 3 and (_legs(out) >= 100.0).all()
    assert out[0].tolist() == [0.0, 0.0] and out[-1].tolist() == [1000.0, 0.0]


def test_two_corners_round_an_obstacle_merge_where_the_outer_legs_meet() -> None:
    # a convex turn round a disc in two steps 60 m apart: the leg's ends cannot be dropped
    # (the disc is between their neighbours), but the outer legs' lines meet outside it
    disc = Ellipse(0.0, 0.0, 300.0, 300.0)
    p, q = np.array([-30.0, 301.0]), np.array([30.0, 301.0])
    route = np.array([[-2000.0, 0.0], p, q, [2000.0, 0.0]])
    exact = EllipseArray([disc])
    assert verify_route(exact, route, None)
    out, left = lengthen_short_legs(route, exact, 100.0)
    assert left == ()
    assert len(out) == 3 and verify_route(exact, out, None)
    assert out[1][1] > 301.0  # the meeting point, outside the corner


def test_a_leg_the_geometry_fixes_is_kept_and_said_where() -> None:
    # an S-bend between two discs (over the first, under the second): the neighbours of
    # neither end see each other, and the outer legs' lines meet behind the leg
    discs = [Ellipse(0.0, -400.0, 400.0, 400.0), Ellipse(70.0, 408.4, 400.0, 400.0)]
    exact = EllipseArray(discs)
    route = np.array([[-1500.0, -118.8], [0.0, 12.3], [70.0, -0.8], [1570.0, 231.8]])
    assert verify_route(exact, route, None)
    out, left = lengthen_short_legs(route, exact, 100.0)
    assert np.array_equal(out, route)
    assert [leg.index for leg in left] == [1]
    assert left[0].near_obstacles == (1, 0)  # waypoint 1 is 1.8 m from the second disc
    assert left[0].describe(("hill", "mast")) == (
        "leg 1 (waypoint 1 -> 2) is 71.2 m, from (0, 12) to (70, -1) m, next to mast and hill")


def test_the_planner_applies_it_when_a_leg_length_is_asked() -> None:
    obstacles = [Ellipse(1500.0, 1000.0, 400.0, 250.0, 0.3),
                 Ellipse(2300.0, 1150.0, 300.0, 200.0, -0.4)]
    fine = plan_route((100.0, 1000.0), (3900.0, 1000.0), obstacles,
                      planner=PlannerKind.OPTIMAL)
    flown = plan_route((100.0, 1000.0), (3900.0, 1000.0), obstacles,
                       planner=PlannerKind.OPTIMAL, arc_leg_m=100.0)
    assert (_legs(np.asarray(fine.waypoints_m)) < 100.0).any()
    legs = _legs(np.asarray(flown.waypoints_m))
    assert all(legs[leg.index] < 100.0 for leg in flown.short_legs)
    assert int((legs < 100.0).sum()) == len(flown.short_legs)
    assert verify_route(EllipseArray(obstacles), np.asarray(flown.waypoints_m), None)
