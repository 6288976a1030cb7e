"""Ellipse predicates against their definitions and against dense sampling."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from mission.errors import InvalidGeometryError
from mission.geometry import Ellipse, EllipseArray, path_length_m

coord = st.floats(-1e3, 1e3, allow_nan=False)
axis = st.floats(1.0, 500.0, allow_nan=False)
angle = st.floats(0.0, math.pi, allow_nan=False)


@st.composite
def ellipses(draw: st.DrawFn) -> Ellipse:
    return Ellipse(draw(coord), draw(coord), draw(axis), draw(axis), draw(angle))


def test_value_matches_eq2_on_axes() -> None:
    e = Ellipse(10.0, 5.0, 4.0, 2.0, math.pi / 2)  # a along +y
    assert e.value(10.0, 9.0) == pytest.approx(1.0)
    assert e.value(12.0, 5.0) == pytest.approx(1.0)
    assert e.value(10.0, 5.0) == 0.0
    assert e.contains(10.0, 8.9) and not e.contains(10.0, 9.1)


def test_inflated_adds_margin_to_both_axes() -> None:
    e = Ellipse(0.0, 0.0, 300.0, 120.0, 0.5).inflated(50.0)
    assert (e.a_m, e.b_m, e.theta_rad) == (350.0, 170.0, 0.5)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"a_m": 0.0}, "semi-axes must be > 0, got a_m=0.0, b_m=1.0"),
        ({"b_m": -2.0}, "semi-axes must be > 0, got a_m=1.0, b_m=-2.0"),
        ({"cx_m": math.nan}, "cx_m must be a finite number, got nan"),
    ],
)
def test_invalid_ellipse_messages(kwargs: dict[str, float], message: str) -> None:
    args = {"cx_m": 0.0, "cy_m": 0.0, "a_m": 1.0, "b_m": 1.0} | kwargs
    with pytest.raises(InvalidGeometryError, match=f"^{message}$"):
        Ellipse(**args)


@settings(max_examples=200, deadline=None)
@given(ellipses(), coord, coord, coord, coord)
# a chord 8.2e-161 long, 1 m outside: its squared length in the ellipse's unit frame is
# subnormal, and the plain quadratic called it a hit (found by a random run)
@example(Ellipse(0.0, 40.0, 1.0, 39.0, 0.0), 0.0, 0.0, 0.0, 8.2e-161)
def test_segment_hits_agree_with_dense_sampling(e: Ellipse, x0: float, y0: float,
                                                x1: float, y1: float) -> None:
    arr = EllipseArray([e])
    t = np.linspace(0.0, 1.0, 4001)
    pts = np.column_stack((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
    vals = arr.values(pts)[:, 0]
    t_in, t_out, hit = arr.segment_params((x0, y0), (x1, y1))
    sampled_inside = vals < 1.0 - 1e-9
    if sampled_inside.any():
        assert hit[0]
        # every sampled inside point lies between the entry and exit parameters
        assert t[sampled_inside].min() >= t_in[0] - 1e-9
        assert t[sampled_inside].max() <= t_out[0] + 1e-9
    if hit[0]:
        lo, hi = max(t_in[0], 0.0), min(t_out[0], 1.0)
        mid = 0.5 * (lo + hi)
        assert e.value(x0 + mid * (x1 - x0), y0 + mid * (y1 - y0)) < 1.0 + 1e-9
    # the analytic minimum is never above the sampled minimum
    # relative tolerance: the values reach 1e6 (a 1 m axis seen from 1 km), where doubles
    # differ in the 1e-9 place (1350296.9436370963 against ...0952 was drawn)
    assert arr.segment_min_values((x0, y0), (x1, y1))[0] <= vals.min() * (1 + 1e-12) + 1e-9
    batched = arr.segments_hit_any(np.array([[x0, y0]]), np.array([[x1, y1]]))[0]
    if batched != hit[0]:
        # only a segment that just touches the outline (at an end, within rounding) may be
        # called a hit by one routine and not by the other
        assert arr.segment_min_values((x0, y0), (x1, y1))[0] >= 1.0 - 1e-9


@settings(max_examples=200, deadline=None)
@given(ellipses(), coord, coord)
@example(Ellipse(1.0, 0.0, 1.0, 1.0), 0.0, 5.960464477539063e-08)
def test_tangents_touch_once_and_never_enter(e: Ellipse, px: float, py: float) -> None:
    arr = EllipseArray([e])
    tps = arr.tangent_points(0, (px, py))
    if e.value(px, py) <= 1.0 + 1e-12:
        # inside, or on the outline within rounding: no tangents, or (a point the routine
        # sees just outside: value 1 + 3.6e-15 was drawn) both touching at the point itself
        assert tps == () or all(math.dist(t, (px, py)) <= 2e-6 * max(e.a_m, e.b_m, 1.0)
                                for t in tps)
        return
    assert len(tps) == 2
    left, right = tps
    for t in (left, right):
        assert e.value(*t) == pytest.approx(1.0, abs=1e-9)
        # the whole tangent line (beyond the touching point too) stays outside
        far = (px + 3.0 * (t[0] - px), py + 3.0 * (t[1] - py))
        assert arr.segment_min_values((px, py), far)[0] >= 1.0 - 1e-7
    # orientation: left is left of the ray from p through the centre
    cx, cy = e.center
    cross = (cx - px) * (left[1] - py) - (cy - py) * (left[0] - px)
    assert cross > 0


def test_first_hit_is_the_nearest_entry() -> None:
    arr = EllipseArray([Ellipse(8, 0, 1, 1), Ellipse(3, 0, 1, 1), Ellipse(3, 9, 1, 1)])
    assert arr.first_hit((0.0, 0.0), (10.0, 0.0)) == 1
    assert arr.first_hit((10.0, 0.0), (0.0, 0.0)) == 0
    assert arr.first_hit((0.0, 5.0), (10.0, 5.0)) == -1


def test_tangent_segment_is_not_a_hit() -> None:
    arr = EllipseArray([Ellipse(0, 0, 1, 1)])
    assert not arr.segment_hits((-2.0, 1.0), (2.0, 1.0))[0]
    assert arr.segment_hits((-2.0, 0.999), (2.0, 0.999))[0]


def test_polyline_min_value_matches_sampling() -> None:
    rng = np.random.default_rng(3)
    ells = [Ellipse(*rng.uniform(-50, 50, 2), *rng.uniform(2, 10, 2), rng.uniform(0, 3))
            for _ in range(8)]
    arr = EllipseArray(ells)
    route = rng.uniform(-60, 60, (6, 2))
    t = np.linspace(0, 1, 2000)[:, None]
    sampled = min(arr.values(p + t * (q - p)).min() for p, q in itertools.pairwise(route))
    assert arr.polyline_min_value(route) == pytest.approx(sampled, rel=1e-4, abs=1e-6)
    assert arr.polyline_min_value(route) <= sampled


def test_support_point_is_extreme() -> None:
    e = Ellipse(1.0, 2.0, 5.0, 2.0, 0.7)
    arr = EllipseArray([e])
    n = (math.cos(1.1), math.sin(1.1))
    sp = arr.support_point(0, *n)
    best = max(p[0] * n[0] + p[1] * n[1] for p in e.boundary(20000))
    assert sp[0] * n[0] + sp[1] * n[1] == pytest.approx(best, rel=1e-6)


def test_path_length() -> None:
    assert path_length_m(np.array([[0.0, 0.0]])) == 0.0
    assert path_length_m(np.array([[0.0, 0.0], [3.0, 4.0]])) == 5.0
