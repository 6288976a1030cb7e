"""RRT in rolling windows (RRTRW): RRT re-grown in a sensor-sized window as the UAV flies.

For unknown worlds. At each window the UAV senses every obstacle whose real outline is
within ``sensor_range_m`` (R) of its position (the rule of :mod:`mission.sensing`, which
DETG-TG uses too; ``r_safe_m`` deflates the inflated ellipses to their real outline) and
keeps it in memory. The window's sub-goal is the goal when it lies within R, otherwise the point
at ``0.9 R`` toward the goal, turned by the smallest multiple of 10 deg that puts it
outside every known obstacle and inside the bounds. An RRT (:func:`bench.baselines.rrt.grow_tree`,
``samples_per_window`` samples in the window disc, ``step_m``, ``goal_bias``) is grown to the
sub-goal over the known obstacles; the branch to the sub-goal (or to the node closest to
it) is flown for at most ``leg_m``, then the UAV senses again. Since ``leg_m`` +
``r_safe_m`` < R, anything a leg could hit has been sensed before it is flown. It fails
after ``max_windows`` windows or ``max_stalls`` windows in a row without progress. The
flown polyline is the route, verified against all obstacles (known and unknown). The
message starts with ``plan_ms_total=``: the time spent growing trees (sensing excluded).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bench.baselines._common import Bounds, drop_collinear, finish, no_path
from bench.baselines.rrt import branch, grow_tree
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.result import PlanResult
from mission.sensing import distance_to_ellipses

__all__ = ["RRTRWParams", "plan", "sensed", "sensing_array", "truncate"]


@dataclass(frozen=True, slots=True)
class RRTRWParams:
    """RRTRW parameters (metres): sensing range, the obstacles' r_safe (sensing measures to
    the real outline), leg flown per window, RRT settings."""

    sensor_range_m: float = 10_000.0
    r_safe_m: float = 0.0
    leg_m: float = 3000.0
    step_m: float = 1000.0
    goal_bias: float = 0.1
    samples_per_window: int = 800
    max_windows: int = 600
    max_stalls: int = 8
    seed: int = 0


def sensing_array(obstacles: Sequence[Ellipse], r_safe_m: float = 0.0) -> EllipseArray:
    """The real outlines of inflated ``obstacles`` (deflated by ``r_safe_m``), for sensing."""
    return EllipseArray([Ellipse(e.cx_m, e.cy_m, max(e.a_m - r_safe_m, 1e-9),
                                 max(e.b_m - r_safe_m, 1e-9), e.theta_rad) for e in obstacles])


def sensed(real: EllipseArray, p: Point, range_m: float) -> NDArray[np.bool_]:
    """Mask of the obstacles whose real outline is within ``range_m`` of ``p``.

    The sensing rule of :mod:`mission.sensing` (the one DETG-TG runs on), exact distance.
    """
    if not len(real):
        return np.zeros(0, dtype=bool)
    return np.asarray(distance_to_ellipses(real, p) <= range_m)


def truncate(route: FloatArray, length_m: float) -> FloatArray:
    """The first ``length_m`` of a polyline, shape (m, 2)."""
    pts = np.asarray(route, dtype=float)
    out = [pts[0]]
    left = length_m
    for a, b in itertools.pairwise(pts):
        seg = float(np.hypot(*(b - a)))
        if seg >= left:
            out.append(a + (b - a) * (left / seg) if seg > 0 else b)
            return np.array(out)
        out.append(b)
        left -= seg
    return np.array(out)


def _subgoal(known: EllipseArray, p: Point, goal: Point, r: float, bounds_m: Bounds) -> Point:
    if math.dist(p, goal) <= r:
        return goal
    base = math.atan2(goal[1] - p[1], goal[0] - p[0])
    for k in range(37):
        for sign in (1, -1):
            a = base + sign * math.radians(10.0 * k)
            q = (p[0] + 0.9 * r * math.cos(a), p[1] + 0.9 * r * math.sin(a))
            if not (bounds_m[0] <= q[0] <= bounds_m[2] and bounds_m[1] <= q[1] <= bounds_m[3]):
                continue
            if not len(known) or not known.containing(*q).any():
                return q
    return goal


def plan(start_m: Point, goal_m: Point, known: Sequence[Ellipse],
         unknown: Sequence[Ellipse] = (), *, bounds_m: Bounds,
         params: RRTRWParams | None = None) -> PlanResult:
    """Fly RRTRW from start to goal; ``known`` obstacles from the start, ``unknown`` sensed.

    >>> r = plan((500.0, 5000.0), (9500.0, 5000.0), [], [Ellipse(5000.0, 5000.0, 1500.0, 1000.0)],
    ...          bounds_m=(0.0, 0.0, 10000.0, 10000.0),
    ...          params=RRTRWParams(sensor_range_m=3000.0, leg_m=1000.0, step_m=300.0))
    >>> r.ok
    True
    """
    prm = params or RRTRWParams()
    rng = np.random.default_rng(prm.seed)
    everything = list(known) + list(unknown)
    exact = EllipseArray(everything)
    real = sensing_array(everything, prm.r_safe_m)
    mem = np.zeros(len(everything), dtype=bool)
    mem[: len(known)] = True
    p = (float(start_m[0]), float(start_m[1]))
    goal = (float(goal_m[0]), float(goal_m[1]))
    traj: list[FloatArray] = [np.array([p])]
    r = prm.sensor_range_m
    stalls = 0
    b_lo = np.array(bounds_m[:2], dtype=float)
    b_hi = np.array(bounds_m[2:], dtype=float)
    plan_s = 0.0
    for w in range(prm.max_windows):
        if len(everything):
            mem |= sensed(real, p, prm.sensor_range_m)
        seen = exact.subset(np.flatnonzero(mem))
        sub = _subgoal(seen, p, goal, r, bounds_m)
        lo = np.maximum(b_lo, np.array(p) - r)
        hi = np.minimum(b_hi, np.array(p) + r)
        t0 = time.perf_counter()
        nodes, parents, leaf, _its = grow_tree(seen, p, sub, lo, hi, prm.step_m, prm.goal_bias,
                                               prm.step_m, prm.samples_per_window, rng,
                                               centre=p, radius=r)
        plan_s += time.perf_counter() - t0
        if leaf < 0:
            leaf = int(np.argmin(np.hypot(nodes[:, 0] - sub[0], nodes[:, 1] - sub[1])))
        path = branch(nodes, parents, leaf)
        if len(path) < 2 or math.dist(sub, (float(path[-1][0]), float(path[-1][1]))) >= \
                math.dist(sub, p) - 1e-6:
            stalls += 1
            if stalls > prm.max_stalls:
                return no_path("rrtrw", f"no progress for {stalls} windows", w + 1)
            if len(path) < 2:
                continue
        else:
            stalls = 0
        leg = truncate(path, prm.leg_m)
        traj.append(leg[1:])
        end = leg[-1]
        p = (float(end[0]), float(end[1]))
        if math.dist(p, goal) <= 1e-6:
            route = drop_collinear(np.vstack(traj))
            return finish("rrtrw", route, exact, bounds_m, iterations=w + 1,
                          message=f"plan_ms_total={plan_s * 1000.0:.3f}; {w + 1} windows")
    return no_path("rrtrw", f"did not reach the goal in {prm.max_windows} windows",
                   prm.max_windows)
