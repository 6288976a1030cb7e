"""Hypothesis: smoothing invariants, and the pipeline's verified-or-explained guarantee."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hynp

from mission.constraints import curve_clearance, ellipse_distance
from mission.geometry import Ellipse, EllipseArray
from mission.pipeline import RouteStatus, plan_and_check
from mission.result import PlannerKind
from mission.smoothing import smooth
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, VehicleType
from mission.world import world_from_mapping

coords = st.floats(-5e3, 5e3, allow_nan=False, allow_infinity=False)
polylines = hynp.arrays(np.float64, st.tuples(st.integers(2, 12), st.just(2)), elements=coords)


def _independent_min_value(points: np.ndarray, ellipses: list[Ellipse]) -> float:
    worst = math.inf
    for e in ellipses:
        c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
        dx, dy = points[:, 0] - e.cx_m, points[:, 1] - e.cy_m
        v = ((dx * c + dy * s) / e.a_m) ** 2 + ((dy * c - dx * s) / e.b_m) ** 2
        worst = min(worst, float(v.min()))
    return worst


@given(polylines, st.floats(0.5, 200.0))
@settings(max_examples=150, deadline=None)
def test_smoothed_polyline_invariants(points: np.ndarray, spacing: float) -> None:
    steps = np.hypot(*np.diff(points, axis=0).T)
    assume(steps.min() > 1e-3)
    path = smooth(points, spacing_m=spacing)
    assert path.points_m[0].tolist() == points[0].tolist()
    assert path.points_m[-1].tolist() == points[-1].tolist()
    assert np.diff(path.arc_m).max() <= spacing * (1 + 1e-9)
    assert path.length_m <= float(steps.sum()) * (1 + 1e-9) + 1e-6  # inside the hull: shorter
    lo, hi = points.min(axis=0), points.max(axis=0)
    tol = 1e-9 * max(1.0, float(np.abs(points).max()))
    assert np.all(path.points_m >= lo - tol) and np.all(path.points_m <= hi + tol)
    assert path.min_turn_radius_m >= 0.0  # 0 at a reversal (a cusp)
    if path.min_turn_radius_m > 0.0:
        assert np.all(np.abs(path.curvature_per_m) <= (1 + 1e-6) / path.min_turn_radius_m)


@st.composite
def worlds(draw: st.DrawFn) -> dict[str, object]:
    size = draw(st.sampled_from([3000.0, 8000.0, 20000.0]))
    n = draw(st.integers(0, 8))
    obstacles = []
    for _ in range(n):
        a = draw(st.floats(0.03, 0.15)) * size
        obstacles.append({
            "center": [draw(st.floats(0.1, 0.9)) * size, draw(st.floats(0.1, 0.9)) * size],
            "a": a,
            "b": a * draw(st.floats(0.3, 1.0)),
            "theta_deg": draw(st.floats(0.0, 180.0)),
        })
    return {
        "bounds": [0.0, 0.0, size, size],
        "r_safe": draw(st.sampled_from([0.0, 20.0, 50.0])),
        "start": [0.05 * size, draw(st.floats(0.05, 0.95)) * size],
        "goal": [0.95 * size, draw(st.floats(0.05, 0.95)) * size],
        "obstacles": obstacles,
    }


@given(worlds(), st.sampled_from(list(PlannerKind)), st.booleans())
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_pipeline_emits_only_verified_curves(data: dict[str, object], planner: PlannerKind,
                                             fixed_wing: bool) -> None:
    try:
        world = world_from_mapping(data)
    except ValueError:
        assume(False)  # start or goal inside an obstacle: not this test's business
        raise
    vehicle = DEFAULT_VEHICLE if fixed_wing else VehicleProfile(
        type=VehicleType.MULTIROTOR, min_turn_radius_m=0.0)
    report = plan_and_check(world, vehicle, planner=planner)
    if report.status is RouteStatus.NO_PATH:
        assert report.message and report.smoothed is None
        return
    if report.smoothed is None:
        # Not verified, so not emitted: the report says where it fails.
        assert report.status is RouteStatus.FAILED
        assert "could not be repaired" in report.message
        assert " at (" in report.message or " from (" in report.message
        return
    path = report.smoothed
    ellipses = list(world.inflated())
    assert path.points_m[0].tolist() == list(world.start_m)
    assert path.points_m[-1].tolist() == list(world.goal_m)
    # Independently of the pipeline: eq. (2) at dense sampling and on the emitted polyline.
    assert _independent_min_value(path.resampled(1.0).points_m, ellipses) >= 1.0
    if ellipses:
        assert EllipseArray(ellipses).polyline_min_value(path.points_m) >= 1.0
        c = curve_clearance(path, EllipseArray(ellipses))
        k = np.full(len(path.points_m), c.obstacle, dtype=np.intp)
        assert ellipse_distance(path.points_m, EllipseArray(ellipses), k).min() >= \
            c.clearance_m - 1e-6
    if report.status is RouteStatus.FAILED:
        assert report.failed and all(c.name not in {"min_clearance_m", "eq2_min_value"}
                                     for c in report.failed)
        assert report.message
