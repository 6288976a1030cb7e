"""Typed MAVLink messages and enums the companion uses, free of pymavlink.

Every message the companion sends or reads is a frozen dataclass whose field names are the
MAVLink field names (common.xml), so :mod:`companion.link` converts them to and from the
pymavlink codec generically and nothing else in the companion touches the codec. The wire
units are the MAVLink ones and are stated per class: lat/lon as ``int`` degrees·1e7
(``degE7``), altitudes in mm where MAVLink says so, ``z`` of a mission item in metres.
Values in SI units with unit-suffixed names are built from these in
:mod:`companion.telemetry`.

>>> MissionResult(13).describe()
'MAV_MISSION_INVALID_SEQUENCE (13): item received out of sequence'
>>> Flavour.from_autopilot(3), Flavour.from_autopilot(12), Flavour.from_autopilot(0)
(<Flavour.ARDUPILOT: 'ardupilot'>, <Flavour.PX4: 'px4'>, <Flavour.GENERIC: 'generic'>)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum

__all__ = [
    "GLOBAL_FRAMES",
    "AdsbVehicle",
    "CommandAck",
    "CommandInt",
    "CommandLong",
    "EkfStatusReport",
    "ExtendedSysState",
    "Flavour",
    "GlobalPositionInt",
    "GpsRawInt",
    "Heartbeat",
    "HomePosition",
    "MavCmd",
    "MavFrame",
    "MavResult",
    "Message",
    "MissionAck",
    "MissionCount",
    "MissionCurrent",
    "MissionItem",
    "MissionItemInt",
    "MissionItemReached",
    "MissionRequest",
    "MissionRequestInt",
    "MissionRequestList",
    "MissionResult",
    "MissionSetCurrent",
    "MissionType",
    "ObstacleDistance",
    "Packet",
    "StatusText",
    "SysStatus",
]

MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_STATE_ACTIVE = 4
#: SYS_STATUS sensor bit: pre-arm checks passed (MAV_SYS_STATUS_PREARM_CHECK).
MAV_SYS_STATUS_PREARM_CHECK = 0x10000000


class Flavour(Enum):
    """Which autopilot conventions to follow (INTEROP §1.10), from HEARTBEAT.autopilot."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"
    GENERIC = "generic"

    @classmethod
    def from_autopilot(cls, autopilot: int) -> Flavour:
        """3 (ARDUPILOTMEGA) → ARDUPILOT, 12 (PX4) → PX4, anything else → GENERIC."""
        if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
            return cls.ARDUPILOT
        if autopilot == MAV_AUTOPILOT_PX4:
            return cls.PX4
        return cls.GENERIC

    @property
    def has_home_at_seq0(self) -> bool:
        """ArduPilot stores home as mission item 0; uploads carry a placeholder there."""
        return self is Flavour.ARDUPILOT

    @property
    def atomic_upload(self) -> bool:
        """False when a failed upload can leave a mix of old and new items (ArduPilot)."""
        return self is not Flavour.ARDUPILOT


class MissionType(IntEnum):
    """MAV_MISSION_TYPE."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MavFrame(IntEnum):
    """The MAV_FRAME values mission items use."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11

    def canonical(self) -> MavFrame:
        """The frame with the deprecated ``_INT`` twin folded onto its synonym (5→0, 6→3, 11→10)."""
        return _CANONICAL_FRAME.get(self, self)


_CANONICAL_FRAME = {
    MavFrame.GLOBAL_INT: MavFrame.GLOBAL,
    MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT_INT: MavFrame.GLOBAL_TERRAIN_ALT,
}

#: Frames whose x/y are latitude/longitude (degE7 in MISSION_ITEM_INT).
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})


class MavCmd(IntEnum):
    """The MAV_CMD values the companion emits or reads."""

    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_SET_MISSION_CURRENT = 224
    SET_MESSAGE_INTERVAL = 511
    NAV_FENCE_RETURN_POINT = 5000
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT, the ``type`` of MISSION_ACK."""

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

    def describe(self) -> str:
        """``MAV_MISSION_<NAME> (<code>): <meaning>``."""
        return f"MAV_MISSION_{self.name} ({int(self)}): {_RESULT_TEXT[self]}"

    @classmethod
    def describe_code(cls, code: int) -> str:
        """Like :meth:`describe`, also for a code this enum does not know."""
        try:
            return cls(code).describe()
        except ValueError:
            return f"unknown MAV_MISSION_RESULT {code}"


_RESULT_TEXT = {
    MissionResult.ACCEPTED: "mission accepted",
    MissionResult.ERROR: "generic error / not accepting mission commands at all right now",
    MissionResult.UNSUPPORTED_FRAME: "coordinate frame is not supported",
    MissionResult.UNSUPPORTED: "command is not supported",
    MissionResult.NO_SPACE: "mission items exceed storage space",
    MissionResult.INVALID: "one of the parameters has an invalid value",
    MissionResult.INVALID_PARAM1: "param1 has an invalid value",
    MissionResult.INVALID_PARAM2: "param2 has an invalid value",
    MissionResult.INVALID_PARAM3: "param3 has an invalid value",
    MissionResult.INVALID_PARAM4: "param4 has an invalid value",
    MissionResult.INVALID_PARAM5_X: "x / param5 (latitude) has an invalid value",
    MissionResult.INVALID_PARAM6_Y: "y / param6 (longitude) has an invalid value",
    MissionResult.INVALID_PARAM7: "z / param7 (altitude) has an invalid value",
    MissionResult.INVALID_SEQUENCE: "item received out of sequence",
    MissionResult.DENIED: "not accepting mission commands from this communication partner",
    MissionResult.OPERATION_CANCELLED: "current mission operation cancelled",
}


class MavResult(IntEnum):
    """MAV_RESULT, the ``result`` of COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9

    @classmethod
    def describe_code(cls, code: int) -> str:
        """``MAV_RESULT_<NAME> (<code>)``."""
        try:
            return f"MAV_RESULT_{cls(code).name} ({code})"
        except ValueError:
            return f"unknown MAV_RESULT {code}"


# -- mission items -----------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission / fence / rally item, exactly the payload of MISSION_ITEM_INT.

    ``x``/``y`` are latitude/longitude in degE7 for the global frames (:data:`GLOBAL_FRAMES`),
    otherwise the raw param5/param6 as ints; ``z`` is metres (relative to home in frame 3).
    """

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = 0


# -- messages ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Heartbeat:
    """HEARTBEAT (0)."""

    type: int
    autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    mavlink_version: int = 3


@dataclass(frozen=True, slots=True)
class MissionCount:
    """MISSION_COUNT (44): starts an upload, answers a download."""

    target_system: int
    target_component: int
    count: int
    mission_type: int = 0
    opaque_id: int = 0


@dataclass(frozen=True, slots=True)
class MissionRequest:
    """MISSION_REQUEST (40), deprecated but what ArduPilot sends during uploads."""

    target_system: int
    target_component: int
    seq: int
    mission_type: int = 0


@dataclass(frozen=True, slots=True)
class MissionRequestInt:
    """MISSION_REQUEST_INT (51)."""

    target_system: int
    target_component: int
    seq: int
    mission_type: int = 0


@dataclass(frozen=True, slots=True)
class MissionItemInt:
    """MISSION_ITEM_INT (73): a :class:`MissionItem` addressed to a component."""

    target_system: int
    target_component: int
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

    @classmethod
    def addressed(cls, item: MissionItem, target_system: int,
                  target_component: int) -> MissionItemInt:
        """The message carrying ``item`` to ``(target_system, target_component)``."""
        return cls(target_system, target_component, item.seq, item.frame, item.command,
                   item.current, item.autocontinue, item.param1, item.param2, item.param3,
                   item.param4, item.x, item.y, item.z, item.mission_type)

    def item(self) -> MissionItem:
        """The item without the addressing."""
        return MissionItem(self.seq, self.frame, self.command, self.current, self.autocontinue,
                           self.param1, self.param2, self.param3, self.param4, self.x, self.y,
                           self.z, self.mission_type)


@dataclass(frozen=True, slots=True)
class MissionAck:
    """MISSION_ACK (47); ``type`` is a :class:`MissionResult` code."""

    target_system: int
    target_component: int
    type: int
    mission_type: int = 0
    opaque_id: int = 0


@dataclass(frozen=True, slots=True)
class MissionRequestList:
    """MISSION_REQUEST_LIST (43): starts a download."""

    target_system: int
    target_component: int
    mission_type: int = 0


@dataclass(frozen=True, slots=True)
class MissionSetCurrent:
    """MISSION_SET_CURRENT (41), the fallback for DO_SET_MISSION_CURRENT."""

    target_system: int
    target_component: int
    seq: int


@dataclass(frozen=True, slots=True)
class MissionCurrent:
    """MISSION_CURRENT (42). ``total`` excludes ArduPilot's home; 65535 = no mission."""

    seq: int
    total: int = 65535
    mission_state: int = 0
    mission_mode: int = 0
    mission_id: int = 0
    fence_id: int = 0
    rally_points_id: int = 0


@dataclass(frozen=True, slots=True)
class MissionItemReached:
    """MISSION_ITEM_REACHED (46)."""

    seq: int


@dataclass(frozen=True, slots=True)
class CommandLong:
    """COMMAND_LONG (76)."""

    target_system: int
    target_component: int
    command: int
    confirmation: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    param5: float = 0.0
    param6: float = 0.0
    param7: float = 0.0


@dataclass(frozen=True, slots=True)
class CommandInt:
    """COMMAND_INT (75): a command with a position (``x``/``y`` degE7, ``z`` metres in
    ``frame``), e.g. MAV_CMD_DO_REPOSITION, which ArduPilot takes only this way."""

    target_system: int
    target_component: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0


@dataclass(frozen=True, slots=True)
class CommandAck:
    """COMMAND_ACK (77); ``result`` is a :class:`MavResult` code."""

    command: int
    result: int
    target_system: int = 0
    target_component: int = 0


@dataclass(frozen=True, slots=True)
class GlobalPositionInt:
    """GLOBAL_POSITION_INT (33): lat/lon degE7, alt/relative_alt mm, v* cm/s, hdg cdeg."""

    time_boot_ms: int
    lat: int
    lon: int
    alt: int
    relative_alt: int
    vx: int
    vy: int
    vz: int
    hdg: int


@dataclass(frozen=True, slots=True)
class GpsRawInt:
    """GPS_RAW_INT (24), the fields readiness needs: fix_type (3 = 3D), lat/lon degE7."""

    fix_type: int
    lat: int
    lon: int
    satellites_visible: int


@dataclass(frozen=True, slots=True)
class SysStatus:
    """SYS_STATUS (1), the sensor bitmaps (MAV_SYS_STATUS_SENSOR)."""

    onboard_control_sensors_present: int
    onboard_control_sensors_enabled: int
    onboard_control_sensors_health: int
    #: battery voltage in mV (UINT16_MAX: unknown)
    voltage_battery: int = 65535
    #: battery current in cA (-1: unknown)
    current_battery: int = -1
    #: remaining battery in % (-1: unknown)
    battery_remaining: int = -1


@dataclass(frozen=True, slots=True)
class HomePosition:
    """HOME_POSITION (242): latitude/longitude degE7, altitude mm AMSL."""

    latitude: int
    longitude: int
    altitude: int


@dataclass(frozen=True, slots=True)
class ExtendedSysState:
    """EXTENDED_SYS_STATE (245): MAV_VTOL_STATE and MAV_LANDED_STATE."""

    vtol_state: int
    landed_state: int


@dataclass(frozen=True, slots=True)
class EkfStatusReport:
    """EKF_STATUS_REPORT (193, ardupilotmega): EKF_STATUS_FLAGS bitmap."""

    flags: int


@dataclass(frozen=True, slots=True)
class ObstacleDistance:
    """OBSTACLE_DISTANCE (330): a range sensor's sectors.

    ``distances`` in cm per sector (``max_distance + 1``: nothing there; UINT16_MAX: unknown
    or not used), sector ``i`` at ``angle_offset + i * increment`` degrees clockwise from
    north (``frame`` 0 GLOBAL or 1 LOCAL_NED) or from the vehicle's nose (12 BODY_FRD);
    ``increment_f`` (deg) overrides the integer ``increment`` when > 0.
    """

    time_usec: int
    sensor_type: int
    distances: tuple[int, ...]
    increment: int
    min_distance: int
    max_distance: int
    increment_f: float = 0.0
    angle_offset: float = 0.0
    frame: int = 0


@dataclass(frozen=True, slots=True)
class AdsbVehicle:
    """ADSB_VEHICLE (246): one traffic report the autopilot's ADS-B receiver heard.

    ``lat``/``lon`` degE7; ``altitude`` mm (AMSL; ``altitude_type`` 0 pressure/QNH, 1
    geometric); ``heading`` cdeg of course over ground; ``hor_velocity`` cm/s;
    ``ver_velocity`` cm/s up; ``tslc`` whole seconds since the receiver last heard the
    aircraft; ``flags`` ADSB_FLAGS (which fields are valid: :mod:`companion.adsb`).
    """

    ICAO_address: int
    lat: int
    lon: int
    altitude_type: int
    altitude: int
    heading: int
    hor_velocity: int
    ver_velocity: int
    callsign: str
    emitter_type: int
    tslc: int
    flags: int
    squawk: int = 0


@dataclass(frozen=True, slots=True)
class StatusText:
    """STATUSTEXT (253): severity (MAV_SEVERITY) and text."""

    severity: int
    text: str


Message = (
    Heartbeat | MissionCount | MissionRequest | MissionRequestInt | MissionItemInt | MissionAck
    | MissionRequestList | MissionSetCurrent | MissionCurrent | MissionItemReached | CommandLong
    | CommandInt | CommandAck | GlobalPositionInt | GpsRawInt | SysStatus | HomePosition
    | ExtendedSysState | EkfStatusReport | ObstacleDistance | AdsbVehicle | StatusText
)


@dataclass(frozen=True, slots=True)
class Packet:
    """A received message with the header fields a receiver filters on.

    ``time_s`` is the receiver's monotonic clock (``loop.time()``) at arrival.
    """

    message: Message
    src_system: int
    src_component: int
    signed: bool
    time_s: float
