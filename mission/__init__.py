"""APPATT planning core: ellipse worlds, SETG-TG, the complete planner, smoothing, checks.

Pure: no sockets, no MAVLink, no file reading. Lengths are metres in a local east/north
frame.
"""

from mission.errors import (
    ConstraintViolation,
    InvalidGeometryError,
    InvalidWorldError,
    MissionError,
    NoPathError,
)
from mission.geometry import Ellipse, EllipseArray
from mission.planner import plan_route, plan_world
from mission.result import PlannerKind, PlanResult, PlanStatus
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, VehicleType
from mission.world import GeoOrigin, Obstacle, World, world_from_mapping

__all__ = [
    "DEFAULT_VEHICLE",
    "ConstraintViolation",
    "Ellipse",
    "EllipseArray",
    "GeoOrigin",
    "InvalidGeometryError",
    "InvalidWorldError",
    "MissionError",
    "NoPathError",
    "Obstacle",
    "PlanResult",
    "PlanStatus",
    "PlannerKind",
    "VehicleProfile",
    "VehicleType",
    "World",
    "plan_route",
    "plan_world",
    "world_from_mapping",
]
