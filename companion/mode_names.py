"""Flight-mode names and the mode numbers ``companion abort`` asks for, per autopilot.

Decoding for display and the encodings of hold / RTL / land (the tables ground stations
use; docs/autopilots.md):

* PX4: ``custom_mode = (main_mode << 16) | (sub_mode << 24)``; main modes 1 MANUAL,
  2 ALTCTL, 3 POSCTL, 4 AUTO, 5 ACRO, 6 OFFBOARD, 7 STABILIZED; AUTO sub modes 1 READY,
  2 TAKEOFF, 3 LOITER (Hold), 4 MISSION, 5 RTL, 6 LAND. Set with MAV_CMD_DO_SET_MODE
  (param1 = 1 custom-mode flag, param2 = main, param3 = sub).
* ArduPlane: one number (``mode.h``): 0 MANUAL, 2 STABILIZE, 5 FBWA, 10 AUTO, 11 RTL,
  12 LOITER, 13 TAKEOFF, 15 GUIDED, ...; ArduPlane has no LAND mode: a landing is a
  mission's landing sequence, started with MAV_CMD_DO_LAND_START.
* ArduCopter (multirotors, helicopters): 0 STABILIZE, 2 ALT_HOLD, 3 AUTO, 4 GUIDED,
  5 LOITER, 6 RTL, 9 LAND, 16 POSHOLD, 17 BRAKE, ...; set with DO_SET_MODE param2.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from companion.messages import Flavour

__all__ = ["AbortAction", "ModeRequest", "abort_request", "mode_name"]

#: MAV_TYPEs flown by ArduPlane (fixed wing and the VTOL types of a QuadPlane).
_PLANE_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})
#: MAV_TYPEs of ArduRover (ground rover, surface boat).
_ROVER_TYPES = frozenset({10, 11})
_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
             7: "STABILIZED", 8: "RATTITUDE"}
_PX4_AUTO_SUB = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
                 8: "FOLLOW_TARGET", 9: "PRECLAND"}
_PLANE = {0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA",
          6: "FBWB", 7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER",
          13: "TAKEOFF", 15: "GUIDED", 17: "QSTABILIZE", 18: "QHOVER", 19: "QLOITER",
          20: "QLAND", 21: "QRTL"}
_COPTER = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER",
           6: "RTL", 7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 15: "AUTOTUNE",
           16: "POSHOLD", 17: "BRAKE", 18: "THROW", 21: "SMART_RTL"}
_ROVER = {0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW",
          7: "SIMPLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED"}
_CMD_DO_SET_MODE = 176
_CMD_DO_LAND_START = 189
_CUSTOM_MODE_ENABLED = 1


class AbortAction(Enum):
    """What ``companion abort`` asks of the vehicle."""

    HOLD = "hold"
    RTL = "rtl"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class ModeRequest:
    """A COMMAND_LONG that carries out an :class:`AbortAction`, and how to confirm it.

    ``expect_custom_mode`` is the HEARTBEAT custom_mode that confirms it (ArduPlane's
    DO_LAND_START is confirmed by AUTO, the mode it flies the landing sequence in; None:
    nothing to confirm).
    """

    command: int
    params: tuple[float, ...]
    name: str
    expect_custom_mode: int | None


def _ardupilot_table(mav_type: int) -> dict[int, str]:
    if mav_type in _PLANE_TYPES:
        return _PLANE
    if mav_type in _ROVER_TYPES:
        return _ROVER
    return _COPTER


def mode_name(flavour: Flavour, mav_type: int, custom_mode: int) -> str:
    """A HEARTBEAT's mode as ground stations name it.

    >>> mode_name(Flavour.PX4, 1, (4 << 16) | (4 << 24))
    'AUTO.MISSION'
    >>> mode_name(Flavour.ARDUPILOT, 1, 12), mode_name(Flavour.ARDUPILOT, 2, 5)
    ('LOITER', 'LOITER')
    """
    if flavour is Flavour.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        name = _PX4_MAIN.get(main, f"main mode {main}")
        if main == 4:
            return f"{name}.{_PX4_AUTO_SUB.get(sub, f'sub mode {sub}')}"
        return name
    if flavour is Flavour.ARDUPILOT:
        return _ardupilot_table(mav_type).get(custom_mode, f"mode {custom_mode}")
    return f"custom mode {custom_mode}"


def abort_request(action: AbortAction, flavour: Flavour, mav_type: int) -> ModeRequest:
    """The command for ``action`` on this autopilot and airframe.

    Raises ValueError for an autopilot whose modes the companion does not know.

    >>> abort_request(AbortAction.HOLD, Flavour.PX4, 1).params
    (1.0, 4.0, 3.0)
    >>> abort_request(AbortAction.LAND, Flavour.ARDUPILOT, 1).name
    'DO_LAND_START (ArduPlane lands through its mission landing sequence)'
    """
    if flavour is Flavour.PX4:
        sub = {AbortAction.HOLD: 3, AbortAction.RTL: 5, AbortAction.LAND: 6}[action]
        return ModeRequest(_CMD_DO_SET_MODE, (float(_CUSTOM_MODE_ENABLED), 4.0, float(sub)),
                           f"AUTO.{_PX4_AUTO_SUB[sub]}", (4 << 16) | (sub << 24))
    if flavour is Flavour.ARDUPILOT:
        table = _ardupilot_table(mav_type)
        if table is _PLANE and action is AbortAction.LAND:
            # ArduPlane jumps to its mission's DO_LAND_START item and flies on in AUTO
            return ModeRequest(_CMD_DO_LAND_START, (), "DO_LAND_START (ArduPlane lands "
                               "through its mission landing sequence)",
                               next(n for n, name in _PLANE.items() if name == "AUTO"))
        if table is _ROVER and action is AbortAction.LAND:
            raise ValueError("land: a rover or boat does not land; use hold or rtl")
        wanted = {AbortAction.HOLD: ("HOLD", "LOITER"), AbortAction.RTL: ("RTL",),
                  AbortAction.LAND: ("LAND",)}[action]
        number = next(n for name in wanted for n, nm in table.items() if nm == name)
        return ModeRequest(_CMD_DO_SET_MODE, (float(_CUSTOM_MODE_ENABLED), float(number)),
                           table[number], number)
    raise ValueError(f"autopilot flavour {flavour.value}: its modes are not known to the "
                     f"companion; use the ground station")
