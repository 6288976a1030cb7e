"""What an autopilot stores of a mission item, so a read-back is compared field by field.

An autopilot does not keep every MISSION_ITEM_INT field it accepts. ArduPilot packs each
command into a 15-byte ``AP_Mission::Mission_Command`` (``mavlink_int_to_mission_cmd``) and
rebuilds the item from it on download (``mission_cmd_to_mavlink_int``): params it has no
room for come back 0, integers come back truncated, the altitude in whole centimetres.
Comparing a download with the upload therefore needs, per autopilot and command, which
fields survive and how — :data:`STORED`, a table keyed by (:class:`Storage`, command).

Rows come from the ArduPilot source (master, 2025: ``libraries/AP_Mission/AP_Mission.cpp``
and ``AC_Fence/AC_PolyFence_loader.cpp``) and were checked against the real ArduPlane and
ArduCopter SITL (``tests/real_autopilot/test_ardupilot_mission.py`` uploads and reads back
every command the companion sends, with values that would show a truncation):

* NAV_WAYPOINT: Plane keeps param2 (acceptance radius) and param3 (pass-by) as bytes
  (truncated, at most 255), param1/param4 come back 0; Copter keeps param1 (delay, uint16)
  only.
* NAV_LOITER_UNLIM: param3 as a uint16 radius with its sign (direction), the rest 0.
* NAV_LAND: param1 (abort altitude, uint16) and the sign of param4 (-1 when negative, else
  1: a NaN yaw comes back 1); param2/param3 0.
* NAV_TAKEOFF: param1 (minimum pitch, uint16), the rest 0.
* NAV_RETURN_TO_LAUNCH: nothing (no location either: x, y, z come back 0); its frame
  comes back 0 (GLOBAL) whatever was sent.
* Positions: lat/lon exact (1e-7 deg integers), z truncated to 0.01 m.
* Fence items (``AC_PolyFence_loader``): vertices' lat/lon, the vertex count (param1) and a
  circle's float radius (param1); ``autocontinue`` comes back 0.

PX4 (``src/modules/mavlink/mavlink_mission.cpp``: ``parse_mavlink_mission_item`` fills a
``mission_item_s`` with the fields each command uses, ``format_mavlink_mission_item``
rebuilds the item with every other param 0; checked against the real PX4 SIH SITL by
``tests/real_autopilot/test_px4_mission.py``):

* NAV_WAYPOINT: param1 (hold time) and param2 (acceptance radius) as floats, param3
  (pass radius) dropped, param4 (yaw) stored in radians wrapped to [0, 2 pi) and sent
  back in degrees: -30 comes back 330, NaN stays NaN.
* NAV_LOITER_UNLIM: param3 (radius, with its sign) and the yaw; param1/param2 dropped.
* NAV_LAND: param2 (precision landing mode, a uint16) and the yaw; param1 (abort
  altitude) and param3 dropped.
* NAV_TAKEOFF: the yaw only — param1 (minimum pitch) comes back 0 (the "item 0: param1
  15 uploaded, 0 on the vehicle" a user saw, issue 17).
* Items in MAV_FRAME_MISSION (NAV_RETURN_TO_LAUNCH): all params as sent.
* Positions: lat/lon exact, z as a float; the frame comes back as the ``_INT`` twin
  (3 → 6, 0 → 5), which is the same frame here.
* Fence items (``mission_fence_point_s``): the vertex count or the circle radius (param1),
  the rest 0; frame 5; ``autocontinue`` comes back 0 (the fence point has no such field).

Storage that is not in the table (another autopilot, a command without a row) is compared
as before: every field to float32 precision, a NaN sent may come back 0, and NAV_WAYPOINT's
param2 may come back 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

from companion.messages import Flavour, MavCmd, MavFrame, MissionItem

__all__ = [
    "STORED",
    "Keep",
    "Storage",
    "StoredItem",
    "storage_for",
    "stored_value",
]

_MAV_TYPE_FIXED_WING = 1


class Storage(Enum):
    """Whose mission storage a vehicle has (what it keeps of an item)."""

    ARDUPLANE = "arduplane"
    ARDUCOPTER = "arducopter"
    PX4 = "px4"
    #: unknown autopilot: compare everything, with the old tolerances
    GENERIC = "generic"


def storage_for(flavour: Flavour, mav_type: int) -> Storage:
    """The storage of a vehicle from its HEARTBEAT (autopilot → flavour, type).

    ArduPilot's fixed wings are ArduPlane; every other ArduPilot vehicle type is taken as
    ArduCopter's storage (the command packing differs only for NAV_WAYPOINT, between Plane
    and the rest).

    >>> storage_for(Flavour.ARDUPILOT, 1), storage_for(Flavour.ARDUPILOT, 2)
    (<Storage.ARDUPLANE: 'arduplane'>, <Storage.ARDUCOPTER: 'arducopter'>)
    """
    if flavour is Flavour.ARDUPILOT:
        return Storage.ARDUPLANE if mav_type == _MAV_TYPE_FIXED_WING else Storage.ARDUCOPTER
    if flavour is Flavour.PX4:
        return Storage.PX4
    return Storage.GENERIC


class Keep(Enum):
    """How one param survives the autopilot's storage."""

    #: stored as sent (float32)
    EXACT = "exact"
    #: not stored: comes back 0
    DROPPED = "dropped"
    #: truncated to an integer 0..255 (negative → 0, above → 255)
    UINT8 = "uint8"
    #: truncated to an integer 0..65535
    UINT16 = "uint16"
    #: |value| truncated to a uint16, the sign kept (a loiter's radius and direction)
    SIGNED_UINT16 = "signed uint16"
    #: only the sign: -1 when negative, else 1 (NaN → 1)
    SIGN = "sign"
    #: a yaw in degrees stored as radians wrapped to [0, 2 pi) (PX4): back in [0, 360)
    YAW_DEG = "yaw degrees"


def stored_value(keep: Keep, value: float) -> float:
    """What comes back of ``value`` stored as ``keep``.

    >>> stored_value(Keep.UINT8, 300.0), stored_value(Keep.SIGNED_UINT16, -203.7)
    (255.0, -203.0)
    >>> stored_value(Keep.SIGN, float("nan")), stored_value(Keep.DROPPED, 7.0)
    (1.0, 0.0)
    >>> round(stored_value(Keep.YAW_DEG, -30.0), 4), stored_value(Keep.YAW_DEG, 720.0)
    (330.0, 0.0)
    """
    if keep is Keep.EXACT:
        return value
    if keep is Keep.YAW_DEG:
        return value if math.isnan(value) else math.degrees(
            math.radians(value) % (2.0 * math.pi))
    if keep is Keep.DROPPED:
        return 0.0
    if keep is Keep.SIGN:
        return -1.0 if value < 0.0 else 1.0
    if math.isnan(value):
        return 0.0
    if keep is Keep.SIGNED_UINT16:
        return math.copysign(float(min(int(abs(value)), 0xFFFF)), value) if value else 0.0
    top = 0xFF if keep is Keep.UINT8 else 0xFFFF
    return float(min(max(int(value), 0), top))


@dataclass(frozen=True, slots=True)
class StoredItem:
    """What the storage keeps of one command.

    ``params`` gives param1..param4; ``z_step_m`` is the altitude's resolution (0: exact
    to float32); ``frame`` when not None is the frame every read-back has;
    ``autocontinue`` when not None is what every read-back has; ``location`` False: x, y
    and z are not stored (read back 0).
    """

    params: tuple[Keep, Keep, Keep, Keep]
    z_step_m: float = 0.0
    frame: int | None = None
    autocontinue: int | None = None
    location: bool = True

    def expected(self, item: MissionItem) -> MissionItem:
        """The item as it should come back from this storage."""
        p = [stored_value(k, float(getattr(item, f"param{i + 1}")))
             for i, k in enumerate(self.params)]
        return MissionItem(
            seq=item.seq, frame=item.frame if self.frame is None else self.frame,
            command=item.command, current=item.current,
            autocontinue=item.autocontinue if self.autocontinue is None else self.autocontinue,
            param1=p[0], param2=p[1], param3=p[2], param4=p[3],
            x=item.x if self.location else 0, y=item.y if self.location else 0,
            z=item.z if self.location else 0.0, mission_type=item.mission_type)


_E, _D, _U8, _U16, _S16, _SG, _YAW = (Keep.EXACT, Keep.DROPPED, Keep.UINT8, Keep.UINT16,
                                      Keep.SIGNED_UINT16, Keep.SIGN, Keep.YAW_DEG)
_CM = 0.01


def _ardupilot_common() -> dict[int, StoredItem]:
    return {
        MavCmd.NAV_LOITER_UNLIM: StoredItem((_D, _D, _S16, _D), _CM),
        MavCmd.NAV_RETURN_TO_LAUNCH: StoredItem((_D, _D, _D, _D), _CM,
                                                frame=int(MavFrame.GLOBAL), location=False),
        MavCmd.NAV_LAND: StoredItem((_U16, _D, _D, _SG), _CM),
        MavCmd.NAV_TAKEOFF: StoredItem((_U16, _D, _D, _D), _CM),
        MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION: StoredItem((_E, _D, _D, _D),
                                                              autocontinue=0),
        MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: StoredItem((_E, _D, _D, _D),
                                                              autocontinue=0),
        MavCmd.NAV_FENCE_CIRCLE_INCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
        MavCmd.NAV_FENCE_CIRCLE_EXCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
    }


def _px4() -> dict[int, StoredItem]:
    return {
        MavCmd.NAV_WAYPOINT: StoredItem((_E, _E, _D, _YAW)),
        MavCmd.NAV_LOITER_UNLIM: StoredItem((_D, _D, _E, _YAW)),
        MavCmd.NAV_LAND: StoredItem((_D, _U16, _D, _YAW)),
        MavCmd.NAV_TAKEOFF: StoredItem((_D, _D, _D, _YAW)),
        MavCmd.NAV_RETURN_TO_LAUNCH: StoredItem((_E, _E, _E, _E)),
        MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
        MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
        MavCmd.NAV_FENCE_CIRCLE_INCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
        MavCmd.NAV_FENCE_CIRCLE_EXCLUSION: StoredItem((_E, _D, _D, _D), autocontinue=0),
    }


#: (storage, command) → what is kept.
STORED: Mapping[tuple[Storage, int], StoredItem] = {
    **{(Storage.ARDUPLANE, int(c)): s for c, s in _ardupilot_common().items()},
    (Storage.ARDUPLANE, int(MavCmd.NAV_WAYPOINT)): StoredItem((_D, _U8, _U8, _D), _CM),
    **{(Storage.ARDUCOPTER, int(c)): s for c, s in _ardupilot_common().items()},
    (Storage.ARDUCOPTER, int(MavCmd.NAV_WAYPOINT)): StoredItem((_U16, _D, _D, _D), _CM),
    **{(Storage.PX4, int(c)): s for c, s in _px4().items()},
}
