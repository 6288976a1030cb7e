"""Mission and fence round trips on real ArduPlane and ArduCopter SITL.

* ``companion upload --fence`` then ``companion download`` (separate processes, SERIAL0 over
  TCP): both exit 0, the upload's own read-back comparison passes (the storage table of
  :mod:`companion.readback`), and the downloaded plan holds the same mission and fence.
* The storage table against the real thing: every command the companion sends, with values
  that show a truncation or a dropped param, uploaded and read back; the comparison with
  the vehicle's storage finds no difference, while the old comparison (no storage) and a
  changed value both do.
"""

from __future__ import annotations

import asyncio
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from companion.link import Link, LinkConfig
from companion.messages import MissionItem, MissionType
from companion.mission_files import read_mission_file
from companion.mission_items import item_mismatches
from companion.readback import Storage
from companion.upload import MissionClient
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import REPO, VEHICLES, WORLDS
from tests.real_autopilot.sitl import HOME, ArduPilotKind, ArduPilotSitl, observing

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(120)]

SPEEDUP = 10
CASES = [(ArduPilotKind.PLANE, "real_plane_popup", "fixed_wing_short_sensor"),
         (ArduPilotKind.COPTER, "real_copter_popup", "multirotor")]


def _wait_booted(sitl: ArduPilotSitl) -> None:
    """Until the autopilot reports a position (its boot is over: ArduPlane answers
    MISSION_COUNT with NO_SPACE in its first moments)."""
    with observing(sitl, connect_timeout_s=30.0) as obs:
        assert obs.wait_for(lambda o: len(o.track()) >= 1, timeout_s=60.0), obs.text_log()


def _companion(*args: str, timeout_s: float = 60.0) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", "companion", *args], cwd=REPO,
                          capture_output=True, timeout=timeout_s, check=False)
    return proc.returncode, proc.stdout.decode() + proc.stderr.decode()


@pytest.mark.parametrize(("kind", "world", "vehicle"), CASES, ids=["plane", "copter"])
def test_upload_download_compare_mission_and_fence(ardupilot: StartArduPilot, tmp_path: Path,
                                                   kind: ArduPilotKind, world: str,
                                                   vehicle: str) -> None:
    sitl = ardupilot(kind, speedup=SPEEDUP)
    # the sim starts once SERIAL0 has a client: a first companion process wakes it
    rc, out = _companion("download", "--connect", sitl.url, "--tlog",
                         str(tmp_path / "wake.tlog"))
    assert rc == 0, out
    _wait_booted(sitl)
    rc, out = _companion("upload", str(WORLDS / f"{world}.yaml"), "--fence", "--vehicle",
                         str(VEHICLES / f"{vehicle}.yaml"), "--connect", sitl.url, "--tlog",
                         str(tmp_path / "up.tlog"))
    assert rc == 0, out
    assert "verified" in out, out
    plan = tmp_path / "back.plan"
    rc, out2 = _companion("download", "--connect", sitl.url, "--out", str(plan), "--tlog",
                          str(tmp_path / "down.tlog"))
    assert rc == 0, out2
    back = read_mission_file(plan)
    commands = [it.command for it in back.items]
    assert commands[0] == 22 and commands[-1] == (17 if kind is ArduPilotKind.PLANE else 21)
    # one 24-vertex exclusion polygon per known obstacle (one in each world)
    assert len(back.fence) == 24 and {it.command for it in back.fence} == {5002}, back.fence
    print(f"\n[{kind.name}] " + " | ".join(ln.strip() for ln in out.splitlines()
                                          if "verified" in ln))


def _item(seq: int, command: int, *, frame: int = 3, p: tuple[float, ...] = (0, 0, 0, 0),
          north_m: float = 0.0, z: float = 40.0, mission_type: int = 0,
          autocontinue: int = 1) -> MissionItem:
    lat = HOME.lat_deg + north_m / 111_320.0
    return MissionItem(seq=seq, frame=frame, command=command, current=0,
                       autocontinue=autocontinue, param1=float(p[0]), param2=float(p[1]),
                       param3=float(p[2]), param4=float(p[3]), x=round(lat * 1e7),
                       y=round(HOME.lon_deg * 1e7), z=z, mission_type=mission_type)


NAN = math.nan
#: Every command the companion sends, with values that show what the storage keeps.
PROBE_MISSION = [
    _item(0, 16, frame=0, z=584.0),                                     # home slot
    _item(1, 22, p=(15.7, 1.5, 2.5, NAN), z=40.25),                     # NAV_TAKEOFF
    _item(2, 16, frame=6, p=(3.7, 5.6, 7.2, NAN), north_m=100, z=40.123),  # NAV_WAYPOINT
    _item(3, 16, p=(0, 300.0, 0, NAN), north_m=200),                    # radius > 255
    _item(4, 17, p=(1.1, 2.2, -203.7, NAN), north_m=300),               # loiter, ccw
    _item(5, 17, p=(0, 0, 150.4, 0.0), north_m=300),                    # loiter, cw
    _item(6, 21, p=(0, 0, 0, NAN), north_m=400, z=0.0),                 # NAV_LAND, NaN yaw
    _item(7, 21, p=(7.5, 0, 0, -3.0), north_m=400, z=0.0),
    _item(8, 20, frame=2, z=0.0),                                       # RTL
]
PROBE_FENCE = [
    *[_item(i, 5002, frame=0, p=(4, 0, 0, 0), north_m=n, z=0.0, mission_type=1)
      for i, n in enumerate((500, 520, 540, 560))],
    _item(4, 5004, frame=0, p=(33.3, 0, 0, 0), north_m=900, z=0.0, mission_type=1),
]


async def _round_trip(url: str) -> tuple[Storage, list[MissionItem], list[MissionItem]]:
    async with await Link.open(LinkConfig(url=url)) as link:
        await link.wait_vehicle(20.0)
        client = MissionClient(link)
        await client.upload(PROBE_MISSION)
        mission = list((await client.download()).items)
        await client.upload(PROBE_FENCE, mission_type=MissionType.FENCE)
        fence = list((await client.download(mission_type=MissionType.FENCE)).items)
        return client.storage, mission, fence


@pytest.mark.parametrize("kind", [ArduPilotKind.PLANE, ArduPilotKind.COPTER],
                         ids=["plane", "copter"])
def test_the_storage_table_is_what_the_real_autopilot_keeps(
        ardupilot: StartArduPilot, kind: ArduPilotKind) -> None:
    sitl = ardupilot(kind, speedup=SPEEDUP)

    async def run() -> tuple[Storage, list[MissionItem], list[MissionItem]]:
        async with await Link.open(LinkConfig(url=sitl.url)) as link:
            await link.wait_vehicle(20.0)  # wakes the sim
            await asyncio.to_thread(_wait_booted, sitl)
        return await _round_trip(sitl.url)

    storage, mission, fence = asyncio.run(run())
    assert storage is (Storage.ARDUPLANE if kind is ArduPilotKind.PLANE
                       else Storage.ARDUCOPTER)
    assert len(mission) == len(PROBE_MISSION) and len(fence) == len(PROBE_FENCE)
    sent, got = PROBE_MISSION[1:], mission[1:]  # seq 0 is home
    assert item_mismatches(sent, got, storage=storage) == []
    assert item_mismatches(PROBE_FENCE, fence, storage=storage) == []
    # not vacuous: the old comparison sees the storage's changes, and a real change shows
    assert item_mismatches(sent, got), "the old comparison found no difference"
    moved = [replace(got[3], param3=-150.0), *got[4:]]
    assert item_mismatches(sent[3:], moved, storage=storage) == [
        "item 4: param3 -203.7 uploaded (stored as -203), -150 on the vehicle"]
    higher = [replace(got[0], z=41.25)]
    assert item_mismatches(sent[:1], higher, storage=storage) == [
        "item 1: z 40.25 m uploaded, 41.25 m on the vehicle"]
