"""The held-out world family: worlds SETG-TG was never tuned on (issue 13).

**Discipline.** The planner is tuned on the *tuning family* only: the generators of
:mod:`bench.worlds` (E1-E5, the mazes; ``python -m bench.tables --family tuning``,
seeds 0-99). This module is the *held-out family*: different statistics, its own code, and
its seeds start at :data:`HELDOUT_SEED_BASE` (1000). Its worlds are generated only for
reporting (``python -m bench.tables --family heldout``), after a planner change is
final; they are never looked at while a change is being tuned, and no test pins a
held-out world as a fixed example. :func:`generate` refuses seeds below 1000, so a tuning
script cannot draw from this family by accident.

Kinds (:data:`KINDS`), every length a fraction of the map side ``L``:

* ``clusters`` -- Gaussian clusters of overlapping ellipses (3-8 clusters, some placed
  on top of each other so clusters overlap), sizes 0.008-0.04 L, aspect 0.25-1;
* ``elongated`` -- very elongated ellipses (b/a 0.03-0.15, a 0.03-0.12 L) in two crossing
  dominant directions plus random ones, overlaps allowed;
* ``corridors`` -- 2-4 walls of overlapping ellipses across the start-goal line, each
  with 1-3 gaps whose widths are drawn at several scales (0.004-0.05 L), plus scatter;
* ``traps`` -- U- and C-shaped traps of overlapping ellipses at several scales
  (0.06-0.3 L), rotated at random, round the start, round the goal and on the line
  between them, plus scatter;
* ``footprints`` -- building footprints (rotated rectangles and L shapes) on a jittered
  street grid, given as polygons and enclosed in their minimum-area ellipse by
  :mod:`mission.world` (:mod:`mission.enclosing`): 100-200 km maps (blocks of km) and
  metre-scale cities (1-3 km maps, buildings of tens of metres, ``r_safe`` 10 m, world
  files in metres).

Maps are 100 km and 200 km (``r_safe`` :data:`R_SAFE_KM`, 7-150 obstacles) like the paper's,
plus the metre-scale cities. Start and goal are drawn near opposite corners or opposite
sides (a random pair), kept :data:`CLEAR_FRACTION` L clear of every inflated obstacle, and
every world has a path: the complete planner (:func:`mission.optimal.shortest_path`) finds
one, else the attempt is redrawn, so ``(spec, seed)`` always gives the same world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from bench.worlds import BenchInstance, InstanceSpec
from mission.enclosing import enclosing_ellipse
from mission.errors import InvalidWorldError
from mission.geometry import Ellipse
from mission.world import world_from_mapping

__all__ = [
    "CLEAR_FRACTION",
    "HELDOUT_SEED_BASE",
    "KINDS",
    "R_SAFE_KM",
    "generate",
    "heldout_specs",
]

#: Held-out seeds are >= this; seeds below it belong to nobody (the tuning family has its own).
HELDOUT_SEED_BASE = 1000
#: Safety margin of the km worlds (the metre-scale cities use :data:`_CITY_R_SAFE_M`).
R_SAFE_KM = 0.5
#: Clearance kept round start and goal, as a fraction of the map side.
CLEAR_FRACTION = 0.01
KINDS = ("clusters", "elongated", "corridors", "traps", "footprints")
_CITY_R_SAFE_M = 10.0
_MAX_ATTEMPTS = 25

Obs = dict[str, Any]


def heldout_specs() -> tuple[InstanceSpec, ...]:
    """The held-out instances: every kind at 7-150 obstacles on 100 and 200 km maps, and
    metre-scale cities (``env`` ``footprints-m``, side 1-3 km)."""
    out: list[InstanceSpec] = []
    for side in (100.0, 200.0):
        for n in (7, 20, 40, 80, 150):
            for kind in KINDS:
                out.append(InstanceSpec(f"H{len(out) + 1}", "heldout", kind, n, side))
    for n, side in ((10, 1.0), (40, 1.5), (80, 2.0), (150, 3.0)):
        out.append(InstanceSpec(f"H{len(out) + 1}", "heldout", "footprints-m", n, side))
    return tuple(out)


# -- primitives ------------------------------------------------------------------------------
def _ell(x: float, y: float, a: float, b: float, theta_deg: float) -> Obs:
    a, b = max(a, b), min(a, b)
    return {"center": [round(x, 4), round(y, 4)], "a": round(a, 4), "b": round(b, 4),
            "theta_deg": round(theta_deg % 180.0, 2)}


def _wall(p: np.ndarray, q: np.ndarray, half_width: float, rng: np.random.Generator,
          gaps: Sequence[tuple[float, float]] = ()) -> list[Obs]:
    """Overlapping ellipses along p -> q, leaving out the parameter intervals ``gaps``."""
    length = float(np.linalg.norm(q - p))
    if length <= 0.0:
        return []
    n = max(1, math.ceil(length / (2.6 * half_width)))
    step = length / n
    u = (q - p) / length
    th = math.degrees(math.atan2(u[1], u[0]))
    out = []
    for i in range(n):
        t0, t1 = i * step, (i + 1) * step
        if any(t1 > g0 * length and t0 < g1 * length for g0, g1 in gaps):
            continue
        c = p + (t0 + 0.5 * step) * u
        out.append(_ell(float(c[0]), float(c[1]), 0.72 * step,
                        half_width * rng.uniform(0.9, 1.1), th + rng.uniform(-2.0, 2.0)))
    return out


def _rot(v: np.ndarray, ang: float) -> np.ndarray:
    c, s = math.cos(ang), math.sin(ang)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _scatter(rng: np.random.Generator, n: int, side: float, size: tuple[float, float],
             aspect: tuple[float, float]) -> list[Obs]:
    out = []
    for _ in range(n):
        a = rng.uniform(*size) * side
        out.append(_ell(float(rng.uniform(0, side)), float(rng.uniform(0, side)), a,
                        a * rng.uniform(*aspect), float(rng.uniform(0, 180))))
    return out


# -- kinds -----------------------------------------------------------------------------------
def _clusters(rng: np.random.Generator, n: int, side: float, s: np.ndarray,
              g: np.ndarray) -> list[Obs]:
    k = int(rng.integers(3, 9))
    centres = [rng.uniform(0.15, 0.85, 2) * side for _ in range(k)]
    for i in range(1, k, 3):  # overlapping clusters: some sit on a neighbour's edge
        centres[i] = centres[i - 1] + rng.normal(0.0, 0.06, 2) * side
    spread = rng.uniform(0.03, 0.07, k) * side
    out = []
    for i in range(n):
        c = int(rng.integers(0, k)) if i >= k else i
        x, y = centres[c] + rng.normal(0.0, 1.0, 2) * spread[c]
        a = rng.uniform(0.008, 0.04) * side
        out.append(_ell(float(x), float(y), a, a * rng.uniform(0.25, 1.0),
                        float(rng.uniform(0, 180))))
    return out


def _elongated(rng: np.random.Generator, n: int, side: float, s: np.ndarray,
               g: np.ndarray) -> list[Obs]:
    dirs = rng.uniform(0.0, 180.0, 2)
    out = []
    for _ in range(n):
        a = rng.uniform(0.03, 0.12) * side
        pick = rng.uniform()
        th = (dirs[0] if pick < 0.4 else dirs[1] if pick < 0.8 else rng.uniform(0, 180))
        out.append(_ell(float(rng.uniform(0, side)), float(rng.uniform(0, side)), a,
                        a * rng.uniform(0.03, 0.15), float(th + rng.normal(0.0, 4.0))))
    return out


def _corridors(rng: np.random.Generator, n: int, side: float, s: np.ndarray,
               g: np.ndarray) -> list[Obs]:
    walls = int(rng.integers(2, 5))
    sg = g - s
    normal = _rot(sg / np.linalg.norm(sg), math.pi / 2)
    out: list[Obs] = []
    per_wall = max(3, (n - n // 4) // walls)
    for w in range(walls):
        frac = (w + 1) / (walls + 1) + rng.uniform(-0.05, 0.05)
        c = s + frac * sg
        d = _rot(normal, rng.uniform(-0.5, 0.5))
        half = side * rng.uniform(0.45, 0.8)
        half_w = 2.0 * half / (2.6 * per_wall)
        gaps = []
        for _ in range(int(rng.integers(1, 4))):
            width = 10 ** rng.uniform(math.log10(0.004), math.log10(0.05)) * side / (2 * half)
            mid = rng.uniform(0.1, 0.9)
            gaps.append((mid - width / 2, mid + width / 2))
        out.extend(_wall(c - half * d, c + half * d, half_w, rng, gaps))
    rest = max(0, n - len(out))
    return out + _scatter(rng, rest, side, (0.01, 0.035), (0.3, 1.0))


def _traps(rng: np.random.Generator, n: int, side: float, s: np.ndarray,
           g: np.ndarray) -> list[Obs]:
    out: list[Obs] = []
    sites = [s, g, 0.5 * (s + g)]
    count = 1 if n < 20 else 2 if n < 60 else 3
    for i in range(count):
        centre = sites[i] + rng.normal(0.0, 0.02, 2) * side
        size = 10 ** rng.uniform(math.log10(0.06), math.log10(0.3)) * side
        ang = rng.uniform(0.0, 2 * math.pi)
        # a cup: three sides of a square (U), or a C with a narrower mouth
        corners = [np.array(v) for v in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        pts = [centre + _rot(c * size / 2, ang) for c in corners]
        sides_ = [(pts[0], pts[1]), (pts[1], pts[2]), (pts[2], pts[3])]
        if rng.uniform() < 0.5:  # C: lips on the open side
            lip = 0.3
            sides_.append((pts[3], pts[3] + lip * (pts[0] - pts[3])))
            sides_.append((pts[0], pts[0] + lip * (pts[3] - pts[0])))
        budget = max(2 * len(sides_), int(0.7 * n) // count)
        per_side = max(2, budget // len(sides_))
        hw = max(0.003 * side, size / (2.6 * per_side))
        for p, q in sides_:
            out.extend(_wall(p, q, hw, rng))
    rest = max(0, n - len(out))
    return out + _scatter(rng, rest, side, (0.008, 0.03), (0.3, 1.0))


def _footprints(rng: np.random.Generator, n: int, side: float, s: np.ndarray,
                g: np.ndarray) -> list[Obs]:
    """Rotated rectangles and L shapes on a jittered street grid (polygon entries)."""
    cells = max(3, math.ceil(math.sqrt(n * 1.6)))
    pitch = side * 0.9 / cells
    grid_ang = rng.uniform(-0.4, 0.4)
    origin = np.array([0.05 * side, 0.05 * side])
    slots = [(i, j) for i in range(cells) for j in range(cells)]
    order = rng.permutation(len(slots))
    out: list[Obs] = []
    for idx in order[:n]:
        i, j = slots[int(idx)]
        c = origin + np.array([(i + 0.5) * pitch, (j + 0.5) * pitch])
        c = np.array([0.5 * side, 0.5 * side]) + _rot(c - 0.5 * side, grid_ang * 0.3)
        w = pitch * rng.uniform(0.25, 0.8) / 2
        h = pitch * rng.uniform(0.2, 0.8) / 2
        ang = grid_ang + rng.normal(0.0, 0.08)
        if rng.uniform() < 0.35:  # L shape
            local = [(-w, -h), (w, -h), (w, 0.0), (0.0, 0.0), (0.0, h), (-w, h)]
        else:
            local = [(-w, -h), (w, -h), (w, h), (-w, h)]
        poly = [c + _rot(np.array(v), ang) for v in local]
        out.append({"polygon": [[round(float(p[0]), 4), round(float(p[1]), 4)] for p in poly]})
    return out


_BUILDERS = {"clusters": _clusters, "elongated": _elongated, "corridors": _corridors,
             "traps": _traps, "footprints": _footprints, "footprints-m": _footprints}


# -- assembly --------------------------------------------------------------------------------
def _near(o: Obs, points: Sequence[np.ndarray], keep: float) -> bool:
    """True when ``o`` grown by ``keep`` contains one of ``points`` (a polygon by its
    minimum-area enclosing ellipse, computed only when a point is near it)."""
    if "polygon" in o:
        verts = np.asarray(o["polygon"], dtype=float)
        c = verts.mean(axis=0)
        r = float(np.hypot(*(verts - c).T).max())
        if all(float(np.hypot(*(p - c))) > 3.0 * r + keep for p in points):
            return False  # the enclosing ellipse lies within twice the hull round c
        e = enclosing_ellipse(verts).inflated(keep)
        return any(e.contains(float(p[0]), float(p[1])) for p in points)
    e = Ellipse(o["center"][0], o["center"][1], o["a"], o["b"],
                math.radians(o["theta_deg"])).inflated(keep)
    return any(e.contains(float(p[0]), float(p[1])) for p in points)


def _endpoints(rng: np.random.Generator, side: float) -> tuple[np.ndarray, np.ndarray]:
    j = 0.03 * side
    lo, hi, mid = 0.06 * side, 0.94 * side, 0.5 * side
    pairs = [((lo, lo), (hi, hi)), ((lo, hi), (hi, lo)), ((lo, mid), (hi, mid)),
             ((mid, lo), (mid, hi))]
    a, b = pairs[int(rng.integers(0, 4))]
    if rng.uniform() < 0.5:
        a, b = b, a
    return (np.array(a) + rng.uniform(-j, j, 2), np.array(b) + rng.uniform(-j, j, 2))


def _attempt(spec: InstanceSpec, seed: int, attempt: int) -> dict[str, Any]:
    rng = np.random.default_rng([seed, int(spec.name[1:]), attempt, 13])
    metres = spec.env == "footprints-m"
    side = spec.side_km * 1000.0 if metres else spec.side_km
    r_safe = _CITY_R_SAFE_M if metres else R_SAFE_KM
    s, g = _endpoints(rng, side)
    raw = _BUILDERS[spec.env](rng, spec.n_obstacles, side, s, g)
    keep = r_safe + CLEAR_FRACTION * side
    obstacles = [o for o in raw if not _near(o, (s, g), keep)]
    return {"name": f"{spec.name}-{spec.env}-s{seed}", "units": "m" if metres else "km",
            "bounds": [0.0, 0.0, side, side], "r_safe": r_safe,
            "start": [round(float(v), 3) for v in s], "goal": [round(float(v), 3) for v in g],
            "obstacles": obstacles}


def _has_path(mapping: dict[str, Any]) -> bool:
    from mission.optimal import shortest_path

    world = world_from_mapping(mapping)
    return shortest_path(world.start_m, world.goal_m, world.inflated(),
                         bounds_m=world.bounds_m) is not None


def generate(spec: InstanceSpec, seed: int) -> BenchInstance:
    """The held-out world of ``spec`` for ``seed`` (>= :data:`HELDOUT_SEED_BASE`).

    Deterministic; start and goal are free; a path exists (the complete planner finds one).

    >>> inst = generate(heldout_specs()[0], 1000)
    >>> inst.name, inst.world().units, len(inst.world().obstacles) <= 7
    ('H1-clusters-s1000', 'km', True)
    """
    if seed < HELDOUT_SEED_BASE:
        raise ValueError(f"held-out seeds start at {HELDOUT_SEED_BASE} (the tuning family "
                         f"has its own generator), got {seed}")
    if spec.env not in _BUILDERS:
        raise ValueError(f"env must be one of {', '.join(_BUILDERS)}, got {spec.env!r}")
    for attempt in range(_MAX_ATTEMPTS):
        mapping = _attempt(spec, seed, attempt)
        try:
            world_from_mapping(mapping)  # start/goal in bounds and free
        except InvalidWorldError:
            continue
        if _has_path(mapping):
            return BenchInstance(spec, seed, mapping, attempt + 1)
    raise RuntimeError(f"no connected held-out world for {spec.name} seed {seed} "
                       f"in {_MAX_ATTEMPTS} attempts")
