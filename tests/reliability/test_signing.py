"""MAVLink 2 signing between the companion and the stub, tested both ways.

With the same key on both sides everything works; unsigned or wrongly signed frames —
injected through the relay from the real peer's address, each addressed to its target and
able to change state — are dropped and counted on both sides (companion: ``Link.stats``;
stub: the count it logs at exit). A companion without the key cannot upload to a keyed
stub, and a keyed companion does not accept an unkeyed stub.
"""

from __future__ import annotations

import asyncio
import re
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.errors import MissionUploadError
from companion.link import Link, LinkConfig
from companion.mission_items import item_mismatches
from companion.upload import MissionClient, TransferTiming, replace_mission
from tests.reliability.harness import StubRig, old_mission_items, start_rig

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

KEY = bytes(range(32))
OTHER_KEY = bytes(range(100, 132))
N_BAD = 40  # of each kind, per direction


@pytest.fixture
def rigs():  # type: ignore[no-untyped-def]
    started: list[StubRig] = []
    yield started
    for rig in started:
        rig.stop()


def codec(system: int, component: int, key: bytes | None) -> mav.MAVLink:
    c = mav.MAVLink(None, srcSystem=system, srcComponent=component)
    if key is not None:
        c.signing.secret_key = key
        c.signing.sign_outgoing = True
        c.signing.link_id = 9
        c.signing.timestamp = int((time.time() - 1_420_070_400) * 100_000)
    return c


def bad_frames(system: int, component: int, make: object) -> list[bytes]:
    """N_BAD unsigned and N_BAD wrongly signed copies of the messages ``make()`` builds."""
    out: list[bytes] = []
    for key in (None, OTHER_KEY):
        c = codec(system, component, key)
        for _ in range(N_BAD):
            out.append(bytes(make().pack(c)))  # type: ignore[operator]
    return out


def stub_signing_counts(rig: StubRig) -> tuple[int, int]:
    rig.proc.terminate()
    _, err = rig.proc.communicate(timeout=10)
    found = re.search(rb"signing: (\d+) unsigned frames rejected, (\d+) with a bad signature",
                      err)
    assert found, err.decode()
    return int(found.group(1)), int(found.group(2))


async def test_signed_both_ways_and_bad_frames_dropped_and_counted(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = start_rig(tmp_path, "ardupilot", speedup=5, stub_args=("--signing-key", KEY.hex()))
    rigs.append(rig)
    mission = old_mission_items("ardupilot")
    async with await Link.open(LinkConfig(url=rig.lossy_url, signing_key=KEY,
                                          tlog_path=None)) as link:
        await link.wait_vehicle(10.0)
        client = MissionClient(link)
        rep = await replace_mission(client, mission)
        assert rep.verified
        clean = link.stats()
        assert clean.unsigned_rejected == 0 and clean.bad_signatures == 0
        # companion <- "stub": a MISSION_ACK(ERROR) for us during an upload would fail it;
        # unsigned and wrongly signed, it must be dropped
        for frame in bad_frames(1, 1, lambda: mav.MAVLink_mission_ack_message(1, 191, 1, 0)):
            rig.relay.inject("a2b", frame)
        # stub <- "companion": MISSION_CLEAR_ALL addressed to the stub would clear it
        for frame in bad_frames(1, 191, lambda: mav.MAVLink_mission_clear_all_message(1, 1, 255)):
            rig.relay.inject("b2a", frame)
        await asyncio.sleep(0.5)
        rep = await replace_mission(client, mission)  # still works, signed
        assert rep.verified
        got = (await client.download()).items
        stats = link.stats()
    assert item_mismatches(mission[1:], got[1:]) == [] and len(got) == len(mission)
    assert stats.unsigned_rejected >= N_BAD
    assert stats.bad_signatures >= N_BAD
    unsigned, badsig = stub_signing_counts(rig)
    print(f"\n[signing] companion rejected {stats.unsigned_rejected} unsigned and "
          f"{stats.bad_signatures} badly signed frames; stub rejected {unsigned} unsigned and "
          f"{badsig} badly signed; signed uploads verified before and after")
    assert unsigned >= N_BAD and badsig >= N_BAD


async def test_a_companion_without_the_key_cannot_upload(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = start_rig(tmp_path, "px4", speedup=5, stub_args=("--signing-key", KEY.hex()))
    rigs.append(rig)
    mission = old_mission_items("px4")
    async with await Link.open(LinkConfig(url=rig.lossy_url, tlog_path=None)) as link:
        await link.wait_vehicle(10.0)  # signed frames are readable without the key
        client = MissionClient(link, timing=TransferTiming(ack_timeout_s=0.3))
        with pytest.raises(MissionUploadError, match=r"no MISSION_REQUEST\(_INT\) for seq 0 "
                                                     r"or MISSION_ACK after MISSION_COUNT"):
            await client.upload(mission)
    unsigned, _ = stub_signing_counts(rig)
    assert unsigned >= 6  # MISSION_COUNT and its 5 retries, plus heartbeats


async def test_a_keyed_companion_ignores_an_unsigned_vehicle(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = start_rig(tmp_path, "px4", speedup=5)
    rigs.append(rig)
    async with await Link.open(LinkConfig(url=rig.lossy_url, signing_key=KEY,
                                          tlog_path=None)) as link:
        with pytest.raises(TimeoutError, match="no autopilot HEARTBEAT from system 1"):
            await link.wait_vehicle(2.0)
        assert link.stats().unsigned_rejected >= 2
