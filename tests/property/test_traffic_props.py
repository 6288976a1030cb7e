"""The exact separation checks of mission.traffic against brute force: over random paths (1-4
legs, with the hold at the end), speeds, tracks (valid velocity or none, reported before or
after the start) and parameters, ``first_loss`` finds the first moment a dense sampling
(every 0.01 s) sees separation lost, and ``min_margin_m`` is the sampled minimum of
separation - required (never above it, and within what the sampling step can miss). And
over random traffic and obstacles, an escape place said to be clear is clear when checked
again from scratch."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from mission.geometry import Ellipse, EllipseArray
from mission.loiter import circle_enters
from mission.traffic import (
    Encounter,
    Track,
    TrafficParams,
    TrafficReport,
    escape_place,
    first_loss,
    min_margin_m,
)

DT_S = 0.01
#: how far below the required separation a sample must be to count as a loss (a touching
#: approach is no loss, and the samples' rounding must not make one)
TOL_M = 1e-6

coord = st.floats(-800.0, 800.0, allow_nan=False)


@st.composite
def cases(draw: st.DrawFn) -> dict:  # type: ignore[type-arg]
    params = TrafficParams(protection_m=draw(st.floats(10.0, 200.0)), band_m=100.0,
                           stale_s=10.0, horizon_s=draw(st.floats(1.0, 40.0)),
                           speed_sigma_mps=draw(st.floats(0.01, 5.0)),
                           max_speed_mps=draw(st.floats(1.0, 60.0)))
    start = draw(st.floats(-100.0, 100.0))
    path = [(draw(coord), draw(coord)) for _ in range(draw(st.integers(1, 5)))]
    if draw(st.booleans()) and len(path) > 2:
        path[2] = path[1]  # a leg of length zero
    speed = draw(st.one_of(st.just(0.0), st.floats(1.0, 60.0)))
    tracks = []
    for icao in range(draw(st.integers(1, 4))):
        vel = draw(st.one_of(st.none(), st.tuples(st.floats(-60.0, 60.0),
                                                  st.floats(-60.0, 60.0))))
        report = TrafficReport(icao, start + draw(st.floats(-20.0, 20.0)),
                               (draw(coord), draw(coord)), vel, None)
        tracks.append(Track(report, report.time_s, 1))
    stay = draw(st.one_of(st.just(0.0), st.floats(0.0, 150.0)))
    until = draw(st.one_of(st.none(), st.floats(0.0, 40.0).map(lambda d: start + d)))
    return {"params": params, "start": start, "path": path, "speed": speed,
            "tracks": tracks, "stay": stay, "until": until}


def own_and_extra(path: list[tuple[float, float]], speed: float, start: float, stay: float,
                  t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the vehicle is at each time (shape (n, 2)) and what the hold adds to the
    required separation there, written again from the docstring (not from the module)."""
    pts = np.asarray(path, dtype=float)
    if speed == 0.0 or len(pts) == 1:
        return np.repeat(pts[:1], len(t), axis=0), np.full(len(t), stay)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    s = (t - start) * speed  # distance flown
    x = np.interp(s, cum, pts[:, 0])
    y = np.interp(s, cum, pts[:, 1])
    return np.column_stack((x, y)), np.where(s >= cum[-1], stay, 0.0)


def futures_gap(case: dict, t: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """separation - required at each time for each track and each of its two futures
    (straight on, or turning on at its ``turn_rad_s`` from the report: the arc written
    again from the rotation of the velocity; a straight track's second is its first),
    shape (n, 2 K), the two of track k in columns 2k and 2k + 1."""
    own, extra = own_and_extra(case["path"], case["speed"], case["start"], case["stay"], t)
    out = []
    for tr in case["tracks"]:
        r = tr.report
        vx, vy = r.velocity_mps or (0.0, 0.0)
        dt = t - r.time_s
        grow = case["params"].speed_sigma_mps if r.velocity_mps else case["params"].max_speed_mps
        required = case["params"].protection_m + grow * np.maximum(0.0, dt) + extra
        futures = [(r.position_m[0] + vx * dt, r.position_m[1] + vy * dt)]
        w = tr.turn_rad_s
        if w and r.velocity_mps:
            # x(t) = x0 + int_0^dt R(w s) v ds, R the rotation by w s
            sx, cx = np.sin(w * dt) / w, (1.0 - np.cos(w * dt)) / w
            futures.append((r.position_m[0] + vx * sx - vy * cx,
                            r.position_m[1] + vy * sx + vx * cx))
        else:
            futures.append(futures[0])
        for tx, ty in futures:
            out.append(np.hypot(own[:, 0] - tx, own[:, 1] - ty) - required)
    return np.column_stack(out)


def gap(case: dict, t: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """separation - required at each time, for each track (straight on), shape (n, K)."""
    return futures_gap(case, t)[:, ::2]


def sampled_first_loss(case: dict, gap_of: Callable[[dict, np.ndarray], np.ndarray]  # type: ignore[type-arg]
                       ) -> tuple[np.ndarray, np.ndarray, Encounter | None]:
    """The case sampled every ``DT_S`` over its window, ``gap_of`` at those times, and
    first_loss of it, which must find a loss no later than the first sample that loses
    separation."""
    start = case["start"]
    until = start + case["params"].horizon_s if case["until"] is None else case["until"]
    t = np.append(np.arange(start, until, DT_S), until)
    g = gap_of(case, t)
    enc = first_loss(case["path"], case["speed"], start, case["tracks"], case["params"],
                     stay_radius_m=case["stay"], until_s=case["until"])
    lost = np.nonzero((g < -TOL_M).any(axis=1))[0]
    if len(lost):
        t_b = float(t[lost[0]])
        assert enc is not None, f"sampling loses separation at {t_b}"
        assert enc.time_s <= t_b + DT_S
    return t, g, enc


#: 300 examples (2 s), or the profile's when it asks for more (``thorough``: 3000)
@settings(max_examples=max(300, settings.default.max_examples), deadline=None)
@given(cases())
def test_first_loss_and_min_margin_agree_with_dense_sampling(case: dict) -> None:  # type: ignore[type-arg]
    start = case["start"]
    until = start + case["params"].horizon_s if case["until"] is None else case["until"]
    t, g, enc = sampled_first_loss(case, gap)
    kwargs = {"stay_radius_m": case["stay"], "until_s": case["until"]}
    if enc is None:
        event("clear")
    else:
        _own, holding = own_and_extra(case["path"], case["speed"], start, 1.0,
                                      np.array([enc.time_s]))
        event("lost at the start" if enc.time_s == start else
              "lost while holding" if holding[0] else "lost on a leg")
        report_s = next(tr.report.time_s for tr in case["tracks"] if tr.report.icao == enc.icao)
        if report_s > start:
            event("lost to a track reported after the start")
        assert start <= enc.time_s <= until
        # nothing lost before it, and lost right after it (a touching dip allowed TOL_M)
        assert not (g[t < enc.time_s - DT_S] < -TOL_M).any()
        after = np.linspace(enc.time_s, min(enc.time_s + DT_S, until), 101)[1:]
        if len(after) and enc.time_s < until:
            assert gap(case, after).min() < TOL_M
        else:
            assert gap(case, np.array([enc.time_s])).min() < TOL_M
        assert enc.separation_m <= enc.required_m + 1e-6
        assert math.isclose(enc.separation_m, math.dist(enc.own_m, enc.traffic_m),
                            abs_tol=1e-6)
    margin = min_margin_m(case["path"], case["speed"], start, case["tracks"], case["params"],
                          **kwargs)
    # exact: never above a sample, and no lower than the samples minus what a step can hide
    # (relative speed up to 60 + 60 m/s, and the radius growing at up to 60 m/s)
    sampled = float(g.min())
    assert margin <= sampled + 1e-6
    assert margin >= sampled - 180.0 * DT_S - 1e-6
    assert (margin < 0.0) == (enc is not None) or abs(margin) < 1e-6


@st.composite
def escapes(draw: st.DrawFn) -> dict:  # type: ignore[type-arg]
    params = TrafficParams(protection_m=draw(st.floats(30.0, 200.0)), band_m=100.0,
                           stale_s=10.0, horizon_s=draw(st.floats(5.0, 60.0)),
                           speed_sigma_mps=draw(st.floats(0.01, 3.0)),
                           max_speed_mps=draw(st.floats(5.0, 40.0)))
    tracks = []
    for icao in range(draw(st.integers(0, 5))):
        vel = draw(st.one_of(st.none(), st.tuples(st.floats(-50.0, 50.0),
                                                  st.floats(-50.0, 50.0))))
        report = TrafficReport(icao, draw(st.floats(-5.0, 2.0)),
                               (draw(st.floats(-1500.0, 1500.0)),
                                draw(st.floats(-1500.0, 1500.0))), vel, None)
        tracks.append(Track(report, report.time_s, 1))
    known = [Ellipse(draw(st.floats(-1500.0, 1500.0)), draw(st.floats(-1500.0, 1500.0)),
                     draw(st.floats(20.0, 400.0)), draw(st.floats(20.0, 400.0)),
                     draw(st.floats(0.0, math.pi))) for _ in range(draw(st.integers(0, 6)))]
    plane = draw(st.booleans())
    speed = draw(st.floats(15.0, 30.0)) if plane else draw(st.floats(1.0, 15.0))
    heading = draw(st.floats(-math.pi, math.pi))
    return {"params": params, "tracks": tracks, "known": EllipseArray(known),
            "stay": draw(st.floats(80.0, 300.0)) if plane else 0.0, "speed": speed,
            "velocity": (speed * math.cos(heading), speed * math.sin(heading)),
            "bounds": draw(st.one_of(st.none(), st.just((-1000.0, -1000.0, 1000.0, 1000.0)))),
            "goal": draw(st.one_of(st.none(), st.tuples(st.floats(-2000.0, 2000.0),
                                                        st.floats(-2000.0, 2000.0))))}


@settings(max_examples=max(200, settings.default.max_examples), deadline=None)
@given(escapes())
def test_an_escape_place_said_clear_is_clear_and_otherwise_no_better_one_was_clear(
        case: dict) -> None:  # type: ignore[type-arg]
    params, tracks, known, stay = case["params"], case["tracks"], case["known"], case["stay"]
    place = escape_place((0.0, 0.0), case["velocity"], 0.0, tracks, params, known=known,
                         bounds_m=case["bounds"], speed_mps=case["speed"], lead_s=2.0,
                         stay_radius_m=stay, goal_m=case["goal"])
    kwargs = {"stay_radius_m": stay, "leg_durations_s": place.leg_durations_s}
    assert place.path_m[0] == (0.0, 0.0) and place.path_m[-1] == place.center_m
    assert place.margin_m == pytest.approx(min_margin_m(place.path_m, case["speed"], 0.0,
                                                        tracks, params, **kwargs), abs=1e-6)
    lost = first_loss(place.path_m, case["speed"], 0.0, tracks, params, **kwargs)
    legs_clear = all(known.first_hit(p, q) < 0
                     for p, q in zip(place.path_m, place.path_m[1:], strict=False))
    x, y = place.center_m
    if stay:
        hold_clear = not circle_enters(known, place.center_m, stay)
    else:
        hold_clear = not (len(known) and known.containing(x, y).any())
    b = case["bounds"]
    inside = b is None or (b[0] <= x - stay and x + stay <= b[2] and b[1] <= y - stay
                           and y + stay <= b[3])
    event("clear" if place.clear else "not clear")
    if place.clear:
        assert lost is None and legs_clear and hold_clear and inside
        assert place.margin_m >= -1e-9
    else:
        assert place.note.startswith("NO clear place")
        # the place after the lead is a candidate: had it been clear, it would be chosen
        ahead = place.path_m[1]
        stays = first_loss([(0.0, 0.0), ahead, ahead], case["speed"], 0.0, tracks, params,
                           stay_radius_m=stay, leg_durations_s=[2.0, 0.0])
        ahead_clear = (known.first_hit((0.0, 0.0), ahead) < 0 and not (
            circle_enters(known, ahead, stay) if stay else
            len(known) and known.containing(*ahead).any()))
        ahead_inside = b is None or (b[0] <= ahead[0] - stay and ahead[0] + stay <= b[2]
                                     and b[1] <= ahead[1] - stay and ahead[1] + stay <= b[3])
        assert stays is not None or not ahead_clear or not ahead_inside


#: what a turning track's chords may add to the required separation (mission.traffic's
#: sagitta bound)
CHORD_PAD_M = 10.0


@st.composite
def turning_cases(draw: st.DrawFn) -> dict:  # type: ignore[type-arg]
    case = draw(cases())
    tracks = []
    for tr in case["tracks"]:
        turn = draw(st.one_of(st.just(0.0), st.floats(-0.17, 0.17).filter(
            lambda w: abs(w) > 1e-3)))
        tracks.append(Track(tr.report, tr.first_s, 1, turn_rad_s=turn))
    return {**case, "tracks": tracks}


@settings(max_examples=max(300, settings.default.max_examples), deadline=None)
@given(turning_cases())
def test_a_turning_track_is_kept_apart_from_both_on_its_arc_and_straight_on(
        case: dict) -> None:  # type: ignore[type-arg]
    """A turning track may go on turning or roll out at once: first_loss finds the first
    moment dense sampling sees either future lose separation, and is early by no more
    than its chords' pad; min_margin_m lies between the sampled minimum and that less the
    pad."""
    start = case["start"]
    until = start + case["params"].horizon_s if case["until"] is None else case["until"]
    _t, g, enc = sampled_first_loss(case, futures_gap)
    kwargs = {"stay_radius_m": case["stay"], "until_s": case["until"]}
    if enc is not None:
        event("lost")
        assert start <= enc.time_s <= until
        assert futures_gap(case, np.array([enc.time_s])).min() < CHORD_PAD_M + 1e-6
        assert enc.separation_m <= enc.required_m + 1e-6
    margin = min_margin_m(case["path"], case["speed"], start, case["tracks"], case["params"],
                          **kwargs)
    sampled = float(g.min())
    assert margin <= sampled + 1e-6
    assert margin >= sampled - CHORD_PAD_M - 180.0 * DT_S - 1e-6
