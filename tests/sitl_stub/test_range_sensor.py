"""The stub's range sensor (issue 16.4): rays against the ground truth, OBSTACLE_DISTANCE on
the wire (units, frames, field of view, "nothing there"), and its command-line checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mission.geometry import Ellipse
from sitl_stub.range_sensor import SECTORS, RangeSensorConfig, RangeSensorSim
from sitl_stub.world import EllipseObstacle, PolygonObstacle
from tests.range_rays import ray_ranges
from tests.sitl_stub.conftest import WORLD, StubFactory, write_world
from tests.sitl_stub.test_cli import run_stub

E1 = EllipseObstacle("obstacles[0]", 120.0, 30.0, 40.0, 20.0, 0.5)
E2 = EllipseObstacle("unknown_obstacles[0]", -80.0, -90.0, 25.0, 25.0, 0.0)
TRUTH = [Ellipse(o.center_x_m, o.center_y_m, o.a_m, o.b_m, o.theta_rad) for o in (E1, E2)]


def sectors_ccw(sim: RangeSensorSim, heading_rad: float, body: bool) -> np.ndarray:
    """Each sector's bearing, CCW from east, as a receiver reads the message."""
    inc = sim.config.fov_deg / SECTORS
    zero_deg = (90.0 - math.degrees(heading_rad)) if body else 0.0
    cw = zero_deg + sim.angle_offset_deg(heading_rad) + inc * np.arange(SECTORS)
    return np.radians(90.0 - cw)


@pytest.mark.parametrize("body", [False, True])
@pytest.mark.parametrize("fov_deg", [360.0, 120.0])
def test_the_rays_meet_the_outlines_where_the_quadratic_says(body: bool, fov_deg: float) -> None:
    sim = RangeSensorSim(RangeSensorConfig(range_m=300.0, fov_deg=fov_deg, noise_m=0.0,
                                           body_frame=body), (E1, E2))
    for heading in (0.3, 2.0, -2.2):
        got = sim.ranges_m(10.0, -5.0, heading)
        want = ray_ranges(TRUTH, (10.0, -5.0), sectors_ccw(sim, heading, body), 1e9)
        assert np.allclose(np.where(np.isfinite(got), got, np.nan), want, equal_nan=True,
                           atol=1e-6)
    assert np.isfinite(sim.ranges_m(10.0, -5.0, 0.3)).any()


def test_a_polygon_is_met_on_its_edges() -> None:
    square = PolygonObstacle("obstacles[0]", ((50.0, -10.0), (70.0, -10.0), (70.0, 10.0),
                                              (50.0, 10.0)))
    sim = RangeSensorSim(RangeSensorConfig(range_m=300.0, noise_m=0.0), (square,))
    r = sim.ranges_m(0.0, 0.0, 0.0)
    assert r[18] == pytest.approx(50.0)  # sector 18: 90 deg clockwise from north = east
    assert np.isinf(r[0]) and np.isinf(r[36])


def test_the_message_is_in_cm_with_nothing_there_as_max_plus_one() -> None:
    sim = RangeSensorSim(RangeSensorConfig(range_m=100.0, noise_m=0.0), (E1,))
    msg = sim.message(12.5, 0.0, 0.0, 0.0)
    assert msg.time_usec == 12_500_000 and msg.frame == 0 and msg.increment == 5
    assert msg.max_distance == 10_000 and msg.min_distance == 20
    d = np.array(msg.distances)
    true = sim.ranges_m(0.0, 0.0, 0.0)
    within = true <= 100.0
    assert within.any() and (~within).any()
    assert np.allclose(d[within], np.round(true[within] * 100))
    assert (d[~within] == 10_001).all()


def test_noise_is_seeded_and_of_the_asked_size() -> None:
    ring = (EllipseObstacle("o", 300.0, 0.0, 100.0, 100.0, 0.0),)
    a, b = (RangeSensorSim(RangeSensorConfig(range_m=600.0, noise_m=2.0, seed=7), ring)
            for _ in range(2))
    true = a.ranges_m(0.0, 0.0, 0.0)
    hit = np.isfinite(true)
    errs: list[float] = []
    for _ in range(50):
        ma, mb = a.message(0.0, 0.0, 0.0, 0.0), b.message(0.0, 0.0, 0.0, 0.0)
        assert ma.distances == mb.distances
        errs += list(np.array(ma.distances)[hit] / 100.0 - true[hit])
    assert 1.6 < float(np.std(errs)) < 2.4 and abs(float(np.mean(errs))) < 0.3


def test_the_stub_sends_obstacle_distance_only_when_asked(stub_factory: StubFactory) -> None:
    world = {**WORLD, "unknown_obstacles": [{"center": [400, 0], "a": 100, "b": 100}]}
    stub = stub_factory("px4", world=world, extra_args=["--range-sensor-m", "500"])
    msg = stub.gcs.recv("OBSTACLE_DISTANCE", 10.0)
    assert msg is not None, stub.log()
    assert msg.max_distance == 50_000 and len(msg.distances) == 72
    assert any(d <= 50_000 for d in msg.distances)  # it sees the unknown obstacle
    plain = stub_factory("px4", world=world)
    assert plain.gcs.recv("OBSTACLE_DISTANCE", 2.0) is None


@pytest.mark.parametrize(("args", "message"), [
    (["--range-sensor-m", "700"], "--range-sensor-m: expected a range in (0, 655.34] m"),
    (["--range-sensor-m", "300", "--range-sensor-fov-deg", "0"],
     "--range-sensor-fov-deg: expected (0, 360] degrees, got 0.0"),
    (["--range-sensor-m", "300", "--range-noise-m", "-1"],
     "--range-noise-m: expected a number >= 0, got -1.0"),
])
def test_a_bad_range_sensor_option_exits_2_naming_it(tmp_path: Path, args: list[str],
                                                     message: str) -> None:
    out = run_stub("--world", str(write_world(tmp_path / "w.yaml")), *args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr
