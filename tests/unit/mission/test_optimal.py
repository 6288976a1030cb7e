"""The complete planner against closed forms and a brute-force visibility graph."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

from mission.geometry import Ellipse, EllipseArray
from mission.optimal import plan, shortest_path
from tests.worlds import dense_check, random_ellipses


def test_single_circle_matches_the_closed_form() -> None:
    r_m, d_m = 1000.0, 5000.0
    found = shortest_path((0.0, 0.0), (2 * d_m, 0.0), [Ellipse(d_m, 0.0, r_m, r_m)])
    assert found is not None
    tangent = math.sqrt(d_m**2 - r_m**2)
    arc = r_m * 2 * (math.pi / 2 - math.acos(r_m / d_m))
    exact = 2 * tangent + arc
    assert found.arc_length_m == pytest.approx(exact, rel=1e-6)
    poly = float(np.hypot(*np.diff(found.polyline_m, axis=0).T).sum())
    assert exact <= poly <= exact * 1.001


def _brute_force_length(start: tuple[float, float], goal: tuple[float, float],
                        obstacles: list[Ellipse], n: int = 200) -> float:
    """Shortest path over the vertices of circumscribed n-gons (an upper bound that
    converges to the optimum as n grows)."""
    scale = 1.0 / math.cos(math.pi / n) * (1 + 1e-9)
    pts = [np.array([start, goal])]
    for e in obstacles:
        pts.append(Ellipse(e.cx_m, e.cy_m, e.a_m * scale, e.b_m * scale,
                           e.theta_rad).boundary(n))
    xy = np.vstack(pts)
    arr = EllipseArray(obstacles)
    inside = (arr.values(xy) < 1.0).any(axis=1)
    keep = np.flatnonzero(~inside)
    xy = xy[keep]
    iu, ju = np.triu_indices(len(xy), k=1)
    free = ~arr.segments_hit_any(xy[iu], xy[ju])
    w = np.hypot(*(xy[ju[free]] - xy[iu[free]]).T)
    graph = np.zeros((len(xy), len(xy)))
    graph[iu[free], ju[free]] = w
    dist = dijkstra(graph, directed=False, indices=0)
    return float(dist[1])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_matches_a_brute_force_visibility_graph(seed: int) -> None:
    start, goal = (1e3, 1e3), (29e3, 29e3)
    obs = random_ellipses(seed, 8, size_m=30e3, a_max_m=5e3, keep_free=(start, goal))
    found = shortest_path(start, goal, obs)
    assert found is not None
    brute = _brute_force_length(start, goal, obs)
    # The brute force is a valid path, so never shorter than the optimum; with 200-gons
    # it is within a few 1e-4 of it.
    assert found.arc_length_m <= brute * (1 + 1e-7)
    assert brute <= found.arc_length_m * 1.001
    poly = float(np.hypot(*np.diff(found.polyline_m, axis=0).T).sum())
    assert poly <= found.arc_length_m * 1.001
    assert dense_check(found.polyline_m, obs) >= 1.0


def test_plan_result_is_verified() -> None:
    start, goal = (2e3, 2e3), (98e3, 98e3)
    obs = random_ellipses(5, 100, keep_free=(start, goal))
    r = plan(start, goal, obs, bounds_m=(0.0, 0.0, 100e3, 100e3))
    assert r.ok
    assert EllipseArray(obs).polyline_min_value(r.waypoints_m) >= 1.0
    assert "arc-exact optimum" in r.message


def test_bounds_are_respected() -> None:
    # The short way round is outside the bounds.
    obs = [Ellipse(0.0, 200.0, 1000.0, 300.0)]  # spans y in [-100, 500]
    r = plan((-2000.0, 0.0), (2000.0, 0.0), obs, bounds_m=(-3000.0, -50.0, 3000.0, 3000.0))
    assert r.ok
    assert r.waypoints_m[:, 1].min() >= -50.0
    assert r.waypoints_m[:, 1].max() > 500.0


def test_polyline_takes_the_arc_dijkstra_chose() -> None:
    # One ellipse with only two used nodes: both arcs join them; the short one is used.
    obs = [Ellipse(72572.0, 61877.0, 11155.0, 2870.0, math.pi / 2)]
    found = shortest_path((10338.0, 8343.0), (93805.0, 94739.0), obs,
                          bounds_m=(0.0, 0.0, 100e3, 100e3))
    assert found is not None
    poly = float(np.hypot(*np.diff(found.polyline_m, axis=0).T).sum())
    assert found.arc_length_m <= poly <= found.arc_length_m * 1.001


def test_finds_common_tangents_whose_directions_lie_within_one_grid_cell() -> None:
    # A thin ellipse sticking out of a large one: the two outer common tangents differ by
    # 2.4 degrees, less than the bracketing grid's 5 (found by Hypothesis).
    obs = [Ellipse(5121.0, 4766.0, 1763.0, 1212.0625, 0.0),
           Ellipse(4026.0, 5166.0, 469.0, 7.328125, 2.0)]
    start, goal = (200.0, 200.0), (9800.0, 9800.0)
    found = shortest_path(start, goal, obs, bounds_m=(0.0, 0.0, 1e4, 1e4))
    assert found is not None
    # SETG-TG's verified route past the tip is 13819.7 m; the optimum is below it.
    assert found.arc_length_m < 13819.0
    assert dense_check(found.polyline_m, obs) >= 1.0


def _wall(p: tuple[float, float], q: tuple[float, float]) -> list[Ellipse]:
    """A wall of identical, collinear, overlapping ellipses from p to q (km)."""
    n = math.ceil(math.dist(p, q) / 4.2)
    step = math.dist(p, q) / n
    ux, uy = (q[0] - p[0]) / math.dist(p, q), (q[1] - p[1]) / math.dist(p, q)
    th = math.atan2(uy, ux)
    return [Ellipse((p[0] + (i + 0.5) * step * ux) * 1e3, (p[1] + (i + 0.5) * step * uy) * 1e3,
                    (0.75 * step + 0.5) * 1e3, 1.5e3, th) for i in range(n)]


def test_runs_along_a_wall_of_identical_collinear_ellipses() -> None:
    # Their common tangent touches every ellipse of the row at a grid direction exactly;
    # a root on the bracket's end was once lost (found by the benchmark's U-trap).
    obs = _wall((12, 65), (30, 65)) + _wall((30, 35), (30, 65)) + _wall((12, 35), (30, 35))
    start, goal = (5e3, 50e3), (40e3, 66e3)
    found = shortest_path(start, goal, obs)
    assert found is not None
    brute = _brute_force_length(start, goal, obs, n=96)
    assert found.arc_length_m <= brute * (1 + 1e-7)
    assert brute <= found.arc_length_m * 1.002
