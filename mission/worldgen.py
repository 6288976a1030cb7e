"""Seeded world generation (pure): dense overlapping ellipse worlds and a path certificate.

:func:`dense_mapping` returns a world-file mapping (see :mod:`mission.world`) with ``n``
random, freely overlapping ellipses on a square map, start and goal near opposite corners.
It guarantees what a benchmark needs:

* start and goal lie outside every inflated obstacle, with ``clear`` to spare;
* a collision-free path exists: :func:`path_exists` finds one on a conservative grid (a
  certificate, independent of the planners). An attempt that fails is redrawn from the next
  attempt number, so ``(seed, n, ...)`` always gives the same world.

Nothing here reads or writes files; ``tools/make_worlds.py`` writes the YAML.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from mission.geometry import Ellipse, EllipseArray
from mission.world import World, world_from_mapping

__all__ = ["MAX_ATTEMPTS", "dense_mapping", "path_exists"]

#: Attempts before :func:`dense_mapping` gives up (each one redraws the obstacles).
MAX_ATTEMPTS = 50


def path_exists(world: World, *, resolution_m: float | None = None) -> bool:
    """True when a collision-free path from start to goal is certified on a grid.

    A grid cell counts as free when its centre lies outside every inflated obstacle grown
    by the cell's half-diagonal ``r`` (the ellipse with semi-axes ``a + r, b + r`` contains
    the ``r``-neighbourhood of the ellipse), so the whole cell is free; 4-neighbouring free
    cells are joined by segments inside their union. Start and goal join a free cell whose
    centre they see. ``True`` is therefore a proof; ``False`` may be a too-coarse grid
    (default resolution: 1/400 of the larger side).

    >>> w = world_from_mapping({"bounds": [0, 0, 10, 10], "start": [1, 5], "goal": [9, 5],
    ...     "obstacles": [{"center": [5, 5], "a": 2, "b": 1}]})
    >>> path_exists(w)
    True
    >>> wall = world_from_mapping({"bounds": [0, 0, 10, 10], "start": [1, 5], "goal": [9, 5],
    ...     "obstacles": [{"center": [5, 5], "a": 1, "b": 8}]})
    >>> path_exists(wall)
    False
    """
    x0, y0, x1, y1 = world.bounds_m
    h = resolution_m if resolution_m is not None else max(x1 - x0, y1 - y0) / 400.0
    nx, ny = max(1, int((x1 - x0) / h)), max(1, int((y1 - y0) / h))
    hx, hy = (x1 - x0) / nx, (y1 - y0) / ny
    half_diag = 0.5 * math.hypot(hx, hy)
    inflated = world.inflated()
    grown = EllipseArray([e.inflated(half_diag) for e in inflated])
    xs = x0 + (np.arange(nx) + 0.5) * hx
    ys = y0 + (np.arange(ny) + 0.5) * hy
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    centres = np.column_stack((gx.ravel(), gy.ravel()))
    free = np.ones(len(centres), dtype=bool)
    if len(grown):
        for lo in range(0, len(centres), 8192):
            free[lo:lo + 8192] = grown.values(centres[lo:lo + 8192]).min(axis=1) >= 1.0
    labels, _count = ndimage.label(free.reshape(nx, ny))
    exact = EllipseArray(list(inflated))

    def attach(p: tuple[float, float]) -> set[int]:
        i = min(max(int((p[0] - x0) / hx), 0), nx - 1)
        j = min(max(int((p[1] - y0) / hy), 0), ny - 1)
        found: set[int] = set()
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                ii, jj = i + di, j + dj
                if 0 <= ii < nx and 0 <= jj < ny and labels[ii, jj] > 0:
                    c = (float(xs[ii]), float(ys[jj]))
                    if len(exact) == 0 or not exact.segment_hits(p, c).any():
                        found.add(int(labels[ii, jj]))
        return found

    return bool(attach(world.start_m) & attach(world.goal_m))


def _ellipse_entry(e: Ellipse, unit_m: float) -> dict[str, Any]:
    return {
        "center": [round(e.cx_m / unit_m, 3), round(e.cy_m / unit_m, 3)],
        "a": round(e.a_m / unit_m, 3),
        "b": round(e.b_m / unit_m, 3),
        "theta_deg": round(math.degrees(e.theta_rad) % 180.0, 1),
    }


def dense_mapping(
    *,
    seed: int = 2,
    n_obstacles: int = 90,
    size_km: float = 100.0,
    a_km: tuple[float, float] = (2.0, 7.0),
    aspect: tuple[float, float] = (0.35, 1.0),
    r_safe_km: float = 0.2,
    clear_km: float = 1.0,
    name: str = "dense",
) -> dict[str, Any]:
    """A world-file mapping (units km) of ``n_obstacles`` overlapping random ellipses.

    Semi-major axes are uniform in ``a_km``, ``b = a * U(aspect)``, inclinations uniform,
    centres uniform over the map. Ellipses whose inflated form comes within ``clear_km`` of
    the start (``size/30`` from the south-west corner) or the goal (north-east) are
    redrawn; an attempt without a certified path (:func:`path_exists`) is redrawn whole.

    >>> m = dense_mapping(seed=1, n_obstacles=20, size_km=50.0)
    >>> m["units"], len(m["obstacles"]), path_exists(world_from_mapping(m))
    ('km', 20, True)
    """
    unit = 1000.0
    size = size_km * unit
    start = (size / 30.0, size / 30.0)
    goal = (size - size / 30.0, size - size / 30.0)
    keep = r_safe_km * unit + clear_km * unit
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, attempt])
        obstacles: list[Ellipse] = []
        while len(obstacles) < n_obstacles:
            a = rng.uniform(*a_km) * unit
            b = a * rng.uniform(*aspect)
            cx, cy = rng.uniform(0.0, size, 2)
            e = Ellipse(float(cx), float(cy), float(a), float(b), float(rng.uniform(0.0, math.pi)))
            if any(e.inflated(keep).contains(*p) for p in (start, goal)):
                continue
            obstacles.append(e)
        mapping: dict[str, Any] = {
            "name": name,
            "units": "km",
            "bounds": [0.0, 0.0, size_km, size_km],
            "r_safe": r_safe_km,
            "start": [round(start[0] / unit, 3), round(start[1] / unit, 3)],
            "goal": [round(goal[0] / unit, 3), round(goal[1] / unit, 3)],
            "obstacles": [_ellipse_entry(e, unit) for e in obstacles],
        }
        if path_exists(world_from_mapping(mapping)):
            return mapping
    raise RuntimeError(f"no world with a path in {MAX_ATTEMPTS} attempts (seed {seed})")
