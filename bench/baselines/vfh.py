"""Vector field histogram (VFH, Borenstein & Koren 1991): a local planner with limited range.

At each position the planner sees only what lies within ``sensor_range_m`` (R): it casts
``sectors`` rays of length R and turns the first-hit distance ``d`` of each into the polar
obstacle density ``h = 1 - d / R`` (0 when the ray is clear). The histogram is smoothed
over ``smoothing`` sectors each side with VFH's triangular weights. Sectors whose smoothed
density is below ``threshold`` *and* whose ray is clear for one step are candidates, and
runs of candidates are valleys. If the target's direction lies in a valley the vehicle
heads straight for the target (wide valley) or to the valley's centre (narrow valley);
otherwise it picks the valley whose border is angularly closest to the target and steers
``wide_sectors / 2`` sectors inside that border (wide valley) or to the valley's centre.
With no candidate below the threshold, the clear sector with the lowest density is used.
The vehicle then moves ``step_m`` (the last move ends on the goal; where no sector is clear
for a full step it slows down to half, a quarter, an eighth) and repeats; it fails
when no sector is clear or after ``max_steps_factor`` times the straight-line distance
in steps. Each move is checked exactly against the inflated ellipses, and the trajectory
(one vertex per step) is the route, verified like every route.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bench.baselines._common import Bounds, drop_collinear, finish, no_path
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.result import PlanResult

__all__ = ["VFHParams", "choose_heading", "plan", "ray_distances"]


@dataclass(frozen=True, slots=True)
class VFHParams:
    """VFH parameters: sensor range and step (m), histogram resolution and thresholds."""

    sensor_range_m: float = 10_000.0
    step_m: float = 1000.0
    sectors: int = 72
    smoothing: int = 2
    threshold: float = 0.5
    wide_sectors: int = 12
    max_steps_factor: float = 5.0


def ray_distances(exact: EllipseArray, p: Point, dirs: FloatArray, range_m: float) -> FloatArray:
    """First-hit distance along each ray from ``p`` (rows of unit ``dirs``), capped at range."""
    out = np.full(len(dirs), range_m)
    if not len(exact):
        return out
    near = np.hypot(exact.cx - p[0], exact.cy - p[1]) - exact.radius < range_m
    if not near.any():
        return out
    c, s = exact.cos[near], exact.sin[near]
    ia, ib = exact.inv_a[near], exact.inv_b[near]
    dx, dy = p[0] - exact.cx[near], p[1] - exact.cy[near]
    u0 = (dx * c + dy * s) * ia
    v0 = (dy * c - dx * s) * ib
    rx, ry = dirs[:, :1] * range_m, dirs[:, 1:2] * range_m
    du = (rx * c + ry * s) * ia
    dv = (ry * c - rx * s) * ib
    aa = du * du + dv * dv
    bb = u0 * du + v0 * dv
    cc = u0 * u0 + v0 * v0 - 1.0
    disc = bb * bb - aa * cc
    root = np.sqrt(np.maximum(disc, 0.0))
    t_in = (-bb - root) / aa
    t_out = (-bb + root) / aa
    hit = (disc > 0.0) & (t_in < 1.0) & (t_out > 0.0)
    t = np.where(hit, np.maximum(t_in, 0.0), 1.0)
    return np.asarray(np.minimum(out, t.min(axis=1) * range_m))


def _smooth(h: FloatArray, l_sec: int) -> FloatArray:
    out = np.zeros_like(h)
    for i in range(-l_sec, l_sec + 1):
        out += (l_sec + 1 - abs(i)) * np.roll(h, i)
    return np.asarray(out / (2 * l_sec + 1))


def _valleys(cand: np.ndarray) -> list[list[int]]:
    """Runs of True sectors, circular."""
    n = len(cand)
    if cand.all():
        return [list(range(n))]
    start = int(np.flatnonzero(~cand)[0])
    runs: list[list[int]] = []
    cur: list[int] = []
    for off in range(1, n + 1):
        k = (start + off) % n
        if cand[k]:
            cur.append(k)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    return runs


def _ang_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def choose_heading(h: FloatArray, clear: np.ndarray, target_rad: float,
                   prm: VFHParams) -> float | None:
    """The VFH steering direction (radians), or None when no sector is clear."""
    n = prm.sectors
    width = 2.0 * math.pi / n
    cand = clear & (h < prm.threshold)
    if not cand.any():
        if not clear.any():
            return None
        best = np.flatnonzero(clear)[np.argmin(h[clear])]
        return float(best) * width
    kt = round(target_rad / width) % n
    valleys = _valleys(cand)
    for v in valleys:
        if kt in v:
            if len(v) > prm.wide_sectors:
                return target_rad
            return _centre(v, width)
    # valley with the border closest to the target
    best_v, best_k, best_d = valleys[0], valleys[0][0], math.inf
    for v in valleys:
        for k in (v[0], v[-1]):
            d = _ang_diff(k * width, target_rad)
            if d < best_d:
                best_v, best_k, best_d = v, k, d
    if len(best_v) > prm.wide_sectors:
        inward = 1 if best_k == best_v[0] else -1
        return ((best_k + inward * prm.wide_sectors // 2) % n) * width
    return _centre(best_v, width)


def _centre(v: list[int], width: float) -> float:
    # sectors of a valley are consecutive modulo n; unwrap before averaging
    first = v[0]
    offs = [(k - first) % 100000 for k in v]
    return (first + (offs[-1]) / 2.0) * width


def plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *, bounds_m: Bounds,
         params: VFHParams | None = None) -> PlanResult:
    """Fly VFH from start to goal; the obstacles are sensed only within ``sensor_range_m``.

    >>> r = plan((500.0, 5000.0), (9500.0, 5000.0), [Ellipse(5000.0, 5000.0, 2000.0, 1000.0)],
    ...          bounds_m=(0.0, 0.0, 10000.0, 10000.0),
    ...          params=VFHParams(sensor_range_m=3000.0, step_m=250.0))
    >>> r.ok
    True
    """
    prm = params or VFHParams()
    exact = EllipseArray(obstacles)
    n = prm.sectors
    ang = np.arange(n) * (2.0 * math.pi / n)
    dirs = np.column_stack((np.cos(ang), np.sin(ang)))
    p = (float(start_m[0]), float(start_m[1]))
    goal = (float(goal_m[0]), float(goal_m[1]))
    traj = [p]
    step = prm.step_m
    max_steps = int(prm.max_steps_factor * math.dist(p, goal) / step) + 50
    x0, y0, x1, y1 = bounds_m
    for it in range(max_steps):
        if math.dist(p, goal) <= step and (not len(exact) or exact.first_hit(p, goal) < 0):
            traj.append(goal)
            route = drop_collinear(np.array(traj))
            return finish("vfh", route, exact, bounds_m, iterations=it + 1,
                          message=f"{it + 1} steps")
        d = ray_distances(exact, p, dirs, prm.sensor_range_m)
        h = _smooth(np.maximum(0.0, 1.0 - d / prm.sensor_range_m), prm.smoothing)
        target = math.atan2(goal[1] - p[1], goal[0] - p[0]) % (2.0 * math.pi)
        moved = False
        # Slow down (halve the step, down to step / 8) when no sector is clear for a step.
        step = prm.step_m
        for _ in range(4):
            ends = np.array(p) + dirs * step
            clear = (d > step * 1.05) & (ends[:, 0] >= x0) & (ends[:, 0] <= x1) \
                & (ends[:, 1] >= y0) & (ends[:, 1] <= y1)
            if clear.any():
                break
            step /= 2.0
        for _ in range(n):
            heading = choose_heading(h, clear, target, prm)
            if heading is None:
                break
            q = (p[0] + step * math.cos(heading), p[1] + step * math.sin(heading))
            inside = x0 <= q[0] <= x1 and y0 <= q[1] <= y1
            if inside and (not len(exact) or exact.first_hit(p, q) < 0):
                p = q
                traj.append(p)
                moved = True
                break
            clear[round(heading / (2.0 * math.pi / n)) % n] = False
        if not moved:
            return no_path("vfh", f"no clear sector at step {it}", it)
    return no_path("vfh", f"did not reach the goal in {max_steps} steps (local minimum)",
                   max_steps)
