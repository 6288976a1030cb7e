"""ArduPlane's mission end, on the real SITL and on the stub's ArduPilot flavour alike.

The same exchange on both: wait until ready, upload take-off + two waypoints east with no
finish item, :func:`companion.launch.launch`, then watch from a second, independent link.
Real ArduPlane flies the mission, says "Mission complete, changing mode to RTL" and changes
to RTL (custom mode 11): the stub must do the same (sitl_stub/README.md).
"""

from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from companion import telemetry
from companion.config import load_vehicle
from companion.frames import LocalFrame
from companion.launch import launch
from companion.link import Link, LinkConfig
from companion.mission_items import Finish, HomeLocation, MissionOptions, build_mission, for_vehicle
from companion.upload import MissionClient, replace_mission
from tests.integration.conftest import free_tcp_port
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import REPO, VEHICLES, WORLDS
from tests.real_autopilot.sitl import HOME, ArduPilotKind, Observer

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(150)]

SPEEDUP = 10
RTL = 11
ROUTE_M = np.array([[0.0, 0.0], [800.0, 0.0], [1400.0, 200.0]])


async def _upload_and_launch(url: str) -> None:
    async with await Link.open(LinkConfig(url=url)) as link:
        await link.wait_vehicle(20.0)
        await telemetry.request_streams(link)
        await telemetry.wait_ready(link, timeout_s=90.0)
        vehicle = load_vehicle(VEHICLES / "fixed_wing_short_sensor.yaml")
        frame = LocalFrame(HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
        items = build_mission(ROUTE_M, frame, vehicle, MissionOptions(finish=Finish.NONE))
        home = HomeLocation(HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
        client = MissionClient(link)
        await replace_mission(client, for_vehicle(items, client.flavour, home))
        await launch(link)


def _mission_end(url: str, observer_port: int) -> Observer:
    """Run the exchange; returns the observer (closed) after RTL or 90 s."""
    obs: Observer | None = None

    async def run() -> None:
        nonlocal obs
        task = asyncio.create_task(_upload_and_launch(url))
        await asyncio.sleep(0.5)  # the SITL opens SERIAL1 once SERIAL0 has its client
        obs = await asyncio.to_thread(Observer, observer_port, connect_timeout_s=30.0)
        await task
        await asyncio.to_thread(obs.wait_for, lambda o: RTL in o.mode_log(), 90.0)

    try:
        asyncio.run(run())
    finally:
        if obs is not None:
            obs.close()
    assert obs is not None
    return obs


def _check(obs: Observer) -> None:
    modes, texts = obs.mode_log(), obs.text_log()
    assert RTL in modes, (modes, texts[-15:])
    assert modes.index(10) < modes.index(RTL), modes  # AUTO, then RTL
    assert any("mission complete" in t.lower() for t in texts), texts[-15:]
    # it got to the end of the route before turning for home
    track = obs.track()
    assert track, "no position"
    frame = LocalFrame(HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
    pts = frame.to_local_array(np.array([[s.lat_deg, s.lon_deg] for s in track]))
    closest = float(np.hypot(pts[:, 0] - ROUTE_M[-1, 0], pts[:, 1] - ROUTE_M[-1, 1]).min())
    assert closest < 100.0, closest


def test_real_arduplane_goes_to_rtl_at_the_end_of_its_mission(
        ardupilot: StartArduPilot) -> None:
    sitl = ardupilot(ArduPilotKind.PLANE, speedup=SPEEDUP)
    obs = _mission_end(sitl.url, sitl.observer_port)
    _check(obs)
    print(f"\n[real ArduPlane] modes {obs.mode_log()}; "
          f"{[t for t in obs.text_log() if 'ission' in t]}")


def test_the_stub_does_the_same(tmp_path: Path) -> None:
    port, obs_port = free_tcp_port(), free_tcp_port()
    stub = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(WORLDS / "real_plane_popup.yaml"),
         "--vehicle", str(VEHICLES / "fixed_wing_short_sensor.yaml"), "--flavour",
         "ardupilot", "--connect", f"tcpin:127.0.0.1:{port}", "--connect",
         f"tcpin:127.0.0.1:{obs_port}", "--speedup", str(SPEEDUP), "--log-level", "WARNING"],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20.0
        while True:  # until the stub listens
            try:
                socket.create_connection(("127.0.0.1", obs_port), timeout=1.0).close()
                break
            except OSError:
                assert time.monotonic() < deadline and stub.poll() is None, "stub not up"
                time.sleep(0.1)
        obs = _mission_end(f"tcp:127.0.0.1:{port}", obs_port)
    finally:
        stub.terminate()
        stub.wait(10.0)
    _check(obs)
    print(f"\n[stub ardupilot] modes {obs.mode_log()}; "
          f"{[t for t in obs.text_log() if 'ission' in t]}")
