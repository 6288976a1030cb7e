"""Vehicle profiles: the flight limits and mission settings of one airframe (SI units)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from enum import Enum
from typing import Any

from mission.errors import InvalidWorldError

__all__ = ["DEFAULT_VEHICLE", "VehicleProfile", "VehicleType", "vehicle_from_mapping"]


class VehicleType(Enum):
    """Airframe family."""

    FIXED_WING = "fixed_wing"
    MULTIROTOR = "multirotor"


@dataclass(frozen=True, slots=True)
class VehicleProfile:
    """Limits of section III plus the settings a mission needs; every field in SI units."""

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
    def loiter_radius_m(self) -> float:
        """The orbit a fixed wing is told to hold (NAV_LOITER_UNLIM param3): 1.25 turn
        radii, the smallest circle it holds with room to correct; 0 for a multirotor."""
        return 1.25 * self.min_turn_radius_m if self.type is VehicleType.FIXED_WING else 0.0


#: The paper's section V.C fixed-wing figures.
DEFAULT_VEHICLE = VehicleProfile()

_POSITIVE = {"cruise_speed_mps", "max_range_m", "altitude_m", "acceptance_radius_m",
             "sensor_range_m", "leg_limit_m"}


def vehicle_from_mapping(data: Any) -> VehicleProfile:
    """Validate a parsed vehicle profile; missing keys take the fixed-wing defaults.

    >>> vehicle_from_mapping({"type": "multirotor", "min_turn_radius_m": 0}).type.value
    'multirotor'
    """
    if not isinstance(data, Mapping):
        raise InvalidWorldError("vehicle", f"expected a mapping at the top level, got {data!r}")
    names = [f.name for f in fields(VehicleProfile)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise InvalidWorldError(unknown[0], f"unknown key (allowed: {', '.join(names)})")
    values: dict[str, Any] = {}
    for key, raw in data.items():
        if key == "type":
            try:
                values[key] = VehicleType(raw)
            except ValueError:
                raise InvalidWorldError(
                    "type", f"expected fixed_wing or multirotor, got {raw!r}"
                ) from None
            continue
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise InvalidWorldError(key, f"expected a finite number, got {raw!r}")
        if key in _POSITIVE and raw <= 0:
            raise InvalidWorldError(key, f"expected a value > 0, got {raw!r}")
        if raw < 0:
            raise InvalidWorldError(key, f"expected a value >= 0, got {raw!r}")
        values[key] = float(raw)
    return VehicleProfile(**values)
