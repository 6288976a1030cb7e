"""``companion upload`` / ``download`` / ``plan --qgc/--wpl`` as separate processes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from companion.config import load_world
from companion.frames import frame_for_world
from companion.mission_files import read_qgc_plan
from tests.integration.conftest import REPO, free_udp_port, run_companion

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

WORLD = str(REPO / "configs" / "worlds" / "default.yaml")
COPTER = str(REPO / "configs" / "vehicles" / "multirotor.yaml")


def _route_waypoints(planned_line: str) -> int:
    """The number of route points in a `planned: ...` line."""
    found = re.search(r"(\d+) waypoints", planned_line)
    assert found, planned_line
    return int(found.group(1))


def _counts(fv) -> int:  # type: ignore[no-untyped-def]
    return sum(1 for msg in fv.seen if msg.get_type() == "MISSION_COUNT")


async def test_upload_plans_uploads_verifies_and_reports(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4")
    tlog = tmp_path / "up.tlog"
    rc, out, err = await run_companion("upload", WORLD, "--connect",
                                       f"udpout:127.0.0.1:{fv.port}", "--fence",
                                       "--tlog", str(tlog))
    assert rc == 0, err
    assert "origin: vehicle position 47.3977000, 8.5456000 is inside the world's bounds" in out
    lines = [line for line in out.splitlines() if not line.startswith("origin: ")]
    assert lines[0] == f"vehicle 1/1: px4 (autopilot 12, MAV_TYPE 1) on udpout:127.0.0.1:{fv.port}"
    assert lines[1].startswith("planned: setg-tg, ") and " ms" in lines[1]
    assert lines[2].startswith("checks: all gating checks passed")
    n_wp = _route_waypoints(lines[1])
    assert lines[3].startswith(f"mission: {n_wp + 1} items uploaded in ")
    assert "verified" in lines[3]
    assert lines[4].startswith("fence: 192 items (8 polygons) uploaded in ")
    # takeoff at the start, a waypoint at every later route point, loiter at the goal
    assert [i.command for i in fv.plans[0]] == [22] + [16] * (n_wp - 1) + [17]
    assert len(fv.plans[1]) == 192 and tlog.stat().st_size > 1000


async def test_upload_from_vehicle_on_ardupilot_multirotor(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    frame = frame_for_world(load_world(WORLD))
    lat, lon = frame.to_latlon(300.0, 2000.0)
    fv = await fake(flavour="ardupilot", lat_deg=lat, lon_deg=lon)
    rc, out, err = await run_companion("upload", WORLD, "--vehicle", COPTER, "--from-vehicle",
                                       "--connect", f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "x.tlog"))
    assert rc == 0, err
    assert "= local (300.0, 2000.0) m" in out
    assert "(+ home placeholder at seq 0)" in out
    plan = fv.plans[0]
    assert plan[0].command == 16 and plan[0].frame == 0  # home slot
    assert plan[1].command == 22 and plan[-1].command == 21
    assert (plan[1].x, plan[1].y) == (round(lat * 1e7), round(lon * 1e7))
    assert {33, 24, 1, 193} <= set(fv.requested_intervals)


async def test_route_failing_a_constraint_is_not_uploaded(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    short = tmp_path / "short_range.yaml"
    fixed_wing = (REPO / "configs" / "vehicles" / "fixed_wing.yaml").read_text()
    short.write_text(fixed_wing.replace("max_range_m: 300000", "max_range_m: 3000"))
    fv = await fake(flavour="px4")
    rc, _out, err = await run_companion("upload", WORLD, "--vehicle", str(short), "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 4  # ExitCode.CHECK_FAILED
    assert err.startswith("companion upload: error: the raw route fails route_length_m = ")
    assert "(limit 3000)" in err and "not uploaded" in err
    assert _counts(fv) == 0 and fv.plans[0] == []


async def test_no_heartbeat_exits_non_zero_naming_the_url(tmp_path: Path) -> None:
    port = free_udp_port()
    rc, _out, err = await run_companion("upload", WORLD, "--connect", f"udpin:127.0.0.1:{port}",
                                        "--heartbeat-timeout", "0.5", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 5  # ExitCode.LINK
    assert err.splitlines()[0] == (f"waiting for the autopilot (system 1) on "
                                   f"udpin:127.0.0.1:{port} for up to 0.5 s ...")
    assert err.splitlines()[1] == (f"companion upload: error: no autopilot HEARTBEAT from "
                                   f"system 1 on udpin:127.0.0.1:{port} within 0.5 s (0 packets "
                                   f"received)")


async def test_link_dropped_mid_upload_exits_non_zero(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4", silent_after_item=2)
    rc, _out, err = await run_companion("upload", WORLD, "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 5  # ExitCode.LINK
    # 6 x 0.25 s, each scaled by the vehicle clock's measured rate: about x1.01 on a loaded
    # machine (two CPU hogs, 24 Dec) made it 1.49 s
    assert re.search(r"no MISSION_REQUEST\(_INT\) for seq 3 \(mission upload\) within "
                     r"1\.(4[5-9]|50) s \(5 retries\)", err), err
    assert "link lost?" in err
    assert fv.plans[0] == []


async def test_rejected_item_exits_non_zero_with_the_result(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="ardupilot", reject={2: 3})
    rc, _out, err = await run_companion("upload", WORLD, "--connect",
                                        f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                        str(tmp_path / "x.tlog"))
    assert rc == 6  # ExitCode.REFUSED
    assert ("vehicle rejected the mission upload at item 2 (command 16): MAV_MISSION_UNSUPPORTED "
            "(3): command is not supported; the previous mission (1 items) was restored") in err
    assert len(fv.plans[0]) == 1  # just ArduPilot's home


async def test_download_writes_a_plan_that_uploads_again(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    src = await fake(flavour="px4")
    rc, first, err = await run_companion("upload", WORLD, "--fence", "--connect",
                                        f"udpout:127.0.0.1:{src.port}", "--tlog",
                                        str(tmp_path / "a.tlog"))
    assert rc == 0, err
    saved = tmp_path / "vehicle.plan"
    rc, out, err = await run_companion("download", "--connect", f"udpout:127.0.0.1:{src.port}",
                                       "--out", str(saved), "--tlog", str(tmp_path / "b.tlog"))
    assert rc == 0, err
    planned = next(line for line in first.splitlines() if line.startswith("planned: "))
    n_items = _route_waypoints(planned) + 1
    assert f"mission: {n_items} items" in out and "fence: 192 items" in out
    mf = read_qgc_plan(saved)
    assert len(mf.items) == n_items and len(mf.fence) == 192
    dst = await fake(flavour="ardupilot")
    rc, out, err = await run_companion("upload", WORLD, "--mission", str(saved), "--fence",
                                       "--connect", f"udpout:127.0.0.1:{dst.port}", "--tlog",
                                       str(tmp_path / "c.tlog"))
    assert rc == 0, err
    assert "checks: route inside the bounds and clear of 8 inflated obstacles" in out
    assert [(i.command, i.x, i.y) for i in dst.plans[0][1:]] == \
        [(i.command, i.x, i.y) for i in src.plans[0]]
    assert [(i.x, i.y) for i in dst.plans[1]] == [(i.x, i.y) for i in src.plans[1]]


async def test_plan_writes_qgc_and_wpl_files_that_upload(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    qgc, wpl = tmp_path / "r.plan", tmp_path / "r.waypoints"
    rc, out, err = await run_companion("plan", WORLD, "--qgc", str(qgc), "--wpl", str(wpl))
    assert rc == 0, err
    assert f"mission file: {qgc}" in out and f"mission file: {wpl}" in out
    fv = await fake(flavour="px4")
    rc, out, err = await run_companion("upload", WORLD, "--mission", str(wpl), "--connect",
                                       f"udpout:127.0.0.1:{fv.port}", "--tlog",
                                       str(tmp_path / "x.tlog"))
    assert rc == 0, err
    assert [(i.command, i.x, i.y) for i in fv.plans[0]] == \
        [(i.command, i.x, i.y) for i in read_qgc_plan(qgc).items]
