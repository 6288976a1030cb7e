"""Flight modes and their HEARTBEAT encoding per flavour and airframe.

PX4 packs ``custom_mode = (main_mode << 16) | (sub_mode << 24)`` (``px4_custom_mode.h``);
ArduPilot uses one number per vehicle (ArduPlane ``mode.h`` / ArduCopter ``mode.h``).
MAVSDK and QGC decode these tables, so they must match the real autopilots.
"""

from __future__ import annotations

import math
from enum import Enum

from sitl_stub.flavour import Flavour

__all__ = [
    "FlightMode",
    "base_mode",
    "decode_custom_mode",
    "decode_do_set_mode",
    "encode_custom_mode",
    "initial_mode",
    "param_int",
    "supported",
]

# MAV_MODE_FLAG
_CUSTOM_MODE_ENABLED = 1
_AUTO_ENABLED = 4
_GUIDED_ENABLED = 8
_STABILIZE_ENABLED = 16
_MANUAL_INPUT_ENABLED = 64
_SAFETY_ARMED = 128


class FlightMode(Enum):
    """Flight modes the stub implements (the union over flavours)."""

    MANUAL = "MANUAL"
    STABILIZED = "STABILIZED"
    ALTCTL = "ALTCTL"
    POSCTL = "POSCTL"
    HOLD = "HOLD"  # PX4 AUTO.LOITER, ArduPilot LOITER
    MISSION = "MISSION"  # PX4 AUTO.MISSION, ArduPilot AUTO
    RTL = "RTL"
    LAND = "LAND"
    TAKEOFF = "TAKEOFF"
    GUIDED = "GUIDED"  # ArduPilot only

    @property
    def is_auto(self) -> bool:
        """True for modes in which the autopilot navigates by itself."""
        return self not in (
            FlightMode.MANUAL,
            FlightMode.STABILIZED,
            FlightMode.ALTCTL,
            FlightMode.POSCTL,
        )


_PX4_MODES: dict[FlightMode, tuple[int, int]] = {
    FlightMode.MANUAL: (1, 0),
    FlightMode.ALTCTL: (2, 0),
    FlightMode.POSCTL: (3, 0),
    FlightMode.STABILIZED: (7, 0),
    FlightMode.TAKEOFF: (4, 2),
    FlightMode.HOLD: (4, 3),
    FlightMode.MISSION: (4, 4),
    FlightMode.RTL: (4, 5),
    FlightMode.LAND: (4, 6),
}

_PLANE_MODES: dict[FlightMode, int] = {
    FlightMode.MANUAL: 0,
    FlightMode.STABILIZED: 2,
    FlightMode.MISSION: 10,
    FlightMode.RTL: 11,
    FlightMode.HOLD: 12,
    FlightMode.TAKEOFF: 13,
    FlightMode.GUIDED: 15,
}

_COPTER_MODES: dict[FlightMode, int] = {
    FlightMode.STABILIZED: 0,
    FlightMode.ALTCTL: 2,
    FlightMode.MISSION: 3,
    FlightMode.GUIDED: 4,
    FlightMode.HOLD: 5,
    FlightMode.RTL: 6,
    FlightMode.LAND: 9,
    FlightMode.POSCTL: 16,
}


def _ardupilot_table(fixed_wing: bool) -> dict[FlightMode, int]:
    return _PLANE_MODES if fixed_wing else _COPTER_MODES


def supported(flavour: Flavour, fixed_wing: bool) -> frozenset[FlightMode]:
    """Modes available for this flavour and airframe."""
    if flavour is Flavour.PX4:
        return frozenset(_PX4_MODES)
    return frozenset(_ardupilot_table(fixed_wing))


def initial_mode(flavour: Flavour, fixed_wing: bool) -> FlightMode:
    """Mode after boot: PX4 Hold, ArduPlane MANUAL, ArduCopter STABILIZE."""
    if flavour is Flavour.PX4:
        return FlightMode.HOLD
    return FlightMode.MANUAL if fixed_wing else FlightMode.STABILIZED


def encode_custom_mode(flavour: Flavour, fixed_wing: bool, mode: FlightMode) -> int:
    """HEARTBEAT.custom_mode for a mode.

    >>> hex(encode_custom_mode(Flavour.PX4, True, FlightMode.MISSION))
    '0x4040000'
    >>> encode_custom_mode(Flavour.ARDUPILOT, False, FlightMode.MISSION)
    3
    """
    if flavour is Flavour.PX4:
        main, sub = _PX4_MODES[mode]
        return (main << 16) | (sub << 24)
    return _ardupilot_table(fixed_wing)[mode]


def decode_custom_mode(flavour: Flavour, fixed_wing: bool, custom_mode: int) -> FlightMode | None:
    """The mode a custom_mode number stands for, or None if the stub does not have it."""
    if flavour is Flavour.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return _decode_px4(main, sub)
    for mode, number in _ardupilot_table(fixed_wing).items():
        if number == custom_mode:
            return mode
    return None


def _decode_px4(main: int, sub: int) -> FlightMode | None:
    if main != 4:
        sub = 0
    for mode, (m, s) in _PX4_MODES.items():
        if (m, s) == (main, sub):
            return mode
    return None


def decode_do_set_mode(
    flavour: Flavour, fixed_wing: bool, base: float, param2: float, param3: float
) -> FlightMode | None:
    """The mode asked for by MAV_CMD_DO_SET_MODE (param1 base mode, param2/3 custom)."""
    if not param_int(base) & _CUSTOM_MODE_ENABLED:
        return None
    if flavour is Flavour.PX4:
        return _decode_px4(param_int(param2), param_int(param3))
    return decode_custom_mode(flavour, fixed_wing, param_int(param2))


def param_int(value: float, default: int = 0) -> int:
    """A float command parameter as an int; NaN / infinite / huge values give ``default``.

    >>> param_int(float("nan"), -1), param_int(4.0)
    (-1, 4)
    """
    if not math.isfinite(value) or abs(value) > 2**31:
        return default
    return int(value)


def base_mode(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode: CUSTOM_MODE_ENABLED, SAFETY_ARMED and the mode-class flags."""
    flags = _CUSTOM_MODE_ENABLED
    if armed:
        flags |= _SAFETY_ARMED
    if mode.is_auto:
        flags |= _AUTO_ENABLED | _GUIDED_ENABLED | _STABILIZE_ENABLED
    elif mode is FlightMode.MANUAL:
        flags |= _MANUAL_INPUT_ENABLED
    else:
        flags |= _MANUAL_INPUT_ENABLED | _STABILIZE_ENABLED
    return flags
