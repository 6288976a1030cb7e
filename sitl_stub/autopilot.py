"""The autopilot: boot and warm-up, arming, flight modes, commands and mission execution.

:meth:`Autopilot.tick` advances the simulation by one fixed step: it runs the start-up
phases, asks the current mode (or the :class:`~sitl_stub.navigator.Navigator`) for
guidance and steps the kinematics. :meth:`Autopilot.command` executes one COMMAND_LONG /
COMMAND_INT and returns its MAV_RESULT. Things to broadcast (STATUSTEXT, MISSION_ITEM_REACHED,
home changes) are queued as :data:`Notice` values and drained by the caller.

Start-up (INTEROP.md §6): until ``boot_s`` the vehicle is booting (ArduPilot flavour: mode
changes are ACKed, then reverted when boot ends, "ArduPilot Ready"); until ``warmup_s`` it has
no position (telemetry reports 0/0, no GPS fix, no home) and arming is refused with a
PreArm STATUSTEXT. Home is set where the vehicle is when the warm-up ends (ArduPilot also
re-sets it on arming).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from sitl_stub.dialect import SEVERITY_CRITICAL, SEVERITY_INFO
from sitl_stub.flavour import Flavour, FlavourTraits
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_store import Home, MissionStore, MissionType
from sitl_stub.modes import (
    FlightMode,
    decode_custom_mode,
    decode_do_set_mode,
    initial_mode,
    param_int,
    supported,
)
from sitl_stub.navigator import (
    ItemReached,
    MissionEnded,
    MissionState,
    Navigator,
    SpeedChange,
    SwitchToRtl,
)
from sitl_stub.profile import VehicleProfile
from sitl_stub.vehicle import (
    Climb,
    Cruise,
    FollowLeg,
    Guidance,
    HoldAt,
    Idle,
    Land,
    VehicleParams,
    VehicleState,
    params_from_profile,
    step,
)

__all__ = ["Autopilot", "CommandRequest", "HomeChanged", "Notice", "Reached", "Text"]

log = logging.getLogger(__name__)

# MAV_RESULT
RESULT_ACCEPTED = 0
RESULT_DENIED = 2
RESULT_UNSUPPORTED = 3
RESULT_FAILED = 4

# MAV_CMD
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_SET_MODE = 176
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_REPOSITION = 192
CMD_DO_PAUSE_CONTINUE = 193
CMD_DO_SET_MISSION_CURRENT = 224
CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400

_FORCE_MAGIC = 21196
_DISARM_DELAY_S = 2.0


@dataclass(frozen=True, slots=True)
class CommandRequest:
    """A COMMAND_LONG or COMMAND_INT, normalised (lat/lon in degrees, NaN when absent)."""

    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    #: MAV_FRAME of a COMMAND_INT; None for COMMAND_LONG (position params are then AMSL/relative
    #: by the command's own convention).
    frame: int | None = None


@dataclass(frozen=True, slots=True)
class Text:
    """STATUSTEXT to broadcast."""

    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class Reached:
    """MISSION_ITEM_REACHED to broadcast."""

    seq: int


@dataclass(frozen=True, slots=True)
class HomeChanged:
    """Home was set or moved: broadcast HOME_POSITION."""


Notice = Text | Reached | HomeChanged


@dataclass(frozen=True, slots=True)
class ReachedRecord:
    """One MISSION_ITEM_REACHED, for the report."""

    t_s: float
    seq: int
    command: int
    mission_generation: int


class Autopilot:
    """One simulated vehicle and its autopilot logic."""

    def __init__(
        self,
        *,
        traits: FlavourTraits,
        profile: VehicleProfile,
        frame: LocalFrame,
        store: MissionStore,
        start_xy_m: tuple[float, float],
        initial_heading_rad: float,
        warmup_s: float,
        boot_s: float,
    ) -> None:
        self.traits = traits
        self.profile = profile
        self.frame = frame
        self.store = store
        self.ground_alt_m = frame.origin.alt_m
        self.params: VehicleParams = params_from_profile(profile, ground_alt_m=self.ground_alt_m)
        self.fixed_wing = profile.is_fixed_wing
        self.vehicle = VehicleState(
            start_xy_m[0], start_xy_m[1], self.ground_alt_m, initial_heading_rad
        )
        self.navigator = Navigator(
            traits,
            store,
            frame,
            fixed_wing=self.fixed_wing,
            acceptance_radius_m=profile.acceptance_radius_m,
            loiter_radius_m=self.params.loiter_radius_m,
            ground_alt_m=self.ground_alt_m,
        )
        self.armed = False
        self._initial_mode = initial_mode(traits.flavour, self.fixed_wing)
        self.mode = self._initial_mode
        self.boot_s = max(0.0, min(boot_s, warmup_s))
        self.warmup_s = max(0.0, warmup_s)
        self.booted = False
        self.position_ok = False
        self.now_s = 0.0
        self.reached: list[ReachedRecord] = []
        self.last_item_reached = False
        #: The vehicle came within reach of the last positional item's location (any mode).
        self.last_position_reached = False
        self._notices: list[Notice] = []
        self._revert_pending = False
        self._hold: tuple[float, float, float] = (start_xy_m[0], start_xy_m[1], self.ground_alt_m)
        #: the orbit of a DO_REPOSITION hold (radius or None for the default, clockwise);
        #: any other change of the hold point resets it
        self._hold_orbit: tuple[float | None, bool] = (None, True)
        self._route_from: tuple[float, float] = start_xy_m
        self._takeoff_alt_m: float | None = None
        self._rtl_arrived = False
        self._land_target: tuple[float, float, float, float] = (*start_xy_m, *start_xy_m)
        self._paused = False
        self._disarm_at_s: float | None = None
        self.guidance: Guidance = Idle()
        self._phases(0.0)

    # -- read-only views used by telemetry / protocol ---------------------------------------
    @property
    def home(self) -> Home | None:
        """Home position, None until the warm-up is over."""
        return self.store.home

    def mission_running(self) -> bool:
        """Armed and flying the mission (ArduPilot refuses MISSION_CLEAR_ALL then)."""
        return self.armed and self.mode is FlightMode.MISSION

    def current_seq(self) -> int:
        """The current mission seq."""
        return self.navigator.current_seq

    def landed_state(self) -> int:
        """MAV_LANDED_STATE: 1 on ground, 2 in air, 3 taking off, 4 landing."""
        v = self.vehicle
        if v.on_ground:
            return 1
        if isinstance(self.guidance, Land):
            return 4
        if isinstance(self.guidance, Climb) and v.alt_m - self.ground_alt_m < 10.0:
            return 3
        return 2

    def drain(self) -> list[Notice]:
        """Notices queued since the last call."""
        out, self._notices = self._notices, []
        return out

    def text(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT."""
        self._notices.append(Text(severity, text))

    # -- the simulation step ------------------------------------------------------------------
    def tick(self, now_s: float, dt_s: float) -> None:
        """Advance by one step ending at ``now_s``."""
        self._phases(now_s)
        self.guidance = self._guidance(now_s)
        airborne_before = not self.vehicle.on_ground
        self.vehicle = step(self.vehicle, self.guidance, self.params, dt_s)
        self.now_s = now_s
        if not self.last_position_reached and self.armed and not self.vehicle.on_ground:
            target = self.navigator.last_position()
            if target is not None:
                x, y, reach = target
                v = self.vehicle
                self.last_position_reached = math.hypot(v.x_m - x, v.y_m - y) <= reach
        if airborne_before and self.vehicle.on_ground:
            log.info("touchdown at (%.1f, %.1f)", self.vehicle.x_m, self.vehicle.y_m)
            self.text(SEVERITY_INFO, "Landing detected")
            if self.armed:
                self._disarm_at_s = now_s + _DISARM_DELAY_S
        if self._disarm_at_s is not None and now_s >= self._disarm_at_s:
            self._disarm_at_s = None
            if self.armed and self.vehicle.on_ground:
                self._set_armed(False, "auto-disarmed after landing")

    def _phases(self, now_s: float) -> None:
        if not self.booted and now_s >= self.boot_s:
            self.booted = True
            if self._revert_pending and self.mode is not self._initial_mode:
                log.info(
                    "boot finished: mode %s reverted to %s",
                    self.mode.value,
                    self._initial_mode.value,
                )
                self._enter_mode(self._initial_mode)
            self._revert_pending = False
            if self.traits.flavour is Flavour.ARDUPILOT:
                self.text(SEVERITY_INFO, "ArduPilot Ready")
        if not self.position_ok and now_s >= self.warmup_s:
            self.position_ok = True
            self._set_home_here()
            if self.traits.flavour is Flavour.ARDUPILOT:
                self.text(SEVERITY_INFO, "EKF3 IMU0 is using GPS")
            log.info("warm-up finished at t=%.1f s: position valid, home set", now_s)

    def _set_home_here(self) -> None:
        v = self.vehicle
        lat, lon = self.frame.to_geodetic(v.x_m, v.y_m)
        self.store.home = Home(
            lat, lon, v.alt_m if not v.on_ground else self.ground_alt_m, v.x_m, v.y_m
        )
        self._notices.append(HomeChanged())

    # -- guidance per mode ------------------------------------------------------------------
    def _guidance(self, now_s: float) -> Guidance:
        v = self.vehicle
        if not self.armed:
            return Idle()
        mode = self.mode
        if mode is FlightMode.MISSION:
            if self._paused:
                return self._hold_guidance()
            g, events = self.navigator.guidance(v, now_s)
            self._nav_events(events, now_s)
            return g
        if mode in (FlightMode.HOLD, FlightMode.GUIDED):
            if self._takeoff_alt_m is not None:
                return self._takeoff_guidance()
            return Idle() if v.on_ground else self._hold_guidance()
        if mode is FlightMode.TAKEOFF:
            return self._takeoff_guidance()
        if mode is FlightMode.RTL:
            return self._rtl_guidance()
        if mode is FlightMode.LAND:
            fx, fy, x, y = self._land_target
            return Land(fx, fy, x, y)
        # manual modes: nobody is at the sticks
        if v.on_ground:
            return Idle()
        if self.fixed_wing:
            return Cruise(self._hold[2])
        return self._hold_guidance()

    def _hold_guidance(self) -> Guidance:
        x, y, alt = self._hold
        radius, clockwise = self._hold_orbit
        return HoldAt(x, y, alt, radius, clockwise)

    def _takeoff_guidance(self) -> Guidance:
        target = self._takeoff_alt_m
        if target is None:  # takeoff done (ArduPlane stays in TAKEOFF, loitering)
            return self._hold_guidance()
        v = self.vehicle
        if v.on_ground or v.alt_m < target - 1.0:
            return Climb(target)
        log.info("takeoff complete at %.1f m AMSL", v.alt_m)
        self._takeoff_alt_m = None
        self._hold = (v.x_m, v.y_m, v.alt_m)
        self._hold_orbit = (None, True)
        if self.mode is FlightMode.TAKEOFF and self.traits.flavour is Flavour.PX4:
            self._enter_mode(FlightMode.HOLD)
        return self._hold_guidance()

    def _rtl_guidance(self) -> Guidance:
        home = self.home
        v = self.vehicle
        if home is None or v.on_ground:
            return Idle()
        alt = self._hold[2]
        dist = math.hypot(home.x_m - v.x_m, home.y_m - v.y_m)
        if not self._rtl_arrived:
            # latched: once there, a fixed wing loiters over home, a multirotor lands
            if self.fixed_wing:
                self._rtl_arrived = (
                    dist <= self.params.loiter_radius_m + self.profile.acceptance_radius_m
                )
            else:
                self._rtl_arrived = dist <= 1.0 and v.ground_speed_m_s < 0.5
            if self._rtl_arrived:
                log.info("RTL: home reached")
        if not self._rtl_arrived:
            return FollowLeg(self._route_from[0], self._route_from[1], home.x_m, home.y_m, alt)
        if self.fixed_wing:
            return HoldAt(home.x_m, home.y_m, alt)
        return Land(home.x_m, home.y_m, home.x_m, home.y_m)

    def _default_alt(self) -> float:
        home_alt = self.home.alt_m if self.home is not None else self.ground_alt_m
        return home_alt + self.profile.altitude_m

    def _nav_events(self, events: Sequence[object], now_s: float) -> None:
        for ev in events:
            if isinstance(ev, ItemReached):
                gen = self.store.generation[MissionType.MISSION]
                self.reached.append(ReachedRecord(now_s, ev.seq, ev.command, gen))
                self._notices.append(Reached(ev.seq))
                if ev.seq == self.navigator.last_seq:
                    self.last_item_reached = True
                log.info("mission item %d reached (command %d)", ev.seq, ev.command)
            elif isinstance(ev, SwitchToRtl):
                self._enter_mode(FlightMode.RTL)
            elif isinstance(ev, SpeedChange):
                self._change_speed(ev.speed_m_s)
            elif (
                isinstance(ev, MissionEnded)
                and self.traits.flavour is Flavour.ARDUPILOT
                and self.fixed_wing
            ):
                # ArduPlane Plane::exit_mission_callback(); Copter and PX4 loiter in AUTO
                self._enter_mode(FlightMode.RTL)
                self.text(SEVERITY_INFO, "Mission complete, changing mode to RTL")

    # -- mission protocol hooks (sitl_stub.mission_protocol.VehicleView) -------------------------
    def plan_replaced(self, mission_type: MissionType, current_hint: int | None) -> None:
        """A plan was replaced by an upload or a clear."""
        if mission_type is not MissionType.MISSION:
            return
        self.last_item_reached = False
        self.last_position_reached = False
        in_mission = self.mode is FlightMode.MISSION
        self.navigator.plan_replaced(current_hint, in_mission=in_mission, vs=self.vehicle)
        if self.navigator.restarted_on_change:
            self.text(SEVERITY_CRITICAL, "Auto mission changed, restarted command")
        if in_mission and not self.navigator.has_mission and self.traits.flavour is Flavour.PX4:
            self._enter_mode(FlightMode.HOLD)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT (never changes the mode)."""
        ok = self.navigator.set_current(
            seq, in_mission=self.mode is FlightMode.MISSION, vs=self.vehicle
        )
        if ok:
            self.last_item_reached = False
            self._paused = False
            log.info("current mission item set to %d", self.navigator.current_seq)
        return ok

    # -- modes --------------------------------------------------------------------------------
    def set_mode_from_custom(self, custom_mode: int) -> int:
        """SET_MODE message: custom_mode in the flavour's encoding. Returns MAV_RESULT."""
        mode = decode_custom_mode(self.traits.flavour, self.fixed_wing, custom_mode)
        if mode is None:
            return self.traits.refused_result
        return self.request_mode(mode)

    def request_mode(self, mode: FlightMode) -> int:
        """Switch mode if allowed now; returns MAV_RESULT."""
        refused = self.traits.refused_result
        if mode not in supported(self.traits.flavour, self.fixed_wing):
            return refused
        v = self.vehicle
        if mode is FlightMode.MISSION:
            if not self.navigator.has_mission:
                self.text(
                    SEVERITY_CRITICAL,
                    "Mode change to AUTO failed: no mission"
                    if self.traits.flavour is Flavour.ARDUPILOT
                    else "Mission mode: no mission available",
                )
                return refused
            if (
                self.traits.flavour is Flavour.ARDUPILOT
                and not self.fixed_wing
                and self.armed
                and v.on_ground
                and not self.navigator.first_nav_is_takeoff()
            ):
                self.text(SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")
                return refused
        if mode is FlightMode.RTL and self.home is None:
            self.text(SEVERITY_CRITICAL, "RTL: no home position")
            return refused
        if not self.booted and self.traits.revert_boot_mode_changes:
            self._revert_pending = True
        self._enter_mode(mode)
        return RESULT_ACCEPTED

    def _enter_mode(self, mode: FlightMode) -> None:
        v = self.vehicle
        old = self.mode
        if mode is not FlightMode.TAKEOFF:
            self._takeoff_alt_m = None  # a pending takeoff ends with any other mode
        if old is FlightMode.MISSION and mode is not FlightMode.MISSION:
            self.navigator.suspend()
        self.mode = mode
        self._paused = False
        self._rtl_arrived = False
        if mode is not old:
            log.info("mode %s -> %s", old.value, mode.value)
        if mode is FlightMode.MISSION:
            self.navigator.start(v)
        elif mode in (
            FlightMode.HOLD,
            FlightMode.GUIDED,
            FlightMode.POSCTL,
            FlightMode.ALTCTL,
            FlightMode.STABILIZED,
            FlightMode.MANUAL,
        ):
            self._hold = (v.x_m, v.y_m, v.alt_m)
            self._hold_orbit = (None, True)
        elif mode is FlightMode.TAKEOFF:
            if self._takeoff_alt_m is None:
                self._takeoff_alt_m = self._default_alt()
        elif mode is FlightMode.RTL:
            self._route_from = (v.x_m, v.y_m)
            self._hold = (v.x_m, v.y_m, max(v.alt_m, self._default_alt()))
            self._hold_orbit = (None, True)
        elif mode is FlightMode.LAND:
            x, y = v.x_m, v.y_m
            if self.fixed_wing and not v.on_ground:
                reach = 1.2 * (v.alt_m - self.ground_alt_m) / 0.1
                x += reach * math.cos(v.heading_rad)
                y += reach * math.sin(v.heading_rad)
            self._land_target = (v.x_m, v.y_m, x, y)

    # -- arming -------------------------------------------------------------------------------
    def _set_armed(self, armed: bool, why: str) -> None:
        self.armed = armed
        self._disarm_at_s = None
        log.info("%s (%s)", "armed" if armed else "disarmed", why)
        self.text(SEVERITY_INFO, "Arming motors" if armed else "Disarming motors")

    def _arm(self, arm: bool, force: bool) -> int:
        refused = self.traits.refused_result
        if arm:
            if self.armed:
                return RESULT_ACCEPTED
            if not self.position_ok and not force:
                self.text(SEVERITY_CRITICAL, self.traits.prearm_text)
                return refused
            if (
                self.traits.flavour is Flavour.ARDUPILOT
                and self.position_ok
                and self.vehicle.on_ground
            ):
                self._set_home_here()
            self._set_armed(True, "command")
            return RESULT_ACCEPTED
        if not self.armed:
            return RESULT_ACCEPTED
        if not self.vehicle.on_ground and not force:
            self.text(SEVERITY_CRITICAL, "Disarm refused: vehicle is flying")
            return refused
        if not self.vehicle.on_ground:
            v = self.vehicle
            self.vehicle = VehicleState(v.x_m, v.y_m, self.ground_alt_m, v.heading_rad)
            self.text(SEVERITY_CRITICAL, "Forced disarm in flight: vehicle fell")
        self._set_armed(False, "command")
        return RESULT_ACCEPTED

    def _change_speed(self, speed_m_s: float) -> None:
        cruise = self.profile.cruise_speed_mps
        lo, hi = (0.7 * cruise, 1.5 * cruise) if self.fixed_wing else (0.5, 2.0 * cruise)
        speed = max(lo, min(hi, speed_m_s))
        self.params = replace(self.params, cruise_speed_m_s=speed)
        log.info("speed set to %.1f m/s", speed)

    # -- commands -----------------------------------------------------------------------------
    def command(self, cmd: int, req: CommandRequest) -> int:
        """Execute one command; returns MAV_RESULT (UNSUPPORTED for unknown commands)."""
        refused = self.traits.refused_result
        ap = self.traits.flavour is Flavour.ARDUPILOT
        if cmd == CMD_COMPONENT_ARM_DISARM:
            return self._arm(req.param1 >= 0.5, param_int(req.param2) == _FORCE_MAGIC)
        if cmd == CMD_DO_SET_MODE:
            mode = decode_do_set_mode(
                self.traits.flavour, self.fixed_wing, req.param1, req.param2, req.param3
            )
            return refused if mode is None else self.request_mode(mode)
        if cmd == CMD_MISSION_START:
            if not self.navigator.has_mission:
                return refused
            first = req.param1
            if math.isfinite(first) and first > 0 and not self.set_current(int(first)):
                return refused
            return self.request_mode(FlightMode.MISSION)
        if cmd == CMD_DO_SET_MISSION_CURRENT:
            if not self.traits.set_current_command:
                return RESULT_UNSUPPORTED  # real PX4 (MISSION_SET_CURRENT works)
            seq = req.param1
            if not math.isfinite(seq) or seq < 0:
                if req.param2 >= 0.5 and self.navigator.has_mission:
                    return (
                        RESULT_ACCEPTED if self.set_current(self.navigator.current_seq) else refused
                    )
                return RESULT_ACCEPTED
            return RESULT_ACCEPTED if self.set_current(int(seq)) else refused
        if cmd == CMD_NAV_RETURN_TO_LAUNCH:
            return self.request_mode(FlightMode.RTL)
        if cmd == CMD_NAV_LAND:
            if ap and self.fixed_wing:
                return RESULT_UNSUPPORTED
            return self.request_mode(FlightMode.LAND)
        if cmd == CMD_NAV_TAKEOFF:
            return self._takeoff_command(req)
        if cmd == CMD_DO_REPOSITION:
            return self._reposition(req)
        if cmd == CMD_DO_CHANGE_SPEED:
            if not math.isfinite(req.param2) or req.param2 <= 0:
                return RESULT_ACCEPTED  # -1: no change
            self._change_speed(req.param2)
            return RESULT_ACCEPTED
        if cmd == CMD_DO_SET_HOME:
            return self._set_home_command(req)
        if cmd == CMD_DO_PAUSE_CONTINUE:
            if self.mode is not FlightMode.MISSION:
                return refused
            self._paused = req.param1 < 0.5
            if self._paused:
                v = self.vehicle
                self._hold = (v.x_m, v.y_m, v.alt_m)
                self._hold_orbit = (None, True)
            else:
                self.navigator.start(self.vehicle)
            return RESULT_ACCEPTED
        return RESULT_UNSUPPORTED

    def _takeoff_command(self, req: CommandRequest) -> int:
        refused = self.traits.refused_result
        if not self.armed:
            self.text(SEVERITY_CRITICAL, "Takeoff denied: not armed")
            return refused
        home_alt = self.home.alt_m if self.home is not None else self.ground_alt_m
        if self.traits.flavour is Flavour.PX4:
            # PX4: param7 is AMSL; NaN means the default takeoff altitude
            alt = req.alt_m if math.isfinite(req.alt_m) else self._default_alt()
            self._takeoff_alt_m = max(alt, home_alt + 1.0)
            self._enter_mode(FlightMode.TAKEOFF)
            return RESULT_ACCEPTED
        rel = req.alt_m if math.isfinite(req.alt_m) and req.alt_m > 0 else self.profile.altitude_m
        if self.fixed_wing:
            self._takeoff_alt_m = home_alt + rel
            self._enter_mode(FlightMode.TAKEOFF)
            return RESULT_ACCEPTED
        if self.mode is not FlightMode.GUIDED or not self.vehicle.on_ground:
            return refused
        self._takeoff_alt_m = home_alt + rel
        return RESULT_ACCEPTED

    def _reposition(self, req: CommandRequest) -> int:
        """MAV_CMD_DO_REPOSITION: go to the point and hold there (PX4: Hold mode; ArduPilot:
        GUIDED, and only with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE unless already in GUIDED,
        as ``handle_command_int_do_reposition`` does). param3 is a fixed wing's loiter radius
        (0 / NaN: the default), param4 its direction (0 clockwise, else counter-clockwise;
        MAVLink common.xml)."""
        refused = self.traits.refused_result
        v = self.vehicle
        if not self.armed or v.on_ground:
            return refused
        change_mode = math.isfinite(req.param2) and int(req.param2) & 1 == 1
        if (self.traits.flavour is Flavour.ARDUPILOT and not change_mode
                and self.mode is not FlightMode.GUIDED):
            return RESULT_DENIED
        x, y = v.x_m, v.y_m
        if math.isfinite(req.lat_deg) and math.isfinite(req.lon_deg):
            x, y = self.frame.to_local(req.lat_deg, req.lon_deg)
        alt = v.alt_m
        if math.isfinite(req.alt_m):
            rel = req.frame is not None and req.frame not in (0, 5)
            home_alt = self.home.alt_m if self.home is not None else self.ground_alt_m
            alt = req.alt_m + home_alt if rel else req.alt_m
        target = FlightMode.GUIDED if self.traits.flavour is Flavour.ARDUPILOT else FlightMode.HOLD
        result = self.request_mode(target)
        if result == RESULT_ACCEPTED:
            self._hold = (x, y, alt)
            radius = req.param3 if math.isfinite(req.param3) and req.param3 > 0.0 else None
            ccw = math.isfinite(req.param4) and req.param4 != 0.0
            self._hold_orbit = (radius, not ccw)
        return result

    def _set_home_command(self, req: CommandRequest) -> int:
        if req.param1 >= 0.5:
            if not self.position_ok:
                return self.traits.refused_result
            self._set_home_here()
            return RESULT_ACCEPTED
        if not (
            math.isfinite(req.lat_deg) and math.isfinite(req.lon_deg) and math.isfinite(req.alt_m)
        ):
            return self.traits.refused_result
        x, y = self.frame.to_local(req.lat_deg, req.lon_deg)
        self.store.home = Home(req.lat_deg, req.lon_deg, req.alt_m, x, y)
        self._notices.append(HomeChanged())
        return RESULT_ACCEPTED

    # -- for the report ---------------------------------------------------------------------
    @property
    def mission_state(self) -> MissionState:
        """MISSION_CURRENT.mission_state."""
        return self.navigator.state
