"""World / vehicle files (validation messages) and the clearance measurements."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sitl_stub.clearance import ClearanceMonitor, signed_distance_ellipse, signed_distance_polygon
from sitl_stub.errors import ConfigError
from sitl_stub.profile import load_profile, profile_from_mapping
from sitl_stub.world import load_world, world_from_mapping

BASE: dict[str, Any] = {"bounds": [0, 0, 10, 10], "start": [1, 1], "goal": [9, 9]}


def test_world_units_and_defaults() -> None:
    w = world_from_mapping(
        {
            **BASE,
            "units": "km",
            "r_safe": 0.05,
            "obstacles": [{"center": [5, 5], "a": 1, "b": 0.5, "theta_deg": 90}],
            "unknown_obstacles": [{"polygon": [[2, 2], [3, 2], [3, 3]]}],
        }
    )
    assert w.start_m == (1000.0, 1000.0) and w.r_safe_m == 50.0
    ob = w.obstacles[0]
    assert (ob.a_m, ob.b_m, ob.theta_rad) == (1000.0, 500.0, pytest.approx(math.pi / 2))
    assert w.unknown_obstacles[0].vertices_m[1] == (3000.0, 2000.0)  # type: ignore[union-attr]
    assert (w.origin.lat_deg, w.origin.lon_deg, w.origin.alt_m) == (47.3977, 8.5456, 488.0)


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        ({"obstacle": []}, "obstacle: unknown key"),
        ({"units": "ft"}, "units: expected one of ['km', 'm'], got 'ft'"),
        ({"bounds": [0, 0, 10]}, "bounds: expected a list of 4 numbers"),
        ({"bounds": [10, 0, 0, 10]}, "xmin < xmax"),
        ({"r_safe": -1}, "r_safe: expected a number >= 0, got -1.0"),
        ({"start": "here"}, "start: expected [x, y], got 'here'"),
        ({"goal": [1, True]}, "goal[1]: expected a number, got True"),
        ({"origin": {"lat_deg": 95, "lon_deg": 8}}, "origin.lat_deg: expected a latitude"),
        ({"origin": {"lat_deg": 47}}, "origin.lon_deg: missing (required)"),
        (
            {"obstacles": [{"center": [5, 5], "a": 0, "b": 1}]},
            "obstacles[0].a: expected a semi-axis > 0",
        ),
        ({"obstacles": [{"center": [5, 5], "a": 1}]}, "obstacles[0].b: missing (required)"),
        (
            {"obstacles": [{"center": [5, 5], "a": 1, "b": 1, "tilt": 3}]},
            "obstacles[0].tilt: unknown key",
        ),
        (
            {"unknown_obstacles": [{"polygon": [[0, 0], [1, 1]]}]},
            "unknown_obstacles[0].polygon: expected",
        ),
        ({"obstacles": [{"polygon": [[0, 0], [1, 1], [2, 2]]}]}, "non-zero area"),
    ],
)
def test_world_errors_name_field_value_and_expectation(patch: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        world_from_mapping({**BASE, **patch})
    assert message in str(info.value)


def test_world_file_errors_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("bounds: [0, 0\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: not valid YAML"):
        load_world(bad)
    with pytest.raises(ConfigError, match=r"missing\.yaml: cannot read world file"):
        load_world(tmp_path / "missing.yaml")


def test_vehicle_profiles() -> None:
    repo = Path(__file__).resolve().parents[2]
    fw = load_profile(repo / "configs" / "vehicles" / "fixed_wing.yaml")
    mc = load_profile(repo / "configs" / "vehicles" / "multirotor.yaml")
    assert fw.is_fixed_wing and fw.min_turn_radius_m == 200.0 and fw.cruise_speed_mps == 20.0
    assert not mc.is_fixed_wing and mc.acceptance_radius_m == 5.0
    assert load_profile(None) == fw  # the default is the paper's fixed wing
    with pytest.raises(ConfigError, match="turn_radius_m: unknown key"):
        profile_from_mapping({"turn_radius_m": 3})
    with pytest.raises(ConfigError, match="type: expected fixed_wing or multirotor, got 'blimp'"):
        profile_from_mapping({"type": "blimp"})
    with pytest.raises(ConfigError, match="cruise_speed_mps: expected a value > 0, got 0"):
        profile_from_mapping({"cruise_speed_mps": 0})
    with pytest.raises(
        ConfigError, match="min_turn_radius_m: expected a value > 0 for a fixed wing"
    ):
        profile_from_mapping({"min_turn_radius_m": 0})


def _ellipse_reference(
    pts: np.ndarray, cx: float, cy: float, a: float, b: float, th: float
) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, 200_001)
    ex = cx + a * np.cos(t) * math.cos(th) - b * np.sin(t) * math.sin(th)
    ey = cy + a * np.cos(t) * math.sin(th) + b * np.sin(t) * math.cos(th)
    return np.array([np.min(np.hypot(ex - x, ey - y)) for x, y in pts])


@pytest.mark.parametrize(
    ("a", "b", "th"), [(300, 120, 0.5), (50, 500, -1.2), (1000, 999, 2.0), (800, 30, 0.0)]
)
def test_ellipse_signed_distance_matches_dense_sampling(a: float, b: float, th: float) -> None:
    rng = np.random.default_rng(7)
    pts = rng.uniform(-2.5, 2.5, size=(80, 2)) * max(a, b) + [100.0, -50.0]
    d = signed_distance_ellipse(pts, 100.0, -50.0, a, b, th)
    ref = _ellipse_reference(pts, 100.0, -50.0, a, b, th)
    assert np.abs(np.abs(d) - ref).max() < 0.05  # well under the 0.5 m requirement
    u = (pts[:, 0] - 100.0) * math.cos(th) + (pts[:, 1] + 50.0) * math.sin(th)
    v = (pts[:, 1] + 50.0) * math.cos(th) - (pts[:, 0] - 100.0) * math.sin(th)
    inside = (u / a) ** 2 + (v / b) ** 2 < 1.0
    assert np.array_equal(d < 0, inside)


def test_polygon_signed_distance_and_its_buffer() -> None:
    square = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])
    pts = np.array([[50.0, 50.0], [150.0, 50.0], [130.0, 140.0], [100.0, 100.0], [-5.0, 10.0]])
    d = signed_distance_polygon(pts, square)
    assert d == pytest.approx([-50.0, 50.0, 50.0, 0.0, 5.0])
    concave = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [50.0, 20.0], [0.0, 100.0]])
    assert signed_distance_polygon(np.array([[50.0, 60.0]]), concave)[0] > 0  # in the notch


def test_clearance_monitor_reports_per_obstacle_minimum_and_entries() -> None:
    world = world_from_mapping(
        {
            "bounds": [-1000, -1000, 1000, 1000],
            "r_safe": 50,
            "start": [-900, 0],
            "goal": [900, 0],
            "obstacles": [{"center": [0, 200], "a": 100, "b": 50}],
            "unknown_obstacles": [{"polygon": [[-20, -80], [20, -80], [20, -20], [-20, -20]]}],
        }
    )
    mon = ClearanceMonitor(world, batch=7)
    for i, x in enumerate(np.linspace(-900, 900, 181)):
        mon.add(float(i), float(x), 0.0)  # along y = 0
    known, unknown = mon.results()
    assert known.min_clearance_m == pytest.approx(150.0, abs=1e-6)  # 200 - b
    assert known.min_inflated_clearance_m == pytest.approx(100.0, abs=1e-6)  # 200 - (b + r_safe)
    assert known.min_clearance_at[1] == pytest.approx(0.0)
    assert not known.entered and not known.entered_inflated
    assert unknown.min_clearance_m == pytest.approx(20.0) and not unknown.entered
    assert unknown.min_inflated_clearance_m == pytest.approx(-30.0)  # inside the buffer
    assert unknown.entered_inflated and not unknown.known
