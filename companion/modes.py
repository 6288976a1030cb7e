"""Which flight mode a vehicle's HEARTBEAT reports: is it flying its mission?

The companion commands one mode of its own: the clear hold of
:class:`companion.flight_events.HoldAt` (MAV_CMD_DO_REPOSITION), which puts PX4 in Hold
(AUTO.LOITER) and ArduPilot in GUIDED. Otherwise it only needs to know whether the autopilot
is still in its mission mode, and whether it left it for RTL. Encodings (the
tables ground stations decode, see ``sitl_stub/modes.py`` for the simulated side):

* PX4: ``custom_mode = (main_mode << 16) | (sub_mode << 24)``; AUTO is main mode 4, with
  sub mode 4 MISSION and 5 RTL (``px4_custom_mode.h``).
  Sub mode 3 is LOITER (Hold), where MAV_CMD_DO_REPOSITION puts it.
* ArduPilot: one number per vehicle type (``mode.h``): Plane AUTO 10, RTL 11, GUIDED 15;
  Copter AUTO 3, RTL 6, GUIDED 4; Rover AUTO 10, RTL 11, GUIDED 15. MAV_CMD_DO_REPOSITION
  with the change-mode flag puts them in GUIDED.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.messages import Flavour

__all__ = ["FlightMode", "flight_mode"]

_PX4_AUTO = 4
_PX4_MISSION = 4
_PX4_RTL = 5
_PX4_LOITER = 3

_MAV_TYPE_FIXED_WING = 1
_MAV_TYPE_GROUND_ROVER = 10
_MAV_TYPE_SURFACE_BOAT = 11
#: (AUTO, RTL, GUIDED) custom modes of ArduPilot by MAV_TYPE family; multirotors and
#: helicopters are ArduCopter.
_ARDUPLANE = (10, 11, 15)
_ARDUROVER = (10, 11, 15)
_ARDUCOPTER = (3, 6, 4)


@dataclass(frozen=True, slots=True)
class FlightMode:
    """What a HEARTBEAT says about the mode: in the mission mode, in RTL, its number, and
    whether it is the mode the companion's own hold (DO_REPOSITION) puts it in."""

    mission: bool
    rtl: bool
    custom_mode: int
    hold: bool = False

    def describe(self) -> str:
        """A short name for messages."""
        if self.mission:
            return "AUTO (mission)"
        if self.rtl:
            return "RTL"
        if self.hold:
            return "the companion's hold (Hold / GUIDED)"
        return f"custom mode {self.custom_mode}"


def flight_mode(flavour: Flavour, mav_type: int, custom_mode: int) -> FlightMode:
    """Decode a HEARTBEAT's mode.

    >>> flight_mode(Flavour.ARDUPILOT, 1, 11).describe()
    'RTL'
    >>> flight_mode(Flavour.PX4, 1, (4 << 16) | (4 << 24)).mission
    True
    """
    if flavour is Flavour.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return FlightMode(main == _PX4_AUTO and sub == _PX4_MISSION,
                          main == _PX4_AUTO and sub == _PX4_RTL, custom_mode,
                          main == _PX4_AUTO and sub == _PX4_LOITER)
    if flavour is Flavour.ARDUPILOT:
        if mav_type == _MAV_TYPE_FIXED_WING:
            auto, rtl, guided = _ARDUPLANE
        elif mav_type in (_MAV_TYPE_GROUND_ROVER, _MAV_TYPE_SURFACE_BOAT):
            auto, rtl, guided = _ARDUROVER
        else:
            auto, rtl, guided = _ARDUCOPTER
        return FlightMode(custom_mode == auto, custom_mode == rtl, custom_mode,
                          custom_mode == guided)
    # an autopilot we do not know the modes of: never claim it left its mission
    return FlightMode(True, False, custom_mode)
