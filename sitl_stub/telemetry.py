"""Telemetry: which messages each link gets at what rate, and how they are built.

:class:`Streams` is one link's schedule (simulated seconds). PX4 flavour links start with
:data:`DEFAULT_RATES_HZ`; ArduPilot flavour links start with HEARTBEAT only (INTEROP.md §6)
until SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM asks for more. :class:`TelemetryBuilder`
turns the autopilot state into pymavlink message objects.
"""

from __future__ import annotations

import math

from sitl_stub.autopilot import Autopilot
from sitl_stub.dialect import MavMessage, mavlink
from sitl_stub.flavour import Flavour, FlavourTraits
from sitl_stub.modes import FlightMode, base_mode, encode_custom_mode
from sitl_stub.navigator import MissionState

__all__ = ["DEFAULT_RATES_HZ", "REQUESTABLE", "Streams", "TelemetryBuilder"]

# message ids
MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE = 30
MSG_GLOBAL_POSITION_INT = 33
MSG_MISSION_CURRENT = 42
MSG_VFR_HUD = 74
MSG_AUTOPILOT_VERSION = 148
MSG_EKF_STATUS_REPORT = 193
MSG_HOME_POSITION = 242
MSG_EXTENDED_SYS_STATE = 245

#: Default stream rates (simulated Hz); "interval 0" in SET_MESSAGE_INTERVAL selects these.
DEFAULT_RATES_HZ: dict[int, float] = {
    MSG_HEARTBEAT: 1.0,
    MSG_SYS_STATUS: 1.0,
    MSG_GPS_RAW_INT: 2.0,
    MSG_ATTITUDE: 10.0,
    MSG_GLOBAL_POSITION_INT: 5.0,
    MSG_MISSION_CURRENT: 1.0,
    MSG_VFR_HUD: 4.0,
    MSG_HOME_POSITION: 0.5,
    MSG_EXTENDED_SYS_STATE: 1.0,
    MSG_EKF_STATUS_REPORT: 1.0,
}
_ARDUPILOT_ONLY = frozenset({MSG_EKF_STATUS_REPORT})
#: Messages REQUEST_MESSAGE can ask for (streamable ones plus AUTOPILOT_VERSION).
REQUESTABLE = frozenset(DEFAULT_RATES_HZ) | {MSG_AUTOPILOT_VERSION}

# REQUEST_DATA_STREAM groups (ArduPilot GCS_MAVLINK stream tables, reduced to what we send)
_STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    2: (
        MSG_SYS_STATUS,
        MSG_GPS_RAW_INT,
        MSG_MISSION_CURRENT,
        MSG_EXTENDED_SYS_STATE,
    ),  # EXTENDED_STATUS
    6: (MSG_GLOBAL_POSITION_INT,),  # POSITION
    10: (MSG_ATTITUDE,),  # EXTRA1
    11: (MSG_VFR_HUD,),  # EXTRA2
    12: (MSG_EKF_STATUS_REPORT,),  # EXTRA3
}

# MAV_SYS_STATUS_SENSOR bits
_SENSORS = (
    0x1
    | 0x2
    | 0x4
    | 0x8
    | 0x20
    | 0x400
    | 0x800
    | 0x1000
    | 0x2000
    | 0x4000
    | 0x8000
    | 0x200000
    | 0x2000000
)
_SENSOR_GPS = 0x20
_SENSOR_PREARM = 0x10000000
# MAV_PROTOCOL_CAPABILITY: MISSION_FLOAT | MISSION_INT | COMMAND_INT | MAVLINK2 | MISSION_FENCE
# | MISSION_RALLY
_CAPABILITIES = 0x1 | 0x4 | 0x8 | 0x2000 | 0x4000 | 0x8000
_G = 9.80665


class Streams:
    """One link's telemetry schedule."""

    def __init__(self, traits: FlavourTraits, now_s: float) -> None:
        self._traits = traits
        self._interval_s: dict[int, float] = {}
        self._next_s: dict[int, float] = {}
        rates = (
            {MSG_HEARTBEAT: 1.0}
            if traits.streams_on_request
            else {k: v for k, v in DEFAULT_RATES_HZ.items() if k not in _ARDUPILOT_ONLY}
        )
        for msg_id, hz in rates.items():
            self._set(msg_id, 1.0 / hz, now_s)

    def available(self, msg_id: int) -> bool:
        """True for messages this flavour can stream."""
        if msg_id not in DEFAULT_RATES_HZ:
            return False
        return self._traits.flavour is Flavour.ARDUPILOT or msg_id not in _ARDUPILOT_ONLY

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """SET_MESSAGE_INTERVAL: -1 stops, 0 selects the default rate; False if not streamable."""
        if not self.available(msg_id) or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            self._interval_s.pop(msg_id, None)
            self._next_s.pop(msg_id, None)
        elif interval_us == 0:
            self._set(msg_id, 1.0 / DEFAULT_RATES_HZ[msg_id], now_s)
        else:
            self._set(msg_id, max(interval_us * 1e-6, 1e-3), now_s)
        return True

    def interval_us(self, msg_id: int) -> int:
        """GET_MESSAGE_INTERVAL answer: -1 when off, 0 when not available."""
        if not self.available(msg_id):
            return 0
        iv = self._interval_s.get(msg_id)
        return -1 if iv is None else round(iv * 1e6)

    def request_data_stream(
        self, stream_id: int, rate_hz: float, start: bool, now_s: float
    ) -> None:
        """REQUEST_DATA_STREAM (ArduPilot): set every message of a group (0 = all)."""
        groups = _STREAM_GROUPS.values() if stream_id == 0 else [_STREAM_GROUPS.get(stream_id, ())]
        for group in groups:
            for msg_id in group:
                if start and rate_hz > 0:
                    self._set(msg_id, 1.0 / rate_hz, now_s)
                else:
                    self._interval_s.pop(msg_id, None)
                    self._next_s.pop(msg_id, None)

    def due(self, now_s: float) -> list[int]:
        """Messages due at ``now_s`` (each is then scheduled one interval later)."""
        out = []
        for msg_id, next_s in self._next_s.items():
            if now_s + 1e-9 >= next_s:
                out.append(msg_id)
                iv = self._interval_s[msg_id]
                nxt = next_s + iv
                self._next_s[msg_id] = nxt if nxt > now_s else now_s + iv
        return out

    def _set(self, msg_id: int, interval_s: float, now_s: float) -> None:
        self._interval_s[msg_id] = interval_s
        self._next_s[msg_id] = now_s


class TelemetryBuilder:
    """Builds telemetry messages from the autopilot state."""

    def __init__(self, ap: Autopilot, *, sysid: int) -> None:
        self._ap = ap
        self._sysid = sysid
        self._fix_key: tuple[float, float] | None = None
        self._fix: tuple[int, int] = (0, 0)

    def build(self, msg_id: int) -> MavMessage | None:
        """The message, or None when there is nothing to send (no home yet, unknown id)."""
        if msg_id == MSG_HEARTBEAT:
            return self.heartbeat()
        if msg_id == MSG_SYS_STATUS:
            return self.sys_status()
        if msg_id == MSG_GPS_RAW_INT:
            return self.gps_raw_int()
        if msg_id == MSG_ATTITUDE:
            return self.attitude()
        if msg_id == MSG_GLOBAL_POSITION_INT:
            return self.global_position_int()
        if msg_id == MSG_MISSION_CURRENT:
            return self.mission_current()
        if msg_id == MSG_VFR_HUD:
            return self.vfr_hud()
        if msg_id == MSG_HOME_POSITION:
            return self.home_position()
        if msg_id == MSG_EXTENDED_SYS_STATE:
            return mavlink.MAVLink_extended_sys_state_message(0, self._ap.landed_state())
        if msg_id == MSG_EKF_STATUS_REPORT:
            return self.ekf_status_report()
        if msg_id == MSG_AUTOPILOT_VERSION:
            return self.autopilot_version()
        return None

    # -- helpers ---------------------------------------------------------------------------
    def _time_boot_ms(self) -> int:
        return int(self._ap.now_s * 1000.0) & 0xFFFFFFFF

    def _latlon_e7(self) -> tuple[int, int]:
        v = self._ap.vehicle
        key = (v.x_m, v.y_m)
        if key != self._fix_key:
            lat, lon = self._ap.frame.to_geodetic(v.x_m, v.y_m)
            self._fix = (round(lat * 1e7), round(lon * 1e7))
            self._fix_key = key
        return self._fix

    def _compass_heading_deg(self) -> float:
        return (90.0 - math.degrees(self._ap.vehicle.heading_rad)) % 360.0

    # -- messages ----------------------------------------------------------------------------
    def heartbeat(self) -> MavMessage:
        """HEARTBEAT: MAV_TYPE, autopilot, base_mode/custom_mode and system status."""
        ap = self._ap
        mav_type = 1 if ap.fixed_wing else 2  # FIXED_WING / QUADROTOR
        if not ap.booted:
            status = 1  # MAV_STATE_BOOT
        elif ap.armed:
            status = 4  # ACTIVE
        else:
            status = 3  # STANDBY
        custom = encode_custom_mode(ap.traits.flavour, ap.fixed_wing, ap.mode)
        return mavlink.MAVLink_heartbeat_message(
            mav_type, ap.traits.mav_autopilot, base_mode(ap.mode, ap.armed), custom, status, 3
        )

    def sys_status(self) -> MavMessage:
        """SYS_STATUS: sensors present/enabled/healthy (GPS and pre-arm only after warm-up)."""
        health = _SENSORS | (_SENSOR_GPS | _SENSOR_PREARM if self._ap.position_ok else 0)
        present = _SENSORS | _SENSOR_PREARM
        return mavlink.MAVLink_sys_status_message(
            present, present, health, 200, 12600, -1, 100, 0, 0, 0, 0, 0, 0
        )

    def gps_raw_int(self) -> MavMessage:
        """GPS_RAW_INT: no fix and 0/0 until the warm-up has passed."""
        ap = self._ap
        t_us = int(ap.now_s * 1e6)
        if not ap.position_ok:
            return mavlink.MAVLink_gps_raw_int_message(t_us, 1, 0, 0, 0, 9999, 9999, 0, 0, 0)
        lat, lon = self._latlon_e7()
        v = ap.vehicle
        vel_cm = round(v.ground_speed_m_s * 100)
        cog = round(self._compass_heading_deg() * 100) % 36000
        return mavlink.MAVLink_gps_raw_int_message(
            t_us, 3, lat, lon, round(v.alt_m * 1000), 80, 120, vel_cm, cog, 12
        )

    def global_position_int(self) -> MavMessage:
        """GLOBAL_POSITION_INT: 0/0 and 0 m until the warm-up has passed."""
        ap = self._ap
        v = ap.vehicle
        if not ap.position_ok:
            return mavlink.MAVLink_global_position_int_message(
                self._time_boot_ms(), 0, 0, 0, 0, 0, 0, 0, 0xFFFF
            )
        lat, lon = self._latlon_e7()
        home_alt = ap.home.alt_m if ap.home is not None else ap.ground_alt_m
        hdg = round(self._compass_heading_deg() * 100) % 36000
        return mavlink.MAVLink_global_position_int_message(
            self._time_boot_ms(),
            lat,
            lon,
            round(v.alt_m * 1000),
            round((v.alt_m - home_alt) * 1000),
            round(v.vn_m_s * 100),
            round(v.ve_m_s * 100),
            round(-v.vz_m_s * 100),
            hdg,
        )

    def attitude(self) -> MavMessage:
        """ATTITUDE: coordinated-turn bank angle, flight-path pitch, compass yaw (NED)."""
        v = self._ap.vehicle
        speed = (
            self._ap.params.cruise_speed_m_s
            if self._ap.fixed_wing and not v.on_ground
            else v.ground_speed_m_s
        )
        roll = 0.0
        pitch = 0.0
        if self._ap.fixed_wing and not v.on_ground:
            roll = -math.atan(speed * v.turn_rate_rad_s / _G)
            pitch = math.atan2(v.vz_m_s, max(speed, 1e-3))
        yaw = math.pi / 2.0 - v.heading_rad
        yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        return mavlink.MAVLink_attitude_message(
            self._time_boot_ms(), roll, pitch, yaw, 0.0, 0.0, -v.turn_rate_rad_s
        )

    def vfr_hud(self) -> MavMessage:
        """VFR_HUD: air/ground speed, heading, throttle, altitude AMSL, climb rate."""
        ap = self._ap
        v = ap.vehicle
        flying = not v.on_ground
        airspeed = ap.params.cruise_speed_m_s if ap.fixed_wing and flying else v.ground_speed_m_s
        throttle = 60 if ap.armed and flying else 0
        return mavlink.MAVLink_vfr_hud_message(
            airspeed,
            v.ground_speed_m_s,
            int(self._compass_heading_deg()) % 360,
            throttle,
            v.alt_m,
            v.vz_m_s,
        )

    def home_position(self) -> MavMessage | None:
        """HOME_POSITION, or None before home is set."""
        home = self._ap.home
        if home is None:
            return None
        return mavlink.MAVLink_home_position_message(
            round(home.lat_deg * 1e7),
            round(home.lon_deg * 1e7),
            round(home.alt_m * 1000),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            int(self._ap.now_s * 1e6),
        )

    def mission_current_key(self) -> tuple[int, int, int, int]:
        """MISSION_CURRENT's (seq, total, mission_state, mission_mode), to resend on change."""
        ap = self._ap
        nav = ap.navigator
        state = nav.state
        if state is MissionState.ACTIVE and ap.mode is not FlightMode.MISSION:
            state = MissionState.PAUSED
        mission_mode = 1 if ap.mode is FlightMode.MISSION else 2
        return (nav.current_seq, nav.total, int(state), mission_mode)

    def mission_current(self) -> MavMessage:
        """MISSION_CURRENT: seq, total (excludes a stored home), mission state and mode."""
        return mavlink.MAVLink_mission_current_message(*self.mission_current_key())

    def ekf_status_report(self) -> MavMessage | None:
        """EKF_STATUS_REPORT (ArduPilot only): constant-position mode until warm-up ends."""
        if self._ap.traits.flavour is not Flavour.ARDUPILOT:
            return None
        flags = (
            0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x20 | 0x100 | 0x200
            if self._ap.position_ok
            else 0x1 | 0x80
        )
        return mavlink.MAVLink_ekf_status_report_message(flags, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0)

    def autopilot_version(self) -> MavMessage:
        """AUTOPILOT_VERSION with the protocol capabilities the stub implements."""
        if self._ap.traits.flavour is Flavour.PX4:
            version = (1 << 24) | (15 << 16) | (0 << 8) | 255
        else:
            version = (4 << 24) | (6 << 16) | (0 << 8) | 255
        return mavlink.MAVLink_autopilot_version_message(
            _CAPABILITIES,
            version,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            0x5157 << 8 | self._sysid,
        )
