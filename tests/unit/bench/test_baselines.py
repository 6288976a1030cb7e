"""Baselines: verified routes on small worlds, failures reported, seeded determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.baselines import astar, ompl_ref, prm, rrt, rrtrw, vfh
from bench.baselines._common import drop_collinear, finish, verified
from mission.geometry import Ellipse, EllipseArray
from mission.result import PlanStatus

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)
START = (500.0, 500.0)
GOAL = (9500.0, 9500.0)
OBSTACLES = [
    Ellipse(5000.0, 5000.0, 2000.0, 800.0, math.radians(-45.0)),
    Ellipse(2500.0, 6500.0, 900.0, 900.0),
    Ellipse(7000.0, 2500.0, 1200.0, 600.0, 0.3),
]
#: A ring of overlapping circles around the goal: no path.
RING = [Ellipse(5000.0 + 2500.0 * math.cos(t), 5000.0 + 2500.0 * math.sin(t), 700.0, 700.0)
        for t in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)]


def _check(result, obstacles=OBSTACLES, start=START, goal=GOAL):
    assert result.ok, result.message
    pts = result.waypoints_m
    assert tuple(pts[0]) == pytest.approx(start)
    assert tuple(pts[-1]) == pytest.approx(goal)
    assert EllipseArray(obstacles).polyline_min_value(pts) >= 1.0
    assert result.length_m >= math.dist(start, goal) - 1e-6


def test_astar_verified_route():
    r = astar.plan(START, GOAL, OBSTACLES, bounds_m=BOUNDS, params=astar.AStarParams(250.0))
    _check(r)
    assert r.planner == "a*"


def test_astar_grid_edges_between_free_nodes_are_collision_free():
    h = 400.0
    x = np.arange(0.0, 10_000.0 + 1e-9, h)
    y = np.arange(0.0, 10_000.0 + 1e-9, h)
    free = ~astar.blocked_mask(OBSTACLES, x, y, h * math.sqrt(2) / 2 * astar.BLOCK_MARGIN)
    arr = EllipseArray(OBSTACLES)
    jj, ii = np.nonzero(free)
    checked = 0
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a, b = ii + di, jj + dj
        inside = (a < len(x)) & (b >= 0) & (b < len(y))
        i0, j0, a, b = ii[inside], jj[inside], a[inside], b[inside]
        keep = free[b, a]
        starts = np.column_stack((x[i0[keep]], y[j0[keep]]))
        ends = np.column_stack((x[a[keep]], y[b[keep]]))
        assert not arr.segments_hit_matrix(starts, ends).any()
        checked += len(starts)
    assert checked > 1000
    assert not free.all()


def test_prm_and_rrt_verified_and_seeded():
    for mod, params in ((prm, prm.PRMParams(n_samples=3000, seed=4)),
                        (rrt, rrt.RRTParams(step_m=4000.0, seed=4))):
        r1 = mod.plan(START, GOAL, OBSTACLES, bounds_m=BOUNDS, params=params)
        r2 = mod.plan(START, GOAL, OBSTACLES, bounds_m=BOUNDS, params=params)
        _check(r1)
        np.testing.assert_array_equal(r1.waypoints_m, r2.waypoints_m)


def test_vfh_verified_route():
    r = vfh.plan(START, GOAL, OBSTACLES, bounds_m=BOUNDS,
                 params=vfh.VFHParams(sensor_range_m=3000.0, step_m=250.0))
    _check(r)


def test_rrtrw_senses_unknown_obstacles():
    r = rrtrw.plan(START, GOAL, [], OBSTACLES, bounds_m=BOUNDS,
                   params=rrtrw.RRTRWParams(sensor_range_m=3000.0, leg_m=1000.0, step_m=300.0,
                                            seed=1))
    _check(r)
    assert r.planner == "rrtrw"


@pytest.mark.parametrize("run", [
    lambda: astar.plan(START, (5000.0, 5000.0), RING, bounds_m=BOUNDS,
                       params=astar.AStarParams(250.0)),
    lambda: prm.plan(START, (5000.0, 5000.0), RING, bounds_m=BOUNDS,
                     params=prm.PRMParams(n_samples=500)),
    lambda: rrt.plan(START, (5000.0, 5000.0), RING, bounds_m=BOUNDS,
                     params=rrt.RRTParams(max_samples=500)),
    lambda: vfh.plan(START, (5000.0, 5000.0), RING, bounds_m=BOUNDS,
                     params=vfh.VFHParams(sensor_range_m=3000.0, step_m=250.0)),
])
def test_enclosed_goal_is_a_failure(run):
    r = run()
    assert r.status is PlanStatus.NO_PATH
    assert len(r.waypoints_m) == 0
    assert r.message


def test_unverified_route_is_a_failure():
    arr = EllipseArray(OBSTACLES)
    straight = np.array([START, GOAL])
    assert not verified(arr, straight, BOUNDS)
    r = finish("x", straight, arr, BOUNDS)
    assert not r.ok and "verification" in r.message
    outside = np.array([START, (-1.0, 500.0), GOAL])
    assert not verified(EllipseArray([]), outside, BOUNDS)


def test_drop_collinear_keeps_length():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    out = drop_collinear(pts)
    assert out.tolist() == [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]


@pytest.mark.skipif(not ompl_ref.available(), reason="ompl not installed (optional extra)")
def test_ompl_bitstar_verified():
    r = ompl_ref.plan(START, GOAL, OBSTACLES, bounds_m=BOUNDS,
                      params=ompl_ref.OMPLParams("bitstar", 0.2))
    if r.ok:
        _check(r)
    else:
        assert "no exact solution" in r.message or "verification" in r.message


def test_astar_blocking_is_the_exact_distance_for_elongated_ellipses():
    from mission.sensing import distance_to_ellipses

    thin = [Ellipse(5000.0, 5000.0, 4000.0, 200.0, 0.4)]
    x = np.arange(0.0, 10_000.0 + 1e-9, 100.0)
    y = np.arange(0.0, 10_000.0 + 1e-9, 100.0)
    mask = astar.blocked_mask(thin, x, y, 700.0)
    xx, yy = np.meshgrid(x, y)
    d = distance_to_ellipses(thin, np.column_stack((xx.ravel(), yy.ravel())))[:, 0]
    np.testing.assert_array_equal(mask.ravel(), d < 700.0)
