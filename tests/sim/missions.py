"""Mission items for the simulated vehicle, built by the companion's own builder."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from companion.frames import frame_for_world
from companion.messages import Flavour as CompanionFlavour
from companion.messages import MissionItem
from companion.mission_items import (
    HomeLocation,
    MissionOptions,
    build_mission,
    for_vehicle,
    with_current,
)
from mission.geometry import Point
from mission.vehicle import VehicleProfile
from mission.world import World
from sitl_stub.flavour import Flavour

__all__ = ["companion_flavour", "route_items"]


def companion_flavour(flavour: Flavour) -> CompanionFlavour:
    """The companion's name for a stub flavour."""
    return CompanionFlavour.PX4 if flavour is Flavour.PX4 else CompanionFlavour.ARDUPILOT


def route_items(world: World, vehicle: VehicleProfile, flavour: Flavour,
                route_m: Sequence[Point], *, current: int | None = None
                ) -> tuple[MissionItem, ...]:
    """The uploaded items flying ``route_m`` (its first point is where it starts, not an
    item), with the finish the companion uses, numbered for ``flavour``; ``current``
    flags a seq with ``current = 1`` (PX4's way of making it current)."""
    frame = frame_for_world(world)
    items = build_mission(np.asarray(route_m, dtype=float), frame, vehicle,
                          MissionOptions(takeoff=False))
    home = HomeLocation(frame.lat0_deg, frame.lon0_deg, frame.alt0_m)
    out = for_vehicle(items, companion_flavour(flavour), home)
    return out if current is None else with_current(out, current)
