"""Arm, take off and start the uploaded mission, the way each autopilot needs it.

``companion fly`` uploads the complete mission (a NAV_TAKEOFF first) before calling
:func:`launch`; what follows differs per autopilot (INTEROP §1.10, §6, §7, found on the
real SITL, ``tests/real_autopilot``):

* **ArduPlane** (MAV_TYPE_FIXED_WING): arm (in MANUAL, the boot mode), then
  MAV_CMD_MISSION_START, which switches to AUTO; the NAV_TAKEOFF item launches at once.
* **ArduCopter** (every other ArduPilot type): arm (STABILIZE, throttle low), then
  MAV_CMD_MISSION_START at once — before the autopilot's own disarm-on-ground timer
  (DISARM_DELAY, 10 s) runs out. MISSION_START sets AUTO *and* Copter's "auto armed"
  flag, so the NAV_TAKEOFF item starts without a raised throttle (entering AUTO by a mode
  change alone would leave the copter waiting on the ground for throttle). The launch is
  confirmed only once the copter climbs: a take-off the autopilot refuses (e.g. an EKF
  that was not ready) ends in a disarm, and is reported as such.
* **PX4 and others**: arm, then MISSION_START (PX4's Mission mode takes off itself, the
  quadrotor vertically, the airplane along its heading). PX4 runs its mission
  feasibility checks on every upload and answers MISSION_START with MAV_RESULT_DENIED
  when they failed ("Mission start denied! No valid mission" goes out as STATUSTEXT only on
  its ground-station link, never on the onboard link a companion uses; the reason itself
  only in PX4's events protocol). The one the companion's missions meet: a fixed wing's
  mission ends in an orbit at the goal, and PX4's fixed-wing default MIS_TKO_LAND_REQ = 2
  rejects every mission without a landing — the error says so.

If MISSION_START is refused, a vehicle that was disarmed before :func:`launch` armed it is
disarmed again (never left armed on the ground waiting: PX4's fixed-wing default
COM_DISARM_PRFLT = -1 never disarms it by itself).

Every step is confirmed from what the vehicle reports, not from the COMMAND_ACK alone:
HEARTBEAT shows the mission mode and the armed flag (ArduPilot ACKs a mode change during
its boot and then reverts it).
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass
from enum import Enum

from companion import messages as m
from companion.commands import CommandRefused, command_long, require_accepted
from companion.errors import CompanionError, LinkTimeoutError
from companion.link import Link
from companion.modes import flight_mode

__all__ = ["CMD_COMPONENT_ARM_DISARM", "CMD_MISSION_START", "LaunchReport", "LaunchSequence",
           "launch", "sequence_for"]

log = logging.getLogger(__name__)

CMD_COMPONENT_ARM_DISARM = 400
CMD_MISSION_START = 300
_MAV_MODE_FLAG_SAFETY_ARMED = 0x80
_MAV_TYPE_FIXED_WING = 1
#: How long an accepted disarm may take to show in the HEARTBEAT (three at 1 Hz).
_DISARM_SHOWN_S = 3.0
#: A copter counts as taking off once it is this far above where it was armed.
TAKEOFF_CLIMB_M = 1.0


class LaunchSequence(Enum):
    """How a vehicle is armed and started."""

    #: arm, MISSION_START (ArduPlane, PX4, unknown autopilots)
    ARM_START = "arm, MISSION_START"
    #: arm, MISSION_START at once, confirmed by the climb (ArduCopter)
    ARM_START_CLIMB = "arm, MISSION_START, climb confirmed"


def sequence_for(flavour: m.Flavour, mav_type: int) -> LaunchSequence:
    """The launch sequence of a vehicle from its HEARTBEAT.

    >>> sequence_for(m.Flavour.ARDUPILOT, 2).value
    'arm, MISSION_START, climb confirmed'
    """
    if flavour is m.Flavour.ARDUPILOT and mav_type != _MAV_TYPE_FIXED_WING:
        return LaunchSequence.ARM_START_CLIMB
    return LaunchSequence.ARM_START


@dataclass(frozen=True, slots=True)
class LaunchReport:
    """What :func:`launch` did; times on the link clock, from the first command."""

    sequence: LaunchSequence
    armed_s: float
    started_s: float
    climbing_s: float | None


async def launch(link: Link, *, confirm_timeout_s: float = 5.0,
                 climb_timeout_s: float = 15.0) -> LaunchReport:
    """Arm the vehicle and start its uploaded mission (module notes).

    Raises :class:`~companion.commands.CommandRefused` when the vehicle refuses a command
    and :class:`~companion.errors.CompanionError` when it does not show what it accepted
    (armed, in its mission mode, a copter climbing) within the timeouts (wall seconds on
    the link clock; a SITL speed-up only makes the vehicle quicker).
    """
    vehicle = link.vehicle
    if vehicle is None:
        raise CompanionError(f"no vehicle identified on {link.url}: cannot launch")
    sequence = sequence_for(vehicle.flavour, vehicle.mav_type)
    t0 = link.now_s()
    start_alt = _rel_alt_m(link)
    was_armed = (_heartbeat_state(link) or (False, False))[0]
    ack = await command_long(link, CMD_COMPONENT_ARM_DISARM, 1.0, what="arm")
    require_accepted(ack, "arming")
    armed_s = link.now_s() - t0
    t_start = link.now_s()
    ack = await command_long(link, CMD_MISSION_START, 0.0, 0.0, what="MISSION_START")
    if ack.result != m.MavResult.ACCEPTED:
        await _refused_start(link, ack, since_s=t_start, disarm=not was_armed)
    await _wait_heartbeat(link, confirm_timeout_s)
    started_s = link.now_s() - t0
    climbing_s = None
    if sequence is LaunchSequence.ARM_START_CLIMB:
        await _wait_climb(link, start_alt, climb_timeout_s)
        climbing_s = link.now_s() - t0
    log.info("launched (%s): armed after %.2f s, mission mode after %.2f s", sequence.value,
             armed_s, started_s)
    return LaunchReport(sequence, armed_s, started_s, climbing_s)


async def _refused_start(link: Link, ack: m.CommandAck, *, since_s: float,
                         disarm: bool) -> None:
    """Disarm again (when we armed it) and raise the refusal, with what the vehicle said
    since the command (a STATUSTEXT may come just after the ACK: up to 0.5 s)."""
    vehicle = link.vehicle
    assert vehicle is not None
    deadline = link.now_s() + 0.5
    text = link.latest(m.StatusText)
    while (text is None or text.time_s < since_s) and link.now_s() < deadline:
        await asyncio.sleep(0.05)
        text = link.latest(m.StatusText)
    said = ""
    if text is not None and text.time_s >= since_s and isinstance(text.message, m.StatusText):
        said = f"; it said {text.message.text.strip()!r}"
    hint = ""
    if (vehicle.flavour is m.Flavour.PX4 and ack.result == m.MavResult.DENIED
            and vehicle.mav_type == _MAV_TYPE_FIXED_WING):
        hint = ("; PX4's mission feasibility check rejected the mission: the fixed wing's "
                "mission ends in an orbit at the goal without a landing, which PX4 refuses "
                "while MIS_TKO_LAND_REQ is 2 (its fixed-wing default) — set MIS_TKO_LAND_REQ "
                "to 0 (see the vehicle's other messages if that is not it)")
    elif vehicle.flavour is m.Flavour.PX4 and ack.result == m.MavResult.DENIED:
        hint = "; PX4's mission feasibility check rejected the mission (see its messages)"
    disarmed = ""
    if disarm:
        try:
            off = await command_long(link, CMD_COMPONENT_ARM_DISARM, 0.0, what="disarm")
            if off.result != m.MavResult.ACCEPTED:
                disarmed = (f"; disarming it again was refused "
                            f"({m.MavResult.describe_code(off.result)}): it is ARMED")
            elif await _disarm_shown(link, _DISARM_SHOWN_S):
                disarmed = "; disarmed again"
            else:
                disarmed = (f"; disarming it again was accepted, but its HEARTBEAT still "
                            f"says ARMED after {_DISARM_SHOWN_S:.0f} s: it may be ARMED")
        except CompanionError as exc:
            disarmed = f"; disarming it again failed ({exc}): it may be ARMED"
    raise CommandRefused(f"vehicle refused MISSION_START: "
                         f"{m.MavResult.describe_code(ack.result)}{said}{hint}{disarmed}",
                         command=ack.command, result=ack.result)


async def _disarm_shown(link: Link, timeout_s: float) -> bool:
    """Whether a HEARTBEAT without the armed flag comes within ``timeout_s`` (an accepted
    disarm is reported as done only when the vehicle says so)."""
    try:
        await link.recv(m.Heartbeat, what="a disarmed HEARTBEAT", timeout_s=timeout_s,
                        condition=lambda hb: isinstance(hb, m.Heartbeat) and not (
                            hb.base_mode & _MAV_MODE_FLAG_SAFETY_ARMED),
                        source=link.vehicle_source())
    except LinkTimeoutError:
        return False
    return True


def _rel_alt_m(link: Link) -> float:
    packet = link.latest(m.GlobalPositionInt)
    if packet is None or not isinstance(packet.message, m.GlobalPositionInt):
        return 0.0
    return packet.message.relative_alt / 1000.0


def _heartbeat_state(link: Link) -> tuple[bool, bool] | None:
    """(armed, in the mission mode) from the latest HEARTBEAT."""
    packet = link.latest(m.Heartbeat)
    if packet is None or not isinstance(packet.message, m.Heartbeat):
        return None
    hb = packet.message
    vehicle = link.vehicle
    assert vehicle is not None
    mode = flight_mode(vehicle.flavour, hb.type, hb.custom_mode)
    return bool(hb.base_mode & _MAV_MODE_FLAG_SAFETY_ARMED), mode.mission


async def _wait_heartbeat(link: Link, timeout_s: float) -> None:
    deadline = link.now_s() + timeout_s
    state = _heartbeat_state(link)
    while state != (True, True):
        if link.now_s() >= deadline:
            armed, mission = state if state is not None else (False, False)
            raise CompanionError(
                f"the vehicle accepted arming and MISSION_START but its HEARTBEAT shows "
                f"{'armed' if armed else 'disarmed'}, "
                f"{'in' if mission else 'not in'} its mission mode after {timeout_s:.0f} s")
        await asyncio.sleep(0.05)
        state = _heartbeat_state(link)


async def _wait_climb(link: Link, start_alt_m: float, timeout_s: float) -> None:
    deadline = link.now_s() + timeout_s
    while _rel_alt_m(link) < start_alt_m + TAKEOFF_CLIMB_M:
        state = _heartbeat_state(link)
        if state is not None and not state[0]:
            raise CompanionError("the copter disarmed on the ground after MISSION_START: its "
                                 "take-off was refused (see the autopilot's messages)")
        if link.now_s() >= deadline:
            raise CompanionError(
                f"the copter is armed in AUTO but did not climb {TAKEOFF_CLIMB_M:g} m within "
                f"{timeout_s:.0f} s of MISSION_START")
        await asyncio.sleep(0.05)
