"""``companion plan``: report, route.json, plot, exit status and one-line errors."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from companion.cli import main

ROOT = Path(__file__).resolve().parents[3]
WORLDS = ROOT / "configs" / "worlds"
VEHICLES = ROOT / "configs" / "vehicles"

FIXED_WING: dict[str, Any] = yaml.safe_load((VEHICLES / "fixed_wing.yaml").read_text())

GOOD: dict[str, Any] = {
    "name": "t",
    "bounds": [0, 0, 3000, 2000],
    "r_safe": 50,
    "start": [200, 1000],
    "goal": [2800, 1000],
    "obstacles": [{"center": [1500, 1000], "a": 400, "b": 250, "theta_deg": 20}],
}


def _write(tmp_path: Path, data: Any, name: str = "world.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
    return p


def test_plan_default_world_writes_json_and_plot(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "route.json", tmp_path / "route.png"
    rc = main(["plan", str(WORLDS / "default.yaml"), "--out", str(out), "--plot", str(png)])
    text = capsys.readouterr().out
    assert rc == 0
    for needle in ("planner: setg-tg", "waypoints (m):", "length:", "smoothed:",
                   "min clearance to the inflated outlines", "min_turn_radius_m", "plan time:",
                   "status: ok"):
        assert needle in text
    doc = json.loads(out.read_text())  # strict JSON (no NaN / Infinity)
    for key in ("status", "planner", "units", "waypoints", "length", "smoothed",
                "smoothed_length", "min_clearance", "checks", "plan_time_ms", "raw_length",
                "geodetic"):
        assert key in doc
    assert doc["status"] == "ok" and doc["units"] == "m" and doc["planner"] == "setg-tg"
    world = yaml.safe_load((WORLDS / "default.yaml").read_text())
    assert doc["waypoints"][0] == world["start"] and doc["waypoints"][-1] == world["goal"]
    assert doc["smoothed"][0] == world["start"] and doc["smoothed"][-1] == world["goal"]
    assert doc["min_clearance"] >= 0.0 and doc["plan_time_ms"] > 0.0
    assert {c["name"] for c in doc["checks"]} >= {"route_length_m", "min_leg_m",
                                                   "min_turn_radius_m", "min_clearance_m",
                                                   "eq2_min_value"}
    assert all(set(c) >= {"name", "value", "limit", "ok"} and c["ok"] for c in doc["checks"])
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(doc["waypoints"]))
    assert doc["length"] == pytest.approx(length)
    geo = doc["geodetic"]
    assert len(geo["waypoints"]) == len(doc["waypoints"])
    assert geo["waypoints"][0][0] == pytest.approx(47.3977, abs=0.05)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_km_world_reports_in_km(tmp_path: Path) -> None:
    out = tmp_path / "route.json"
    rc = main(["plan", str(WORLDS / "dense.yaml"), "--planner", "optimal", "--spacing", "50",
               "--out", str(out)])
    doc = json.loads(out.read_text())
    assert rc == 0 and doc["units"] == "km" and doc["planner"] == "optimal"
    assert doc["waypoints"][0] == [3.333, 3.333]
    assert doc["spacing_m"] == 50.0
    steps = [math.dist(a, b) for a, b in itertools.pairwise(doc["smoothed"])]
    assert max(steps) <= 0.050 + 1e-6
    assert "geodetic" not in doc


def test_subprocess_run_with_vehicle_and_shorten(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    proc = subprocess.run(
        [sys.executable, "-m", "companion", "plan", str(WORLDS / "polygons.yaml"),
         "--vehicle", str(VEHICLES / "multirotor.yaml"), "--shorten", "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "status: ok" in proc.stdout and "min turn radius 0 m" in proc.stdout
    assert json.loads(out.read_text())["status"] == "ok"


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({k: v for k, v in GOOD.items() if k != "goal"}, "goal: missing (required)"),
        ({**GOOD, "colour": "red"}, "unknown key 'colour'"),
        ({**GOOD, "r_safe": "ten"}, "r_safe: expected a number, got 'ten'"),
        ("bounds: [0, 0, 3000, 2000]\nstart: [200, 1000]\ngoal: [2800, 1000]\n"
         "obstacles:\n  - {center: [1500, .nan], a: 400, b: 250}\n",
         "obstacles[0].center[1]: expected a finite number, got nan"),
        ({**GOOD, "obstacles": [{"center": [1500, 1000], "a": 0, "b": 250}]},
         "obstacles[0].a: expected a semi-axis > 0"),
        ({**GOOD, "r_safe": -5}, "r_safe: expected a margin >= 0, got -5"),
        ({**GOOD, "start": [-10, 1000]}, "start: [-10, 1000] is outside the bounds"),
        ({**GOOD, "goal": [1500, 1000]}, "goal: [1500, 1000] is inside the inflated obstacle "
                                         "obstacles[0]"),
        ({**GOOD, "obstacles": [{"polygon": [[0, 0], [1, 1], [2, 2]]}]},
         "obstacles[0].polygon: polygon is degenerate"),
        ("bounds: [0, 0\n", "not valid YAML"),
    ],
)
def test_bad_world_files_exit_2_with_one_line(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str],
                                              data: Any, field: str) -> None:
    path = _write(tmp_path, data)
    rc = main(["plan", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("companion plan: error: ")
    assert str(path) in err and field in err
    assert "Traceback" not in err


def test_missing_file_and_bad_options_exit_2(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    world = _write(tmp_path, GOOD)
    assert main(["plan", str(world), "--spacing", "0"]) == 2
    assert "--spacing: expected a distance > 0 m, got 0.0" in capsys.readouterr().err
    vehicle = _write(tmp_path, {**FIXED_WING, "min_turn_radius_m": -1}, "v.yaml")
    assert main(["plan", str(world), "--vehicle", str(vehicle)]) == 2
    assert "min_turn_radius_m: expected a value >= 0, got -1" in capsys.readouterr().err


def test_no_path_exits_3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ring = [{"center": [5000 + 1500 * math.cos(2 * math.pi * i / 16),
                        5000 + 1500 * math.sin(2 * math.pi * i / 16)], "a": 500, "b": 500}
            for i in range(16)]
    world = _write(tmp_path, {"bounds": [0, 0, 10000, 10000], "r_safe": 20,
                              "start": [1000, 1000], "goal": [5000, 5000], "obstacles": ring})
    out = tmp_path / "route.json"
    rc = main(["plan", str(world), "--out", str(out), "--plot", str(tmp_path / "p.png")])
    captured = capsys.readouterr()
    assert rc == 3
    assert captured.err.startswith("companion plan: no path: ")
    doc = json.loads(out.read_text())
    assert doc["status"] == "no_path" and doc["smoothed"] is None and doc["waypoints"] == []


def test_failed_constraint_exits_4(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = _write(tmp_path, GOOD)
    vehicle = _write(tmp_path, {**FIXED_WING, "max_range_m": 1000, "min_leg_m": 5000}, "v.yaml")
    out = tmp_path / "route.json"
    rc = main(["plan", str(world), "--vehicle", str(vehicle), "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 4
    assert captured.err.startswith("companion plan: check failed: ")
    assert "route_length_m" in captured.err and "min_leg_m" in captured.err
    assert "FAIL" in captured.out and "status: failed" in captured.out
    doc = json.loads(out.read_text())
    failed = {c["name"] for c in doc["checks"] if not c["ok"]}
    assert failed == {"route_length_m", "smoothed_length_m", "min_leg_m"}
    # Collision-free, so the verified curve is still in the file, with the failed status.
    assert doc["status"] == "failed" and doc["smoothed"] is not None


def test_the_report_says_where_a_short_leg_is_left() -> None:
    from dataclasses import replace

    from companion.plan_cmd import format_report
    from mission.pipeline import plan_and_check
    from mission.short_legs import ShortLeg
    from mission.vehicle import DEFAULT_VEHICLE
    from mission.world import world_from_mapping

    world = world_from_mapping(GOOD)
    report = plan_and_check(world)
    leg = ShortLeg(1, 42.0, (1000.0, 700.0), (1040.0, 712.0), (0, 0))
    text = format_report(replace(report, plan=replace(report.plan, short_legs=(leg,))), world,
                         DEFAULT_VEHICLE, planner_time_ms=1.0, check_time_ms=1.0)
    assert ("legs under 100 m (max(min_leg_m, 2 x acceptance_radius_m)) that the geometry "
            "leaves:\n  leg 1 (waypoint 1 -> 2) is 42.0 m, from (1000, 700) to (1040, 712) m, "
            "next to obstacles[0]") in text
    assert "legs under" not in format_report(report, world, DEFAULT_VEHICLE,
                                             planner_time_ms=1.0, check_time_ms=1.0)
