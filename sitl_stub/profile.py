"""Vehicle profile (YAML, SI units): the airframe the stub simulates.

Same file format as the planner's (``configs/vehicles/*.yaml``)::

    type: fixed_wing          # or multirotor
    cruise_speed_mps: 20
    min_turn_radius_m: 200
    max_range_m: 300000
    min_leg_m: 0
    altitude_m: 100
    acceptance_radius_m: 50
    sensor_range_m: 10000
    leg_limit_m: 3000

Missing keys take the fixed-wing defaults above (as the planner does); unknown keys are
rejected. The stub uses ``type``, ``cruise_speed_mps``, ``min_turn_radius_m``,
``altitude_m`` (default takeoff / RTL height above home) and ``acceptance_radius_m``
(waypoint acceptance when an item's param2 is 0); the other keys are validated and ignored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from enum import Enum
from pathlib import Path
from typing import Any

import yaml

from sitl_stub.errors import ConfigError

__all__ = [
    "DEFAULT_PROFILE",
    "VehicleProfile",
    "VehicleType",
    "load_profile",
    "profile_from_mapping",
]


class VehicleType(Enum):
    """Airframe family."""

    FIXED_WING = "fixed_wing"
    MULTIROTOR = "multirotor"


@dataclass(frozen=True, slots=True)
class VehicleProfile:
    """The airframe's limits and mission settings, SI units."""

    type: VehicleType = VehicleType.FIXED_WING
    cruise_speed_mps: float = 20.0
    min_turn_radius_m: float = 200.0
    max_range_m: float = 300_000.0
    min_leg_m: float = 0.0
    altitude_m: float = 100.0
    acceptance_radius_m: float = 50.0
    sensor_range_m: float = 10_000.0
    leg_limit_m: float = 3_000.0

    @property
    def is_fixed_wing(self) -> bool:
        """True for a fixed-wing airframe."""
        return self.type is VehicleType.FIXED_WING


#: The default airframe: the paper's fixed wing.
DEFAULT_PROFILE = VehicleProfile()

_POSITIVE = frozenset(
    {
        "cruise_speed_mps",
        "max_range_m",
        "altitude_m",
        "acceptance_radius_m",
        "sensor_range_m",
        "leg_limit_m",
    }
)


def load_profile(path: str | Path | None) -> VehicleProfile:
    """Read a vehicle profile, or return :data:`DEFAULT_PROFILE` for ``None``.

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed or a value is invalid (message names file and key).
    """
    if path is None:
        return DEFAULT_PROFILE
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read vehicle profile: {exc.strerror or exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    try:
        return profile_from_mapping(data)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from exc


def profile_from_mapping(data: Any) -> VehicleProfile:
    """Validate a parsed profile mapping.

    >>> profile_from_mapping({"type": "multirotor", "min_turn_radius_m": 0}).type.value
    'multirotor'
    >>> profile_from_mapping({"turn_radius": 3})
    Traceback (most recent call last):
    ...
    sitl_stub.errors.ConfigError: turn_radius: unknown key (expected one of ...)
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping at the top level, got {data!r}")
    names = [f.name for f in fields(VehicleProfile)]
    values: dict[str, Any] = {}
    for key, raw in data.items():
        if key not in names:
            raise ConfigError(f"{key}: unknown key (expected one of {', '.join(names)})")
        if key == "type":
            try:
                values[key] = VehicleType(raw)
            except ValueError:
                raise ConfigError(f"type: expected fixed_wing or multirotor, got {raw!r}") from None
            continue
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise ConfigError(f"{key}: expected a finite number, got {raw!r}")
        if key in _POSITIVE and raw <= 0:
            raise ConfigError(f"{key}: expected a value > 0, got {raw!r}")
        if raw < 0:
            raise ConfigError(f"{key}: expected a value >= 0, got {raw!r}")
        values[key] = float(raw)
    profile = VehicleProfile(**values)
    if profile.is_fixed_wing and profile.min_turn_radius_m <= 0.0:
        raise ConfigError(
            "min_turn_radius_m: expected a value > 0 for a fixed wing, "
            f"got {profile.min_turn_radius_m!r}"
        )
    return profile
