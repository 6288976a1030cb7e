"""``companion upload`` through the fault relay, and a companion killed mid-upload.

The stub runs at speedup 1 so that its protocol timers are the real autopilots' (PX4
re-requests after 250 ms and gives up after 5 s; ArduPilot after 1 s and 8 s). The
companion is a separate process (``python -m companion upload``) behind the relay; the test
looks at the vehicle over a second, clean link.
"""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
import time
from pathlib import Path

import pytest

from companion.commands import command_long
from companion.config import load_vehicle, load_world
from companion.errors import MissionUploadError
from companion.frames import frame_for_world
from companion.messages import Flavour, MissionItem
from companion.mission_items import item_mismatches
from companion.readback import Storage
from companion.upload import replace_mission
from companion.upload_cmd import _plan
from tests.faults.relay import Faults
from tests.integration.conftest import run_companion
from tests.reliability.harness import (
    REPO,
    WORLD,
    StubRig,
    clean_client,
    old_mission_items,
    start_rig,
)

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

FLAVOURS = ["px4", "ardupilot"]
#: Short start-up so the vehicle can fly its old mission without a 20 s ArduPilot warm-up.
FAST_BOOT = ("--warmup-s", "1", "--boot-s", "0.5")


def planned_items(flavour: str) -> list[MissionItem]:
    """What ``companion upload WORLD`` plans, numbered for the vehicle."""
    world = load_world(WORLD)
    frame = frame_for_world(world)
    args = argparse.Namespace(waypoints="raw", fence=False, fence_shape="polygon",
                              no_takeoff=False, finish=None)
    prepared = _plan(world, load_vehicle(None), world.start_m, frame, args, airborne=False)
    from companion.mission_items import for_vehicle

    fl = Flavour.ARDUPILOT if flavour == "ardupilot" else Flavour.PX4
    return list(for_vehicle(prepared.items, fl, prepared.home))


async def vehicle_mission(rig: StubRig, wait_s: float = 10.0) -> list[MissionItem]:
    """The vehicle's mission over the clean link. A vehicle refuses downloads while an
    abandoned upload is still open (until its own timeout: PX4 5 s, ArduPilot 8 s)."""
    deadline = time.monotonic() + wait_s
    async with clean_client(rig) as client:
        while True:
            try:
                return list((await client.download()).items)
            except MissionUploadError:
                if time.monotonic() > deadline:
                    raise
                await asyncio.sleep(0.5)


def same_mission(flavour: str, want: list[MissionItem], got: list[MissionItem]) -> list[str]:
    skip = 1 if flavour == "ardupilot" else 0
    if len(want) != len(got):
        return [f"{len(got)} items, expected {len(want)}"]
    # the stub's PX4 flavour reads back what real PX4 stores (companion.readback)
    storage = Storage.PX4 if flavour == "px4" else Storage.GENERIC
    return item_mismatches(want[skip:], got[skip:], storage=storage)


@pytest.fixture
def rigs():  # type: ignore[no-untyped-def]
    started: list[StubRig] = []
    yield started
    for rig in started:
        rig.stop()


async def test_upload_through_20_percent_loss_each_way(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await both(upload_20, rigs, tmp_path)


async def both(case, rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """Run a case for both flavours at once (each has its own stub, relay and ports)."""
    await asyncio.gather(*(case(rigs, tmp_path / f, f) for f in FLAVOURS))


async def upload_20(rigs, tmp_path: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp_path.mkdir()
    rig = start_rig(tmp_path, flavour, a2b=Faults(drop=0.2), b2a=Faults(drop=0.2), seed=1)
    rigs.append(rig)
    rc, out, err = await run_companion("upload", str(WORLD), "--connect", rig.lossy_url,
                                       "--tlog", str(tmp_path / "up.tlog"), timeout_s=45)
    st = rig.relay.stats()
    print(f"\n[{flavour} 20% loss] rc {rc}; relay dropped {st.a2b.dropped}/{st.a2b.received} "
          f"vehicle->companion, {st.b2a.dropped}/{st.b2a.received} companion->vehicle\n"
          + "\n".join(line for line in out.splitlines() if line.startswith("mission")))
    assert rc == 0, err + out
    assert st.b2a.dropped > 0 and st.a2b.dropped > 0
    got = await vehicle_mission(rig)
    assert same_mission(flavour, planned_items(flavour), got) == []


def flying(report: dict[str, object]) -> bool:
    state = report["final_state"]
    assert isinstance(state, dict)
    return bool(state["armed"]) and state["mode"] == "MISSION"


async def start_flying_old_mission(rig: StubRig) -> list[MissionItem]:
    """Upload the old mission over the clean link, arm and start it; wait until it flies."""
    old = old_mission_items(rig.flavour)
    async with clean_client(rig) as client:
        await replace_mission(client, old)
        link = client.link
        deadline = time.monotonic() + 10.0
        while True:  # arming is refused until the (short) warm-up is over
            ack = await command_long(link, 400, 1.0, what="arm")
            if ack.result == 0:
                break
            assert time.monotonic() < deadline, f"arming refused: {ack}"
            await asyncio.sleep(0.3)
        ack = await command_long(link, 300, 0.0, 0.0, what="MISSION_START")
        assert ack.result == 0, ack
    deadline = time.monotonic() + 5.0
    while not flying(rig.report()):
        assert time.monotonic() < deadline, rig.report()
        await asyncio.sleep(0.1)
    return old


async def test_upload_through_60_percent_loss_fails_cleanly(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await both(upload_60, rigs, tmp_path)


async def upload_60(rigs, tmp_path: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp_path.mkdir()
    rig = start_rig(tmp_path, flavour, a2b=Faults(drop=0.6), b2a=Faults(drop=0.6), seed=2,
                    stub_args=FAST_BOOT)
    rigs.append(rig)
    old = await start_flying_old_mission(rig)
    gen = rig.fresh_report()["mission"]["generation"]
    rc, out, err = await run_companion("upload", str(WORLD), "--connect", rig.lossy_url,
                                       "--tlog", str(tmp_path / "up.tlog"), timeout_s=50)
    message = err.strip().splitlines()[-1] if err.strip() else out
    print(f"\n[{flavour} 60% loss] rc {rc}: {message}")
    assert rc == 2, out + err
    assert message.startswith("companion upload: error: "), message
    assert "within" in message or "rejected" in message or "denied" in message, message
    assert "Traceback" not in err
    # The vehicle still flies its previous mission, unchanged.
    report = rig.fresh_report()
    assert flying(report), report["final_state"]
    assert report["mission"]["generation"] == gen
    assert same_mission(flavour, old, await vehicle_mission(rig)) == []


async def test_companion_killed_mid_upload_leaves_the_old_mission(  # type: ignore[no-untyped-def]
        rigs, tmp_path: Path) -> None:
    await both(killed_mid_upload, rigs, tmp_path)


async def killed_mid_upload(rigs, tmp_path: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp_path.mkdir()
    # 150 ms each way: a 7-item upload takes over 2 s, long enough to kill it half-way.
    # Speedup 4: the stub's protocol timers run 4x faster, so it gives the abandoned upload
    # up after 1.25 s (PX4) / 2 s (ArduPilot) of wall time instead of 5 s / 8 s.
    slow = Faults(delay_s=0.15)
    rig = start_rig(tmp_path, flavour, a2b=slow, b2a=slow, stub_args=FAST_BOOT, speedup=4)
    rigs.append(rig)
    old = await start_flying_old_mission(rig)
    gen = rig.fresh_report()["mission"]["generation"]
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion", "upload", str(WORLD), "--connect", rig.lossy_url,
        "--tlog", str(tmp_path / "killed.tlog"), cwd=str(REPO),
        stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 20.0
        items_sent = 0
        while items_sent < 2:  # MISSION_ITEM_INT frames that reached the vehicle
            assert time.monotonic() < deadline, rig.relay.stats()
            assert proc.returncode is None, "the upload finished before it could be killed"
            await asyncio.sleep(0.02)
            items_sent = rig.relay.stats().b2a.forwarded_by_msgid.get(73, 0)
        proc.send_signal(signal.SIGKILL)
        await proc.wait()
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    print(f"\n[{flavour}] companion SIGKILLed after {items_sent} items reached the vehicle")
    assert items_sent < len(planned_items(flavour))
    report = rig.fresh_report()
    assert report["mission"]["generation"] == gen
    assert flying(report), report["final_state"]
    got = await vehicle_mission(rig)  # the stub refuses downloads while the upload is open
    assert same_mission(flavour, old, got) == []
    assert rig.fresh_report()["mission"]["generation"] == gen
