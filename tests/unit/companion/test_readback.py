"""The storage table of companion.readback, on read-backs recorded from the real SITL.

The ``REAL_*`` tuples are what real ArduPlane / ArduCopter SITL (ArduPilot master
2025-07-21) returned for ``PROBE`` (tests/real_autopilot/test_ardupilot_mission.py runs the
same exchange against the executables when they are available).
"""

from __future__ import annotations

import math

import pytest

from companion.messages import Flavour, MissionItem
from companion.mission_items import item_mismatches
from companion.readback import STORED, Keep, Storage, storage_for, stored_value

NAN = math.nan


def _it(seq: int, command: int, p: tuple[float, float, float, float], *, frame: int = 3,
        z: float = 40.0, x: int = -353632620, y: int = 1491652370,
        autocontinue: int = 1, mission_type: int = 0) -> MissionItem:
    return MissionItem(seq=seq, frame=frame, command=command, current=0,
                       autocontinue=autocontinue, param1=p[0], param2=p[1], param3=p[2],
                       param4=p[3], x=x, y=y, z=z, mission_type=mission_type)


PROBE = [
    _it(1, 22, (15.0, 1.5, 2.5, NAN), x=0, y=0, z=40.25),
    _it(2, 16, (3.7, 5.6, 7.2, NAN), frame=6, x=-353631620, z=40.123),
    _it(3, 17, (1.1, 2.2, -203.7, NAN), x=-353630620),
    _it(4, 17, (0.0, 0.0, 150.4, 0.0), x=-353630620),
    _it(5, 21, (0.0, 0.0, 0.0, NAN), x=-353629620, z=0.0),
    _it(6, 21, (7.5, 0.0, 0.0, -3.0), x=-353629620, z=0.0),
    _it(7, 20, (0.0, 0.0, 0.0, 0.0), frame=2, x=0, y=0, z=0.0),
    _it(8, 16, (0.0, 300.0, 0.0, 0.0), x=-353628620),
]
_Z = 40.119998931884766
REAL_COPTER = [
    _it(1, 22, (15.0, 0, 0, 0), x=0, y=0, z=40.25),
    _it(2, 16, (3.0, 0, 0, 0), x=-353631620, z=_Z),
    _it(3, 17, (0, 0, -203.0, 0), x=-353630620),
    _it(4, 17, (0, 0, 150.0, 0), x=-353630620),
    _it(5, 21, (0, 0, 0, 1.0), x=-353629620, z=0.0),
    _it(6, 21, (7.0, 0, 0, -1.0), x=-353629620, z=0.0),
    _it(7, 20, (0, 0, 0, 0), frame=0, x=0, y=0, z=0.0),
    _it(8, 16, (0, 0, 0, 0), x=-353628620),
]
REAL_PLANE = [*REAL_COPTER[:1], _it(2, 16, (0, 5.0, 7.0, 0), x=-353631620, z=_Z),
              *REAL_COPTER[2:7], _it(8, 16, (0, 255.0, 0, 0), x=-353628620)]


def test_storage_from_the_heartbeat() -> None:
    assert storage_for(Flavour.ARDUPILOT, 1) is Storage.ARDUPLANE
    assert storage_for(Flavour.ARDUPILOT, 2) is Storage.ARDUCOPTER
    assert storage_for(Flavour.ARDUPILOT, 13) is Storage.ARDUCOPTER  # hexarotor
    assert storage_for(Flavour.PX4, 2) is Storage.PX4
    assert storage_for(Flavour.GENERIC, 1) is Storage.GENERIC


@pytest.mark.parametrize(("keep", "value", "back"), [
    (Keep.EXACT, 3.25, 3.25), (Keep.DROPPED, 3.25, 0.0), (Keep.UINT8, 5.6, 5.0),
    (Keep.UINT8, 300.0, 255.0), (Keep.UINT8, -4.0, 0.0), (Keep.UINT16, 70000.0, 65535.0),
    (Keep.UINT16, NAN, 0.0), (Keep.SIGNED_UINT16, -203.7, -203.0),
    (Keep.SIGNED_UINT16, 0.0, 0.0), (Keep.SIGN, NAN, 1.0), (Keep.SIGN, -3.0, -1.0),
    (Keep.SIGN, 0.0, 1.0),
])
def test_stored_value(keep: Keep, value: float, back: float) -> None:
    assert stored_value(keep, value) == back


@pytest.mark.parametrize(("storage", "real"), [(Storage.ARDUCOPTER, REAL_COPTER),
                                               (Storage.ARDUPLANE, REAL_PLANE)])
def test_the_real_read_back_matches_the_table(storage: Storage,
                                              real: list[MissionItem]) -> None:
    assert item_mismatches(PROBE, real, storage=storage) == []
    # the other ArduPilot's storage does not fit (NAV_WAYPOINT differs)
    other = Storage.ARDUPLANE if storage is Storage.ARDUCOPTER else Storage.ARDUCOPTER
    assert item_mismatches(PROBE, real, storage=other)


def test_issue_17_copter_land_param4_is_no_longer_a_mismatch() -> None:
    sent = [_it(3, 21, (0.0, 0.0, 0.0, NAN), z=0.0)]
    back = [_it(3, 21, (0.0, 0.0, 0.0, 1.0), z=0.0)]
    assert item_mismatches(sent, back) == ["item 3: param4 nan uploaded, 1 on the vehicle"]
    assert item_mismatches(sent, back, storage=Storage.ARDUCOPTER) == []


def test_a_change_the_storage_does_not_explain_is_reported() -> None:
    sent = [_it(1, 16, (0.0, 50.0, 0.0, NAN))]
    assert item_mismatches(sent, [_it(1, 16, (0.0, 50.0, 0.0, 0.0))],
                           storage=Storage.ARDUPLANE) == []
    assert item_mismatches(sent, [_it(1, 16, (0.0, 49.0, 0.0, 0.0))],
                           storage=Storage.ARDUPLANE) == [
        "item 1: param2 50 uploaded, 49 on the vehicle"]
    assert item_mismatches(sent, [_it(1, 16, (0.0, 50.0, 0.0, 0.0), z=40.02)],
                           storage=Storage.ARDUPLANE) == [
        "item 1: z 40 m uploaded, 40.02 m on the vehicle"]
    assert item_mismatches(sent, [_it(1, 16, (0.0, 50.0, 0.0, 0.0), autocontinue=0)],
                           storage=Storage.ARDUPLANE) == [
        "item 1: autocontinue 1 uploaded, 0"]


def test_fence_autocontinue_comes_back_zero_on_ardupilot() -> None:
    sent = [_it(0, 5002, (4.0, 0, 0, 0), frame=0, z=0.0, mission_type=1)]
    back = [_it(0, 5002, (4.0, 0, 0, 0), frame=0, z=0.0, mission_type=1, autocontinue=0)]
    assert item_mismatches(sent, back, storage=Storage.ARDUCOPTER) == []
    assert item_mismatches(sent, back) == ["item 0: autocontinue 1 uploaded, 0"]


def test_every_row_keeps_four_params() -> None:
    for (storage, command), row in STORED.items():
        assert isinstance(storage, Storage) and command > 0
        assert len(row.params) == 4
