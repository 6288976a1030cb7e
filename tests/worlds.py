"""Shared world builders for the tests (seeded, deterministic)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from mission.geometry import Ellipse


def random_ellipses(seed: int, n: int, size_m: float = 100e3, a_max_m: float = 6e3,
                    keep_free: tuple[tuple[float, float], ...] = ()) -> list[Ellipse]:
    """``n`` random (possibly overlapping) ellipses in a square map, none covering
    the points in ``keep_free`` (with a margin)."""
    rng = np.random.default_rng(seed)
    out: list[Ellipse] = []
    while len(out) < n:
        c = rng.uniform(0.05 * size_m, 0.95 * size_m, 2)
        a = rng.uniform(a_max_m / 6, a_max_m)
        b = a * rng.uniform(0.3, 1.0)
        e = Ellipse(float(c[0]), float(c[1]), a, b, float(rng.uniform(0, math.pi)))
        if any(e.value(x, y) < 1.5 for x, y in keep_free):
            continue
        out.append(e)
    return out


def dense_check(route: np.ndarray, obstacles: list[Ellipse], samples: int = 400) -> float:
    """Independent check: the smallest eq. (2) value over points sampled along the route."""
    worst = math.inf
    for p, q in itertools.pairwise(route):
        t = np.linspace(0.0, 1.0, samples)[:, None]
        pts = p + t * (q - p)
        for e in obstacles:
            c, s = math.cos(e.theta_rad), math.sin(e.theta_rad)
            dx, dy = pts[:, 0] - e.cx_m, pts[:, 1] - e.cy_m
            v = ((dx * c + dy * s) / e.a_m) ** 2 + ((dy * c - dx * s) / e.b_m) ** 2
            worst = min(worst, float(v.min()))
    return worst
