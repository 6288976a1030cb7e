"""Traffic (mission.traffic): the track map (new, updated, overtaken and stale reports, the
altitude band), prediction and the growth of its uncertainty, the exact first loss of
separation on crossing, head-on, overtaking and parallel encounters, and where to step aside
to, every clear place checked again from scratch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission.geometry import Ellipse, EllipseArray
from mission.loiter import circle_enters
from mission.traffic import (
    EscapePlace,
    Track,
    TrackMap,
    TrafficParams,
    TrafficReport,
    escape_place,
    first_loss,
    min_margin_m,
)

PARAMS = TrafficParams(protection_m=100.0, band_m=150.0, stale_s=10.0, horizon_s=60.0,
                       speed_sigma_mps=1.0, max_speed_mps=50.0)
NO_KNOWN = EllipseArray([])
EAST = [(0.0, 0.0), (3000.0, 0.0)]


def report(icao: int = 1, time_s: float = 0.0, position_m: tuple[float, float] = (0.0, 0.0),
           velocity_mps: tuple[float, float] | None = (0.0, 0.0),
           rel_alt_m: float | None = 100.0) -> TrafficReport:
    return TrafficReport(icao, time_s, position_m, velocity_mps, rel_alt_m)


def track(position_m: tuple[float, float], velocity_mps: tuple[float, float] | None,
          time_s: float = 0.0, icao: int = 1) -> Track:
    return Track(report(icao, time_s, position_m, velocity_mps), time_s, 1)


# -- the map --------------------------------------------------------------------------------
def test_a_new_icao_starts_a_track_and_later_reports_update_it() -> None:
    m = TrackMap(PARAMS)
    assert m.update(report(7, 1.0, (10.0, 0.0))) is True
    assert m.update(report(7, 2.0, (20.0, 0.0))) is False
    assert m.update(report(3, 2.5)) is True
    assert len(m) == 2 and m.params is PARAMS
    t7 = m.tracks()[1]
    assert (t7.report.icao, t7.report.position_m, t7.first_s, t7.reports) == (7, (20.0, 0.0),
                                                                             1.0, 2)


def test_a_report_overtaken_on_the_link_is_ignored() -> None:
    m = TrackMap(PARAMS)
    m.update(report(7, 5.0, (50.0, 0.0)))
    assert m.update(report(7, 4.0, (40.0, 0.0))) is False   # older
    assert m.update(report(7, 5.0, (99.0, 0.0))) is False   # as old
    (t,) = m.tracks()
    assert t.report.position_m == (50.0, 0.0) and t.reports == 1


def test_a_track_is_dropped_once_older_than_stale_s_and_a_new_one_starts_if_heard_again(
) -> None:
    m = TrackMap(PARAMS)
    m.update(report(9, 0.0))
    m.update(report(2, 3.0))
    assert m.expire(10.0) == ()                  # exactly stale_s old: kept
    assert m.expire(10.5) == (9,)
    assert m.expire(13.5) == (2,) and len(m) == 0
    assert m.update(report(9, 20.0)) is True
    assert m.tracks()[0].reports == 1 and m.tracks()[0].first_s == 20.0


def test_the_band_keeps_traffic_near_our_altitude_and_traffic_of_unknown_altitude() -> None:
    m = TrackMap(PARAMS)   # band 150 m
    for icao, alt in ((5, 400.0), (4, -100.0), (3, None), (2, 250.0), (1, 100.0 - 150.0)):
        m.update(report(icao, 0.0, rel_alt_m=alt))
    kept = [t.report.icao for t in m.tracks(own_rel_alt_m=100.0)]
    assert kept == [1, 2, 3]          # 400 above, -100 below the band; at its edges kept
    assert [t.report.icao for t in m.tracks()] == [1, 2, 3, 4, 5]
    assert [t.report.icao for t in m.tracks(own_rel_alt_m=400.0)] == [2, 3, 5]


FIELDS = ("protection_m", "band_m", "stale_s", "horizon_s", "speed_sigma_mps",
          "max_speed_mps")


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf, 0.0])
def test_params_are_validated_naming_the_field_and_value(field: str, value: float) -> None:
    kwargs = {f: getattr(PARAMS, f) for f in FIELDS} | {field: value}
    if field == "band_m" and value == 0.0:
        assert TrafficParams(**kwargs).band_m == 0.0
        return
    expected = ">= 0" if field == "band_m" else "> 0"
    with pytest.raises(ValueError, match=rf"^{field} must be a finite number {expected}, "
                                         rf"got {value!r}$"):
        TrafficParams(**kwargs)


def test_reports_with_non_finite_values_are_refused() -> None:
    with pytest.raises(ValueError, match="time_s must be a finite number, got nan"):
        report(time_s=math.nan)
    with pytest.raises(ValueError, match=r"velocity_mps must be two finite numbers"):
        report(velocity_mps=(math.inf, 0.0))
    with pytest.raises(ValueError, match="rel_alt_m must be a finite number, got nan"):
        report(rel_alt_m=math.nan)


# -- prediction -----------------------------------------------------------------------------
def test_a_track_flies_straight_on_and_its_radius_grows_by_speed_sigma() -> None:
    t = track((100.0, 50.0), (-10.0, 5.0), time_s=4.0)
    assert t.position_at(6.0) == (80.0, 60.0)
    assert t.position_at(2.0) == (120.0, 40.0)        # the line extended backwards
    assert t.radius_at(6.0, PARAMS) == 102.0
    assert t.radius_at(1.0, PARAMS) == 100.0          # never below the protection radius
    assert t.age_s(6.5) == 2.5


def test_without_a_valid_velocity_a_track_stays_and_grows_at_max_speed() -> None:
    t = track((100.0, 50.0), None, time_s=4.0)
    assert t.position_at(10.0) == (100.0, 50.0)
    assert t.radius_at(6.0, PARAMS) == 100.0 + 2.0 * 50.0


# -- first loss -----------------------------------------------------------------------------
def test_crossing_traffic_is_lost_where_the_closed_form_says() -> None:
    path = [(-1000.0, 0.0), (1000.0, 0.0)]
    crossing = track((0.0, -1000.0), (0.0, 20.0))
    e = first_loss(path, 20.0, 0.0, [crossing], PARAMS)
    assert e is not None and e.icao == 1
    # separation sqrt(2) (1000 - 20 t) = 100 + t
    t = (1000.0 * math.sqrt(2.0) - 100.0) / (20.0 * math.sqrt(2.0) + 1.0)
    assert e.time_s == pytest.approx(t, abs=1e-9)
    assert e.own_m == pytest.approx((-1000.0 + 20.0 * t, 0.0))
    assert e.traffic_m == pytest.approx((0.0, -1000.0 + 20.0 * t))
    assert e.separation_m == pytest.approx(e.required_m) == pytest.approx(100.0 + t)


def test_head_on_traffic_is_lost_when_the_gap_closes_at_both_speeds() -> None:
    head_on = track((1000.0, 0.0), (-20.0, 0.0))
    e = first_loss(EAST, 20.0, 0.0, [head_on], PARAMS)
    assert e is not None and e.time_s == pytest.approx(900.0 / 41.0, abs=1e-9)
    assert min_margin_m(EAST, 20.0, 0.0, [head_on], PARAMS) < 0.0


def test_faster_traffic_from_behind_overtakes() -> None:
    behind = track((-500.0, 0.0), (30.0, 0.0))
    e = first_loss(EAST, 10.0, 0.0, [behind], PARAMS)
    # the gap 500 - 20 t closes to 100 + t
    assert e is not None and e.time_s == pytest.approx(400.0 / 21.0, abs=1e-9)
    assert e.traffic_m[0] < e.own_m[0]


def test_parallel_traffic_that_never_closes_is_no_loss() -> None:
    alongside = track((0.0, 300.0), (20.0, 0.0))
    assert first_loss(EAST, 20.0, 0.0, [alongside], PARAMS) is None
    # 300 m apart throughout, the radius grown to 160 m at the horizon
    assert min_margin_m(EAST, 20.0, 0.0, [alongside], PARAMS) == pytest.approx(140.0)


def test_a_path_that_starts_in_conflict_is_lost_at_the_start() -> None:
    near = track((50.0, 0.0), (0.0, 0.0), icao=4)
    far = track((0.0, 2000.0), (0.0, 0.0), icao=5)
    e = first_loss(EAST, 20.0, 7.0, [far, near], PARAMS)
    assert e is not None and (e.icao, e.time_s, e.own_m) == (4, 7.0, (0.0, 0.0))
    assert e.separation_m == pytest.approx(50.0)


def test_the_hold_radius_counts_only_while_holding() -> None:
    path = [(0.0, 0.0), (100.0, 0.0)]            # arrives at 5 s, then holds at (100, 0)
    still = track((100.0, 350.0), (0.0, 0.0))    # radius 100 + t
    assert first_loss(path, 20.0, 0.0, [still], PARAMS) is None
    e = first_loss(path, 20.0, 0.0, [still], PARAMS, stay_radius_m=200.0)
    assert e is not None and e.time_s == pytest.approx(50.0)
    assert e.own_m == pytest.approx((100.0, 0.0)) and e.required_m == pytest.approx(350.0)
    # beside the start, far from the hold: the hold radius does not count on the way
    beside = track((0.0, 250.0), (0.0, 0.0))
    away = [(0.0, 0.0), (1000.0, 0.0)]
    assert first_loss(away, 20.0, 0.0, [beside], PARAMS, stay_radius_m=200.0) is None
    assert first_loss([(0.0, 0.0)], 20.0, 0.0, [beside], PARAMS, stay_radius_m=200.0
                      ) is not None   # holding from the start


def test_a_track_reported_after_the_start_grows_only_from_its_report() -> None:
    params = TrafficParams(100.0, 100.0, 10.0, 60.0, 5.0, 50.0)
    later = track((600.0, 0.0), (0.0, 0.0), time_s=30.0)
    e = first_loss(EAST, 10.0, 0.0, [later], params)
    # 600 - 10 t = 100 until 30 s (at 30 s: 300 > 100), then 100 + 5 (t - 30)
    assert e is not None and e.time_s == pytest.approx(650.0 / 15.0, abs=1e-9)
    # reported at 20 s moving west: back at 0 s it was at 600 m
    moving = track((400.0, 0.0), (-10.0, 0.0), time_s=20.0)
    e = first_loss(EAST, 10.0, 0.0, [moving], PARAMS)
    assert e is not None and e.time_s == pytest.approx(520.0 / 21.0, abs=1e-9)


def test_degenerate_paths_speeds_and_windows() -> None:
    head_on = track((1000.0, 0.0), (-20.0, 0.0))
    e = first_loss(EAST, 20.0, 0.0, [head_on], PARAMS)
    repeated = [(0.0, 0.0), (0.0, 0.0), (1000.0, 0.0), (1000.0, 0.0), (3000.0, 0.0)]
    again = first_loss(repeated, 20.0, 0.0, [head_on], PARAMS)
    assert e is not None and again is not None and again.time_s == pytest.approx(e.time_s)
    # speed 0: it holds at the first point: 1000 - 20 t = 100 + t
    still = first_loss(EAST, 0.0, 0.0, [head_on], PARAMS)
    assert still is not None and still.time_s == pytest.approx(900.0 / 21.0)
    assert still.own_m == (0.0, 0.0)
    # the window: cut before the loss, and a window of one instant
    assert first_loss(EAST, 20.0, 0.0, [head_on], PARAMS, until_s=21.0) is None
    assert first_loss(EAST, 20.0, 0.0, [head_on], PARAMS, until_s=0.0) is None
    assert first_loss(EAST, 20.0, 0.0, [], PARAMS) is None
    assert min_margin_m(EAST, 20.0, 0.0, [], PARAMS) == math.inf
    # legs timed one by one: waiting 10 s at the start, then 3000 m in 150 s
    waited = first_loss([(0.0, 0.0), (0.0, 0.0), (3000.0, 0.0)], 20.0, 0.0, [head_on],
                        PARAMS, leg_durations_s=[10.0, 150.0])
    assert waited is not None and waited.time_s == pytest.approx((900.0 + 200.0) / 41.0)


def test_times_on_a_unix_clock_give_the_same_encounter() -> None:
    epoch = 1.7e9
    crossing = track((0.0, -1000.0), (0.0, 20.0))
    later = track((0.0, -1000.0), (0.0, 20.0), time_s=epoch)
    path = [(-1000.0, 0.0), (1000.0, 0.0)]
    e = first_loss(path, 20.0, 0.0, [crossing], PARAMS)
    e_epoch = first_loss(path, 20.0, epoch, [later], PARAMS)
    assert e is not None and e_epoch is not None
    assert e_epoch.time_s - epoch == pytest.approx(e.time_s, abs=1e-5)
    assert e_epoch.own_m == pytest.approx(e.own_m, abs=1e-3)


def test_of_tracks_lost_at_one_moment_the_first_listed_is_named() -> None:
    left = track((1000.0, 0.0), (-20.0, 0.0), icao=8)
    right = track((1000.0, 0.0), (-20.0, 0.0), icao=3)
    e = first_loss(EAST, 20.0, 0.0, [left, right], PARAMS)
    assert e is not None and e.icao == 8


def test_bad_arguments_are_refused_naming_them() -> None:
    with pytest.raises(ValueError, match="path_m must hold at least one point"):
        first_loss([], 20.0, 0.0, [], PARAMS)
    with pytest.raises(ValueError, match=r"speed_mps must be a finite number >= 0, got -1.0"):
        first_loss(EAST, -1.0, 0.0, [], PARAMS)
    with pytest.raises(ValueError, match=r"until_s must be >= start_s=5.0, got 4.0"):
        min_margin_m(EAST, 1.0, 5.0, [], PARAMS, until_s=4.0)
    with pytest.raises(ValueError, match=r"leg_durations_s\[0\] must be finite"):
        first_loss(EAST, 1.0, 0.0, [], PARAMS, leg_durations_s=[0.0])
    with pytest.raises(ValueError, match=r"one duration per leg \(1\), got 2"):
        first_loss(EAST, 1.0, 0.0, [], PARAMS, leg_durations_s=[1.0, 2.0])


# -- where to step aside to -----------------------------------------------------------------
def assert_rechecked(place: EscapePlace, tracks: list[Track], *, known: EllipseArray,
                     bounds_m: tuple[float, float, float, float] | None, speed_mps: float,
                     stay_radius_m: float, now_s: float = 0.0) -> None:
    """A clear place checked again from scratch: no loss over the horizon on its path and
    hold, legs out of the known obstacles, the hold clear of them and inside the bounds."""
    assert place.clear and place.note.startswith("clear")
    kwargs = {"stay_radius_m": stay_radius_m, "leg_durations_s": place.leg_durations_s}
    assert first_loss(place.path_m, speed_mps, now_s, tracks, PARAMS, **kwargs) is None
    assert place.margin_m == pytest.approx(
        min_margin_m(place.path_m, speed_mps, now_s, tracks, PARAMS, **kwargs))
    assert place.margin_m >= 0.0
    assert place.path_m[-1] == place.center_m
    for p, q in zip(place.path_m, place.path_m[1:], strict=False):
        assert known.first_hit(p, q) < 0
    x, y = place.center_m
    if stay_radius_m:
        assert not circle_enters(known, place.center_m, stay_radius_m)
    elif len(known):
        assert not known.containing(x, y).any()
    if bounds_m is not None:
        assert bounds_m[0] <= x - stay_radius_m and x + stay_radius_m <= bounds_m[2]
        assert bounds_m[1] <= y - stay_radius_m and y + stay_radius_m <= bounds_m[3]


def step_aside(tracks: list[Track], *, known: EllipseArray = NO_KNOWN,
               bounds_m: tuple[float, float, float, float] | None = None,
               stay_radius_m: float = 0.0, speed_mps: float = 10.0,
               goal_m: tuple[float, float] | None = None) -> EscapePlace:
    place = escape_place((0.0, 0.0), (speed_mps, 0.0), 0.0, tracks, PARAMS, known=known,
                         bounds_m=bounds_m, speed_mps=speed_mps, lead_s=2.0,
                         stay_radius_m=stay_radius_m, goal_m=goal_m)
    if place.clear:
        assert_rechecked(place, tracks, known=known, bounds_m=bounds_m, speed_mps=speed_mps,
                         stay_radius_m=stay_radius_m)
        # the lead leg flown at the vehicle's speed: the same check without durations
        assert first_loss(place.path_m, speed_mps, 0.0, tracks, PARAMS,
                          stay_radius_m=stay_radius_m) is None
    return place


HEAD_ON = track((800.0, 0.0), (-20.0, 0.0))


def test_head_on_traffic_steps_aside_off_its_line() -> None:
    place = step_aside([HEAD_ON])
    assert place.path_m[:2] == ((0.0, 0.0), (20.0, 0.0))
    # off the traffic's line by more than the radius it will have grown to when it passes
    assert abs(place.center_m[1]) > PARAMS.protection_m
    assert place.leg_durations_s == (2.0, pytest.approx(math.dist((20.0, 0.0),
                                                                  place.center_m) / 10.0))


def test_crossing_traffic_steps_aside_clear() -> None:
    # from the right, through the point the vehicle reaches when the command lands
    crossing = track((20.0, -600.0), (0.0, 25.0))
    assert first_loss([(0.0, 0.0), (20.0, 0.0)], 10.0, 0.0, [crossing], PARAMS) is not None
    place = step_aside([crossing])
    assert abs(place.center_m[0] - 20.0) > PARAMS.protection_m
    no_traffic = step_aside([])
    assert no_traffic.center_m == (20.0, 0.0) and no_traffic.margin_m == math.inf
    assert no_traffic.note == "clear: where it is after the lead"


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_known_obstacle_on_one_side_sends_it_to_the_other(side: float) -> None:
    wall = EllipseArray([Ellipse(0.0, side * 400.0, 1500.0, 300.0)])
    place = step_aside([HEAD_ON], known=wall)
    assert place.center_m[1] * side < -PARAMS.protection_m


def test_bounds_and_a_goal_choose_the_side() -> None:
    assert step_aside([HEAD_ON], bounds_m=(-3000.0, -50.0, 3000.0, 3000.0)).center_m[1] > 0.0
    assert step_aside([HEAD_ON], goal_m=(0.0, -2000.0)).center_m[1] < 0.0
    assert step_aside([HEAD_ON], goal_m=(0.0, 2000.0)).center_m[1] > 0.0


def test_a_plane_orbits_clear_of_traffic_and_obstacles() -> None:
    wall = EllipseArray([Ellipse(0.0, 700.0, 2000.0, 300.0)])
    place = step_aside([HEAD_ON], known=wall, stay_radius_m=250.0, speed_mps=20.0)
    assert place.clear and place.center_m[1] < 0.0
    assert abs(place.center_m[1]) > PARAMS.protection_m + 250.0


def test_everything_lost_gives_the_least_bad_place_said_so() -> None:
    # traffic of unknown velocity right ahead: its radius grows at 50 m/s, nowhere is clear
    unknown = track((300.0, 0.0), None)
    place = step_aside([unknown])
    assert not place.clear and place.note.startswith("NO clear place")
    kwargs = {"leg_durations_s": place.leg_durations_s}
    assert place.margin_m == pytest.approx(min_margin_m(place.path_m, 10.0, 0.0, [unknown],
                                                        PARAMS, **kwargs))
    assert place.margin_m < 0.0
    # no worse than staying put or any other ring direction tried
    for dx, dy in ((0.0, 0.0), (-400.0, 0.0), (0.0, 800.0), (-800.0, 0.0)):
        c = (20.0 + dx, dy)
        other = min_margin_m([(0.0, 0.0), (20.0, 0.0), c], 10.0, 0.0, [unknown], PARAMS,
                             leg_durations_s=[2.0, math.dist((20.0, 0.0), c) / 10.0])
        assert place.margin_m >= other - 1e-9
    # away from the traffic
    assert place.center_m[0] < 0.0


def test_everything_blocked_gives_where_it_is_after_the_lead_not_clear() -> None:
    blob = EllipseArray([Ellipse(20.0, 0.0, 5000.0, 5000.0)])
    place = step_aside([HEAD_ON], known=blob)
    assert not place.clear and place.center_m == (20.0, 0.0)
    assert "nor one clear of the known obstacles" in place.note
    # the leg flown on meanwhile enters an obstacle: nothing is clear, the least bad given
    ahead_blocked = EllipseArray([Ellipse(10.0, 0.0, 3.0, 3.0)])
    place = step_aside([], known=ahead_blocked)
    assert not place.clear and "the leg flown on meanwhile" in place.note


def test_a_reported_velocity_the_positions_contradict_is_replaced_by_theirs() -> None:
    """Real ArduPilot's simulated ADS-B: an aircraft reported at 0 m/s (VALID_VELOCITY)
    that drifted 6-7 m/s. Its positions decide; a velocity they agree with is kept."""
    params = TrafficParams(300.0, 100.0, 10.0, 60.0, 3.0, 100.0)
    m = TrackMap(params)
    for k in range(7):  # 7 m/s east, reported as standing still
        m.update(TrafficReport(1, float(k), (7.0 * k, 0.0), (0.0, 0.0), 40.0))
    (t,) = m.tracks()
    assert t.velocity_mps == pytest.approx((7.0, 0.0))
    assert t.position_at(16.0) == pytest.approx((112.0, 0.0))
    m2 = TrackMap(params)
    for k in range(7):  # 50 m/s, reported as 52: within the tolerance, the report is used
        m2.update(TrafficReport(2, float(k), (50.0 * k, 0.0), (52.0, 0.0), 40.0))
    (t2,) = m2.tracks()
    assert t2.velocity_mps == (52.0, 0.0) and t2.observed_mps is None


# -- turning traffic ------------------------------------------------------------------------
def turning_reports(icao: int, rate_deg_s: float, *, speed_mps: float = 60.0,
                    hz: float = 2.0, until_s: float = 10.0,
                    course_noise_deg: tuple[float, ...] = (0.0,)) -> list[TrafficReport]:
    """An aircraft turning at ``rate_deg_s`` (positive: left) from heading east at the
    origin, reported exactly (positions on the arc, velocity along it) ``hz`` times a
    second; the course of report k off by ``course_noise_deg[k % len]``."""
    w = math.radians(rate_deg_s)
    out = []
    for k in range(int(until_s * hz) + 1):
        t = k / hz
        if w:
            p = (speed_mps * math.sin(w * t) / w, speed_mps * (1.0 - math.cos(w * t)) / w)
        else:
            p = (speed_mps * t, 0.0)
        th = w * t + math.radians(course_noise_deg[k % len(course_noise_deg)])
        out.append(TrafficReport(icao, t, p, (speed_mps * math.cos(th),
                                              speed_mps * math.sin(th)), 40.0))
    return out


@pytest.mark.parametrize("rate_deg_s", [3.0, -1.5, 8.0])
def test_a_turn_is_measured_from_the_reported_courses(rate_deg_s: float) -> None:
    m = TrackMap(PARAMS)
    for r in turning_reports(1, rate_deg_s):
        m.update(r)
    (t,) = m.tracks()
    assert t.observed_mps is None  # the chords agree with the mean of the velocities
    assert math.degrees(t.turn_rad_s) == pytest.approx(rate_deg_s, rel=1e-9)
    # going on turning: exactly on the arc (10 s more at the same rate)
    w = math.radians(rate_deg_s)
    want = (60.0 * math.sin(w * 20.0) / w, 60.0 * (1.0 - math.cos(w * 20.0)) / w)
    assert t.arc_position_at(20.0) == pytest.approx(want, abs=1e-9)


def test_straight_noisy_and_slow_traffic_flies_straight() -> None:
    # course noise of +-0.8 deg: under the 2 deg floor over the 4 s baseline
    for reports in (turning_reports(1, 0.0), turning_reports(2, 0.0, course_noise_deg=(
            0.8, -0.8, 0.3, -0.5)), turning_reports(3, 5.0, speed_mps=8.0)):
        m = TrackMap(PARAMS)
        for r in reports:
            m.update(r)
        (t,) = m.tracks()
        assert t.turn_rad_s == 0.0
        assert t.arc_position_at(30.0) == t.position_at(30.0)


def test_a_turn_needs_two_seconds_of_reports_and_is_kept_over_a_gap() -> None:
    reports = turning_reports(1, 3.0, until_s=20.0)
    m = TrackMap(PARAMS)
    for r in reports[:4]:  # 0-1.5 s: too short a baseline
        m.update(r)
    assert m.tracks()[0].turn_rad_s == 0.0
    for r in reports[4:20]:  # to 9.5 s
        m.update(r)
    assert math.degrees(m.tracks()[0].turn_rad_s) == pytest.approx(3.0)
    m.update(reports[-1])  # 20 s: 10.5 s after the last report, no baseline
    assert math.degrees(m.tracks()[0].turn_rad_s) == pytest.approx(3.0)
    m.update(TrafficReport(1, 21.0, (0.0, 0.0), None, 40.0))  # velocity not valid
    assert m.tracks()[0].turn_rad_s == 0.0


def test_a_turning_track_is_kept_apart_from_both_on_its_arc_and_rolled_out() -> None:
    """A track two turn radii north of a hovering copter, flying west and turning left at
    4 deg/s: straight on it passes 1.7 km away; turning on, its half circle comes round
    through the copter's place after 45 s. Rolled out now (the straight future) a
    south-west track crosses it; both futures are checked."""
    hover = [(0.0, 0.0)]
    w = math.radians(4.0)
    radius = 60.0 / w
    r = TrafficReport(1, 0.0, (0.0, 2.0 * radius), (-60.0, 0.0), 40.0)
    straight = Track(r, 0.0, 1)
    turning = Track(r, 0.0, 1, turn_rad_s=w)
    assert turning.arc_position_at(45.0) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert first_loss(hover, 0.0, 0.0, [straight], PARAMS) is None
    enc = first_loss(hover, 0.0, 0.0, [turning], PARAMS)
    assert enc is not None and enc.icao == 1 and enc.time_s < 45.0
    # where the arc enters the protection radius grown by 1 m/s (chords: up to 2 x 5 m
    # early)
    on_arc = turning.arc_position_at(enc.time_s)
    assert math.dist(on_arc, (0.0, 0.0)) - (PARAMS.protection_m + enc.time_s) \
        == pytest.approx(5.0, abs=5.0)
    assert math.dist(enc.traffic_m, on_arc) <= 5.0 + 1e-9
    south = Track(TrafficReport(2, 0.0, (600.0, 600.0), (-30.0, -30.0), 40.0), 0.0, 1,
                  turn_rad_s=-w)
    enc = first_loss(hover, 0.0, 0.0, [south], PARAMS)
    assert enc is not None and enc.traffic_m == pytest.approx(
        south.position_at(enc.time_s), abs=1e-6)


def noisy_reports(rate_deg_s: float, seed: int, *, speed_mps: float = 30.0,
                  sigma_mps: float = 0.5, until_s: float = 30.0) -> list[TrafficReport]:
    """As :func:`turning_reports`, the velocities with ``sigma_mps`` of Gaussian noise per
    axis (the simulated flights' ADS-B noise: about a degree of course at 30 m/s)."""
    rng = np.random.default_rng(seed)
    out = []
    for r in turning_reports(1, rate_deg_s, speed_mps=speed_mps, until_s=until_s):
        assert r.velocity_mps is not None
        nx, ny = rng.normal(0.0, sigma_mps, 2)
        out.append(TrafficReport(1, r.time_s, r.position_m, (r.velocity_mps[0] + nx,
                                                              r.velocity_mps[1] + ny), 40.0))
    return out


def test_course_noise_is_rarely_taken_for_a_turn_and_a_real_turn_is_seen_through_it() -> None:
    straight_turns = turning = 0
    late = []
    for seed in range(40):
        m = TrackMap(PARAMS)
        for r in noisy_reports(0.0, seed):
            m.update(r)
            straight_turns += m.tracks()[0].turn_rad_s != 0.0
        m = TrackMap(PARAMS)
        seen_s = math.inf
        for r in noisy_reports(3.0, 1000 + seed):
            m.update(r)
            w = math.degrees(m.tracks()[0].turn_rad_s)
            if r.time_s >= 4.0:  # a full window of the turn
                turning += 1
                assert 2.0 <= w <= 4.0, (seed, r.time_s, w)
            if w and seen_s == math.inf:
                seen_s = r.time_s
        late.append(seen_s)
    # 40 x 61 noisy straight updates: a spurious turn in under 1 % of them
    assert straight_turns < 0.01 * 40 * 61, straight_turns
    assert turning == 40 * 53 and max(late) <= 3.0, late
