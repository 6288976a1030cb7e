"""The traffic truth of simulated flights: exact arcs and an exact closest approach."""

from __future__ import annotations

import itertools
import math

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


@pytest.mark.parametrize("turn_deg_s", [0.0, 3.0, -1.0])
def test_the_closest_approach_misses_nothing_between_steps(turn_deg_s: float) -> None:
    """A coarse track (10 s steps) against a fast aircraft: the exact minimum per step is
    the finely sampled one, never more."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 200.0, 10.0)
    track = np.column_stack((t, 10.0 * t + rng.normal(0, 5, len(t)), rng.normal(0, 50, len(t))))
    a = timed_aircraft(7, (1000.0, 0.0), 90.0, 100.0, relative_deg=95.0, speed_mps=90.0,
                       rel_alt_m=60.0, turn_deg_s=turn_deg_s)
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
