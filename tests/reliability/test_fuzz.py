"""Hostile input at the stub's and the companion's MAVLink handling (tests/faults/fuzz.py).

The fuzz frames are injected through the relay, so they arrive from the same address as
the real peer's frames and interleave with a live conversation. Afterwards: the process is
alive and answers (heartbeats, mission protocol), nothing changed state (mission, arming,
mode), and the stub counted no internal error. The number of frames tried is printed.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from companion import messages as m
from companion.errors import LinkTimeoutError, MissionUploadError
from companion.link import Link, LinkConfig
from companion.mission_items import item_mismatches
from companion.upload import MissionClient, replace_mission
from tests.faults.fuzz import FrameFuzzer
from tests.reliability.harness import StubRig, clean_client, old_mission_items, start_rig

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

FLAVOURS = ("px4", "ardupilot")
SEEDS = {"px4": 1, "ardupilot": 2}
FRAMES_PER_TARGET = 20000
BURST = 60  # frames per 10 ms: ~6000/s, what a saturated 57600-baud radio carries x 30


@pytest.fixture
def rigs():  # type: ignore[no-untyped-def]
    started: list[StubRig] = []
    yield started
    for rig in started:
        rig.stop()


async def inject(rig: StubRig, fuzzer: FrameFuzzer, direction: str, n: int) -> None:
    for k in range(0, n, BURST):
        for _ in range(min(BURST, n - k)):
            rig.relay.inject(direction, fuzzer.next())
        await asyncio.sleep(0.01)


async def flushed(rig: StubRig, direction: str, read: Callable[[], int] | None = None,
                  timeout_s: float = 30.0) -> None:
    """Wait until the relay thread has sent every injected frame, then a little longer for
    the receiver to read them. ``inject`` only queues them, and on a loaded machine the relay
    thread ran behind: without the wait the checks after the fuzz ran while it went on.
    ``read``, when given, counts what the receiver has read; the wait ends when it stops
    growing."""
    deadline = time.monotonic() + timeout_s
    while True:
        st = getattr(rig.relay.stats(), direction)
        if st.injected_sent >= st.injected:
            break
        assert time.monotonic() < deadline, \
            f"relay sent {st.injected_sent} of {st.injected} injected frames in {timeout_s} s"
        await asyncio.sleep(0.05)
    seen = -1
    while True:  # the receiver's socket buffer, read by its own loop
        await asyncio.sleep(0.5)
        now = read() if read is not None else 0
        if now == seen:
            return
        assert time.monotonic() < deadline, f"the receiver still reading after {timeout_s} s"
        seen = now


async def fuzz_stub(rigs, tmp: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp.mkdir()
    rig = start_rig(tmp, flavour, speedup=5)
    rigs.append(rig)
    mission = old_mission_items(flavour)
    async with clean_client(rig) as client:
        await replace_mission(client, mission)
        before = rig.fresh_report()
        # the fuzz frames claim to come from a companion (1/191) and target the stub (1/1)
        fuzzer = FrameFuzzer(target=(1, 1), sender=(1, 191), seed=SEEDS[flavour])
        t0 = time.monotonic()
        await inject(rig, fuzzer, "b2a", FRAMES_PER_TARGET)
        fuzz_s = time.monotonic() - t0
        await flushed(rig, "b2a")
        assert rig.proc.poll() is None, "the stub died"
        # still answering: a fresh heartbeat, then the mission protocol
        await client.link.recv(m.Heartbeat, what="HEARTBEAT after the fuzz", timeout_s=3.0,
                               source=(1, 1))
        got = (await client.download()).items
        after = rig.fresh_report()
        # and a new upload still works
        await replace_mission(client, mission[:-1])
        await replace_mission(client, mission)
    report = rig.report()
    print(f"\n[{flavour} stub] {sum(fuzzer.counts.values())} frames in {fuzz_s:.1f} s: "
          f"{dict(sorted(fuzzer.counts.items()))}; internal errors {report['internal_errors']}")
    assert report["internal_errors"] == 0
    assert item_mismatches(mission[1 if flavour == "ardupilot" else 0:],
                           got[1 if flavour == "ardupilot" else 0:],
                           storage=client.storage) == []
    assert len(got) == len(mission)
    for key in ("armed", "mode", "on_ground"):
        assert after["final_state"][key] == before["final_state"][key], key
    assert after["mission"]["generation"] == before["mission"]["generation"]


async def test_fuzzing_the_stub_changes_nothing(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await asyncio.gather(*(fuzz_stub(rigs, tmp_path / f, f) for f in FLAVOURS))


async def fuzz_companion(rigs, tmp: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp.mkdir()
    # Speedup 1: the stub's protocol timers are the real ones (ArduPilot gives an upload up
    # after 8 s). At speedup 5 they are 5x shorter, and the fuzz (6000 datagrams/s through
    # an in-process relay thread, sharing the GIL with the companion's loop) delayed the
    # companion's answers past them now and then.
    rig = start_rig(tmp, flavour, speedup=1)
    rigs.append(rig)
    mission = old_mission_items(flavour)
    async with await Link.open(LinkConfig(url=rig.lossy_url, tlog_path=None)) as link:
        vehicle = await link.wait_vehicle(10.0)
        client = MissionClient(link)
        # the fuzz frames claim to come from the vehicle (1/1) and target the companion
        fuzzer = FrameFuzzer(target=(1, 191), sender=(1, 1), seed=SEEDS[flavour])
        fuzz = asyncio.create_task(inject(rig, fuzzer, "a2b", FRAMES_PER_TARGET))
        uploads = timeouts = 0
        try:
            while not fuzz.done():  # uploads and read-backs while the fuzz goes on
                try:
                    await replace_mission(client, mission if uploads % 2 else mission[:-1])
                except (MissionUploadError, LinkTimeoutError):
                    # a transfer that times out under the flood on a starved machine (seen
                    # beside two CPU hogs: no MISSION_ITEM_INT seq 0 in 5 x 1.5 s) is not
                    # a change; what the fuzz must not do is corrupt: checked below
                    timeouts += 1
                    continue
                uploads += 1
        finally:
            await fuzz
        await flushed(rig, "a2b", read=lambda: link.stats().bad_frames)
        stats = link.stats()
        assert link.is_open and link.vehicle == vehicle
        await link.recv(m.Heartbeat, what="HEARTBEAT after the fuzz", timeout_s=3.0,
                        source=(1, 1))
        rep = await replace_mission(client, mission)
        assert rep.verified
    async with clean_client(rig) as clean:
        got = (await clean.download()).items
        storage = clean.storage
    skip = 1 if flavour == "ardupilot" else 0
    assert item_mismatches(mission[skip:], got[skip:], storage=storage) == [] \
        and len(got) == len(mission)
    print(f"\n[{flavour} companion] {sum(fuzzer.counts.values())} frames during {uploads} "
          f"verified uploads ({timeouts} timed out); link counted {stats.bad_frames} bad frames, "
          f"{stats.unknown_messages} unknown messages, {stats.packets_received} decoded")
    # Beside two CPU hogs the flood fills the companion's socket buffer and the kernel drops
    # most of the vehicle's replies too, so every transfer during it may fail (seen: one
    # ArduPilot attempt, 5 x 1.5 s without a MISSION_REQUEST): what must hold is that one
    # overlapped the flood and that the one after it verified (and a clean download agrees)
    assert uploads + timeouts >= 1, "no transfer overlapped the fuzz"
    assert stats.bad_frames > 0


async def test_fuzzing_the_companion_changes_nothing(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await asyncio.gather(*(fuzz_companion(rigs, tmp_path / f, f) for f in FLAVOURS))


async def test_a_truncated_datagram_does_not_swallow_the_next_one() -> None:
    """Found by the companion fuzz run: over UDP a partial frame left by one datagram ate
    the start of the next (valid) one, so hostile datagrams destroyed real traffic."""
    import socket

    from pymavlink.dialects.v20 import ardupilotmega as mav

    from tests.integration.conftest import free_udp_port

    port = free_udp_port()
    codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    beat = bytes(mav.MAVLink_heartbeat_message(1, 12, 0, 0, 4, 3).pack(codec))
    async with await Link.open(LinkConfig(url=f"udpin:127.0.0.1:{port}", tlog_path=None)) as link:
        with link.subscribe(m.Heartbeat, source=(1, 1)) as sub, \
                socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for _ in range(20):
                s.sendto(beat[:7], ("127.0.0.1", port))  # a cut-off frame ...
                s.sendto(beat, ("127.0.0.1", port))  # ... then a whole one
            got = 0
            with contextlib.suppress(TimeoutError):
                while got < 20:
                    await sub.get(1.0)
                    got += 1
        assert got == 20, f"only {got} of 20 heartbeats decoded"
        assert link.stats().bad_frames >= 20
