"""Kinematics of sitl_stub.vehicle: turn radius, path following, multirotor stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl_stub.profile import DEFAULT_PROFILE, profile_from_mapping
from sitl_stub.vehicle import (
    Climb,
    FollowLeg,
    Guidance,
    HoldAt,
    Land,
    Orbit,
    VehicleParams,
    VehicleState,
    params_from_profile,
    step,
)

DT = 0.05
FW = params_from_profile(DEFAULT_PROFILE, ground_alt_m=0.0)  # 20 m/s, R_min 200 m
MC = params_from_profile(
    profile_from_mapping(
        {
            "type": "multirotor",
            "cruise_speed_mps": 10,
            "min_turn_radius_m": 0,
            "acceptance_radius_m": 5,
        }
    ),
    ground_alt_m=0.0,
)


def fly(
    state: VehicleState, guidance: Guidance, params: VehicleParams, seconds: float
) -> tuple[VehicleState, np.ndarray]:
    pts = [(state.x_m, state.y_m)]
    for _ in range(round(seconds / DT)):
        state = step(state, guidance, params, DT)
        pts.append((state.x_m, state.y_m))
    return state, np.asarray(pts)


def circumradius(pts: np.ndarray) -> np.ndarray:
    """Radius of the circle through each three consecutive points (inf when collinear)."""
    a, b, c = pts[:-2], pts[1:-1], pts[2:]
    ab = np.linalg.norm(b - a, axis=1)
    bc = np.linalg.norm(c - b, axis=1)
    ca = np.linalg.norm(a - c, axis=1)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    radius = np.full(len(cross), np.inf)
    curved = cross > 1e-9
    radius[curved] = ab[curved] * bc[curved] * ca[curved] / (2.0 * cross[curved])
    return radius


def cross_track(pts: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    ax, ay = a
    ux, uy = b[0] - ax, b[1] - ay
    n = math.hypot(ux, uy)
    return np.abs(ux / n * (pts[:, 1] - ay) - uy / n * (pts[:, 0] - ax))


def test_fixed_wing_turn_radius_is_respected_in_a_hard_reversal() -> None:
    # heading east, asked to follow a leg to the west: a maximum-rate turn
    s0 = VehicleState(0.0, 0.0, 100.0, 0.0, on_ground=False)
    _, pts = fly(s0, FollowLeg(0.0, 300.0, -5000.0, 300.0, 100.0), FW, 120.0)
    radius = circumradius(pts)
    assert radius.min() >= FW.min_turn_radius_m * 0.99
    assert radius.min() <= FW.min_turn_radius_m * 1.05  # it does turn as hard as allowed
    speeds = np.linalg.norm(np.diff(pts, axis=0), axis=1) / DT
    assert np.allclose(speeds, 20.0, rtol=1e-5)  # constant airspeed (chord vs arc)


@settings(max_examples=25, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi),
    offset=st.floats(-1500, 1500),
    leg_angle=st.floats(-math.pi, math.pi),
)
def test_fixed_wing_converges_to_any_leg_without_turning_tighter_than_r_min(
    heading: float, offset: float, leg_angle: float
) -> None:
    ux, uy = math.cos(leg_angle), math.sin(leg_angle)
    a = (-offset * uy, offset * ux)  # the leg passes `offset` to the side of the start
    b = (a[0] + 20000 * ux, a[1] + 20000 * uy)
    s0 = VehicleState(0.0, 0.0, 100.0, heading, on_ground=False)
    _, pts = fly(s0, FollowLeg(*a, *b, 100.0), FW, 400.0)
    assert circumradius(pts).min() >= FW.min_turn_radius_m * 0.99
    assert cross_track(pts[-400:], a, b).max() < 1.0  # on the leg after the last 20 s


def test_fixed_wing_l1_settles_quickly_and_overshoots_little() -> None:
    s0 = VehicleState(0.0, 300.0, 100.0, -math.pi / 2, on_ground=False)  # 300 m off, heading at it
    _, pts = fly(s0, FollowLeg(0.0, 0.0, 20000.0, 0.0, 100.0), FW, 200.0)
    xt = cross_track(pts, (0.0, 0.0), (20000.0, 0.0))
    overshoot = max(0.0, -pts[:, 1].min())
    assert overshoot < 10.0
    settled = np.argmax(xt < 1.0) * DT
    assert settled < 60.0  # about 3 L1 periods' worth of distance
    assert xt[round(60 / DT) :].max() < 1.0


def test_fixed_wing_orbit_converges_to_the_radius() -> None:
    for start in ((2000.0, 0.0), (10.0, 0.0)):
        s0 = VehicleState(*start, 100.0, 1.0, on_ground=False)
        _, pts = fly(s0, Orbit(0.0, 0.0, 300.0, 100.0, clockwise=True), FW, 400.0)
        r = np.linalg.norm(pts[-1000:], axis=1)
        assert np.abs(r - 300.0).max() < 2.0
        assert circumradius(pts).min() >= FW.min_turn_radius_m * 0.99
    # an orbit tighter than the airframe can fly is flown at the loiter radius (1.25 R_min)
    s0 = VehicleState(0.0, 250.0, 100.0, math.pi, on_ground=False)
    _, pts = fly(s0, HoldAt(0.0, 0.0, 100.0), FW, 300.0)
    assert np.abs(np.linalg.norm(pts[-1000:], axis=1) - 250.0).max() < 2.0


def test_fixed_wing_climb_rate_limit_and_takeoff() -> None:
    s = VehicleState(0.0, 0.0, 0.0, 0.0, on_ground=True)
    s, _ = fly(s, Climb(100.0), FW, 10.0)
    assert not s.on_ground
    assert s.alt_m == pytest.approx(50.0, abs=0.5)  # 5 m/s
    assert s.y_m == pytest.approx(0.0) and s.x_m == pytest.approx(200.0, rel=0.01)  # straight


def test_fixed_wing_lands_and_stops() -> None:
    s = VehicleState(-3000.0, 0.0, 100.0, 0.0, on_ground=False)
    for _ in range(round(400 / DT)):
        s = step(s, Land(-3000.0, 0.0, 0.0, 0.0), FW, DT)
        if s.on_ground:
            break
    assert s.on_ground and s.alt_m == 0.0 and s.ground_speed_m_s == 0.0
    assert abs(s.y_m) < 1.0 and -200.0 < s.x_m < 300.0  # near the touchdown point


def test_multirotor_stops_at_the_end_of_a_leg_within_limits() -> None:
    s0 = VehicleState(0.0, 0.0, 30.0, 0.0, on_ground=False)
    states = [s0]
    s = s0
    for _ in range(round(80 / DT)):
        s = step(s, FollowLeg(0.0, 0.0, 300.0, 40.0, 30.0), MC, DT)
        states.append(s)
    v = np.array([(q.ve_m_s, q.vn_m_s) for q in states])
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() <= 10.0 + 1e-9
    accel = np.linalg.norm(np.diff(v, axis=0), axis=1) / DT
    assert accel.max() <= MC.accel_m_s2 + 1e-6
    assert math.hypot(s.x_m - 300.0, s.y_m - 40.0) < 0.5
    assert s.ground_speed_m_s < 0.2  # stopped at the waypoint
    pts = np.array([(q.x_m, q.y_m) for q in states])
    assert cross_track(pts, (0.0, 0.0), (300.0, 40.0)).max() < 1.0  # straight along the leg


def test_multirotor_takes_off_vertically_and_lands() -> None:
    s = VehicleState(5.0, 5.0, 0.0, 0.0, on_ground=True)
    s, _ = fly(s, Climb(20.0), MC, 20.0)
    assert s.alt_m == pytest.approx(20.0, abs=0.2) and (s.x_m, s.y_m) == (5.0, 5.0)
    s, _ = fly(s, Land(5.0, 5.0, 5.0, 5.0), MC, 40.0)
    assert s.on_ground and s.alt_m == 0.0


def test_steps_are_deterministic() -> None:
    s0 = VehicleState(0.0, 300.0, 80.0, 2.0, on_ground=False)
    g = FollowLeg(0.0, 0.0, 5000.0, 2000.0, 120.0)
    a, _ = fly(s0, g, FW, 50.0)
    b, _ = fly(s0, g, FW, 50.0)
    assert a == b
