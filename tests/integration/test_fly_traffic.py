"""``companion fly`` against ADS-B traffic the SITL stub simulates (issue 16.2, 16.4-16.5).

The world files' ``traffic`` lists are read by the stub only; the companion hears the
aircraft as ADSB_VEHICLE, as from a real receiver. Each case is judged from the stub's own
ground truth: the closest horizontal approach between the vehicle's true track and each
aircraft's true path (exact between simulation steps), against the profile's
``traffic_protection_m`` (300 m), and the goal reached.

Encounters are timed on the straight route: an aircraft passes the point ``at_m`` of the
route at the traffic time (seconds since arming) the vehicle would get there, assuming
:data:`SETTING_OFF_S` from arming to leaving at cruise speed.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests.integration.conftest import REPO, free_udp_port
from tests.integration.test_fly_sitl import Starter, processes  # noqa: F401  (the fixture)

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(150)]

COPTER = REPO / "configs" / "vehicles" / "multirotor.yaml"  # 10 m/s, 40 m
PLANE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"  # 20 m/s, 100 m
PROTECTION_M = 300.0
SETTING_OFF_S = 20.0
FLY_TIMEOUT_S = 100.0
START = (200.0, 1000.0)
GOAL = (2800.0, 1000.0)


def aircraft(icao: int, at_m: tuple[float, float], at_s: float, course_deg: float,
             speed_mps: float, alt_m: float, **extra: Any) -> dict[str, Any]:
    """A traffic entry on a straight line through ``at_m`` at traffic time ``at_s``."""
    c = math.radians(course_deg)
    start = [at_m[0] - speed_mps * at_s * math.sin(c), at_m[1] - speed_mps * at_s * math.cos(c)]
    return {"icao": icao, "callsign": f"T{icao:X}"[:8], "start": start,
            "heading_deg": course_deg, "speed_mps": speed_mps, "alt_m": alt_m, **extra}


def world(tmp: Path, name: str, traffic: list[dict[str, Any]], *,
          bounds: tuple[float, float, float, float] = (0, 0, 3000, 2000),
          start: tuple[float, float] = START, goal: tuple[float, float] = GOAL) -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "name": name, "units": "m", "bounds": list(bounds), "r_safe": 50,
        "origin": {"lat_deg": 47.3977, "lon_deg": 8.5456, "alt_m": 488},
        "start": list(start), "goal": list(goal), "obstacles": [], "traffic": traffic}))
    return path


def meeting_s(at_x_m: float, speed_mps: float) -> float:
    """Traffic time at which the vehicle, leaving START, is at x = ``at_x_m`` on the route."""
    return SETTING_OFF_S + (at_x_m - START[0]) / speed_mps


async def fly(start: Starter, tmp: Path, world_path: Path, flavour: str, vehicle: Path
              ) -> tuple[int, str, dict[str, Any], dict[str, Any]]:
    port = free_udp_port()
    report = tmp / f"stub-{flavour}.json"
    stub = await start("-m", "sitl_stub", "--world", str(world_path), "--vehicle", str(vehicle),
                       "--connect", f"udpout:127.0.0.1:{port}", "--flavour", flavour,
                       "--speedup", "20", "--report", str(report), "--report-period-s", "0",
                       "--log-level", "WARNING")
    track = tmp / f"fly-{flavour}.json"
    proc = await start("-m", "companion", "fly", str(world_path), "--connect",
                       f"udpin:127.0.0.1:{port}", "--vehicle", str(vehicle), "--track",
                       str(track), "--plot", str(tmp / f"fly-{flavour}.png"), "--timeout",
                       str(FLY_TIMEOUT_S), stdout=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(proc.communicate(), FLY_TIMEOUT_S + 30.0)
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.communicate(), 10.0)
    assert proc.returncode is not None
    return (proc.returncode, out.decode() + err.decode(), json.loads(report.read_text()),
            json.loads(track.read_text()) if track.exists() else {})


def assert_separated(rc: int, text: str, stub: dict[str, Any], *, icaos: set[int]) -> None:
    """Exit 0, the goal reached, and every aircraft in ``icaos`` kept PROTECTION_M away by
    the stub's ground truth."""
    assert rc == 0, text
    assert stub["internal_errors"] == 0 and stub["goal"]["reached"], text
    seps = {t["icao"]: t for t in stub["traffic"]}
    for icao in icaos:
        assert seps[icao]["min_separation_m"] >= PROTECTION_M, (seps[icao], text)


@pytest.mark.parametrize(("flavour", "encounter"), [
    ("px4", "crossing"), ("ardupilot", "head-on"), ("px4", "overtaking")])
async def test_a_multirotor_keeps_its_separation(processes: Starter, tmp_path: Path,  # noqa: F811
                                                 flavour: str, encounter: str) -> None:
    """Traffic on a collision course with the route at our altitude: the companion steps
    aside (or holds short) and resumes once the aircraft has passed."""
    at = (1500.0, 1000.0)
    t = meeting_s(at[0], 10.0)
    course, speed = {"crossing": (0.0, 40.0), "head-on": (270.0, 40.0),
                     "overtaking": (90.0, 30.0)}[encounter]
    w = world(tmp_path, encounter, [aircraft(0xA00001, at, t, course, speed, 40.0)])
    rc, text, stub, track = await fly(processes, tmp_path, w, flavour, COPTER)
    assert_separated(rc, text, stub, icaos={0xA00001})
    assert track["traffic"]["steps_aside"] >= 1, text
    assert "stepping aside" in text
    sep = stub["traffic"][0]["min_separation_m"]
    print(f"\n[{flavour} multirotor, {encounter}] true closest approach {sep:.0f} m, "
          f"{track['traffic']['steps_aside']} steps aside, flown {track['flown_m']:.0f} m")


async def test_a_fixed_wing_orbits_clear_of_crossing_traffic(processes: Starter,  # noqa: F811
                                                             tmp_path: Path) -> None:
    """A plane cannot stop: its hold is an orbit, which must keep the separation too."""
    at = (2500.0, 2000.0)
    w = world(tmp_path, "plane_crossing",
              # the plane is at x = 2500 about 150 s after arming: 2100 m at 20 m/s after a
              # climb-out of ~45 s
              [aircraft(0xA00002, at, 150.0, 0.0, 50.0, 100.0)],
              bounds=(0, 0, 6000, 4000), start=(400.0, 2000.0), goal=(5600.0, 2000.0))
    rc, text, stub, track = await fly(processes, tmp_path, w, "px4", PLANE)
    assert_separated(rc, text, stub, icaos={0xA00002})
    assert track["traffic"]["steps_aside"] >= 1, text
    print(f"\n[px4 plane, crossing] true closest approach "
          f"{stub['traffic'][0]['min_separation_m']:.0f} m")


async def test_stale_out_of_band_and_untrustworthy_traffic(processes: Starter,  # noqa: F811
                                                           tmp_path: Path) -> None:
    """Three aircraft across the route: one 400 m above us (outside the 100 m band: no step
    aside for it), one whose position flag is never set (not used, said once), and one at
    our altitude that stops transmitting once it has passed (its track is dropped after
    traffic_stale_s: the vehicle does not wait for it)."""
    at1, at2, at3 = (900.0, 1000.0), (1500.0, 1000.0), (2100.0, 1000.0)
    w = world(tmp_path, "mixed", [
        aircraft(0xB00001, at1, meeting_s(at1[0], 10.0), 0.0, 40.0, 440.0),
        aircraft(0xB00002, (at2[0], 1900.0), 30.0, 90.0, 40.0, 40.0,
                 valid=["altitude", "heading", "velocity"]),
        aircraft(0xB00003, at3, meeting_s(at3[0], 10.0), 180.0, 40.0, 40.0,
                 silent_after_s=meeting_s(at3[0], 10.0) + 15.0),
    ])
    rc, text, stub, track = await fly(processes, tmp_path, w, "ardupilot", COPTER)
    assert_separated(rc, text, stub, icaos={0xB00003})
    assert "ADS-B report of B00002 not used: its position is not valid" in text
    heard = {a["icao"]: a for a in track["traffic"]["aircraft"]}
    assert 0xB00002 not in heard and 0xB00001 in heard and 0xB00003 in heard
    assert track["traffic"]["reports_not_used"] > 10  # every one of B00002's, at 2 Hz
    assert not heard[0xB00001]["conflicts"], heard[0xB00001]["conflicts"]
    assert heard[0xB00003]["conflicts"], text
    # the silent one was not heard after it went silent; the one above kept transmitting
    silent_s = heard[0xB00003]["reports"][-1][0]
    on_s = heard[0xB00001]["reports"][-1][0]
    assert silent_s < on_s - 10.0, (silent_s, on_s)
    closest = ", ".join(f"{t['icao']:06X} {t['min_separation_m']:.0f} m" for t in stub["traffic"])
    print(f"\n[ardupilot multirotor, mixed] true closest approaches: {closest}")
