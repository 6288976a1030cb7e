"""SETG-TG on worlds that made it oscillate (issue 13): each decision of the module notes
fixes a failing case of the tuning family, and switching that decision off brings the
failure back (so the test can fail, and says which decision matters where)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench import tables as bench
from bench.worlds import MAZE_INSTANCES, generate
from mission import setg_tg
from mission.geometry import EllipseArray
from mission.optimal import shortest_path
from tests.worlds import dense_check

PLANNER_SPECS = {s.name: s for s in bench.planner_specs()}
MAZES = {s.name: s for s in MAZE_INSTANCES}


def _world(name: str, seed: int) -> tuple[tuple[float, float], tuple[float, float], list,
                                          tuple[float, float, float, float], float]:
    spec = PLANNER_SPECS.get(name) or MAZES[name]
    world = generate(spec, seed).world()
    obstacles = world.inflated()
    found = shortest_path(world.start_m, world.goal_m, obstacles, bounds_m=world.bounds_m)
    assert found is not None
    return world.start_m, world.goal_m, obstacles, world.bounds_m, found.arc_length_m


def _ratio(name: str, seed: int) -> tuple[float, np.ndarray]:
    start, goal, obstacles, bounds, optimum = _world(name, seed)
    r = setg_tg.plan(start, goal, obstacles, bounds_m=bounds)
    if not r.ok:
        return math.inf, r.waypoints_m
    route = r.waypoints_m
    assert tuple(route[0]) == start and tuple(route[-1]) == goal
    assert EllipseArray(obstacles).polyline_min_value(route) >= 1.0
    assert dense_check(route, obstacles, samples=100) >= 1.0
    return r.length_m / optimum, route


def _revisits(route: np.ndarray, tol_m: float = 1.0) -> int:
    """Waypoints closer than ``tol_m`` to an earlier, non-adjacent waypoint."""
    count = 0
    for i in range(2, len(route)):
        if (np.hypot(*(route[:i - 1] - route[i]).T) < tol_m).any():
            count += 1
    return count


CASES = [
    # (world, seed, decision switched off, its "off" value, ratio with it, ratio without;
    # inf: SETG-TG stops without it)
    ("P41", 1, "REFRESH_CANDIDATES", False, 1.03, math.inf),
    ("P15", 0, "RULE3_SKIPS_OWNER", False, 1.02, 1.15),
    ("P15", 4, "GROW_TOUCHING", False, 1.02, math.inf),
    ("C21", 0, "APEX_CLIP", 0.0, 1.06, 1.15),
    ("P41", 1, "RULE2_SKIPS_OWNER", False, 1.03, 1.4),
    ("P42", 1, "REWIND_LOOPS", False, 1.05, math.inf),
    ("P15", 2, "RULE1_SKIPS_OWNER", False, 1.02, 1.5),
    ("C26", 0, "SEARCH_BUDGET", 0.0, 1.07, 1.15),
    ("C23", 0, "SEARCH_BUDGET", 0.0, 1.07, 1.25),
]


@pytest.mark.parametrize(("name", "seed", "flag", "off", "with_fix", "without"), CASES,
                         ids=[c[2] for c in CASES])
def test_each_decision_fixes_a_failing_world(monkeypatch: pytest.MonkeyPatch, name: str,
                                             seed: int, flag: str, off: object,
                                             with_fix: float, without: float) -> None:
    if flag != "SEARCH_BUDGET":
        # One pass: the decision search would take the other side where the decision
        # switched off goes wrong, and hide what that decision does.
        monkeypatch.setattr(setg_tg, "SEARCH_BUDGET", 0.0)
    ratio, route = _ratio(name, seed)
    assert ratio <= with_fix
    assert _revisits(route) == 0
    monkeypatch.setattr(setg_tg, flag, off)
    ratio_off, _ = _ratio(name, seed)
    assert ratio_off >= without


def test_touching_obstacles_are_passed_as_one() -> None:
    # A wall of overlapping circles across the line: the sub-path goes round the whole
    # wall at once instead of trying to squeeze between its members.
    from mission.geometry import Ellipse

    wall = [Ellipse(500.0, y, 60.0, 60.0) for y in np.arange(-400.0, 401.0, 100.0)]
    exact = EllipseArray(wall)
    touching = setg_tg.Touching(exact)
    assert touching.of(4) == frozenset({3, 5})
    r = setg_tg.plan((0.0, 0.0), (1000.0, 0.0), wall)
    assert r.ok and len(r.waypoints_m) == 3  # one waypoint round the wall's end
    assert exact.polyline_min_value(r.waypoints_m) >= 1.0
    assert dense_check(r.waypoints_m, wall) >= 1.0


def test_rules_ignore_the_obstacle_o_or_d_was_generated_round() -> None:
    from mission.geometry import Ellipse

    # As in test_rule_1_beats_rule_2: candidate 0's origin-tangent crosses obstacle 0
    # (the last avoided), candidate 1's crosses obstacles 1 and 2.
    exact = EllipseArray([Ellipse(5, 5, 1, 1), Ellipse(5, -5, 1, 1), Ellipse(5, -8, 1, 1)])
    o, d = (0.0, 0.0), (20.0, 0.0)
    cands = [(10.0, 10.0), (10.0, -13.0)]
    assert setg_tg.choose_side(exact, o, d, cands, last_avoided=0)[0] == 1  # rule 1
    # O was generated round obstacle 0: rule 1 does not decide; rule 2 counts 0 hits
    # (obstacle 0 is O's own) against 2, and takes candidate 0.
    assert setg_tg.choose_side(exact, o, d, cands, last_avoided=0, o_owner=0)[0] == 0
    # Rule 2: one hit each is a tie (rule 4 takes the shorter candidate 0); when the
    # obstacle candidate 1 hits is O's own, candidate 1 has none and rule 2 takes it.
    exact2 = EllipseArray([Ellipse(5, 5, 1, 1), Ellipse(5, -5, 1, 1)])
    assert setg_tg.choose_side(exact2, o, d, cands, None)[0] == 0
    assert setg_tg.choose_side(exact2, o, d, cands, None, o_owner=1)[0] == 1
    # Rule 3 ignores D's own obstacle: both destination-tangents are then free, and the
    # shorter sub-path wins (rule 4) instead of the one that avoids D's obstacle.
    exact3 = EllipseArray([Ellipse(15, 1.5, 1, 1)])
    short, long_ = (10.0, 3.0), (10.0, -6.0)
    assert setg_tg.choose_side(exact3, o, d, [short, long_], None)[0] == 1
    assert setg_tg.choose_side(exact3, o, d, [short, long_], None, d_owner=0)[0] == 0


def test_ablation_switches_a_decision_off_and_restores_it() -> None:
    from bench import ablation as bench_ablation

    start, goal, obstacles, bounds, optimum = _world("P15", 2)
    worlds = [("P15 s2", start, goal, tuple(obstacles), bounds, optimum)]
    on = bench_ablation._run(worlds, {"SEARCH_BUDGET": 0.0})
    off = bench_ablation._run(worlds, {"RULE1_SKIPS_OWNER": False, "SEARCH_BUDGET": 0.0})
    assert setg_tg.RULE1_SKIPS_OWNER is True and setg_tg.SEARCH_BUDGET > 0.0
    assert on["found"] == off["found"] == 1
    assert on["max"] <= 1.02 < 1.5 <= off["max"]
