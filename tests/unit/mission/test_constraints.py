"""mission.constraints: section III checks, metric clearance and eq. (2) on the curve."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from mission.constraints import (
    Check,
    _golden_minimise,
    _nearest_sample,
    check_bounds,
    check_clearance,
    check_eq2,
    check_max_range,
    check_min_leg,
    check_min_turn_radius,
    curve_clearance,
    dense_samples,
    ellipse_distance,
    eq2_violation,
    flight_checks,
)
from mission.geometry import Ellipse, EllipseArray
from mission.smoothing import smooth
from mission.vehicle import VehicleProfile

ELLIPSES = [
    Ellipse(0.0, 0.0, 50.0, 20.0, 0.3),
    Ellipse(10.0, -5.0, 5.0, 30.0, -1.1),  # b > a
    Ellipse(-40.0, 25.0, 12.0, 12.0, 0.0),  # a circle
    Ellipse(300.0, 100.0, 1000.0, 3.0, 2.0),  # very flat
]


def _reference_distance(e: Ellipse, p: np.ndarray) -> float:
    """Distance by dense sampling of the boundary, refined by a bounded scalar search."""
    phis = np.linspace(0.0, 2 * np.pi, 20_000, endpoint=False)
    j = int(np.argmin(np.hypot(*(e.points_at(phis) - p).T)))
    res = minimize_scalar(lambda f: float(np.hypot(*(e.points_at(np.array([f]))[0] - p))),
                          bounds=(phis[j] - 1e-3, phis[j] + 1e-3), method="bounded",
                          options={"xatol": 1e-14})
    d = float(res.fun)
    return -d if e.contains(float(p[0]), float(p[1])) else d


def test_ellipse_distance_matches_a_reference() -> None:
    arr = EllipseArray(ELLIPSES)
    rng = np.random.default_rng(3)
    for k, e in enumerate(ELLIPSES):
        pts = np.vstack((
            rng.uniform(-150.0, 150.0, (30, 2)) * (e.a_m / 50.0) + [e.cx_m, e.cy_m],
            [[e.cx_m, e.cy_m]],  # the centre
            e.points_at(np.array([0.0, 0.5 * np.pi, 1.0])),  # on the boundary
            e.points_at(np.array([0.0, np.pi / 2])) * 0.5 + 0.5 * np.array([e.cx_m, e.cy_m]),
        ))
        got = ellipse_distance(pts, arr, np.full(len(pts), k))
        ref = np.array([_reference_distance(e, p) for p in pts])
        np.testing.assert_allclose(got, ref, atol=1e-7 * max(e.a_m, e.b_m))


def test_ellipse_distance_on_the_axes_is_exact() -> None:
    arr = EllipseArray([Ellipse(0.0, 0.0, 2.0, 1.0, 0.0)])
    pts = np.array([[5.0, 0.0], [0.0, 3.0], [0.0, 0.5], [1.9, 0.0], [0.0, 0.0]])
    got = ellipse_distance(pts, arr, np.zeros(5, dtype=np.intp))
    np.testing.assert_allclose(got, [3.0, 2.0, -0.5, -0.1, -1.0], atol=1e-12)


def test_curve_clearance_of_a_line_past_a_circle() -> None:
    path = smooth(np.array([[0.0, 0.0], [1000.0, 0.0]]), spacing_m=100.0)
    arr = EllipseArray([Ellipse(523.0, 80.0, 30.0, 30.0), Ellipse(100.0, -500.0, 10.0, 10.0)])
    c = curve_clearance(path, arr)
    assert c.clearance_m == pytest.approx(50.0, abs=1e-7)
    assert c.obstacle == 0
    # Refined on the continuous curve, between samples (which are 100 m apart).
    assert c.point_m[0] == pytest.approx(523.0, abs=1e-3)
    assert c.point_m[1] == pytest.approx(0.0, abs=1e-9)
    assert c.sample == 5


def test_curve_clearance_is_negative_inside() -> None:
    path = smooth(np.array([[0.0, 0.0], [1000.0, 0.0]]), spacing_m=10.0)
    c = curve_clearance(path, EllipseArray([Ellipse(500.0, 10.0, 40.0, 40.0)]))
    assert c.clearance_m == pytest.approx(-30.0, abs=1e-6)


def test_curve_clearance_without_obstacles() -> None:
    path = smooth(np.array([[0.0, 0.0], [10.0, 0.0]]))
    c = curve_clearance(path, EllipseArray([]))
    assert c.clearance_m == math.inf and c.obstacle == -1


def test_curve_clearance_agrees_with_brute_force_on_a_curved_path() -> None:
    path = smooth(np.array([[0.0, 0.0], [600.0, 0.0], [600.0, 600.0], [1200.0, 700.0]]),
                  spacing_m=20.0)
    ells = [Ellipse(420.0, 160.0, 60.0, 30.0, 0.7), Ellipse(800.0, 500.0, 90.0, 50.0, -0.4)]
    c = curve_clearance(path, EllipseArray(ells))
    fine = path.resampled(0.05).points_m
    brute = min(float(ellipse_distance(fine, EllipseArray([e]),
                                       np.zeros(len(fine), dtype=np.intp)).min()) for e in ells)
    assert c.clearance_m == pytest.approx(brute, abs=1e-4)


def _sequential_golden(f: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
                       iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """The plain golden-section search, one point per bracket and iteration."""
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - inv_phi * (hi - lo), lo + inv_phi * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(iterations):
        left = f1 < f2
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        new = np.where(left, hi - inv_phi * (hi - lo), lo + inv_phi * (hi - lo))
        f_new = f(new)
        x1, x2 = np.where(left, new, x2), np.where(left, x1, new)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    return lo, hi


@pytest.mark.parametrize("iterations", [0, 1, 5, 28])
@pytest.mark.parametrize("lookahead", [1, 2, 4, 6])
def test_golden_minimise_is_the_sequential_search_bit_for_bit(iterations: int,
                                                              lookahead: int) -> None:
    rng = np.random.default_rng(iterations + 10 * lookahead)
    lo = rng.uniform(-3.0, 0.0, 7)
    hi = lo + rng.uniform(0.1, 4.0, 7)
    freq = rng.uniform(0.5, 6.0, 7)  # several local minima per bracket

    def f(x: np.ndarray) -> np.ndarray:
        return np.asarray(np.sin(freq[np.arange(len(x)) % 7] * x) + 0.1 * x * x)

    got = _golden_minimise(f, lo, hi, iterations=iterations, lookahead=lookahead)
    want = _sequential_golden(f, lo, hi, iterations)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@pytest.mark.parametrize("k", range(len(ELLIPSES)))
@pytest.mark.parametrize("below", [-5.0, 0.0, 3.0, 40.0, math.inf])
def test_nearest_sample_is_the_full_minimum_below_the_bound(k: int, below: float) -> None:
    rng = np.random.default_rng(k)
    pts = rng.uniform(-150.0, 450.0, (400, 2))
    arr = EllipseArray(ELLIPSES)
    full = ellipse_distance(pts, arr, np.full(len(pts), k, dtype=np.intp))
    pts = np.vstack((pts, pts[np.argmin(full)]))  # a tie: the first sample is reported
    full = np.append(full, full.min())
    value, i = _nearest_sample(pts, arr, k, below)
    if full.min() < below:
        assert (value, i) == (float(full.min()), int(np.argmin(full)))
    else:
        assert (value, i) == (math.inf, -1)


def test_dense_samples_caps_the_count() -> None:
    path = smooth(np.array([[0.0, 0.0], [300_000.0, 0.0]]), spacing_m=10.0)
    dense = dense_samples(path)
    assert len(dense.points_m) <= 50_001
    short = smooth(np.array([[0.0, 0.0], [10.0, 0.0]]), spacing_m=1.0)
    assert dense_samples(short) is short


def test_eq2_violation_locates_segment_and_obstacle() -> None:
    arr = EllipseArray([Ellipse(100.0, 100.0, 5.0, 5.0), Ellipse(25.0, 0.5, 2.0, 2.0)])
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0], [40.0, 0.0]])
    value, seg, k = eq2_violation(pts, arr)
    assert (seg, k) == (2, 1)
    assert value == pytest.approx(0.0625)
    ok = eq2_violation(pts + np.array([0.0, 10.0]), arr)
    assert ok[0] >= 1.0 and ok[1:] == (-1, -1)


def test_eq2_check_uses_polyline_min_value() -> None:
    arr = EllipseArray([Ellipse(5.0, 1.0, 2.0, 2.0)])
    pts = np.array([[0.0, 0.0], [10.0, 0.0]])
    c = check_eq2(pts, arr, ["obstacles[0]"])
    assert c.value == pytest.approx(arr.polyline_min_value(pts))
    assert not c.ok and "enter obstacles[0]" in c.detail


def test_check_is_a_frozen_value() -> None:
    c = Check("min_leg_m", 1.0, 2.0, False, "x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.ok = True  # type: ignore[misc]
    assert c == Check("min_leg_m", 1.0, 2.0, False, "x")


def test_max_range() -> None:
    assert check_max_range(1000.0, 1000.0, name="route_length_m").ok
    c = check_max_range(1000.5, 1000.0, name="smoothed_length_m")
    assert (c.name, c.value, c.limit, c.ok) == ("smoothed_length_m", 1000.5, 1000.0, False)


@pytest.mark.parametrize(
    ("route", "ok", "detail"),
    [
        ([[0, 0], [100, 0], [100, 100], [200, 100]], True, ""),
        ([[0, 0], [40, 0], [40, 100], [140, 100]], False, "leg 0 (waypoint 0 -> 1) is 40 m"),
        ([[0, 0], [100, 0], [100, 100], [130, 100]], False, "leg 2 (waypoint 2 -> 3) is 30 m"),
        ([[0, 0], [100, 0], [100, 60], [200, 60]], False, "leg 1 (waypoint 1 -> 2) is 60 m"),
    ],
)
def test_min_leg_counts_first_and_last_legs(route: list[list[float]], ok: bool,
                                            detail: str) -> None:
    c = check_min_leg(np.array(route, dtype=float), 80.0)
    assert (c.ok, c.detail) == (ok, detail)


def test_min_turn_radius() -> None:
    path = smooth(np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]]))
    assert check_min_turn_radius(path, 350.0).ok
    c = check_min_turn_radius(path, 400.0)
    assert not c.ok and c.value == pytest.approx(1000 * math.sqrt(2) / 4)
    assert c.detail.startswith("turn radius 353.6 m at (833.3, 166.7)")


def test_clearance_check_names_the_obstacle() -> None:
    path = smooth(np.array([[0.0, 0.0], [1000.0, 0.0]]), spacing_m=10.0)
    arr = EllipseArray([Ellipse(500.0, 10.0, 40.0, 40.0)])
    c = check_clearance(curve_clearance(path, arr), ["obstacles[7]"])
    assert not c.ok
    assert c.detail == "enters obstacles[7] by 30 m at (500.0, 0.0), sample 50"


def test_bounds() -> None:
    pts = np.array([[0.0, 0.0], [5.0, 11.0]])
    c = check_bounds(pts, (0.0, 0.0, 10.0, 10.0))
    assert (c.value, c.ok, c.detail) == (1.0, False, "sample 1 at (5.0, 11.0)")
    assert check_bounds(pts, None).ok


def test_flight_checks_order_and_values() -> None:
    route = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])
    path = smooth(route, spacing_m=10.0)
    arr = EllipseArray([Ellipse(300.0, 500.0, 100.0, 100.0)])
    vehicle = VehicleProfile(max_range_m=1990.0, min_leg_m=500.0, min_turn_radius_m=300.0)
    checks = flight_checks(route, path, vehicle, arr, bounds_m=(-10.0, -10.0, 1010.0, 1010.0))
    assert [c.name for c in checks] == ["route_length_m", "smoothed_length_m", "min_leg_m",
                                        "min_turn_radius_m", "min_clearance_m",
                                        "eq2_min_value", "bounds_excursion_m"]
    by_name = {c.name: c for c in checks}
    assert not by_name["route_length_m"].ok  # 2000 m > 1990 m
    assert by_name["smoothed_length_m"].ok  # the corner cut makes the curve shorter
    assert by_name["min_leg_m"].ok and by_name["min_turn_radius_m"].ok
    assert by_name["min_clearance_m"].ok and by_name["eq2_min_value"].ok
    assert by_name["bounds_excursion_m"].value == pytest.approx(-10.0)
