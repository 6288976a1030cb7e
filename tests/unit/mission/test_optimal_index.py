"""The spatial shortcuts of mission.optimal and mission.repair give the exact answers."""

from __future__ import annotations

import math

import numpy as np

from mission.constraints import ellipse_distance
from mission.geometry import Ellipse, EllipseArray
from mission.optimal import _Grid, _neighbours, _segments_hit_any, _van_der_corput
from mission.repair import _closer_than


def _random_ellipses(rng: np.random.Generator, n: int, size: float) -> EllipseArray:
    out = []
    for _ in range(n):
        a = float(rng.uniform(0.5, 4.0))
        out.append(Ellipse(float(rng.uniform(0, size)), float(rng.uniform(0, size)), a,
                           a * float(rng.uniform(0.2, 1.0)), float(rng.uniform(0, math.pi))))
    return EllipseArray(out)


def test_two_phase_segment_test_equals_the_exact_test() -> None:
    rng = np.random.default_rng(7)
    e = _random_ellipses(rng, 300, 100.0)
    starts = rng.uniform(-5, 105, (4000, 2))
    ends = starts + rng.normal(0, 30, (4000, 2))
    ends[:50] = starts[:50]  # point segments
    exact = e.segments_hit_any(starts, ends)
    fast = _segments_hit_any(e, _Grid(e), starts, ends)
    assert 0 < exact.sum() < len(exact)  # both kinds present
    assert np.array_equal(fast, exact)


def test_kd_tree_neighbours_equal_the_distance_matrix() -> None:
    rng = np.random.default_rng(3)
    e = _random_ellipses(rng, 400, 150.0)
    d = np.hypot(e.cx[:, None] - e.cx[None, :], e.cy[:, None] - e.cy[None, :])
    near = d < (e.radius[:, None] + e.radius[None, :])
    np.fill_diagonal(near, False)
    got = _neighbours(e)
    assert sum(len(g) for g in got) > 0
    for k in range(len(e)):
        assert np.array_equal(got[k], np.flatnonzero(near[k]))


def test_van_der_corput_points_fill_the_unit_interval() -> None:
    pts = sorted(_van_der_corput(k) for k in range(1, 16))
    assert pts == [i / 16 for i in range(1, 16)]


def test_closer_than_agrees_with_the_exact_distance() -> None:
    rng = np.random.default_rng(11)
    e = _random_ellipses(rng, 60, 40.0)
    every = np.arange(len(e), dtype=np.intp)
    for _ in range(400):
        p = rng.uniform(-5, 45, 2)
        need = float(rng.uniform(0.0, 6.0))
        gap = float(ellipse_distance(np.repeat(p[None, :], len(e), axis=0), e, every).min())
        assert _closer_than(e, p, need) == (gap < need)
