"""Section III flight constraints and the clearance of a smoothed curve.

Every check returns a :class:`Check` value ``(name, value, limit, ok, detail)``; names carry
their unit. The checks:

* ``route_length_m`` and ``smoothed_length_m`` <= ``max_range_m`` (eq. 4; the route as planned
  and the curve actually flown);
* ``min_leg_m``: the shortest leg of the route (first and last legs included) >= the minimum
  route leg length;
* ``min_turn_radius_m``: the smallest turn radius of the smoothed curve (over the continuous
  curve, see :mod:`mission.smoothing`) >= the vehicle's minimum turning radius;
* ``min_clearance_m``: the metric distance from the curve to the nearest inflated obstacle
  boundary, >= 0 (negative inside);
* ``eq2_min_value``: the densely sampled curve, taken as a polyline, satisfies eq. (2) for
  every inflated obstacle (minimum left-hand side >= 1, by
  :meth:`~mission.geometry.EllipseArray.polyline_min_value`);
* ``bounds_excursion_m``: how far the curve leaves the world's bounds, <= 0.

The clearance is a real distance: :func:`ellipse_distance` solves the point-to-ellipse
problem exactly (Eberly's reduction to one monotone root, found by vectorised bisection), and
:func:`curve_clearance` refines the closest samples to the continuous curve.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.geometry import EllipseArray, FloatArray, Point, path_length_m
from mission.smoothing import BSplineCurve, SmoothedPath
from mission.vehicle import VehicleProfile

__all__ = [
    "DENSE_SPACING_M",
    "Check",
    "Clearance",
    "check_bounds",
    "check_clearance",
    "check_eq2",
    "check_max_range",
    "check_min_leg",
    "check_min_turn_radius",
    "curve_clearance",
    "dense_samples",
    "ellipse_distance",
    "eq2_violation",
    "flight_checks",
]

#: Sample spacing used to verify a curve densely (capped at 50 000 samples per curve).
DENSE_SPACING_M = 2.0
_MAX_DENSE = 50_000
_CHUNK = 2048
_BISECT = 24
_NEWTON = 4
_REFINE_PAIRS = 4
_GOLDEN_ITERS = 28
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True, slots=True)
class Check:
    """One constraint check: ``ok`` says whether ``value`` meets ``limit``.

    >>> Check("min_leg_m", 120.0, 100.0, True)
    Check(name='min_leg_m', value=120.0, limit=100.0, ok=True, detail='')
    """

    name: str
    value: float
    limit: float
    ok: bool
    detail: str = ""


@dataclass(frozen=True, slots=True)
class Clearance:
    """The smallest distance from a curve to the inflated obstacles.

    ``clearance_m`` is signed (negative: the curve enters the obstacle), attained at
    ``point_m`` (global curve parameter ``tau``) against obstacle ``obstacle`` (index into
    the obstacle list; -1 and ``inf`` when there are none); ``sample`` is the index of the
    nearest sample of the path the clearance was computed for.
    """

    clearance_m: float
    obstacle: int
    point_m: Point
    tau: float
    sample: int


# -- point to ellipse distance -----------------------------------------------------------
def ellipse_distance(points: FloatArray, ellipses: EllipseArray,
                     index: NDArray[np.intp]) -> FloatArray:
    """Signed distance from each point to the boundary of its ellipse, shape (m,).

    ``points`` has shape (m, 2); ``index[i]`` names the ellipse of point ``i``. Positive
    outside, negative inside. Exact to rounding: in the ellipse's frame (first quadrant,
    ``e0 >= e1``) the nearest boundary point is ``(e0^2 y0 / (t + e0^2), e1^2 y1 /
    (t + e1^2))`` where ``t`` is the unique root of a decreasing function on a known bracket
    (Eberly, "Distance from a point to an ellipse"), found by bisection and polished by
    Newton steps kept inside the bracket.

    >>> from mission.geometry import Ellipse
    >>> arr = EllipseArray([Ellipse(0.0, 0.0, 2.0, 1.0, 0.0)])
    >>> ellipse_distance(np.array([[5.0, 0.0], [0.0, 3.0], [0.0, 0.5]]),
    ...                  arr, np.zeros(3, dtype=np.intp)).round(12).tolist()
    [3.0, 2.0, -0.5]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    idx = np.asarray(index, dtype=np.intp)
    dx = pts[:, 0] - ellipses.cx[idx]
    dy = pts[:, 1] - ellipses.cy[idx]
    c, s = ellipses.cos[idx], ellipses.sin[idx]
    u = np.abs(dx * c + dy * s)
    v = np.abs(dy * c - dx * s)
    a, b = ellipses.a[idx], ellipses.b[idx]
    swap = b > a
    e0, e1 = np.where(swap, b, a), np.where(swap, a, b)
    y0, y1 = np.where(swap, v, u), np.where(swap, u, v)
    # Normalise so e0 = 1 (conditioning).
    y0, y1, e1 = y0 / e0, y1 / e0, e1 / e0
    e1sq = e1 * e1
    inside = y0 * y0 + (y1 / e1) ** 2 < 1.0

    pos = y1 > 1e-12  # off the major axis (relative to e0 = 1)
    lo = np.where(pos, -e1sq + e1 * y1, 0.0)
    hi = np.where(pos, -e1sq + np.sqrt(y0 * y0 + e1sq * y1 * y1), 0.0)
    y0p, y1p, e1p = np.where(pos, y0, 0.0), np.where(pos, y1, 1.0), np.where(pos, e1, 1.0)
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        r0 = y0p / (mid + 1.0)
        r1 = e1p * y1p / (mid + e1p * e1p)
        f = r0 * r0 + r1 * r1 - 1.0
        lo = np.where(f > 0.0, mid, lo)
        hi = np.where(f > 0.0, hi, mid)
    t = 0.5 * (lo + hi)
    for _ in range(_NEWTON):  # polish inside the bracket (F is convex and decreasing)
        r0 = y0p / (t + 1.0)
        r1 = e1p * y1p / (t + e1p * e1p)
        f = r0 * r0 + r1 * r1 - 1.0
        df = -2.0 * (r0 * r0 / (t + 1.0) + r1 * r1 / (t + e1p * e1p))
        step = np.divide(f, df, out=np.zeros_like(f), where=df < 0.0)
        t = np.minimum(np.maximum(t - step, lo), hi)
    x0 = y0p / (t + 1.0)
    x1 = e1p * e1p * y1p / (t + e1p * e1p)
    d_pos = np.hypot(x0 - y0p, x1 - y1p)

    # On the major axis (y1 == 0): the nearest point is the vertex, or off-axis for
    # interior points close to the centre.
    denom = 1.0 - e1sq
    with np.errstate(divide="ignore", invalid="ignore"):
        xa = np.where(denom > 0.0, y0 / np.where(denom > 0.0, denom, 1.0), np.inf)
        off = (y0 < denom) & (xa < 1.0)
        xa = np.where(off, xa, 0.0)
        d_off = np.hypot(xa - y0, e1 * np.sqrt(np.maximum(1.0 - xa * xa, 0.0)))
    d_axis = np.where(off, d_off, np.abs(y0 - 1.0))
    dist = np.where(pos, d_pos, d_axis) * e0
    return np.asarray(np.where(inside, -dist, dist))


# -- clearance ---------------------------------------------------------------------------
def dense_samples(path: SmoothedPath) -> SmoothedPath:
    """``path`` resampled at :data:`DENSE_SPACING_M` (or coarser, to keep at most 50 000
    samples); ``path`` itself when it is already that dense.

    >>> from mission.smoothing import smooth
    >>> p = smooth(np.array([[0.0, 0.0], [100.0, 0.0]]), spacing_m=10.0)
    >>> len(p.points_m), len(dense_samples(p).points_m)
    (11, 51)
    """
    spacing = max(min(path.spacing_m, DENSE_SPACING_M), path.length_m / _MAX_DENSE)
    if spacing >= path.spacing_m:
        return path
    return path.resampled(spacing)


def _curve_points(curve: BSplineCurve, tau: FloatArray) -> FloatArray:
    seg, t = curve.split(tau)
    return curve.point(seg, t)


def _slack(value: float) -> float:
    return 1e-9 * (1.0 + abs(value)) if math.isfinite(value) else 0.0


def _radial_upper(points: FloatArray, arr: EllipseArray) -> FloatArray:
    """An upper bound of the signed distance, shape (m, K): the distance to the boundary
    point on the ray from the centre (0 for points inside)."""
    r = np.hypot(points[:, :1] - arr.cx, points[:, 1:2] - arr.cy)
    vals = arr.values(points)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.where(vals >= 1.0, r * (1.0 - 1.0 / np.sqrt(vals)), 0.0))


def _golden_step(lo: FloatArray, hi: FloatArray, x1: FloatArray, x2: FloatArray,
                 left: NDArray[np.bool_]) -> tuple[FloatArray, ...]:
    """One golden-section step on the brackets: ``(lo, hi, x1, x2, new)`` after keeping
    ``[lo, x2]`` where ``left`` (else ``[x1, hi]``); ``new`` is the point to evaluate."""
    hi = np.where(left, x2, hi)
    lo = np.where(left, lo, x1)
    new = np.where(left, hi - _INV_PHI * (hi - lo), lo + _INV_PHI * (hi - lo))
    return lo, hi, np.where(left, new, x2), np.where(left, x1, new), new


def _golden_minimise(f: Callable[[FloatArray], FloatArray], lo: FloatArray, hi: FloatArray,
                    *, iterations: int, lookahead: int = 4) -> tuple[FloatArray, FloatArray]:
    """Golden-section search for a minimum of ``f`` on every bracket ``[lo[i], hi[i]]``
    (shape (p,)); returns the final brackets ``(lo, hi)``.

    ``f`` maps points of shape (q p,) (``q`` whole copies of the ``p`` brackets, copy ``j``
    at ``[j p, (j + 1) p)``) to values elementwise. The result is that of the plain
    sequential search, one new point per bracket and iteration, bit for bit: each call of
    ``f`` evaluates the ``2^lookahead - 1`` points the next ``lookahead`` iterations may
    ask for (both outcomes of every comparison not yet known), so ``f`` is called about
    ``iterations / lookahead`` times instead of ``iterations`` (it is dominated by its
    per-call cost on a few points), then the comparisons are replayed in order.

    >>> lo, hi = _golden_minimise(lambda x: (x - 0.3) ** 2, np.zeros(1), np.ones(1),
    ...                          iterations=30)
    >>> round(float(0.5 * (lo + hi)[0]), 6)
    0.3
    """
    p = len(lo)
    x1 = hi - _INV_PHI * (hi - lo)
    x2 = lo + _INV_PHI * (hi - lo)
    f12 = f(np.concatenate((x1, x2)))
    f1, f2 = f12[:p], f12[p:]
    ar = np.arange(p)
    done = 0
    while done < iterations:
        depth = min(lookahead, iterations - done)
        left = f1 < f2
        # Level k holds 2^k candidate states per bracket, row 2 r + b after outcome b of r.
        levels = [tuple(a[None, :] for a in _golden_step(lo, hi, x1, x2, left))]
        for _ in range(depth - 1):
            b_lo, b_hi, b_x1, b_x2 = levels[-1][:4]
            no = _golden_step(b_lo, b_hi, b_x1, b_x2, np.zeros(b_lo.shape, dtype=bool))
            yes = _golden_step(b_lo, b_hi, b_x1, b_x2, np.ones(b_lo.shape, dtype=bool))
            levels.append(tuple(np.stack((a, b), axis=1).reshape(-1, p)
                                for a, b in zip(no, yes, strict=True)))
        values = f(np.concatenate([lv[4].ravel() for lv in levels]))
        code = np.zeros(p, dtype=np.intp)
        start = 0
        for k, lv in enumerate(levels):
            if k > 0:
                code = 2 * code + left
            f_new = values[start:start + lv[4].size].reshape(-1, p)[code, ar]
            start += lv[4].size
            lo, hi, x1, x2 = (a[code, ar] for a in lv[:4])
            f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
            left = f1 < f2
        done += depth
    return lo, hi


def _nearest_sample(points: FloatArray, obstacles: EllipseArray, k: int,
                    below: float) -> tuple[float, int]:
    """The smallest signed distance from ``points`` (m, 2) to obstacle ``k`` and the first
    sample attaining it, when it is below ``below``; ``(inf, -1)`` otherwise.

    Only the samples whose bounding-circle bound ``|p - c| - max(a, b)`` (a lower bound of
    the signed distance, inside or out) is below ``below`` can be closer, so only they get
    the exact distance; the minimum, and its first index, are those of all the samples.

    >>> from mission.geometry import Ellipse
    >>> arr = EllipseArray([Ellipse(0.0, 0.0, 2.0, 1.0, 0.0)])
    >>> _nearest_sample(np.array([[9.0, 0.0], [5.0, 0.0], [0.0, 4.0]]), arr, 0, 3.5)
    (3.0, 1)
    """
    r = np.hypot(points[:, 0] - obstacles.cx[k], points[:, 1] - obstacles.cy[k])
    cand = np.nonzero(r - obstacles.radius[k] <= below + _slack(below))[0]
    if len(cand) == 0:
        return math.inf, -1
    dist = ellipse_distance(points[cand], obstacles, np.full(len(cand), k, dtype=np.intp))
    i = int(np.argmin(dist))
    if not dist[i] < below:
        return math.inf, -1
    return float(dist[i]), int(cand[i])


def curve_clearance(path: SmoothedPath, obstacles: EllipseArray, *,
                    dense: SmoothedPath | None = None) -> Clearance:
    """The minimum distance from the smoothed curve to the obstacles' boundaries.

    The curve is sampled densely (:data:`DENSE_SPACING_M`); pairs (sample, obstacle) that
    cannot be the closest are pruned with the bounding-circle lower bound and the radial
    upper bound; the closest pairs are solved exactly (:func:`ellipse_distance`) and the best
    few are refined on the continuous curve by golden-section search over the curve
    parameter between neighbouring samples.

    >>> from mission.geometry import Ellipse
    >>> from mission.smoothing import smooth
    >>> p = smooth(np.array([[0.0, 0.0], [100.0, 0.0]]), spacing_m=10.0)
    >>> c = curve_clearance(p, EllipseArray([Ellipse(50.0, 30.0, 20.0, 10.0, 0.0)]))
    >>> round(c.clearance_m, 9), c.obstacle
    (20.0, 0)
    """
    if len(obstacles) == 0:
        x, y = (float(v) for v in path.points_m[0])
        return Clearance(math.inf, -1, (x, y), 0.0, 0)
    if dense is None:
        dense = dense_samples(path)
    pts = dense.points_m
    best_pairs: list[tuple[float, int, int]] = []  # (distance, sample, obstacle)
    # Upper bound from a coarse subset: the radial distance to each boundary.
    upper = float(_radial_upper(pts[::64], obstacles).min())
    for lo in range(0, len(pts), _CHUNK):
        chunk = pts[lo:lo + _CHUNK]
        # Obstacles farther than `upper` from the chunk's box cannot hold the minimum.
        x0, y0 = chunk.min(axis=0)
        x1, y1 = chunk.max(axis=0)
        gx = np.maximum(np.maximum(x0 - obstacles.cx, obstacles.cx - x1), 0.0)
        gy = np.maximum(np.maximum(y0 - obstacles.cy, obstacles.cy - y1), 0.0)
        ks = np.nonzero(np.hypot(gx, gy) - obstacles.radius <= upper + _slack(upper))[0]
        if len(ks) == 0:
            continue
        sub = obstacles.subset(ks)
        r = np.hypot(chunk[:, :1] - sub.cx, chunk[:, 1:2] - sub.cy)
        upper = min(upper, float(_radial_upper(chunk, sub).min()))
        lb = r - sub.radius
        # lb <= distance <= ub for every pair; the slack absorbs rounding when lb == ub.
        cand_i, cand_j = np.nonzero(lb <= upper + _slack(upper))
        if len(cand_i) == 0:
            continue
        cand_k = ks[cand_j]
        dist = ellipse_distance(chunk[cand_i], obstacles, cand_k)
        order = np.argsort(dist)[: 4 * _REFINE_PAIRS]
        best_pairs.extend((float(dist[j]), int(cand_i[j]) + lo, int(cand_k[j])) for j in order)
        upper = min(upper, float(dist.min()))
    best_pairs.sort()
    # Refine the best pairs (distinct obstacles first) on the continuous curve.
    chosen: list[tuple[float, int, int]] = []
    seen: set[int] = set()
    for pair in best_pairs:
        if pair[2] not in seen:
            chosen.append(pair)
            seen.add(pair[2])
        if len(chosen) == _REFINE_PAIRS:
            break
    samples = np.array([p[1] for p in chosen], dtype=np.intp)
    ks = np.array([p[2] for p in chosen], dtype=np.intp)
    tau = dense.tau
    lo_t = tau[np.maximum(samples - 1, 0)]
    hi_t = tau[np.minimum(samples + 1, len(tau) - 1)]
    curve = dense.curve

    def f(x: FloatArray) -> FloatArray:
        # x holds whole copies of the pairs (_golden_minimise asks several at once).
        return ellipse_distance(_curve_points(curve, x), obstacles,
                                np.tile(ks, len(x) // len(ks)))

    lo_t, hi_t = _golden_minimise(f, lo_t, hi_t, iterations=_GOLDEN_ITERS)
    t_best = 0.5 * (lo_t + hi_t)
    refined = f(t_best)
    sampled = np.array([p[0] for p in chosen])
    use_sample = sampled < refined
    vals_all = np.where(use_sample, sampled, refined)
    t_all = np.where(use_sample, tau[samples], t_best)
    j = int(np.argmin(vals_all))
    # The search is local: never report more clearance than a sample of the caller's own
    # path shows for that obstacle.
    own, i_own = _nearest_sample(path.points_m, obstacles, int(ks[j]), float(vals_all[j]))
    if own < vals_all[j]:
        vals_all = vals_all.copy()
        t_all = t_all.copy()
        vals_all[j], t_all[j] = own, path.tau[i_own]
    at = _curve_points(curve, t_all[j:j + 1])[0]
    # Index of the nearest sample of the (caller's) path.
    near = int(np.clip(np.searchsorted(path.tau, t_all[j]), 0, len(path.tau) - 1))
    if near > 0 and abs(path.tau[near - 1] - t_all[j]) < abs(path.tau[near] - t_all[j]):
        near -= 1
    return Clearance(float(vals_all[j]), int(ks[j]), (float(at[0]), float(at[1])),
                     float(t_all[j]), near)


def eq2_violation(points: FloatArray, obstacles: EllipseArray) -> tuple[float, int, int]:
    """Minimum of eq. (2) over a polyline: ``(value, segment, obstacle)``.

    ``value`` comes from :meth:`EllipseArray.polyline_min_value`, evaluated chunk by chunk
    against the obstacles whose bounding circles meet each chunk's box (no other obstacle
    can lower it). ``segment`` is the index of the polyline segment (samples ``segment`` and
    ``segment + 1``) and ``obstacle`` the obstacle of the minimum, located only when the
    value is below 1 (-1 otherwise); ``(inf, -1, -1)`` when there is nothing to check.

    >>> from mission.geometry import Ellipse
    >>> arr = EllipseArray([Ellipse(5.0, 0.0, 1.0, 1.0)])
    >>> eq2_violation(np.array([[0.0, 0.0], [4.0, 0.0], [10.0, 0.0]]), arr)
    (0.0, 1, 0)
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    best = (math.inf, -1, -1)
    if len(obstacles) == 0 or len(pts) < 2:
        return best
    for lo in range(0, len(pts) - 1, _CHUNK):
        chunk = pts[lo:lo + _CHUNK + 1]
        near = obstacles.near_box(chunk)
        if len(near) == 0:
            continue
        vals = _segment_values(chunk, obstacles, near)
        flat = int(np.argmin(vals))
        value = float(vals.flat[flat])
        if value < best[0]:
            seg, k = divmod(flat, vals.shape[1])
            best = (value, seg + lo, int(near[k])) if value < 1.0 else (value, -1, -1)
    return best


def _segment_values(points: FloatArray, arr: EllipseArray, idx: NDArray[np.intp]
                    ) -> FloatArray:
    """Eq. (2) minimum of every segment of a polyline (n >= 2 points) against the ellipses
    ``idx`` of ``arr``, shape (n - 1, len(idx)) (the maths of
    :meth:`EllipseArray.polyline_min_value`, in one pass)."""
    cx, cy, cs, sn = arr.cx[idx], arr.cy[idx], arr.cos[idx], arr.sin[idx]
    ia, ib = arr.inv_a[idx], arr.inv_b[idx]
    s, e = points[:-1, None, :], points[1:, None, :]
    dx, dy = s[..., 0] - cx, s[..., 1] - cy
    u0 = (dx * cs + dy * sn) * ia
    v0 = (dy * cs - dx * sn) * ib
    ddx, ddy = e[..., 0] - s[..., 0], e[..., 1] - s[..., 1]
    du = (ddx * cs + ddy * sn) * ia
    dv = (ddy * cs - ddx * sn) * ib
    aa = du * du + dv * dv
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(aa > 0.0, -(u0 * du + v0 * dv) / aa, 0.0)
    t = np.clip(t, 0.0, 1.0)
    u = u0 + t * du
    v = v0 + t * dv
    return np.asarray(u * u + v * v)


# -- checks ------------------------------------------------------------------------------
def check_max_range(length_m: float, max_range_m: float, *, name: str) -> Check:
    """``length_m <= max_range_m`` (eq. 4).

    >>> check_max_range(1200.0, 1000.0, name="route_length_m").ok
    False
    """
    return Check(name, float(length_m), float(max_range_m), bool(length_m <= max_range_m))


def check_min_leg(waypoints_m: FloatArray, min_leg_m: float) -> Check:
    """Every leg of the route (first and last included) >= ``min_leg_m``.

    >>> check_min_leg(np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 100.0]]), 50.0).detail
    'leg 0 (waypoint 0 -> 1) is 30 m'
    """
    pts = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    legs = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
    if len(legs) == 0:
        return Check("min_leg_m", 0.0, float(min_leg_m), min_leg_m <= 0.0, "no legs")
    j = int(np.argmin(legs))
    value = float(legs[j])
    ok = value >= min_leg_m
    return Check("min_leg_m", value, float(min_leg_m), ok,
                 "" if ok else f"leg {j} (waypoint {j} -> {j + 1}) is {value:.4g} m")


def check_min_turn_radius(path: SmoothedPath, min_turn_radius_m: float) -> Check:
    """The smoothed curve's smallest turn radius >= ``min_turn_radius_m``.

    >>> from mission.smoothing import smooth
    >>> p = smooth(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]))
    >>> c = check_min_turn_radius(p, 200.0)
    >>> c.ok, round(c.value, 2)
    (False, 35.36)
    """
    value = path.min_turn_radius_m
    ok = value >= min_turn_radius_m
    detail = ""
    if not ok:
        x, y = path.min_radius_point_m
        detail = f"turn radius {value:.4g} m at ({x:.1f}, {y:.1f})"
    return Check("min_turn_radius_m", float(value), float(min_turn_radius_m), bool(ok), detail)


def check_clearance(clearance: Clearance, labels: Sequence[str] = ()) -> Check:
    """The curve stays outside every inflated obstacle (clearance >= 0)."""
    ok = clearance.clearance_m >= 0.0
    detail = ""
    if not ok:
        k = clearance.obstacle
        name = labels[k] if 0 <= k < len(labels) else f"obstacle {k}"
        x, y = clearance.point_m
        detail = (f"enters {name} by {-clearance.clearance_m:.3g} m at ({x:.1f}, {y:.1f}), "
                  f"sample {clearance.sample}")
    return Check("min_clearance_m", float(clearance.clearance_m), 0.0, bool(ok), detail)


def check_eq2(points: FloatArray, obstacles: EllipseArray,
              labels: Sequence[str] = (), *, name: str = "eq2_min_value") -> Check:
    """The polyline ``points`` satisfies eq. (2) for every obstacle (minimum >= 1)."""
    value, seg, k = eq2_violation(points, obstacles)
    ok = value >= 1.0
    detail = ""
    if not ok:
        label = labels[k] if 0 <= k < len(labels) else f"obstacle {k}"
        x, y = (float(v) for v in np.asarray(points)[seg])
        detail = f"samples {seg}-{seg + 1} from ({x:.1f}, {y:.1f}) enter {label}"
    return Check(name, float(value), 1.0, bool(ok), detail)


def check_bounds(points: FloatArray, bounds_m: tuple[float, float, float, float] | None) -> Check:
    """How far the curve leaves the bounds (<= 0 passes).

    >>> check_bounds(np.array([[0.0, 0.0], [12.0, 5.0]]), (0.0, 0.0, 10.0, 10.0)).value
    2.0
    """
    if bounds_m is None:
        return Check("bounds_excursion_m", -math.inf, 0.0, True)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, y0, x1, y1 = bounds_m
    out = np.maximum.reduce([x0 - pts[:, 0], pts[:, 0] - x1, y0 - pts[:, 1], pts[:, 1] - y1])
    j = int(np.argmax(out))
    value = float(out[j])
    ok = value <= 0.0
    return Check("bounds_excursion_m", value, 0.0, ok,
                 "" if ok else f"sample {j} at ({pts[j, 0]:.1f}, {pts[j, 1]:.1f})")


def flight_checks(
    waypoints_m: FloatArray,
    path: SmoothedPath,
    vehicle: VehicleProfile,
    obstacles: EllipseArray,
    *,
    bounds_m: tuple[float, float, float, float] | None = None,
    labels: Sequence[str] = (),
    clearance: Clearance | None = None,
    dense: SmoothedPath | None = None,
) -> tuple[Check, ...]:
    """All section III checks plus clearance, eq. (2) and bounds, in a fixed order.

    The eq. (2) check covers both the emitted samples (``path.points_m``) and a dense
    resampling of the curve (``dense``, default :func:`dense_samples`); its value is the
    smaller of the two.
    """
    if dense is None:
        dense = dense_samples(path)
    clr = clearance if clearance is not None else curve_clearance(path, obstacles, dense=dense)
    eq2 = check_eq2(path.points_m, obstacles, labels)
    if dense is not path:
        eq2_dense = check_eq2(dense.points_m, obstacles, labels)
        if eq2_dense.value < eq2.value:
            detail = f"{eq2_dense.detail} (dense resampling at {dense.spacing_m:.3g} m)"
            eq2 = Check(eq2.name, eq2_dense.value, 1.0, eq2_dense.ok,
                        detail if not eq2_dense.ok else "")
    return (
        check_max_range(path_length_m(waypoints_m), vehicle.max_range_m, name="route_length_m"),
        check_max_range(path.length_m, vehicle.max_range_m, name="smoothed_length_m"),
        check_min_leg(waypoints_m, vehicle.min_leg_m),
        check_min_turn_radius(path, vehicle.min_turn_radius_m),
        check_clearance(clr, labels),
        eq2,
        check_bounds(path.points_m, bounds_m),
    )
