"""Stored plans (mission, fence, rally), item validation and flavour-specific read-back.

A :class:`MissionItem` mirrors MISSION_ITEM_INT. :func:`validate_item` gives the
MAV_MISSION_RESULT an autopilot of the flavour would answer for one item;
:func:`validate_plan` checks a whole plan once the last item has arrived (fence polygons).
:class:`MissionStore` holds the *active* plans; a plan is replaced in one go by
:meth:`MissionStore.replace`, which is what makes uploads atomic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import IntEnum

from sitl_stub.flavour import FlavourTraits
from sitl_stub.storage import ardupilot_stored, px4_stored

__all__ = [
    "FLYABLE_COMMANDS",
    "GLOBAL_FRAMES",
    "POSITIONAL_COMMANDS",
    "Home",
    "MissionItem",
    "MissionResult",
    "MissionStore",
    "MissionType",
    "validate_item",
    "validate_plan",
]


class MissionType(IntEnum):
    """MAV_MISSION_TYPE."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


# MAV_FRAME
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11
#: Frames whose x/y are lat/lon (scaled 1e7 in MISSION_ITEM_INT).
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
_ABSOLUTE_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
_READBACK_FRAME = {
    FRAME_GLOBAL_INT: FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_GLOBAL_TERRAIN_ALT_INT: FRAME_GLOBAL_TERRAIN_ALT,
}

# MAV_CMD
CMD_NAV_WAYPOINT = 16
CMD_NAV_LOITER_UNLIM = 17
CMD_NAV_LOITER_TURNS = 18
CMD_NAV_LOITER_TIME = 19
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_NAV_LOITER_TO_ALT = 31
CMD_NAV_DELAY = 93
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_POLYGON_VERTEX_INCLUSION = 5001
CMD_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_RALLY_POINT = 5100

#: Navigation commands the stub flies.
FLYABLE_COMMANDS = frozenset(
    {
        CMD_NAV_WAYPOINT,
        CMD_NAV_LOITER_UNLIM,
        CMD_NAV_LOITER_TIME,
        CMD_NAV_RETURN_TO_LAUNCH,
        CMD_NAV_LAND,
        CMD_NAV_TAKEOFF,
    }
)
#: Commands whose x/y/z are a position.
POSITIONAL_COMMANDS = frozenset(
    {
        CMD_NAV_WAYPOINT,
        CMD_NAV_LOITER_UNLIM,
        CMD_NAV_LOITER_TURNS,
        CMD_NAV_LOITER_TIME,
        CMD_NAV_LAND,
        CMD_NAV_TAKEOFF,
        CMD_NAV_LOITER_TO_ALT,
    }
)
#: Non-flyable commands PX4 would store; they are skipped in flight (DO_CHANGE_SPEED is applied).
_PX4_EXTRA_COMMANDS = frozenset(
    {
        CMD_NAV_LOITER_TURNS,
        CMD_NAV_LOITER_TO_ALT,
        CMD_NAV_DELAY,
        CMD_DO_CHANGE_SPEED,
        CMD_DO_SET_HOME,
        183,
        184,
        189,
        195,
        197,
        201,
        203,
        205,
        206,
        2000,
        2001,
        2500,
        2501,
        3000,
    }
)
_FENCE_COMMANDS = frozenset(
    {
        CMD_FENCE_RETURN_POINT,
        CMD_FENCE_POLYGON_VERTEX_INCLUSION,
        CMD_FENCE_POLYGON_VERTEX_EXCLUSION,
        CMD_FENCE_CIRCLE_INCLUSION,
        CMD_FENCE_CIRCLE_EXCLUSION,
    }
)
_POLYGON_COMMANDS = frozenset(
    {CMD_FENCE_POLYGON_VERTEX_INCLUSION, CMD_FENCE_POLYGON_VERTEX_EXCLUSION}
)
_CIRCLE_COMMANDS = frozenset({CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION})

#: Largest plans accepted (MISSION_COUNT beyond this -> NO_SPACE).
MAX_ITEMS: dict[MissionType, int] = {
    MissionType.MISSION: 1000,
    MissionType.FENCE: 256,
    MissionType.RALLY: 32,
}


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One plan item, as in MISSION_ITEM_INT (x/y are lat/lon * 1e7 in global frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (global frames)."""
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (global frames)."""
        return self.y / 1e7

    @property
    def is_relative_alt(self) -> bool:
        """True when z is above home rather than AMSL."""
        return self.frame not in _ABSOLUTE_FRAMES

    def alt_amsl_m(self, home_alt_m: float) -> float:
        """The item's altitude AMSL (relative and terrain frames are above home: flat world)."""
        return self.z + home_alt_m if self.is_relative_alt else self.z


@dataclass(frozen=True, slots=True)
class Home:
    """Home position: geodetic and local."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    x_m: float
    y_m: float


def validate_item(
    item: MissionItem, mission_type: MissionType, traits: FlavourTraits
) -> MissionResult:
    """The MAV_MISSION_RESULT an autopilot of this flavour gives for one uploaded item."""
    if item.mission_type != mission_type:
        return MissionResult.ERROR
    if mission_type is MissionType.MISSION:
        return _validate_mission_item(item, traits)
    if mission_type is MissionType.FENCE:
        if item.command not in _FENCE_COMMANDS:
            return MissionResult.UNSUPPORTED
        if item.frame not in (GLOBAL_FRAMES - {10, 11}):
            return MissionResult.UNSUPPORTED_FRAME
        if item.command in _POLYGON_COMMANDS and not (
            math.isfinite(item.param1) and item.param1 >= 3
        ):
            return MissionResult.INVALID_PARAM1
        if item.command in _CIRCLE_COMMANDS and not (
            math.isfinite(item.param1) and item.param1 > 0
        ):
            return MissionResult.INVALID_PARAM1
        return _validate_position(item)
    if item.command != CMD_RALLY_POINT:
        return MissionResult.UNSUPPORTED
    if item.frame not in (GLOBAL_FRAMES - {10, 11}):
        return MissionResult.UNSUPPORTED_FRAME
    return _validate_position(item)


def _validate_mission_item(item: MissionItem, traits: FlavourTraits) -> MissionResult:
    known = item.command in FLYABLE_COMMANDS or item.command in _PX4_EXTRA_COMMANDS
    if not known and not traits.accept_unknown_commands:
        return MissionResult.UNSUPPORTED
    frames = {0, 2, 3, 5, 6} | ({10, 11} if traits.terrain_frames else set())
    if item.frame not in frames:
        return MissionResult.UNSUPPORTED_FRAME
    if item.command in POSITIONAL_COMMANDS:
        if item.frame == FRAME_MISSION:
            return MissionResult.UNSUPPORTED_FRAME
        return _validate_position(item)
    return MissionResult.ACCEPTED


def _validate_position(item: MissionItem) -> MissionResult:
    if not -900_000_000 <= item.x <= 900_000_000:
        return MissionResult.INVALID_PARAM5_X
    if not -1_800_000_000 <= item.y <= 1_800_000_000:
        return MissionResult.INVALID_PARAM6_Y
    if not math.isfinite(item.z):
        return MissionResult.INVALID_PARAM7
    return MissionResult.ACCEPTED


def validate_plan(items: Sequence[MissionItem], mission_type: MissionType) -> MissionResult:
    """Whole-plan checks once every item is in: fence polygons must be complete."""
    if mission_type is not MissionType.FENCE:
        return MissionResult.ACCEPTED
    i = 0
    returns = 0
    while i < len(items):
        it = items[i]
        if it.command == CMD_FENCE_RETURN_POINT:
            returns += 1
        if it.command in _POLYGON_COMMANDS:
            n = int(it.param1)
            run = items[i : i + n]
            if len(run) < n or any(r.command != it.command or int(r.param1) != n for r in run):
                return MissionResult.INVALID
            i += n
            continue
        i += 1
    return MissionResult.INVALID if returns > 1 else MissionResult.ACCEPTED


class MissionStore:
    """The active plan of each type. Only :meth:`replace` and :meth:`clear` change them."""

    def __init__(self, traits: FlavourTraits, *, fixed_wing: bool) -> None:
        self._traits = traits
        self._fixed_wing = fixed_wing
        self._plans: dict[MissionType, tuple[MissionItem, ...]] = {
            MissionType.MISSION: (),
            MissionType.FENCE: (),
            MissionType.RALLY: (),
        }
        self.home: Home | None = None
        #: Number of accepted replacements per type (uploads and clears).
        self.generation: dict[MissionType, int] = dict.fromkeys(self._plans, 0)

    def plan(self, mission_type: MissionType) -> tuple[MissionItem, ...]:
        """The stored plan, as flown (ArduPilot: seq 0 is the home placeholder)."""
        if (
            mission_type is MissionType.MISSION
            and self._traits.home_at_seq0
            and not self._plans[mission_type]
        ):
            return (self._home_item(),)
        return self._plans[mission_type]

    def count(self, mission_type: MissionType) -> int:
        """Number of items a download reports (ArduPilot missions include home at seq 0)."""
        return len(self.plan(mission_type))

    def replace(self, mission_type: MissionType, items: Sequence[MissionItem]) -> None:
        """Make ``items`` the active plan (ArduPilot: item 0 is replaced by home)."""
        stored = tuple(replace(it, seq=i) for i, it in enumerate(items))
        if mission_type is MissionType.MISSION and self._traits.home_at_seq0:
            stored = (self._home_item(), *stored[1:]) if stored else ()
        self._plans[mission_type] = stored
        self.generation[mission_type] += 1

    def clear(self, mission_type: MissionType) -> None:
        """Empty one plan."""
        self.replace(mission_type, ())

    def readback(self, mission_type: MissionType, seq: int, current_seq: int) -> MissionItem:
        """Item ``seq`` as a download returns it (flavour-specific normalisation)."""
        item = self.plan(mission_type)[seq]
        if mission_type is MissionType.MISSION and self._traits.home_at_seq0 and seq == 0:
            item = self._home_item()
        if self._traits.ardupilot_readback:
            frame = _READBACK_FRAME.get(item.frame, item.frame)
            z = round(item.z * 100.0) / 100.0 if item.frame in GLOBAL_FRAMES else item.z
            item = replace(item, frame=frame, z=z, current=0)
            if not (mission_type is MissionType.MISSION and seq == 0):
                item = ardupilot_stored(item, fixed_wing=self._fixed_wing)
            return item
        if self._traits.px4_readback:
            item = px4_stored(item)
        if self._traits.mark_current_on_readback and mission_type is MissionType.MISSION:
            return replace(item, current=1 if seq == current_seq else 0)
        return replace(item, current=0)

    def _home_item(self) -> MissionItem:
        h = self.home
        if h is None:
            return MissionItem(
                0, FRAME_GLOBAL, CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0
            )
        return MissionItem(
            0,
            FRAME_GLOBAL,
            CMD_NAV_WAYPOINT,
            0,
            1,
            0.0,
            0.0,
            0.0,
            0.0,
            round(h.lat_deg * 1e7),
            round(h.lon_deg * 1e7),
            h.alt_m,
        )
