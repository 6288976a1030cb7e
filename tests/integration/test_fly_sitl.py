"""``companion fly`` against the SITL stub: two OS processes over UDP on 127.0.0.1.

Each case starts ``python -m sitl_stub`` (the vehicle, with speed-up) and ``python -m
companion fly`` on a free port, in both stub flavours. A case passes only when the stub's
own report says the vehicle reached the goal and its track never entered a real obstacle
(known or unknown). The minimum clearance to the inflated obstacles and the replan
latencies are printed (``pytest -s`` shows them). Every process is stopped in a finalizer.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import math
import os
import signal
import sys
from collections.abc import AsyncIterator, Callable, Coroutine
from pathlib import Path
from typing import Any

import pytest

from tests.integration.conftest import REPO, free_udp_port, run_companion
from tests.report_precision import REPORT_LEG_TOLERANCE_M

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(90)]

VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"
WORLDS = REPO / "configs" / "worlds"
SPEEDUP = "40"
FLY_TIMEOUT_S = 60.0

Starter = Callable[..., Coroutine[Any, Any, asyncio.subprocess.Process]]


@pytest.fixture
async def processes() -> AsyncIterator[Starter]:
    """``await start(*argv, stdout=...)`` runs a process; every one is stopped afterwards."""
    procs: list[asyncio.subprocess.Process] = []

    async def start(*argv: str, stdout: int | None = asyncio.subprocess.DEVNULL,
                    stderr: int | None = asyncio.subprocess.PIPE) -> asyncio.subprocess.Process:
        proc = await asyncio.create_subprocess_exec(sys.executable, *argv, cwd=str(REPO),
                                                    stdout=stdout, stderr=stderr,
                                                    env={**os.environ})
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        if proc.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGTERM)
            try:
                await asyncio.wait_for(proc.wait(), 5.0)
            except TimeoutError:
                proc.kill()
                await proc.wait()


async def start_stub(start: Starter, world: Path, port: int, report: Path, flavour: str, *,
                     speedup: str = SPEEDUP) -> asyncio.subprocess.Process:
    """``python -m sitl_stub`` sending to the companion's port; final report on SIGTERM."""
    return await start("-m", "sitl_stub", "--world", str(world), "--vehicle", str(VEHICLE),
                       "--connect", f"udpout:127.0.0.1:{port}", "--flavour", flavour,
                       "--speedup", speedup, "--report", str(report), "--report-period-s",
                       "0", "--log-level", "WARNING")


async def _fly(start: Starter, tmp: Path, world: str, flavour: str) -> tuple[
        dict[str, Any], dict[str, Any], str]:
    port = free_udp_port()
    world_path = WORLDS / f"{world}.yaml"
    report = tmp / f"stub-{world}-{flavour}.json"
    track = tmp / f"fly-{world}-{flavour}.json"
    stub = await start_stub(start, world_path, port, report, flavour)
    fly = await start("-m", "companion", "fly", str(world_path), "--connect",
                      f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--track",
                      str(track), "--tlog", str(tmp / f"fly-{world}-{flavour}.tlog"),
                      "--timeout", str(FLY_TIMEOUT_S), stdout=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(fly.communicate(), FLY_TIMEOUT_S + 15.0)
    text = out.decode() + err.decode()
    # Stop the stub: it writes its final report on SIGTERM.
    stub.send_signal(signal.SIGTERM)
    _o, stub_err = await asyncio.wait_for(stub.communicate(), 10.0)
    assert fly.returncode == 0, f"companion fly exited {fly.returncode}:\n{text}"
    assert report.exists(), f"no stub report; stub stderr:\n{stub_err.decode()}"
    stub_report: dict[str, Any] = json.loads(report.read_text())
    fly_report: dict[str, Any] = json.loads(track.read_text())
    return stub_report, fly_report, text


def _summary(world: str, flavour: str, stub: dict[str, Any], fly: dict[str, Any]) -> str:
    clr = stub["clearance"]
    reps = [r for r in fly["replans"] if r["ok"]]
    conflicts = [r for r in reps if r["reason"] in ("conflict", "hold", "transition")]

    def fmt(key: str, rows: list[dict[str, Any]]) -> str:
        vals = [r[key] for r in rows if r[key] is not None]
        return "/".join(f"{v:.1f}" for v in vals) if vals else "-"

    return (f"[{world} {flavour}] goal reached in {stub['sim_time_s']:.0f} s sim "
            f"({stub['wall_time_s']:.1f} s wall), min clearance real "
            f"{clr['min_clearance_m']:.1f} m, inflated {clr['min_inflated_clearance_m']:.1f} m; "
            f"{len(conflicts)} pop-up replans (plan ms {fmt('plan_ms', conflicts)}, "
            f"MISSION_ACK ms {fmt('ack_ms', conflicts)}, MISSION_CURRENT ms "
            f"{fmt('current_ms', conflicts)}), {len(reps) - len(conflicts)} leg extensions "
            f"(ACK ms max {max((r['ack_ms'] for r in reps), default=math.nan):.1f}); sensed "
            f"{len(fly['sensed'])}, never sensed {len(fly['never_sensed'])}")


def _check(world: str, flavour: str, stub: dict[str, Any], fly: dict[str, Any],
           text: str) -> None:
    assert stub["final"], "the stub's report is not final"
    assert stub["flavour"] == flavour
    assert stub["internal_errors"] == 0, text
    assert stub["goal"]["reached"], f"stub: goal not reached\n{text}"
    clr = stub["clearance"]
    entered = [o["label"] for o in clr["obstacles"] + clr["unknown_obstacles"] if o["entered"]]
    assert not clr["entered_obstacle"] and not entered, f"track entered {entered}\n{text}"
    assert fly["reached_goal"], text
    # the companion's own verdict agrees with the stub's
    assert fly["entered"] == [], text
    # failed attempts are allowed (each is retried: issue 12.1) but must have been resolved
    failed = [r for r in fly["replans"] if not r["ok"]]
    assert not failed or any(r["ok"] for r in fly["replans"]), text
    print("\n" + _summary(world, flavour, stub, fly))


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_popup_obstacle_across_the_route(processes: Starter, tmp_path: Path,
                                               flavour: str) -> None:
    stub, fly, text = await _fly(processes, tmp_path, "default_popup", flavour)
    _check("default_popup", flavour, stub, fly, text)
    # replanned for the pop-up: directly, from the companion's clear hold, or from where a
    # late route found the vehicle
    conflicts = [r for r in fly["replans"] if r["ok"]
                 and r["reason"] in ("conflict", "hold", "transition")]
    assert len(conflicts) >= 1 and "unknown_obstacles[0]" in conflicts[0]["trigger"]
    assert fly["sensed"] == ["unknown_obstacles[0]"]
    # The vehicle flew the replanned route, not the original one through the pop-up.
    assert stub["mission"]["generation"] >= 2


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_completely_unknown_dense_world(processes: Starter, tmp_path: Path,
                                              flavour: str) -> None:
    stub, fly, text = await _fly(processes, tmp_path, "sitl_unknown_dense", flavour)
    _check("sitl_unknown_dense", flavour, stub, fly, text)
    assert fly["strategy"] == "unknown"
    assert len(fly["sensed"]) >= 5 and fly["never_sensed"]
    # Algorithm 2: the uploaded routes' legs are at most l = 500 m.
    for route in fly["routes_m"]:
        legs = [math.dist(p, q) for p, q in itertools.pairwise(route[1:])]
        assert max(legs, default=0.0) <= 500.0 + REPORT_LEG_TOLERANCE_M


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_narrow_channel_between_two_popups(processes: Starter, tmp_path: Path,
                                                 flavour: str) -> None:
    stub, fly, text = await _fly(processes, tmp_path, "sitl_channel", flavour)
    _check("sitl_channel", flavour, stub, fly, text)
    assert sorted(fly["sensed"]) == ["unknown_obstacles[0]", "unknown_obstacles[1]"]
    # DETG-TG takes the channel: where the track passes the pop-ups (x = 4300 m) it is
    # between the lower one's top (y = 2800 m) and the upper one's bottom (y = 3100 m).
    crossings = []
    rows = [r for r in fly["track"] if r[5] > 0]
    for a, b in itertools.pairwise(rows):
        if (a[2] - 4300.0) * (b[2] - 4300.0) <= 0.0 and a[2] != b[2]:
            t = (4300.0 - a[2]) / (b[2] - a[2])
            crossings.append(a[3] + t * (b[3] - a[3]))
    assert crossings, "the track never passed the pop-ups"
    assert all(2800.0 < y < 3100.0 for y in crossings), crossings


async def _read_until(stream: asyncio.StreamReader, needle: str, timeout_s: float) -> str:
    seen = ""
    async with asyncio.timeout(timeout_s):
        while needle not in seen:
            line = await stream.readline()
            if not line:
                break
            seen += line.decode()
    return seen


async def test_link_loss_then_back_keeps_flying_the_accepted_mission(
        processes: Starter, tmp_path: Path) -> None:
    """The stub freezes for 2 s (SIGSTOP): the companion says the link is lost, uploads
    nothing, and carries on when positions come back; the vehicle still gets there."""
    port = free_udp_port()
    world = WORLDS / "default_popup.yaml"
    report = tmp_path / "stub.json"
    stub = await start_stub(processes, world, port, report, "px4", speedup="20")
    fly = await processes("-m", "companion", "fly", str(world), "--connect",
                          f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--link-loss",
                          "1", "--give-up", "20", "--timeout", "60", "--tlog",
                          str(tmp_path / "fly.tlog"), stdout=asyncio.subprocess.PIPE)
    assert fly.stdout is not None
    seen = await _read_until(fly.stdout, "armed, mission started", 30.0)
    stub.send_signal(signal.SIGSTOP)
    await asyncio.sleep(2.0)
    stub.send_signal(signal.SIGCONT)
    out, err = await asyncio.wait_for(fly.communicate(), 70.0)
    text = seen + out.decode() + err.decode()
    assert "link lost: no position for 1 s" in text
    assert "link back after" in text
    assert fly.returncode == 0, text
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.wait(), 10.0)
    data = json.loads(report.read_text())
    assert data["goal"]["reached"] and not data["clearance"]["entered_obstacle"]


async def test_link_gone_gives_up_with_a_clear_error(processes: Starter, tmp_path: Path) -> None:
    port = free_udp_port()
    world = WORLDS / "default_popup.yaml"
    stub = await start_stub(processes, world, port, tmp_path / "stub.json", "ardupilot",
                            speedup="20")
    fly = await processes("-m", "companion", "fly", str(world), "--connect",
                          f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--link-loss",
                          "1", "--give-up", "2", "--tlog", str(tmp_path / "fly.tlog"),
                          stdout=asyncio.subprocess.PIPE)
    assert fly.stdout is not None
    seen = await _read_until(fly.stdout, "armed, mission started", 30.0)
    stub.kill()
    await stub.wait()
    out, err = await asyncio.wait_for(fly.communicate(), 20.0)
    text = seen + out.decode() + err.decode()
    assert fly.returncode == 5, text  # ExitCode.LINK
    assert "link lost" in text
    assert "giving up (the vehicle keeps its mission and failsafe)" in text


async def test_fly_without_a_vehicle_fails_clearly(tmp_path: Path) -> None:
    port = free_udp_port()
    rc, _out, err = await run_companion("fly", str(WORLDS / "default_popup.yaml"),
                                        "--connect", f"udpin:127.0.0.1:{port}",
                                        "--heartbeat-timeout", "1", "--tlog",
                                        str(tmp_path / "x.tlog"), timeout_s=20.0)
    assert rc == 5  # ExitCode.LINK
    assert f"no autopilot HEARTBEAT from system 1 on udpin:127.0.0.1:{port}" in err


async def test_fly_with_no_route_within_the_range_uploads_nothing_and_exits_4(
        processes: Starter, tmp_path: Path) -> None:
    """13.1: the multirotor profile's 20 km range against a 120 km world: `fly` says the
    shortest route is over the range and exits 4 (a check failed) before any upload; the
    stub holds no mission and never flew."""
    port = free_udp_port()
    world = WORLDS / "popup.yaml"
    report = tmp_path / "stub.json"
    stub = await start_stub(processes, world, port, report, "px4")
    fly = await processes("-m", "companion", "fly", str(world), "--connect",
                          f"udpin:127.0.0.1:{port}", "--vehicle",
                          str(REPO / "configs" / "vehicles" / "multirotor.yaml"), "--timeout",
                          "30", stdout=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(fly.communicate(), 60.0)
    text = out.decode() + err.decode()
    assert fly.returncode == 4, text
    assert "no route within the range: the shortest route is 120.5 km" in text, text
    assert "Traceback" not in text and "uploaded" not in text, text
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.wait(), 10.0)
    data = json.loads(report.read_text())
    assert data["distance_flown_m"] == 0.0 and data["final_state"]["on_ground"], data


async def test_fly_with_a_bad_world_fails_before_connecting(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("bounds: [0, 0, 10, 10]\nstart: [1, 1]\ngoal: [20, 1]\n")
    rc, _out, err = await run_companion("fly", str(bad), "--connect", "udpin:127.0.0.1:9",
                                        timeout_s=20.0)
    assert rc == 2
    assert "goal: [20, 1] is outside the bounds" in err


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_ctrl_c_during_fly_holds_clear_and_exits_130(processes: Starter, tmp_path: Path,
                                                           flavour: str) -> None:
    """SIGINT mid-flight: the companion commands its clear hold (DO_REPOSITION), says what
    the vehicle is doing, and exits 130; the stub's own report shows the hold mode."""
    port = free_udp_port()
    world = WORLDS / "default_popup.yaml"
    report = tmp_path / "stub.json"
    stub = await start_stub(processes, world, port, report, flavour, speedup="10")
    fly = await processes("-m", "companion", "fly", str(world), "--connect",
                          f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--timeout",
                          "60", "--tlog", str(tmp_path / "fly.tlog"),
                          stdout=asyncio.subprocess.PIPE)
    assert fly.stdout is not None
    seen = await _read_until(fly.stdout, "armed, mission started", 30.0)
    await asyncio.sleep(2.0)
    fly.send_signal(signal.SIGINT)
    out, err = await asyncio.wait_for(fly.communicate(), 30.0)
    text = seen + out.decode() + err.decode()
    assert fly.returncode == 130, text
    assert "interrupted: the vehicle holds at" in text and "armed" in text, text
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.wait(), 10.0)
    data = json.loads(report.read_text())
    assert data["final_state"]["mode"] == ("HOLD" if flavour == "px4" else "GUIDED"), text
    assert not data["clearance"]["entered_obstacle"]


#: ``companion`` with a bug injected into the in-flight controller: it raises on the 20th
#: position it handles while flying (the only way to reach the shell's failure path).
_FAULTY_COMPANION = """
import sys
from companion import flight_controller as fc
from companion.flight_events import FlightState, VehicleState
handle = fc.FlightController.handle
flying = [0]
def faulty(self, event):
    if isinstance(event, VehicleState) and self.state is FlightState.FLYING:
        flying[0] += 1
        if flying[0] == 20:
            raise ZeroDivisionError("injected by the test")
    return handle(self, event)
fc.FlightController.handle = faulty
from companion.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_a_controller_bug_holds_the_vehicle_and_exits_1_without_a_traceback(
        processes: Starter, tmp_path: Path, flavour: str) -> None:
    """Issue 12: a bug in the controller mid-flight left the vehicle flying its mission
    unwatched and ``fly`` ended in a traceback. Now the vehicle is told to hold where it
    is, the message says so in one line, and the exit status is 1 (an internal bug)."""
    port = free_udp_port()
    world = WORLDS / "default_popup.yaml"
    report = tmp_path / "stub.json"
    stub = await start_stub(processes, world, port, report, flavour, speedup="10")
    fly = await processes("-c", _FAULTY_COMPANION, "fly", str(world), "--connect",
                          f"udpin:127.0.0.1:{port}", "--vehicle", str(VEHICLE), "--timeout",
                          "60", stdout=asyncio.subprocess.PIPE)
    out, err = await asyncio.wait_for(fly.communicate(), 60.0)
    text = out.decode() + err.decode()
    assert fly.returncode == 1, text
    assert "Traceback" not in text, text
    assert ("internal error in the flight controller (ZeroDivisionError: injected by the "
            "test); the vehicle was told to hold where it is") in text, text
    assert "(accepted): take over the vehicle" in text, text
    stub.send_signal(signal.SIGTERM)
    await asyncio.wait_for(stub.wait(), 10.0)
    data = json.loads(report.read_text())
    assert data["final_state"]["mode"] == ("HOLD" if flavour == "px4" else "GUIDED"), text
    assert not data["clearance"]["entered_obstacle"]
