"""The vehicle side of a simulated-time flight: the SITL stub's own autopilot, without sockets.

:class:`SimVehicle` wraps :class:`sitl_stub.autopilot.Autopilot` — the same kinematics
(:mod:`sitl_stub.vehicle`), mission execution (:mod:`sitl_stub.navigator`) and stored plans
(:mod:`sitl_stub.mission_store`) the stub process flies, with both flavours' mission
behaviour (ArduPilot: seq 0 is home, the cached nav item is flown after an in-flight upload
until the current item is set; PX4: the item flagged ``current = 1`` is taken up at once)
and the flavours' flight modes and commands (hold, reposition, set current). What the
stub's MAVLink layer does is replaced by direct calls: an upload that completes is
``MissionStore.replace`` + ``Autopilot.plan_replaced`` with the flagged item as the hint,
exactly what :mod:`sitl_stub.mission_protocol` does when the last item arrives.

The flight starts in the air: armed, at the mission altitude over the world's start,
heading for the goal at cruise speed, in mission mode with the initial mission active
(the take-off is not what the harness is about).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion.messages import MissionItem as CompanionItem
from mission.vehicle import VehicleProfile as PlannerProfile
from mission.world import World
from sitl_stub.autopilot import Autopilot, CommandRequest
from sitl_stub.flavour import Flavour, traits_for
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_store import MissionItem, MissionStore, MissionType
from sitl_stub.modes import FlightMode
from sitl_stub.navigator import MissionState
from sitl_stub.profile import VehicleProfile, VehicleType
from sitl_stub.vehicle import VehicleState
from sitl_stub.world import DEFAULT_ORIGIN, Origin

__all__ = ["SimVehicle", "VehicleSample", "stub_item", "stub_profile"]

_CMD_COMPONENT_ARM_DISARM = 400


def stub_profile(p: PlannerProfile) -> VehicleProfile:
    """The stub's profile for a planner profile (same fields, the stub's own types)."""
    return VehicleProfile(
        type=VehicleType(p.type.value),
        cruise_speed_mps=p.cruise_speed_mps,
        min_turn_radius_m=p.min_turn_radius_m,
        max_range_m=p.max_range_m,
        min_leg_m=p.min_leg_m,
        altitude_m=p.altitude_m,
        acceptance_radius_m=p.acceptance_radius_m,
        sensor_range_m=p.sensor_range_m,
        leg_limit_m=p.leg_limit_m,
    )


def stub_item(it: CompanionItem | MissionItem) -> MissionItem:
    """A companion mission item as the stub stores it (the MISSION_ITEM_INT payload)."""
    return MissionItem(it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                       it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)


@dataclass(frozen=True, slots=True)
class VehicleSample:
    """What the vehicle's telemetry says at one instant (before the link delays it)."""

    t_s: float
    x_m: float
    y_m: float
    alt_m: float
    ve_m_s: float
    vn_m_s: float
    heading_rad: float
    current_seq: int
    mission_count: int
    mission_state: MissionState
    mode: FlightMode
    armed: bool
    #: How many missions the vehicle has accepted (the stub's generation counter).
    mission_generation: int


class SimVehicle:
    """One simulated vehicle stepped by the harness at ``dt_s`` of vehicle time."""

    def __init__(self, world: World, vehicle: PlannerProfile, flavour: Flavour, *,
                 dt_s: float = 0.1) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        self.dt_s = dt_s
        self.flavour = flavour
        self.traits = traits_for(flavour)
        o = world.origin
        origin = DEFAULT_ORIGIN if o is None else Origin(o.lat_deg, o.lon_deg, o.alt_m)
        self.frame = LocalFrame(origin)
        self.profile = stub_profile(vehicle)
        self.store = MissionStore(self.traits, fixed_wing=self.profile.is_fixed_wing)
        (sx, sy), (gx, gy) = world.start_m, world.goal_m
        heading = math.atan2(gy - sy, gx - sx) if (gx, gy) != (sx, sy) else math.pi / 2.0
        self.ap = Autopilot(traits=self.traits, profile=self.profile, frame=self.frame,
                            store=self.store, start_xy_m=(sx, sy), initial_heading_rad=heading,
                            warmup_s=0.0, boot_s=0.0)
        self.t_s = 0.0
        self._track: list[tuple[float, float, float]] = []

    # -- set-up -----------------------------------------------------------------------------
    def start_airborne(self, items: Sequence[CompanionItem | MissionItem]) -> None:
        """Armed, in the air at the mission altitude, on the way, flying ``items``."""
        self.apply_upload(items)
        self.launch()

    def launch(self) -> None:
        """Arm, take off and start the stored mission: the vehicle is put in the air at the
        mission altitude over where it stands, at cruise speed on its heading, in mission
        mode (ArduPilot: from seq 1, PX4: the current item)."""
        ap = self.ap
        if ap.command(_CMD_COMPONENT_ARM_DISARM, _request(_CMD_COMPONENT_ARM_DISARM, 1.0)) != 0:
            raise RuntimeError("the simulated autopilot refused to arm")
        v = ap.vehicle
        alt = ap.ground_alt_m + self.profile.altitude_m
        speed = self.profile.cruise_speed_mps if self.profile.is_fixed_wing else 0.0
        ap.vehicle = VehicleState(v.x_m, v.y_m, alt, v.heading_rad,
                                  speed * math.cos(v.heading_rad),
                                  speed * math.sin(v.heading_rad), on_ground=False)
        if ap.request_mode(FlightMode.MISSION) != 0:
            raise RuntimeError("the simulated autopilot refused mission mode")
        self._track.append((self.t_s, ap.vehicle.x_m, ap.vehicle.y_m))

    # -- what the link delivers -------------------------------------------------------------
    def apply_upload(self, items: Sequence[CompanionItem | MissionItem]) -> None:
        """The last item of an upload arrived: the new mission replaces the old one at once."""
        stored = [stub_item(it) for it in items]
        hint: int | None = None
        if not self.traits.home_at_seq0:
            flagged = [it.seq for it in stored if it.current == 1]
            hint = flagged[0] if flagged else None
        self.store.replace(MissionType.MISSION, stored)
        self.ap.plan_replaced(MissionType.MISSION, hint)

    def command(self, command: int, *params: float, lat_deg: float = math.nan,
                lon_deg: float = math.nan, alt_m: float = math.nan,
                frame: int | None = None) -> int:
        """Execute a COMMAND_LONG / COMMAND_INT now; returns its MAV_RESULT."""
        return self.ap.command(command, _request(command, *params, lat_deg=lat_deg,
                                                 lon_deg=lon_deg, alt_m=alt_m, frame=frame))

    def set_current(self, seq: int) -> bool:
        """A MISSION_SET_CURRENT message arrived."""
        return self.ap.set_current(seq)

    def set_mode(self, mode: FlightMode) -> int:
        """A mode change (SET_MODE / DO_SET_MODE); returns its MAV_RESULT."""
        return self.ap.request_mode(mode)

    # -- time -------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one step of ``dt_s``."""
        self.t_s += self.dt_s
        self.ap.tick(self.t_s, self.dt_s)
        v = self.ap.vehicle
        self._track.append((self.t_s, v.x_m, v.y_m))

    def sample(self) -> VehicleSample:
        """The telemetry the vehicle would send now."""
        ap = self.ap
        v = ap.vehicle
        nav = ap.navigator
        return VehicleSample(
            t_s=self.t_s, x_m=v.x_m, y_m=v.y_m, alt_m=v.alt_m, ve_m_s=v.ve_m_s,
            vn_m_s=v.vn_m_s, heading_rad=v.heading_rad, current_seq=nav.current_seq,
            mission_count=len(nav.items), mission_state=nav.state, mode=ap.mode,
            armed=ap.armed, mission_generation=self.store.generation[MissionType.MISSION])

    @property
    def position_m(self) -> tuple[float, float]:
        """Where the vehicle really is (local metres)."""
        v = self.ap.vehicle
        return v.x_m, v.y_m

    def track_m(self) -> np.ndarray:
        """The ground-truth track so far: rows (t_s, x_m, y_m) at every step."""
        return np.asarray(self._track, dtype=float).reshape(-1, 3)

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Local metres of a geodetic point in the vehicle's frame."""
        return self.frame.to_local(lat_deg, lon_deg)


def _request(command: int, *params: float, lat_deg: float = math.nan,
             lon_deg: float = math.nan, alt_m: float = math.nan,
             frame: int | None = None) -> CommandRequest:
    p = [*params, math.nan, math.nan, math.nan, math.nan][:4]
    return CommandRequest(command, p[0], p[1], p[2], p[3], lat_deg, lon_deg, alt_m, frame)
