r"""Make the smoothed route flyable: repair clearance and turn radius at the corners.

The paper's plain B-spline (waypoints as control points) cuts every corner: at a corner ``P``
between neighbours ``X`` and ``Y`` the curve passes through ``(X + 4P + Y) / 6``. At a
tangent-intersection waypoint the obstacle sits inside the corner, so the plain curve usually
enters it. :func:`flyable_path` keeps the plain curve when it passes; otherwise it rebuilds
the control polygon corner by corner.

**Fillet corners.** At a corner with unit leg directions ``u_in``, ``u_out`` and deflection
``phi``, take the circle of radius ``rho`` tangent to both legs (tangent length
``T = rho tan(phi/2)``), split its arc into ``m = ceil(phi / MAX_STEP_RAD)`` equal steps
``delta = phi / m`` and use the vertices ``W_1..W_m`` of the arc's circumscribed (tangent)
polygon as control points (for ``m = 1`` that is ``P`` itself). Two more control points on
each leg, ``L_1 = W_1 - s u_in``, ``L_2 = W_1 - 2 s u_in`` and ``M_1, M_2`` after ``W_m``, with
``s = 2 rho tan(delta/2)`` (the polygon's edge), make every B-spline window outside the turn
collinear, so:

* the curve runs *exactly* along the legs between corners (the legs are the planner's
  verified collision-free segments), and each turn is local: it depends on ``L_2 .. M_2``
  only and occupies ``rho (tan(phi/2) + 3 tan(delta/2))`` of each leg;
* the turn is the homothetic image (centre ``P``, ratio ``rho``) of one fixed curve, so its
  minimum radius is ``g rho`` (``g`` is ~``cos(delta/2)``, computed exactly) and the region it
  cuts off the corner grows monotonically with ``rho``.

For each corner: ``rho_req = R_min / g`` meets the turn radius; ``rho_clear`` (bisection) is
the largest radius whose turn, and every chord of it at the sample spacing ``h``, stays out
of every inflated obstacle (so the emitted polyline also satisfies eq. 2);
``rho_cap`` is this corner's share of its two legs (shared with the neighbouring corners in
proportion to what each needs). The radius used is ``min(rho_hi, 1.25 rho_req)`` with
``rho_hi = min(rho_clear, rho_cap)`` (``rho_hi / 4`` without a turn limit): a 25% turn-radius
margin when there is room, never beyond what clearance and legs allow, and no wider than
needed, so the curve stays close to the planned route.

**Cleaning.** Straight-through corners, and near-reversals (179 degrees or more, where no
fillet fits) whose neighbours see each other, are dropped first; a route that retraces
itself is thereby cut short (the new leg lies on the old ones).

**Merging.** Where two consecutive corners' common leg is too short for both turns at
``1.5 rho_req``, or where one of them lies closer to an obstacle than its own fillet would
cut (a vertex of the optimal planner's polygonal arcs hugging an ellipse), the two are
replaced by the point where the outer legs' lines meet, if the new legs are free and in
bounds. Along a polygonal arc this repeats until the arc is one corner whose legs stay
tangent to the ellipse: its fillet no longer hugs the ellipse but turns inside the corner.

**Pushing.** Where clearance is the limit (``rho_clear < rho_req``: a turn around an
obstacle whose boundary curves more tightly than the vehicle can turn), the corner is moved
outward along its bisector, in growing steps then by bisection, until its new legs (checked
collision-free and in bounds) leave room for ``1.5 rho_req`` (so the radius used keeps some
clearance), else for ``rho_req``; the neighbours are then recomputed. Sharp corners (over
90 degrees) that still lack the legs for their turn are dropped if their neighbours see each
other, and the corners are planned again.

**Limits.** Corners whose legs are too short for the required turn and that can be neither
merged nor dropped (S-bends between close obstacles, sharp turns next to the start or goal,
hairpins of the route), or pushed (the pushed legs would hit another obstacle or leave the
bounds), keep the best radius available, and the turn-radius check then fails with its
location. Where corners are dropped or merged the curve leaves the planned route (always
for a shorter or outward path). The final curve is always verified by the caller
(:mod:`mission.constraints`): this module proposes, it does not certify.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.constraints import curve_clearance, ellipse_distance, eq2_violation
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.smoothing import BSplineCurve, SmoothedPath, sample, smooth

__all__ = ["MAX_STEP_RAD", "CornerRepair", "Flyable", "flyable_path"]

#: Largest arc step of a fillet's tangent polygon (10 degrees).
MAX_STEP_RAD = math.radians(10.0)
_MIN_TURN_RAD = 1e-7
_STRAIGHT_M = 1e-4
_MIN_STEP_M = 1.0
_MAX_TURN_RAD = math.radians(179.0)
_MAX_MERGED_TURN_RAD = math.radians(170.0)
_RADIUS_MARGIN = 1.25
_PUSH_TARGET = 1.5
_MIN_PUSH_RADIUS = 1e-3  # with no turn limit, push until some fillet fits
_MIN_SHARE = 0.25
_BISECT = 24
_MAX_LOOKAHEAD = 5
_CALL_POINTS = 1500.0
_PUSH_STEPS = 24
_PUSH_GROWTH = 1.5
_LOCAL_SAMPLES = 24
_SHRINK = 1e-3
_MERGE_FACTOR = 1.5
_PROBE_STRIDE = 8
_PROBE_CHUNK = 256


@dataclass(frozen=True, slots=True)
class CornerRepair:
    """How one corner of the repaired control polygon was built.

    ``point_m`` is the corner (after merging and pushing), ``turn_rad`` its deflection,
    ``fillet_radius_m`` the radius used, ``required_radius_m`` the radius that meets the
    turn limit, ``max_radius_m`` the largest allowed by clearance and legs, ``pushed_m`` how
    far it was moved outward and ``merged`` how many route corners it replaces.
    """

    point_m: Point
    turn_rad: float
    fillet_radius_m: float
    required_radius_m: float
    max_radius_m: float
    pushed_m: float
    merged: int


@dataclass(frozen=True, eq=False)
class Flyable:
    """A smoothed curve proposed for a route.

    ``method`` is ``"plain"`` (the paper's B-spline of the waypoints) or ``"fillet"``
    (repaired); ``polygon_m`` (read-only, shape (n, 2)) is the corner polygon the fillets
    were built on (the route itself for ``"plain"``), ``corners`` describes each corner and
    ``dropped`` counts the route corners left out (reversals and shortcuts).
    """

    path: SmoothedPath
    method: str
    corners: tuple[CornerRepair, ...]
    polygon_m: FloatArray
    dropped: int = 0

    @property
    def repaired(self) -> bool:
        """True when the plain curve did not pass and the corners were rebuilt."""
        return self.method != "plain"


# -- corner geometry ---------------------------------------------------------------------
def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / math.hypot(float(v[0]), float(v[1])))


def _turn(u_in: FloatArray, u_out: FloatArray) -> float:
    """Signed deflection from ``u_in`` to ``u_out`` (positive: left turn)."""
    cross = float(u_in[0] * u_out[1] - u_in[1] * u_out[0])
    dot = float(u_in @ u_out)
    return math.atan2(cross, dot)


def _steps(phi: float) -> int:
    return max(1, math.ceil(phi / MAX_STEP_RAD - 1e-12))


def _occupancy(phi: float) -> float:
    """Leg length per unit fillet radius taken by a turn of ``phi`` on each leg."""
    delta = phi / _steps(phi)
    return math.tan(phi / 2.0) + 3.0 * math.tan(delta / 2.0)


def _fillet_points(p: FloatArray, u_in: FloatArray, u_out: FloatArray, signed_phi: float,
                   rho: float) -> FloatArray:
    """Control points ``L_2, L_1, W_1..W_m, M_1, M_2`` of a fillet of radius ``rho``."""
    phi = abs(signed_phi)
    m = _steps(phi)
    delta = phi / m
    sign = 1.0 if signed_phi > 0.0 else -1.0
    normal = sign * np.array([-u_in[1], u_in[0]])  # towards the inside of the turn
    tangent_pt = p - rho * math.tan(phi / 2.0) * u_in
    centre = tangent_pt + rho * normal
    ang0 = math.atan2(-normal[1], -normal[0])  # direction centre -> tangent point
    ang = ang0 + sign * (np.arange(m) + 0.5) * delta
    r = rho / math.cos(delta / 2.0)
    w = centre + r * np.column_stack((np.cos(ang), np.sin(ang)))
    s = 2.0 * rho * math.tan(delta / 2.0)
    lead = np.array([w[0] - 2.0 * s * u_in, w[0] - s * u_in])
    tail = np.array([w[-1] + s * u_out, w[-1] + 2.0 * s * u_out])
    return np.concatenate((lead, w, tail))


def _radius_factor(phi: float) -> float:
    """``g``: minimum turn radius of a unit fillet turn of ``phi``.

    One step (``m = 1``) is the two-point corner ``L_2, L_1, P, M_1, M_2`` with spacing
    ``d = 2 tan(phi/2)``, whose curvature peaks at the knot at ``P``:
    ``R = d cos^2(phi/2) / (2 sin(phi/2)) = cos(phi/2)``. For more steps the curve's maximum
    curvature is found numerically (cached per micro-radian of ``phi``).
    """
    if _steps(phi) == 1:
        return math.cos(phi / 2.0)
    return _radius_factor_numeric(round(phi, 6))


@functools.lru_cache(maxsize=8192)
def _radius_factor_numeric(phi: float) -> float:
    pts = _fillet_points(np.zeros(2), np.array([1.0, 0.0]),
                         np.array([math.cos(phi), math.sin(phi)]), phi, 1.0)
    kmax, _tau = BSplineCurve.from_control(pts).max_curvature()
    return 1.0 / kmax if kmax > 0.0 else math.inf


@dataclass
class _Corner:
    p: FloatArray
    u_in: FloatArray
    u_out: FloatArray
    phi: float  # signed
    leg_in: float
    leg_out: float
    g: float
    rho_req: float

    @property
    def need_m(self) -> float:
        """Leg length (each side) the turn needs at the required radius."""
        return self.rho_req * _occupancy(abs(self.phi))


def _corner(poly: list[FloatArray], i: int, min_radius_m: float) -> _Corner:
    d_in = poly[i] - poly[i - 1]
    d_out = poly[i + 1] - poly[i]
    u_in, u_out = _unit(d_in), _unit(d_out)
    phi = _turn(u_in, u_out)
    leg_in, leg_out = float(np.hypot(*d_in)), float(np.hypot(*d_out))
    if abs(phi) * max(leg_in, leg_out) < _STRAIGHT_M:
        # So nearly straight that a window through P strays less than _STRAIGHT_M from the
        # legs; a fillet this small would only be rounding noise.
        phi = 0.0
    if abs(phi) <= _MIN_TURN_RAD:
        g = math.inf  # straight through
    elif abs(phi) >= _MAX_TURN_RAD:
        g = 0.0  # a near-reversal: no fillet fits
    else:
        g = _radius_factor(abs(phi))
    if g <= 0.0:
        rho_req = math.inf if min_radius_m > 0.0 else 0.0
    else:
        rho_req = min_radius_m / g if math.isfinite(g) else 0.0
    return _Corner(poly[i], u_in, u_out, phi, leg_in, leg_out, g, rho_req)


# -- local tests -------------------------------------------------------------------------
class _Local:
    """The obstacles near one corner and the clearance test of its fillet turn.

    A fillet of radius ``rho`` is the image of the unit fillet under the homothety of centre
    ``P`` and ratio ``rho``, so the unit turn is sampled once and each test only scales it.
    The test checks, against the nearby obstacles:

    * the region between the corner and the curve (it grows monotonically with ``rho``)
      holds no obstacle's centre: an obstacle swallowed whole, the curve passing on its far
      side, counts as hit, which keeps the test monotone for the bisection;
    * the curve's samples (``_LOCAL_SAMPLES`` per segment, equally spaced in arc length)
      satisfy eq. (2);
    * every chord of arc length ``h`` (the emitted sample spacing) that starts or ends at
      a sample enters no obstacle (exact segment test; the curve continues straight along
      the legs beyond the turn), so the emitted polyline's chords are clear whatever their
      phase, to within the sampling of the phase. Only the chords of samples within ``h``
      of an obstacle can enter one (:meth:`_within_chord`), so only they are built.
    """

    def __init__(self, obstacles: EllipseArray, c: _Corner, reach_m: float,
                 spacing_m: float) -> None:
        tri = np.array([c.p, c.p - reach_m * c.u_in, c.p + reach_m * c.u_out])
        lo, hi = tri.min(axis=0), tri.max(axis=0)
        gx = np.maximum(np.maximum(lo[0] - obstacles.cx, obstacles.cx - hi[0]), 0.0)
        gy = np.maximum(np.maximum(lo[1] - obstacles.cy, obstacles.cy - hi[1]), 0.0)
        near = np.nonzero(np.hypot(gx, gy) <= obstacles.radius * (1.0 + 1e-9))[0]
        self.near = obstacles.subset(near)
        self.p = c.p
        self.u_in, self.u_out = c.u_in, c.u_out
        unit = _fillet_points(np.zeros(2), c.u_in, c.u_out, c.phi, 1.0)
        self.curve = BSplineCurve.from_control(unit)
        self.length = self.curve.length_m()
        self.arc = np.linspace(0.0, self.length, _LOCAL_SAMPLES * self.curve.n_segments + 1)
        self.unit_pts = self._unit_at(self.arc)
        self.spacing = spacing_m
        self.min_axis = np.minimum(self.near.a, self.near.b)
        self.chord_points = 0.0  # chord end points built per radius tested (last batch)

    def _unit_at(self, s: FloatArray) -> FloatArray:
        """Unit-fillet points at arc lengths ``s``; straight along the legs outside it."""
        inside = self.curve.point(*self.curve.split(self.curve.tau_at_arc(s)))
        start, end = self.curve.control_m[0], self.curve.control_m[-1]
        before = start + np.minimum(s, 0.0)[:, None] * self.u_in
        after = end + np.maximum(s - self.length, 0.0)[:, None] * self.u_out
        out = np.where((s < 0.0)[:, None], before, inside)
        return np.asarray(np.where((s > self.length)[:, None], after, out))

    def clear(self, rho: float) -> bool:
        """Whether the turn of radius ``rho`` passes the test (see the class docstring)."""
        return bool(self.clear_many(np.array([rho], dtype=float))[0])

    def clear_many(self, rhos: FloatArray) -> NDArray[np.bool_]:
        """:meth:`clear` for each radius of ``rhos`` (shape (r,)) in one vectorised pass;
        each answer is computed with the same operations as a single test."""
        rhos = np.asarray(rhos, dtype=float)
        ok = np.ones(len(rhos), dtype=bool)
        if len(self.near) == 0:
            return ok
        pts = self.p + rhos[:, None, None] * self.unit_pts  # (r, m, 2)
        rings = np.concatenate((np.broadcast_to(self.p, (len(rhos), 1, 2)), pts), axis=1)
        centres = np.column_stack((self.near.cx, self.near.cy))
        ok &= ~_inside_polygons(centres, rings).any(axis=1)
        values = self.near.values(pts.reshape(-1, 2)).reshape(len(rhos), len(self.arc), -1)
        ok &= ~(values < 1.0).any(axis=(1, 2))
        live = np.nonzero(ok)[0]
        which, idx = np.nonzero(self._within_chord(values[live]))
        if len(live) > 0:
            self.chord_points = 2.0 * len(idx) / len(live)
        if len(idx) == 0:
            return ok
        rho = rhos[live[which]]
        step = self.spacing / rho
        arc = self.arc[idx]
        scale = np.concatenate((rho, rho))[:, None]
        shifted = self.p + scale * self._unit_at(np.concatenate((arc - step, arc + step)))
        sub = pts[live[which], idx]
        starts = np.vstack((shifted[:len(idx)], sub))
        ends = np.vstack((sub, shifted[len(idx):]))
        hits = self.near.segments_hit_matrix(starts, ends).any(axis=1)
        hit = np.zeros(len(live), dtype=bool)
        np.logical_or.at(hit, np.concatenate((which, which)), hits)
        ok[live[hit]] = False
        return ok

    def _within_chord(self, values: FloatArray) -> NDArray[np.bool_]:
        """Samples (outside every obstacle, eq. 2 ``values`` shape (..., m, K)) that an
        obstacle may lie within one chord length ``h`` of, shape (..., m).

        A chord of arc length ``h`` from a sample stays in the disc of radius ``h`` around
        it. Outside an ellipse, with ``s = sqrt(eq. 2 value)``, the distance to it is at
        least ``(s - 1) min(a, b)`` (the gap between the ellipse and its homothetic copy
        through the point), so a sample whose bound exceeds ``h`` (with a 1e-6 relative
        margin for rounding) for every obstacle has no chord that can enter one: skipping
        its chords leaves the test's answer unchanged.
        """
        lower = (np.sqrt(values) - 1.0) * self.min_axis
        return np.asarray((lower <= self.spacing * (1.0 + 1e-6)).any(axis=-1))


def _inside_polygons(points: FloatArray, rings: FloatArray) -> np.ndarray:
    """Even-odd test of ``points`` (k, 2) against each closed polygon of ``rings``
    (r, m, 2), shape (r, k)."""
    x, y = points[None, :, 0:1], points[None, :, 1:2]
    x0, y0 = rings[:, None, :, 0], rings[:, None, :, 1]
    x1, y1 = np.roll(x0, -1, axis=-1), np.roll(y0, -1, axis=-1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.asarray(((crosses & (x < xi)).sum(axis=-1) % 2) == 1)


def _lookahead(chord_points: float) -> int:
    """Halvings to batch per call when each radius tested builds ``chord_points`` chord end
    points: the ``k`` in 1.._MAX_LOOKAHEAD with the least cost per halving,
    ``(_CALL_POINTS + (2^k - 1) chord_points) / k``, a call costing about as much as
    ``_CALL_POINTS`` chord points.

    >>> _lookahead(0.0), _lookahead(100.0), _lookahead(400.0), _lookahead(5000.0)
    (5, 3, 2, 1)
    """
    def cost(k: int) -> float:
        return float(_CALL_POINTS + (2**k - 1) * chord_points) / k

    return min(range(1, _MAX_LOOKAHEAD + 1), key=cost)


def _max_clear_radius(local: _Local, cap: float) -> float:
    """The largest radius in (0, cap] whose turn passes :meth:`_Local.clear` (0 if none),
    shrunk by a hair so the continuous curve keeps strictly off the obstacles.

    Bisection from ``[cap 1e-6, cap]``, ``_BISECT`` halvings. The tests are batched: one
    :meth:`_Local.clear_many` call answers the ``2^k - 1`` midpoints the next ``k``
    halvings may ask for (both outcomes of each test not yet known), then the halvings are
    replayed in order, so the result is the sequential bisection's, bit for bit; ``k``
    (:func:`_lookahead`) trades the calls saved against the chords built for nothing.
    """
    if cap <= 0.0:
        return 0.0
    lo, hi = cap * 1e-6, cap
    ends = local.clear_many(np.array([cap, lo]))
    if ends[0]:
        return cap
    if not ends[1]:
        return 0.0
    done = 0
    while done < _BISECT:
        depth = min(_lookahead(local.chord_points), _BISECT - done)
        los, his = np.array([lo]), np.array([hi])
        levels = []  # midpoints of level k: 2^k candidates, row 2 r + b after outcome b of r
        for _ in range(depth):
            mids = 0.5 * (los + his)
            levels.append(mids)
            los = np.stack((los, mids), axis=1).ravel()
            his = np.stack((mids, his), axis=1).ravel()
        ok = local.clear_many(np.concatenate(levels))
        code, start = 0, 0
        for mids in levels:
            passed = bool(ok[start + code])
            if passed:
                lo = float(mids[code])
            else:
                hi = float(mids[code])
            start += len(mids)
            code = 2 * code + int(passed)
        done += depth
    return lo * (1.0 - _SHRINK)


# -- polygon edits -----------------------------------------------------------------------
def _segment_free(obstacles: EllipseArray, p: FloatArray, q: FloatArray,
                  bounds_m: tuple[float, float, float, float] | None) -> bool:
    if bounds_m is not None:
        x0, y0, x1, y1 = bounds_m
        for pt in (p, q):
            if not (x0 <= pt[0] <= x1 and y0 <= pt[1] <= y1):
                return False
    if len(obstacles) == 0:
        return True
    # (the batch test prunes by bounding boxes first; same answer as segment_hits(...).any())
    return not bool(obstacles.segments_hit_any(p[None, :], q[None, :])[0])


def _closer_than(obstacles: EllipseArray, p: FloatArray, need_m: float) -> bool:
    """Whether the signed distance from ``p`` to the nearest obstacle is below ``need_m``
    (>= 0).

    Decided by bounds where they settle it: a point inside is closer; outside, with
    ``s = sqrt(eq. 2 value)``, the distance lies between ``(s - 1) min(a, b)`` (the ellipse
    grown by that much lies inside its homothetic copy through ``p``) and the distance
    ``|p - c| (1 - 1/s)`` to the boundary along the ray from the centre; only the obstacles
    those leave undecided get the exact distance (:func:`ellipse_distance`).
    """
    if len(obstacles) == 0:
        return False
    r = np.hypot(p[0] - obstacles.cx, p[1] - obstacles.cy)
    near = np.nonzero(r - obstacles.radius <= need_m)[0]
    if len(near) == 0:
        return False
    dx, dy = p[0] - obstacles.cx[near], p[1] - obstacles.cy[near]
    cs, sn = obstacles.cos[near], obstacles.sin[near]
    u = (dx * cs + dy * sn) * obstacles.inv_a[near]
    v = (dy * cs - dx * sn) * obstacles.inv_b[near]
    value = u * u + v * v
    if (value < 1.0).any():
        return True
    root = np.sqrt(value)
    upper = r[near] * (1.0 - 1.0 / root)
    if (upper < need_m).any():
        return True
    lower = (root - 1.0) * np.minimum(obstacles.a[near], obstacles.b[near])
    open_ = near[lower < need_m]
    if len(open_) == 0:
        return False
    pts = np.repeat(p[None, :], len(open_), axis=0)
    return bool(ellipse_distance(pts, obstacles, open_).min() < need_m)


def _tight(c: _Corner, obstacles: EllipseArray, spacing_m: float) -> bool:
    """True when the corner is too close to an obstacle for its own fillet at the required
    radius: the gap is smaller than the fillet's cut plus an emitted chord's sagitta."""
    if not math.isfinite(c.rho_req):
        return False
    phi = abs(c.phi)
    cut = c.rho_req * (1.0 / max(math.cos(phi / 2.0), 1e-9) - 1.0)
    sagitta = spacing_m * phi / 4.0
    if c.rho_req > 0.0:
        sagitta = min(sagitta, spacing_m**2 / (8.0 * c.rho_req))
    need = 2.0 * cut + sagitta
    return _closer_than(obstacles, c.p, need)


def _merge(poly: list[FloatArray], merged: list[int], obstacles: EllipseArray,
           min_radius_m: float, spacing_m: float,
           bounds_m: tuple[float, float, float, float] | None) -> None:
    """Merge consecutive corners (in place) where their common leg is too short for both
    turns, or where one of them hugs an obstacle too closely for its own fillet
    (:func:`_tight`): both are replaced by the point where the outer legs' lines meet (on
    those legs or their extensions; the new legs checked free and in bounds)."""
    tight: dict[tuple[float, float], bool] = {}
    free: dict[tuple[float, ...], bool] = {}
    known: dict[tuple[float, ...], _Corner] = {}

    def is_tight(c: _Corner) -> bool:
        key = (float(c.p[0]), float(c.p[1]))
        if key not in tight:
            tight[key] = _tight(c, obstacles, spacing_m)
        return tight[key]

    def is_free(p: FloatArray, q: FloatArray) -> bool:
        # Each pass re-examines the same pairs away from the last merge: test each leg once.
        key = (float(p[0]), float(p[1]), float(q[0]), float(q[1]))
        if key not in free:
            free[key] = _segment_free(obstacles, p, q, bounds_m)
        return free[key]

    def corner(i: int) -> _Corner:
        key = tuple(float(v) for v in np.concatenate(poly[i - 1:i + 2]))
        if key not in known:
            known[key] = _corner(poly, i, min_radius_m)
        return known[key]

    while True:
        corners = [corner(i) for i in range(1, len(poly) - 1)]
        best: tuple[float, int, FloatArray] | None = None
        for j in range(len(corners) - 1):
            a, b = corners[j], corners[j + 1]
            if abs(a.phi) <= _MIN_TURN_RAD or abs(b.phi) <= _MIN_TURN_RAD:
                continue
            if abs(a.phi + b.phi) >= _MAX_MERGED_TURN_RAD:
                continue
            if (_MERGE_FACTOR * (a.need_m + b.need_m) <= a.leg_out
                    and not is_tight(a) and not is_tight(b)):
                continue
            # X = a.p + alpha u_in = b.p - beta u_out.
            mat = np.column_stack((a.u_in, b.u_out))
            det = float(np.linalg.det(mat))
            if abs(det) < 1e-12:
                continue
            alpha, beta = np.linalg.solve(mat, b.p - a.p)
            # X may lie behind a corner (an opposite, tiny turn), but on the outer legs.
            if alpha <= -0.999 * a.leg_in or beta <= -0.999 * b.leg_out:
                continue
            x = a.p + alpha * a.u_in
            before, after = poly[j], poly[j + 3]
            if not (is_free(before, x) and is_free(x, after)):
                continue
            if best is None or a.leg_out < best[0]:
                best = (a.leg_out, j + 1, x)
        if best is None:
            return
        _, i, x = best
        poly[i:i + 2] = [x]
        merged[i:i + 2] = [merged[i] + merged[i + 1]]


def _drop_corner(poly: list[FloatArray], merged: list[int], i: int, obstacles: EllipseArray,
                 bounds_m: tuple[float, float, float, float] | None,
                 pushed: list[float] | None = None) -> bool:
    """Remove corner ``i`` when its neighbours see each other (in place)."""
    if not _segment_free(obstacles, poly[i - 1], poly[i + 1], bounds_m):
        return False
    del poly[i]
    del merged[i]
    if pushed is not None:
        del pushed[i]
    return True


def _drop_reversals(poly: list[FloatArray], merged: list[int], obstacles: EllipseArray,
                    min_radius_m: float, bounds_m: tuple[float, float, float, float] | None,
                    pushed: list[float] | None = None) -> None:
    """Drop straight-through corners, and near-reversals (no fillet fits a turn of 179
    degrees or more) whose neighbours see each other; for a straight-through point or an
    exact reversal the new leg lies on the old ones."""
    i = 1
    while i < len(poly) - 1:
        c = _corner(poly, i, min_radius_m)
        if ((abs(c.phi) <= _MIN_TURN_RAD or abs(c.phi) >= _MAX_TURN_RAD)
                and _drop_corner(poly, merged, i, obstacles, bounds_m, pushed)):
            i = max(i - 1, 1)
            continue
        i += 1


def _shares(corners: list[_Corner]) -> list[tuple[float, float]]:
    """Each corner's share of its incoming and outgoing legs (metres)."""
    want = [c.need_m * _RADIUS_MARGIN if abs(c.phi) > _MIN_TURN_RAD else 0.0 for c in corners]
    n = len(corners)
    out: list[tuple[float, float]] = []
    for i, c in enumerate(corners):
        shares = []
        for leg, other in ((c.leg_in, i - 1), (c.leg_out, i + 1)):
            if not 0 <= other < n or abs(corners[other].phi) <= _MIN_TURN_RAD:
                shares.append(leg)  # the start, the goal or a straight-through point
                continue
            mine, theirs = min(want[i], leg), min(want[other], leg)
            total = mine + theirs
            if total <= 0.0:
                shares.append(leg / 2.0)
            elif total <= leg:
                shares.append(mine + (leg - total) / 2.0)
            else:
                shares.append(leg * mine / total)
        out.append((shares[0], shares[1]))
    return out


@dataclass
class _Plan:
    rho: float
    rho_hi: float
    rho_clear: float
    rho_cap: float


def _plan_corners(poly: list[FloatArray], obstacles: EllipseArray, min_radius_m: float,
                  spacing_m: float, *, previous: list[_Plan] | None = None,
                  dirty: range | None = None) -> tuple[list[_Corner], list[_Plan]]:
    """Geometry and fillet radius of every corner; with ``previous``, only the corners in
    ``dirty`` (indices into the corner list) are recomputed."""
    corners = [_corner(poly, i, min_radius_m) for i in range(1, len(poly) - 1)]
    plans: list[_Plan] = []
    for j, (c, (s_in, s_out)) in enumerate(zip(corners, _shares(corners), strict=True)):
        phi = abs(c.phi)
        if previous is not None and dirty is not None and j not in dirty:
            plans.append(previous[j])
            continue
        if phi <= _MIN_TURN_RAD or phi >= _MAX_TURN_RAD:
            plans.append(_Plan(0.0, 0.0, 0.0, 0.0))
            continue
        occ = _occupancy(phi)
        cap = min(s_in, s_out) / occ if math.isfinite(occ) and occ > 0.0 else 0.0
        local = _Local(obstacles, c, min(s_in, s_out) * 1.01, spacing_m)
        rho_clear = _max_clear_radius(local, cap)
        rho_hi = min(rho_clear, cap)
        # Stay close to the route: the required radius plus a margin, when there is room;
        # with no turn limit, a quarter of the admissible fillet.
        want = _RADIUS_MARGIN * c.rho_req if c.rho_req > 0.0 else _MIN_SHARE * rho_hi
        # Keep the fillet's control points at least _MIN_STEP_M apart where there is room:
        # a turn of a micro-radian with millimetre spacing is rounding noise to the spline.
        want = max(want, _MIN_STEP_M / (2.0 * math.tan(phi / _steps(phi) / 2.0)))
        rho = min(rho_hi, want)
        plans.append(_Plan(rho, rho_hi, rho_clear, cap))
    return corners, plans


def _try_push(poly: list[FloatArray], i: int, c: _Corner, obstacles: EllipseArray,
              min_radius_m: float, spacing_m: float,
              bounds_m: tuple[float, float, float, float] | None) -> float:
    """Move corner ``i`` outward along its bisector until it has room for
    ``_PUSH_TARGET * rho_req`` (or, failing that, for ``rho_req``); returns the distance
    moved (0.0 when no push works)."""
    out = c.u_in - c.u_out
    norm = math.hypot(float(out[0]), float(out[1]))
    if norm <= 1e-12:
        return 0.0
    w = out / norm
    phi = abs(c.phi)
    step = max(c.rho_req * (1.0 / max(math.cos(phi / 2.0), 1e-6) - 1.0) * 0.1, 1e-3)
    original = poly[i]

    def fits(dist: float, factor: float) -> bool:
        cand = original + dist * w
        if not (_segment_free(obstacles, poly[i - 1], cand, bounds_m)
                and _segment_free(obstacles, cand, poly[i + 1], bounds_m)
                and not obstacles.containing(float(cand[0]), float(cand[1])).any()):
            return False
        poly[i] = cand
        try:
            corners = [_corner(poly, j, min_radius_m) for j in range(1, len(poly) - 1)]
            cc = corners[i - 1]
            s_in, s_out = _shares(corners)[i - 1]
            cap = min(s_in, s_out) / _occupancy(abs(cc.phi))
            target = max(factor * cc.rho_req, _MIN_PUSH_RADIUS * cap)
            return cap >= target and _Local(obstacles, cc, min(s_in, s_out) * 1.01,
                                            spacing_m).clear(target)
        finally:
            poly[i] = original

    first = step
    for factor in (_PUSH_TARGET, 1.0):
        prev, step = 0.0, first
        for _ in range(_PUSH_STEPS):
            if fits(step, factor):
                lo, hi = prev, step  # shrink the push to (nearly) the smallest that fits
                for _ in range(8):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if fits(mid, factor) else (mid, hi)
                poly[i] = original + hi * w
                return hi
            prev = step
            step *= _PUSH_GROWTH
    return 0.0


def _push_all(poly: list[FloatArray], pushed: list[float], obstacles: EllipseArray,
              min_radius_m: float, spacing_m: float,
              bounds_m: tuple[float, float, float, float] | None
              ) -> tuple[list[_Corner], list[_Plan]]:
    """Plan every corner, pushing clearance-limited ones outward (worst first, in place);
    ``pushed[i]`` accumulates corner i's push (-1 marks a corner given up on)."""
    corners, plans = _plan_corners(poly, obstacles, min_radius_m, spacing_m)
    for _ in range(2 * len(poly) + 2):
        worst, worst_ratio = -1, 0.0
        for j, (c, pl) in enumerate(zip(corners, plans, strict=True)):
            if pushed[j + 1] < 0.0 or abs(c.phi) <= _MIN_TURN_RAD or not math.isfinite(c.rho_req):
                continue
            # Clearance, not the legs, is what stops the required turn (or any turn at all).
            limited_by_clearance = (pl.rho_clear < c.rho_req <= pl.rho_cap
                                    or (pl.rho_clear <= 0.0 < pl.rho_cap))
            ratio = max(c.rho_req, 1e-12) / max(pl.rho_hi, 1e-12)
            if limited_by_clearance and ratio > worst_ratio:
                worst, worst_ratio = j, ratio
        if worst < 0:
            break
        i = worst + 1
        moved = _try_push(poly, i, corners[worst], obstacles, min_radius_m, spacing_m, bounds_m)
        if moved > 0.0:
            pushed[i] += moved
            # The push changed corner i and its neighbours' legs (and so their shares).
            corners, plans = _plan_corners(poly, obstacles, min_radius_m, spacing_m,
                                           previous=plans, dirty=range(worst - 2, worst + 3))
        else:
            pushed[i] = -1.0  # give up on this corner
    return corners, plans


def _vertex_inside(points: FloatArray, obstacles: EllipseArray, *, below: float) -> bool:
    """Whether some point (m, 2) has an eq. (2) left-hand side below ``below`` (<= 1) for
    some obstacle; chunk by chunk (stopping at the first such chunk) against the obstacles
    whose bounding circles meet the chunk's box (no other obstacle gives a value below 1)."""
    for lo in range(0, len(points), _PROBE_CHUNK):
        chunk = points[lo:lo + _PROBE_CHUNK]
        k = obstacles.near_box(chunk)
        if len(k) == 0:
            continue
        dx = chunk[:, :1] - obstacles.cx[k]
        dy = chunk[:, 1:2] - obstacles.cy[k]
        u = (dx * obstacles.cos[k] + dy * obstacles.sin[k]) * obstacles.inv_a[k]
        v = (dy * obstacles.cos[k] - dx * obstacles.sin[k]) * obstacles.inv_b[k]
        if (u * u + v * v < below).any():
            return True
    return False


def _surely_fails(curve: BSplineCurve, obstacles: EllipseArray, min_radius_m: float,
                  spacing_m: float) -> bool:
    """True when the curve sampled at ``spacing_m`` certainly fails :func:`_passes`, found
    without sampling all of it.

    The sampled path's minimum turn radius is at most ``1 / max_curvature`` of the curve;
    and eq. (2) on a polyline is at most its value at any vertex, so a probe of every
    ``_PROBE_STRIDE``-th sample (the same arc lengths, hence the same points, as the
    sampling) with a value below ``1 - 1e-9`` (a margin for rounding) fails the eq. (2)
    test. False means only that the probe could not tell.
    """
    kmax, _tau = curve.max_curvature()
    if kmax > 0.0 and 1.0 / kmax < min_radius_m:
        return True
    length = curve.length_m()
    n = max(2, math.ceil(length / spacing_m - 1e-9) + 1)
    arc = np.linspace(0.0, length, n)[1:-1:_PROBE_STRIDE]
    if len(arc) == 0 or len(obstacles) == 0:
        return False
    pts = curve.point(*curve.split(curve.tau_at_arc(arc)))
    return _vertex_inside(pts, obstacles, below=1.0 - 1e-9)


def _passes(path: SmoothedPath, obstacles: EllipseArray, min_radius_m: float) -> bool:
    if path.min_turn_radius_m < min_radius_m:
        return False
    if eq2_violation(path.points_m, obstacles)[0] < 1.0:
        return False
    return curve_clearance(path, obstacles).clearance_m >= 0.0


def flyable_path(
    route_m: FloatArray,
    obstacles: EllipseArray | list[Ellipse] | tuple[Ellipse, ...],
    *,
    min_turn_radius_m: float,
    spacing_m: float,
    bounds_m: tuple[float, float, float, float] | None = None,
) -> Flyable:
    """Smooth ``route_m`` (shape (n, 2), start to goal) into a curve that clears the inflated
    ``obstacles`` and turns no tighter than ``min_turn_radius_m``, repairing corners as
    described in the module docstring.

    The result is a proposal: the caller verifies it (clearance, eq. 2, radius).

    Examples
    --------
    >>> from mission.geometry import Ellipse
    >>> route = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0]])
    >>> flyable_path(route, [], min_turn_radius_m=200.0, spacing_m=10.0).method
    'plain'
    >>> inside_corner = [Ellipse(700.0, 300.0, 290.0, 290.0)]  # the plain curve cuts into it
    >>> fly = flyable_path(route, inside_corner, min_turn_radius_m=200.0, spacing_m=10.0)
    >>> fly.method, round(fly.path.min_turn_radius_m), round(fly.corners[0].fillet_radius_m)
    ('fillet', 250, 251)
    """
    arr = obstacles if isinstance(obstacles, EllipseArray) else EllipseArray(list(obstacles))
    route = np.asarray(route_m, dtype=float).reshape(-1, 2)
    plain_curve = BSplineCurve.from_control(route)
    if len(route) <= 2 or not _surely_fails(plain_curve, arr, min_turn_radius_m, spacing_m):
        plain = sample(plain_curve, spacing_m=spacing_m)
        if len(route) <= 2 or _passes(plain, arr, min_turn_radius_m):
            return Flyable(plain, "plain", (), plain.control_m, 0)

    poly = [p.copy() for p in plain_curve.control_m]
    merged = [1] * len(poly)
    n0 = len(poly)
    _drop_reversals(poly, merged, arr, min_turn_radius_m, bounds_m)
    dropped = n0 - len(poly)
    _merge(poly, merged, arr, min_turn_radius_m, spacing_m, bounds_m)
    n1 = len(poly)
    _drop_reversals(poly, merged, arr, min_turn_radius_m, bounds_m)  # merges can align legs
    dropped += n1 - len(poly)
    n1 = len(poly)
    pushed = [0.0] * len(poly)
    corners, plans = _push_all(poly, pushed, arr, min_turn_radius_m, spacing_m, bounds_m)
    # Sharp corners whose legs are too short even so: drop them where the neighbours see
    # each other (a local shortcut), then plan and push again.
    again = False
    for j in reversed(range(len(corners))):
        c, pl = corners[j], plans[j]
        if (abs(c.phi) > math.pi / 2.0 and pl.rho_hi < c.rho_req
                and _drop_corner(poly, merged, j + 1, arr, bounds_m, pushed)):
            again = True
    if again:
        _drop_reversals(poly, merged, arr, min_turn_radius_m, bounds_m, pushed)
        pushed = [max(p, 0.0) for p in pushed]  # corners given up on get another try
        corners, plans = _push_all(poly, pushed, arr, min_turn_radius_m, spacing_m, bounds_m)
    dropped += n1 - len(poly)

    control = [poly[0][None, :]]
    info: list[CornerRepair] = []
    for j, (c, pl) in enumerate(zip(corners, plans, strict=True)):
        i = j + 1
        if abs(c.phi) <= _MIN_TURN_RAD or pl.rho <= 0.0:
            control.append(c.p[None, :])
        else:
            control.append(_fillet_points(c.p, c.u_in, c.u_out, c.phi, pl.rho))
        info.append(CornerRepair((float(c.p[0]), float(c.p[1])), abs(c.phi), pl.rho,
                                 c.rho_req, pl.rho_hi, max(pushed[i], 0.0), merged[i]))
    control.append(poly[-1][None, :])
    path = smooth(np.concatenate(control), spacing_m=spacing_m)
    polygon = np.array(poly)
    polygon.setflags(write=False)
    return Flyable(path, "fillet", tuple(info), polygon, dropped)
