"""The in-flight controller's interface: the events it takes and the commands it gives.

:class:`companion.flight_controller.FlightController` is a pure state machine: the asyncio
shell (:mod:`companion.replan`) — or a simulated-time test harness — turns MAVLink messages
and the results of the operations it ran into these *events*, feeds them to
``FlightController.handle``, and executes the *commands* it returns. The controller never
reads a clock, a socket or a file; every event carries ``time_s``, the shell's monotonic
clock in seconds (wall time), and vehicle states carry the vehicle's own ``boot_s``
(``time_boot_ms`` / 1000), so the controller measures the vehicle's time scale (a SITL
speed-up) itself. Positions are local metres (x east, y north) of the world's frame.

Operations (:class:`UploadMission`, :class:`SetCurrent`, :class:`Launch`,
:class:`HoldAt`, :class:`Resume`, :class:`VerifyMission`) carry an ``op_id``; the shell
answers each with exactly one result event carrying the same ``op_id``
(:class:`UploadDone`, :class:`SetCurrentDone`, :class:`LaunchDone`, :class:`HoldDone`,
:class:`ResumeDone`, :class:`VerifyDone`). The controller has at most one operation
outstanding at a time. :class:`Notify` and :class:`Finish` need no answer.

Every type here is a frozen dataclass built with keywords; reasons and outcomes are enums.
``docs/flight_controller.md`` describes the states and transitions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from companion.messages import MissionItem
from companion.modes import FlightMode
from mission.flight_route import RouteReason
from mission.geometry import Point
from mission.sensing import SensedObstacle

__all__ = [
    "RESUME_RESEND_S",
    "Command",
    "Event",
    "Finish",
    "FinishReason",
    "FlightState",
    "HoldAt",
    "HoldDone",
    "HoldMethod",
    "Interrupted",
    "Launch",
    "LaunchDone",
    "MissionEndReported",
    "Notify",
    "ObstaclesSensed",
    "Resume",
    "ResumeDone",
    "RouteReason",
    "SetCurrent",
    "SetCurrentDone",
    "Tick",
    "TrafficHeard",
    "UploadDone",
    "UploadMission",
    "UploadOutcome",
    "VehicleState",
    "VerifyDone",
    "VerifyMission",
    "operations",
    "resume_attempts",
]


class FlightState(Enum):
    """The controller's state (``docs/flight_controller.md`` has the transitions)."""

    STARTING = "starting"  # the initial mission is being uploaded, the vehicle launched
    FLYING = "flying"  # the mission the vehicle holds is clear of every known obstacle
    RESOLVING = "resolving"  # the held mission crosses a known obstacle (or is not known)
    HOLDING = "holding"  # in the companion's own clear hold; a clear route is being made
    LINK_LOST = "link_lost"  # no vehicle state for ``link_loss_s``: nothing is commanded
    DONE = "done"  # finished (goal reached or stopped); nothing more is commanded


class UploadOutcome(Enum):
    """What an :class:`UploadMission` left on the vehicle."""

    ACCEPTED = "accepted"  # MISSION_ACK(ACCEPTED), or the read-back shows the new mission
    OLD_KEPT = "old_kept"  # failed; the vehicle holds the previous mission (PX4: atomic,
    # ArduPilot: the previous one restored)
    UNKNOWN = "unknown"  # failed, and what the vehicle holds is not known (restore or
    # read-back failed): it must not be trusted


class HoldMethod(Enum):
    """How the companion's own hold is commanded (per autopilot, docs/flight_controller.md)."""

    #: MAV_CMD_DO_REPOSITION (COMMAND_INT) with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE at a
    #: clear centre: PX4 goes to Hold (AUTO.LOITER) there, ArduPlane and ArduCopter to GUIDED
    REPOSITION = "reposition"


class FinishReason(Enum):
    """Why the flight ended (``Finish.reason``)."""

    GOAL_REACHED = "goal_reached"
    NO_ROUTE = "no_route"  # no initial route from the start
    OVER_RANGE = "over_range"  # no initial route within the vehicle's range (max_range_m)
    UPLOAD_FAILED = "upload_failed"  # the initial mission was not accepted
    LAUNCH_FAILED = "launch_failed"  # arming, take-off or the mission start refused
    PILOT_TOOK_OVER = "pilot_took_over"  # a mode change that was not the companion's
    LINK_GONE = "link_gone"  # no vehicle state for ``give_up_s``
    TIMEOUT = "timeout"  # the goal not reached within ``timeout_s``
    INTERRUPTED = "interrupted"  # the user stopped ``fly`` (Ctrl-C)


# -- events --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class VehicleState:
    """One reported position (GLOBAL_POSITION_INT) with the latest mission item and mode.

    ``seq`` is the latest MISSION_CURRENT (None before the first), ``mode`` the latest
    HEARTBEAT's mode (None before the first); ``velocity_mps`` is (east, north);
    ``heading_deg`` the compass heading (None when not reported)."""

    time_s: float
    boot_s: float
    position_m: Point
    rel_alt_m: float
    velocity_mps: Point
    heading_deg: float | None
    seq: int | None
    mode: FlightMode | None


@dataclass(frozen=True, slots=True, kw_only=True)
class MissionEndReported:
    """The vehicle said it finished a mission: MISSION_ITEM_REACHED (``seq``) or
    ArduPlane's "Mission complete" STATUSTEXT (``seq`` None)."""

    time_s: float
    seq: int | None


@dataclass(frozen=True, slots=True, kw_only=True)
class ObstaclesSensed:
    """Obstacles the sensor reported for the latest position (each once)."""

    time_s: float
    obstacles: tuple[SensedObstacle, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrafficHeard:
    """One ADS-B traffic report (ADSB_VEHICLE, decoded by :mod:`companion.adsb`): where the
    aircraft was ``age_s`` (from its ``tslc``) before it was sent; ``velocity_mps`` (east,
    north) None when heading or speed are not valid, ``rel_alt_m`` (above home) None when
    the altitude is not. ``sent_boot_s``: the vehicle time it was sent at, as far as the
    shell knows it (the ``time_boot`` of the position report just before it on the link);
    None: the controller places it by its arrival ``time_s``."""

    time_s: float
    icao: int
    position_m: Point
    velocity_mps: Point | None
    rel_alt_m: float | None
    age_s: float = 0.0
    callsign: str = ""
    sent_boot_s: float | None = None


@dataclass(frozen=True, slots=True, kw_only=True)
class UploadDone:
    """The result of an :class:`UploadMission`; ``elapsed_s`` from its start to the
    vehicle's MISSION_ACK (or to the failure)."""

    time_s: float
    op_id: int
    outcome: UploadOutcome
    elapsed_s: float
    message: str = ""
    resends: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class SetCurrentDone:
    """The result of a :class:`SetCurrent`: ``confirmed`` when MISSION_CURRENT showed
    ``seq``; ``refused`` when the vehicle refused the command."""

    time_s: float
    op_id: int
    seq: int
    confirmed: bool
    elapsed_s: float
    refused: bool = False
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class LaunchDone:
    """The result of a :class:`Launch` (armed, took off, mission started)."""

    time_s: float
    op_id: int
    ok: bool
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class HoldDone:
    """The result of a :class:`HoldAt`: ``accepted`` when the vehicle's COMMAND_ACK
    accepted it (and, where the shell checks it, the hold mode showed)."""

    time_s: float
    op_id: int
    accepted: bool
    elapsed_s: float
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class ResumeDone:
    """The result of a :class:`Resume`: ``accepted`` when the vehicle is back in its
    mission mode flying ``seq`` (``confirmed`` when MISSION_CURRENT showed it)."""

    time_s: float
    op_id: int
    seq: int
    accepted: bool
    confirmed: bool
    elapsed_s: float
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyDone:
    """The result of a :class:`VerifyMission`: the differences found (empty: same), or
    ``message`` when the read-back failed."""

    time_s: float
    op_id: int
    mismatches: tuple[str, ...]
    message: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class Tick:
    """Time passes (the shell sends one at least every 0.2 s; it drives timeouts)."""

    time_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Interrupted:
    """The user interrupted ``fly`` (Ctrl-C / SIGINT / SIGTERM)."""

    time_s: float


Event = (VehicleState | MissionEndReported | ObstaclesSensed | TrafficHeard | UploadDone
         | SetCurrentDone | LaunchDone | HoldDone | ResumeDone | VerifyDone | Tick | Interrupted)


# -- commands ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True, kw_only=True)
class UploadMission:
    """Upload ``items`` (numbered as the vehicle stores them: ArduPilot's home at seq 0)
    as the whole mission, never clearing first; ``previous`` is what the vehicle held (the
    backup a non-atomic autopilot gets back if the upload fails). ``route_m`` is the route
    the items fly (``route_m[0]`` where it was planned from, not an item); ``first_seq``
    the vehicle seq of ``route_m[1]``."""

    op_id: int
    reason: RouteReason
    items: tuple[MissionItem, ...]
    previous: tuple[MissionItem, ...]
    route_m: tuple[Point, ...]
    first_seq: int
    attempt: int = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class SetCurrent:
    """MAV_CMD_DO_SET_MISSION_CURRENT(``seq``), confirmed by MISSION_CURRENT; one short
    attempt of ``timeout_s`` (the controller retries with the item worked out again)."""

    op_id: int
    seq: int
    timeout_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Launch:
    """Arm, take off and start the mission (the autopilot's own way; one call site)."""

    op_id: int


@dataclass(frozen=True, slots=True, kw_only=True)
class HoldAt:
    """Hold at a place that is itself clear: orbit ``center_m`` at ``radius_m``
    (``clockwise`` seen from above) for a fixed wing, stop there for a multirotor, at
    ``rel_alt_m`` above home. ``method`` says how (per autopilot). ``final``: the user's
    interrupt; the shell first stops any set-current or resume still on its way (a late
    resend of MISSION_START would take the vehicle out of the hold)."""

    op_id: int
    method: HoldMethod
    center_m: Point
    radius_m: float
    clockwise: bool
    rel_alt_m: float
    reason: str
    final: bool = False


#: a :class:`Resume`'s commands are resent this often (wall s) until their ACK comes
RESUME_RESEND_S = 0.5


def resume_attempts(timeout_s: float, *, at_least: int) -> int:
    """How many times a :class:`Resume`'s command is sent to wait ``timeout_s`` in all."""
    return max(at_least, math.ceil(timeout_s / RESUME_RESEND_S - 1e-9))


@dataclass(frozen=True, slots=True, kw_only=True)
class Resume:
    """Leave the companion's hold (or ArduPlane's mission-end RTL): make ``seq`` current
    (unless ``set_current`` is False: it was made current already) and start the mission
    mode again (MAV_CMD_MISSION_START). ``timeout_s``: how long, in all, each command
    waits for its COMMAND_ACK (wall s; resent every :data:`RESUME_RESEND_S`; the
    controller sizes it from the latency it measured, as for :class:`SetCurrent`)."""

    op_id: int
    seq: int
    set_current: bool = True
    timeout_s: float = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class VerifyMission:
    """Download the mission and compare it with ``items`` (off the critical path)."""

    op_id: int
    items: tuple[MissionItem, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Notify:
    """A line for the user (``warning``: something went wrong but the flight goes on).
    ``progress`` lines are the live status line (a terminal overwrites them)."""

    text: str
    warning: bool = False
    progress: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class Finish:
    """The flight is over; nothing more is commanded. The shell waits for the landing
    when the controller says so (``wait_landed``)."""

    reason: FinishReason
    message: str
    wait_landed: bool = False


Command = (UploadMission | SetCurrent | Launch | HoldAt | Resume | VerifyMission | Notify
           | Finish)


def operations(commands: Sequence[Command]) -> list[Command]:
    """The commands of ``commands`` that need a result event (those with an ``op_id``)."""
    return [c for c in commands if not isinstance(c, Notify | Finish)]
