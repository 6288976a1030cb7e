"""The planning core's exceptions: one root, each also a builtin where that fits."""

from __future__ import annotations

__all__ = [
    "ConstraintViolation",
    "InvalidGeometryError",
    "InvalidWorldError",
    "MissionError",
    "NoPathError",
]


class MissionError(Exception):
    """Root of every error the planning core raises."""


class InvalidGeometryError(MissionError, ValueError):
    """A geometric value is malformed (non-finite, non-positive axis, degenerate polygon)."""


class InvalidWorldError(MissionError, ValueError):
    """A world description is invalid; the message names the field, the value and what is
    expected."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class NoPathError(MissionError):
    """No collision-free route exists (or none could be found and verified)."""


class ConstraintViolation(MissionError):
    """A route breaks a flight constraint (range, leg length, turning radius)."""
