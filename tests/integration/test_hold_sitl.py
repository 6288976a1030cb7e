"""The companion's clear hold on the SITL stub (both flavours), over real UDP on 127.0.0.1.

The vehicle flies a mission; the companion's hold command (:func:`companion.replan.command_hold`,
MAV_CMD_DO_REPOSITION as COMMAND_INT with the change-mode flag, radius and direction) puts it
in Hold (PX4) / GUIDED (ArduPilot), and it orbits the commanded centre at the commanded radius
in the commanded direction, as the autopilots document it. ArduPilot refuses the command in
AUTO without the change-mode flag (``handle_command_int_do_reposition``). The stub reports its
own position and mode (its report file), so nothing here trusts the companion's telemetry.
"""

from __future__ import annotations

import asyncio
import itertools
import math
from pathlib import Path

import pytest

from companion import telemetry
from companion.commands import command_long, require_accepted
from companion.config import load_world
from companion.flight_events import HoldAt, HoldMethod
from companion.frames import frame_for_world
from companion.messages import MavResult
from companion.replan import command_hold
from companion.upload import replace_mission
from tests.reliability.harness import WORLD, clean_client, old_mission_items, start_rig

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(120)]

SPEEDUP = 10.0
RADIUS_M = 300.0


async def _flying(rig, metres: float) -> dict:  # type: ignore[no-untyped-def,type-arg]
    deadline = asyncio.get_running_loop().time() + 60.0
    while True:
        rep = rig.report()
        if rep["distance_flown_m"] >= metres and not rep["final_state"]["on_ground"]:
            return rep  # type: ignore[no-any-return]
        assert asyncio.get_running_loop().time() < deadline, "the vehicle never got going"
        await asyncio.sleep(0.1)


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
async def test_the_hold_orbits_the_commanded_centre(tmp_path: Path, flavour: str) -> None:
    rig = start_rig(tmp_path, flavour, speedup=SPEEDUP)
    try:
        frame = frame_for_world(load_world(WORLD))
        async with clean_client(rig) as client:
            link = client.link
            await telemetry.request_streams(link)
            await telemetry.wait_ready(link, timeout_s=60.0)
            await replace_mission(client, old_mission_items(flavour), verify=False)
            require_accepted(await command_long(link, 400, 1.0, what="arm"), "arm")
            require_accepted(await command_long(link, 300, 0.0, 0.0, what="start"), "start")
            state = (await _flying(rig, 1500.0))["final_state"]
            assert state["mode"] == "MISSION"
            # a centre to the right of the course: a clockwise orbit through the vehicle
            course = math.radians(90.0 - state["heading_deg"])
            centre = (state["x_m"] + RADIUS_M * math.sin(course),
                      state["y_m"] - RADIUS_M * math.cos(course))
            cmd = HoldAt(op_id=1, method=HoldMethod.REPOSITION, center_m=centre,
                         radius_m=RADIUS_M, clockwise=True, rel_alt_m=state["rel_alt_m"],
                         reason="test")
            if flavour == "ardupilot":
                ack = await command_hold(link, frame, cmd, change_mode=False)
                assert ack.result == MavResult.DENIED, ack  # AUTO, no change-mode flag
            ack = await command_hold(link, frame, cmd)
            require_accepted(ack, "DO_REPOSITION")
            # a quarter orbit to settle, then sample one orbit
            orbit_wall_s = 2 * math.pi * RADIUS_M / 20.0 / SPEEDUP
            await asyncio.sleep(0.25 * orbit_wall_s)
            samples = []
            for _ in range(20):
                rep = rig.fresh_report()
                st = rep["final_state"]
                samples.append((st["x_m"], st["y_m"], st["mode"]))
                await asyncio.sleep(orbit_wall_s / 20)
    finally:
        rig.stop()
    modes = {m for _x, _y, m in samples}
    assert modes == {"HOLD" if flavour == "px4" else "GUIDED"}, modes
    dists = [math.dist((x, y), centre) for x, y, _m in samples]
    assert min(dists) > 0.75 * RADIUS_M and max(dists) < 1.3 * RADIUS_M, dists
    # clockwise seen from above: the angle round the centre decreases
    angles = [math.atan2(y - centre[1], x - centre[0]) for x, y, _m in samples]
    steps = [math.remainder(b - a, 2 * math.pi) for a, b in itertools.pairwise(angles)]
    assert sum(1 for s in steps if s < 0) >= 0.8 * len(steps), steps
