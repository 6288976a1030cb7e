"""Uploads against the hand-made vehicle: both flavours, and the failure paths."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from companion.errors import MissionUploadError
from companion.frames import LocalFrame
from companion.link import Link, LinkConfig
from companion.messages import MissionResult
from companion.mission_items import (
    HomeLocation,
    build_fence,
    build_mission,
    for_vehicle,
)
from companion.upload import MissionClient, TransferTiming, replace_mission
from mission.geometry import Ellipse
from mission.vehicle import DEFAULT_VEHICLE

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(30)]

FRAME = LocalFrame(47.3977, 8.5456, 488.0)
HOME = HomeLocation(47.3977, 8.5456, 488.0)
ROUTE = np.array([[0.0, 0.0], [800.0, 300.0], [1600.0, -200.0], [2500.0, 100.0]])
PLAN = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
OLD_PLAN = build_mission(ROUTE[[0, -1]], FRAME, DEFAULT_VEHICLE)


def _stored(fv, mission_type: int = 0) -> list[tuple[int, int, int, int, float]]:  # type: ignore[no-untyped-def]
    return [(i.seq, i.command, i.x, i.y, i.z) for i in fv.plans[mission_type]]


def _expected(items) -> list[tuple[int, int, int, int, float]]:  # type: ignore[no-untyped-def]
    return [(i.seq, i.command, i.x, i.y, i.z) for i in items]


async def _client(fv):  # type: ignore[no-untyped-def]
    link = await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}"))
    await link.wait_vehicle(3.0)
    return link, MissionClient(link)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_upload_and_verify(fake, flavour: str) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour=flavour)
    link, client = await _client(fv)
    async with link:
        items = for_vehicle(PLAN, client.flavour, HOME)
        rep = await replace_mission(client, items)
        assert rep.verified and rep.upload.count == len(items)
        assert (rep.backup_count is not None) == (flavour == "ardupilot")
    if flavour == "ardupilot":
        assert len(items) == len(PLAN) + 1
        assert _stored(fv)[1:] == _expected(items)[1:]
        requests = {m.get_type() for m in fv.seen} & {"MISSION_ITEM_INT", "MISSION_ITEM"}
        assert requests == {"MISSION_ITEM_INT"}
    else:
        assert _stored(fv) == _expected(PLAN)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_fence_upload(fake, flavour: str) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour=flavour)
    fence = build_fence([Ellipse(500.0, 0.0, 200.0, 100.0, 0.2),
                         Ellipse(1500.0, 400.0, 150.0, 150.0)], FRAME)
    link, client = await _client(fv)
    async with link:
        rep = await replace_mission(client, fence, mission_type=1)
    assert rep.verified and _stored(fv, 1) == _expected(fence)
    assert all(i.mission_type == 1 for i in fv.plans[1])


async def test_rejected_item_on_px4_keeps_the_old_mission(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4")
    link, client = await _client(fv)
    async with link:
        await replace_mission(client, OLD_PLAN)
        fv.reject = {2: MissionResult.INVALID_PARAM5_X}
        with pytest.raises(MissionUploadError) as info:
            await replace_mission(client, PLAN)
    assert str(info.value) == ("vehicle rejected the mission upload at item 2 (command 16): "
                               "MAV_MISSION_INVALID_PARAM5_X (10): x / param5 (latitude) has "
                               "an invalid value")
    assert info.value.result == 10 and info.value.step == "item 2 (command 16)"
    assert _stored(fv) == _expected(OLD_PLAN)


async def test_rejected_item_on_ardupilot_restores_the_previous_mission(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="ardupilot")
    link, client = await _client(fv)
    async with link:
        await replace_mission(client, for_vehicle(OLD_PLAN, client.flavour, HOME))
        before = _stored(fv)
        fv.reject = {3: MissionResult.INVALID_PARAM1}
        with pytest.raises(MissionUploadError) as info:
            await replace_mission(client, for_vehicle(PLAN, client.flavour, HOME))
    assert str(info.value).endswith(f"; the previous mission ({len(before)} items) was restored")
    assert "MAV_MISSION_INVALID_PARAM1 (6)" in str(info.value)
    assert _stored(fv) == before


async def test_a_lost_request_mid_upload_is_retried(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4", drop_requests={2, 4})
    link, client = await _client(fv)
    async with link:
        rep = await replace_mission(client, PLAN)
    assert rep.verified and rep.upload.resends >= 2
    assert _stored(fv) == _expected(PLAN)


async def test_denied_is_retried_with_backoff(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4", deny_first=2)
    link = await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}"))
    async with link:
        await link.wait_vehicle(3.0)
        client = MissionClient(link, timing=TransferTiming(denied_backoff_s=(0.05, 0.1, 0.2)))
        rep = await replace_mission(client, PLAN)
    assert rep.upload.denied == 2 and _stored(fv) == _expected(PLAN)


async def test_link_dropped_mid_upload_is_a_clear_error(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4", silent_after_item=1)
    link, client = await _client(fv)
    async with link:
        with pytest.raises(MissionUploadError) as info:
            await replace_mission(client, PLAN)
    text = str(info.value)
    assert text.startswith("no MISSION_REQUEST(_INT) for seq 2 (mission upload) within 1.50 s "
                           "(5 retries); last vehicle HEARTBEAT ")
    assert text.endswith(" s ago — link lost?")
    assert fv.plans[0] == []  # PX4: nothing of the half upload became active


async def test_a_real_readback_mismatch_is_an_error(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4", readback_z={2: 55.0})
    link, client = await _client(fv)
    async with link:
        with pytest.raises(MissionUploadError) as info:
            await replace_mission(client, PLAN)
    assert str(info.value) == ("mission read back from the vehicle differs from the upload: "
                               "item 2: z 100 m uploaded, 55 m on the vehicle")
    assert info.value.step == "verify"


async def test_invalid_items_are_never_sent(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4")
    link, client = await _client(fv)
    bad = list(PLAN)
    bad[2] = replace(bad[2], x=0, y=0)
    async with link:
        with pytest.raises(MissionUploadError, match="mission not uploaded: item 2 "
                                                     r"\(command 16\): position 0/0"):
            await replace_mission(client, bad)
    assert not [m for m in fv.seen if m.get_type() == "MISSION_COUNT"]
