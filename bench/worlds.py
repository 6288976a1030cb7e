"""Seeded benchmark worlds: the paper's environments E1-E5, mazes, pop-up and unknown worlds.

Section V of the paper evaluates on five environments (Fig. 6) at the sizes of Table II,
six simple mazes (C21-C26, Fig. 8), three worlds with pop-up obstacles (C27-C29) and three
completely unknown worlds (C30-C32). The paper gives no generator, so this module defines
one; every parameter is a fraction of the map side ``L`` (100 km or 200 km) and is listed
in :data:`ENV_PARAMS`.

* **E1** sparse obstacles with corridors: elongated ellipses with one dominant inclination
  per map (+-12 deg), non-overlapping, so the gaps between them are corridors.
* **E2** sparse circles, non-overlapping.
* **E3** dense non-overlapping circles (about 30 % covered).
* **E4** dense overlapping circles (same sizes and count as E3, centres independent).
* **E5** dense overlapping circles with corridors: two walls of overlapping circles across
  the map (roughly perpendicular to its diagonal), each with one or two corridors, plus
  scattered overlapping circles.

Start and goal are near opposite corners (jittered); C7-C10 and C17-C20 share one E5 map
with four start/goal pairs. Every world has ``r_safe`` = :data:`R_SAFE_KM`, start and goal
outside every inflated obstacle (with :data:`CLEAR_KM` to spare) and a path, checked with
the complete planner (:func:`mission.optimal.shortest_path`); a world that fails is redrawn
from the next attempt number, so a ``(instance, seed)`` pair always gives the same world.

The worlds are world-file mappings in km (see :mod:`mission.world`); :func:`to_yaml` turns
one into the text of a world file without needing a YAML library.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mission.geometry import Ellipse, EllipseArray
from mission.world import World, world_from_mapping

__all__ = [
    "CLEAR_KM",
    "DYNAMIC_INSTANCES",
    "ENV_PARAMS",
    "MAZE_INSTANCES",
    "R_SAFE_KM",
    "STATIC_INSTANCES",
    "BenchInstance",
    "EnvParams",
    "InstanceSpec",
    "generate",
    "generate_env",
    "instances",
    "to_yaml",
]

#: Safety margin of every benchmark world (km).
R_SAFE_KM = 0.5
#: Extra clearance kept round start and goal (km).
CLEAR_KM = 1.0
_MAX_ATTEMPTS = 25

Obs = dict[str, Any]


@dataclass(frozen=True, slots=True)
class EnvParams:
    """Generator parameters of one environment, lengths as fractions of the map side L.

    ``size`` is the (min, max) semi-major axis (radius for circles), ``aspect`` the (min,
    max) ratio b/a (1 for circles), ``gap`` the minimum distance kept between obstacles
    (negative: overlaps allowed), ``coverage`` the target covered fraction used to size
    dense worlds (0: ``size`` is used as given). ``absolute`` sparse sizes are fractions of
    100 km whatever the map side, so a 200 km map with twice the obstacles stays sparse.
    """

    name: str
    description: str
    size: tuple[float, float]
    aspect: tuple[float, float]
    gap: float
    coverage: float = 0.0
    absolute: bool = False


ENV_PARAMS: dict[str, EnvParams] = {
    "E1": EnvParams("E1", "sparse obstacles with corridors", (0.09, 0.16), (0.12, 0.25), 0.025,
                    absolute=True),
    "E2": EnvParams("E2", "sparse circular obstacles", (0.04, 0.08), (1.0, 1.0), 0.02,
                    absolute=True),
    "E3": EnvParams("E3", "dense non-overlapping circular obstacles", (0.7, 1.3), (1.0, 1.0),
                    0.015, coverage=0.30),
    "E4": EnvParams("E4", "dense overlapping circular obstacles", (0.7, 1.3), (1.0, 1.0),
                    -1.0, coverage=0.30),
    "E5": EnvParams("E5", "dense overlapping circular obstacles with corridors", (0.7, 1.3),
                    (1.0, 1.0), -1.0),
}


@dataclass(frozen=True, slots=True)
class InstanceSpec:
    """One row of Table II-IV: name, suite, environment, obstacles, map side, start/goal pair."""

    name: str
    suite: str
    env: str
    n_obstacles: int
    side_km: float
    pair: int = 0


def _static() -> tuple[InstanceSpec, ...]:
    rows: list[InstanceSpec] = []
    small = [("E1", 10), ("E2", 10), ("E3", 60), ("E4", 60), ("E3", 80), ("E4", 80)]
    large = [("E1", 20), ("E2", 20), ("E3", 120), ("E4", 120), ("E3", 150), ("E4", 150)]
    for base, side, table, shared in ((1, 100.0, small, 38), (11, 200.0, large, 40)):
        for i, (env, n) in enumerate(table):
            rows.append(InstanceSpec(f"C{base + i}", "static", env, n, side))
        for p in range(4):
            rows.append(InstanceSpec(f"C{base + 6 + p}", "static", "E5", shared, side, p))
    return tuple(rows)


#: Table II: C1-C20.
STATIC_INSTANCES: tuple[InstanceSpec, ...] = _static()
#: Table III: C21-C26, hand-designed mazes on a 100 km map.
MAZE_INSTANCES: tuple[InstanceSpec, ...] = tuple(
    InstanceSpec(f"C{21 + i}", "maze", f"M{i + 1}", 0, 100.0) for i in range(6)
)
#: Section V.C: C27-C29 pop-up obstacles, C30-C32 completely unknown worlds.
DYNAMIC_INSTANCES: tuple[InstanceSpec, ...] = (
    InstanceSpec("C27", "popup", "E2", 15, 100.0),
    InstanceSpec("C28", "popup", "E3", 30, 100.0),
    InstanceSpec("C29", "popup", "E4", 30, 100.0),
    InstanceSpec("C30", "unknown", "E2", 20, 100.0),
    InstanceSpec("C31", "unknown", "E4", 40, 100.0),
    InstanceSpec("C32", "unknown", "E3", 60, 100.0),
)


@dataclass(frozen=True, eq=False)
class BenchInstance:
    """A generated world: its spec, seed and world-file mapping (km)."""

    spec: InstanceSpec
    seed: int
    mapping: dict[str, Any] = field(repr=False)
    attempts: int = 1

    @property
    def name(self) -> str:
        """File-friendly name, e.g. ``C07-E5-s0``."""
        return f"{self.spec.name}-{self.spec.env}-s{self.seed}"

    def world(self) -> World:
        """The validated :class:`~mission.world.World` (metres)."""
        return world_from_mapping(self.mapping)


# -- primitives ------------------------------------------------------------------------------
def _ellipse_obs(x: float, y: float, a: float, b: float, theta_deg: float = 0.0) -> Obs:
    out: Obs = {"center": [round(x, 3), round(y, 3)], "a": round(a, 3), "b": round(b, 3)}
    if a != b:
        out["theta_deg"] = round(theta_deg % 180.0, 2)
    return out


def _to_ellipse(o: Obs, grow: float = 0.0) -> Ellipse:
    return Ellipse(o["center"][0], o["center"][1], o["a"] + grow, o["b"] + grow,
                   math.radians(o.get("theta_deg", 0.0)))


def _clear_of(new: Obs, placed: Sequence[Obs], gap: float) -> bool:
    """True when ``new`` keeps ``gap`` from each placed obstacle (boundary sampling)."""
    if not placed:
        return True
    e_new = _to_ellipse(new)
    cx = np.array([p["center"][0] for p in placed])
    cy = np.array([p["center"][1] for p in placed])
    rad = np.array([max(p["a"], p["b"]) for p in placed])
    near = np.hypot(cx - e_new.cx_m, cy - e_new.cy_m) < rad + e_new.bounding_radius_m() + gap
    if not near.any():
        return True
    others = [placed[int(i)] for i in np.flatnonzero(near)]
    grown = EllipseArray([_to_ellipse(p, gap) for p in others])
    if (grown.values(e_new.boundary(48)) < 1.0).any():
        return False
    mine = EllipseArray([e_new.inflated(gap)])
    pts = np.vstack([_to_ellipse(p).boundary(48) for p in others] + [np.array(
        [[e_new.cx_m, e_new.cy_m]])])
    return not bool((mine.values(pts) < 1.0).any())


def _keeps_clear(o: Obs, points: Iterable[tuple[float, float]]) -> bool:
    e = _to_ellipse(o, R_SAFE_KM + CLEAR_KM)
    return all(not e.contains(px, py) for px, py in points)


def _corner_pair(rng: np.random.Generator, side: float) -> tuple[list[float], list[float]]:
    j = 0.03 * side
    s = [0.08 * side + rng.uniform(-j, j), 0.08 * side + rng.uniform(-j, j)]
    g = [0.92 * side + rng.uniform(-j, j), 0.92 * side + rng.uniform(-j, j)]
    return [round(v, 3) for v in s], [round(v, 3) for v in g]


def _shared_pairs(rng: np.random.Generator, side: float) -> list[tuple[list[float], list[float]]]:
    """Four start/goal pairs on one map: SW-NE, NW-SE, W-E, S-N."""
    j = 0.03 * side
    lo, hi, mid = 0.08 * side, 0.92 * side, 0.5 * side

    def pt(x: float, y: float) -> list[float]:
        return [round(x + rng.uniform(-j, j), 3), round(y + rng.uniform(-j, j), 3)]

    return [(pt(lo, lo), pt(hi, hi)), (pt(lo, hi), pt(hi, lo)), (pt(lo, mid), pt(hi, mid)),
            (pt(mid, lo), pt(mid, hi))]


def _scatter(rng: np.random.Generator, params: EnvParams, n: int, side: float,
             keep: Sequence[tuple[float, float]], placed: list[Obs],
             sizes: tuple[float, float], theta0_deg: float | None = None) -> list[Obs]:
    """Place up to ``n`` obstacles by rejection sampling (gap < 0: overlaps allowed)."""
    out = list(placed)
    target = len(placed) + n
    tries = 0
    while len(out) < target and tries < 400 * n:
        tries += 1
        a = rng.uniform(*sizes) * side
        b = a * rng.uniform(*params.aspect)
        th = (theta0_deg + rng.uniform(-12.0, 12.0)) if theta0_deg is not None else 0.0
        x, y = rng.uniform(0.0, side), rng.uniform(0.0, side)
        o = _ellipse_obs(x, y, a, b, th)
        if not _keeps_clear(o, keep):
            continue
        if params.gap >= 0.0 and not _clear_of(o, out, params.gap * side):
            continue
        out.append(o)
    return out


def _walls_e5(rng: np.random.Generator, n: int, side: float,
              keep: Sequence[tuple[float, float]]) -> list[Obs]:
    """Two walls of overlapping circles across the diagonal, with corridors, plus scatter.

    Each wall is 0.85 L long, crosses the map's SW-NE diagonal at a third (two thirds) of
    the way (+-0.04 L) at 135 +- 20 deg, and holds 0.36 n circles spaced evenly with radii
    of 0.62-0.75 spacing (so neighbours overlap); one or two circles are left out of each
    wall as corridors. The remaining obstacles are scattered, overlapping circles sized for
    10 % coverage.
    """
    out: list[Obs] = []
    n_walls = 2
    per_wall = max(5, round(0.36 * n))
    diag = np.array([1.0, 1.0]) / math.sqrt(2.0)
    for w in range(n_walls):
        frac = (w + 1) / (n_walls + 1) + rng.uniform(-0.04, 0.04)
        centre = diag * frac * side * math.sqrt(2.0)
        ang = math.radians(135.0 + rng.uniform(-20.0, 20.0))
        u = np.array([math.cos(ang), math.sin(ang)])
        half = side * 0.425
        ts = np.linspace(-half, half, per_wall)
        spacing = ts[1] - ts[0]
        gaps = rng.choice(np.arange(1, per_wall - 1), size=int(rng.integers(1, 3)), replace=False)
        for i, t in enumerate(ts):
            if i in gaps:
                continue
            p = centre + t * u
            if not (0.0 <= p[0] <= side and 0.0 <= p[1] <= side):
                continue
            r = spacing * rng.uniform(0.62, 0.75)
            o = _ellipse_obs(float(p[0]), float(p[1]), r, r)
            if _keeps_clear(o, keep):
                out.append(o)
    rest = max(0, n - len(out))
    params = ENV_PARAMS["E5"]
    r_mean = math.sqrt(0.10 / (max(rest, 1) * math.pi))
    return _scatter(rng, params, rest, side, keep, out,
                    (params.size[0] * r_mean, params.size[1] * r_mean))


def generate_env(env: str, n: int, side_km: float, rng: np.random.Generator,
                 keep: Sequence[tuple[float, float]]) -> list[Obs]:
    """Obstacles (world-file mappings, km) of environment ``env`` avoiding ``keep`` points."""
    params = ENV_PARAMS[env]
    if env == "E5":
        return _walls_e5(rng, n, side_km, keep)
    sizes = params.size
    if params.absolute:
        sizes = (sizes[0] * 100.0 / side_km, sizes[1] * 100.0 / side_km)
    if params.coverage > 0.0:
        r_mean = math.sqrt(params.coverage / (n * math.pi))
        sizes = (sizes[0] * r_mean, sizes[1] * r_mean)
    theta0 = float(rng.uniform(0.0, 180.0)) if env == "E1" else None
    return _scatter(rng, params, n, side_km, keep, [], sizes, theta0)


# -- mazes -----------------------------------------------------------------------------------
_WALL_B_KM = 1.0
_WALL_A_KM = 3.0

Seg = tuple[tuple[float, float], tuple[float, float]]


def _wall(p: tuple[float, float], q: tuple[float, float],
          rng: np.random.Generator) -> list[Obs]:
    """A sealed wall from p to q: overlapping ellipses along the segment.

    The semi-minor axes (+-3 %) and inclinations (+-0.5 deg) are jittered: rows of identical
    collinear ellipses share a supporting line, a degenerate case that
    :func:`mission.optimal.shortest_path` mishandles (it reports no path).
    """
    length = math.dist(p, q)
    n = max(1, math.ceil(length / (1.4 * _WALL_A_KM)))
    step = length / n
    ux, uy = (q[0] - p[0]) / length, (q[1] - p[1]) / length
    th = math.degrees(math.atan2(uy, ux))
    a = max(0.75 * step, _WALL_B_KM * 1.01)
    return [_ellipse_obs(p[0] + (i + 0.5) * step * ux, p[1] + (i + 0.5) * step * uy, a,
                         _WALL_B_KM * rng.uniform(0.97, 1.03), th + rng.uniform(-0.5, 0.5))
            for i in range(n)]


def _cup(x0: float, x1: float, y0: float, y1: float, open_side: str) -> list[Seg]:
    """The three sides of the box [x0, x1] x [y0, y1] other than ``open_side`` (W/E/S/N)."""
    sides: dict[str, Seg] = {"W": ((x0, y0), (x0, y1)), "E": ((x1, y0), (x1, y1)),
                             "S": ((x0, y0), (x1, y0)), "N": ((x0, y1), (x1, y1))}
    return [s for k, s in sides.items() if k != open_side]


def _maze(index: int, rng: np.random.Generator) -> tuple[list[Seg], tuple[float, float],
                                                          tuple[float, float]]:
    """Wall segments, start and goal of maze ``index`` (0-5), jittered by ``rng``."""
    j = float(rng.uniform(-2.0, 2.0))
    if index == 0:  # U-trap round the start, open away from the goal
        return _cup(12, 32 + j, 35, 65, "W"), (22.0, 50.0 + j), (88.0, 50.0)
    if index == 1:  # U-trap round the goal, open away from the start
        return _cup(68 + j, 88, 35, 65, "E"), (12.0, 50.0), (78.0, 50.0 - j)
    if index == 2:  # nested walls: inner cup open W inside an outer cup open N
        segs = _cup(15, 30, 40 + j, 60 + j, "W") + _cup(6, 42, 28, 72, "N")
        return segs, (23.0, 50.0 + j), (88.0, 50.0)
    if index == 3:  # comb: three walls with gaps alternating top/bottom
        segs = [((30.0, 0.0), (30.0, 85.0 + j)), ((50.0, 15.0 - j), (50.0, 100.0)),
                ((70.0, 0.0), (70.0, 85.0 + j))]
        return segs, (10.0, 50.0), (90.0, 50.0)
    if index == 4:  # U-traps at both ends and a wall between them
        segs = _cup(10, 28, 38, 62, "W") + _cup(72, 90, 38, 62, "E") + [
            ((50.0, 20.0 + j), (50.0, 80.0 + j))]
        return segs, (19.0, 50.0), (81.0, 50.0)
    # index 5: three nested cups round the start (open W, N, S) and a wall before the goal
    segs = (_cup(20, 35, 42, 58, "W") + _cup(11, 45, 31, 69, "N")
            + _cup(3, 56, 20 + j, 80, "S") + [((75.0, 30.0), (75.0, 95.0))])
    return segs, (27.0, 50.0), (92.0, 50.0)


# -- assembly --------------------------------------------------------------------------------
def _mapping(name: str, side: float, start: Sequence[float], goal: Sequence[float],
             known: list[Obs], unknown: list[Obs] | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"name": name, "units": "km", "bounds": [0.0, 0.0, side, side],
                           "r_safe": R_SAFE_KM, "start": [round(float(v), 3) for v in start],
                           "goal": [round(float(v), 3) for v in goal], "obstacles": known}
    if unknown is not None:
        out["unknown_obstacles"] = unknown
    return out


def _has_path(mapping: dict[str, Any]) -> bool:
    """A path exists: the complete planner finds one (SETG-TG's verified route also counts)."""
    from mission.optimal import shortest_path
    from mission.setg_tg import plan

    world = world_from_mapping(mapping)
    obstacles = world.inflated(include_unknown=True)
    found = shortest_path(world.start_m, world.goal_m, obstacles, bounds_m=world.bounds_m)
    if found is not None:
        return True
    return plan(world.start_m, world.goal_m, obstacles, bounds_m=world.bounds_m).ok


def _popups(rng: np.random.Generator, spec: InstanceSpec, mapping: dict[str, Any]) -> list[Obs]:
    """Pop-up obstacles placed across the SETG-TG route over the known obstacles."""
    from mission.planner import plan_route

    world = world_from_mapping(mapping)
    route = plan_route(world.start_m, world.goal_m, world.inflated(), bounds_m=world.bounds_m)
    if not route.ok:
        return []
    pts = np.asarray(route.waypoints_m) / 1000.0
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    keep = [tuple(mapping["start"]), tuple(mapping["goal"])]
    out: list[Obs] = []
    fracs = (0.3, 0.55, 0.8)
    for i, f in enumerate(fracs):
        s = f * cum[-1] + rng.uniform(-0.04, 0.04) * cum[-1]
        k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
        t = (s - cum[k]) / max(seg[k], 1e-9)
        p = pts[k] + t * (pts[k + 1] - pts[k])
        d = (pts[k + 1] - pts[k]) / max(seg[k], 1e-9)
        nrm = np.array([-d[1], d[0]])
        r = rng.uniform(0.03, 0.05) * spec.side_km
        if spec.env == "E4" and i == 1:
            # two pop-ups leaving a narrow channel (about 2 km between inflated rims)
            off = r + R_SAFE_KM + 1.0
            c1, c2 = p + off * nrm, p - off * nrm
            cand = [_ellipse_obs(float(c1[0]), float(c1[1]), r, r),
                    _ellipse_obs(float(c2[0]), float(c2[1]), r, r)]
        else:
            shift = rng.uniform(-0.4, 0.4) * r
            c = p + shift * nrm
            cand = [_ellipse_obs(float(c[0]), float(c[1]), r, r * rng.uniform(0.6, 1.0),
                                 math.degrees(math.atan2(d[1], d[0])) + 90.0)]
        out.extend(o for o in cand if _keeps_clear(o, keep))
    return out


def _attempt(spec: InstanceSpec, seed: int, attempt: int) -> dict[str, Any]:
    idx = int(spec.name[1:])
    # C7-C10 (C17-C20) share a map: one rng stream for the map, keyed on the first instance.
    map_key = idx - spec.pair if spec.env == "E5" and spec.suite == "static" else idx
    rng = np.random.default_rng([seed, map_key, attempt])
    side = spec.side_km
    name = f"{spec.name}-{spec.env}-s{seed}"
    if spec.suite == "maze":
        segs, ms, mg = _maze(int(spec.env[1:]) - 1, rng)
        walls = [o for p, q in segs for o in _wall(p, q, rng)]
        return _mapping(name, side, ms, mg, walls)
    if spec.suite == "static" and spec.env == "E5":
        pairs = _shared_pairs(rng, side)
        keep = [(p[0], p[1]) for pr in pairs for p in pr]
        obs = generate_env("E5", spec.n_obstacles, side, rng, keep)
        ps, pg = pairs[spec.pair]
        return _mapping(name, side, ps, pg, obs)
    s, g = _corner_pair(rng, side)
    keep_sg = [(s[0], s[1]), (g[0], g[1])]
    if spec.suite == "unknown":
        obs = generate_env(spec.env, spec.n_obstacles, side, rng, keep_sg)
        return _mapping(name, side, s, g, [], obs)
    if spec.suite == "popup":
        obs = generate_env(spec.env, spec.n_obstacles, side, rng, keep_sg)
        base = _mapping(name, side, s, g, obs, [])
        base["unknown_obstacles"] = _popups(rng, spec, base)
        return base
    obs = generate_env(spec.env, spec.n_obstacles, side, rng, keep_sg)
    return _mapping(name, side, s, g, obs)


def generate(spec: InstanceSpec, seed: int, *,
             check: Callable[[dict[str, Any]], bool] = _has_path) -> BenchInstance:
    """The world of ``spec`` for ``seed``: deterministic, start/goal free, a path exists.

    >>> inst = generate(STATIC_INSTANCES[1], 0)
    >>> inst.name, len(inst.mapping["obstacles"]), inst.world().units
    ('C2-E2-s0', 10, 'km')
    """
    shared = spec.suite == "static" and spec.env == "E5"
    for attempt in range(_MAX_ATTEMPTS):
        mapping = _attempt(spec, seed, attempt)
        # A shared map must connect all four of its start/goal pairs.
        group = [_attempt(InstanceSpec(f"C{int(spec.name[1:]) - spec.pair + p}", spec.suite,
                                       spec.env, spec.n_obstacles, spec.side_km, p),
                          seed, attempt) for p in range(4)] if shared else [mapping]
        for m in group:
            world_from_mapping(m)  # start/goal in bounds and free (raises otherwise)
        if all(check(m) for m in group):
            return BenchInstance(spec, seed, mapping, attempt + 1)
    raise RuntimeError(f"no connected world for {spec.name} seed {seed} "
                       f"in {_MAX_ATTEMPTS} attempts")


def instances(suite: str) -> tuple[InstanceSpec, ...]:
    """The instance specs of a suite: ``static``, ``maze``, ``dynamic`` or ``all``."""
    table = {"static": STATIC_INSTANCES, "maze": MAZE_INSTANCES, "dynamic": DYNAMIC_INSTANCES}
    if suite == "all":
        return STATIC_INSTANCES + MAZE_INSTANCES + DYNAMIC_INSTANCES
    if suite not in table:
        raise ValueError(f"suite must be one of static, maze, dynamic, all, got {suite!r}")
    return table[suite]


# -- world-file text -------------------------------------------------------------------------
def _num(v: float) -> str:
    f = float(v)
    return str(int(f)) if f.is_integer() else repr(round(f, 3))


def _obs_line(o: Obs) -> str:
    parts = [f"center: [{_num(o['center'][0])}, {_num(o['center'][1])}]",
             f"a: {_num(o['a'])}", f"b: {_num(o['b'])}"]
    if "theta_deg" in o:
        parts.append(f"theta_deg: {_num(o['theta_deg'])}")
    return "  - {" + ", ".join(parts) + "}"


def to_yaml(mapping: dict[str, Any], *, comment: str = "") -> str:
    """The world-file text of a generated mapping (flow-style YAML, one obstacle a line).

    >>> print(to_yaml({"name": "t", "units": "km", "bounds": [0, 0, 10, 10], "r_safe": 0.5,
    ...     "start": [1, 1], "goal": [9, 9], "obstacles": [{"center": [5, 5], "a": 1, "b": 1}]}))
    name: t
    units: km
    bounds: [0, 0, 10, 10]
    r_safe: 0.5
    start: [1, 1]
    goal: [9, 9]
    obstacles:
      - {center: [5, 5], a: 1, b: 1}
    <BLANKLINE>
    """
    lines = [f"# {c}" for c in comment.splitlines() if comment]
    lines += [f"name: {mapping['name']}", f"units: {mapping['units']}",
              "bounds: [" + ", ".join(_num(v) for v in mapping["bounds"]) + "]",
              f"r_safe: {_num(mapping['r_safe'])}",
              f"start: [{_num(mapping['start'][0])}, {_num(mapping['start'][1])}]",
              f"goal: [{_num(mapping['goal'][0])}, {_num(mapping['goal'][1])}]"]
    for key in ("obstacles", "unknown_obstacles"):
        if key not in mapping:
            continue
        items = mapping[key]
        if not items:
            lines.append(f"{key}: []")
            continue
        lines.append(f"{key}:")
        lines.extend(_obs_line(o) for o in items)
    return "\n".join(lines) + "\n"
