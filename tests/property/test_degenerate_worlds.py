"""Property tests over degenerate and hostile worlds (issue 7).

``world_from_mapping`` either returns a :class:`~mission.world.World` or raises
:class:`~mission.errors.InvalidWorldError` naming the field — for any parsed YAML at all.
``plan_and_check`` on any valid world returns a report: OK with a route that an
independent dense check finds clear of every inflated obstacle and inside the bounds, or
NO_PATH / FAILED with a message — never another exception, never a hang (each example runs
under a wall-clock budget enforced by a watchdog alarm).

Worlds: tiny (metres) and huge (1000 km) maps, tiny, huge (larger than the map), thin,
nested, coincident and touching ellipses, start or goal on the map edge or on an inflated
obstacle's boundary, and thousands of obstacles.
"""

from __future__ import annotations

import contextlib
import math
import signal
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mission.errors import InvalidWorldError, MissionError
from mission.geometry import Ellipse
from mission.pipeline import RouteStatus, plan_and_check
from mission.world import World, world_from_mapping
from tests.worlds import dense_check

pytestmark = pytest.mark.timeout(240)

#: Wall-clock budget of one plan_and_check call (a hang is a failure, not a slow test).
BUDGET_S = 20


class Hang(Exception):
    pass


@contextlib.contextmanager
def watchdog(seconds: int) -> Iterator[None]:
    def fire(_signum: int, _frame: object) -> None:
        raise Hang(f"plan_and_check did not return within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


# -- worlds as mappings (what a YAML file parses to) ---------------------------------------
@st.composite
def degenerate_mappings(draw: st.DrawFn, max_obstacles: int = 30) -> dict[str, Any]:
    size = draw(st.sampled_from([5.0, 200.0, 10_000.0, 1_000_000.0]))
    r_safe = draw(st.sampled_from([0.0, size * 1e-3, size * 0.02]))
    obstacles: list[dict[str, Any]] = []
    for _ in range(draw(st.integers(0, max_obstacles))):
        kind = draw(st.sampled_from(["plain", "tiny", "huge", "thin", "nested", "coincident",
                                     "touching"]))
        if kind in ("nested", "coincident", "touching") and obstacles:
            base = obstacles[draw(st.integers(0, len(obstacles) - 1))]
            (cx, cy), a, b, th = base["center"], base["a"], base["b"], base["theta_deg"]
            if kind == "coincident":
                obstacles.append(dict(base))
            elif kind == "nested":
                f = draw(st.floats(0.05, 0.95))
                obstacles.append({"center": [cx, cy], "a": a * f, "b": b * f, "theta_deg": th})
            else:  # same shape, centred on the other's boundary
                t = math.radians(th)
                obstacles.append({"center": [cx + a * math.cos(t), cy + a * math.sin(t)],
                                  "a": a, "b": b, "theta_deg": th})
            continue
        cx = draw(st.floats(0.0, size))
        cy = draw(st.floats(0.0, size))
        a = {"tiny": size * 1e-5, "huge": size * draw(st.floats(0.6, 3.0))}.get(
            kind, size * draw(st.floats(0.005, 0.3)))
        ratio = {"thin": draw(st.floats(1e-4, 0.02)), "tiny": 1.0}.get(
            kind, draw(st.floats(0.1, 1.0)))
        obstacles.append({"center": [cx, cy], "a": a, "b": max(a * ratio, size * 1e-7),
                          "theta_deg": draw(st.floats(0.0, 180.0))})
    where = draw(st.sampled_from(["random", "edge", "corner", "obstacle_boundary"]))

    def point() -> list[float]:
        if where == "edge":
            return [draw(st.sampled_from([0.0, size])), draw(st.floats(0.0, size))]
        if where == "corner":
            return [draw(st.sampled_from([0.0, size])), draw(st.sampled_from([0.0, size]))]
        if where == "obstacle_boundary" and obstacles:
            o = obstacles[draw(st.integers(0, len(obstacles) - 1))]
            e = Ellipse(o["center"][0], o["center"][1], o["a"], o["b"],
                        math.radians(o["theta_deg"])).inflated(r_safe)
            phi = draw(st.floats(0.0, 2 * math.pi))
            c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
            u, v = e.a_m * math.cos(phi), e.b_m * math.sin(phi)
            return [e.cx_m + u * c - v * s, e.cy_m + u * s + v * c]
        return [draw(st.floats(0.0, size)), draw(st.floats(0.0, size))]

    return {"name": "degenerate", "units": "m", "bounds": [0.0, 0.0, size, size],
            "r_safe": r_safe, "start": point(), "goal": point(), "obstacles": obstacles}


def check_report(world: World) -> RouteStatus:
    with watchdog(BUDGET_S):
        report = plan_and_check(world)
    if report.status is RouteStatus.OK:
        route = np.asarray(report.waypoints_m, dtype=float)
        assert route.shape[0] >= 2 and np.all(np.isfinite(route))
        assert np.allclose(route[0], world.start_m) and np.allclose(route[-1], world.goal_m)
        inflated = list(world.inflated())
        if inflated:
            assert dense_check(route, inflated) >= 1.0 - 1e-6
        x0, y0, x1, y1 = world.bounds_m
        tol = 1e-6 * max(x1 - x0, y1 - y0)
        assert np.all(route[:, 0] >= x0 - tol) and np.all(route[:, 0] <= x1 + tol)
        assert np.all(route[:, 1] >= y0 - tol) and np.all(route[:, 1] <= y1 + tol)
        assert report.smoothed is not None and not report.failed
    else:
        assert report.message, report.status
    return report.status


SETTINGS = settings(deadline=None, max_examples=150, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


@SETTINGS
@given(degenerate_mappings())
def test_degenerate_worlds_give_a_verified_route_or_a_clear_error(data: dict[str, Any]) -> None:
    try:
        world = world_from_mapping(data)
    except InvalidWorldError as exc:
        assert exc.field and str(exc).startswith(exc.field)
        return
    check_report(world)


@settings(deadline=None, max_examples=3, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.integers(1000, 3000), st.integers(0, 2**31))
def test_thousands_of_obstacles(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    size = 200_000.0
    c = rng.uniform(0.0, size, (n, 2))
    a = rng.uniform(100.0, 1500.0, n)
    obstacles = [{"center": [float(x), float(y)], "a": float(ai),
                  "b": float(ai * rng.uniform(0.2, 1.0)), "theta_deg": float(rng.uniform(0, 180))}
                 for (x, y), ai in zip(c, a, strict=True)]
    start, goal = [1000.0, 1000.0], [199_000.0, 199_000.0]
    keep = [o for o in obstacles
            if all(Ellipse(o["center"][0], o["center"][1], o["a"] + 100, o["b"] + 100,
                           math.radians(o["theta_deg"])).value(*p) > 1.0 for p in (start, goal))]
    world = world_from_mapping({"bounds": [0, 0, size, size], "r_safe": 50, "start": start,
                                "goal": goal, "obstacles": keep})
    status = check_report(world)
    print(f"\n{len(keep)} obstacles: {status.value}")


# -- hostile mappings -------------------------------------------------------------------------
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
json_like = st.recursive(scalars, lambda kids: st.one_of(
    st.lists(kids, max_size=5), st.dictionaries(st.text(max_size=8), kids, max_size=5)),
    max_leaves=20)


@st.composite
def hostile_mappings(draw: st.DrawFn) -> Any:
    """A valid world with one part replaced by junk, or junk altogether."""
    if draw(st.booleans()):
        return draw(json_like)
    base: dict[str, Any] = {
        "bounds": [0, 0, 1000, 1000], "start": [10, 10], "goal": [990, 990], "r_safe": 5,
        "units": "m", "obstacles": [{"center": [500, 500], "a": 100, "b": 50,
                                     "theta_deg": 10}]}
    key = draw(st.sampled_from(["bounds", "start", "goal", "r_safe", "units", "obstacles",
                                "name", "origin", "unknown_obstacles", "extra"]))
    target = draw(st.sampled_from(["whole", "element", "obstacle_field"]))
    junk = draw(json_like)
    if target == "whole" or key not in base:
        base[key] = junk
    elif target == "element" and isinstance(base[key], list):
        base[key][draw(st.integers(0, len(base[key]) - 1))] = junk
    elif key == "obstacles":
        field = draw(st.sampled_from(["center", "a", "b", "theta_deg", "polygon", "zz"]))
        base["obstacles"][0][field] = junk
    else:
        base[key] = junk
    return base


@settings(deadline=None, max_examples=400, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(hostile_mappings())
def test_hostile_mappings_raise_only_invalid_world_error(data: Any) -> None:
    try:
        world = world_from_mapping(data)
    except InvalidWorldError as exc:
        assert exc.field, exc
        return
    except MissionError as exc:  # pragma: no cover - would be a finding
        pytest.fail(f"{type(exc).__name__} instead of InvalidWorldError: {exc}")
    # accepted: it must be a sane world that the planner can take
    x0, y0, x1, y1 = world.bounds_m
    assert all(math.isfinite(v) for v in world.bounds_m) and x0 < x1 and y0 < y1
    check_report(world)
