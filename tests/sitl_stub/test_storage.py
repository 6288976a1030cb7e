"""The stub's ArduPilot read-back (sitl_stub.storage) agrees with companion.readback's table.

Two implementations of the same facts (the stub imports nothing of the companion); both
were checked against the real SITL (tests/real_autopilot/test_ardupilot_mission.py).
"""

from __future__ import annotations

import math

import pytest

from companion.messages import MissionItem
from companion.readback import STORED, Storage
from sitl_stub.mission_store import MissionItem as StubItem
from sitl_stub.storage import ardupilot_stored

VALUES = [(15.7, 1.5, 2.5, math.nan), (3.7, 5.6, 7.2, -3.0), (0.0, 300.0, -203.7, 0.0),
          (7.5, -4.0, 150.4, 1.0)]


@pytest.mark.parametrize(("storage", "fixed_wing"), [(Storage.ARDUPLANE, True),
                                                     (Storage.ARDUCOPTER, False)])
@pytest.mark.parametrize("params", VALUES)
def test_the_two_tables_agree(storage: Storage, fixed_wing: bool,
                              params: tuple[float, float, float, float]) -> None:
    rows = {c: r for (s, c), r in STORED.items() if s is storage}
    assert rows
    for command, row in rows.items():
        mission_type = 1 if command >= 5000 else 0
        sent = MissionItem(seq=1, frame=3, command=command, current=0, autocontinue=1,
                           param1=params[0], param2=params[1], param3=params[2],
                           param4=params[3], x=-353632620, y=1491652370, z=40.0,
                           mission_type=mission_type)
        want = row.expected(sent)
        got = ardupilot_stored(StubItem(1, 3, command, 0, 1, *params, -353632620, 1491652370,
                                        40.0, mission_type), fixed_wing=fixed_wing)
        assert (got.param1, got.param2, got.param3, got.param4) == pytest.approx(
            (want.param1, want.param2, want.param3, want.param4), nan_ok=True), command
        assert got.autocontinue == want.autocontinue, command
        assert (got.x, got.y) == (want.x, want.y), command
        if row.frame is not None:
            assert got.frame == row.frame, command
