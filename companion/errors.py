"""The companion's exceptions: one root; each carries a message a user can act on."""

from __future__ import annotations

__all__ = [
    "CompanionError",
    "ConfigError",
    "ControllerFailed",
    "FlightNotCompleted",
    "LinkError",
    "LinkTimeoutError",
    "MissionUploadError",
    "ObstacleEntered",
    "OutputError",
    "VehicleRefused",
]


class CompanionError(Exception):
    """Root of every error the companion raises."""


class ConfigError(CompanionError, ValueError):
    """A world file, vehicle profile or mission file is invalid or unreadable."""


class OutputError(ConfigError):
    """An output file (``--out``, ``--qgc``, ``--tlog``, ...) cannot be written."""


class LinkError(CompanionError):
    """The MAVLink link failed (cannot open, lost)."""


class LinkTimeoutError(LinkError, TimeoutError):
    """Something awaited on the link did not arrive in time; the message says what."""


class MissionUploadError(CompanionError):
    """A mission transfer failed; carries the MAV_MISSION_RESULT (or None) and the step."""

    def __init__(self, message: str, *, result: int | None = None, step: str = "") -> None:
        super().__init__(message)
        self.result = result
        self.step = step


class VehicleRefused(CompanionError):
    """The vehicle answered, and said no: a command denied, arming refused, a mode refused."""


class FlightNotCompleted(CompanionError):
    """A flight ended without reaching the goal: the pilot or a failsafe took the vehicle
    (a mode change), or the flight timed out."""


class ObstacleEntered(CompanionError):
    """The vehicle entered an obstacle during ``fly``."""


class ControllerFailed(CompanionError):
    """The in-flight controller raised (a bug): ``fly`` commanded the vehicle to hold where
    it is and stopped; the message says what the vehicle was told. Exit status 1."""
