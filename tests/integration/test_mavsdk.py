"""MAVSDK as the other end: its MissionRawServer as the autopilot, its importers as readers."""

from __future__ import annotations

import asyncio
import math
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from companion.frames import LocalFrame
from companion.link import Link, LinkConfig
from companion.messages import Flavour, MissionItem
from companion.mission_files import write_qgc_plan, write_wpl
from companion.mission_items import HomeLocation, build_fence, build_mission
from companion.upload import MissionClient, replace_mission
from mission.geometry import Ellipse
from mission.vehicle import DEFAULT_VEHICLE
from tests.integration.conftest import free_udp_port

mavsdk = pytest.importorskip("mavsdk")
pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

FRAME = LocalFrame(47.3977, 8.5456, 488.0)
HOME = HomeLocation(47.3977, 8.5456, 488.0)
ITEMS = build_mission(np.array([[0.0, 0.0], [731.3, 212.7], [1500.0, -420.1],
                                [2750.0, 33.3]]), FRAME, DEFAULT_VEHICLE)
FENCE = build_fence([Ellipse(600.0, -300.0, 150.0, 60.0, 0.7)], FRAME, n_vertices=6)


def _same(ours: MissionItem, theirs: Any, *, check_autocontinue: bool = True) -> None:
    """Exactly equal: ints (degE7, so 1e-7 degree) and float32 params."""
    assert (theirs.seq, theirs.frame, theirs.command, theirs.x, theirs.y) == \
        (ours.seq, ours.frame, ours.command, ours.x, ours.y)
    assert theirs.mission_type == ours.mission_type
    if check_autocontinue:
        assert theirs.autocontinue == ours.autocontinue
    for name in ("param1", "param2", "param3", "param4", "z"):
        a, b = float(getattr(ours, name)), float(getattr(theirs, name))
        assert (math.isnan(a) and math.isnan(b)) or np.float32(a) == np.float32(b), name


@pytest.fixture
def autopilot() -> Iterator[tuple[int, Any]]:
    """A MAVSDK AUTOPILOT server component sending to a free port; yields (port, server)."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw_server import MissionRawServer

    port = free_udp_port()
    server = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    try:
        server.add_any_connection(f"udpout://127.0.0.1:{port}")
        yield port, MissionRawServer(server.server_component())
    finally:
        server.destroy()


async def test_mission_raw_server_receives_exactly_our_items(autopilot: Any) -> None:
    port, mrs = autopilot
    received: list[Any] = []
    done = threading.Event()

    def on_mission(result: Any, plan: Any, _user: Any) -> None:
        received.append((result, plan.mission_items))
        done.set()

    mrs.subscribe_incoming_mission(on_mission)
    async with await Link.open(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        info = await link.wait_vehicle(10.0)
        assert info.flavour is Flavour.GENERIC  # MAVSDK: MAV_AUTOPILOT_GENERIC
        client = MissionClient(link)
        rep = await replace_mission(client, ITEMS)
        assert rep.verified
        assert await asyncio.to_thread(done.wait, 5.0)
        frep = await replace_mission(client, FENCE, mission_type=1)
        assert frep.verified
    result, items = received[0]
    assert int(result) == 1  # MissionRawServerResult.SUCCESS
    assert len(items) == len(ITEMS)
    for ours, theirs in zip(ITEMS, items, strict=True):
        _same(ours, theirs)


@pytest.fixture
def mission_raw() -> Iterator[Any]:
    """MAVSDK's MissionRaw plugin of a ground station that sees a MAVSDK autopilot."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw

    port = free_udp_port()
    gcs = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    server = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    try:
        gcs.add_any_connection(f"udpin://127.0.0.1:{port}")
        server.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = gcs.first_autopilot(10.0)
        assert system is not None, "MAVSDK ground station saw no autopilot"
        yield MissionRaw(system)
    finally:
        gcs.destroy()
        server.destroy()


def test_our_files_import_in_mavsdk(mission_raw: Any, tmp_path: Path) -> None:
    plan = tmp_path / "route.plan"
    write_qgc_plan(plan, ITEMS, fence=FENCE, home=HOME)
    data = mission_raw.import_qgroundcontrol_mission(str(plan))
    assert len(data.mission_items) == len(ITEMS)
    for ours, theirs in zip(ITEMS, data.mission_items, strict=True):
        _same(ours, theirs)
    assert len(data.geofence_items) == len(FENCE)
    for ours, theirs in zip(FENCE, data.geofence_items, strict=True):
        _same(ours, theirs, check_autocontinue=False)

    wpl = tmp_path / "route.waypoints"
    write_wpl(wpl, ITEMS, home=HOME)
    data = mission_raw.import_mission_planner_mission(str(wpl))
    home, *rest = data.mission_items
    assert (home.frame, home.command, home.x, home.y, home.z) == (0, 16, 473977000, 85456000,
                                                                  488.0)
    for ours, theirs in zip(ITEMS, rest, strict=True):
        assert (theirs.frame, theirs.command, theirs.x, theirs.y) == \
            (ours.frame, ours.command, ours.x, ours.y)
