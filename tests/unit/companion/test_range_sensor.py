"""OBSTACLE_DISTANCE as the companion reads it (companion.range_sensor, issue 16.3): frames
and sectors, "nothing there" and "unknown", sweeps placed at the reported position of their
own time (waiting for it when they come first), and the checks made before a flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion import messages as m
from companion.frames import LocalFrame
from companion.range_sensor import (
    MAX_TURN_DEG,
    Pose,
    RangeSensor,
    RangeSensorError,
    check_sensor_range,
    scan_from_message,
)
from mission.range_map import RangeMapConfig


def frame() -> LocalFrame:
    from companion.upload_cmd import DEFAULT_ORIGIN

    return LocalFrame.from_origin(DEFAULT_ORIGIN)


def sweep(*, time_s: float = 0.0, distances: dict[int, int] | None = None, frame_id: int = 0,
          increment: int = 5, increment_f: float = 0.0, offset: float = 0.0,
          max_cm: int = 40_000) -> m.ObstacleDistance:
    d = [max_cm + 1] * 72
    for i, v in (distances or {}).items():
        d[i] = v
    return m.ObstacleDistance(time_usec=round(time_s * 1e6), sensor_type=0, distances=tuple(d),
                              increment=increment, min_distance=20, max_distance=max_cm,
                              increment_f=increment_f, angle_offset=offset, frame=frame_id)


def position(fr: LocalFrame, time_s: float, x_m: float, y_m: float,
             heading_deg: float | None) -> m.GlobalPositionInt:
    lat, lon = fr.to_latlon(x_m, y_m)
    return m.GlobalPositionInt(time_boot_ms=round(time_s * 1000), lat=round(lat * 1e7),
                               lon=round(lon * 1e7), alt=0, relative_alt=0, vx=0, vy=0, vz=0,
                               hdg=65535 if heading_deg is None else round(heading_deg * 100))


def test_north_aligned_sectors_go_clockwise_from_north() -> None:
    s = scan_from_message(sweep(distances={0: 10_000, 18: 5_000}), Pose(0.0, (0.0, 0.0), None))
    assert s is not None
    pts, r = s.points_m()
    assert np.allclose(pts, [[0.0, 100.0], [50.0, 0.0]], atol=1e-9) and list(r) == [100, 50]


def test_a_body_frame_sweep_turns_with_the_heading_and_waits_for_one() -> None:
    msg = sweep(distances={0: 10_000}, frame_id=12, offset=90.0)  # sector 0: the right wing
    s = scan_from_message(msg, Pose(0.0, (10.0, 0.0), 90.0))  # nose east: right is south
    assert s is not None
    assert np.allclose(s.points_m()[0], [[10.0, -100.0]], atol=1e-9)
    assert scan_from_message(msg, Pose(0.0, (0.0, 0.0), None)) is None


def test_increment_f_overrides_the_whole_degrees_and_unknown_is_no_return() -> None:
    msg = sweep(distances={1: 10_000, 2: 65535}, increment=5, increment_f=2.5)
    s = scan_from_message(msg, Pose(0.0, (0.0, 0.0), None))
    assert s is not None and s.sector_rad == pytest.approx(math.radians(2.5))
    pts, _ = s.points_m()
    assert len(pts) == 1
    assert math.degrees(math.atan2(pts[0][0], pts[0][1])) == pytest.approx(2.5)


@pytest.mark.parametrize(("msg", "field"), [
    (sweep(frame_id=8), "OBSTACLE_DISTANCE frame 8: expected 0 (GLOBAL), 1 (LOCAL_NED) or 12"),
    (sweep(increment=0), "OBSTACLE_DISTANCE increment 0 / increment_f 0.0"),
    (sweep(offset=math.inf), "OBSTACLE_DISTANCE angle_offset inf"),
])
def test_a_sweep_that_cannot_be_read_is_refused_naming_the_field(
        msg: m.ObstacleDistance, field: str) -> None:
    with pytest.raises(RangeSensorError, match=field.replace("(", r"\(").replace(")", r"\)")):
        scan_from_message(msg, Pose(0.0, (0.0, 0.0), 0.0))


def test_a_sensor_shorter_than_the_planners_range_is_refused_before_the_flight() -> None:
    with pytest.raises(RangeSensorError, match=r"max_distance 20000 cm \(200 m\) is under the "
                                               r"vehicle profile's sensor_range_m 300 m"):
        check_sensor_range(sweep(max_cm=20_000), 300.0)
    check_sensor_range(sweep(max_cm=40_000), 300.0)


def sensor() -> RangeSensor:
    return RangeSensor(frame(), range_m=300.0, config=RangeMapConfig(r_safe_m=10.0))


def test_a_sweep_is_placed_between_the_positions_around_its_time() -> None:
    """A sweep stamped 1.25 s, before the 1.3 s position arrives, waits for it; it is placed
    a quarter of the way from the 1.2 s position to the 1.3 s one."""
    rs, fr = sensor(), frame()
    placed: list[tuple[float, float]] = []
    rs.map.add = lambda scan: placed.append(scan.origin_m) or ()  # type: ignore[method-assign]
    rs.hear(position(fr, 1.2, 0.0, 0.0, 90.0))
    assert rs.hear(sweep(time_s=1.25, distances={0: 5000})) == ()
    assert placed == []  # waiting: no position after it yet
    rs.hear(position(fr, 1.3, 10.0, 0.0, 90.0))
    assert len(placed) == 1 and placed[0] == pytest.approx((5.0, 0.0), abs=0.05)
    assert rs.used == 1 and rs.dropped == 0


def test_a_sweep_far_from_every_position_is_dropped_not_guessed() -> None:
    rs, fr = sensor(), frame()
    rs.hear(position(fr, 10.0, 0.0, 0.0, 0.0))
    assert rs.hear(sweep(time_s=5.0, distances={0: 5000})) == ()
    assert rs.used == 0 and rs.dropped == 1


def test_a_body_frame_sweep_during_a_fast_turn_is_dropped() -> None:
    rs, fr = sensor(), frame()
    rs.hear(position(fr, 1.0, 0.0, 0.0, 10.0))
    rs.hear(position(fr, 1.1, 0.0, 0.0, 10.0 + MAX_TURN_DEG + 5.0))
    rs.hear(sweep(time_s=1.05, distances={0: 5000}, frame_id=12))
    assert rs.used == 0 and rs.dropped == 1
    rs.hear(position(fr, 1.2, 0.0, 0.0, 10.0 + MAX_TURN_DEG + 8.0))
    got = rs.hear(sweep(time_s=1.15, distances={0: 5000}, frame_id=12))
    assert [o.label for o in got] == ["range[0]"] and rs.used == 1


def test_obstacles_come_from_the_returns_and_a_bad_sweep_is_only_counted() -> None:
    rs, fr = sensor(), frame()
    rs.hear(position(fr, 0.0, 0.0, 0.0, 0.0))
    got = rs.hear(sweep(time_s=0.0, distances={k: 10_000 for k in (17, 18, 19)}))
    assert [o.label for o in got] == ["range[0]"]
    assert got[0].real.value(100.0, 0.0) < 1.0
    assert rs.hear(sweep(time_s=0.0, frame_id=8)) == () and rs.refused == 1
    assert rs.sense((0.0, 0.0)) == ()


def test_a_position_without_a_fix_places_no_sweep() -> None:
    """ArduPilot reports 0/0 until its warm-up has passed: not a place to put returns."""
    rs = sensor()
    rs.hear(m.GlobalPositionInt(time_boot_ms=1000, lat=0, lon=0, alt=0, relative_alt=0, vx=0,
                                vy=0, vz=0, hdg=0))
    assert rs.hear(sweep(time_s=1.0, distances={0: 5000})) == ()
    assert rs.used == 0 and rs.dropped == 1


def test_a_reordered_position_goes_in_its_place_and_a_reboot_starts_again() -> None:
    """A report overtaken on the link (1.1 s after 1.2 s) is kept in time order, not taken
    for a reboot; a clock 10 s behind is one, and the positions before it are forgotten."""
    rs, fr = sensor(), frame()
    rs.hear(position(fr, 1.0, 0.0, 0.0, 90.0))
    rs.hear(position(fr, 1.2, 20.0, 0.0, 90.0))
    rs.hear(position(fr, 1.1, 10.0, 0.0, 90.0))
    pose = rs.pose_at(1.15)
    assert pose is not None and pose.position_m == pytest.approx((15.0, 0.0), abs=0.05)
    rs.hear(position(fr, 0.5, 0.0, 50.0, 90.0))  # 0.7 s back: late, not a reboot
    assert rs.pose_at(1.15) is not None
    rs.hear(position(fr, 30.0, 0.0, 0.0, 90.0))
    rs.hear(position(fr, 20.0, 0.0, 0.0, 90.0))  # 10 s back: the vehicle rebooted
    assert rs.pose_at(1.15) is None and rs.pose_at(20.0) is not None
