"""Rapidly-exploring random tree (RRT), the classical version, path as found.

Each iteration draws a uniform sample in the bounds (the goal itself with probability
``goal_bias``), finds the nearest tree node (vectorised over the node array), and steers
``step_m`` toward the sample. The new node is kept when the segment from its parent enters
no inflated ellipse. As soon as a new node sees the goal within ``goal_reach_steps``
steps, the goal is joined and the branch back to the start is the route, without
shortcutting (the paper's classical RRT). ``max_samples`` iterations, then failure.
``step_m`` is given per 100 km of map side and scales with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bench.baselines._common import Bounds, finish, no_path
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.result import PlanResult

__all__ = ["RRTParams", "branch", "grow_tree", "plan"]


@dataclass(frozen=True, slots=True)
class RRTParams:
    """RRT parameters (``step_m`` per 100 km of map side)."""

    step_m: float = 2000.0
    goal_bias: float = 0.05
    goal_reach_steps: float = 1.0
    max_samples: int = 20000
    seed: int = 0


def grow_tree(exact: EllipseArray, start: Point, goal: Point, lo: FloatArray, hi: FloatArray,
              step: float, goal_bias: float, reach: float, max_samples: int,
              rng: np.random.Generator, *, centre: Point | None = None,
              radius: float = math.inf) -> tuple[FloatArray, np.ndarray, int, int]:
    """Grow an RRT from ``start`` toward ``goal`` inside the box ``lo..hi``.

    With ``centre``/``radius`` samples are also restricted to that disc (rolling windows).
    Returns ``(nodes, parents, goal_node, iterations)``; ``goal_node`` is -1 when the goal
    was not joined.
    """
    nodes = np.empty((max_samples + 2, 2))
    parents = np.empty(max_samples + 2, dtype=np.int64)
    nodes[0] = start
    parents[0] = -1
    count = 1
    g = np.asarray(goal, dtype=float)
    if exact.first_hit(start, goal) < 0 and math.dist(start, goal) <= reach:
        nodes[1], parents[1] = g, 0
        return nodes[:2], parents[:2], 1, 0
    for it in range(1, max_samples + 1):
        if rng.random() < goal_bias:
            q = g
        else:
            q = rng.uniform(lo, hi)
            if centre is not None and math.dist((q[0], q[1]), centre) > radius:
                continue
        d = nodes[:count] - q
        near = int(np.argmin(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]))
        p = nodes[near]
        v = q - p
        dist = math.hypot(v[0], v[1])
        if dist < 1e-9:
            continue
        new = p + v * min(1.0, step / dist)
        pp, nn = (float(p[0]), float(p[1])), (float(new[0]), float(new[1]))
        if len(exact) and exact.segment_hits(pp, nn).any():
            continue
        nodes[count], parents[count] = new, near
        count += 1
        if math.dist(nn, goal) <= reach and (not len(exact) or exact.first_hit(nn, goal) < 0):
            nodes[count], parents[count] = g, count - 1
            count += 1
            return nodes[:count], parents[:count], count - 1, it
    return nodes[:count], parents[:count], -1, max_samples


def branch(nodes: FloatArray, parents: np.ndarray, leaf: int) -> FloatArray:
    """The tree branch from the root to ``leaf``, shape (n, 2)."""
    path = [leaf]
    while parents[path[-1]] >= 0:
        path.append(int(parents[path[-1]]))
    return np.asarray(nodes[path[::-1]], dtype=float)


def plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *, bounds_m: Bounds,
         params: RRTParams | None = None) -> PlanResult:
    """RRT from start to goal around the inflated ``obstacles``.

    >>> r = plan((500.0, 5000.0), (9500.0, 5000.0), [Ellipse(5000.0, 5000.0, 2000.0, 2000.0)],
    ...          bounds_m=(0.0, 0.0, 10000.0, 10000.0))
    >>> r.ok
    True
    """
    prm = params or RRTParams()
    rng = np.random.default_rng(prm.seed)
    exact = EllipseArray(obstacles)
    side = max(bounds_m[2] - bounds_m[0], bounds_m[3] - bounds_m[1])
    step = prm.step_m * side / 100_000.0
    lo = np.array(bounds_m[:2], dtype=float)
    hi = np.array(bounds_m[2:], dtype=float)
    nodes, parents, leaf, its = grow_tree(exact, start_m, goal_m, lo, hi, step, prm.goal_bias,
                                          prm.goal_reach_steps * step, prm.max_samples, rng)
    if leaf < 0:
        return no_path("rrt", f"no branch reached the goal in {prm.max_samples} samples",
                       its)
    return finish("rrt", branch(nodes, parents, leaf), exact, bounds_m, iterations=its,
                  message=f"{len(nodes)} nodes after {its} samples")
