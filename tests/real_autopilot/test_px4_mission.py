"""Mission and fence upload, download and compare on real PX4 SITL (SIH).

* ``companion upload --fence`` (the command a user runs) on the quadrotor and the airplane:
  exit 0 means PX4 accepted both lists and the companion's own read-back matched; then
  the independent observer downloads both lists over PX4's ground-station link with
  pymavlink's codec and they are checked against the world: the companion's download
  (``companion download``) is the same list, the fence polygons contain every inflated
  obstacle, and the route through PX4's stored waypoints is clear of them.
* What PX4 stores of each command the companion sends, with values that show it
  (``mavlink_mission.cpp``: ``parse_mavlink_mission_item`` keeps only some params per
  command in ``mission_item_s``, ``format_mavlink_mission_item`` rebuilds the rest as 0):
  the read-back compared by :func:`companion.mission_items.item_mismatches` with PX4's
  rows of :data:`companion.readback.STORED` must match exactly what came back.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from companion.config import load_world
from companion.frames import LocalFrame
from companion.link import Link, LinkConfig
from companion.messages import MavCmd, MavFrame, MissionItem, MissionType
from companion.mission_items import check_clear, item_mismatches, verify_fence_contains
from companion.readback import Storage
from companion.upload import MissionClient
from tests.real_autopilot.conftest import StartPx4
from tests.real_autopilot.px4 import PX4_HOME, Px4Home, Px4Model, Px4Observer, observing

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(120)]

REPO = Path(__file__).resolve().parents[2]
WORLDS = REPO / "configs" / "worlds"
VEHICLES = REPO / "configs" / "vehicles"
_FIELDS = ("seq", "frame", "command", "autocontinue", "param1", "param2", "param3", "param4",
           "x", "y", "z", "mission_type")


def _companion(*args: str, timeout_s: float = 60.0) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", "companion", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout_s,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    return proc.returncode, proc.stdout + proc.stderr


def _item(msg: Any) -> MissionItem:
    """An observer's MISSION_ITEM_INT as the companion's value type (for the checks)."""
    return MissionItem(**{k: getattr(msg, k) for k in _FIELDS})


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.parametrize(("model", "vehicle", "world", "home"), [
    (Px4Model.QUADX, "multirotor.yaml", "real_px4_quad_popup", PX4_HOME),
    (Px4Model.AIRPLANE, "fixed_wing_short_sensor.yaml", "real_px4_plane_popup",
     Px4Home(PX4_HOME.lat_deg, PX4_HOME.lon_deg, 20.0)),
])
def test_upload_download_compare_mission_and_fence(
        px4: StartPx4, tmp_path: Path, model: Px4Model, vehicle: str, world: str,
        home: Px4Home) -> None:
    sitl = px4(model, speed_factor=2.0, home=home)
    world_path = WORLDS / f"{world}.yaml"
    link = ["--connect", sitl.url, "--sysid", str(sitl.sysid)]
    with observing(sitl) as obs:
        obs.wait_heartbeat()
        rc, text = _companion("upload", str(world_path), *link, "--vehicle",
                              str(VEHICLES / vehicle), "--fence", "--tlog",
                              str(tmp_path / "up.tlog"))
        assert rc == 0, text
        assert "read back" in text.lower() or "verified" in text.lower(), text
        mission = obs.download(MissionType.MISSION)
        fence = obs.download(MissionType.FENCE)
        rc, text = _companion("download", *link, "--out", str(tmp_path / "down.json"),
                              "--tlog", str(tmp_path / "down.tlog"))
        assert rc == 0, text
    got = json.loads((tmp_path / "down.json").read_text())
    for ours, theirs in ((got["mission"], mission), (got["fence"], fence)):
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs, strict=True):
            for k in _FIELDS:
                va = math.nan if a[k] is None else a[k]
                assert _same(float(va), float(getattr(b, k))), (k, a, b)
    w = load_world(world_path)
    frame = LocalFrame.from_origin(w.origin)  # type: ignore[arg-type]
    commands = [m.command for m in mission]
    finish = MavCmd.NAV_LAND if model is Px4Model.QUADX else MavCmd.NAV_LOITER_UNLIM
    assert commands[0] == MavCmd.NAV_TAKEOFF and commands[-1] == finish, commands
    assert set(commands[1:-1]) == {MavCmd.NAV_WAYPOINT}, commands
    # PX4's stored fence: one 24-gon per known obstacle, each containing it (inflated)
    assert len(fence) == 24 * len(w.obstacles)
    assert {m.command for m in fence} == {MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
    verify_fence_contains([_item(m) for m in fence], w.inflated(), frame)
    # PX4's stored waypoints fly clear of the inflated obstacles
    pts = frame.to_local_array(np.array([[m.x / 1e7, m.y / 1e7] for m in mission]))
    check_clear(pts, w.inflated(), what="PX4's stored route", tol_m=0.02)


def _mission_items() -> list[MissionItem]:
    """Every command the companion sends, with params that show what PX4 keeps."""
    lat, lon = round(PX4_HOME.lat_deg * 1e7), round(PX4_HOME.lon_deg * 1e7)
    rel, msn = int(MavFrame.GLOBAL_RELATIVE_ALT), int(MavFrame.MISSION)

    def pos(seq: int, cmd: int, p: tuple[float, float, float, float], dx: int,
            z: float = 40.0) -> MissionItem:
        return MissionItem(seq=seq, frame=rel, command=int(cmd), autocontinue=1,
                           param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                           x=lat + dx, y=lon + 3 * dx, z=z)

    nan = math.nan
    return [
        pos(0, MavCmd.NAV_TAKEOFF, (15.0, 2.0, 3.0, nan), 0),
        pos(1, MavCmd.NAV_WAYPOINT, (2.5, 7.0, 3.0, -30.0), 1000),
        pos(2, MavCmd.NAV_WAYPOINT, (0.0, 5.0, 0.0, nan), 2000, z=42.25),
        pos(3, MavCmd.NAV_LOITER_UNLIM, (1.0, 2.0, -80.0, 45.0), 3000),
        pos(4, MavCmd.NAV_LAND, (30.0, 0.0, 4.0, nan), 4000, z=0.0),
        MissionItem(seq=5, frame=msn, command=int(MavCmd.NAV_RETURN_TO_LAUNCH),
                    autocontinue=1),
    ]


def _fence_items() -> list[MissionItem]:
    lat, lon = round(PX4_HOME.lat_deg * 1e7), round(PX4_HOME.lon_deg * 1e7)
    glob = int(MavFrame.GLOBAL)
    square = [(3000, 3000), (3000, 6000), (6000, 6000), (6000, 3000)]
    items = [MissionItem(seq=i, frame=glob,
                         command=int(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION),
                         param1=4.0, x=lat + dx, y=lon + dy,
                         mission_type=int(MissionType.FENCE))
             for i, (dx, dy) in enumerate(square)]
    items.append(MissionItem(seq=4, frame=glob, command=int(MavCmd.NAV_FENCE_CIRCLE_EXCLUSION),
                             param1=55.5, x=lat - 5000, y=lon - 5000,
                             mission_type=int(MissionType.FENCE)))
    return items


async def _upload(url: str, sysid: int, lists: list[tuple[list[MissionItem], int]]) -> None:
    async with await Link.open(LinkConfig(url=url, system_id=sysid)) as link:
        await link.wait_vehicle(10.0)
        for items, mission_type in lists:
            await MissionClient(link).upload(items, mission_type=mission_type)


async def test_what_px4_stores_of_each_command(px4: StartPx4) -> None:
    sitl = px4(Px4Model.QUADX, speed_factor=1.0)
    with observing(sitl) as obs:
        await _wait_heartbeat(obs)
        sent, fence_sent = _mission_items(), _fence_items()
        await _upload(sitl.url, sitl.sysid, [(sent, int(MissionType.MISSION)),
                                             (fence_sent, int(MissionType.FENCE))])
        back = [_item(m) for m in obs.download(MissionType.MISSION)]
        fence_back = [_item(m) for m in obs.download(MissionType.FENCE)]
    p = [(b.param1, b.param2, b.param3, b.param4) for b in back]
    # NAV_TAKEOFF: only the yaw (param4); the minimum pitch is not stored
    assert p[0][:3] == (0.0, 0.0, 0.0) and math.isnan(p[0][3])
    # NAV_WAYPOINT: hold time and acceptance radius kept, pass radius dropped, yaw in
    # [0, 360) (stored as radians wrapped to [0, 2 pi): -30 comes back 330)
    assert p[1][:3] == (2.5, 7.0, 0.0) and p[1][3] == pytest.approx(330.0, abs=1e-3)
    assert p[2][:3] == (0.0, 5.0, 0.0) and math.isnan(p[2][3])
    # NAV_LOITER_UNLIM: radius with its sign (direction) and yaw; param1/2 dropped
    assert p[3][:3] == (0.0, 0.0, -80.0) and p[3][3] == pytest.approx(45.0, abs=1e-3)
    # NAV_LAND: the abort altitude (param1) and param3 are not stored
    assert p[4][:3] == (0.0, 0.0, 0.0) and math.isnan(p[4][3])
    # positions and altitudes exact; relative frames come back as the _INT twin (6)
    assert [(b.x, b.y, b.z) for b in back] == [(s.x, s.y, s.z) for s in sent]
    assert [b.frame for b in back[:5]] == [int(MavFrame.GLOBAL_RELATIVE_ALT_INT)] * 5
    assert back[5].frame == int(MavFrame.MISSION) and p[5] == (0.0, 0.0, 0.0, 0.0)
    # the fence: vertex count and circle radius kept; frame 0 comes back as 5, and
    # autocontinue as 0 (PX4's fence point has no such field)
    assert [(b.param1, b.x, b.y) for b in fence_back] == [
        (s.param1, s.x, s.y) for s in fence_sent]
    assert {b.frame for b in fence_back} == {int(MavFrame.GLOBAL_INT)}
    assert {(s.autocontinue, b.autocontinue) for s, b in zip(fence_sent, fence_back,
                                                             strict=True)} == {(1, 0)}
    # the comparison the companion makes after every upload
    assert item_mismatches(sent, back, storage=Storage.PX4) == []
    assert item_mismatches(fence_sent, fence_back, storage=Storage.PX4) == []
    # ... and what it said before it knew PX4's storage (the user's report, issue 17)
    generic = item_mismatches(sent, back, storage=Storage.GENERIC)
    assert "item 0: param1 15 uploaded, 0 on the vehicle" in generic
    # a change PX4 did not make is still reported
    wrong = list(back)
    wrong[1] = MissionItem(**{**{k: getattr(back[1], k) for k in _FIELDS}, "param2": 8.0})
    assert item_mismatches(sent, wrong, storage=Storage.PX4) == [
        "item 1: param2 7 uploaded, 8 on the vehicle"]


async def _wait_heartbeat(obs: Px4Observer) -> None:
    import asyncio

    await asyncio.to_thread(obs.wait_heartbeat)
