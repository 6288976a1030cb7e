"""The stub's ADS-B traffic (issue 16.4): the world file's ``traffic`` list, the aircraft's
motion, the closest approach the report judges by, and ADSB_VEHICLE on the wire."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sitl_stub.errors import ConfigError
from sitl_stub.geo import LocalFrame
from sitl_stub.traffic import (
    ADSB_FLAGS_SIMULATED,
    AdsbConfig,
    SeparationMonitor,
    TrafficClock,
    TrafficSim,
    closest_approach,
    traffic_state,
)
from sitl_stub.world import DEFAULT_ORIGIN, AdsbValid, TrafficSpec, load_world, world_from_mapping
from tests.sitl_stub.conftest import REPO, WORLD, StubFactory, wait_until, write_world
from tests.sitl_stub.test_cli import run_stub

BASE: dict[str, Any] = {"bounds": [0, 0, 10, 10], "start": [1, 1], "goal": [9, 9]}
PLANE: dict[str, Any] = {"icao": 0xA1B2C3, "start": [0, 0], "heading_deg": 90, "speed_mps": 50,
                         "alt_m": 40}
ALL_FLAGS = 1 | 2 | 4 | 8 | 16 | 128
FRAME = LocalFrame(DEFAULT_ORIGIN)
MULTIROTOR = REPO / "configs" / "vehicles" / "multirotor.yaml"


def spec(**kw: Any) -> TrafficSpec:
    fields: dict[str, Any] = {
        "label": "traffic[0]", "icao": 0xA1B2C3, "callsign": "N123AB", "start_x_m": 0.0,
        "start_y_m": 0.0, "heading_deg": 90.0, "speed_mps": 50.0, "turn_rate_dps": 0.0,
        "alt_m": 40.0, "climb_mps": 0.0, "appear_s": 0.0, "silent_after_s": None,
        "valid": AdsbValid(ALL_FLAGS),
    }
    return TrafficSpec(**{**fields, **kw})


# -- the world file -------------------------------------------------------------------------------
def test_traffic_is_read_in_metres_with_its_defaults(tmp_path: Path) -> None:
    path = tmp_path / "w.yaml"
    path.write_text(
        "units: km\nbounds: [0, 0, 10, 10]\nstart: [1, 1]\ngoal: [9, 9]\ntraffic:\n"
        "  - {icao: 0xA1B2C3, callsign: N123AB, start: [2, 3], heading_deg: -90,\n"
        "     speed_mps: 50, alt_m: -5, silent_after_s: 30, valid: [coords, callsign]}\n"
        "  - {icao: 4, start: [0, 0], heading_deg: 0, speed_mps: 350, alt_m: 40}\n",
        encoding="utf-8",
    )
    w = load_world(path)
    a, b = w.traffic
    assert (a.icao, a.callsign, a.start_x_m, a.start_y_m) == (0xA1B2C3, "N123AB", 2000.0, 3000.0)
    assert (a.heading_deg, a.alt_m, a.silent_after_s) == (270.0, -5.0, 30.0)
    assert a.valid == AdsbValid.COORDS | AdsbValid.CALLSIGN
    assert (b.callsign, b.turn_rate_dps, b.climb_mps, b.appear_s, b.silent_after_s) == (
        "", 0.0, 0.0, 0.0, None)
    assert int(b.valid) == ALL_FLAGS
    assert world_from_mapping(BASE).traffic == ()


def test_the_companion_reads_a_world_file_with_traffic(tmp_path: Path) -> None:
    from companion.config import load_world as companion_load_world

    path = write_world(tmp_path / "w.yaml", {**WORLD, "traffic": [PLANE]})
    assert len(companion_load_world(path).obstacles) == 2  # and the traffic is not read


@pytest.mark.parametrize(
    ("traffic", "message"),
    [
        ([PLANE, {**PLANE, "icao": 7, "speed_mps": 0}],
         "traffic[1].speed_mps: expected a ground speed in (0, 350] m/s, got 0.0"),
        ([{**PLANE, "speed_mps": 351}],
         "traffic[0].speed_mps: expected a ground speed in (0, 350]"),
        ([{**PLANE, "icao": 0}], "traffic[0].icao: expected a 24-bit ICAO address"),
        ([{**PLANE, "icao": 2**24}], "traffic[0].icao: expected a 24-bit ICAO address"),
        ([{**PLANE, "icao": "A1B2C3"}], "got 'A1B2C3'"),
        ([{**PLANE, "icao": True}], "traffic[0].icao: expected a 24-bit ICAO address"),
        ([PLANE, {**PLANE, "start": [5, 5]}],
         "traffic[1].icao: expected an address unique in the list, got 0xA1B2C3 (also "
         "traffic[0].icao)"),
        ([{**PLANE, "speed": 50}], "traffic[0].speed: unknown key (expected one of alt_m, "),
        ([{k: v for k, v in PLANE.items() if k != "alt_m"}], "traffic[0].alt_m: missing"),
        ([{**PLANE, "valid": ["coords", "squawk"]}],
         "traffic[0].valid[1]: expected one of coords, altitude, heading, velocity, callsign, "
         "vertical_velocity, got 'squawk'"),
        ([{**PLANE, "valid": "coords"}], "traffic[0].valid: expected a list of flag names"),
        ([{**PLANE, "callsign": "TOOLONG12"}],
         "traffic[0].callsign: expected a string of at most 8 printable ASCII characters"),
        ([{**PLANE, "callsign": "Zürich"}], "traffic[0].callsign: expected"),
        ([{**PLANE, "turn_rate_dps": -10.5}],
         "traffic[0].turn_rate_dps: expected a turn rate in [-10, 10] deg/s, got -10.5"),
        ([{**PLANE, "appear_s": -1}], "traffic[0].appear_s: expected a traffic time >= 0 s"),
        ([{**PLANE, "appear_s": 5, "silent_after_s": 5}],
         "traffic[0].silent_after_s: expected a traffic time > appear_s (5 s) or null, got 5.0"),
        ([{**PLANE, "start": [1]}], "traffic[0].start: expected [x, y], got [1]"),
        ([{**PLANE, "alt_m": float("nan")}], "traffic[0].alt_m: expected a finite number"),
        ([{**PLANE, "climb_mps": 400}], "traffic[0].climb_mps: expected a vertical speed"),
        ({"icao": 1}, "traffic: expected a list of aircraft"),
        (["plane"], "traffic[0]: expected a mapping (one aircraft), got 'plane'"),
    ],
)
def test_a_bad_traffic_entry_is_refused_naming_the_field(traffic: Any, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        world_from_mapping({**BASE, "traffic": traffic})
    assert message in str(err.value)


def test_a_bad_traffic_entry_exits_2_with_one_line(tmp_path: Path) -> None:
    path = write_world(tmp_path / "w.yaml", {**WORLD, "traffic": [{**PLANE, "speed_mps": -3}]})
    out = run_stub("--world", str(path))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr == (f"sitl_stub: error: {path}: traffic[0].speed_mps: expected a ground "
                          f"speed in (0, 350] m/s, got -3.0\n")


@pytest.mark.parametrize(("args", "message"), [
    (["--adsb-rate-hz", "0"], "--adsb-rate-hz: expected a rate in (0, 10] Hz, got 0.0"),
    (["--adsb-rate-hz", "12"], "--adsb-rate-hz: expected a rate in (0, 10] Hz, got 12.0"),
    (["--adsb-noise-m", "-1"], "--adsb-noise-m: expected a number >= 0, got -1.0"),
])
def test_a_bad_adsb_option_exits_2_naming_it(tmp_path: Path, args: list[str],
                                             message: str) -> None:
    out = run_stub("--world", str(write_world(tmp_path / "w.yaml")), *args)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


# -- motion ---------------------------------------------------------------------------------------
def test_a_straight_line_at_constant_speed_and_climb() -> None:
    s = spec(start_x_m=100.0, start_y_m=-50.0, heading_deg=30.0, speed_mps=80.0, climb_mps=-2.5)
    for t in (0.0, 1.0, 37.25, 600.0):
        st = traffic_state(s, t)
        assert st.x_m == pytest.approx(100.0 + 80.0 * t * math.sin(math.radians(30)), abs=1e-9)
        assert st.y_m == pytest.approx(-50.0 + 80.0 * t * math.cos(math.radians(30)), abs=1e-9)
        assert st.rel_alt_m == pytest.approx(40.0 - 2.5 * t)
        assert st.course_deg == pytest.approx(30.0)
        assert (st.vx_mps, st.vy_mps, st.vz_mps) == pytest.approx(
            (40.0, 80.0 * math.cos(math.radians(30)), -2.5))


@pytest.mark.parametrize("rate_dps", [3.0, -7.5, 0.2])
def test_a_turn_is_an_exact_arc_that_closes_after_360_over_rate(rate_dps: float) -> None:
    v, psi0 = 60.0, 45.0
    s = spec(start_x_m=10.0, start_y_m=20.0, heading_deg=psi0, speed_mps=v,
             turn_rate_dps=rate_dps)
    period = 360.0 / abs(rate_dps)
    back = traffic_state(s, period)
    assert (back.x_m, back.y_m) == pytest.approx((10.0, 20.0), abs=1e-6)
    assert back.course_deg == pytest.approx(psi0, abs=1e-6) or back.course_deg == pytest.approx(
        psi0 + 360.0, abs=1e-6)
    radius = v / math.radians(abs(rate_dps))
    # the centre is one radius to the right of the course for a right (clockwise) turn
    side = 1.0 if rate_dps > 0 else -1.0
    right = math.radians(psi0 + 90.0 * side)
    cx, cy = 10.0 + radius * math.sin(right), 20.0 + radius * math.cos(right)
    half = traffic_state(s, period / 2)
    assert math.dist((half.x_m, half.y_m), (10.0, 20.0)) == pytest.approx(2 * radius)
    for t in np.linspace(0.0, period, 37):
        st = traffic_state(s, float(t))
        assert math.dist((st.x_m, st.y_m), (cx, cy)) == pytest.approx(radius, rel=1e-9)
        assert st.course_deg == pytest.approx((psi0 + rate_dps * t) % 360.0, abs=1e-6) or abs(
            st.course_deg - (psi0 + rate_dps * t) % 360.0) == pytest.approx(360.0, abs=1e-6)


def test_the_velocity_is_the_derivative_of_the_position() -> None:
    s = spec(heading_deg=300.0, speed_mps=120.0, turn_rate_dps=-4.0, climb_mps=3.0)
    h = 1e-4
    for t in (0.0, 5.0, 61.0):
        a, b, mid = traffic_state(s, t), traffic_state(s, t + 2 * h), traffic_state(s, t + h)
        assert ((b.x_m - a.x_m) / (2 * h), (b.y_m - a.y_m) / (2 * h)) == pytest.approx(
            (mid.vx_mps, mid.vy_mps), abs=1e-5)
        assert math.hypot(mid.vx_mps, mid.vy_mps) == pytest.approx(120.0)


def test_the_traffic_clock_starts_at_the_first_arming() -> None:
    clock = TrafficClock()
    clock.observe(3.0, False)
    assert not clock.started and clock.time_s(3.0) == 0.0
    clock.observe(4.5, True)
    clock.observe(9.0, False)  # disarming does not stop the traffic
    clock.observe(12.0, True)  # nor does arming again restart it
    assert clock.started and clock.time_s(14.5) == pytest.approx(10.0)


# -- the closest approach -------------------------------------------------------------------------
def _brute(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray,
           n: int = 50_001) -> tuple[float, float]:
    u = np.linspace(0.0, 1.0, n)[:, None]
    d = np.linalg.norm((b0 + u * (b1 - b0)) - (a0 + u * (a1 - a0)), axis=1)
    k = int(np.argmin(d))
    return float(u[k, 0]), float(d[k])


def test_the_closest_approach_between_two_samples_matches_fine_sampling() -> None:
    rng = np.random.default_rng(16)
    for _ in range(60):
        a0, a1, b0, b1 = (rng.uniform(-500.0, 500.0, 2) for _ in range(4))
        u, d = closest_approach(tuple(a0), tuple(a1), tuple(b0), tuple(b1))
        _, bd = _brute(a0, a1, b0, b1)
        assert 0.0 <= u <= 1.0
        assert d <= bd + 1e-9 and d == pytest.approx(bd, abs=0.06)  # 1/50000 of < 3 km
    assert closest_approach((0.0, 0.0), (1.0, 1.0), (5.0, 0.0), (6.0, 1.0)) == (0.0, 5.0)


def test_a_fast_aircraft_is_not_missed_between_coarse_steps() -> None:
    """1 s steps, a 100 m/s aircraft crossing the vehicle's path between two of them: the
    monitor finds what sampling the true (linear) motions every millisecond finds."""
    plane = spec(start_x_m=-1050.0, start_y_m=5.0, heading_deg=90.0, speed_mps=100.0,
                 climb_mps=1.0)
    mon = SeparationMonitor((plane,), ground_alt_m=488.0)

    def vehicle(t: float) -> tuple[float, float, float]:
        return (0.0, -40.0 + 4.0 * t, 488.0 + 30.0)

    for k in range(0, 21):
        mon.add(100.0 + k, float(k), vehicle(float(k)), active=True)
    (sep,) = mon.results()
    fine = np.arange(0.0, 20.0, 0.001)
    d = [math.dist(vehicle(t)[:2], (traffic_state(plane, t).x_m, traffic_state(plane, t).y_m))
         for t in fine]
    k = int(np.argmin(d))
    assert sep.min_separation_m == pytest.approx(d[k], abs=0.05)
    assert sep.min_separation_m < 5.0
    assert min(math.dist(vehicle(t)[:2], (traffic_state(plane, t).x_m, 5.0))
               for t in range(21)) > 49.0  # what the samples alone would have said
    assert sep.at_traffic_t_s == pytest.approx(fine[k], abs=0.002)
    assert sep.at_t_s == pytest.approx(100.0 + fine[k], abs=0.002)
    assert sep.vertical_m == pytest.approx(40.0 + fine[k] - 30.0, abs=0.01)


def test_only_steps_armed_and_airborne_count() -> None:
    plane = spec(start_x_m=-100.0, heading_deg=90.0, speed_mps=10.0)  # over (0, 0) at t = 10
    mon = SeparationMonitor((plane,), ground_alt_m=0.0)
    for k in range(0, 31):
        mon.add(float(k), float(k), (0.0, 0.0, 50.0), active=not 5 <= k <= 15)
    (sep,) = mon.results()
    assert sep.min_separation_m == pytest.approx(60.0)  # at t = 4 (not between 4 and 16)
    assert sep.at_t_s == pytest.approx(4.0)
    empty = SeparationMonitor((plane,), ground_alt_m=0.0)
    empty.add(1.0, 0.0, (0.0, 0.0, 0.0), active=False)
    assert empty.results()[0].at_t_s is None and math.isinf(empty.results()[0].min_separation_m)


# -- ADSB_VEHICLE, in-process ---------------------------------------------------------------------
def test_the_message_carries_the_truth_and_only_the_valid_fields() -> None:
    full = spec(heading_deg=359.999, speed_mps=123.456, climb_mps=-1.5, alt_m=-10.0)
    sim = TrafficSim(AdsbConfig(noise_m=0.0), (full,), FRAME)
    m = sim.message(full, 4.0)
    truth = traffic_state(full, 4.0)
    lat, lon = FRAME.to_geodetic(truth.x_m, truth.y_m)
    assert (m.ICAO_address, m.lat, m.lon) == (0xA1B2C3, round(lat * 1e7), round(lon * 1e7))
    assert (m.altitude_type, m.altitude) == (1, round((488.0 - 10.0 - 6.0) * 1000))
    assert (m.heading, m.hor_velocity, m.ver_velocity) == (0, 12346, -150)  # 35999.9 -> 0
    assert (m.callsign, m.emitter_type, m.tslc, m.squawk) == ("N123AB", 1, 0, 1200)
    assert m.flags == ALL_FLAGS | ADSB_FLAGS_SIMULATED
    coords_only = spec(valid=AdsbValid.COORDS, climb_mps=2.0)
    m = TrafficSim(AdsbConfig(noise_m=0.0), (coords_only,), FRAME).message(coords_only, 1.0)
    assert m.flags == 1 | 64 and m.lat != 0 and m.lon != 0
    assert (m.altitude, m.heading, m.hor_velocity, m.ver_velocity, m.callsign) == (0, 0, 0, 0, "")
    none = spec(valid=AdsbValid(0))
    m = TrafficSim(AdsbConfig(), (none,), FRAME).message(none, 1.0)
    assert (m.flags, m.lat, m.lon) == (64, 0, 0)


def test_the_rate_the_window_and_the_stagger() -> None:
    a = spec()
    b = spec(icao=2, appear_s=2.0, silent_after_s=6.0)
    sim = TrafficSim(AdsbConfig(rate_hz=2.0, noise_m=0.0), (a, b), FRAME)
    sent: list[tuple[int, float]] = []
    for k in range(1, 200):  # 0.05 s steps up to 9.95 s
        t = round(k * 0.05, 9)
        sent += [(int(m.ICAO_address), t) for m in sim.due(t)]
    times_a = [t for icao, t in sent if icao == a.icao]
    times_b = [t for icao, t in sent if icao == 2]
    assert len(times_a) == 20 and np.allclose(np.diff(times_a[1:]), 0.5)  # first at 0.05 s
    assert times_b[0] >= 2.0 and times_b[-1] <= 6.0 and len(times_b) == 8
    assert not set(times_a) & set(times_b)  # staggered: never in the same step


def test_the_noise_is_seeded_and_of_the_asked_size() -> None:
    a = spec(speed_mps=1.0)
    runs = [TrafficSim(AdsbConfig(noise_m=3.0, seed=5), (a,), FRAME) for _ in range(2)]
    truth = traffic_state(a, 1.0)
    errs = []
    for _ in range(400):
        m1, m2 = (r.message(a, 1.0) for r in runs)
        assert (m1.lat, m1.lon) == (m2.lat, m2.lon)
        x, y = FRAME.to_local(m1.lat / 1e7, m1.lon / 1e7)
        errs += [x - truth.x_m, y - truth.y_m]
    assert 2.6 < float(np.std(errs)) < 3.4 and abs(float(np.mean(errs))) < 0.4


# -- end to end -----------------------------------------------------------------------------------
#: over the vehicle (which takes off and hovers at (0, 0)) at traffic time 20 s, climbing
FAST = {"icao": 0xA1B2C3, "callsign": "N123AB", "start": [-2000, 0], "heading_deg": 90,
        "speed_mps": 100, "alt_m": 40, "climb_mps": 2}
#: a right turn of radius 50 / (3 deg/s) = 955 m, coordinates only, silent after 6 s
QUIET = {"icao": 0x00BEEF, "start": [500, 500], "heading_deg": 0, "speed_mps": 50,
         "turn_rate_dps": 3, "alt_m": 120, "silent_after_s": 6, "valid": ["coords"]}


def _local(m: Any) -> tuple[float, float]:
    return FRAME.to_local(m.lat / 1e7, m.lon / 1e7)


@pytest.mark.sitl
@pytest.mark.timeout(60)
def test_the_stub_sends_the_traffic_once_armed(stub_factory: StubFactory) -> None:
    world = {**WORLD, "traffic": [FAST, QUIET]}
    s = stub_factory("px4", speedup=20.0, world=world, vehicle=MULTIROTOR)
    gcs = s.gcs
    assert gcs.recv("ADSB_VEHICLE", 1.0) is None  # nothing before arming
    assert gcs.command(400, 1) == 0
    assert gcs.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan) == 0
    inbox = gcs.collect_vehicle_s(24.0, 15.0)
    adsb = [m for m in inbox if m.get_type() == "ADSB_VEHICLE"]
    fast = [m for m in adsb if m.ICAO_address == 0xA1B2C3]
    quiet = [m for m in adsb if m.ICAO_address == 0x00BEEF]
    # the fast one: every field; its exact altitude (no noise) gives its traffic time
    assert 46 <= len(fast) <= 50, len(fast)  # 2 Hz over 24 s of the vehicle's clock
    t = np.array([(m.altitude / 1000.0 - 488.0 - 40.0) / 2.0 for m in fast])
    assert np.allclose(np.diff(t[1:]), 0.5, atol=0.002)  # 2 Hz of simulated time
    fast_spec = world_from_mapping(world).traffic[0]
    for m, tm in zip(fast, t, strict=True):
        truth = traffic_state(fast_spec, float(tm))
        assert math.dist(_local(m), (truth.x_m, truth.y_m)) < 15.0  # 3 m noise per axis
        assert (m.heading, m.hor_velocity, m.ver_velocity) == (9000, 10000, 200)
        assert (m.callsign, m.altitude_type, m.emitter_type, m.squawk) == ("N123AB", 1, 1, 1200)
        assert m.flags == ALL_FLAGS | ADSB_FLAGS_SIMULATED
    # the quiet one: on its circle, coordinates only, and silent after 6 s of traffic time
    radius = 50.0 / math.radians(3.0)
    centre = (500.0 + radius, 500.0)
    assert len(quiet) >= 4, len(quiet)  # (some may have gone out before the window opened)
    for m in quiet:
        assert abs(math.dist(_local(m), centre) - radius) < 15.0
        assert m.flags == 1 | ADSB_FLAGS_SIMULATED
        assert (m.altitude, m.heading, m.hor_velocity, m.ver_velocity, m.callsign) == (
            0, 0, 0, 0, "")
    # its traffic time from the angle turned (3 deg/s clockwise from due west of the centre)
    tq = np.array([math.degrees(math.atan2(y - 500.0, centre[0] - x)) / 3.0
                   for x, y in map(_local, quiet)])
    assert np.allclose(np.diff(tq), 0.5, atol=0.2)  # 2 Hz, while it transmits
    assert tq[-1] <= 6.0 + 0.2  # nothing after 6 s of traffic time: the window went to 24 s
    # the report: the fast one passed over the hovering vehicle at 20 s, 40 m above it
    wait_until(lambda: s.report()["sim_time_s"] > 0, 5.0, "a report")
    s.stop()
    report = s.report()
    fast_sep, quiet_sep = report["traffic"]
    assert set(fast_sep) == {"icao", "callsign", "min_separation_m", "at_t_s",
                             "at_traffic_t_s", "vertical_m"}
    assert (fast_sep["icao"], fast_sep["callsign"]) == (0xA1B2C3, "N123AB")
    assert fast_sep["min_separation_m"] < 1.0
    assert fast_sep["at_traffic_t_s"] == pytest.approx(20.0, abs=0.05)
    assert fast_sep["vertical_m"] == pytest.approx(80.0 - 40.0, abs=1.0)
    assert quiet_sep["icao"] == 0x00BEEF and quiet_sep["min_separation_m"] > 500.0
    assert report["min_traffic_separation_m"] == fast_sep["min_separation_m"]
    armed_at = fast_sep["at_t_s"] - fast_sep["at_traffic_t_s"]
    with s.track_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[-6:] == ["traffic_A1B2C3_x_m", "traffic_A1B2C3_y_m",
                                  "traffic_A1B2C3_alt_m", "traffic_00BEEF_x_m",
                                  "traffic_00BEEF_y_m", "traffic_00BEEF_alt_m"]
    assert float(rows[0]["traffic_A1B2C3_x_m"]) == -2000.0  # not moving before arming
    row = min(rows, key=lambda r: abs(float(r["t_s"]) - (armed_at + 10.0)))
    assert float(row["traffic_A1B2C3_x_m"]) == pytest.approx(-1000.0, abs=5.5)  # one step
    assert float(row["traffic_A1B2C3_alt_m"]) == pytest.approx(488.0 + 40.0 + 20.0, abs=0.2)
    assert "traffic A1B2C3 N123AB: closest" in s.log()



def test_the_demo_summary_prints_each_aircraft() -> None:
    from companion.demo import _verdict

    report: dict[str, Any] = {
        "flavour": "px4", "goal": {"reached": True, "min_distance_m": 1.0},
        "distance_flown_m": 5400.0, "sim_time_s": 600.0, "wall_time_s": 30.0,
        "clearance": {"min_clearance_m": 80.0, "entered_obstacle": False,
                      "min_inflated_clearance_m": 30.0, "obstacles": [],
                      "unknown_obstacles": []},
        "traffic": [
            {"icao": 0xA1B2C3, "callsign": "N123AB", "min_separation_m": 12.345,
             "at_t_s": 290.04, "at_traffic_t_s": 270.0, "vertical_m": -1.5},
            {"icao": 7, "callsign": "", "min_separation_m": None, "at_t_s": None,
             "at_traffic_t_s": None, "vertical_m": None},
        ],
        "min_traffic_separation_m": 12.345,
    }
    lines = _verdict(report)
    assert lines[-2:] == [
        "stub: traffic A1B2C3 N123AB: closest 12.3 m horizontally at t=290.0 s, -1.5 m "
        "vertically",
        "stub: traffic 000007: never met (the vehicle was not airborne)",
    ]
    del report["traffic"]  # a report from before the traffic existed
    assert len(_verdict(report)) == 2
