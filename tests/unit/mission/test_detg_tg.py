"""DETG-TG: pop-up replanning (Fig. 4), heading handling, Algorithm 2, sensing, offline sim."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.detg_sim import simulate, simulate_popup, simulate_unknown, track_clearance_m
from companion.config import load_world
from mission import detg_tg, setg_tg
from mission.detg_tg import (
    ReplanStatus,
    StepStatus,
    UnknownWorldPlanner,
    departure_turn,
    first_conflict,
    hold_point,
    hold_return,
    replan,
    turn_arc_points,
)
from mission.geometry import Ellipse, EllipseArray
from mission.result import PlanResult, PlanStatus
from mission.sensing import distance_to_ellipses, sensed_mask
from mission.vehicle import DEFAULT_VEHICLE
from tests.worlds import dense_check

WORLDS = Path(__file__).resolve().parents[3] / "configs" / "worlds"
BOUNDS = (0.0, 0.0, 100.0, 100.0)


# -- sensing -------------------------------------------------------------------------------
def test_distance_matches_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        e = Ellipse(*rng.uniform(-5, 5, 2), *rng.uniform(0.2, 5, 2), rng.uniform(0, 6))
        p = (float(rng.uniform(-15, 15)), float(rng.uniform(-15, 15)))
        ref = 0.0 if e.contains(*p) else float(
            np.hypot(*(e.boundary(100_000) - np.array(p)).T).min())
        assert distance_to_ellipses([e], p)[0] == pytest.approx(ref, abs=1e-6)


def test_distance_for_many_points_has_shape_m_k() -> None:
    d = distance_to_ellipses([Ellipse(0, 0, 1, 1), Ellipse(5, 0, 1, 1)],
                             np.array([[0.0, 3.0], [5.0, 0.0], [0.5, 0.0]]))
    assert d.shape == (3, 2)
    assert d[:, 0] == pytest.approx([2.0, 4.0, 0.0])


def test_sensing_measures_to_the_real_outline() -> None:
    inflated = [Ellipse(10.0, 0.0, 3.0, 3.0)]  # real radius 2, r_safe 1
    assert sensed_mask(inflated, (0.0, 0.0), 7.5, r_safe_m=1.0).tolist() == [False]
    assert sensed_mask(inflated, (0.0, 0.0), 8.0, r_safe_m=1.0).tolist() == [True]
    assert sensed_mask(inflated, (0.0, 0.0), 7.0).tolist() == [True]


def test_sensing_rejects_a_bad_range() -> None:
    with pytest.raises(ValueError, match="range_m must be a finite number >= 0, got -1"):
        sensed_mask([], (0.0, 0.0), -1.0)


# -- pop-up replanning -----------------------------------------------------------------
FIG4_ROUTE = [(0.0, 0.0), (20.0, 30.0), (60.0, 30.0), (100.0, 0.0)]


def test_no_conflict_leaves_the_route_unchanged() -> None:
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [Ellipse(50.0, 80.0, 5.0, 5.0)], bounds_m=BOUNDS)
    assert r.status is ReplanStatus.UNCHANGED
    assert r.route_m.tolist() == [[5.0, 7.5], *map(list, FIG4_ROUTE[1:])]
    assert not r.route_m.flags.writeable


def test_only_the_conflicting_sub_path_is_replanned() -> None:
    # Fig. 4: the pop-up B5 collides with F2 -> E; only that sub-path changes.
    popup = Ellipse(80.0, 15.0, 6.0, 4.0, 0.3)
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [popup], bounds_m=BOUNDS, rejoin_choice=False)
    assert r.status is ReplanStatus.REPLANNED
    assert r.replaced == ((2, 3),)
    assert r.planner == ("setg-tg",)
    assert r.route_m[:3].tolist() == [[5.0, 7.5], [20.0, 30.0], [60.0, 30.0]]
    assert r.route_m[-1].tolist() == [100.0, 0.0]
    assert len(r.route_m) > 4
    assert dense_check(r.route_m, [popup]) >= 1.0


def test_conflict_on_the_current_leg_replans_from_the_position() -> None:
    popup = Ellipse(15.0, 22.0, 3.0, 3.0)
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [popup], bounds_m=BOUNDS, rejoin_choice=False)
    assert r.replaced == ((0, 1),)
    assert r.route_m[0].tolist() == [5.0, 7.5]
    assert r.route_m[-3:].tolist() == [[20.0, 30.0], [60.0, 30.0], [100.0, 0.0]]
    assert first_conflict(EllipseArray([popup]), [tuple(p) for p in r.route_m]) == -1


def test_waypoints_swallowed_by_a_popup_are_skipped() -> None:
    popup = Ellipse(60.0, 30.0, 8.0, 5.0)  # covers F2
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [popup], bounds_m=BOUNDS, rejoin_choice=False)
    assert r.replaced == ((1, 3),)
    assert [60.0, 30.0] not in r.route_m.tolist()
    assert dense_check(r.route_m, [popup]) >= 1.0


def test_two_separate_conflicts_are_both_replanned() -> None:
    pops = [Ellipse(40.0, 30.0, 3.0, 3.0), Ellipse(80.0, 15.0, 3.0, 3.0)]
    r = replan((0.0, 0.0), FIG4_ROUTE[1:], pops, bounds_m=BOUNDS, rejoin_choice=False)
    assert r.replaced == ((1, 2), (2, 3))
    assert r.route_m[1].tolist() == [20.0, 30.0]
    assert dense_check(r.route_m, pops) >= 1.0


def test_rejoin_choice_leaves_the_route_where_that_is_shorter() -> None:
    # Fig. 4's route without its known obstacles: the paper's rule keeps the detour up to
    # F2 and replans only F2 -> E round the pop-up; the rejoin choice replans from the
    # vehicle straight round the pop-up to the goal, which is shorter.
    popup = Ellipse(80.0, 15.0, 6.0, 4.0, 0.3)
    paper = replan((5.0, 7.5), FIG4_ROUTE[1:], [popup], bounds_m=BOUNDS, rejoin_choice=False)
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [popup], bounds_m=BOUNDS)
    assert r.status is ReplanStatus.REPLANNED and r.replaced == ((0, 3),)
    assert r.route_m[0].tolist() == [5.0, 7.5] and r.route_m[-1].tolist() == [100.0, 0.0]
    assert [20.0, 30.0] not in r.route_m.tolist()
    assert r.length_m < 0.9 * paper.length_m
    assert dense_check(r.route_m, [popup]) >= 1.0


def test_rejoin_choice_keeps_a_route_the_known_obstacles_need() -> None:
    # A known obstacle under the route makes its detour necessary: the choice still goes
    # over it, and the new route is no longer than the paper's.
    known = Ellipse(50.0, 5.0, 30.0, 20.0)
    popup = Ellipse(80.0, 15.0, 6.0, 4.0, 0.3)
    obstacles = [known, popup]
    paper = replan((5.0, 7.5), FIG4_ROUTE[1:], obstacles, bounds_m=BOUNDS, rejoin_choice=False)
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], obstacles, bounds_m=BOUNDS)
    assert r.status is ReplanStatus.REPLANNED
    assert r.length_m <= paper.length_m + 1e-6
    assert dense_check(r.route_m, obstacles) >= 1.0
    assert max(y for _x, y in r.route_m.tolist()) > 25.0  # over the known obstacle


def test_vehicle_or_goal_inside_an_obstacle_is_no_path() -> None:
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [Ellipse(5.0, 8.0, 2.0, 2.0)])
    assert r.status is ReplanStatus.NO_PATH
    assert r.message == "the vehicle at (5, 7.5) is inside inflated obstacle 0"
    r = replan((5.0, 7.5), FIG4_ROUTE[1:], [Ellipse(99.0, 1.0, 3.0, 3.0)])
    assert r.message == "the goal (100, 0) is inside inflated obstacle 0"
    assert not r.ok and r.route_m.shape == (0, 2)


def test_empty_remaining_route_is_no_path() -> None:
    r = replan((5.0, 5.0), [(5.0, 5.0)], [])
    assert r.message == "the remaining route is empty"


def test_fallback_to_the_complete_planner(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_a: object, **_k: object) -> PlanResult:
        return PlanResult(PlanStatus.NO_PATH, "setg-tg", np.zeros((0, 2)), math.nan,
                          message="SETG-TG cycles at obstacle 0")

    monkeypatch.setattr(setg_tg, "plan", refuse)
    r = replan((0.0, 0.0), [(100.0, 0.0)], [Ellipse(50.0, 0.0, 5.0, 5.0)])
    assert r.status is ReplanStatus.REPLANNED
    assert r.planner == ("optimal (fallback: SETG-TG cycles at obstacle 0)",)


# -- heading ------------------------------------------------------------------------------
def test_lead_point_keeps_the_vehicle_flying_on() -> None:
    popup = Ellipse(50.0, 0.0, 5.0, 5.0)
    r = replan((10.0, 0.0), [(100.0, 0.0)], [popup], heading_rad=0.0, lead_m=3.0)
    assert r.route_m[:2].tolist() == [[10.0, 0.0], [13.0, 0.0]]
    assert r.heading_note.startswith("lead point 3 m ahead")


def test_lead_point_skipped_when_blocked() -> None:
    popup = Ellipse(14.0, 0.0, 2.0, 2.0)
    r = replan((10.0, 0.0), [(100.0, 0.0)], [popup], heading_rad=0.0, lead_m=5.0)
    assert r.route_m[1].tolist() != [15.0, 0.0]
    assert "lead point" not in r.heading_note


def test_reversal_becomes_a_turn_arc_on_the_target_side() -> None:
    route, note = departure_turn([(0.0, 0.0), (-50.0, 10.0)], 0.0, [], turn_radius_m=2.0)
    assert note == "turn arc left, 4 points"
    arc = route[1:5]
    assert np.hypot(arc[:, 0] - 0.0, arc[:, 1] - 2.0) == pytest.approx([2.0] * 4)
    # the exit point faces the target: the leg is tangent to the turning circle
    exit_pt, target = arc[-1], route[-1]
    radial = exit_pt - np.array([0.0, 2.0])
    assert float(np.dot(radial, target - exit_pt)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("x", [4470.0, 4480.0, 4500.0, 4530.0])
def test_no_turn_arc_onto_a_target_dead_ahead(x: float) -> None:
    """The exit angle a rounding error behind the start's gave a sweep of 2 pi: a whole
    circle for a target straight ahead."""
    for left in (True, False):
        arc = turn_arc_points((x, 0.0), 0.0, (9500.0, 0.0), 200.0, left)
        assert arc is not None and len(arc) == 1
        assert math.dist(arc[0], (x, 0.0)) < 1e-6


def test_small_turns_are_left_to_the_autopilot() -> None:
    route, note = departure_turn([(0.0, 0.0), (10.0, 8.0)], 0.0, [], turn_radius_m=2.0)
    assert note == "" and len(route) == 2


def test_blocked_turn_side_takes_the_other_side() -> None:
    wall = Ellipse(0.0, 3.0, 4.0, 0.5)  # above the vehicle: the left turn is blocked
    route, note = departure_turn([(0.0, 0.0), (-50.0, 1.0)], 0.0, [wall], turn_radius_m=2.0)
    assert note.startswith("turn arc right")
    assert dense_check(route, [wall]) >= 1.0


def test_both_sides_blocked_keeps_the_plain_route() -> None:
    walls = [Ellipse(0.0, 3.0, 4.0, 0.5), Ellipse(0.0, -3.0, 4.0, 0.5)]
    route, note = departure_turn([(0.0, 0.0), (-50.0, 0.0)], 0.0, walls, turn_radius_m=2.0)
    assert route.tolist() == [[0.0, 0.0], [-50.0, 0.0]]
    assert note == "turn arc not possible (blocked); the autopilot turns on its own"


def test_replan_with_heading_turns_instead_of_reversing() -> None:
    # The vehicle flies east; a wall swallows the next waypoint, the new route goes west.
    wall = Ellipse(40.0, 0.0, 5.0, 40.0)
    r = replan((20.0, 0.0), [(40.0, 0.0), (-60.0, 0.0)], [wall], heading_rad=0.0,
               turn_radius_m=2.0, lead_m=1.0)
    assert r.status is ReplanStatus.REPLANNED
    assert "turn arc" in r.heading_note
    first_legs = np.diff(r.route_m[:4], axis=0)
    angles = np.degrees(np.arctan2(first_legs[:, 1], first_legs[:, 0]))
    assert abs(angles[0]) < 1e-9  # still east to the lead point
    assert np.all(np.abs(np.diff(np.unwrap(np.radians(angles)))) <= math.pi / 4 + 1e-9)


# -- Algorithm 2 -----------------------------------------------------------------------
def test_free_world_is_flown_in_legs_of_at_most_l() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
    pos = (0.0, 0.0)
    steps = []
    while not p.done:
        s = p.next_waypoints(pos, [])
        steps.append(s.status)
        pos = tuple(s.waypoints_m[-1])
    assert p.route_m[:, 0].tolist() == [0.0, 3.0, 6.0, 9.0, 10.0]
    assert steps == [StepStatus.OK] * 3 + [StepStatus.GOAL]
    assert p.next_waypoints(pos, []).status is StepStatus.GOAL


def test_an_obstacle_sensed_later_is_avoided() -> None:
    obstacle = Ellipse(7.0, 0.0, 1.0, 1.0)
    p = UnknownWorldPlanner((0.0, 0.0), (14.0, 0.0), leg_limit_m=4.0)
    s = p.next_waypoints((0.0, 0.0), [])
    assert s.waypoints_m.tolist() == [[4.0, 0.0]]
    while not p.done:
        s = p.next_waypoints(tuple(p.route_m[-1]), [obstacle])
        assert s.ok
    legs = np.diff(p.route_m, axis=0)
    assert np.hypot(*legs.T).max() <= 4.0 + 1e-9
    assert dense_check(p.route_m, [obstacle]) >= 1.0
    assert p.known == (obstacle,)


def test_lookahead_returns_two_legs() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
    assert p.next_waypoints((0.0, 0.0), [], legs=2).waypoints_m[:, 0].tolist() == [3.0, 6.0]


def test_reanchoring_continues_from_the_given_position() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
    p.next_waypoints((0.0, 0.0), [])
    s = p.next_waypoints((3.0, 1.0), [])
    assert p.route_m.tolist()[:3] == [[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]]
    assert math.dist(tuple(s.waypoints_m[0]), (3.0, 1.0)) == pytest.approx(3.0)


def test_reanchoring_past_a_candidate_does_not_turn_back_to_it() -> None:
    # Seen in a lossy flight: the vehicle was re-anchored 750 m beyond the tangent point the
    # planner was steering for, and the next leg led back to it (a reversal at a fixed
    # wing's turn radius from an obstacle). Algorithm 2 starts again at a new anchor.
    obstacle = Ellipse(50.0, 0.0, 10.0, 10.0)
    p = UnknownWorldPlanner((0.0, 0.0), (100.0, 0.0), leg_limit_m=20.0)
    p.next_waypoints((0.0, 0.0), [obstacle])
    tangent = tuple(p.candidates_m[-1])
    assert 40.0 < tangent[0] < 60.0  # steering for a tangent point of the obstacle
    anchor = (tangent[0] + 15.0, tangent[1] + 3.0)
    s = p.next_waypoints(anchor, [])
    assert s.ok
    nxt = tuple(s.waypoints_m[0])
    assert nxt[0] > anchor[0]  # onwards to the goal, not back to the old tangent point
    assert p.candidates_m[0].tolist() == [100.0, 0.0]


def test_reanchored_short_of_a_goal_it_reached_it_plans_on() -> None:
    """The planner reached the goal, but the vehicle is elsewhere (held short of it by a
    conflict): re-anchored there it plans to the goal again instead of answering "goal"
    with no legs (real ArduPlane orbited its hold 600 m short, every replan empty)."""
    p = UnknownWorldPlanner((0.0, 0.0), (10.0, 0.0), leg_limit_m=3.0)
    while p.next_waypoints(tuple(p.route_m[-1]), []).status is not StepStatus.GOAL:
        pass
    assert p.route_m[-1].tolist() == [10.0, 0.0]
    assert p.next_waypoints((10.0, 0.0), []).status is StepStatus.GOAL  # at the goal: done
    s = p.next_waypoints((6.0, 2.0), [], legs=2)
    assert s.ok and len(s.waypoints_m) == 2
    assert math.dist(tuple(s.waypoints_m[0]), (6.0, 2.0)) == pytest.approx(3.0)
    assert s.waypoints_m[-1].tolist() == [10.0, 0.0]


def test_stale_candidates_are_dropped() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (20.0, 0.0), leg_limit_m=50.0)
    p.next_waypoints((0.0, 0.0), [Ellipse(10.0, 0.0, 2.0, 2.0)])
    cand = p.candidates_m
    assert len(cand) >= 1
    # Pretend the vehicle is elsewhere and an obstacle now covers every candidate but the goal.
    p2 = UnknownWorldPlanner((0.0, 0.0), (20.0, 0.0), leg_limit_m=1.0)
    p2.next_waypoints((0.0, 0.0), [Ellipse(10.0, 0.0, 2.0, 2.0)])
    extra = [Ellipse(float(x), float(y), 0.5, 0.5) for x, y in p2.candidates_m[1:]]
    s = p2.next_waypoints(tuple(p2.route_m[-1]), extra)
    assert s.ok
    for x, y in p2.candidates_m[1:]:
        assert not any(e.inflated(0.0).contains(float(x), float(y)) for e in extra)


def test_iteration_cap_falls_back_to_the_complete_planner() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (20.0, 0.0), leg_limit_m=100.0, max_iterations=1)
    s = p.next_waypoints((0.0, 0.0), [Ellipse(10.0, 0.0, 2.0, 2.0)])
    assert s.ok
    assert s.planner == "optimal (fallback: DETG-TG reached its iteration cap (1))"


def test_position_inside_a_known_obstacle_is_no_path() -> None:
    p = UnknownWorldPlanner((0.0, 0.0), (20.0, 0.0), leg_limit_m=3.0)
    s = p.next_waypoints((0.0, 0.0), [Ellipse(0.5, 0.0, 2.0, 2.0)])
    assert s.status is StepStatus.NO_PATH
    assert s.message == "start (0, 0) is inside inflated obstacle 0"


def test_leg_limit_must_be_positive() -> None:
    with pytest.raises(ValueError, match="leg_limit_m must be > 0, got 0"):
        UnknownWorldPlanner((0.0, 0.0), (1.0, 0.0), leg_limit_m=0.0)


def test_module_has_the_decided_constants() -> None:
    assert pytest.approx(math.pi / 2) == detg_tg.TURN_ARC_MIN_RAD
    assert pytest.approx(math.pi / 4) == detg_tg.ARC_STEP_RAD


# -- offline simulation over the shipped C27-C32 look-alikes ----------------------------------
@pytest.mark.parametrize("name", ["popup", "popup2", "channel"])
def test_popup_worlds_reach_the_goal_clear_of_the_ground_truth(name: str) -> None:
    world = load_world(WORLDS / f"{name}.yaml")
    r = simulate_popup(world, DEFAULT_VEHICLE)
    assert r.ok, r.message
    assert r.replans, "a pop-up must trigger a replan"
    # eq. (1) adds r_safe to both semi-axes, which is not a parallel curve: between the axes
    # the inflated outline is a little closer than r_safe to the real one.
    assert r.min_clearance_real_m >= world.r_safe_m * 0.95
    assert r.ratio < 1.05
    assert max(e.plan_ms for e in r.replans) < 200.0


@pytest.mark.parametrize("name", ["unknown_dense", "unknown_dense2", "unknown_dense3"])
def test_unknown_worlds_reach_the_goal_clear_of_the_ground_truth(name: str) -> None:
    world = load_world(WORLDS / f"{name}.yaml")
    assert not world.obstacles
    r = simulate_unknown(world, DEFAULT_VEHICLE)
    assert r.ok, r.message
    legs = np.hypot(*np.diff(r.track_m, axis=0).T)
    assert legs.max() <= DEFAULT_VEHICLE.leg_limit_m + 1e-6
    # eq. (1) adds r_safe to both semi-axes, which is not a parallel curve: between the axes
    # the inflated outline is a little closer than r_safe to the real one.
    assert r.min_clearance_real_m >= world.r_safe_m * 0.95
    assert r.ratio < 1.3
    assert r.never_sensed, "a dense world has obstacles the vehicle never senses"


def test_channel_world_takes_the_narrow_channel() -> None:
    world = load_world(WORLDS / "channel.yaml")
    r = simulate(world, DEFAULT_VEHICLE)
    a, b = (o.ellipse.center for o in world.unknown_obstacles)
    # The track crosses the segment between the two pop-ups' centres (it goes between them).
    track = [tuple(p) for p in r.track_m]
    between = EllipseArray([Ellipse((a[0] + b[0]) / 2, (a[1] + b[1]) / 2,
                                    math.dist(a, b) / 2, 1.0,
                                    math.atan2(b[1] - a[1], b[0] - a[0]))])
    assert first_conflict(between, track) >= 0


def test_track_clearance_is_zero_inside() -> None:
    assert track_clearance_m(np.array([[-5.0, 0.0], [5.0, 0.0]]),
                             [Ellipse(0, 0, 1, 1)]) == 0.0
    assert track_clearance_m(np.array([[-5.0, 3.0], [5.0, 3.0]]),
                             [Ellipse(0, 0, 1, 1)]) == pytest.approx(2.0, abs=1e-6)


def test_blocked_exit_leg_is_replanned_and_keeps_the_rest_of_the_route() -> None:
    # Found by Hypothesis: the straight leg from the arc's exit to the next waypoint is
    # blocked, so that leg is replanned; the waypoints after it must survive.
    block = Ellipse(-1.0, 12.0, 1.5, 1.5)
    route, note = departure_turn([(0.0, 0.0), (-1.0, 20.0), (-1.0, 40.0)], 0.0, [block],
                                 turn_radius_m=2.0)
    assert note.startswith("turn arc")
    assert route[-2:].tolist() == [[-1.0, 20.0], [-1.0, 40.0]]
    assert dense_check(route, [block]) >= 1.0


def test_detour_guard_replaces_a_tortuous_sub_path(monkeypatch: pytest.MonkeyPatch) -> None:
    popup = Ellipse(50.0, 0.0, 5.0, 5.0)
    plain = replan((0.0, 0.0), [(100.0, 0.0)], [popup])
    assert plain.planner == ("setg-tg",)
    # Make SETG-TG's answer look like a long detour; the guard swaps in the optimum.
    real = setg_tg.plan

    def detour(*a: object, **k: object) -> PlanResult:
        r = real(*a, **k)  # type: ignore[arg-type]
        pts = np.array([r.waypoints_m[0], [0.0, 80.0], [100.0, 80.0], r.waypoints_m[-1]])
        return PlanResult(PlanStatus.OK, "setg-tg", pts, 0.0, raw_waypoints_m=pts.copy())

    monkeypatch.setattr(setg_tg, "plan", detour)
    guarded = replan((0.0, 0.0), [(100.0, 0.0)], [popup], detour_limit=1.3)
    assert guarded.planner[0].startswith("optimal (fallback: SETG-TG sub-path ")
    assert guarded.length_m < 1.05 * plain.length_m
    unguarded = replan((0.0, 0.0), [(100.0, 0.0)], [popup])
    assert unguarded.planner == ("setg-tg",) and unguarded.length_m > 250.0


def test_hold_point_backs_off_along_the_route_until_the_disc_is_clear() -> None:
    wall = Ellipse(10.0, 1.5, 1.0, 1.0)
    assert hold_point([(0.0, 0.0), (10.0, 0.0)], [], radius_m=1.0) == (10.0, 0.0)
    p = hold_point([(0.0, 0.0), (10.0, 0.0)], [wall], radius_m=1.0)
    assert p is not None and p[1] == 0.0
    from mission.sensing import distance_to_ellipses
    assert distance_to_ellipses([wall], p)[0] >= 1.1
    assert hold_point([(0.0, 0.0), (10.0, 0.0)], [Ellipse(5.0, 0.0, 20.0, 1.2)],
                      radius_m=1.0) is None
    # the bounds count too
    assert hold_point([(0.0, 0.0), (10.0, 0.0)], [], radius_m=1.0,
                      bounds_m=(-5.0, -5.0, 10.5, 5.0)) == (9.25, 0.0)


def _on_segment(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> bool:
    ab, ap = np.subtract(b, a), np.subtract(p, a)
    cross = float(ab[0] * ap[1] - ab[1] * ap[0])
    t = float(np.dot(ap, ab)) / max(float(np.dot(ab, ab)), 1e-12)
    return abs(cross) <= 1e-6 * max(1.0, float(np.hypot(*ab))) and -1e-9 <= t <= 1 + 1e-9


_coord = st.floats(0.0, 100.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(route=st.lists(st.tuples(_coord, _coord), min_size=2, max_size=6),
       blobs=st.lists(st.tuples(_coord, _coord, st.floats(1.0, 30.0), st.floats(1.0, 30.0)),
                      max_size=4))
def test_the_way_back_to_the_hold_place_flies_the_route_itself(
        route: list[tuple[float, float]],
        blobs: list[tuple[float, float, float, float]]) -> None:
    """Seen in a simulated flight (a multirotor at 5x, the goal ringed by unknown
    obstacles): the mission flew from the end of its route straight to a hold point back on
    the route, and that chord crossed an obstacle the route went round. The way back is the
    route's own legs, in reverse."""
    obstacles = [Ellipse(x, y, a, b) for x, y, a, b in blobs]
    back = hold_return(route, obstacles, radius_m=2.0)
    point = hold_point(route, obstacles, radius_m=2.0)
    if back is None:
        assert point is None
        return
    assert point == (back[-1] if back else route[-1])
    way = [route[-1], *back]
    legs = list(itertools.pairwise(route))
    # every leg of the way back lies on one of the route's legs, taken in reverse order
    k = len(legs) - 1
    for p, q in itertools.pairwise(way):
        while k >= 0 and not (_on_segment(p, *legs[k]) and _on_segment(q, *legs[k])):
            k -= 1
        assert k >= 0, f"{p} -> {q} is not on the route {route}"
    if obstacles:
        assert distance_to_ellipses(obstacles, point).min() >= 1.1 * 2.0
