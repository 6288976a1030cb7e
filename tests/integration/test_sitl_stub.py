"""The companion against the in-repo SITL stub (separate process), in both flavours."""

from __future__ import annotations

import asyncio
import json
import re
import subprocess
import sys
from collections.abc import AsyncIterator, Callable, Coroutine
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from companion import telemetry
from companion.config import load_world
from companion.errors import MissionUploadError
from companion.frames import frame_for_world
from companion.link import Link, LinkConfig
from companion.messages import MissionResult
from companion.mission_items import HomeLocation, build_mission, for_vehicle
from companion.upload import MissionClient, replace_mission
from mission.vehicle import DEFAULT_VEHICLE
from tests.integration.conftest import REPO, free_udp_port, run_companion

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

WORLD = REPO / "configs" / "worlds" / "default.yaml"


@dataclass
class Stub:
    port: int
    report: Path
    proc: subprocess.Popen[bytes]

    @property
    def url(self) -> str:
        return f"udpin:127.0.0.1:{self.port}"

    def read_report(self) -> dict[str, Any]:
        data: dict[str, Any] = json.loads(self.report.read_text())
        return data


@pytest.fixture
async def stub(tmp_path: Path) -> AsyncIterator[Callable[[str], Coroutine[Any, Any, Stub]]]:
    """``await stub("px4" | "ardupilot")`` runs ``python -m sitl_stub``; all are stopped."""
    procs: list[subprocess.Popen[bytes]] = []

    async def start(flavour: str) -> Stub:
        port = free_udp_port()
        report = tmp_path / f"{flavour}-{port}.json"
        proc = subprocess.Popen(
            [sys.executable, "-m", "sitl_stub", "--world", str(WORLD), "--connect",
             f"udpout:127.0.0.1:{port}", "--flavour", flavour, "--speedup", "20",
             "--report", str(report), "--report-period-s", "0.2", "--log-level", "WARNING"],
            cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        procs.append(proc)
        return Stub(port, report, proc)

    yield start
    for proc in procs:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_upload_from_vehicle_with_fence(stub, flavour: str, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    s = await stub(flavour)
    rc, out, err = await run_companion("upload", str(WORLD), "--connect", s.url,
                                       "--from-vehicle", "--fence", "--tlog",
                                       str(tmp_path / "up.tlog"))
    assert rc == 0, err + out
    assert f"vehicle 1/1: {flavour} (autopilot {3 if flavour == 'ardupilot' else 12}" in out
    sx, sy = load_world(WORLD).start_m
    assert f"= local ({sx:.1f}, {sy:.1f}) m" in out  # the world's start, where the stub sits
    # takeoff at the start, the route's other waypoints, a loiter at the goal
    waypoints = int(re.search(r"(\d+) waypoints \(raw\)", out).group(1))  # type: ignore[union-attr]
    n_items = waypoints + 1
    assert f"mission: {n_items} items" in out and "fence: 192 items (8 polygons)" in out
    home_note = "(+ home placeholder at seq 0)" in out
    assert home_note == (flavour == "ardupilot")
    await asyncio.sleep(0.5)
    report = s.read_report()
    assert report["flavour"] == flavour
    assert report["mission"]["count"] == (n_items + 1 if flavour == "ardupilot" else n_items)
    assert report["mission"]["first_seq"] == (1 if flavour == "ardupilot" else 0)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_items_round_trip_and_set_current(stub, flavour: str) -> None:  # type: ignore[no-untyped-def]
    s = await stub(flavour)
    frame = frame_for_world(load_world(WORLD))
    route = np.array([[400.0, 600.0], [1500.0, 500.0], [3000.0, 200.0], [5600.0, 3400.0]])
    plan = build_mission(route, frame, DEFAULT_VEHICLE)
    lat, lon = frame.to_latlon(400.0, 600.0)
    async with await Link.open(LinkConfig(url=s.url)) as link:
        await link.wait_vehicle(10.0)
        client = MissionClient(link)
        items = for_vehicle(plan, client.flavour, HomeLocation(lat, lon, 488.0))
        rep = await replace_mission(client, items)
        assert rep.verified
        got = (await client.download()).items
        skip = 1 if flavour == "ardupilot" else 0
        assert [(i.command, i.x, i.y, i.z) for i in got[skip:]] == \
            [(i.command, i.x, i.y, i.z) for i in items[skip:]]
        await telemetry.request_streams(link, {42: 5.0})
        await client.set_current(2 + skip)


async def test_stub_rejects_a_terrain_frame_on_px4(stub) -> None:  # type: ignore[no-untyped-def]
    s = await stub("px4")
    frame = frame_for_world(load_world(WORLD))
    plan = build_mission(np.array([[400.0, 600.0], [1500.0, 500.0]]), frame, DEFAULT_VEHICLE)
    async with await Link.open(LinkConfig(url=s.url)) as link:
        await link.wait_vehicle(10.0)
        client = MissionClient(link)
        await client.upload(plan)
        bad = [plan[0], replace(plan[1], frame=10), plan[2]]
        with pytest.raises(MissionUploadError) as info:
            await client.upload(bad)  # bypasses validation, which would refuse it
        assert info.value.result == MissionResult.UNSUPPORTED_FRAME
        assert "at item 1 (command 16): MAV_MISSION_UNSUPPORTED_FRAME (2)" in str(info.value)
        still = (await client.download()).items
        # the old mission stays (read back, as by real PX4, in the _INT twin of frame 3)
        assert [i.frame for i in still] == [6 if i.frame == 3 else i.frame for i in plan]


async def test_tcp_link_and_a_dropped_connection(tmp_path: Path) -> None:
    from companion.errors import LinkError
    from tests.integration.conftest import free_tcp_port

    port = free_tcp_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(WORLD), "--connect",
         f"tcpin:127.0.0.1:{port}", "--flavour", "ardupilot", "--speedup", "20",
         "--log-level", "WARNING"], cwd=str(REPO), stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    try:
        link = None
        for _ in range(100):  # the stub takes a moment to listen
            try:
                link = await Link.open(LinkConfig(url=f"tcp:127.0.0.1:{port}"))
                break
            except LinkError:
                await asyncio.sleep(0.05)
        assert link is not None, "the stub never listened"
        async with link:
            info = await link.wait_vehicle(10.0)
            assert info.autopilot == 3
            client = MissionClient(link)
            assert len((await client.download()).items) >= 1  # ArduPilot: home
            proc.terminate()
            proc.wait(5)
            with pytest.raises(LinkError, match=rf"link tcp:127.0.0.1:{port} lost: "
                                                r"connection closed"):
                await client.download()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)


async def test_link_measures_the_vehicle_time_scale(stub) -> None:  # type: ignore[no-untyped-def]
    """The link's estimate of the stub's x20 clock agrees with the stub's own sim time
    over the same wall interval (the stub may run slower than x20 on a busy machine; both
    then see the same slower clock), and the upload timeouts follow it."""
    s = await stub("px4")
    async with await Link.open(LinkConfig(url=s.url, tlog_path=None)) as link:
        await link.wait_vehicle(10.0)
        await telemetry.request_streams(link, {33: 10.0})
        await asyncio.sleep(0.5)
        first = s.read_report()
        await asyncio.sleep(2.5)
        last = s.read_report()
        scale = link.vehicle_time_scale()
        assert scale is not None
        stub_scale = (last["sim_time_s"] - first["sim_time_s"]) / (
            last["wall_time_s"] - first["wall_time_s"])
        assert stub_scale > 2.0, stub_scale  # the stub ran faster than real time at all
        assert scale == pytest.approx(stub_scale, rel=0.25), (scale, stub_scale)
        timing = MissionClient(link)._timing()
        assert timing.ack_timeout_s == pytest.approx(max(1.5 / scale, 0.25))
        assert timing.item_timeout_s == pytest.approx(max(0.25 / scale, 0.1))
