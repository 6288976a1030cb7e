"""What each flavour keeps of a stored item (its read-back), as the real autopilot does.

Real ArduPilot packs each mission command into a 15-byte ``AP_Mission::Mission_Command``
(``mavlink_int_to_mission_cmd`` / ``mission_cmd_to_mavlink_int`` in
``libraries/AP_Mission/AP_Mission.cpp``, checked on the real ArduPlane and ArduCopter SITL).
A download rebuilds each item from that: params without room come back 0, integers
truncated, the altitude in whole centimetres (truncated), the frame of a command without a
location 0 (GLOBAL); fence items come back with ``autocontinue`` 0. Commands not listed
here keep their params (the stub stores what it does not fly).

+----------------------+-------------------------------+-------------------------------+
| command              | ArduPlane keeps               | ArduCopter keeps              |
+======================+===============================+===============================+
| NAV_WAYPOINT 16      | p2, p3 as bytes (≤ 255)       | p1 as uint16                  |
| NAV_LOITER_UNLIM 17  | p3 as ±uint16                 | p3 as ±uint16                 |
| NAV_RTL 20           | nothing, frame → 0            | nothing, frame → 0            |
| NAV_LAND 21          | p1 uint16, sign of p4 (±1)    | p1 uint16, sign of p4 (±1)    |
| NAV_TAKEOFF 22       | p1 uint16                     | p1 uint16                     |
| fence 5001-5004      | p1; autocontinue → 0          | p1; autocontinue → 0          |
+----------------------+-------------------------------+-------------------------------+

Real PX4 (``src/modules/mavlink/mavlink_mission.cpp``: ``parse_mavlink_mission_item`` keeps
the fields each command uses in a ``mission_item_s``, ``format_mavlink_mission_item``
rebuilds the item with the other params 0; checked on the real PX4 SIH SITL):

+----------------------+------------------------------------------------------------------+
| command              | PX4 keeps                                                        |
+======================+==================================================================+
| NAV_WAYPOINT 16      | p1, p2; p4 (yaw) wrapped to [0, 360)                             |
| NAV_LOITER_UNLIM 17  | p3; p4 wrapped                                                   |
| NAV_LAND 21          | p2 as uint16; p4 wrapped                                         |
| NAV_TAKEOFF 22       | p4 wrapped                                                       |
| frame-2 items (RTL)  | everything                                                       |
| fence 5001-5004      | p1; frame → 5; autocontinue → 0                                  |
+----------------------+------------------------------------------------------------------+

Positional items come back in the ``_INT`` twin of their frame (0 → 5, 3 → 6).

The stub imports nothing of the companion; ``companion/readback.py`` holds the same facts
from the other side (what a read-back may differ by).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:  # mission_store imports this module
    from sitl_stub.mission_store import MissionItem

__all__ = ["ardupilot_stored", "px4_stored"]

Keep = Literal["exact", "zero", "u8", "u16", "s16", "sign", "yaw"]

_CMD_WAYPOINT = 16
_CMD_LOITER_UNLIM = 17
_CMD_RTL = 20
_CMD_LAND = 21
_CMD_TAKEOFF = 22
_FENCE = (5001, 5002, 5003, 5004)

_COMMON: dict[int, tuple[Keep, Keep, Keep, Keep]] = {
    _CMD_LOITER_UNLIM: ("zero", "zero", "s16", "zero"),
    _CMD_RTL: ("zero", "zero", "zero", "zero"),
    _CMD_LAND: ("u16", "zero", "zero", "sign"),
    _CMD_TAKEOFF: ("u16", "zero", "zero", "zero"),
    **{c: ("exact", "zero", "zero", "zero") for c in _FENCE},
}
_PLANE_WAYPOINT: tuple[Keep, Keep, Keep, Keep] = ("zero", "u8", "u8", "zero")
_COPTER_WAYPOINT: tuple[Keep, Keep, Keep, Keep] = ("u16", "zero", "zero", "zero")


def _kept(keep: Keep, value: float) -> float:
    if keep == "exact":
        return value
    if keep == "yaw":
        return value if math.isnan(value) else math.degrees(math.radians(value)
                                                            % (2.0 * math.pi))
    if keep == "zero":
        return 0.0
    if keep == "sign":
        return -1.0 if value < 0.0 else 1.0
    if math.isnan(value):
        return 0.0
    if keep == "s16":
        return math.copysign(float(min(int(abs(value)), 0xFFFF)), value) if value else 0.0
    top = 0xFF if keep == "u8" else 0xFFFF
    return float(min(max(int(value), 0), top))


def ardupilot_stored(item: MissionItem, *, fixed_wing: bool) -> MissionItem:
    """``item`` as real ArduPlane (``fixed_wing``) or ArduCopter would read it back."""
    keeps = _COMMON.get(item.command)
    if item.command == _CMD_WAYPOINT:
        keeps = _PLANE_WAYPOINT if fixed_wing else _COPTER_WAYPOINT
    out = item
    if keeps is not None:
        p = [_kept(k, v) for k, v in zip(keeps, (item.param1, item.param2, item.param3,
                                                  item.param4), strict=True)]
        out = replace(out, param1=p[0], param2=p[1], param3=p[2], param4=p[3])
    if item.command == _CMD_RTL:
        out = replace(out, frame=0, x=0, y=0, z=0.0)
    if item.command in _FENCE:
        out = replace(out, autocontinue=0)
    return out


_PX4: dict[int, tuple[Keep, Keep, Keep, Keep]] = {
    _CMD_WAYPOINT: ("exact", "exact", "zero", "yaw"),
    _CMD_LOITER_UNLIM: ("zero", "zero", "exact", "yaw"),
    _CMD_LAND: ("zero", "u16", "zero", "yaw"),
    _CMD_TAKEOFF: ("zero", "zero", "zero", "yaw"),
    **{c: ("exact", "zero", "zero", "zero") for c in _FENCE},
}
_FRAME_MISSION = 2
_INT_TWIN = {0: 5, 3: 6}


def px4_stored(item: MissionItem) -> MissionItem:
    """``item`` as real PX4 reads it back."""
    if item.frame == _FRAME_MISSION:
        return item
    keeps = _PX4.get(item.command)
    out = replace(item, frame=_INT_TWIN.get(item.frame, item.frame))
    if keeps is not None:
        p = [_kept(k, v) for k, v in zip(keeps, (item.param1, item.param2, item.param3,
                                                  item.param4), strict=True)]
        out = replace(out, param1=p[0], param2=p[1], param3=p[2], param4=p[3])
    if item.command in _FENCE:
        out = replace(out, frame=5, autocontinue=0)
    return out
