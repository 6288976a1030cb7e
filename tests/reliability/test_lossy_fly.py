"""``companion fly`` through the fault relay: 10% loss each way, and a 10 s link cut.

Both flavours run at once (each with its own stub, relay and ports). A case passes only
when the stub's own report says the goal was reached and the track never entered an
obstacle.

Speedup and the cut: the companion's link-loss detection (``--link-loss``) and its
protocol timeouts are wall-clock times, while the stub's vehicle flies ``--speedup`` times
faster. The cut is 10 s of *wall* time, i.e. what the companion experiences; at speedup 20
the vehicle flies 200 s of simulated time on its own meanwhile — long enough to finish the
two legs it holds in the unknown world and loiter at their end, which is what "keeps
flying its last mission" looks like there. (10 s of simulated time at speedup 20 would be
0.5 s of wall time, below any sensible link-loss threshold.)

The unknown world's last accepted mission ends with a loiter at the last planned point;
that point is chosen so that the loiter circle stays clear of everything sensed
(``mission.detg_tg.hold_point``; an earlier version loitered into an obstacle nobody had
sensed yet, by ~140 m, during the cut). Both tests require a collision-free track.
"""

from __future__ import annotations

import asyncio
import csv
import time
from pathlib import Path
from typing import Any

import pytest

from companion.commands import command_long
from tests.faults.relay import Faults
from tests.reliability.harness import REPO, StubRig, clean_client, run_fly, start_rig

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(100)]

WORLDS = REPO / "configs" / "worlds"
FLY_VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"
FLAVOURS = ("px4", "ardupilot")
CUT_WALL_S = 10.0
#: vehicle seconds from a pilot's RTL to the companion's last position: its 1.5 s wait for
#: ArduPlane's word, a HEARTBEAT period, a position period and slack
_STAND_DOWN_VEHICLE_S = 8.0


@pytest.fixture
def rigs():  # type: ignore[no-untyped-def]
    started: list[StubRig] = []
    yield started
    for rig in started:
        rig.stop()


def check_flight(flavour: str, report: dict[str, Any], out: str) -> None:
    assert report["internal_errors"] == 0, out
    assert report["goal"]["reached"], f"[{flavour}] goal not reached\n{out}"
    clr = report["clearance"]
    entered = [o["label"] for o in clr["obstacles"] + clr["unknown_obstacles"] if o["entered"]]
    assert not clr["entered_obstacle"] and not entered, f"[{flavour}] entered {entered}\n{out}"


async def fly_with_loss(rigs, tmp: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp.mkdir()
    world = WORLDS / "default_popup.yaml"
    # Speed-up 10: a lost COMMAND_ACK costs the companion 1.5 s of wall clock, and at 50x
    # that was 1.5 km of the 2.15 km route — once in CI the plane had flown the whole of it
    # before the companion's MISSION_START was confirmed, and no pop-up replan happened.
    rig = start_rig(tmp, flavour, a2b=Faults(drop=0.1), b2a=Faults(drop=0.1), seed=3,
                    speedup=10, world=world, vehicle=FLY_VEHICLE)
    rigs.append(rig)
    rc, out, track = await run_fly(rig, tmp, world, timeout_s=60)
    report = rig.final_report()
    st = rig.relay.stats()
    failed = [r for r in track.get("replans", []) if not r["ok"]]
    print(f"\n[{flavour} 10% loss] rc {rc}; relay dropped {st.a2b.dropped}/{st.a2b.received} "
          f"and {st.b2a.dropped}/{st.b2a.received}; min clearance "
          f"{report['clearance']['min_clearance_m']:.0f} m; replans "
          f"{len(track.get('replans', []))} ({len(failed)} failed, old mission kept)")
    assert rc == 0, out
    check_flight(flavour, report, out)
    assert st.a2b.dropped > 0 and st.b2a.dropped > 0
    # replanned for the pop-up: directly or from the companion's clear hold
    assert any(r["ok"] and r["reason"] in ("conflict", "hold", "transition")
               for r in track["replans"]), out


async def test_fly_with_10_percent_loss_reaches_the_goal(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await asyncio.gather(*(fly_with_loss(rigs, tmp_path / f, f) for f in FLAVOURS))


async def fly_with_cut(rigs, tmp: Path, flavour: str) -> None:  # type: ignore[no-untyped-def]
    tmp.mkdir()
    world = WORLDS / "sitl_unknown_dense.yaml"
    rig = start_rig(tmp, flavour, speedup=20, world=world, vehicle=FLY_VEHICLE)
    rigs.append(rig)
    fly = asyncio.create_task(run_fly(rig, tmp, world, timeout_s=80,
                                      extra=("--link-loss", "2")))
    deadline = time.monotonic() + 60.0
    while rig.report()["distance_flown_m"] < 2500.0:  # well into the flight
        assert not fly.done(), (await fly)[1]
        assert time.monotonic() < deadline, "the vehicle never got going"
        await asyncio.sleep(0.1)
    before = rig.report()
    rig.relay.cut(True)
    t_cut = time.monotonic()
    await asyncio.sleep(CUT_WALL_S)
    during = rig.report()
    rig.relay.cut(False)
    cut_end = time.monotonic()
    rc, out, track = await fly
    report = rig.final_report()
    st = rig.relay.stats()
    flown_blind = during["distance_flown_m"] - before["distance_flown_m"]
    after_cut = [r for r in track.get("replans", [])
                 if r["ok"] and r["vehicle_time_s"] > during["sim_time_s"]]
    blind_s = during["sim_time_s"] - before["sim_time_s"]
    print(f"\n[{flavour} cut {CUT_WALL_S:.0f} s wall = {blind_s:.0f} s simulated] "
          f"{st.a2b.cut + st.b2a.cut} frames cut; vehicle flew {flown_blind:.0f} m "
          f"on its last mission (mission generation {before['mission']['generation']} -> "
          f"{during['mission']['generation']}); {len(after_cut)} replans after the link came back; "
          f"min clearance {report['clearance']['min_clearance_m']:.0f} m")
    assert rc == 0, out
    assert report["internal_errors"] == 0 and report["goal"]["reached"], out
    # The unknown world's last mission ends in a loiter placed clear of the known
    # obstacles with room for the circle (mission.detg_tg.hold_point), so flying blind the
    # vehicle may not enter anything either.
    clr = report["clearance"]
    entered = [o for o in clr["obstacles"] + clr["unknown_obstacles"] if o["entered"]]
    assert not entered, (entered, out)
    # the companion noticed, and said so
    assert "link lost: no position for 2 s" in out, out
    assert "link back after" in out, out
    assert track["link_losses"] >= 1
    # the vehicle kept flying its last accepted mission: nothing was uploaded meanwhile but
    # an upload whose last item was already on its way when the cut began (replans come
    # every ~0.6 s here; on a loaded machine one was in flight at the cut: 8 -> 9)
    assert during["mission"]["generation"] - before["mission"]["generation"] <= 1
    assert during["final_state"]["armed"] and not during["final_state"]["on_ground"]
    assert flown_blind > 0.8 * 20.0 * (during["sim_time_s"] - before["sim_time_s"])
    # and the companion resumed: position read, replanned, uploaded
    assert after_cut, out
    assert report["mission"]["generation"] > during["mission"]["generation"]
    assert cut_end - t_cut >= CUT_WALL_S


async def test_fly_resumes_after_a_10_s_link_cut(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    await asyncio.gather(*(fly_with_cut(rigs, tmp_path / f, f) for f in FLAVOURS))


def _statustext_from_vehicle(text: str) -> bytes:
    """A STATUSTEXT frame as the autopilot (1/1) sends it."""
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.robust_parsing = True
    return bytes(mav.statustext_encode(6, text.encode()).pack(mav))


async def _fly_until_flown(rig: StubRig, tmp: Path, metres: float):  # type: ignore[no-untyped-def]
    world = WORLDS / "sitl_unknown_dense.yaml"
    fly = asyncio.create_task(run_fly(rig, tmp, world, timeout_s=80))
    deadline = time.monotonic() + 60.0
    while rig.report()["distance_flown_m"] < metres:
        assert not fly.done(), (await fly)[1]
        assert time.monotonic() < deadline, "the vehicle never got going"
        await asyncio.sleep(0.05)
    return fly


async def _set_mode_rtl(rig: StubRig, *, text: str = "") -> None:
    """What a pilot's mode switch (or ArduPlane at a mission's end) does: mode RTL (11),
    with ``text`` sent as the autopilot's STATUSTEXT just before it, in ArduPlane's order
    (it says "Mission complete, changing mode to RTL", then switches). Sent after the
    switch, the text's arrival would hang on this test's wall-clock latency, while the
    companion's wait for it is in vehicle time (1.5 s: 75 ms of wall at a speed-up of 20)."""
    if text:
        rig.relay.inject("a2b", _statustext_from_vehicle(text))
    async with clean_client(rig) as client:
        ack = await command_long(client.link, 176, 1.0, 11.0, what="DO_SET_MODE RTL")
        assert ack.result == 0, ack


async def test_fly_takes_arduplane_out_of_its_mission_end_rtl(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """ArduPlane switches to RTL when its mission runs out, e.g. after an in-flight upload
    whose DO_SET_MISSION_CURRENT was lost (it flies its cached item, then the new mission's
    next seq, and past the new mission's end it is finished; INTEROP §7), and says
    "Mission complete, changing mode to RTL". That event is reproduced here as ArduPlane
    makes it — the mode changed to RTL and that STATUSTEXT from the autopilot — because
    which seq a lost command leaves the plane on depends on the mission's numbering at that
    moment. The companion must make the item ahead current, restart the mission and fly on
    to the goal."""
    rig = start_rig(tmp_path, "ardupilot", speedup=20, world=WORLDS / "sitl_unknown_dense.yaml",
                    vehicle=FLY_VEHICLE)
    rigs.append(rig)
    fly = await _fly_until_flown(rig, tmp_path, 2000.0)
    await _set_mode_rtl(rig, text="Mission complete, changing mode to RTL")
    rc, out, track = await fly
    report = rig.final_report()
    print(f"\n[ardupilot mission ran out -> RTL] recoveries {track.get('mode_recoveries')}; "
          f"goal {report['goal']['reached']}; min clearance "
          f"{report['clearance']['min_clearance_m']:.0f} m")
    assert rc == 0, out
    assert "taking it back into AUTO" in out and "back in AUTO" in out, out
    assert track["mode_recoveries"] == 1
    assert report["goal"]["reached"] and report["final_state"]["mode"] == "MISSION", out


async def test_fly_stands_down_when_the_pilot_switches_to_rtl(rigs, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """A mode change the mission did not cause (the pilot's switch, a failsafe) is not the
    companion's to undo: it says so, ends with an error, and the vehicle stays in RTL.
    It stands down within a few seconds of *vehicle* time: its wait for ArduPlane's
    "Mission complete" once was 1.5 s of wall clock, 30 s of the pilot's RTL turn at this
    speed-up, judged as the companion's flight (that turn entered an obstacle: exit 8)."""
    stub_track = tmp_path / "stub-track.csv"
    rig = start_rig(tmp_path, "ardupilot", speedup=20, world=WORLDS / "sitl_unknown_dense.yaml",
                    vehicle=FLY_VEHICLE, stub_args=("--track", str(stub_track)))
    rigs.append(rig)
    fly = await _fly_until_flown(rig, tmp_path, 2000.0)
    await _set_mode_rtl(rig)
    rc, out, track = await fly
    await asyncio.sleep(0.5)
    report = rig.final_report()
    with stub_track.open(newline="") as fh:
        switched_s = min(float(r["t_s"]) for r in csv.DictReader(fh) if r["mode"] == "RTL")
    last_s = track["track"][-1][track["track_columns"].index("vehicle_time_s")]
    print(f"\n[pilot RTL] switched at vehicle {switched_s:.1f} s; companion's last position "
          f"{last_s:.1f} s; rc {rc}")
    assert last_s - switched_s <= _STAND_DOWN_VEHICLE_S, out
    assert rc == 7, out  # ExitCode.NOT_REACHED: the pilot (or a failsafe) took it
    assert "left its mission for RTL without finishing it" in out, out
    assert "taking it back into AUTO" not in out, out
    assert track["mode_recoveries"] == 0
    assert report["final_state"]["mode"] == "RTL", report["final_state"]
