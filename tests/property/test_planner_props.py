"""Property tests: over random worlds every emitted route is verified, and a path is
found exactly when one exists."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mission.geometry import Ellipse, EllipseArray
from mission.optimal import shortest_path
from mission.planner import plan_route
from mission.result import PlannerKind, PlanStatus
from mission.setg_tg import plan as setg_plan
from tests.worlds import dense_check

SIZE_M = 10_000.0
START = (200.0, 200.0)
GOAL = (9_800.0, 9_800.0)
BOUNDS = (0.0, 0.0, SIZE_M, SIZE_M)


@st.composite
def worlds(draw: st.DrawFn) -> list[Ellipse]:
    n = draw(st.integers(0, 25))
    out: list[Ellipse] = []
    for _ in range(n):
        kind = draw(st.sampled_from(["plain", "thin", "tiny", "nested", "copy"]))
        if kind in ("nested", "copy") and out:
            base = out[draw(st.integers(0, len(out) - 1))]
            f = 1.0 if kind == "copy" else draw(st.floats(0.2, 0.9))
            out.append(Ellipse(base.cx_m, base.cy_m, base.a_m * f, base.b_m * f, base.theta_rad))
            continue
        cx = draw(st.floats(0.0, SIZE_M))
        cy = draw(st.floats(0.0, SIZE_M))
        a = draw(st.floats(50.0, 2_000.0))
        ratio = {"thin": draw(st.floats(0.005, 0.05)), "tiny": 1.0}.get(
            kind, draw(st.floats(0.2, 1.0)))
        if kind == "tiny":
            a = draw(st.floats(0.5, 5.0))
        th = draw(st.floats(0.0, math.pi))
        out.append(Ellipse(cx, cy, a, max(a * ratio, 0.1), th))
    return out


def _free(obs: list[Ellipse]) -> bool:
    return all(e.value(*START) > 1.0 and e.value(*GOAL) > 1.0 for e in obs)


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_route_is_verified_or_none_exists(obs: list[Ellipse]) -> None:
    assume(_free(obs))
    r = plan_route(START, GOAL, obs, bounds_m=BOUNDS, shorten=True)
    best = shortest_path(START, GOAL, obs, bounds_m=BOUNDS)
    if r.status is PlanStatus.NO_PATH:
        assert best is None
        return
    assert best is not None
    route = r.waypoints_m
    assert tuple(route[0]) == START and tuple(route[-1]) == GOAL
    assert EllipseArray(obs).polyline_min_value(route) >= 1.0
    assert dense_check(route, obs, samples=200) >= 1.0
    assert (route >= 0.0).all() and (route <= SIZE_M).all()
    # Nothing beats the optimum, and the optimum's polyline follows its arcs.
    assert r.length_m >= best.arc_length_m * (1 - 1e-6)
    poly = float(np.hypot(*np.diff(best.polyline_m, axis=0).T).sum())
    assert best.arc_length_m * (1 - 1e-9) <= poly <= best.arc_length_m * 1.001


@settings(deadline=None)
@given(worlds())
def test_setg_tg_alone_never_emits_an_unverified_route(obs: list[Ellipse]) -> None:
    assume(_free(obs))
    r = setg_plan(START, GOAL, obs, bounds_m=BOUNDS)
    if r.ok:
        assert EllipseArray(obs).polyline_min_value(r.waypoints_m) >= 1.0
        assert dense_check(r.waypoints_m, obs, samples=200) >= 1.0
    else:
        assert r.waypoints_m.shape == (0, 2) and r.message


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_the_decision_search_keeps_the_first_pass_or_a_shorter_verified_route(
        obs: list[Ellipse]) -> None:
    assume(_free(obs))
    one = setg_plan(START, GOAL, obs, bounds_m=BOUNDS, search=False)
    searched = setg_plan(START, GOAL, obs, bounds_m=BOUNDS)
    if one.ok:
        assert searched.ok and searched.length_m <= one.length_m * (1 + 1e-12)
    if searched.ok:
        route = searched.waypoints_m
        assert tuple(route[0]) == START and tuple(route[-1]) == GOAL
        assert EllipseArray(obs).polyline_min_value(route) >= 1.0
        assert dense_check(route, obs, samples=200) >= 1.0
        assert (route >= 0.0).all() and (route <= SIZE_M).all()
        best = shortest_path(START, GOAL, obs, bounds_m=BOUNDS)
        assert best is not None and searched.length_m >= best.arc_length_m * (1 - 1e-6)
    else:
        assert not one.ok and searched.waypoints_m.shape == (0, 2) and searched.message


def test_many_obstacles_do_not_hang() -> None:
    rng = np.random.default_rng(7)
    obs = [Ellipse(float(x), float(y), 20.0, 8.0, float(t))
           for x, y, t in zip(rng.uniform(300, 9_700, 3000), rng.uniform(300, 9_700, 3000),
                              rng.uniform(0, math.pi, 3000), strict=True)]
    obs = [e for e in obs if e.value(*START) > 2.0 and e.value(*GOAL) > 2.0]
    r = plan_route(START, GOAL, obs, bounds_m=BOUNDS)
    assert r.ok
    assert EllipseArray(obs).polyline_min_value(r.waypoints_m) >= 1.0


@settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.sampled_from([PlannerKind.SETG_TG, PlannerKind.OPTIMAL]),
       st.floats(20.0, 400.0))
def test_legs_under_the_vehicle_leg_are_only_those_the_geometry_leaves(
        obs: list[Ellipse], planner: PlannerKind, leg_m: float) -> None:
    assume(_free(obs))
    r = plan_route(START, GOAL, obs, bounds_m=BOUNDS, planner=planner, arc_leg_m=leg_m)
    if not r.ok:
        return
    route = np.asarray(r.waypoints_m)
    exact = EllipseArray(obs)
    assert tuple(route[0]) == START and tuple(route[-1]) == GOAL
    assert exact.polyline_min_value(route) >= 1.0
    assert dense_check(route, obs, samples=200) >= 1.0
    legs = np.hypot(*np.diff(route, axis=0).T)
    assert [leg.index for leg in r.short_legs] == [int(j) for j in np.flatnonzero(legs < leg_m)]
    for leg in r.short_legs:  # where one is left, neither of its ends could go
        j = leg.index
        for k in (j, j + 1):
            if 0 < k < len(route) - 1:
                pair = np.array([route[k - 1], route[k + 1]])
                assert exact.polyline_min_value(pair) < 1.0 or not (
                    (pair >= 0.0).all() and (pair <= SIZE_M).all())
