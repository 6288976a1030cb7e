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
    #: ADS-B traffic (docs/traffic.md): the horizontal separation kept from every aircraft
    #: in the band, the band (+- our altitude), how long a silent track is kept, and how
    #: far ahead conflicts are predicted. Policy, not airframe limits: optional, these
    #: defaults (about 1000 ft and 330 ft; a receiver drops a silent aircraft within
    #: seconds)
    traffic_protection_m: float = 300.0
    traffic_band_m: float = 100.0
    traffic_stale_s: float = 10.0
    traffic_horizon_s: float = 60.0

    @property
    def loiter_radius_m(self) -> float:
        """The orbit a fixed wing is told to hold (NAV_LOITER_UNLIM param3): 1.25 turn
        radii, the smallest circle it holds with room to correct; 0 for a multirotor."""
        return 1.25 * self.min_turn_radius_m if self.type is VehicleType.FIXED_WING else 0.0


#: The paper's section V.C fixed-wing figures.
DEFAULT_VEHICLE = VehicleProfile()

_POSITIVE = {"cruise_speed_mps", "max_range_m", "altitude_m", "acceptance_radius_m",
             "sensor_range_m", "leg_limit_m", "traffic_protection_m", "traffic_stale_s",
             "traffic_horizon_s"}


#: Keys every profile must give; a fixed wing also its turning radius. Only ``min_leg_m``
#: (0: no minimum) and a multirotor's ``min_turn_radius_m`` (0: it stops at waypoints) may
#: be left out — nothing is silently filled with another airframe's figures — besides the
#: ``traffic_*`` policy keys (their defaults are in :class:`VehicleProfile`).
_REQUIRED = ("type", "cruise_speed_mps", "max_range_m", "altitude_m", "acceptance_radius_m",
             "sensor_range_m", "leg_limit_m")
_REQUIRED_BY_TYPE = {VehicleType.FIXED_WING: ("min_turn_radius_m",),
                     VehicleType.MULTIROTOR: ()}
_OPTIONAL_DEFAULTS = {"min_leg_m": 0.0, "min_turn_radius_m": 0.0}


def vehicle_from_mapping(data: Any) -> VehicleProfile:
    """Validate a parsed vehicle profile: every key of its type given, none unknown.

    All unknown keys are reported at once; then every missing key at once.

    >>> vehicle_from_mapping({"type": "multirotor", "cruise_speed_mps": 10,
    ...     "max_range_m": 2e4, "altitude_m": 40, "acceptance_radius_m": 5,
    ...     "sensor_range_m": 300, "leg_limit_m": 200}).min_turn_radius_m
    0.0
    >>> vehicle_from_mapping({"type": "multirotor", "turn_radius": 3})
    Traceback (most recent call last):
    ...
    mission.errors.InvalidWorldError: vehicle: unknown key 'turn_radius' (allowed: \
acceptance_radius_m, altitude_m, cruise_speed_mps, leg_limit_m, max_range_m, min_leg_m, \
min_turn_radius_m, sensor_range_m, traffic_band_m, traffic_horizon_s, traffic_protection_m, \
traffic_stale_s, type)
    """
    if not isinstance(data, Mapping):
        raise InvalidWorldError("vehicle", f"expected a mapping at the top level, got {data!r}")
    names = [f.name for f in fields(VehicleProfile)]
    unknown = sorted(str(k) for k in set(data) - set(names))
    if unknown:
        what = "unknown key" if len(unknown) == 1 else "unknown keys"
        listed = ", ".join(repr(k) for k in unknown)
        raise InvalidWorldError("vehicle", f"{what} {listed} (allowed: {', '.join(sorted(names))})")
    if "type" not in data:
        raise InvalidWorldError("type", "missing (required: fixed_wing or multirotor)")
    raw_type = data["type"]
    try:
        vtype = VehicleType(raw_type)
    except ValueError:
        raise InvalidWorldError(
            "type", f"expected fixed_wing or multirotor, got {raw_type!r}"
        ) from None
    required = _REQUIRED + _REQUIRED_BY_TYPE[vtype]
    missing = [k for k in required if k not in data]
    if missing:
        raise InvalidWorldError(
            ", ".join(missing), f"missing (required for a {vtype.value} profile; see "
                                f"configs/vehicles/{vtype.value}.yaml)")
    values: dict[str, Any] = {"type": vtype}
    for key, raw in data.items():
        if key == "type":
            continue
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise InvalidWorldError(key, f"expected a finite number, got {raw!r}")
        if key in _POSITIVE and raw <= 0:
            raise InvalidWorldError(key, f"expected a value > 0, got {raw!r}")
        if raw < 0:
            raise InvalidWorldError(key, f"expected a value >= 0, got {raw!r}")
        values[key] = float(raw)
    for key, default in _OPTIONAL_DEFAULTS.items():
        values.setdefault(key, default)
    if vtype is VehicleType.FIXED_WING and values["min_turn_radius_m"] <= 0.0:
        raise InvalidWorldError("min_turn_radius_m", f"expected a fixed wing's turning radius "
                                                     f"> 0 m, got {data['min_turn_radius_m']!r}")
    return VehicleProfile(**values)
