"""Property tests for DETG-TG: with unchanged, fully known obstacles it is SETG-TG; with
pop-ups and partial knowledge every route it emits is verified against what it knew."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mission import setg_tg
from mission.detg_tg import ReplanStatus, UnknownWorldPlanner, first_conflict, replan
from mission.geometry import Ellipse, EllipseArray
from mission.sensing import sensed_mask
from mission.setg_tg import plan as setg_plan
from tests.worlds import dense_check

SIZE_M = 10_000.0
#: Algorithm 1 as the paper states it: the issue-13 decisions of :mod:`mission.setg_tg` (its
#: module notes) switched off. With them off in both planners, a fully known Algorithm 2
#: without a leg limit must reproduce Algorithm 1 exactly; with them on it need not: DETG-TG
#: takes only those of them that live in the shared side choice (issue 14).
_PAPER_RULES: dict[str, object] = {
    "GROW_TOUCHING": False, "APEX_CLIP": 0.0, "REFRESH_CANDIDATES": False,
    "RULE1_SKIPS_OWNER": False, "RULE2_SKIPS_OWNER": False, "RULE3_SKIPS_OWNER": False,
    "REWIND_LOOPS": False, "SEARCH_BUDGET": 0.0,
}


@contextmanager
def paper_rules() -> Iterator[None]:
    """Both planners with the paper's rules only (:data:`_PAPER_RULES`; DETG-TG reads some
    of the same module switches), the module restored after."""
    saved = {name: getattr(setg_tg, name) for name in _PAPER_RULES}
    try:
        for name, value in _PAPER_RULES.items():
            setattr(setg_tg, name, value)
        yield
    finally:
        for name, value in saved.items():
            setattr(setg_tg, name, value)


START = (200.0, 5_000.0)
GOAL = (9_800.0, 5_000.0)
BOUNDS = (0.0, 0.0, SIZE_M, SIZE_M)


@st.composite
def ellipses(draw: st.DrawFn, max_n: int = 20) -> list[Ellipse]:
    n = draw(st.integers(0, max_n))
    out = []
    for _ in range(n):
        a = draw(st.floats(100.0, 1_500.0))
        out.append(Ellipse(draw(st.floats(500.0, 9_500.0)), draw(st.floats(500.0, 9_500.0)),
                           a, a * draw(st.floats(0.2, 1.0)), draw(st.floats(0.0, math.pi))))
    return out


def _unique(obs: list[Ellipse]) -> list[Ellipse]:
    """The planner keeps its obstacles as a set: exact duplicates are merged."""
    return list(dict.fromkeys(obs))


def _free(obs: list[Ellipse]) -> bool:
    return all(e.value(*START) > 1.0 and e.value(*GOAL) > 1.0 for e in obs)


def _fly_unknown(obs: list[Ellipse], leg_m: float, range_m: float) -> UnknownWorldPlanner:
    p = UnknownWorldPlanner(START, GOAL, leg_limit_m=leg_m, bounds_m=BOUNDS)
    pos = START
    for _ in range(2_000):
        if p.done:
            break
        seen = [e for e, hit in zip(obs, sensed_mask(obs, pos, range_m), strict=True) if hit]
        s = p.next_waypoints(pos, seen)
        if not s.ok:
            # Only when even the complete planner finds none among the known obstacles,
            # so none exists in the whole world either.
            assert "no collision-free path exists" in s.message, s.message
            break
        legs = np.array([pos, *map(tuple, s.waypoints_m)])
        # Each step is verified against the obstacles known at that moment.
        assert EllipseArray(list(p.known)).polyline_min_value(legs) >= 1.0
        pos = (float(s.waypoints_m[-1][0]), float(s.waypoints_m[-1][1]))
    return p


def _drop_collinear(route: np.ndarray) -> list[tuple[float, float]]:
    """Drop the points that lie on the segment between their neighbours (to 1e-6 m): the
    leg-limit subdivisions of Algorithm 2."""
    out = [tuple(route[0])]
    for i in range(1, len(route) - 1):
        a, b, c = np.array(out[-1]), route[i], route[i + 1]
        ac = c - a
        dist = abs(ac[0] * (b[1] - a[1]) - ac[1] * (b[0] - a[0])) / float(np.hypot(*ac))
        between = np.dot(b - a, ac) > 0 and np.dot(c - b, ac) > 0
        if dist > 1e-6 or not between:
            out.append(tuple(b))
    out.append(tuple(route[-1]))
    return [(float(x), float(y)) for x, y in out]


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses())
def test_fully_known_unlimited_detg_tg_equals_setg_tg(obs: list[Ellipse]) -> None:
    obs = _unique(obs)
    assume(_free(obs))
    with paper_rules():
        ref = setg_plan(START, GOAL, obs, bounds_m=BOUNDS)
        assume(ref.ok)
        p = UnknownWorldPlanner(START, GOAL, leg_limit_m=1e12, bounds_m=BOUNDS)
        pos = START
        while not p.done:
            s = p.next_waypoints(pos, obs)
            assert s.ok and s.planner == "detg-tg"
            pos = (float(s.waypoints_m[-1][0]), float(s.waypoints_m[-1][1]))
        assert np.array_equal(p.route_m, ref.waypoints_m)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses(), st.floats(300.0, 5_000.0))
def test_fully_known_leg_limited_detg_tg_is_setg_tg_subdivided(obs: list[Ellipse],
                                                                leg_m: float) -> None:
    obs = _unique(obs)
    assume(_free(obs))
    with paper_rules():
        ref = setg_plan(START, GOAL, obs, bounds_m=BOUNDS)
        assume(ref.ok)
        p = UnknownWorldPlanner(START, GOAL, leg_limit_m=leg_m, bounds_m=BOUNDS)
        pos = START
        while not p.done:
            s = p.next_waypoints(pos, obs)
            assert s.ok
            pos = (float(s.waypoints_m[-1][0]), float(s.waypoints_m[-1][1]))
        route = p.route_m
        assert np.hypot(*np.diff(route, axis=0).T).max() <= leg_m * (1 + 1e-9)
        ours = _drop_collinear(route)
        theirs = _drop_collinear(ref.waypoints_m)
        assert len(ours) == len(theirs)
        assert np.allclose(ours, theirs, rtol=0, atol=1e-6)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses())
def test_popup_replan_of_the_straight_route_equals_setg_tg(obs: list[Ellipse]) -> None:
    assume(_free(obs))
    ref = setg_plan(START, GOAL, obs, bounds_m=BOUNDS, search=False)  # sub-paths: one pass
    assume(ref.ok)
    r = replan(START, [GOAL], obs, bounds_m=BOUNDS)
    assert np.array_equal(r.route_m, ref.waypoints_m)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses(max_n=12))
def test_unchanged_obstacles_leave_the_setg_tg_route_unchanged(obs: list[Ellipse]) -> None:
    assume(_free(obs))
    ref = setg_plan(START, GOAL, obs, bounds_m=BOUNDS)
    assume(ref.ok)
    r = replan(START, ref.waypoints_m, obs, bounds_m=BOUNDS)
    assert r.status is ReplanStatus.UNCHANGED
    assert np.array_equal(r.route_m, ref.waypoints_m)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses(max_n=10), ellipses(max_n=4), st.floats(0.0, 0.99),
       st.floats(-math.pi, math.pi), st.booleans())
def test_popup_replan_is_verified_and_keeps_what_is_not_in_conflict(
        known: list[Ellipse], popups: list[Ellipse], frac: float, heading: float,
        with_heading: bool) -> None:
    assume(_free(known + popups))
    ref = setg_plan(START, GOAL, known, bounds_m=BOUNDS)
    assume(ref.ok)
    route = ref.waypoints_m
    # The vehicle somewhere on its first leg.
    pos = (float(route[0][0] + frac * (route[1][0] - route[0][0])),
           float(route[0][1] + frac * (route[1][1] - route[0][1])))
    every = known + popups
    assume(all(e.value(*pos) > 1.0 for e in every))
    kw = dict(heading_rad=heading, turn_radius_m=200.0, lead_m=300.0) if with_heading else {}
    r = replan(pos, route[1:], every, bounds_m=BOUNDS, **kw)  # type: ignore[arg-type]
    if r.status is ReplanStatus.NO_PATH:
        assert r.message
        return
    out = r.route_m
    assert tuple(out[0]) == pos and tuple(out[-1]) == GOAL
    assert EllipseArray(every).polyline_min_value(out) >= 1.0
    assert dense_check(out, every, samples=100) >= 1.0
    old = [pos, *map(tuple, route[1:])]
    if r.status is ReplanStatus.UNCHANGED:
        assert first_conflict(EllipseArray(every), old) == -1
        return
    i0 = r.replaced[0][0]
    assert out[: i0 + 1].tolist() == np.array(old[: i0 + 1]).tolist() or i0 == 0
    j_last = r.replaced[-1][1]
    tail = np.array(old[j_last:])
    assert out[len(out) - len(tail):].tolist() == tail.tolist()


@settings(deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(ellipses(max_n=25), st.floats(300.0, 1_500.0))
def test_unknown_world_flight_is_clear_of_the_ground_truth(obs: list[Ellipse],
                                                           leg_m: float) -> None:
    assume(_free(obs))
    # R >= leg + the largest inflated size: whatever a leg can hit is sensed at its start.
    p = _fly_unknown(obs, leg_m=leg_m, range_m=leg_m + 100.0)
    if p.done:
        assert EllipseArray(obs).polyline_min_value(p.route_m) >= 1.0
        assert tuple(p.route_m[-1]) == GOAL
