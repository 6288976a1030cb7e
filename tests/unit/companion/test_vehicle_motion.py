"""Turn rate from reports and poses dead-reckoned along the turn (companion.vehicle_motion)."""

from __future__ import annotations

import math

import pytest

from companion.vehicle_motion import TurnRate
from mission.motion import predicted_poses


def test_straight_flight_goes_on_along_its_course() -> None:
    poses = predicted_poses((100.0, 200.0), math.pi / 2, 20.0, 0.0, from_s=0.0, to_s=4.0)
    assert len(poses) == 5
    assert poses[0].position_m == pytest.approx((100.0, 200.0))
    assert poses[-1].position_m == pytest.approx((100.0, 280.0))
    assert all(p.course_rad == pytest.approx(math.pi / 2) for p in poses)


@pytest.mark.parametrize("rate_rps", [0.08, -0.08])
def test_a_steady_turn_stays_on_its_circle_and_closes_after_one_period(rate_rps: float) -> None:
    speed, course = 20.0, 0.3
    radius = speed / abs(rate_rps)
    period_s = math.tau / abs(rate_rps)
    poses = predicted_poses((0.0, 0.0), course, speed, rate_rps, from_s=0.0, to_s=period_s,
                            samples=9)
    # the centre is a radius to the left of the course for a left (positive) turn
    side = 1.0 if rate_rps > 0 else -1.0
    cx, cy = -side * radius * math.sin(course), side * radius * math.cos(course)
    for p in poses:
        assert math.dist(p.position_m, (cx, cy)) == pytest.approx(radius)
    assert poses[-1].position_m == pytest.approx((0.0, 0.0), abs=1e-6)
    quarter = poses[2]  # a quarter period: course turned by 90 degrees
    assert math.remainder(quarter.course_rad - course, math.tau) == pytest.approx(
        side * math.pi / 2)


def test_the_window_starts_later_than_the_report() -> None:
    poses = predicted_poses((0.0, 0.0), 0.0, 10.0, 0.0, from_s=2.0, to_s=6.0, samples=3)
    assert [p.position_m[0] for p in poses] == pytest.approx([20.0, 40.0, 60.0])


def test_the_turn_rate_comes_from_the_latest_two_reports_in_the_vehicles_order() -> None:
    tr = TurnRate(max_rate_rps=1.0)
    tr.add(10.0, 0.0)
    assert tr.rate_rps == 0.0
    tr.add(10.5, 0.05)
    assert tr.rate_rps == pytest.approx(0.1)
    tr.add(10.2, 3.0)  # an older report, reordered on the link: ignored
    assert tr.rate_rps == pytest.approx(0.1)
    tr.add(11.0, 0.05 - 0.1)  # now turning right
    assert tr.rate_rps == pytest.approx(-0.2)


def test_the_turn_rate_wraps_round_and_is_bounded() -> None:
    tr = TurnRate(max_rate_rps=0.2)
    tr.add(0.0, math.pi - 0.05)
    tr.add(1.0, -math.pi + 0.05)  # across +-pi: 0.1 rad to the left, not 6.18 to the right
    assert tr.rate_rps == pytest.approx(0.1)
    tr.add(2.0, -math.pi + 1.05)
    assert tr.rate_rps == pytest.approx(0.2)  # 1 rad/s reported, the airframe's bound kept


def test_a_gap_or_a_missing_course_forgets_the_rate() -> None:
    tr = TurnRate(max_rate_rps=1.0)
    tr.add(0.0, 0.0)
    tr.add(0.5, 0.1)
    assert tr.rate_rps != 0.0
    tr.add(5.0, 0.2)  # 4.5 s without a report: no rate from that pair
    assert tr.rate_rps == 0.0
    tr.add(5.5, 0.3)
    assert tr.rate_rps == pytest.approx(0.2)
    tr.add(6.0, None)
    assert tr.rate_rps == 0.0
