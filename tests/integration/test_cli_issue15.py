"""Issue 15 against a vehicle: Ctrl-C during upload, the world's placement, mission files,
rally points, download, status and abort (SITL stub, both flavours), a serial link, and
Ctrl-C of ``bench --jobs 2``. Separate processes, 127.0.0.1, free ports, all stopped."""

from __future__ import annotations

import asyncio
import contextlib
import os
import signal
import subprocess
import sys
import time
import tty
from collections.abc import AsyncIterator, Callable, Coroutine
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from companion.config import load_world
from companion.frames import LocalFrame, frame_for_world
from companion.messages import MissionItem
from companion.mission_files import read_qgc_plan, write_qgc_plan
from companion.mission_items import HomeLocation
from tests.integration.conftest import REPO, free_udp_port, run_companion
from tests.integration.fake_vehicle import CANCELLED, FakeVehicle, Item

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(90)]

WORLDS = REPO / "configs" / "worlds"
WORLD = str(WORLDS / "default.yaml")
CANBERRA = (-35.2809, 149.1300)


async def _start_companion(*args: str) -> asyncio.subprocess.Process:
    return await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion", *args, cwd=str(REPO),
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)


async def _finish(proc: asyncio.subprocess.Process, timeout_s: float) -> tuple[int, str, str]:
    try:
        out, err = await asyncio.wait_for(proc.communicate(), timeout_s)
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode is not None
    return proc.returncode, out.decode(), err.decode()


async def _until(cond: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        await asyncio.sleep(0.01)


# -- item 2: Ctrl-C during upload --------------------------------------------------------------
async def test_ctrl_c_during_a_px4_upload_cancels_it_and_says_the_old_mission_stays(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    fv: FakeVehicle = await fake(flavour="px4", stall_at_item=3)
    proc = await _start_companion("upload", WORLD, "--connect", f"udpout:127.0.0.1:{fv.port}",
                                  "--tlog", str(tmp_path / "x.tlog"))
    await _until(lambda: fv._upload is not None and len(fv._upload["items"]) == 3, 30,
                 "the upload to reach item 3")
    proc.send_signal(signal.SIGINT)
    rc, _out, err = await _finish(proc, 15)
    assert rc == 130, err
    assert fv.cancels == [CANCELLED]  # MISSION_ACK OPERATION_CANCELLED reached the vehicle
    assert ("interrupted during the mission upload: cancelled on the vehicle (MISSION_ACK "
            "CANCELLED); its uploads are atomic, so it keeps its previous mission") in err
    assert err.rstrip().endswith("companion upload: interrupted")
    assert fv.plans[0] == [] and fv._upload is None


async def test_ctrl_c_during_an_ardupilot_upload_restores_the_previous_mission(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    fv: FakeVehicle = await fake(flavour="ardupilot", stall_at_item=4)
    old = [fv.plans[0][0]] + [Item(s, 6, 16, 0, 1, 0, 0, 0, 0, 473970000 + s, 85450000, 50.0, 0)
                              for s in (1, 2, 3, 4, 5, 6, 7)]
    fv.plans[0] = list(old)
    proc = await _start_companion("upload", WORLD, "--connect", f"udpout:127.0.0.1:{fv.port}",
                                  "--tlog", str(tmp_path / "x.tlog"))
    await _until(lambda: fv._upload is not None and len(fv._upload["items"]) == 4, 30,
                 "the upload to reach item 4")
    mixed = [(i.command, i.x) for i in fv.plans[0]]
    assert mixed != [(i.command, i.x) for i in old]  # ArduPilot: items 1-3 already replaced
    proc.send_signal(signal.SIGINT)
    fv.stall_at_item = None  # the restore may go through
    rc, _out, err = await _finish(proc, 30)
    assert rc == 130, err
    assert fv.cancels[0] == CANCELLED
    assert "writes items as they arrive, so restoring the previous 8 items" in err
    assert "the previous mission (8 items) was restored on the vehicle" in err
    assert [(i.command, i.x, i.y) for i in fv.plans[0][1:]] == \
        [(i.command, i.x, i.y) for i in old[1:]]


# -- item 6: the world's placement against the vehicle --------------------------------------------
async def test_upload_refuses_a_vehicle_far_from_the_world(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    fv: FakeVehicle = await fake(flavour="px4", lat_deg=CANBERRA[0], lon_deg=CANBERRA[1])
    rc, out, err = await run_companion("upload", WORLD, "--connect",
                                       f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "x.tlog"))
    assert rc == 4, err
    assert "km outside the bounds of world 'default', placed by its origin; limit 5 km" in err
    km = float(err.split(" km outside the bounds")[0].rsplit(" ", 1)[1])
    assert 16_400 < km < 16_600, km  # Zurich to Canberra on the great circle, not the plane
    assert "Nothing was uploaded" in err and fv.plans[0] == []
    assert not any(m.get_type() == "MISSION_COUNT" for m in fv.seen)
    rc, out, err = await run_companion("upload", WORLD, "--no-origin-check", "--connect",
                                       f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "y.tlog"))
    assert rc == 0, err
    assert "origin: not checked (--no-origin-check)" in out and fv.plans[0]


async def test_world_without_origin_warns_on_its_own_line_and_can_be_placed_at_the_vehicle(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    data = yaml.safe_load((WORLDS / "default.yaml").read_text())
    del data["origin"]
    world = tmp_path / "no_origin.yaml"
    world.write_text(yaml.safe_dump(data))
    fv: FakeVehicle = await fake(flavour="px4", lat_deg=CANBERRA[0], lon_deg=CANBERRA[1],
                                 alt_m=580.0)
    rc, _out, err = await run_companion("upload", str(world), "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 4
    assert err.splitlines()[0] == (
        "companion upload: warning: world 'default' has no origin: placed at the default "
        "47.3977, 8.5456 (the simulators' default location); add origin: to the world file, "
        "or use --origin-from-vehicle")
    assert "placed by the default origin 47.3977, 8.5456 (the world file has none)" in err
    rc, out, err = await run_companion("upload", str(world), "--origin-from-vehicle",
                                       "--connect", f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "y.tlog"))
    assert rc == 0, err
    assert "warning" not in err
    assert "origin: world start placed at the vehicle's position -35.2809000, 149.1300000" in out
    takeoff = fv.plans[0][0]
    frame = LocalFrame(CANBERRA[0], CANBERRA[1], 580.0)
    dx, dy = frame.to_local(takeoff.x / 1e7, takeoff.y / 1e7)
    assert takeoff.command == 22 and abs(dx) < 1.0 and abs(dy) < 1.0


# -- item 7: mission files against the world; fence and rally not dropped silently ---------------
async def test_mission_file_is_checked_against_the_world_bounds(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plan = tmp_path / "m.plan"
    rc, _out, err = await run_companion("plan", WORLD, "--qgc", str(plan), "--fence")
    assert rc == 0, err
    small = yaml.safe_load((WORLDS / "default.yaml").read_text())
    small.update(bounds=[0, 0, 3000, 4000], goal=[2500, 2000], obstacles=[])
    small_world = tmp_path / "small.yaml"
    small_world.write_text(yaml.safe_dump(small))
    fv: FakeVehicle = await fake(flavour="px4")
    rc, _out, err = await run_companion("upload", str(small_world), "--mission", str(plan),
                                        "--connect", f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 4
    assert "is outside the bounds [0.0, 0.0, 3000.0, 4000.0] of world 'default'" in err
    assert fv.plans[0] == [] and fv.plans[1] == []
    rc, out, err = await run_companion("upload", WORLD, "--mission", str(plan), "--connect",
                                       f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "y.tlog"))
    assert rc == 0, err
    assert ("fence: the file's 192 fence items are NOT uploaded (pass --fence to upload them)"
            in out.splitlines())
    assert fv.plans[0] and fv.plans[1] == []
    rc, out, err = await run_companion("upload", WORLD, "--mission", str(plan), "--fence",
                                       "--connect", f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "z.tlog"))
    assert rc == 0, err
    assert len(fv.plans[1]) == 192


async def test_rally_points_upload(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    frame = frame_for_world(load_world(WORLD))
    items = [MissionItem(seq=i, frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7),
                         z=100.0)
             for i, (lat, lon) in enumerate(frame.to_latlon(x, 3800.0) for x in (500, 5500))]
    rally = [MissionItem(seq=i, frame=6, command=5100, x=round(lat * 1e7), y=round(lon * 1e7),
                         z=80.0, mission_type=2)
             for i, (lat, lon) in enumerate(frame.to_latlon(x, 3900.0) for x in (600, 5400))]
    plan = tmp_path / "r.plan"
    lat0, lon0 = frame.to_latlon(500.0, 3800.0)
    write_qgc_plan(plan, items, rally=rally, home=HomeLocation(lat0, lon0, 488.0))
    assert len(read_qgc_plan(plan).rally) == 2
    fv: FakeVehicle = await fake(flavour="px4")
    rc, out, err = await run_companion("upload", WORLD, "--mission", str(plan), "--rally",
                                       "--connect", f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "x.tlog"))
    assert rc == 0, err
    assert [line for line in out.splitlines() if line.startswith("rally: 2 items uploaded")]
    assert [(i.command, i.x, i.y) for i in fv.plans[2]] == [(r.command, r.x, r.y) for r in rally]


# -- the SITL stub ---------------------------------------------------------------------------
@dataclass
class Stub:
    port: int
    proc: subprocess.Popen[bytes]

    @property
    def url(self) -> str:
        return f"udpin:127.0.0.1:{self.port}"


@pytest.fixture
async def stub(tmp_path: Path) -> AsyncIterator[Callable[..., Coroutine[Any, Any, Stub]]]:
    """``await stub(flavour)`` runs ``python -m sitl_stub`` sending to a free port."""
    procs: list[subprocess.Popen[bytes]] = []

    async def start(flavour: str, *, vehicle: str | None = None,
                    world: str = WORLD) -> Stub:
        port = free_udp_port()
        extra = ["--vehicle", vehicle] if vehicle else []
        proc = subprocess.Popen(
            [sys.executable, "-m", "sitl_stub", "--world", world, "--connect",
             f"udpout:127.0.0.1:{port}", "--flavour", flavour, "--speedup", "10",
             "--log-level", "WARNING", *extra],
            cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(proc)
        return Stub(port, proc)

    yield start
    for proc in procs:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_status_and_abort_against_the_stub(stub, flavour: str, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    s = await stub(flavour)
    rc, out, err = await run_companion("upload", WORLD, "--fence", "--connect", s.url,
                                       "--tlog", str(tmp_path / "u.tlog"), timeout_s=60)
    assert rc == 0, err
    rc, out, err = await run_companion("status", "--connect", s.url, "--tlog",
                                       str(tmp_path / "s.tlog"), timeout_s=60)
    assert rc == 0, err
    lines = out.splitlines()
    assert lines[0].startswith(f"vehicle 1/1: {flavour} ")
    beat = next(line for line in lines if line.startswith("heartbeat: "))
    boot_mode = "AUTO.LOITER" if flavour == "px4" else "MANUAL"  # after boot, fixed wing
    assert f"mode {boot_mode} " in beat and "disarmed" in beat
    assert any(line.startswith("position: 47.") and "m AMSL" in line for line in lines)
    assert any(line.startswith("home: 47.") for line in lines)
    assert "battery: 12.60 V, 100 % remaining" in lines
    planned = run_lines = [line for line in lines if line.startswith("mission: ")]
    assert planned and " items; current item " in run_lines[0]
    assert "fence: 192 items" in lines and "rally: 0 points" in lines
    for action, mode in (("rtl", "AUTO.RTL" if flavour == "px4" else "RTL"),
                         ("hold", "AUTO.LOITER" if flavour == "px4" else "LOITER")):
        rc, out, err = await run_companion("abort", action, "--connect", s.url, "--tlog",
                                           str(tmp_path / f"{action}.tlog"), timeout_s=60)
        assert rc == 0, err
        assert out.splitlines()[-1] == f"{action}: confirmed, the heartbeat reports {mode}"
    rc, out, err = await run_companion("abort", "land", "--connect", s.url, "--tlog",
                                       str(tmp_path / "land.tlog"), timeout_s=60)
    if flavour == "px4":
        assert rc == 0, err
        assert out.splitlines()[-1] == "land: confirmed, the heartbeat reports AUTO.LAND"
    else:  # ArduPlane has no LAND mode; the stub has no landing sequence to start
        assert rc == 6, err
        assert "vehicle refused land (DO_LAND_START" in err


async def test_download_saves_home_altitude_and_cruise_speed_and_prints_counts(  # type: ignore[no-untyped-def]
        stub, tmp_path: Path) -> None:
    s = await stub("px4")
    rc, _out, err = await run_companion("upload", WORLD, "--fence", "--connect", s.url,
                                        "--tlog", str(tmp_path / "u.tlog"), timeout_s=60)
    assert rc == 0, err
    saved = tmp_path / "v.plan"
    rc, out, err = await run_companion(
        "download", "--connect", s.url, "--out", str(saved), "--vehicle",
        str(REPO / "configs" / "vehicles" / "multirotor.yaml"), "--tlog",
        str(tmp_path / "d.tlog"), timeout_s=60)
    assert rc == 0, err
    assert "fence: 192 items" in out and len(out.splitlines()) < 12  # counts, not 192 items
    assert "cruise speed: 10 m/s (from " in out
    import json

    doc = json.loads(saved.read_text())
    assert doc["mission"]["cruiseSpeed"] == 10.0
    home = doc["mission"]["plannedHomePosition"]
    assert home[0] == pytest.approx(47.4156876, abs=1e-6) and home[2] == pytest.approx(488.0)


# -- item 10: a serial link (a pseudo-terminal carrying real MAVLink to the stub) ----------------
class _PtyRelay(asyncio.DatagramProtocol):
    """Bytes between a pty master and the stub's UDP link (the stub sends to our port)."""

    def __init__(self, master: int) -> None:
        self.master = master
        self.peer: Any = None
        self.transport: asyncio.DatagramTransport | None = None
        self.to_serial = 0
        self.from_serial = 0

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.peer = addr
        os.write(self.master, data)
        self.to_serial += len(data)

    def on_serial(self) -> None:
        try:
            data = os.read(self.master, 4096)
        except OSError:
            return
        if data and self.transport is not None and self.peer is not None:
            self.transport.sendto(data, self.peer)
            self.from_serial += len(data)


async def test_status_over_a_serial_link(stub, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    master, slave = os.openpty()
    tty.setraw(slave)
    device = os.ttyname(slave)
    loop = asyncio.get_running_loop()
    relay = _PtyRelay(master)
    port = free_udp_port()
    transport, _ = await loop.create_datagram_endpoint(lambda: relay,
                                                       local_addr=("127.0.0.1", port))
    relay.transport = transport
    loop.add_reader(master, relay.on_serial)
    try:
        s = await stub("ardupilot")
        # the stub sends to s.port: bridge that port to the pty instead of a companion
        transport.close()
        transport, _ = await loop.create_datagram_endpoint(lambda: relay,
                                                           local_addr=("127.0.0.1", s.port))
        relay.transport = transport
        rc, out, err = await run_companion("status", "--connect", device, "--baud", "921600",
                                           "--tlog", str(tmp_path / "s.tlog"), timeout_s=60)
        assert rc == 0, err
        assert f"waiting for the autopilot (system 1) on serial:{device}:921600" in err
        assert out.startswith(f"vehicle 1/1: ardupilot (autopilot 3, MAV_TYPE 1) on "
                              f"serial:{device}:921600")
        assert "home: 47." in out and "mission: 0 items" in out
        assert relay.from_serial > 100 and relay.to_serial > 1000
    finally:
        loop.remove_reader(master)
        transport.close()
        os.close(master)
        os.close(slave)


# -- item 8: Ctrl-C stops bench --jobs 2 -------------------------------------------------------
def test_ctrl_c_stops_bench_with_two_jobs_promptly(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "companion", "bench", "--suite", "all", "--jobs", "2",
         "--seeds", "3", "--no-plots", "--no-progress", "--out", str(tmp_path / "b")],
        cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        time.sleep(6.0)  # imports, world generation, both workers busy
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        started = time.monotonic()
        _out, err = proc.communicate(timeout=20)
        stopped_s = time.monotonic() - started
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == 130, err
    assert stopped_s < 10.0, stopped_s
    assert b"companion bench: interrupted" in err and b"Traceback" not in err
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):  # no worker left behind in the group
        os.killpg(proc.pid, 0)
    assert not (tmp_path / "b" / "summary.json").exists()


async def test_mission_file_without_world_is_refused_far_from_the_vehicle(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    plan = tmp_path / "m.plan"
    rc, _out, err = await run_companion("plan", WORLD, "--qgc", str(plan))
    assert rc == 0, err
    fv: FakeVehicle = await fake(flavour="px4", lat_deg=CANBERRA[0], lon_deg=CANBERRA[1])
    rc, _out, err = await run_companion("upload", "--mission", str(plan), "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 4
    assert "km from the nearest position of" in err and "Nothing was uploaded" in err
    assert fv.plans[0] == []
    near: FakeVehicle = await fake(flavour="px4")  # at the world's origin
    rc, out, err = await run_companion("upload", "--mission", str(plan), "--connect",
                                       f"udpout:127.0.0.1:{near.port}", "--tlog",
                                       str(tmp_path / "y.tlog"))
    assert rc == 0, err
    assert "origin: the mission's nearest position is " in out and near.plans[0]


async def test_a_vehicle_without_a_fix_gets_the_mission_with_a_warning(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    fv: FakeVehicle = await fake(flavour="px4", ready=False)  # position 0/0, no home
    rc, _out, err = await run_companion("upload", WORLD, "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 0, err
    assert (f"companion upload: warning: the world's placement was not checked: the vehicle "
            f"on udpout:127.0.0.1:{fv.port} reported neither home nor a position within 5 s "
            f"(no GPS fix yet?); check that it is at world 'default' before flying") \
        in err.splitlines()
    assert fv.plans[0]


async def test_abort_land_on_arduplane_starts_the_landing_sequence(stub, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    frame = frame_for_world(load_world(WORLD))

    def at(seq: int, command: int, x_m: float) -> MissionItem:
        lat, lon = frame.to_latlon(x_m, 3800.0)
        return MissionItem(seq=seq, frame=3, command=command, x=round(lat * 1e7),
                           y=round(lon * 1e7), z=100.0)

    items = [at(0, 22, 500.0), at(1, 16, 2000.0),
             MissionItem(seq=2, frame=2, command=189, x=0, y=0, z=0.0),
             at(3, 16, 4000.0), at(4, 21, 5500.0)]
    plan = tmp_path / "landing.plan"
    lat0, lon0 = frame.to_latlon(500.0, 3800.0)
    write_qgc_plan(plan, items, home=HomeLocation(lat0, lon0, 488.0), firmware_type=3)
    s = await stub("ardupilot")
    rc, _out, err = await run_companion("upload", WORLD, "--mission", str(plan), "--connect",
                                        s.url, "--tlog", str(tmp_path / "u.tlog"),
                                        timeout_s=60)
    assert rc == 0, err
    rc, out, err = await run_companion("abort", "land", "--connect", s.url, "--tlog",
                                       str(tmp_path / "a.tlog"), timeout_s=60)
    assert rc == 0, err
    assert out.splitlines()[-1] == "land: confirmed, the heartbeat reports AUTO"
    rc, out, err = await run_companion("status", "--connect", s.url, "--tlog",
                                       str(tmp_path / "s.tlog"), timeout_s=60)
    assert rc == 0, err
    # vehicle numbering (home is 0): the DO_LAND_START marker is item 3, the leg after it 4
    assert any(line.startswith("mission: 5 items; current item ") and
               int(line.split("current item ")[1].split()[0]) in (3, 4)
               for line in out.splitlines()), out


async def test_a_fence_the_vehicle_cannot_store_is_reported_with_what_it_holds(  # type: ignore[no-untyped-def]
        fake, tmp_path: Path) -> None:
    fv: FakeVehicle = await fake(flavour="ardupilot", refuse_count={1: 4})  # fence: NO_SPACE
    rc, _out, err = await run_companion("upload", WORLD, "--fence", "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 6, err  # the vehicle refused
    assert "MAV_MISSION_NO_SPACE" in err
    assert "--fence-shape circle needs one item per obstacle" in err
    assert "the vehicle holds the new mission without that fence" in err
    assert len(fv.plans[0]) > 2 and fv.plans[1] == []
