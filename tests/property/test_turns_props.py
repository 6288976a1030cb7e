"""Sharp fixed-wing turns (mission.turns.flyable_turns) over random worlds.

Whatever it returns keeps the route's own points in order (a fillet's end standing for the
waypoint it replaces), satisfies eq. (2) sampled every 2 m when the route given did, and
leaves no waypoint whose fly-over turn is a near-reversal or runs into an obstacle, except
those it counts as blocked."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.detg_tg import turn_arc_points
from mission.geometry import Ellipse, EllipseArray
from mission.turns import MAX_FREE_TURN_RAD, MIN_CHECKED_TURN_RAD, flyable_turns

BOUNDS = (0.0, 0.0, 4000.0, 4000.0)
R = 200.0


def _dense(route: np.ndarray, step_m: float = 2.0) -> np.ndarray:
    pts = [route[0]]
    for a, b in itertools.pairwise(route):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step_m))
        pts.extend(a + (b - a) * k / n for k in range(1, n + 1))
    return np.array(pts)


def _fly_over_ok(exact: EllipseArray, w: tuple[float, float], h: float,
                 nxt: tuple[float, float]) -> bool:
    cross = math.cos(h) * (nxt[1] - w[1]) - math.sin(h) * (nxt[0] - w[0])
    arc = turn_arc_points(w, h, nxt, R, cross >= 0.0, step_rad=math.pi / 32)
    if arc is None:
        return False
    track = _dense(np.array([w, *arc, nxt]))
    return not len(exact) or float(exact.values(track).min()) >= 1.0 - 1e-9


@st.composite
def worlds(draw: st.DrawFn) -> tuple[list[Ellipse], list[tuple[float, float]], float | None]:
    n = draw(st.integers(0, 10))
    obstacles = [Ellipse(draw(st.floats(0, 4000)), draw(st.floats(0, 4000)),
                         draw(st.floats(20, 500)), draw(st.floats(20, 500)),
                         draw(st.floats(0, math.pi))) for _ in range(n)]
    k = draw(st.integers(2, 6))
    route = [(draw(st.floats(300, 3700)), draw(st.floats(300, 3700))) for _ in range(k)]
    heading = draw(st.one_of(st.none(), st.floats(-math.pi, math.pi)))
    return obstacles, route, heading


@settings(max_examples=300, deadline=None)
@given(worlds())
def test_flyable_turns_keep_the_route_verified_and_flyable(
        case: tuple[list[Ellipse], list[tuple[float, float]], float | None]) -> None:
    obstacles, route, heading = case
    exact = EllipseArray(obstacles)
    t = flyable_turns(route, obstacles, turn_radius_m=R, heading_rad=heading, bounds_m=BOUNDS)
    out = t.route_m
    assert out.shape[1] == 2 and len(t.source) == len(out)
    kept = [k for k in t.source if k >= 0]
    assert kept == sorted(kept) and kept[0] == 0 and kept[-1] == len(route) - 1
    assert np.allclose(out[0], route[0]) and np.allclose(out[-1], route[-1])
    given_ok = not len(exact) or float(exact.values(_dense(np.array(route))).min()) >= 1.0
    if given_ok:
        # arcs are checked on samples every pi/32; a 2 m sampling of the chords agrees
        assert not len(exact) or float(exact.values(_dense(out)).min()) >= 1.0 - 1e-6
    pts = [(float(x), float(y)) for x, y in out]
    unflyable = 0
    for i in range(0 if heading is not None else 1, len(pts) - 1):
        h = heading if i == 0 and heading is not None else math.atan2(
            pts[i][1] - pts[i - 1][1], pts[i][0] - pts[i - 1][0])
        turn = abs((math.atan2(pts[i + 1][1] - pts[i][1], pts[i + 1][0] - pts[i][0]) - h
                    + math.pi) % (2 * math.pi) - math.pi)
        if turn <= MIN_CHECKED_TURN_RAD + 1e-6 or math.dist(pts[i], pts[i + 1]) <= 0.0:
            continue
        if turn > MAX_FREE_TURN_RAD or not _fly_over_ok(exact, pts[i], h, pts[i + 1]):
            assert t.source[i] >= 0  # a turn left unflyable is one of the route's own
            unflyable += 1
    assert unflyable <= t.blocked
