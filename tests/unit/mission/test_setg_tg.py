"""SETG-TG (Algorithm 1): the rules, each decided open case, and the fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission import setg_tg
from mission.geometry import Ellipse, EllipseArray
from mission.optimal import shortest_path
from mission.planner import plan_route
from mission.result import PlannerKind, PlanStatus
from mission.setg_tg import choose_side, plan, side_candidate
from tests.worlds import dense_check, random_ellipses

S100 = (2e3, 2e3)
G100 = (98e3, 98e3)
B100 = (0.0, 0.0, 100e3, 100e3)


def _assert_valid(route: np.ndarray, start: tuple[float, float], goal: tuple[float, float],
                  obstacles: list[Ellipse]) -> None:
    assert tuple(route[0]) == start
    assert tuple(route[-1]) == goal
    assert EllipseArray(obstacles).polyline_min_value(route) >= 1.0
    assert dense_check(route, obstacles) >= 1.0


def test_free_line_is_direct() -> None:
    r = plan((0.0, 0.0), (10.0, 0.0), [Ellipse(5.0, 5.0, 1.0, 1.0)])
    assert r.ok and r.planner == "setg-tg"
    assert r.waypoints_m.tolist() == [[0.0, 0.0], [10.0, 0.0]]


def test_single_obstacle_goes_round_the_shorter_side() -> None:
    # The obstacle sits mostly south of the line, so north is shorter (rule 4).
    obs = [Ellipse(500.0, -60.0, 200.0, 100.0, 0.0)]
    r = plan((0.0, 0.0), (1000.0, 0.0), obs)
    assert r.ok and len(r.waypoints_m) == 3
    assert r.waypoints_m[1, 1] > 0.0
    _assert_valid(r.waypoints_m, (0.0, 0.0), (1000.0, 0.0), obs)
    # F is the intersection of the two tangents: it touches the ellipse from both ends.
    arr = EllipseArray(obs)
    f = tuple(r.waypoints_m[1])
    assert arr.segment_min_values((0.0, 0.0), f)[0] == pytest.approx(1.0, abs=1e-4)
    assert arr.segment_min_values(f, (1000.0, 0.0))[0] == pytest.approx(1.0, abs=1e-4)


def test_rule_1_beats_rule_2() -> None:
    # Candidate 0's origin-tangent crosses the last avoided obstacle (index 0);
    # candidate 1's crosses two other obstacles. Rule 1 picks candidate 1.
    exact = EllipseArray([Ellipse(5, 5, 1, 1), Ellipse(5, -5, 1, 1), Ellipse(5, -8, 1, 1)])
    o, d = (0.0, 0.0), (20.0, 0.0)
    cands = [(10.0, 10.0), (10.0, -13.0)]
    idx, free = choose_side(exact, o, d, cands, last_avoided=0)
    assert idx == 1 and not free
    # Without a last-avoided obstacle, rule 2 picks candidate 0 (fewer hits).
    assert choose_side(exact, o, d, cands, last_avoided=None)[0] == 0


def test_rule_2_beats_rule_4() -> None:
    exact = EllipseArray([Ellipse(5, 1.5, 1, 1)])
    o, d = (0.0, 0.0), (20.0, 0.0)
    short_blocked, long_free = (10.0, 3.0), (10.0, -6.0)
    assert choose_side(exact, o, d, [short_blocked, long_free], None) == (1, True)


def test_rule_3_beats_rule_4() -> None:
    # Both origin-tangents are free; the shorter candidate's destination-tangent is blocked.
    exact = EllipseArray([Ellipse(15, 1.5, 1, 1)])
    o, d = (0.0, 0.0), (20.0, 0.0)
    assert choose_side(exact, o, d, [(10.0, 3.0), (10.0, -6.0)], None)[0] == 1


def test_diverging_tangents_use_the_support_line() -> None:
    # Start and goal hug a circle from below: the north tangents from them diverge
    # (the wrap is more than half a turn), and the bounds close the south side.
    obs = [Ellipse(0.0, 0.0, 100.0, 100.0)]
    start, goal = (-60.0, -85.0), (60.0, -85.0)
    bounds = (-400.0, -90.0, 400.0, 400.0)
    padded = EllipseArray([obs[0].inflated(1e-3)])
    exact = EllipseArray(obs)
    north = side_candidate(exact, padded, 0, start, goal, 0, bounds)
    assert north is not None
    assert north[1] == pytest.approx(100.0, abs=1e-2)  # on the support line y = r
    assert side_candidate(exact, padded, 0, start, goal, 1, bounds) is None  # out of bounds
    r = plan(start, goal, obs, bounds_m=bounds)
    assert r.ok and r.planner == "setg-tg"
    assert r.waypoints_m[:, 1].max() > 100.0
    _assert_valid(r.waypoints_m, start, goal, obs)


def test_waypoint_inside_a_neighbour_grows_the_cluster() -> None:
    # Two overlapping circles: the tangent intersection of the first falls inside the
    # second, so the sub-path wraps both (their convex hull).
    obs = [Ellipse(0.0, 0.0, 100.0, 100.0), Ellipse(0.0, 150.0, 100.0, 100.0)]
    start, goal = (-500.0, 0.0), (500.0, 0.0)
    exact = EllipseArray(obs)
    padded = EllipseArray([e.inflated(1e-3) for e in obs])
    north = side_candidate(exact, padded, 0, start, goal, 0, None)
    assert north is not None and not exact.containing(*north).any()
    assert north[1] > 250.0  # above the second circle too
    r = plan(start, goal, obs)
    assert r.ok
    assert r.waypoints_m[:, 1].min() < -100.0  # south is shorter round the pair
    _assert_valid(r.waypoints_m, start, goal, obs)


def test_start_and_goal_close_to_obstacles() -> None:
    obs = [Ellipse(0.0, 0.0, 100.0, 100.0), Ellipse(400.0, 0.0, 100.0, 100.0)]
    start, goal = (-100.01, 0.0), (500.01, 0.0)
    r = plan(start, goal, obs)
    assert r.ok
    _assert_valid(r.waypoints_m, start, goal, obs)


def test_start_inside_an_obstacle_names_it() -> None:
    r = plan((0.0, 0.0), (500.0, 0.0), [Ellipse(400, 0, 10, 10), Ellipse(0, 0, 10, 10)])
    assert r.status is PlanStatus.NO_PATH
    assert r.message == "start (0, 0) is inside inflated obstacle 1"


@pytest.mark.parametrize(
    ("seed", "n", "kind"),
    [(33, 150, "cycles"), (50, 150, "dead end"), (71, 80, "iteration cap")],
)
def test_stops_are_reported_and_the_complete_planner_takes_over(
        monkeypatch: pytest.MonkeyPatch, seed: int, n: int, kind: str) -> None:
    # One pass of Algorithm 1: the decision search finds a route on the first (below).
    monkeypatch.setattr(setg_tg, "SEARCH_BUDGET", 0.0)
    obs = random_ellipses(seed, n, keep_free=(S100, G100))
    if kind == "iteration cap":  # no random world reaches the cap any more: lower it
        monkeypatch.setattr(setg_tg, "MAX_ITER_BASE", 2)
        monkeypatch.setattr(setg_tg, "MAX_ITER_PER_OBSTACLE", 0)
    alone = plan(S100, G100, obs, bounds_m=B100)
    assert alone.status is PlanStatus.NO_PATH and kind in alone.message
    r = plan_route(S100, G100, obs, bounds_m=B100)
    assert r.ok
    assert r.planner.startswith("optimal (fallback: SETG-TG")
    assert kind in r.planner
    _assert_valid(r.waypoints_m, S100, G100, obs)


def test_the_decision_search_finds_a_route_where_one_pass_cycles(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Seed 33's first pass cycles (above); taking the other side of one of its decisions
    # reaches the goal, within 0.1 % of the optimum.
    obs = random_ellipses(33, 150, keep_free=(S100, G100))
    optimum = shortest_path(S100, G100, obs, bounds_m=B100)
    assert optimum is not None
    r = plan(S100, G100, obs, bounds_m=B100)
    assert r.ok and r.length_m <= 1.001 * optimum.arc_length_m
    _assert_valid(r.waypoints_m, S100, G100, obs)
    # search=False (DETG-TG's sub-paths, ``fly``'s first route) is the first pass, as are
    # no branches at all.
    assert "cycles" in plan(S100, G100, obs, bounds_m=B100, search=False).message
    monkeypatch.setattr(setg_tg, "SEARCH_BRANCHES", 0)
    assert "cycles" in plan(S100, G100, obs, bounds_m=B100).message
    # Through the pipeline: SETG-TG's own route, not the complete planner's.
    assert plan_route(S100, G100, obs, bounds_m=B100).planner.startswith("optimal (fallback")
    monkeypatch.undo()
    assert plan_route(S100, G100, obs, bounds_m=B100).planner == "setg-tg"
    assert plan_route(S100, G100, obs, bounds_m=B100, search=False).planner.startswith(
        "optimal (fallback: SETG-TG cycles")


def test_iteration_cap_is_honoured() -> None:
    obs = random_ellipses(1, 40, keep_free=(S100, G100))
    r = plan(S100, G100, obs, bounds_m=B100, max_iterations=1)
    assert r.status is PlanStatus.NO_PATH
    assert r.message == "SETG-TG reached its iteration cap (1)"


def _ring(cx: float, cy: float, radius: float, n: int = 12) -> list[Ellipse]:
    out = []
    for i in range(n):
        phi = 2 * math.pi * i / n
        out.append(Ellipse(cx + radius * math.cos(phi), cy + radius * math.sin(phi),
                           radius * 0.45, radius * 0.2, phi + math.pi / 2))
    return out


@pytest.mark.parametrize("boxed", ["goal", "start"])
def test_no_path_when_enclosed(boxed: str) -> None:
    start, goal = (0.0, 0.0), (5000.0, 0.0)
    centre = goal if boxed == "goal" else start
    obs = _ring(*centre, 600.0)
    r = plan_route(start, goal, obs)
    assert r.status is PlanStatus.NO_PATH
    assert r.message == "no collision-free path exists between start and goal"
    assert r.waypoints_m.shape == (0, 2)


def test_shortening_keeps_ends_and_never_lengthens() -> None:
    for seed in range(5):
        obs = random_ellipses(seed, 60, keep_free=(S100, G100))
        raw = plan_route(S100, G100, obs, bounds_m=B100)
        short = plan_route(S100, G100, obs, bounds_m=B100, shorten=True)
        assert short.ok and raw.ok
        assert short.length_m <= raw.length_m + 1e-6
        assert short.raw_length_m == pytest.approx(raw.length_m)
        _assert_valid(short.waypoints_m, S100, G100, obs)


def test_optimal_planner_kind() -> None:
    obs = random_ellipses(2, 30, keep_free=(S100, G100))
    r = plan_route(S100, G100, obs, bounds_m=B100, planner=PlannerKind.OPTIMAL)
    assert r.ok and r.planner == "optimal"
    _assert_valid(r.waypoints_m, S100, G100, obs)
