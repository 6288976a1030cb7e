"""Reading world files and vehicle profiles from YAML (the file edge of the planning core)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from companion.errors import ConfigError
from mission.errors import InvalidWorldError
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, vehicle_from_mapping
from mission.world import World, world_from_mapping

__all__ = ["load_vehicle", "load_world", "read_yaml"]


def read_yaml(path: Path | str) -> Any:
    """Parse a YAML file; a missing file or bad syntax is a :class:`ConfigError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        line = p.read_bytes()[:exc.start].count(b"\n") + 1
        raise ConfigError(f"{p}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at line "
                          f"{line}); save the file as UTF-8") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({' '.join(str(exc).split())})") from exc


def load_world(path: Path | str) -> World:
    """Load and validate a world file; errors name the file and the field."""
    try:
        return world_from_mapping(read_yaml(path))
    except InvalidWorldError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def load_vehicle(path: Path | str | None) -> VehicleProfile:
    """Load a vehicle profile, or the fixed-wing default when ``path`` is None."""
    if path is None:
        return DEFAULT_VEHICLE
    try:
        return vehicle_from_mapping(read_yaml(path))
    except InvalidWorldError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
