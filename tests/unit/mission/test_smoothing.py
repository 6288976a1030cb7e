"""mission.smoothing: the clamped cubic uniform B-spline of eqs. (5)-(6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mission.errors import InvalidGeometryError
from mission.smoothing import (
    BASIS_MATRIX,
    BSplineCurve,
    SmoothedPath,
    clamped_control_points,
    sample,
    smooth,
)

ZIGZAG = np.array([[0.0, 0.0], [400.0, 50.0], [700.0, 600.0], [1500.0, 500.0], [1800.0, 1400.0]])


def _eq6(q: np.ndarray, t: float) -> np.ndarray:
    """Eq. (6) written out with the basis functions of eq. (5)."""
    g = np.array([(-t**3 + 3 * t**2 - 3 * t + 1) / 6, (3 * t**3 - 6 * t**2 + 4) / 6,
                  (-3 * t**3 + 3 * t**2 + 3 * t + 1) / 6, t**3 / 6])
    return np.asarray(g @ q)


def test_basis_matrix_is_eq6() -> None:
    for t in np.linspace(0.0, 1.0, 7):
        q = np.arange(8.0).reshape(4, 2) ** 1.5
        np.testing.assert_allclose(np.array([1, t, t**2, t**3]) @ BASIS_MATRIX @ q, _eq6(q, t))


def test_segments_match_eq6_with_clamped_control_points() -> None:
    curve = BSplineCurve.from_control(ZIGZAG)
    padded = clamped_control_points(ZIGZAG)
    assert len(padded) == len(ZIGZAG) + 4
    assert curve.n_segments == len(ZIGZAG) + 1
    for j in range(curve.n_segments):
        for t in (0.0, 0.3, 0.75, 1.0):
            got = curve.point(np.array([j]), np.array([t]))[0]
            np.testing.assert_allclose(got, _eq6(padded[j:j + 4], t), atol=1e-9)


def test_starts_and_ends_exactly_at_the_route_ends() -> None:
    path = smooth(ZIGZAG, spacing_m=7.0)
    assert path.points_m[0].tolist() == ZIGZAG[0].tolist()
    assert path.points_m[-1].tolist() == ZIGZAG[-1].tolist()
    # Leaves along the first leg and arrives along the last one.
    d0 = path.points_m[1] - path.points_m[0]
    d1 = path.points_m[-1] - path.points_m[-2]
    leg0, leg1 = ZIGZAG[1] - ZIGZAG[0], ZIGZAG[-1] - ZIGZAG[-2]
    assert abs(d0[0] * leg0[1] - d0[1] * leg0[0]) < 1e-9 * np.hypot(*d0) * np.hypot(*leg0)
    assert abs(d1[0] * leg1[1] - d1[1] * leg1[0]) < 1e-9 * np.hypot(*d1) * np.hypot(*leg1)


@pytest.mark.parametrize("spacing", [1.0, 7.0, 50.0, 400.0])
def test_samples_are_equally_spaced_in_arc_length(spacing: float) -> None:
    path = smooth(ZIGZAG, spacing_m=spacing)
    steps = np.diff(path.arc_m)
    assert steps.max() <= spacing + 1e-9
    np.testing.assert_allclose(steps, steps[0])
    # The arc between samples is the chord up to the curvature's bending.
    chords = np.hypot(*np.diff(path.points_m, axis=0).T)
    assert np.all(chords <= steps + 1e-6)
    assert np.all(chords >= steps * (1 - steps**2 * np.abs(path.curvature_per_m).max() ** 2))


def test_length_matches_a_dense_polyline() -> None:
    curve = BSplineCurve.from_control(ZIGZAG)
    tau = np.linspace(0.0, curve.n_segments, 400_001)
    pts = curve.point(*curve.split(tau))
    assert curve.length_m() == pytest.approx(np.hypot(*np.diff(pts, axis=0).T).sum(), rel=1e-9)


def test_curvature_is_analytic_and_matches_finite_differences() -> None:
    curve = BSplineCurve.from_control(ZIGZAG)
    seg = np.array([2, 3, 4])
    t = np.array([0.2, 0.5, 0.9])
    h = 1e-5
    p0, p1, p2 = (curve.point(seg, t + d) for d in (-h, 0.0, h))
    v = (p2 - p0) / (2 * h)
    a = (p2 - 2 * p1 + p0) / h**2
    fd = (v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.hypot(*v.T) ** 3
    np.testing.assert_allclose(curve.curvature(seg, t), fd, rtol=1e-4)


def test_min_turn_radius_covers_the_whole_curve() -> None:
    path = smooth(ZIGZAG, spacing_m=50.0)
    curve = path.curve
    tau = np.linspace(0.0, curve.n_segments, curve.n_segments * 200_000 + 1)  # knots included
    brute = np.abs(curve.curvature(*curve.split(tau))).max()
    assert path.min_turn_radius_m == pytest.approx(1.0 / brute, rel=1e-9)
    assert path.min_turn_radius_m <= path.turn_radius_m.min()


@pytest.mark.parametrize("deg", [10.0, 45.0, 90.0, 135.0])
def test_knot_radius_of_an_isolated_corner(deg: float) -> None:
    # Corner P with control points d apart on both legs: R = d cos^2(phi/2) / (2 sin(phi/2)).
    phi = math.radians(deg)
    d = 100.0
    u_in, u_out = np.array([1.0, 0.0]), np.array([math.cos(phi), math.sin(phi)])
    ctrl = np.array([k * d * (-u_in) for k in (3, 2, 1)] + [[0.0, 0.0]]
                    + [k * d * u_out for k in (1, 2, 3)])
    path = smooth(ctrl, spacing_m=5.0)
    expected = d * math.cos(phi / 2) ** 2 / (2 * math.sin(phi / 2))
    assert path.min_turn_radius_m == pytest.approx(expected, rel=1e-9)


def test_a_straight_route_is_straight() -> None:
    path = smooth(np.array([[0.0, 0.0], [300.0, 400.0]]), spacing_m=10.0)
    assert path.length_m == pytest.approx(500.0)
    assert len(path.points_m) == 51
    assert path.min_turn_radius_m == math.inf
    assert np.all(path.curvature_per_m == 0.0)
    assert np.all(np.isinf(path.turn_radius_m))


def test_curve_stays_in_the_control_polygon_hull() -> None:
    path = smooth(ZIGZAG, spacing_m=5.0)
    lo, hi = ZIGZAG.min(axis=0), ZIGZAG.max(axis=0)
    assert np.all(path.points_m >= lo - 1e-9) and np.all(path.points_m <= hi + 1e-9)


def test_consecutive_duplicates_are_dropped() -> None:
    dup = np.array([[0.0, 0.0], [0.0, 0.0], [100.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    a = smooth(dup, spacing_m=5.0)
    b = smooth(dup[[0, 2, 4]], spacing_m=5.0)
    np.testing.assert_allclose(a.points_m, b.points_m)
    assert a.control_m.shape == (3, 2)


def test_value_is_frozen_and_read_only() -> None:
    path = smooth(ZIGZAG)
    assert isinstance(path, SmoothedPath)
    with pytest.raises(dataclasses.FrozenInstanceError):
        path.length_m = 1.0  # type: ignore[misc]
    for arr in (path.points_m, path.arc_m, path.tau, path.curvature_per_m, path.control_m,
                path.curve.coeffs):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0


def test_resampled_keeps_the_curve() -> None:
    path = smooth(ZIGZAG, spacing_m=25.0)
    fine = path.resampled(5.0)
    assert fine.length_m == path.length_m
    assert fine.min_turn_radius_m == path.min_turn_radius_m
    assert len(fine.points_m) > len(path.points_m)


@pytest.mark.parametrize(
    ("control", "spacing", "message"),
    [
        ([[1.0, 2.0]], 10.0, "a curve needs at least 2 control points, got 1"),
        ([[1.0, 2.0], [1.0, 2.0]], 10.0, "a curve needs at least 2 distinct control points"),
        ([[0.0, 0.0], [math.nan, 1.0]], 10.0, "control points must be finite numbers"),
        ([[0.0, 0.0], [1.0, 1.0]], 0.0, "spacing_m must be a finite number > 0, got 0.0"),
        ([[0.0, 0.0], [1.0, 1.0]], math.inf, "spacing_m must be a finite number > 0, got inf"),
    ],
)
def test_bad_input_messages(control: list[list[float]], spacing: float, message: str) -> None:
    with pytest.raises(InvalidGeometryError) as err:
        smooth(np.array(control), spacing_m=spacing)
    assert str(err.value) == message


def test_sample_of_a_built_curve_is_smooth_bit_for_bit() -> None:
    control = np.array([[0.0, 0.0], [400.0, 30.0], [420.0, 500.0], [-100.0, 900.0]])
    curve = BSplineCurve.from_control(control)
    curve.max_curvature()  # cached values are reused, not changed
    a, b = sample(curve, spacing_m=7.0), smooth(control, spacing_m=7.0)
    for name in ("points_m", "arc_m", "tau", "curvature_per_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert (a.length_m, a.min_turn_radius_m) == (b.length_m, b.min_turn_radius_m)
    assert a.curve is curve


def test_tau_at_arc_in_blocks_is_elementwise() -> None:
    curve = BSplineCurve.from_control(ZIGZAG)
    s = np.random.default_rng(0).uniform(-5.0, curve.length_m() + 5.0, 20_000)
    whole = curve.tau_at_arc(s)
    parts = np.concatenate([curve.tau_at_arc(s[i:i + 777]) for i in range(0, len(s), 777)])
    assert np.array_equal(whole, parts)
