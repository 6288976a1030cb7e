"""The exit status of every ``companion`` command, one code per class of outcome.

Scripts and ground-station wrappers branch on these; :func:`companion.cli.main` maps each
exception type to its code in one place (:func:`exit_code_for`), never by message text.
"""

from __future__ import annotations

from enum import IntEnum

from companion.errors import (
    CompanionError,
    ConfigError,
    ControllerFailed,
    FlightNotCompleted,
    LinkError,
    MissionUploadError,
    ObstacleEntered,
    VehicleRefused,
)
from mission.errors import ConstraintViolation, MissionError, NoPathError

__all__ = ["EPILOG", "ExitCode", "exit_code_for"]


class ExitCode(IntEnum):
    """What a ``companion`` command's exit status means."""

    OK = 0
    #: A genuine internal bug (an unexpected exception): please report it.
    INTERNAL = 1
    #: Bad input or usage: a file, an option or a value (the message names which).
    BAD_INPUT = 2
    #: No collision-free path exists (or none was found and verified).
    NO_PATH = 3
    #: A route or mission failed a check (range, turn radius, clearance, bounds, origin).
    CHECK_FAILED = 4
    #: The link failed: cannot connect, lost, or something awaited timed out.
    LINK = 5
    #: The vehicle refused: mission rejected, arming or a command denied.
    REFUSED = 6
    #: A flight ended without reaching the goal (pilot or failsafe mode change, timeout).
    NOT_REACHED = 7
    #: An obstacle was entered during ``fly``.
    OBSTACLE_ENTERED = 8
    #: ADS-B traffic came closer than the protection radius during ``fly`` (its reports
    #: against our own positions).
    SEPARATION_LOST = 9
    #: Interrupted (Ctrl-C / SIGINT).
    INTERRUPTED = 130


#: The text every command's ``--help`` ends with.
EPILOG = ("exit status: 0 ok, 2 bad input or usage, 3 no path, 4 a check failed, "
          "5 link error (cannot connect, lost, timed out), 6 the vehicle refused (mission "
          "rejected, arming/command denied), 7 flight ended without reaching the goal, "
          "8 an obstacle was entered (fly), 9 traffic separation lost (fly), 130 "
          "interrupted; 1 is an internal bug")


def exit_code_for(exc: BaseException) -> ExitCode:
    """The exit code of an error, by its type (most specific first).

    >>> exit_code_for(NoPathError("x"))
    <ExitCode.NO_PATH: 3>
    >>> exit_code_for(KeyError("x"))
    <ExitCode.INTERNAL: 1>
    """
    if isinstance(exc, KeyboardInterrupt):
        return ExitCode.INTERRUPTED
    if isinstance(exc, ObstacleEntered):
        return ExitCode.OBSTACLE_ENTERED
    if isinstance(exc, ControllerFailed):
        return ExitCode.INTERNAL  # a bug, reported as one line; the vehicle was told to hold
    if isinstance(exc, FlightNotCompleted):
        return ExitCode.NOT_REACHED
    if isinstance(exc, VehicleRefused):
        return ExitCode.REFUSED
    if isinstance(exc, MissionUploadError):
        # a MAV_MISSION_RESULT is the vehicle's answer; without one the link failed
        if exc.result is not None:
            return ExitCode.REFUSED
        if exc.step == "validate":
            return ExitCode.BAD_INPUT
        if exc.step == "verify":  # read back, and it differs from what was sent
            return ExitCode.CHECK_FAILED
        return ExitCode.LINK
    if isinstance(exc, LinkError):
        return ExitCode.LINK
    if isinstance(exc, NoPathError):
        return ExitCode.NO_PATH
    if isinstance(exc, ConstraintViolation):
        return ExitCode.CHECK_FAILED
    if isinstance(exc, ConfigError | MissionError):
        return ExitCode.BAD_INPUT
    if isinstance(exc, CompanionError):
        return ExitCode.BAD_INPUT
    return ExitCode.INTERNAL
