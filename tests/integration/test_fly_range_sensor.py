"""``companion fly --sensor range`` against the SITL stub's range sensor (issue 16.3-16.4):
the world's unknown obstacles are never read by the companion; it sees them only through
OBSTACLE_DISTANCE sweeps, fits them, and flies round them. Passed only when the stub's own
ground truth says the track kept clear of every real obstacle and reached the goal."""

from __future__ import annotations

import asyncio
import json
import math
import signal
from pathlib import Path
from typing import Any

import pytest

from mission.geometry import Ellipse
from tests.integration.conftest import REPO, free_udp_port, run_companion
from tests.integration.test_fly_sitl import Starter, processes  # noqa: F401  (the fixture)

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(120)]

VEHICLE = REPO / "configs" / "vehicles" / "multirotor.yaml"  # R = 300 m, l = 200 m
WORLD = REPO / "configs" / "worlds" / "real_copter_unknown.yaml"
FLY_TIMEOUT_S = 80.0


async def fly(start: Starter, tmp: Path, flavour: str, *, sensor_m: str | None,
              extra: tuple[str, ...] = (), frame: str = "north"
              ) -> tuple[int, str, dict[str, Any], Path]:
    port = free_udp_port()
    report = tmp / f"stub-{flavour}.json"
    stub_args = ["--range-sensor-m", sensor_m, "--range-frame", frame] if sensor_m else []
    stub = await start("-m", "sitl_stub", "--world", str(WORLD), "--vehicle", str(VEHICLE),
                       "--connect", f"udpout:127.0.0.1:{port}", "--flavour", flavour,
                       "--speedup", "20", "--report", str(report), "--report-period-s", "0",
                       "--log-level", "WARNING", *stub_args)
    track = tmp / f"fly-{flavour}.json"
    proc = await start("-m", "companion", "fly", str(WORLD), "--connect",
                       f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--sensor", "range",
                       "--track", str(track), "--timeout", str(FLY_TIMEOUT_S), "--quiet",
                       *extra, stdout=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(proc.communicate(), FLY_TIMEOUT_S + 20.0)
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.communicate(), 10.0)
    assert proc.returncode is not None
    return proc.returncode, out.decode() + err.decode(), json.loads(report.read_text()), track


@pytest.mark.parametrize(("flavour", "frame"), [("px4", "north"), ("ardupilot", "north"),
                                               ("ardupilot", "body")])
async def test_a_world_unknown_to_the_companion_is_flown_on_range_returns(
        processes: Starter, tmp_path: Path, flavour: str, frame: str) -> None:  # noqa: F811
    """North-aligned sweeps, and body-frame ones the companion turns by the heading."""
    rc, text, stub, track = await fly(processes, tmp_path, flavour, sensor_m="400",
                                      frame=frame)
    assert "0 known and 0 unknown obstacles" in text  # the world's unknown ones were not read
    assert rc == 0, text
    assert stub["internal_errors"] == 0 and stub["goal"]["reached"], text
    clr = stub["clearance"]
    entered = [o["label"] for o in clr["unknown_obstacles"] if o["entered"]]
    assert not clr["entered_obstacle"] and not entered, f"entered {entered}\n{text}"
    report = json.loads(track.read_text())
    assert report["reached_goal"] and report["entered"] == []
    assert report["sensed"] and all(s.startswith("range[") for s in report["sensed"])
    assert report["never_sensed"] == []
    # every real obstacle the track passed within the sensor's range of was fitted: its
    # centre lies inside one of the ellipses fitted to the returns
    fits = [Ellipse(e["center_m"][0], e["center_m"][1], e["a_m"], e["b_m"],
                    math.radians(e["theta_deg"]))
            for e in report["sensed_ellipses"]]
    world_unknown = [(200, 15), (400, -30), (600, 35), (450, 130)]
    for cx, cy in world_unknown:
        assert any(f.value(cx, cy) < 1.0 for f in fits), (cx, cy)
    print(f"\n[{flavour}, {frame}] range sensor: {len(fits)} fits; real clearance "
          f"{clr['min_clearance_m']:.1f} m, inflated {clr['min_inflated_clearance_m']:.1f} m")


async def test_a_range_sensor_shorter_than_the_profiles_range_stops_before_any_upload(
        processes: Starter, tmp_path: Path) -> None:  # noqa: F811
    rc, text, stub, _track = await fly(processes, tmp_path, "px4", sensor_m="200")
    assert rc == 2, text
    assert ("OBSTACLE_DISTANCE max_distance 20000 cm (200 m) is under the vehicle profile's "
            "sensor_range_m 300 m") in text
    assert "Traceback" not in text
    assert stub["mission"]["count"] == 0 and stub["distance_flown_m"] == 0.0


async def test_no_range_sensor_on_the_vehicle_is_a_clear_timeout(
        processes: Starter, tmp_path: Path) -> None:  # noqa: F811
    rc, text, stub, _track = await fly(processes, tmp_path, "px4", sensor_m=None,
                                       extra=("--ready-timeout", "4"))
    assert rc == 5, text
    assert "OBSTACLE_DISTANCE from the range sensor (--sensor range)" in text
    assert stub["mission"]["count"] == 0


@pytest.mark.parametrize("pad", ["0", "-3", "nan"])
async def test_a_bad_range_pad_fails_before_connecting(pad: str) -> None:
    rc, _out, err = await run_companion("fly", str(WORLD), "--sensor", "range",
                                        "--range-pad-m", pad, "--connect",
                                        "udpin:127.0.0.1:9", timeout_s=20.0)
    assert rc == 2, err
    assert f"--range-pad-m: expected a number of metres > 0, got {float(pad)}" in err
    assert "Traceback" not in err
