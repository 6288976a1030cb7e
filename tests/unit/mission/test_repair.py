"""mission.repair: fillet corners, merging, pushing, reversals; and the pipeline around it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.geometry import Ellipse, EllipseArray
from mission.pipeline import RouteStatus, check_route, plan_and_check
from mission.repair import (
    _corner,
    _inside_polygons,
    _Local,
    _lookahead,
    _max_clear_radius,
    _passes,
    _surely_fails,
    _vertex_inside,
    flyable_path,
)
from mission.result import PlannerKind, PlanResult, PlanStatus
from mission.smoothing import BSplineCurve, SmoothedPath, smooth
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, VehicleType
from mission.world import world_from_mapping

WORLDS = Path(__file__).resolve().parents[3] / "configs" / "worlds"
CORNER = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])
MULTIROTOR = VehicleProfile(type=VehicleType.MULTIROTOR, min_turn_radius_m=0.0)


def worst_value(points: np.ndarray, ellipses: list[Ellipse]) -> float:
    """Independent eq. (2) check: the smallest left-hand side over the points."""
    worst = math.inf
    for e in ellipses:
        c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
        dx, dy = points[:, 0] - e.cx_m, points[:, 1] - e.cy_m
        v = ((dx * c + dy * s) / e.a_m) ** 2 + ((dy * c - dx * s) / e.b_m) ** 2
        worst = min(worst, float(v.min()))
    return worst


def assert_flyable(path: SmoothedPath, route: np.ndarray, ellipses: list[Ellipse],
                   radius_m: float) -> None:
    assert path.points_m[0].tolist() == route[0].tolist()
    assert path.points_m[-1].tolist() == route[-1].tolist()
    assert worst_value(path.resampled(0.5).points_m, ellipses) >= 1.0
    assert worst_value(path.points_m, ellipses) >= 1.0
    assert EllipseArray(ellipses).polyline_min_value(path.points_m) >= 1.0
    assert path.min_turn_radius_m >= radius_m


def test_plain_curve_is_kept_when_it_passes() -> None:
    fly = flyable_path(CORNER, [Ellipse(300.0, 600.0, 100.0, 100.0)],
                       min_turn_radius_m=200.0, spacing_m=10.0)
    assert fly.method == "plain" and not fly.repaired
    assert fly.corners == ()


def test_corner_cut_into_an_obstacle_is_repaired() -> None:
    obstacle = [Ellipse(700.0, 300.0, 290.0, 290.0)]  # 10 m off both legs, inside the corner
    plain = flyable_path(CORNER, [], min_turn_radius_m=0.0, spacing_m=10.0).path
    assert worst_value(plain.points_m, obstacle) < 1.0
    fly = flyable_path(CORNER, obstacle, min_turn_radius_m=200.0, spacing_m=10.0)
    assert fly.repaired
    (corner,) = fly.corners
    assert corner.pushed_m == 0.0 and corner.merged == 1
    assert corner.fillet_radius_m == pytest.approx(1.25 * corner.required_radius_m)
    assert_flyable(fly.path, CORNER, obstacle, 200.0)
    assert fly.path.min_turn_radius_m == pytest.approx(250.0, rel=1e-6)


def test_tight_corner_is_pushed_outward() -> None:
    # Only a ~170 m fillet fits between the legs and this circle: the corner moves out.
    obstacle = [Ellipse(850.0, 150.0, 140.0, 140.0)]
    fly = flyable_path(CORNER, obstacle, min_turn_radius_m=200.0, spacing_m=10.0)
    (corner,) = fly.corners
    assert corner.pushed_m > 0.0
    assert corner.point_m[0] > 1000.0 and corner.point_m[1] < 0.0  # along the outer bisector
    assert_flyable(fly.path, CORNER, obstacle, 200.0)


def test_multirotor_corner_gets_a_small_fillet() -> None:
    obstacle = [Ellipse(700.0, 300.0, 290.0, 290.0)]
    fly = flyable_path(CORNER, obstacle, min_turn_radius_m=0.0, spacing_m=10.0)
    (corner,) = fly.corners
    assert 0.0 < corner.fillet_radius_m == pytest.approx(corner.max_radius_m / 4)
    assert_flyable(fly.path, CORNER, obstacle, 0.0)


def test_polygonal_arc_is_merged_into_one_corner() -> None:
    # A route hugging a circle with 5-degree tangent-polygon steps (like the optimal
    # planner's arcs): legs of ~9 m are far too short for 200 m turns at every vertex.
    circle = Ellipse(0.0, 0.0, 100.0, 100.0)
    step = math.radians(5.0)
    r = 100.0 * (1 + 1e-6) / math.cos(step / 2)
    angles = np.arange(-math.pi / 2, 0.0 + 1e-9, step) + step / 2
    arc = np.column_stack((r * np.cos(angles), r * np.sin(angles)))
    route = np.vstack(([[-2000.0, -100.0 * (1 + 1e-6)]], arc, [[100.0 * (1 + 1e-6), 2000.0]]))
    assert EllipseArray([circle]).polyline_min_value(route) >= 1.0
    fly = flyable_path(route, [circle], min_turn_radius_m=200.0, spacing_m=10.0)
    assert fly.repaired
    assert max(c.merged for c in fly.corners) > 5
    assert_flyable(fly.path, route, [circle], 200.0)


def test_exact_reversal_is_dropped() -> None:
    route = np.array([[0.0, 0.0], [1000.0, 0.0], [600.0, 0.0], [600.0, 800.0]])
    fly = flyable_path(route, [Ellipse(300.0, 400.0, 150.0, 150.0)],
                       min_turn_radius_m=200.0, spacing_m=10.0)
    assert fly.dropped == 1
    assert_flyable(fly.path, route, [Ellipse(300.0, 400.0, 150.0, 150.0)], 200.0)


def test_impossible_turn_is_reported_where_it_fails() -> None:
    # 120-degree corner with 300 m legs: a 200 m turn needs ~2 x 400 m of leg, and the
    # obstacle blocks the shortcut from start to goal.
    w = world_from_mapping({"bounds": [-100, -100, 1000, 1000], "r_safe": 0,
                            "start": [0, 0], "goal": [150, 260],
                            "obstacles": [{"center": [75, 130], "a": 40, "b": 40}]})
    route = np.array([[0.0, 0.0], [300.0, 0.0], [150.0, 260.0]])
    plan = PlanResult(PlanStatus.OK, "hand-made", route, 560.0)
    report = check_route(w, DEFAULT_VEHICLE, plan)
    assert report.status is RouteStatus.FAILED
    radius = next(c for c in report.checks if c.name == "min_turn_radius_m")
    assert not radius.ok and radius.detail.startswith("turn radius")
    assert "min_turn_radius_m" in report.message
    # The curve is still collision-free, so it is emitted (with the failed status).
    assert report.smoothed is not None


def test_unrepairable_curve_is_not_emitted() -> None:
    # A route that itself enters an obstacle (not from a planner): nothing can fix it.
    w = world_from_mapping({"bounds": [-100, -100, 1100, 1100], "r_safe": 0,
                            "start": [0, 0], "goal": [1000, 0],
                            "obstacles": [{"center": [500, 0], "a": 50, "b": 50}]})
    plan = PlanResult(PlanStatus.OK, "hand-made", np.array([[0.0, 0.0], [1000.0, 0.0]]), 1e3)
    report = check_route(w, DEFAULT_VEHICLE, plan)
    assert report.status is RouteStatus.FAILED and report.smoothed is None
    assert report.message.startswith("the smoothed curve could not be repaired")
    assert "obstacles[0]" in report.message


def test_no_path_is_reported() -> None:
    ring = [{"center": [5000 + 1500 * math.cos(a), 5000 + 1500 * math.sin(a)],
             "a": 500, "b": 500} for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)]
    w = world_from_mapping({"bounds": [0, 0, 10000, 10000], "r_safe": 20,
                            "start": [1000, 1000], "goal": [5000, 5000], "obstacles": ring})
    report = plan_and_check(w)
    assert report.status is RouteStatus.NO_PATH
    assert report.smoothed is None and report.checks == () and report.message


@pytest.mark.parametrize("name", ["default", "dense", "corridor", "utrap", "polygons"])
@pytest.mark.parametrize("planner", list(PlannerKind))
@pytest.mark.parametrize("vehicle", [DEFAULT_VEHICLE, MULTIROTOR], ids=["fixed", "multi"])
def test_shipped_worlds_plan_and_verify(name: str, planner: PlannerKind,
                                        vehicle: VehicleProfile) -> None:
    world = world_from_mapping(yaml.safe_load((WORLDS / f"{name}.yaml").read_text()))
    report = plan_and_check(world, vehicle, planner=planner)
    assert report.ok, report.message
    assert report.smoothed is not None and report.clearance is not None
    assert report.clearance.clearance_m >= 0.0
    assert_flyable(report.smoothed, report.waypoints_m, list(world.inflated()),
                   vehicle.min_turn_radius_m)


def _all_chords_clear(local: _Local, rho: float) -> bool:
    """The fillet's chord test over every sample (no pruning), for comparison."""
    pts = local.p + rho * local.unit_pts
    step = local.spacing / rho
    shifted = local.p + rho * local._unit_at(np.concatenate((local.arc - step,
                                                            local.arc + step)))
    n = len(local.arc)
    starts, ends = np.vstack((shifted[:n], pts)), np.vstack((pts, shifted[n:]))
    return not bool(local.near.segments_hit_matrix(starts, ends).any())


@pytest.mark.parametrize("spacing_m", [10.0, 60.0])
def test_fillet_chord_test_builds_only_chords_that_can_hit(spacing_m: float) -> None:
    obstacles = EllipseArray([Ellipse(700.0, 300.0, 290.0, 200.0, 0.4),
                              Ellipse(1150.0, 600.0, 80.0, 30.0, 1.0)])
    corner = _corner(list(CORNER), 1, 200.0)
    local = _Local(obstacles, corner, 900.0, spacing_m)
    seen = set()
    for rho in np.geomspace(5.0, 2000.0, 60):
        pts = local.p + rho * local.unit_pts
        values = local.near.values(pts)
        if (values < 1.0).any():
            continue
        pruned = bool(local._within_chord(values).all())
        seen.add(pruned)
        if not _inside_polygons(np.column_stack((local.near.cx, local.near.cy)),
                                np.vstack((local.p[None, :], pts))[None]).any():
            assert local.clear(rho) == _all_chords_clear(local, rho)
    assert False in seen  # some radii skip chords


@pytest.mark.parametrize(("ellipses", "radius_m", "fails"), [
    ([], 200.0, False),
    ([], 400.0, True),  # the plain corner turns at ~354 m
    ([Ellipse(700.0, 300.0, 290.0, 290.0)], 200.0, True),  # the plain curve cuts into it
    ([Ellipse(500.0, -400.0, 100.0, 100.0)], 200.0, False),  # far outside the turn
])
def test_surely_fails_only_where_the_plain_curve_fails(ellipses: list[Ellipse],
                                                      radius_m: float, fails: bool) -> None:
    arr = EllipseArray(ellipses)
    curve = BSplineCurve.from_control(CORNER)
    assert _surely_fails(curve, arr, radius_m, 10.0) is fails
    if fails:
        assert not _passes(smooth(CORNER, spacing_m=10.0), arr, radius_m)


@pytest.mark.parametrize("below", [0.5, 1.0])
def test_vertex_inside_agrees_with_the_smallest_eq2_value(below: float) -> None:
    ellipses = [Ellipse(700.0, 300.0, 290.0, 150.0, 0.3), Ellipse(-50.0, 20.0, 40.0, 10.0)]
    rng = np.random.default_rng(0)
    for _ in range(20):
        pts = rng.uniform(-200.0, 1200.0, (int(rng.integers(1, 600)), 2))
        assert _vertex_inside(pts, EllipseArray(ellipses), below=below) is (
            worst_value(pts, ellipses) < below)
    assert not _vertex_inside(pts, EllipseArray([]), below=below)


def _sequential_max_clear_radius(local: _Local, cap: float) -> float:
    """The plain bisection of the radius, one test at a time, for comparison."""
    if local.clear(cap):
        return cap
    lo, hi = cap * 1e-6, cap
    if not local.clear(lo):
        return 0.0
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if local.clear(mid) else (lo, mid)
    return lo * (1.0 - 1e-3)


@pytest.mark.parametrize("cap", [0.5, 150.0, 400.0, 900.0, 3000.0])
def test_max_clear_radius_batches_the_bisection_bit_for_bit(cap: float) -> None:
    obstacles = EllipseArray([Ellipse(700.0, 300.0, 290.0, 200.0, 0.4),
                              Ellipse(1150.0, 600.0, 80.0, 30.0, 1.0)])
    local = _Local(obstacles, _corner(list(CORNER), 1, 200.0), 900.0, 10.0)
    rhos = np.geomspace(1.0, 3000.0, 40)
    assert local.clear_many(rhos).tolist() == [local.clear(float(r)) for r in rhos]
    assert _max_clear_radius(local, cap) == _sequential_max_clear_radius(local, cap)


def test_lookahead_batches_fewer_halvings_as_chords_grow() -> None:
    ks = [_lookahead(c) for c in (0.0, 50.0, 100.0, 400.0, 1000.0, 1e5)]
    assert ks == sorted(ks, reverse=True) and ks[0] == 5 and ks[-1] == 1
