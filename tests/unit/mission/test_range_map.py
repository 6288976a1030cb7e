"""Obstacles fitted to range returns (mission.range_map, issue 16.3): every return inside the
fit of its obstacle by eq. (2), whole outlines covered once seen all round, clusters kept
apart or merged by the link rule, and memory bounded by the surface seen."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.geometry import Ellipse
from mission.range_map import RangeMapConfig, RangeObstacleMap, RangeScan
from tests.range_rays import ray_ranges

SECTOR = math.radians(5.0)
BEARINGS = np.arange(72) * SECTOR


def scan(obstacles: list[Ellipse], origin: tuple[float, float], *, reach_m: float = 300.0,
         noise_m: float = 0.0, rng: np.random.Generator | None = None) -> RangeScan:
    r = ray_ranges(obstacles, origin, BEARINGS, reach_m)
    if noise_m and rng is not None:
        r = r + rng.normal(0.0, noise_m, len(r))
    return RangeScan(origin, BEARINGS, r, SECTOR)


def latest(reported: list) -> dict[str, Ellipse]:
    """The last version of each obstacle (label ``range[k]`` or ``range[k].v``)."""
    out: dict[str, Ellipse] = {}
    for o in reported:
        out[o.label.split(".")[0]] = o.real
    return out


def inside_any(fits: list[Ellipse], pts: np.ndarray) -> np.ndarray:
    return np.array([any(e.value(float(x), float(y)) <= 1.0 for e in fits) for x, y in pts])


@settings(max_examples=40, deadline=None)
@given(cx=st.floats(60.0, 200.0), cy=st.floats(-100.0, 100.0), a=st.floats(10.0, 60.0),
       ratio=st.floats(0.3, 1.0), theta=st.floats(0.0, math.pi), seed=st.integers(0, 2**16))
def test_every_return_lies_inside_the_latest_fit_of_its_obstacle(
        cx: float, cy: float, a: float, ratio: float, theta: float, seed: int) -> None:
    """Returns with noise under the pad, from a pass along the obstacle: each one inside
    (eq. 2 <= 1) the last ellipse reported, and every report's inflated outline is the real
    one plus r_safe."""
    truth = Ellipse(cx, cy, a, a * ratio, theta)
    rng = np.random.default_rng(seed)
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, pad_m=5.0))
    reported, returns = [], []
    for x in np.arange(-200.0, 400.0, 5.0):
        origin = (float(x), -180.0)
        if truth.value(*origin) <= 1.0:
            continue
        s = scan([truth], origin, noise_m=1.0, rng=rng)
        returns.append(s.points_m()[0])
        reported += rmap.add(s)
    pts = np.vstack(returns)
    if len(pts) == 0:
        assert reported == []
        return
    fits = list(latest(reported).values())
    assert inside_any(fits, pts).all()
    for o in reported:
        assert o.inflated == o.real.inflated(10.0)


def test_an_obstacle_seen_all_round_is_covered_whole_by_its_fit() -> None:
    """Flying a circle round an ellipse: one obstacle, and its whole real outline inside the
    last fit (no bulge between rays escapes the pad)."""
    truth = Ellipse(0.0, 0.0, 40.0, 25.0, 0.4)
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, pad_m=5.0))
    reported = []
    for phi in np.linspace(0.0, 2 * math.pi, 120, endpoint=False):
        reported += rmap.add(scan([truth], (120.0 * math.cos(phi), 120.0 * math.sin(phi))))
    fits = latest(reported)
    assert list(fits) == ["range[0]"]
    assert inside_any([fits["range[0]"]], truth.boundary(360)).all()
    # and not much more: the fit adds about the pad round the outline
    fit = fits["range[0]"]
    assert fit.a_m < truth.a_m + 10.0 and fit.b_m < truth.b_m + 10.0


def one_return(origin: tuple[float, float], to: tuple[float, float]) -> RangeScan:
    """A sweep with a single return, at the point ``to``."""
    bearing = math.atan2(to[1] - origin[1], to[0] - origin[0])
    return RangeScan(origin, np.array([bearing]), np.array([math.dist(origin, to)]), SECTOR)


def test_obstacles_apart_stay_apart_and_a_return_between_merges_them() -> None:
    """Two ellipses 100 m apart: two obstacles. Returns 16 m apart (over the 10 m link
    radius at short range): two obstacles, until a return 8 m from each joins them into
    one, reported under a new label."""
    apart = [Ellipse(100.0, 60.0, 20.0, 20.0), Ellipse(100.0, -60.0, 20.0, 20.0)]
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0))
    got = rmap.add(scan(apart, (0.0, 0.0)))
    assert sorted(o.label for o in got) == ["range[0]", "range[1]"]
    assert rmap.obstacle_count == 2
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, min_gap_m=10.0))
    rmap.add(one_return((0.0, 0.0), (50.0, 0.0)))
    rmap.add(one_return((0.0, 0.0), (50.0, 16.0)))
    assert rmap.obstacle_count == 2
    (merged,) = rmap.add(one_return((0.0, 0.0), (50.0, 8.0)))
    assert merged.label == "range[2]" and rmap.obstacle_count == 1
    assert all(merged.real.value(50.0, y) < 1.0 for y in (0.0, 8.0, 16.0))


def test_a_surface_seen_at_a_grazing_angle_is_one_obstacle() -> None:
    """A thin wall seen at 25 degrees spreads adjacent returns about 20 m apart at 100 m,
    wider than the 13 m link radius there: still one obstacle (the adaptive breakpoint),
    not fits with false gaps between them."""
    wall = Ellipse(100.0, 0.0, 60.0, 2.0, math.radians(25.0))
    s = scan([wall], (0.0, 0.0), reach_m=400.0)
    pts, _r = s.points_m()
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).max() > 15.0
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0))
    got = rmap.add(s)
    assert len(got) == 1 and rmap.obstacle_count == 1
    without = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, incidence_deg=90.0))
    assert len(without.add(s)) > 1  # the range x sector rule alone splits it


def test_a_cluster_grown_by_a_new_view_is_reported_again_under_a_new_version() -> None:
    truth = Ellipse(100.0, 0.0, 60.0, 20.0, math.pi / 2)
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0))
    first = rmap.add(scan([truth], (0.0, -150.0), reach_m=160.0))
    assert [o.label for o in first] == ["range[0]"]
    again = rmap.add(scan([truth], (0.0, -150.0), reach_m=160.0))
    assert again == ()  # nothing new: no report
    grown = rmap.add(scan([truth], (0.0, 100.0), reach_m=160.0))
    assert [o.label for o in grown] == ["range[0].2"]
    assert grown[0].real.b_m * grown[0].real.a_m > first[0].real.a_m * first[0].real.b_m


def test_repeated_sweeps_do_not_grow_memory() -> None:
    truth = Ellipse(100.0, 0.0, 30.0, 30.0)
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, cell_m=2.0))
    rng = np.random.default_rng(1)
    rmap.add(scan([truth], (0.0, 0.0)))
    held = rmap.point_count
    for _ in range(200):
        rmap.add(scan([truth], (0.0, 0.0), noise_m=0.3, rng=rng))
    assert rmap.point_count <= 3 * held  # noise adds a few cells, not 200 sweeps' worth


def test_a_sweep_without_returns_reports_nothing() -> None:
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0))
    assert rmap.add(RangeScan((0.0, 0.0), BEARINGS, np.full(72, np.nan), SECTOR)) == ()
    assert rmap.obstacle_count == 0


def test_a_single_return_still_gives_an_ellipse_round_its_pad() -> None:
    ranges = np.full(72, np.nan)
    ranges[0] = 50.0
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, pad_m=5.0))
    (o,) = rmap.add(RangeScan((0.0, 0.0), BEARINGS, ranges, SECTOR))
    assert o.real.value(50.0, 0.0) < 1.0
    assert 5.0 <= o.real.a_m < 5.5 and 5.0 <= o.real.b_m < 5.5


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"r_safe_m": -1.0}, "r_safe_m"), ({"r_safe_m": 1.0, "pad_m": 0.0}, "pad_m"),
    ({"r_safe_m": 1.0, "min_gap_m": math.nan}, "min_gap_m")])
def test_a_bad_setting_names_its_field(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        RangeMapConfig(**kwargs)


def test_a_scan_of_mismatched_arrays_is_refused() -> None:
    with pytest.raises(ValueError, match="bearings_rad and ranges_m"):
        RangeScan((0.0, 0.0), BEARINGS, np.zeros(3), SECTOR)


def test_returns_of_a_known_obstacle_are_explained_by_it_and_build_nothing() -> None:
    """A pop-up world's known obstacles are known exactly: their returns (noise under the
    pad) make no fit; an unknown obstacle beside one still does."""
    known = Ellipse(100.0, 0.0, 30.0, 20.0, 0.3)
    unknown = Ellipse(100.0, 90.0, 20.0, 20.0)
    rng = np.random.default_rng(3)
    rmap = RangeObstacleMap(RangeMapConfig(r_safe_m=10.0, pad_m=5.0), known=[known])
    got = []
    for x in np.arange(-100.0, 60.0, 10.0):
        got += rmap.add(scan([known, unknown], (float(x), -30.0), noise_m=1.0, rng=rng))
    assert rmap.explained > 0
    fits = latest(got)
    assert len(fits) == 1
    (fit,) = fits.values()
    assert fit.value(*unknown.center) < 1.0 and fit.value(*known.center) > 1.0
