"""Vehicle telemetry: stream requests, typed values in SI units, readiness.

Streams are async iterators over a link subscription (closed when the iteration ends)::

    async for pos in positions(link):
        ...

Before planning from the vehicle or flying, :func:`request_streams` asks for the messages
with MAV_CMD_SET_MESSAGE_INTERVAL (ArduPilot sends only HEARTBEAT until asked, INTEROP §6)
and :func:`wait_ready` waits until the vehicle has a real position (3D fix, never 0/0) and
reports itself ready: the SYS_STATUS pre-arm bit where the autopilot reports it, and on
ArduPilot EKF_STATUS_REPORT with an absolute horizontal position (flag 0x10) and not in
constant-position mode (flag 0x80).
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import AsyncIterator, Mapping
from dataclasses import dataclass

from companion import messages as m
from companion.commands import command_long
from companion.errors import LinkTimeoutError
from companion.frames import e7_to_deg
from companion.link import Link

__all__ = [
    "DEFAULT_RATES_HZ",
    "MissionProgress",
    "Position",
    "Readiness",
    "items_reached",
    "mission_progress",
    "positions",
    "readiness",
    "request_streams",
    "wait_ready",
]

log = logging.getLogger(__name__)

MSG_SYS_STATUS = 1
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE = 30
MSG_GLOBAL_POSITION_INT = 33
MSG_MISSION_CURRENT = 42
MSG_VFR_HUD = 74
MSG_EKF_STATUS_REPORT = 193
MSG_HOME_POSITION = 242
MSG_EXTENDED_SYS_STATE = 245

#: Message id → rate the companion wants (Hz; 0 switches the stream off on our link).
#: ATTITUDE and VFR_HUD are not used: PX4 streams them by default (10 + 4 Hz, half of its
#: telemetry), which at a SITL speed-up is hundreds of datagrams a second to decode for
#: nothing.
DEFAULT_RATES_HZ: Mapping[int, float] = {
    MSG_GLOBAL_POSITION_INT: 10.0,
    MSG_MISSION_CURRENT: 2.0,
    MSG_SYS_STATUS: 1.0,
    MSG_GPS_RAW_INT: 2.0,
    MSG_HOME_POSITION: 0.5,
    MSG_EXTENDED_SYS_STATE: 1.0,
    MSG_EKF_STATUS_REPORT: 2.0,
    MSG_ATTITUDE: 0.0,
    MSG_VFR_HUD: 0.0,
}
_ARDUPILOT_ONLY = frozenset({MSG_EKF_STATUS_REPORT})

EKF_POS_HORIZ_ABS = 0x10
EKF_CONST_POS_MODE = 0x80
GPS_FIX_3D = 3


@dataclass(frozen=True, slots=True)
class Position:
    """GLOBAL_POSITION_INT in SI units; ``time_s`` is the link clock at arrival."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    rel_alt_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    heading_deg: float | None
    time_boot_s: float
    time_s: float

    @classmethod
    def from_message(cls, msg: m.GlobalPositionInt, time_s: float) -> Position:
        """Convert (degE7 → deg, mm → m, cm/s → m/s, cdeg → deg, 65535 → None)."""
        heading = None if msg.hdg == 65535 else msg.hdg / 100.0
        return cls(e7_to_deg(msg.lat), e7_to_deg(msg.lon), msg.alt / 1000.0,
                   msg.relative_alt / 1000.0, msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0,
                   heading, msg.time_boot_ms / 1000.0, time_s)

    @property
    def is_zero(self) -> bool:
        """True for the 0/0 an autopilot reports before its EKF has an origin."""
        return self.lat_deg == 0.0 and self.lon_deg == 0.0

    @property
    def ground_speed_mps(self) -> float:
        """Horizontal speed."""
        return math.hypot(self.vn_mps, self.ve_mps)


@dataclass(frozen=True, slots=True)
class MissionProgress:
    """MISSION_CURRENT: the active item (vehicle numbering) and the mission state."""

    seq: int
    total: int | None
    mission_state: int
    mission_mode: int
    mission_id: int
    time_s: float


async def request_streams(link: Link, rates_hz: Mapping[int, float] = DEFAULT_RATES_HZ, *,
                          timeout_s: float = 1.0, retries: int = 2) -> dict[int, int]:
    """MAV_CMD_SET_MESSAGE_INTERVAL for each message; returns ``{msg_id: MAV_RESULT}``.

    Best effort: a refused or unanswered request is logged, not raised, because what
    matters is whether the data arrives (which :func:`wait_ready` checks with a clear
    error). EKF_STATUS_REPORT is only asked of ArduPilot.
    """
    vehicle = link.vehicle
    flavour = vehicle.flavour if vehicle is not None else m.Flavour.GENERIC
    results: dict[int, int] = {}
    for msg_id, hz in rates_hz.items():
        if msg_id in _ARDUPILOT_ONLY and flavour is not m.Flavour.ARDUPILOT:
            continue
        interval_us = 1e6 / hz if hz > 0 else -1.0
        try:
            ack = await command_long(link, m.MavCmd.SET_MESSAGE_INTERVAL, float(msg_id),
                                     interval_us, timeout_s=timeout_s, retries=retries,
                                     what=f"SET_MESSAGE_INTERVAL({msg_id})")
        except LinkTimeoutError as exc:
            log.warning("%s", exc)
            results[msg_id] = -1
            continue
        results[msg_id] = ack.result
        if ack.result != m.MavResult.ACCEPTED:
            log.warning("vehicle refused SET_MESSAGE_INTERVAL(%d): %s", msg_id,
                        m.MavResult.describe_code(ack.result))
    return results


async def positions(link: Link) -> AsyncIterator[Position]:
    """The vehicle's GLOBAL_POSITION_INT as :class:`Position` values."""
    with link.subscribe(m.GlobalPositionInt, source=(link.vehicle_source()[0], None)) as sub:
        async for packet in sub:
            msg = packet.message
            assert isinstance(msg, m.GlobalPositionInt)
            yield Position.from_message(msg, packet.time_s)


async def mission_progress(link: Link) -> AsyncIterator[MissionProgress]:
    """The vehicle's MISSION_CURRENT as :class:`MissionProgress` values."""
    with link.subscribe(m.MissionCurrent, source=link.vehicle_source()) as sub:
        async for packet in sub:
            msg = packet.message
            assert isinstance(msg, m.MissionCurrent)
            total = None if msg.total == 65535 else msg.total
            yield MissionProgress(msg.seq, total, msg.mission_state, msg.mission_mode,
                                  msg.mission_id, packet.time_s)


async def items_reached(link: Link) -> AsyncIterator[int]:
    """Sequence numbers from MISSION_ITEM_REACHED."""
    with link.subscribe(m.MissionItemReached, source=link.vehicle_source()) as sub:
        async for packet in sub:
            msg = packet.message
            assert isinstance(msg, m.MissionItemReached)
            yield msg.seq


@dataclass(frozen=True, slots=True)
class Readiness:
    """What the vehicle reported last; ``problems`` empty means ready to plan and fly."""

    position: Position | None
    fix_type: int | None
    satellites: int | None
    prearm_ok: bool | None
    ekf_ok: bool | None
    home: m.HomePosition | None
    problems: tuple[str, ...]

    @property
    def ready(self) -> bool:
        """True when nothing is missing."""
        return not self.problems


def readiness(link: Link) -> Readiness:
    """Judge the latest telemetry of the vehicle (pure read of the link's cache)."""
    vehicle = link.vehicle
    flavour = vehicle.flavour if vehicle is not None else m.Flavour.GENERIC
    problems: list[str] = []
    pos_packet = link.latest(m.GlobalPositionInt)
    position = None
    if pos_packet is None:
        problems.append("no GLOBAL_POSITION_INT received")
    else:
        assert isinstance(pos_packet.message, m.GlobalPositionInt)
        position = Position.from_message(pos_packet.message, pos_packet.time_s)
        if position.is_zero:
            problems.append("position is 0/0 (no EKF origin yet)")
    gps_packet = link.latest(m.GpsRawInt)
    fix_type = satellites = None
    if gps_packet is None:
        problems.append("no GPS_RAW_INT received")
    else:
        assert isinstance(gps_packet.message, m.GpsRawInt)
        fix_type = gps_packet.message.fix_type
        satellites = gps_packet.message.satellites_visible
        if fix_type < GPS_FIX_3D:
            problems.append(f"GPS fix_type {fix_type} (need >= {GPS_FIX_3D}, a 3D fix)")
    prearm_ok: bool | None = None
    sys_packet = link.latest(m.SysStatus)
    if sys_packet is None:
        problems.append("no SYS_STATUS received")
    else:
        st = sys_packet.message
        assert isinstance(st, m.SysStatus)
        bit = m.MAV_SYS_STATUS_PREARM_CHECK
        if st.onboard_control_sensors_present & bit:
            prearm_ok = bool(st.onboard_control_sensors_health & bit)
            if not prearm_ok:
                problems.append("pre-arm checks failing (SYS_STATUS MAV_SYS_STATUS_PREARM_CHECK)")
    ekf_ok: bool | None = None
    if flavour is m.Flavour.ARDUPILOT:
        ekf_packet = link.latest(m.EkfStatusReport)
        if ekf_packet is None:
            problems.append("no EKF_STATUS_REPORT received")
        else:
            assert isinstance(ekf_packet.message, m.EkfStatusReport)
            flags = ekf_packet.message.flags
            ekf_ok = bool(flags & EKF_POS_HORIZ_ABS) and not flags & EKF_CONST_POS_MODE
            if not ekf_ok:
                problems.append(f"EKF has no absolute horizontal position (flags 0x{flags:x})")
    home_packet = link.latest(m.HomePosition)
    home = home_packet.message if home_packet is not None else None
    assert home is None or isinstance(home, m.HomePosition)
    return Readiness(position, fix_type, satellites, prearm_ok, ekf_ok, home, tuple(problems))


async def wait_ready(link: Link, *, timeout_s: float = 60.0, poll_s: float = 0.1) -> Readiness:
    """Wait until :func:`readiness` reports no problem; the timeout error lists them."""
    deadline = link.now_s() + timeout_s
    state = readiness(link)
    while not state.ready:
        if link.now_s() >= deadline:
            raise LinkTimeoutError(
                f"vehicle on {link.url} not ready within {timeout_s:.0f} s: "
                f"{'; '.join(state.problems)}{link.silence_note()}")
        if not link.is_open:
            raise link.failure()
        await asyncio.sleep(poll_s)
        state = readiness(link)
    log.info("vehicle ready at %.7f, %.7f (fix %s, %s satellites)",
             state.position.lat_deg if state.position else math.nan,
             state.position.lon_deg if state.position else math.nan,
             state.fix_type, state.satellites)
    return state
