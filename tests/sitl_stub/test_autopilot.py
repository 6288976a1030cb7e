"""Autopilot and navigator logic in-process (no sockets): modes, mission execution edge cases."""

from __future__ import annotations

import math

import pytest

from sitl_stub.autopilot import Autopilot, CommandRequest, Reached, Text
from sitl_stub.flavour import Flavour, traits_for
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_store import MissionItem, MissionStore, MissionType
from sitl_stub.modes import FlightMode
from sitl_stub.navigator import MissionState
from sitl_stub.profile import DEFAULT_PROFILE, VehicleProfile, profile_from_mapping
from sitl_stub.world import DEFAULT_ORIGIN

FRAME = LocalFrame(DEFAULT_ORIGIN)
DT = 0.05
NAN = math.nan
MULTIROTOR = profile_from_mapping(
    {
        "type": "multirotor",
        "cruise_speed_mps": 10,
        "min_turn_radius_m": 0,
        "acceptance_radius_m": 5,
        "altitude_m": 30,
    }
)


def make(flavour: Flavour, profile: VehicleProfile = DEFAULT_PROFILE, *,
         warmup_s: float = 0.0, boot_s: float = 0.0) -> Autopilot:
    traits = traits_for(flavour)
    store = MissionStore(traits, fixed_wing=profile.is_fixed_wing)
    return Autopilot(
        traits=traits,
        profile=profile,
        frame=FRAME,
        store=store,
        start_xy_m=(0.0, 0.0),
        initial_heading_rad=0.0,
        warmup_s=warmup_s,
        boot_s=boot_s,
    )


def wp(
    seq: int,
    x: float,
    y: float,
    alt: float = 100.0,
    command: int = 16,
    autocontinue: int = 1,
    current: int = 0,
    p1: float = 0.0,
    p2: float = 0.0,
) -> MissionItem:
    lat, lon = FRAME.to_geodetic(x, y)
    return MissionItem(
        seq,
        3,
        command,
        current,
        autocontinue,
        p1,
        p2,
        0.0,
        NAN,
        round(lat * 1e7),
        round(lon * 1e7),
        alt,
    )


def to(seq: int, alt: float = 100.0) -> MissionItem:
    return MissionItem(seq, 3, 22, 0, 1, 0.0, 0.0, 0.0, NAN, 0, 0, alt)


def home(seq: int = 0) -> MissionItem:
    return MissionItem(seq, 0, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0)


def upload(ap: Autopilot, items: list[MissionItem]) -> None:
    ap.store.replace(MissionType.MISSION, items)
    hint = next((it.seq for it in items if it.current == 1), None)
    ap.plan_replaced(MissionType.MISSION, None if ap.traits.home_at_seq0 else hint)


def cmd(ap: Autopilot, command: int, *p: float) -> int:
    q = [*p, *([NAN] * (7 - len(p)))]
    return ap.command(command, CommandRequest(command, q[0], q[1], q[2], q[3], q[4], q[5], q[6]))


class Clock:
    def __init__(self, ap: Autopilot) -> None:
        self.ap = ap
        self.t = 0.0
        self.reached: list[int] = []
        self.texts: list[str] = []

    def run(self, seconds: float, until: object = None) -> None:
        for _ in range(round(seconds / DT)):
            self.t += DT
            self.ap.tick(self.t, DT)
            for n in self.ap.drain():
                if isinstance(n, Reached):
                    self.reached.append(n.seq)
                elif isinstance(n, Text):
                    self.texts.append(n.text)
            if callable(until) and until():
                return


def dist(ap: Autopilot, x: float, y: float) -> float:
    return math.hypot(ap.vehicle.x_m - x, ap.vehicle.y_m - y)


def test_px4_flies_takeoff_and_waypoints_then_loiters_at_the_end() -> None:
    ap = make(Flavour.PX4)
    upload(ap, [to(0), wp(1, 1500, 0), wp(2, 1500, 1500)])
    assert cmd(ap, 400, 1) == 0 and ap.request_mode(FlightMode.MISSION) == 0
    c = Clock(ap)
    c.run(400)
    assert c.reached == [0, 1, 2]
    assert ap.navigator.state is MissionState.COMPLETE and ap.mode is FlightMode.MISSION
    assert ap.last_item_reached and ap.last_position_reached
    assert dist(ap, 1500, 1500) == pytest.approx(ap.params.loiter_radius_m, abs=5.0)  # orbiting


def test_px4_reupload_in_flight_flies_the_flagged_item_at_once() -> None:
    ap = make(Flavour.PX4)
    upload(ap, [to(0), wp(1, 5000, 0), wp(2, 5000, 5000)])
    cmd(ap, 400, 1)
    ap.request_mode(FlightMode.MISSION)
    c = Clock(ap)
    c.run(60)
    assert ap.navigator.current_seq == 1
    upload(ap, [to(0), wp(1, 0, 3000), wp(2, -2000, 3000, current=1)])
    assert ap.navigator.current_seq == 2
    c.run(400, until=lambda: 2 in c.reached)
    assert c.reached == [0, 2]  # never item 1 of the new mission, no takeoff again
    assert dist(ap, -2000, 3000) < 60


def test_ardupilot_keeps_the_cached_item_until_set_current() -> None:
    ap = make(Flavour.ARDUPILOT)
    upload(ap, [home(), to(1), wp(2, 3000, 0), wp(3, 3000, 3000)])
    cmd(ap, 400, 1)
    ap.request_mode(FlightMode.MISSION)
    c = Clock(ap)
    c.run(40)
    assert ap.navigator.current_seq == 2
    upload(ap, [home(), to(1), wp(2, 0, 3000), wp(3, -3000, 3000)])
    assert ap.navigator.active_seq == 2 and ap.navigator.current_seq == 2
    c.run(300, until=lambda: 2 in c.reached)
    assert dist(ap, 3000, 0) < 60  # the *old* item 2 was flown to
    c.run(400, until=lambda: 3 in c.reached)
    assert dist(ap, -3000, 3000) < 60  # then the *new* item 3


def test_ardupilot_restarts_a_completed_mission_when_auto_is_entered_again() -> None:
    ap = make(Flavour.ARDUPILOT, MULTIROTOR)
    upload(ap, [home(), to(1, 20), wp(2, 100, 0, 20)])
    cmd(ap, 400, 1)
    assert ap.request_mode(FlightMode.MISSION) == 0
    c = Clock(ap)
    c.run(120, until=lambda: ap.navigator.state is MissionState.COMPLETE)
    assert c.reached == [1, 2] and ap.mode is FlightMode.MISSION  # Copter stays in AUTO
    ap.request_mode(FlightMode.HOLD)
    ap.request_mode(FlightMode.MISSION)
    assert ap.navigator.state is MissionState.ACTIVE and ap.navigator.current_seq == 1


def test_px4_a_completed_mission_stays_complete() -> None:
    ap = make(Flavour.PX4, MULTIROTOR)
    upload(ap, [to(0, 20), wp(1, 100, 0, 20)])
    cmd(ap, 400, 1)
    ap.request_mode(FlightMode.MISSION)
    c = Clock(ap)
    c.run(120, until=lambda: ap.navigator.state is MissionState.COMPLETE)
    ap.request_mode(FlightMode.HOLD)
    ap.request_mode(FlightMode.MISSION)
    assert ap.navigator.state is MissionState.COMPLETE
    assert ap.set_current(0) and ap.navigator.state is MissionState.ACTIVE


def test_a_mission_without_flyable_items_completes_at_once() -> None:
    ap = make(Flavour.PX4)
    speed = MissionItem(0, 2, 178, 0, 1, 0.0, 25.0, -1.0, 0.0, 0, 0, 0.0)
    upload(ap, [speed])
    assert ap.request_mode(FlightMode.MISSION) == 0
    assert ap.navigator.state is MissionState.COMPLETE


def test_autocontinue_0_holds_and_do_change_speed_applies() -> None:
    ap = make(Flavour.PX4, MULTIROTOR)
    speed = MissionItem(2, 2, 178, 0, 1, 1.0, 4.0, -1.0, 0.0, 0, 0, 0.0)
    upload(ap, [to(0, 20), wp(1, 100, 0, 20, autocontinue=0), speed, wp(3, 100, 100, 20)])
    cmd(ap, 400, 1)
    ap.request_mode(FlightMode.MISSION)
    c = Clock(ap)
    c.run(120)
    assert c.reached == [0, 1] and dist(ap, 100, 0) < 1.0  # waits at item 1
    assert ap.set_current(3)
    c.run(10)
    c.run(120, until=lambda: 3 in c.reached)
    assert c.reached == [0, 1, 3]
    ap.set_current(1)
    assert ap.params.cruise_speed_m_s == 10.0  # DO_CHANGE_SPEED only when flown past


def test_commands_land_rtl_and_disarm_rules_on_a_multirotor() -> None:
    ap = make(Flavour.PX4, MULTIROTOR)
    assert cmd(ap, 22) == 2  # takeoff disarmed: DENIED
    cmd(ap, 400, 1)
    assert cmd(ap, 22) == 0 and ap.mode is FlightMode.TAKEOFF
    c = Clock(ap)
    c.run(30)
    assert ap.mode is FlightMode.HOLD and ap.vehicle.alt_m == pytest.approx(488 + 30, abs=1.1)
    assert cmd(ap, 400, 0) == 2  # no disarm in the air
    assert cmd(ap, 192, -1, 1, 0, NAN, *FRAME.to_geodetic(200, 0), 500.0) == 0  # reposition
    c.run(60)
    assert dist(ap, 200, 0) < 1.0 and ap.vehicle.alt_m == pytest.approx(500.0, abs=0.5)
    assert cmd(ap, 20) == 0 and ap.mode is FlightMode.RTL
    c.run(200, until=lambda: not ap.armed)
    assert ap.vehicle.on_ground and dist(ap, 0, 0) < 1.0 and not ap.armed
    assert "Landing detected" in c.texts


def test_ardupilot_mode_change_during_boot_is_reverted() -> None:
    ap = make(Flavour.ARDUPILOT, warmup_s=10.0, boot_s=3.0)
    assert ap.request_mode(FlightMode.HOLD) == 0 and ap.mode is FlightMode.HOLD
    assert cmd(ap, 400, 1) == 4  # FAILED during warm-up
    assert cmd(ap, 400, 1, 21196) == 0  # forced arming is allowed
    cmd(ap, 400, 0)
    c = Clock(ap)
    c.run(3.1)
    assert ap.mode is FlightMode.MANUAL
    assert "ArduPilot Ready" in c.texts and ap.home is None
    c.run(7.0)
    assert ap.position_ok and ap.home is not None
    assert ap.request_mode(FlightMode.HOLD) == 0
    c.run(5.0)
    assert ap.mode is FlightMode.HOLD  # after boot, mode changes stick
