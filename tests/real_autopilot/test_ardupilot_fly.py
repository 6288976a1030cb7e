"""``companion fly`` on real ArduPlane and ArduCopter SITL, judged from the autopilot itself.

Each case starts the real SITL on a free instance, runs ``companion fly`` on SERIAL0 (TCP)
and records the autopilot's own GLOBAL_POSITION_INT on SERIAL1. It passes when the
companion exits 0 and the autopilot's track reaches the goal without entering any real
obstacle outline (known or unknown). ``pytest -s`` prints the figures
(docs/real_autopilots.md).

Speed-ups: ArduPlane at 10 and ArduCopter at 10 — what the 2-core CI machine, shared with
other jobs, holds (the SITL's own loop then still runs at its requested rate; at 20 and more
under load it falls behind and its vehicle-time protocol timers, 8 s for an upload, shrink
to a fraction of a second of wall time against the companion's wall-clock ones).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import assert_clean_flight, assert_landed, fly_and_judge
from tests.real_autopilot.sitl import ArduPilotKind

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(240)]

PLANE_SPEEDUP = 10
COPTER_SPEEDUP = 10
PLANE = "fixed_wing_short_sensor"
COPTER = "multirotor"
#: A fixed wing passes the goal waypoint within its acceptance radius (50 m) and then
#: orbits through it; a copter lands on it.
PLANE_GOAL_M = 75.0
COPTER_GOAL_M = 10.0


def test_arduplane_popup_obstacle(ardupilot: StartArduPilot, tmp_path: Path) -> None:
    sitl = ardupilot(ArduPilotKind.PLANE, speedup=PLANE_SPEEDUP)
    result = fly_and_judge(sitl, tmp_path, "real_plane_popup", PLANE, timeout_s=120.0)
    assert_clean_flight(result, goal_radius_m=PLANE_GOAL_M)
    conflicts = result.conflicts()
    assert conflicts and "unknown_obstacles[0]" in conflicts[0]["trigger"], result.text
    print("\n" + result.summary("ArduPlane real_plane_popup"))


def test_arduplane_completely_unknown_world(ardupilot: StartArduPilot, tmp_path: Path) -> None:
    sitl = ardupilot(ArduPilotKind.PLANE, speedup=PLANE_SPEEDUP)
    result = fly_and_judge(sitl, tmp_path, "real_plane_unknown", PLANE, timeout_s=150.0)
    assert_clean_flight(result, goal_radius_m=PLANE_GOAL_M)
    assert result.report["strategy"] == "unknown"
    assert len(result.report["sensed"]) >= 3, result.text
    print("\n" + result.summary("ArduPlane real_plane_unknown"))


def test_arducopter_popup_obstacle_lands_at_the_goal(ardupilot: StartArduPilot,
                                                      tmp_path: Path) -> None:
    sitl = ardupilot(ArduPilotKind.COPTER, speedup=COPTER_SPEEDUP)
    result = fly_and_judge(sitl, tmp_path, "real_copter_popup", COPTER, timeout_s=120.0)
    assert_clean_flight(result, goal_radius_m=COPTER_GOAL_M)
    conflicts = result.conflicts()
    assert conflicts and "unknown_obstacles[0]" in conflicts[0]["trigger"], result.text
    # ArduCopter takes a changed current waypoint up at once (the stub copies this)
    assert any("Auto mission changed, restarted command" in t for t in result.texts), \
        result.texts
    assert_landed(result)
    print("\n" + result.summary("ArduCopter real_copter_popup"))


def test_arducopter_completely_unknown_world(ardupilot: StartArduPilot,
                                             tmp_path: Path) -> None:
    sitl = ardupilot(ArduPilotKind.COPTER, speedup=COPTER_SPEEDUP)
    result = fly_and_judge(sitl, tmp_path, "real_copter_unknown", COPTER, timeout_s=150.0)
    assert_clean_flight(result, goal_radius_m=COPTER_GOAL_M)
    assert result.report["strategy"] == "unknown"
    assert len(result.report["sensed"]) >= 3, result.text
    assert_landed(result)
    print("\n" + result.summary("ArduCopter real_copter_unknown"))
