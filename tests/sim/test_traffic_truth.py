"""The traffic truth of simulated flights: exact arcs (for all time or a window of it) and
an exact closest approach."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from tests.sim.traffic import Aircraft, closest_approach, route_point, timed_aircraft


def _brute(a: Aircraft, track: np.ndarray, n: int = 2000) -> float:
    """Min distance sampled finely along every step (the vehicle linear in between)."""
    best = math.inf
    for (t0, x0, y0), (t1, x1, y1) in itertools.pairwise(track):
        f = np.linspace(0.0, 1.0, n)
        t = t0 + f * (t1 - t0)
        own = np.column_stack((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
        best = min(best, float(np.hypot(*(own - a.positions_at(t)).T).min()))
    return best


def test_a_turn_is_an_exact_arc_at_constant_speed() -> None:
    a = Aircraft(1, (100.0, -50.0), 10.0, 45.0, 80.0, 0.0, turn_deg_s=-2.5)
    t = np.linspace(10.0, 200.0, 400)
    p = a.positions_at(t)
    r = 80.0 / math.radians(2.5)  # a left turn: centre 90 deg left of the course
    c = (100.0 + r * math.cos(math.radians(135.0)), -50.0 + r * math.sin(math.radians(135.0)))
    assert np.allclose(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]), r, atol=1e-6)
    step = np.hypot(*np.diff(p, axis=0).T) / np.diff(t)
    assert np.allclose(step, 80.0, rtol=1e-3)
    assert a.velocity_at(10.0) == pytest.approx((80.0 / math.sqrt(2), 80.0 / math.sqrt(2)))


def _integrated(a: Aircraft, t_end: float, h: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Times from ``a.t0_s`` to ``t_end`` (either way) by ``h`` and the positions there,
    integrated from ``a.start_m`` over ``a.velocity_at`` (trapezoids: exact on the straight
    pieces, O(h^2) on the arc)."""
    n = round(abs(t_end - a.t0_s) / h)
    t = np.linspace(a.t0_s, t_end, n + 1)
    v = np.array([a.velocity_at(float(x)) for x in t])
    steps = 0.5 * (v[1:] + v[:-1]) * np.diff(t)[:, None]
    return t, np.asarray(a.start_m) + np.vstack(([0.0, 0.0], np.cumsum(steps, axis=0)))


#: turn windows (flight clock) about t0 = 50 s: before it, around it, after it, open-ended
WINDOWS = [(-40.0, 10.0), (30.0, 80.0), (70.0, 120.0), (-math.inf, 65.0), (35.0, math.inf),
           (50.0, 50.0)]


def _turner(window: tuple[float, float], turn_deg_s: float = 2.5) -> Aircraft:
    return Aircraft(2, (300.0, -200.0), 50.0, 60.0, 70.0, 40.0, turn_deg_s=turn_deg_s,
                    turn_from_s=window[0], turn_until_s=window[1])


@pytest.mark.parametrize("window", WINDOWS)
@pytest.mark.parametrize("turn_deg_s", [2.5, -3.0])
def test_a_windowed_turn_is_the_integral_of_its_velocity(window: tuple[float, float],
                                                          turn_deg_s: float) -> None:
    """Positions from t0 forwards and backwards (before t0 too) are the velocity integrated
    in 1 ms steps, and the velocity is the positions' derivative (central differences)."""
    a = _turner(window, turn_deg_s)
    for t_end in (150.0, -20.0):
        t, p = _integrated(a, t_end)
        assert np.abs(a.positions_at(t[::500]) - p[::500]).max() < 1e-5
    h = 1e-3
    for x in (-15.0, 0.0, 20.0, 45.0, 50.0, 60.0, 75.0, 100.0, 140.0):
        fd = (a.positions_at(np.array([x + h])) - a.positions_at(np.array([x - h])))[0] / (2 * h)
        assert a.velocity_at(x) == pytest.approx(tuple(fd), abs=1e-6)
        assert math.hypot(*a.velocity_at(x)) == pytest.approx(70.0)


def _course(a: Aircraft, t_s: float) -> float:
    """The compass course (deg) of ``a``'s velocity at ``t_s``."""
    ve, vn = a.velocity_at(t_s)
    return (90.0 - math.degrees(math.atan2(vn, ve))) % 360.0


@pytest.mark.parametrize("window", [w for w in WINDOWS if w[0] < w[1]])
def test_a_windowed_turn_is_continuous_and_straight_outside(window: tuple[float, float]) -> None:
    a = _turner(window)
    for edge in (e for e in window if math.isfinite(e)):
        p = a.positions_at(np.array([edge - 1e-9, edge, edge + 1e-9]))
        assert np.abs(np.diff(p, axis=0)).max() < 1e-6
        v = np.array([a.velocity_at(edge - 1e-9), a.velocity_at(edge + 1e-9)])
        assert np.abs(v[1] - v[0]).max() < 1e-6
    lo, hi = window
    for ends, edge in (((lo - 200.0, lo - 1.0), lo), ((hi + 1.0, hi + 200.0), hi)):
        if not math.isfinite(edge):
            continue
        t = np.linspace(*ends, 50)
        p, pe = a.positions_at(t), a.position_at(edge)
        ve = np.array(a.velocity_at(edge))
        # on the straight line through the edge, at the speed and course there
        assert np.allclose(p, np.asarray(pe) + (t - edge)[:, None] * ve, atol=1e-6)
        assert all(a.velocity_at(float(x)) == pytest.approx(tuple(ve)) for x in t)
    # the course at t0 is course_deg, and the window turned it by the rate times its length
    assert _course(a, 50.0) == pytest.approx(60.0)
    if math.isfinite(lo) and math.isfinite(hi):
        turned = (_course(a, hi + 5.0) - _course(a, lo - 5.0)) % 360.0
        assert turned == pytest.approx((2.5 * (hi - lo)) % 360.0)


def test_a_window_covering_every_time_is_the_constant_turn() -> None:
    t = np.linspace(-100.0, 300.0, 200)
    a = _turner((-math.inf, math.inf))
    assert np.allclose(_turner((-101.0, 301.0)).positions_at(t), a.positions_at(t),
                       rtol=0.0, atol=1e-8)
    assert _turner((-101.0, 301.0)).velocity_at(7.0) == pytest.approx(a.velocity_at(7.0))
    # an empty window, even an infinite one, never turns
    for w in ((50.0, 50.0), (math.inf, math.inf), (-math.inf, -math.inf)):
        s = _turner(w).positions_at(t)
        assert np.allclose(s, _turner(w, 0.0).positions_at(t), rtol=0.0, atol=1e-9)


@pytest.mark.parametrize(("window", "message"), [
    ((10.0, 5.0), r"turn_until_s must be >= turn_from_s=10\.0, got 5\.0"),
    ((math.inf, -math.inf), r"turn_until_s must be >= turn_from_s=inf, got -inf"),
    ((math.nan, 5.0), r"turn_from_s must be a number or \+-inf \(flight clock\), got nan"),
    ((0.0, math.nan), r"turn_until_s must be a number or \+-inf \(flight clock\), got nan"),
])
def test_a_bad_turn_window_is_refused(window: tuple[float, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _turner(window)


@pytest.mark.parametrize(("turn_deg_s", "window"), [
    (0.0, None), (3.0, None), (-1.0, None),
    (3.0, (80.0, 110.0)), (-2.0, (20.0, 60.0)), (3.5, (105.0, 150.0)), (-3.0, (-math.inf, 95.0)),
])
def test_the_closest_approach_misses_nothing_between_steps(
        turn_deg_s: float, window: tuple[float, float] | None) -> None:
    """A coarse track (10 s steps) against a fast aircraft, turning for all time or only in
    a window (before, around, after the meeting): the exact minimum per step is the finely
    sampled one, never more."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 200.0, 10.0)
    track = np.column_stack((t, 10.0 * t + rng.normal(0, 5, len(t)), rng.normal(0, 50, len(t))))
    a = timed_aircraft(7, (1000.0, 0.0), 90.0, 100.0, relative_deg=95.0, speed_mps=90.0,
                       rel_alt_m=60.0, turn_deg_s=turn_deg_s)
    if window is not None:
        a = replace(a, turn_from_s=window[0], turn_until_s=window[1])
    got = closest_approach(a, track, own_rel_alt_m=40.0)
    assert got.vertical_m == 20.0
    assert got.min_m == pytest.approx(_brute(a, track), abs=0.02)


def test_a_straight_crossing_is_found_mid_step() -> None:
    track = np.array([[0.0, 0.0, 0.0], [100.0, 1000.0, 0.0]])
    a = Aircraft(9, (500.0, -300.0), 50.0, 0.0, 30.0, 40.0)  # north, across y = 0 at t 60
    got = closest_approach(a, track, own_rel_alt_m=40.0)
    # own (10 t, 0), traffic (500, -300 + 30 (t - 50)): |d|^2 = (10 t - 500)^2 +
    # (30 t - 1800)^2, least at t = (5000 + 54000) / 1000 = 59 s, where d = (90, 30)
    assert got.t_s == pytest.approx(59.0)
    assert got.min_m == pytest.approx(30.0 * math.sqrt(10.0))
    assert got.own_m == pytest.approx((590.0, 0.0))


def test_route_point_and_transmit_window() -> None:
    p, course, along = route_point(np.array([[0.0, 0.0], [0.0, 300.0]]), 0.5)
    assert p == (0.0, 150.0) and course == 0.0 and along == 150.0
    a = timed_aircraft(3, p, course, 20.0, relative_deg=90.0, speed_mps=40.0, rel_alt_m=0.0,
                       heard_before_s=30.0, silent_after_s=25.0)
    assert [a.transmits(t) for t in (-11.0, -10.0, 25.0, 25.5)] == [False, True, True, False]
    with pytest.raises(ValueError, match=r"silent_after_s must be >= appear_s=-10\.0, got -20"):
        timed_aircraft(3, p, course, 20.0, relative_deg=0.0, speed_mps=1.0, rel_alt_m=0.0,
                       heard_before_s=30.0, silent_after_s=-20.0)
