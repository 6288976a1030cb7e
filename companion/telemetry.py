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
from collections.abc import AsyncIterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from companion import messages as m
from companion.commands import command_long
from companion.errors import LinkTimeoutError
from companion.frames import e7_to_deg
from companion.link import Link

__all__ = [
    "ADSB_RATE_HZ",
    "DEFAULT_RATES_HZ",
    "MSG_ADSB_VEHICLE",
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
MSG_ADSB_VEHICLE = 246
#: ADSB_VEHICLE asked for at this rate, in flight only (companion.replan: ArduPilot sends
#: one aircraft of its list per message: 10 Hz gave about 3 reports a second of each of 5
#: simulated aircraft; PX4 and the SITL stub forward each report as it is heard)
ADSB_RATE_HZ = 10.0

#: Message id → rate the companion wants (Hz; 0 switches the stream off on our link).
#: ATTITUDE and VFR_HUD, which PX4 streams by default and the companion never reads, are
#: switched off on PX4 only, with the rest of :data:`PX4_UNUSED_STREAMS` (ArduPilot sends
#: nothing unasked, so there is nothing to switch off).
DEFAULT_RATES_HZ: Mapping[int, float] = {
    MSG_GLOBAL_POSITION_INT: 10.0,
    MSG_MISSION_CURRENT: 2.0,
    MSG_SYS_STATUS: 1.0,
    MSG_GPS_RAW_INT: 2.0,
    MSG_HOME_POSITION: 0.5,
    MSG_EXTENDED_SYS_STATE: 1.0,
    MSG_EKF_STATUS_REPORT: 2.0,
}
_ARDUPILOT_ONLY = frozenset({MSG_EKF_STATUS_REPORT})

#: Streams PX4 sends on its onboard (companion) link from boot that the companion never
#: reads, switched off on that link only: ATTITUDE 100 Hz, HIGHRES_IMU and
#: ATTITUDE_QUATERNION 50 Hz, LOCAL_POSITION_NED and ODOMETRY 30 Hz, ALTITUDE,
#: DISTANCE_SENSOR, ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED and _GLOBAL_INT,
#: SERVO_OUTPUT_RAW and VFR_HUD 10 Hz — about 500 messages a second of vehicle time (2500
#: a wall second at a SITL speed factor of 5) that the companion decoded and logged for
#: nothing, on a machine also running the SITL.
PX4_UNUSED_STREAMS: tuple[int, ...] = (30, 105, 31, 32, 331, 141, 132, 83, 85, 87, 36, 74)

#: Message id → (its class, its name, what is lost without it).
_STREAMS: Mapping[int, tuple[type[Any], str, str]] = {
    MSG_SYS_STATUS: (m.SysStatus, "SYS_STATUS",
                     "the pre-arm state is unknown and the vehicle never counts as ready"),
    MSG_GPS_RAW_INT: (m.GpsRawInt, "GPS_RAW_INT",
                      "the GPS fix is unknown and the vehicle never counts as ready"),
    MSG_GLOBAL_POSITION_INT: (m.GlobalPositionInt, "GLOBAL_POSITION_INT",
                              "no position: nothing can be planned from the vehicle or flown"),
    MSG_MISSION_CURRENT: (m.MissionCurrent, "MISSION_CURRENT",
                          "mission progress is unknown: `fly` cannot follow the mission or "
                          "confirm a replanned route's current item"),
    MSG_EKF_STATUS_REPORT: (m.EkfStatusReport, "EKF_STATUS_REPORT",
                            "the EKF state is unknown and an ArduPilot vehicle never counts "
                            "as ready"),
    MSG_HOME_POSITION: (m.HomePosition, "HOME_POSITION",
                        "home is unknown: the take-off position is taken as home"),
    MSG_EXTENDED_SYS_STATE: (m.ExtendedSysState, "EXTENDED_SYS_STATE",
                             "the landed state is unknown: a landing is not confirmed"),
}
#: Wall seconds a refused stream is given to show up anyway (PX4 sends MISSION_CURRENT
#: at its own 1 Hz and refuses to change that rate).
REFUSED_STREAM_WAIT_S = 2.5

EKF_POS_HORIZ_ABS = 0x10
EKF_CONST_POS_MODE = 0x80
GPS_FIX_3D = 3
#: Positions this close to 0/0 (degrees, about 1.1 km) have no EKF origin yet.
NO_ORIGIN_DEG = 0.01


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
        """True for the 0/0 an autopilot reports before its EKF has an origin: exactly 0/0
        (ArduCopter, PX4) or, as real ArduPlane SITL does, a drifting position within
        :data:`NO_ORIGIN_DEG` of it (7.7e-5, 2.7e-4 deg seen)."""
        return abs(self.lat_deg) < NO_ORIGIN_DEG and abs(self.lon_deg) < NO_ORIGIN_DEG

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
                          timeout_s: float = 1.0, retries: int = 2,
                          refused_wait_s: float = REFUSED_STREAM_WAIT_S,
                          quiet: Sequence[int] | None = None) -> dict[int, int]:
    """MAV_CMD_SET_MESSAGE_INTERVAL for each message; returns ``{msg_id: MAV_RESULT}``
    (-1: unanswered).

    On PX4 the streams of :data:`PX4_UNUSED_STREAMS` are switched off on this link
    (``quiet``; their results are in the dict too, a refusal is only logged at INFO level).

    Best effort: a refused or unanswered request is not an error, because what matters is
    whether the data arrives. Each refused one is given ``refused_wait_s`` to arrive
    anyway (real PX4 refuses MISSION_CURRENT with MAV_RESULT_FAILED: it sends it at its
    own rate); then it is logged at INFO level when it does, and as a WARNING naming
    what is lost when it does not (:func:`wait_ready` also fails, with a clear error,
    when what readiness needs is missing). EKF_STATUS_REPORT is only asked of ArduPilot.
    """
    vehicle = link.vehicle
    flavour = vehicle.flavour if vehicle is not None else m.Flavour.GENERIC
    t0 = link.now_s()
    if quiet is None:
        quiet = PX4_UNUSED_STREAMS if flavour is m.Flavour.PX4 else ()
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
            log.info("%s", exc)
            results[msg_id] = -1
            continue
        results[msg_id] = ack.result
    for msg_id in quiet:
        try:
            ack = await command_long(link, m.MavCmd.SET_MESSAGE_INTERVAL, float(msg_id), -1.0,
                                     timeout_s=timeout_s, retries=retries,
                                     what=f"SET_MESSAGE_INTERVAL({msg_id}, off)")
        except LinkTimeoutError as exc:
            log.info("%s", exc)
            continue
        results[msg_id] = ack.result
        if ack.result != m.MavResult.ACCEPTED:
            log.info("vehicle refused to switch message %d off: %s", msg_id,
                     m.MavResult.describe_code(ack.result))
    refused = [k for k, r in results.items()
               if r != m.MavResult.ACCEPTED and k not in quiet]
    if refused:
        await _check_refused(link, refused, results, t0, refused_wait_s)
    return results


def _arrived_since(link: Link, msg_id: int, t0: float) -> bool:
    known = _STREAMS.get(msg_id)
    if known is None:
        return False
    packet = link.latest(known[0])
    return packet is not None and packet.time_s >= t0


async def _check_refused(link: Link, refused: list[int], results: Mapping[int, int],
                         t0: float, wait_s: float) -> None:
    """Log each refused stream: arriving anyway (INFO) or missing, with what is lost."""
    deadline = link.now_s() + wait_s
    while (link.now_s() < deadline and link.is_open
           and not all(_arrived_since(link, k, t0) for k in refused)):
        await asyncio.sleep(0.05)
    for msg_id in refused:
        name = _STREAMS[msg_id][1] if msg_id in _STREAMS else f"message {msg_id}"
        code = results[msg_id]
        why = "no answer" if code < 0 else m.MavResult.describe_code(code)
        if _arrived_since(link, msg_id, t0):
            log.info("vehicle refused SET_MESSAGE_INTERVAL(%d) for %s (%s), but sends %s "
                     "anyway at its own rate", msg_id, name, why, name)
            continue
        lost = _STREAMS[msg_id][2] if msg_id in _STREAMS else "it is not used"
        log.warning("vehicle refused SET_MESSAGE_INTERVAL(%d) for %s (%s) and sent no %s "
                    "within %.1f s: %s", msg_id, name, why, name, wait_s, lost)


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
            problems.append(f"position is 0/0 (no EKF origin yet: {position.lat_deg:.7f}, "
                            f"{position.lon_deg:.7f})")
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
