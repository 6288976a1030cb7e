"""Mission execution: which item is current, what guidance it asks for, when it is reached.

Items flown: NAV_WAYPOINT (acceptance radius from param2, else the profile; a fixed wing also
counts a waypoint reached once it passes the line through it perpendicular to the leg, as
ArduPlane does), NAV_TAKEOFF, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND and
NAV_RETURN_TO_LAUNCH (switches the mode to RTL). DO_CHANGE_SPEED is applied; every other
non-navigation command is skipped. Lat/lon 0/0 on a waypoint, loiter or land item means
"where the vehicle is when the item starts". Legs run from the previous waypoint when it was
reached normally, otherwise from where the vehicle was when the item became current.

Flavour differences (INTEROP.md §7): on ArduPilot the current nav item is *cached*: a new
mission uploaded in flight does not change what is being flown until the current item is
set (MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT) or AUTO is re-entered; when the cached
item is reached the vehicle continues with the *new* mission's next item — except on
ArduCopter, which restarts a waypoint at once from the new mission's item of the same
index when that item changed ("Auto mission changed, restarted command"). On PX4 the new
mission is taken up at once, at the item flagged ``current = 1`` or else at the old current
seq clamped to the new length.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from enum import IntEnum

from sitl_stub.flavour import FlavourTraits
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_store import (
    CMD_DO_CHANGE_SPEED,
    CMD_NAV_LAND,
    CMD_NAV_LOITER_TIME,
    CMD_NAV_LOITER_UNLIM,
    CMD_NAV_RETURN_TO_LAUNCH,
    CMD_NAV_TAKEOFF,
    CMD_NAV_WAYPOINT,
    FLYABLE_COMMANDS,
    MissionItem,
    MissionStore,
    MissionType,
)
from sitl_stub.vehicle import (
    Climb,
    FollowLeg,
    Guidance,
    HoldAt,
    Land,
    Orbit,
    VehicleState,
)

__all__ = [
    "ItemReached",
    "MissionEnded",
    "MissionState",
    "NavEvent",
    "Navigator",
    "SpeedChange",
    "SwitchToRtl",
]

log = logging.getLogger(__name__)

_TAKEOFF_ALT_TOL_M = 1.0
_MC_ALT_TOL_M = 1.5
_MC_STOP_SPEED_M_S = 1.0


class MissionState(IntEnum):
    """MISSION_STATE (MISSION_CURRENT.mission_state)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


@dataclass(frozen=True, slots=True)
class ItemReached:
    """A mission item was reached (MISSION_ITEM_REACHED)."""

    seq: int
    command: int


@dataclass(frozen=True, slots=True)
class SwitchToRtl:
    """A NAV_RETURN_TO_LAUNCH item asks for RTL mode."""


@dataclass(frozen=True, slots=True)
class SpeedChange:
    """DO_CHANGE_SPEED: new cruise speed (m/s)."""

    speed_m_s: float


@dataclass(frozen=True, slots=True)
class MissionEnded:
    """The last item was completed (not by landing or RTL): ArduPlane switches to RTL."""


NavEvent = ItemReached | SwitchToRtl | SpeedChange | MissionEnded


@dataclass(frozen=True, slots=True)
class _Active:
    """The nav item being flown, with its target resolved to local metres."""

    item: MissionItem
    x_m: float
    y_m: float
    alt_m: float
    acceptance_m: float


def _moved(old: MissionItem, new: MissionItem) -> bool:
    """The item at an index is another one (command or target)."""
    return (old.command, old.x, old.y, old.z) != (new.command, new.x, new.y, new.z)


class Navigator:
    """Runs the stored mission for the autopilot."""

    def __init__(
        self,
        traits: FlavourTraits,
        store: MissionStore,
        frame: LocalFrame,
        *,
        fixed_wing: bool,
        acceptance_radius_m: float,
        loiter_radius_m: float,
        ground_alt_m: float,
    ) -> None:
        self._traits = traits
        self._store = store
        self._frame = frame
        self._fw = fixed_wing
        self._acceptance_m = acceptance_radius_m
        self._loiter_radius_m = loiter_radius_m
        self._ground_alt_m = ground_alt_m
        self._first = 1 if traits.home_at_seq0 else 0
        self.current_seq = 0
        self.state = MissionState.NO_MISSION
        self._active: _Active | None = None
        self._leg_from: tuple[float, float] = (0.0, 0.0)
        self._hold: tuple[float, float, float] | None = None
        self._loiter_start_s: float | None = None
        self._waiting = False  # reached an item with autocontinue = 0
        #: the last plan_replaced restarted the current item (ArduCopter, see there)
        self.restarted_on_change = False
        self._last_pos_cache: tuple[int, tuple[float, float, float] | None] | None = None

    # -- queries ----------------------------------------------------------------------------
    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The stored mission (ArduPilot: seq 0 is home)."""
        return self._store.plan(MissionType.MISSION)

    @property
    def has_mission(self) -> bool:
        """True when there is at least one real item."""
        return len(self.items) > self._first

    @property
    def total(self) -> int:
        """MISSION_CURRENT.total: item count excluding a stored home; 0xFFFF when empty."""
        return len(self.items) - self._first if self.has_mission else 0xFFFF

    @property
    def last_seq(self) -> int:
        """Seq of the last item (-1 when empty)."""
        return len(self.items) - 1 if self.has_mission else -1

    @property
    def active_seq(self) -> int | None:
        """Seq of the nav item being flown (ArduPilot: may be a cached item of an old mission)."""
        return self._active.item.seq if self._active is not None else None

    def last_position(self) -> tuple[float, float, float] | None:
        """(x_m, y_m, reach_m) of the last positional item, or None.

        ``reach_m`` is how close counts as "there": the acceptance radius, plus the orbit
        radius for a fixed wing loitering around the point.
        """
        gen = self._store.generation[MissionType.MISSION]
        if self._last_pos_cache is not None and self._last_pos_cache[0] == gen:
            return self._last_pos_cache[1]
        found: tuple[float, float, float] | None = None
        for it in reversed(self.items[self._first :]):
            if it.command in (
                CMD_NAV_WAYPOINT,
                CMD_NAV_LOITER_UNLIM,
                CMD_NAV_LOITER_TIME,
                CMD_NAV_LAND,
            ) and (it.x, it.y) != (0, 0):
                x, y = self._frame.to_local(it.lat_deg, it.lon_deg)
                reach = self._acceptance_m
                if it.command == CMD_NAV_WAYPOINT and math.isfinite(it.param2) and it.param2 > 0:
                    reach = it.param2
                if self._fw and it.command in (CMD_NAV_LOITER_UNLIM, CMD_NAV_LOITER_TIME):
                    radius = abs(it.param3) if math.isfinite(it.param3) else 0.0
                    reach += max(radius, self._loiter_radius_m)
                found = (x, y, reach)
                break
        self._last_pos_cache = (gen, found)
        return found

    def first_nav_is_takeoff(self) -> bool:
        """True when the item AUTO would start with is a NAV_TAKEOFF (ArduCopter needs it)."""
        items = self.items
        for it in items[max(self.current_seq, self._first) :]:
            if it.command in FLYABLE_COMMANDS:
                return it.command == CMD_NAV_TAKEOFF
        return False

    # -- changes from outside ------------------------------------------------------------------
    def plan_replaced(self, hint: int | None, *, in_mission: bool, vs: VehicleState) -> None:
        """The stored mission changed (upload or clear)."""
        self.restarted_on_change = False
        if not self.has_mission:
            self.current_seq = 0
            self.state = MissionState.NO_MISSION
            self._active = None
            self._waiting = False
            return
        n = len(self.items)
        if self._traits.keep_cached_nav_item:
            # ArduPilot: keep flying the cached item; the index is kept as it is
            self.current_seq = max(self.current_seq, self._first)
            if self.state is MissionState.NO_MISSION:
                self.state = MissionState.NOT_STARTED
            act = self._active
            if (not self._fw and in_mission and self.state is MissionState.ACTIVE
                    and act is not None and act.item.command == CMD_NAV_WAYPOINT
                    and self.current_seq < n and _moved(act.item, self.items[self.current_seq])):
                # ArduCopter (ModeAuto::run's mission change detector): a changed item at
                # the current index while flying a waypoint restarts it from storage
                # ("Auto mission changed, restarted command"); ArduPlane has no such check
                self._activate(vs)
                self.restarted_on_change = True
            return
        new = hint if hint is not None and hint < n else min(self.current_seq, n - 1)
        self.current_seq = max(new, self._first)
        self._waiting = False
        if in_mission:
            self._activate(vs)
        elif self.state in (MissionState.NO_MISSION, MissionState.COMPLETE):
            self.state = MissionState.NOT_STARTED
            self._active = None

    def set_current(self, seq: int, *, in_mission: bool, vs: VehicleState) -> bool:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: make ``seq`` current (reload it)."""
        if self._traits.home_at_seq0 and seq == 0:
            seq = 1
        if not self.has_mission or not self._first <= seq < len(self.items):
            return False
        self.current_seq = seq
        self._waiting = False
        if in_mission:
            self._activate(vs)
        else:
            self._active = None
            if self.state in (MissionState.COMPLETE, MissionState.NO_MISSION):
                self.state = MissionState.NOT_STARTED
        return True

    def start(self, vs: VehicleState) -> None:
        """Entering mission mode: (re)load the current item from storage and fly it."""
        if not self.has_mission:
            return
        if self.state is MissionState.COMPLETE:
            if not self._traits.keep_cached_nav_item:
                # PX4: a finished mission stays finished (loiter) until the current item is set
                if self._hold is None:
                    self._hold = (vs.x_m, vs.y_m, vs.alt_m)
                return
            self.current_seq = self._first  # ArduPilot AP_Mission::resume(): start again
        self.current_seq = max(self.current_seq, self._first)
        self._activate(vs)

    def _activate(self, vs: VehicleState) -> None:
        """Fly the item at ``current_seq`` from where the vehicle is (may complete at once)."""
        self.state = MissionState.ACTIVE
        self._load(vs, from_vehicle=True)

    def suspend(self) -> None:
        """Leaving mission mode."""
        if self.state is MissionState.ACTIVE:
            self.state = MissionState.PAUSED

    # -- flying ------------------------------------------------------------------------------
    def guidance(self, vs: VehicleState, now_s: float) -> tuple[Guidance, list[NavEvent]]:
        """Guidance for this step and the events it caused (called only in mission mode)."""
        events: list[NavEvent] = []
        if self.state is MissionState.COMPLETE or self._active is None:
            return self._hold_guidance(vs), events
        act = self._active
        if self._waiting:
            return HoldAt(act.x_m, act.y_m, act.alt_m), events
        cmd = act.item.command
        reached = False
        g: Guidance
        if cmd == CMD_NAV_TAKEOFF:
            g = Climb(act.alt_m)
            reached = not vs.on_ground and vs.alt_m >= act.alt_m - _TAKEOFF_ALT_TOL_M
        elif cmd == CMD_NAV_WAYPOINT:
            g = FollowLeg(self._leg_from[0], self._leg_from[1], act.x_m, act.y_m, act.alt_m)
            reached = self._waypoint_reached(vs, act)
        elif cmd == CMD_NAV_LOITER_UNLIM:
            g = self._orbit(act)
        elif cmd == CMD_NAV_LOITER_TIME:
            g, reached = self._loiter_time(vs, act, now_s)
        elif cmd == CMD_NAV_LAND:
            g = Land(self._leg_from[0], self._leg_from[1], act.x_m, act.y_m)
            reached = vs.on_ground
        elif cmd == CMD_NAV_RETURN_TO_LAUNCH:
            events.append(ItemReached(act.item.seq, cmd))
            events.append(SwitchToRtl())
            self._finish(vs)
            return self._hold_guidance(vs), events
        else:  # not reachable: _load only activates flyable items
            g = HoldAt(vs.x_m, vs.y_m, vs.alt_m)
        if reached:
            events.append(ItemReached(act.item.seq, cmd))
            if cmd == CMD_NAV_LAND:
                self._finish(vs)
            elif act.item.autocontinue == 0:
                self._waiting = True
            else:
                self._advance(vs, act, events)
        return g, events

    def _waypoint_reached(self, vs: VehicleState, act: _Active) -> bool:
        dx, dy = act.x_m - vs.x_m, act.y_m - vs.y_m
        dist = math.hypot(dx, dy)
        if self._fw:
            if dist <= act.acceptance_m:
                return True
            lx, ly = act.x_m - self._leg_from[0], act.y_m - self._leg_from[1]
            if math.hypot(lx, ly) < 1e-6:
                return False
            return (vs.x_m - act.x_m) * lx + (vs.y_m - act.y_m) * ly >= 0.0  # past the finish line
        return (
            dist <= act.acceptance_m
            and abs(vs.alt_m - act.alt_m) <= _MC_ALT_TOL_M
            and vs.ground_speed_m_s <= _MC_STOP_SPEED_M_S
        )

    def _orbit(self, act: _Active) -> Orbit:
        radius = abs(act.item.param3) if math.isfinite(act.item.param3) else 0.0
        return Orbit(act.x_m, act.y_m, radius, act.alt_m, clockwise=not act.item.param3 < 0)

    def _loiter_time(self, vs: VehicleState, act: _Active, now_s: float) -> tuple[Guidance, bool]:
        g = self._orbit(act)
        if self._loiter_start_s is None:
            reach_m = act.acceptance_m
            if self._fw:
                reach_m += max(abs(g.radius_m), self._loiter_radius_m)
            if math.hypot(act.x_m - vs.x_m, act.y_m - vs.y_m) > reach_m:
                return FollowLeg(
                    self._leg_from[0], self._leg_from[1], act.x_m, act.y_m, act.alt_m
                ), False
            self._loiter_start_s = now_s
        hold_s = act.item.param1 if math.isfinite(act.item.param1) else 0.0
        return g, now_s - self._loiter_start_s >= hold_s

    def _advance(self, vs: VehicleState, done: _Active, events: list[NavEvent]) -> None:
        items = self.items
        self._leg_from = (done.x_m, done.y_m)
        seq = done.item.seq + 1
        while seq < len(items) and items[seq].command not in FLYABLE_COMMANDS:
            it = items[seq]
            if it.command == CMD_DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0:
                events.append(SpeedChange(it.param2))
            else:
                log.debug("skipping mission item %d (command %d)", seq, it.command)
            seq += 1
        if seq >= len(items):
            self._finish(vs)
            events.append(MissionEnded())
            return
        self.current_seq = seq
        self._load(vs, from_vehicle=False)

    def _finish(self, vs: VehicleState) -> None:
        act = self._active
        if act is not None and act.item.command == CMD_NAV_WAYPOINT:
            self._hold = (act.x_m, act.y_m, act.alt_m)
        else:
            self._hold = (vs.x_m, vs.y_m, vs.alt_m)
        self.state = MissionState.COMPLETE
        log.info("mission complete at item %d", self.current_seq)

    def _hold_guidance(self, vs: VehicleState) -> Guidance:
        if self._hold is None:
            self._hold = (vs.x_m, vs.y_m, vs.alt_m)
        x, y, alt = self._hold
        if vs.on_ground:
            return Land(x, y, x, y)
        return HoldAt(x, y, alt)

    def _load(self, vs: VehicleState, *, from_vehicle: bool) -> None:
        """Make the item at ``current_seq`` (or the next flyable one) the active one."""
        items = self.items
        seq = self.current_seq
        while seq < len(items) and items[seq].command not in FLYABLE_COMMANDS:
            seq += 1
        if seq >= len(items):
            self._active = None
            self._finish(vs)
            return
        self.current_seq = seq
        item = items[seq]
        if from_vehicle or self._active is None:
            self._leg_from = (vs.x_m, vs.y_m)
        self._loiter_start_s = None
        self._active = self._resolve(item, vs)
        self._waiting = False
        log.debug("now flying item %d (command %d)", seq, item.command)

    def _resolve(self, item: MissionItem, vs: VehicleState) -> _Active:
        home = self._store.home
        home_alt = home.alt_m if home is not None else self._ground_alt_m
        if item.command == CMD_NAV_TAKEOFF:
            alt = item.alt_amsl_m(home_alt)
            return _Active(item, vs.x_m, vs.y_m, max(alt, home_alt + 1.0), self._acceptance_m)
        if item.x == 0 and item.y == 0:
            x, y = vs.x_m, vs.y_m
            if item.command == CMD_NAV_LAND and self._fw and not vs.on_ground:
                reach = 1.2 * (vs.alt_m - self._ground_alt_m) / 0.1
                x += reach * math.cos(vs.heading_rad)
                y += reach * math.sin(vs.heading_rad)
        else:
            x, y = self._frame.to_local(item.lat_deg, item.lon_deg)
        alt = item.alt_amsl_m(home_alt) if item.command != CMD_NAV_LAND else self._ground_alt_m
        acc = self._acceptance_m
        if item.command == CMD_NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0:
            acc = item.param2
        return _Active(item, x, y, alt, acc)
