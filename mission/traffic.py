"""Moving obstacles (ADS-B traffic): a map of tracks and time-parameterised separation checks.

Pure: the companion turns ADS-B messages into :class:`TrafficReport` values in local metres
(x east, y north) and seconds on one clock of its choosing; nothing here reads a clock.

* **Tracks.** :class:`TrackMap` keeps the latest report per ICAO address. A report older
  than (or as old as) the one it has is ignored: ADS-B arrives over more than one path
  (1090 MHz, UAT, a network feed) and is overtaken on the link. A track not heard from for
  ``stale_s`` is dropped by :meth:`TrackMap.expire`. Traffic more than ``band_m`` above or
  below us is left out of :meth:`TrackMap.tracks`; traffic without a valid altitude is
  kept (it could be at ours).
* **Prediction.** A track flies straight on at its reported velocity (without one it stays
  where it was heard). The disc it must be kept out of has the protection radius plus a
  growth per second since the report: ``speed_sigma_mps`` when the velocity is valid (how
  wrong it may be), ``max_speed_mps`` when it is not (it could fly anywhere at that speed).
* **Turns.** The turn rate is the least-squares slope of the reported courses of the last
  4 s (at least 4 reports over at least 2 s), counted only when it is more than four of its
  standard errors from 0 and the course changed by 2 deg or more; not at all under 10 m/s
  (a slow aircraft's course is noise). A turning track has **two futures**, and separation
  must be kept from both: it rolls out now (the straight line above), or it goes on
  turning at that rate (a circular arc from the report, followed by chords whose sagitta,
  at most 5 m, is added to the radius: a check on the arc is early by up to 10 m). A turn
  that stops part-way lies between the two; the next report, half a second later, says
  which.
* **Separation.** The vehicle flies a polyline at a constant speed and then holds at its
  end, possibly anywhere within ``stay_radius_m`` of it (a fixed wing's orbit). On each
  piece of that motion (a leg, or the hold, split where a track's report time falls, so that
  its radius grows linearly there) the relative motion is linear, and separation is lost
  where ``|D0 + W tau|^2 < (R0 + g tau)^2``: a quadratic inequality in ``tau``, solved
  exactly (:func:`first_loss`). ``|D0 + W tau| - (R0 + g tau)`` is convex, so its minimum on
  a piece is found in closed form too (:func:`min_margin_m`).
* **Stepping aside.** :func:`escape_place` chooses where to go and hold until the traffic
  has passed: the nearest place round where the vehicle is when the command lands whose
  way there and hold keep separation from every track over the horizon, stay clear of the
  known (inflated) obstacles and inside the bounds.

Timings (``timeit``, best of 15, a shared 2-core machine, numpy 2.4, 6 known obstacles):
:func:`first_loss` and :func:`min_margin_m` on a 3-leg path against 5 tracks about 0.12 ms
each; :func:`escape_place` (161 candidates) 0.44 ms for 1 track and 0.74 ms for 5 (a
multirotor), 0.66 and 0.71 ms (a fixed wing, orbit circles checked near obstacles only).
With the 5 tracks turning at 3 deg/s at 60-70 m/s (their arcs about 12 chords each):
:func:`first_loss` 0.28 ms, :func:`escape_place` 1.7 ms for 1 track and 16 ms for 5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.geometry import EPS_M, EllipseArray, FloatArray, Point, wrap_angle_rad
from mission.loiter import circle_enters
from mission.orbit_capture import Orbit, orbit_capture_m
from mission.setg_tg import Bounds

__all__ = [
    "Encounter",
    "EscapePlace",
    "Track",
    "TrackMap",
    "TrafficParams",
    "TrafficReport",
    "escape_place",
    "first_loss",
    "min_margin_m",
]

#: the rings of candidate hold places round the point the vehicle reaches when the command
#: lands, in protection radii; the first six are the ones asked for, the rest are tried
#: only when none of those is clear (they are longer, so they are chosen only then anyway)
_RINGS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
#: directions on each ring, the first along the vehicle's course
_DIRECTIONS = 16
#: a place to step aside to is preferred when it is clear of the traffic by this share of
#: the protection radius
_ESCAPE_MARGIN_SHARE = 0.5


def _check_finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


def _check_point(name: str, value: Point) -> None:
    if len(value) != 2 or not all(math.isfinite(c) for c in value):
        raise ValueError(f"{name} must be two finite numbers (x, y), got {value!r}")


@dataclass(frozen=True, slots=True)
class TrafficReport:
    """One report of one aircraft: where it was at ``time_s``, how fast it flew and how
    high (above home), as far as those are valid (None: not valid).

    >>> TrafficReport(0xABC123, 10.0, (100.0, 0.0), (-50.0, 0.0), 120.0, "DLH4AB").icao
    11256099
    """

    icao: int
    #: when the position was valid (s, the caller's clock)
    time_s: float
    position_m: Point
    #: (vx east, vy north); None: heading/velocity not valid
    velocity_mps: Point | None
    #: above home; None: altitude not valid
    rel_alt_m: float | None
    callsign: str = ""

    def __post_init__(self) -> None:
        _check_finite("time_s", self.time_s)
        _check_point("position_m", self.position_m)
        if self.velocity_mps is not None:
            _check_point("velocity_mps", self.velocity_mps)
        if self.rel_alt_m is not None:
            _check_finite("rel_alt_m", self.rel_alt_m)


@dataclass(frozen=True, slots=True)
class TrafficParams:
    """How traffic is kept apart from: the protection radius, the altitude band, when a
    track goes stale, how far ahead to look and how fast a prediction's uncertainty grows.

    >>> TrafficParams(150.0, 100.0, 10.0, 60.0, 2.0, 80.0).protection_m
    150.0
    >>> TrafficParams(150.0, 100.0, 0.0, 60.0, 2.0, 80.0)
    Traceback (most recent call last):
    ...
    ValueError: stale_s must be a finite number > 0, got 0.0
    """

    #: horizontal protection radius: predicted separation must not fall below it
    protection_m: float
    #: traffic within +-band_m of our altitude is kept (altitude unknown: kept)
    band_m: float
    #: a track without a report for this long is dropped
    stale_s: float
    #: how far ahead conflicts are predicted
    horizon_s: float
    #: growth of the position uncertainty per second of age (velocity valid)
    speed_sigma_mps: float
    #: growth when the velocity is not valid (it could fly anywhere at this speed)
    max_speed_mps: float

    def __post_init__(self) -> None:
        for name in ("protection_m", "band_m", "stale_s", "horizon_s", "speed_sigma_mps",
                     "max_speed_mps"):
            value = getattr(self, name)
            if name == "band_m":
                if not (math.isfinite(value) and value >= 0.0):
                    raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
            elif not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True, slots=True)
class Track:
    """What is known of one aircraft: its latest report, when it was first heard and how
    many reports it has had.

    >>> params = TrafficParams(150.0, 100.0, 10.0, 60.0, 2.0, 80.0)
    >>> t = Track(TrafficReport(1, 10.0, (100.0, 0.0), (-50.0, 0.0), None), 4.0, 3)
    >>> t.position_at(12.0), t.radius_at(12.0, params), t.age_s(12.0)
    ((0.0, 0.0), 154.0, 2.0)
    """

    #: the latest report
    report: TrafficReport
    #: when the track was first heard
    first_s: float
    #: how many reports it has had
    reports: int
    #: the velocity its positions show, when the reported one contradicts them
    #: (:meth:`TrackMap.update`); None: the report's own is used
    observed_mps: Point | None = None
    #: the report :attr:`observed_mps` was measured from (kept while it is recent)
    anchor: TrafficReport | None = None
    #: the turn its reported courses show (rad/s, positive counter-clockwise: to the left);
    #: 0: flying straight (:meth:`TrackMap.update`)
    turn_rad_s: float = 0.0
    #: its reports of the last few seconds, oldest first (the turn is measured over them)
    recent: tuple[TrafficReport, ...] = ()

    @property
    def velocity_mps(self) -> Point | None:
        """The velocity predicted with: the report's, or the one its positions show when
        the two disagree; None without a valid one."""
        return self.observed_mps if self.observed_mps is not None else self.report.velocity_mps

    def position_at(self, time_s: float) -> Point:
        """The straight-line prediction at ``time_s`` (without a valid velocity: where it
        was heard). Before the report's time this is the line extended backwards."""
        x, y = self.report.position_m
        v = self.velocity_mps
        if v is None:
            return (x, y)
        dt = time_s - self.report.time_s
        return (x + v[0] * dt, y + v[1] * dt)

    def growth_mps(self, params: TrafficParams) -> float:
        """How fast the radius grows with the report's age: ``speed_sigma_mps`` with a
        valid velocity, ``max_speed_mps`` without one."""
        return params.speed_sigma_mps if self.report.velocity_mps is not None \
            else params.max_speed_mps

    def radius_at(self, time_s: float, params: TrafficParams) -> float:
        """The radius it must be kept out of at ``time_s``: the protection radius, grown by
        :meth:`growth_mps` for each second since the report (never shrunk before it)."""
        return params.protection_m + self.growth_mps(params) * max(0.0, time_s
                                                                   - self.report.time_s)

    def age_s(self, now_s: float) -> float:
        """Seconds since the latest report at ``now_s``."""
        return now_s - self.report.time_s

    def arc_position_at(self, time_s: float) -> Point:
        """Where it is at ``time_s`` if it goes on turning at :attr:`turn_rad_s` from the
        report (the straight line when it flies straight).

        >>> r = TrafficReport(1, 0.0, (0.0, 0.0), (0.0, 50.0), None)
        >>> t = Track(r, 0.0, 1, turn_rad_s=math.pi / 60.0)  # a half circle in 60 s
        >>> [round(c, 6) for c in t.arc_position_at(60.0)]
        [-1909.859317, 0.0]
        """
        v = self.velocity_mps
        w = self.turn_rad_s
        if v is None or w == 0.0:
            return self.position_at(time_s)
        x, y = self.report.position_m
        th = w * (time_s - self.report.time_s)
        c, s = math.cos(th), math.sin(th)
        # the integral of the velocity rotated by w t: (sin th, 1 - cos th) / w terms
        a, b = s / w, (1.0 - c) / w
        return (x + v[0] * a - v[1] * b, y + v[1] * a + v[0] * b)


#: a velocity is measured from positions this far apart in time at least (vehicle s) ...
_ANCHOR_MIN_S = 2.0
#: ... and at most (the anchor moves on)
_ANCHOR_MAX_S = 6.0
#: a reported velocity contradicts the positions when it is off the measured one by more
#: than this (m/s), or this share of the speed
_CONTRADICTION_MPS = 5.0
_CONTRADICTION_SHARE = 0.25


def _contradicted(anchor: TrafficReport, report: TrafficReport) -> Point | None:
    """The velocity the two reports' positions show, when ``report``'s valid velocity
    contradicts it (else None). Real ArduPilot's simulated ADS-B had an aircraft reported
    at 0 m/s, VALID_VELOCITY set, that drifted 6-7 m/s: predicted where it was, it was
    never where predicted, and a multirotor stepped aside from it 245 times in 1500 s."""
    dt = report.time_s - anchor.time_s
    v = report.velocity_mps
    if v is None or dt < _ANCHOR_MIN_S:
        return None
    seen = ((report.position_m[0] - anchor.position_m[0]) / dt,
            (report.position_m[1] - anchor.position_m[1]) / dt)
    if anchor.velocity_mps is not None:
        # a turning aircraft's chord runs along the mean of its two velocities (a 30 deg
        # turn between them: 2 % of the speed off it), not along the latest one
        v = ((v[0] + anchor.velocity_mps[0]) / 2.0, (v[1] + anchor.velocity_mps[1]) / 2.0)
    off = math.hypot(seen[0] - v[0], seen[1] - v[1])
    if off <= max(_CONTRADICTION_MPS, _CONTRADICTION_SHARE * math.hypot(*seen)):
        return None
    return seen


#: the turn is measured over the reports of this long before the latest (vehicle s) ...
_TURN_BASE_MAX_S = 4.0
#: ... when they span at least this long (else the turn measured before is kept)
_TURN_BASE_MIN_S = 2.0
#: below this change of course over them a track flies straight (deg): ADS-B courses are
#: reported to 0.01 deg, real receivers' good to about a degree
_TURN_MIN_DEG = 2.0
#: a turn is measured only from velocities at least this fast (m/s): the course of a slow
#: or hovering aircraft is noise
_TURN_MIN_SPEED_MPS = 10.0
#: a measured turn counts when it is more than this many of its standard errors from 0
#: (with 8 reports, courses noisy and a straight flight, 0.7 % of the updates)
_TURN_SIGNIFICANCE = 4.0
#: turns faster than this are taken as this (rad/s; 10 deg/s, over three times a
#: standard-rate turn)
_TURN_MAX_RAD_S = math.radians(10.0)


def _turn_rate(recent: Sequence[TrafficReport]) -> float | None:
    """The turn (rad/s, positive to the left) the reported courses of ``recent`` (oldest
    first, the latest last) show: the least-squares slope of course over time. 0 when the
    course changed by less than :data:`_TURN_MIN_DEG` over them, or the slope is within
    :data:`_TURN_SIGNIFICANCE` of its standard errors of 0 (the courses' noise: ADS-B
    velocities are good to a metre a second or so, a degree of course at 60 m/s). None
    without at least 4 reports, the latest among them, spanning :data:`_TURN_BASE_MIN_S`
    whose velocities are valid and fast enough for a course to mean anything.

    >>> def r(t, deg):
    ...     th = math.radians(deg)
    ...     return TrafficReport(1, t, (0.0, 0.0), (50 * math.cos(th), 50 * math.sin(th)), None)
    >>> round(math.degrees(_turn_rate([r(0.5 * k, 3.0 * 0.5 * k) for k in range(7)])), 6)
    3.0
    >>> _turn_rate([r(0.5 * k, (-1.0) ** k) for k in range(7)])  # noise: +-1 deg
    0.0
    """
    usable = [(r.time_s, r.velocity_mps) for r in recent if r.velocity_mps is not None
              and math.hypot(*r.velocity_mps) >= _TURN_MIN_SPEED_MPS]
    if len(usable) < 4 or usable[-1][0] != recent[-1].time_s or \
            usable[-1][0] - usable[0][0] < _TURN_BASE_MIN_S:
        return None
    last = usable[-1][1]
    ref = math.atan2(last[1], last[0])
    t = np.fromiter((time_s for time_s, _v in usable), float, len(usable))
    # each course relative to the latest, wrapped: within +-180 deg over a few seconds
    th = np.fromiter((wrap_angle_rad(math.atan2(v[1], v[0]) - ref) for _t, v in usable),
                     float, len(usable))
    if float(np.ptp(th)) < math.radians(_TURN_MIN_DEG):
        return 0.0
    tc = t - t.mean()
    sxx = float(tc @ tc)
    slope = float(tc @ (th - th.mean())) / sxx
    res = th - th.mean() - slope * tc
    se = math.sqrt(float(res @ res) / (len(t) - 2) / sxx)
    return 0.0 if abs(slope) <= _TURN_SIGNIFICANCE * se else slope


class TrackMap:
    """The tracks of the traffic heard, one per ICAO address (module notes).

    >>> m = TrackMap(TrafficParams(150.0, 100.0, 10.0, 60.0, 2.0, 80.0))
    >>> m.update(TrafficReport(7, 0.0, (0.0, 0.0), None, 50.0))
    True
    >>> m.update(TrafficReport(7, 1.0, (5.0, 0.0), None, 50.0)), len(m)
    (False, 1)
    >>> m.tracks(own_rel_alt_m=300.0), m.expire(11.5)
    ((), (7,))
    """

    __slots__ = ("_tracks", "params")

    def __init__(self, params: TrafficParams) -> None:
        self.params = params
        self._tracks: dict[int, Track] = {}

    def __len__(self) -> int:
        return len(self._tracks)

    def update(self, report: TrafficReport) -> bool:
        """Take a report in; True when it started a new track. A report older than (or as
        old as) the track's latest is ignored (overtaken on the link)."""
        old = self._tracks.get(report.icao)
        if old is None:
            self._tracks[report.icao] = Track(report, report.time_s, 1, anchor=report,
                                              recent=(report,))
            return True
        if report.time_s <= old.report.time_s:
            return False
        anchor = old.anchor if old.anchor is not None else old.report
        observed = _contradicted(anchor, report)
        if report.time_s - anchor.time_s > _ANCHOR_MAX_S:
            anchor = old.report  # measured over the last few seconds only
        recent = (*(r for r in old.recent if report.time_s - r.time_s <= _TURN_BASE_MAX_S),
                  report)
        turn = _turn_rate(recent)
        if turn is None:
            # too few reports (a gap): the turn seen before; no velocity or a slow one: none
            v = report.velocity_mps
            turn = old.turn_rad_s if v is not None and math.hypot(*v) \
                >= _TURN_MIN_SPEED_MPS else 0.0
        if observed is not None:
            turn = 0.0  # its positions contradict its reports: flown straight on theirs
        turn = max(-_TURN_MAX_RAD_S, min(_TURN_MAX_RAD_S, turn))
        self._tracks[report.icao] = Track(report, old.first_s, old.reports + 1,
                                          observed_mps=observed, anchor=anchor,
                                          turn_rad_s=turn, recent=recent)
        return False

    def expire(self, now_s: float) -> tuple[int, ...]:
        """Drop the tracks whose latest report is more than ``stale_s`` old at ``now_s``;
        their ICAO addresses, ascending."""
        gone = sorted(icao for icao, t in self._tracks.items()
                      if t.age_s(now_s) > self.params.stale_s)
        for icao in gone:
            del self._tracks[icao]
        return tuple(gone)

    def tracks(self, own_rel_alt_m: float | None = None) -> tuple[Track, ...]:
        """The tracks within ``band_m`` of ``own_rel_alt_m`` (those without a valid
        altitude too; all with ``own_rel_alt_m`` None), by ICAO address."""
        out = []
        for icao in sorted(self._tracks):
            t = self._tracks[icao]
            alt = t.report.rel_alt_m
            if own_rel_alt_m is None or alt is None or abs(alt - own_rel_alt_m) \
                    <= self.params.band_m:
                out.append(t)
        return tuple(out)


@dataclass(frozen=True, slots=True)
class Encounter:
    """The first loss of separation: when, with which track, where both are then, the
    separation then and the separation required (the track's radius, plus the hold's
    radius while holding)."""

    icao: int
    #: the first moment separation is lost
    time_s: float
    #: where we would be then
    own_m: Point
    #: where the traffic is predicted then
    traffic_m: Point
    separation_m: float
    required_m: float


# -- the motion as pieces -------------------------------------------------------------------
@dataclass(frozen=True, slots=True, eq=False)
class _Pieces:
    """The vehicle's motion as P linear pieces (leading batch axes allowed): piece ``j``
    runs over ``[t0[j], t1[j]]`` from ``p0[j]`` at ``v[j]``, with ``extra[j]`` added to
    the required separation (the hold radius); ``valid`` masks pieces that exist."""

    t0: FloatArray       # (..., P)
    t1: FloatArray       # (..., P)
    p0: FloatArray       # (..., P, 2)
    v: FloatArray        # (..., P, 2)
    extra: FloatArray    # (..., P)
    valid: NDArray[np.bool_]  # (..., P)


def _window(start_s: float, until_s: float | None, params: TrafficParams) -> float:
    until = start_s + params.horizon_s if until_s is None else until_s
    _check_finite("start_s", start_s)
    _check_finite("until_s", until)
    if until < start_s:
        raise ValueError(f"until_s must be >= start_s={start_s!r}, got {until!r}")
    return until


def _pieces(path_m: Sequence[Point], speed_mps: float, start_s: float, until_s: float,
            stay_radius_m: float, leg_durations_s: Sequence[float] | None) -> _Pieces:
    """The legs of ``path_m`` flown from ``start_s`` and the hold at its end, cut at
    ``until_s`` (see :func:`first_loss`)."""
    pts = np.asarray(path_m, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        raise ValueError("path_m must hold at least one point, got none")
    if not np.isfinite(pts).all():
        raise ValueError(f"path_m must hold finite points, got {pts.tolist()!r}")
    if not (math.isfinite(speed_mps) and speed_mps >= 0.0):
        raise ValueError(f"speed_mps must be a finite number >= 0, got {speed_mps!r}")
    if not (math.isfinite(stay_radius_m) and stay_radius_m >= 0.0):
        raise ValueError(f"stay_radius_m must be a finite number >= 0, got {stay_radius_m!r}")
    deltas = np.diff(pts, axis=0)
    lengths = np.hypot(deltas[:, 0], deltas[:, 1])
    if leg_durations_s is not None:
        durations = np.asarray(leg_durations_s, dtype=float).reshape(-1)
        if len(durations) != len(lengths):
            raise ValueError(f"leg_durations_s must hold one duration per leg "
                             f"({len(lengths)}), got {len(durations)}")
        bad = ~(np.isfinite(durations) & (durations >= 0.0)) | (
            (durations <= 0.0) & (lengths > EPS_M))
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"leg_durations_s[{k}] must be finite, >= 0 and > 0 for a leg "
                             f"of length {lengths[k]!r} m, got {durations[k]!r}")
    elif speed_mps > 0.0:
        durations = lengths / speed_mps
    else:
        # never moving: it holds where it is for the whole window
        pts, deltas, durations = pts[:1], deltas[:0], lengths[:0]
    ends = start_s + np.concatenate(([0.0], np.cumsum(durations)))
    t0 = np.append(ends[:-1], ends[-1])
    t1 = np.append(ends[1:], until_s)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v = np.where(durations[:, None] > 0.0, deltas / durations[:, None], 0.0)
    v = np.vstack((v, np.zeros((1, 2))))
    extra = np.zeros(len(t0))
    extra[-1] = stay_radius_m
    valid = t0 <= until_s
    return _Pieces(t0, np.minimum(t1, until_s), pts.copy(), v, extra, valid)


#: a turning track's arc is followed by chords whose sagitta is at most this (m), added to
#: the radius along them (so a check is early by up to twice this) ...
_CHORD_SAG_M = 5.0
#: ... and that last this long at most and at least (s)
_CHORD_MAX_S = 10.0
_CHORD_MIN_S = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class _Motions:
    """The predicted motions of the tracks as V linear segments: segment ``j`` (of track
    ``owner[j]``) holds from ``lo[j]`` to ``hi[j]`` on the line through ``tp[j]`` at
    ``tr[j]`` (the report time) at ``tv[j]``, with a radius ``base[j]`` grown by ``g[j]``
    per second after ``tr[j]``."""

    owner: NDArray[np.intp]  # (V,)
    tr: FloatArray           # (V,)
    tp: FloatArray           # (V, 2)
    tv: FloatArray           # (V, 2)
    g: FloatArray            # (V,)
    base: FloatArray         # (V,)
    lo: FloatArray           # (V,)
    hi: FloatArray           # (V,)

    def position(self, j: int, time_s: float) -> Point:
        dt = time_s - float(self.tr[j])
        return (float(self.tp[j, 0] + self.tv[j, 0] * dt),
                float(self.tp[j, 1] + self.tv[j, 1] * dt))

    def radius(self, j: int, time_s: float) -> float:
        return float(self.base[j] + self.g[j] * max(0.0, time_s - float(self.tr[j])))


def _motions(tracks: Sequence[Track], params: TrafficParams, start_s: float,
             until_s: float) -> _Motions:
    """Each track's straight line and, when it turns, its arc over ``[start_s, until_s]``
    as chords (module notes): the traffic may go on turning or roll out now."""
    rows: list[tuple[int, float, float, float, float, float, float, float, float, float]] = []
    inf = math.inf
    for k, t in enumerate(tracks):
        tr = t.report.time_s
        x, y = t.report.position_m
        v = t.velocity_mps
        vx, vy = v if v is not None else (0.0, 0.0)
        g = t.growth_mps(params)
        rows.append((k, tr, x, y, vx, vy, g, params.protection_m, -inf, inf))
        w = abs(t.turn_rad_s)
        speed = math.hypot(vx, vy)
        if v is None or w == 0.0 or speed == 0.0:
            continue
        step = min(_CHORD_MAX_S, max(_CHORD_MIN_S, math.sqrt(8.0 * _CHORD_SAG_M
                                                                 / (speed * w))))
        sag = speed * w * step * step / 8.0
        first = start_s  # the arc is followed from the window's start (also before tr)
        n = max(1, math.ceil((until_s - first) / step))
        for i in range(n):
            a_s, b_s = first + i * step, first + (i + 1) * step
            ax, ay = t.arc_position_at(a_s)
            bx, by = t.arc_position_at(b_s)
            cvx, cvy = (bx - ax) / step, (by - ay) / step
            rows.append((k, tr, ax - cvx * (a_s - tr), ay - cvy * (a_s - tr), cvx, cvy, g,
                         params.protection_m + sag, -inf if i == 0 else a_s,
                         inf if i == n - 1 else b_s))
    a = np.array(rows, dtype=float).reshape(-1, 10)
    return _Motions(a[:, 0].astype(np.intp), a[:, 1], a[:, 2:4], a[:, 4:6], a[:, 6], a[:, 7],
                    a[:, 8], a[:, 9])


@dataclass(frozen=True, slots=True, eq=False)
class _Sub:
    """Each (piece, track) pair split at the track's report time, each shape
    (..., P, K, 2): start ``s0``, length ``span``, the relative position ``(dx, dy)`` and
    velocity ``(wx, wy)`` of us from the track, the required separation ``r0`` at ``s0``
    and its slope."""

    s0: FloatArray
    span: FloatArray
    dx: FloatArray
    dy: FloatArray
    wx: FloatArray
    wy: FloatArray
    r0: FloatArray
    slope: FloatArray
    valid: NDArray[np.bool_]


def _subs(pc: _Pieces, mo: _Motions) -> _Sub:
    tr, tp, tv, g = mo.tr, mo.tp, mo.tv, mo.g
    t0, t1 = pc.t0[..., None], pc.t1[..., None]           # (..., P, 1)
    split = np.clip(tr, t0, t1)                            # (..., P, V)
    s0 = np.stack(np.broadcast_arrays(t0, split), axis=-1)  # (..., P, V, 2)
    s1 = np.stack(np.broadcast_arrays(split, t1), axis=-1)
    # each segment of a motion holds within its own window
    lo, hi = mo.lo[:, None], mo.hi[:, None]                # (V, 1)
    inside = (s0 <= hi) & (s1 >= lo)
    s0 = np.maximum(s0, lo)
    span = np.maximum(np.minimum(s1, hi) - s0, 0.0)
    trs = tr[:, None]                                      # (V, 1)
    own_dt = s0 - pc.t0[..., None, None]
    traffic_dt = s0 - trs
    vx, vy = pc.v[..., 0, None, None], pc.v[..., 1, None, None]
    tvx, tvy = tv[:, 0, None], tv[:, 1, None]
    dx = pc.p0[..., 0, None, None] + vx * own_dt - (tp[:, 0, None] + tvx * traffic_dt)
    dy = pc.p0[..., 1, None, None] + vy * own_dt - (tp[:, 1, None] + tvy * traffic_dt)
    wx = np.broadcast_to(vx - tvx, s0.shape)
    wy = np.broadcast_to(vy - tvy, s0.shape)
    gk = g[:, None]
    slope = np.where(traffic_dt >= 0.0, gk, 0.0)
    r0 = mo.base[:, None] + gk * np.maximum(0.0, traffic_dt) + pc.extra[..., None, None]
    valid = pc.valid[..., None, None] & inside
    return _Sub(s0, span, dx, dy, wx, wy, r0, slope, valid)


def _loss_tau(sub: _Sub) -> FloatArray:
    """The first ``tau`` in ``[0, span)`` with ``|d0 + w tau| < r0 + slope tau`` on each
    sub-piece (``[0, span]`` when it holds at 0), inf where there is none.

    ``f(tau) = a tau^2 + b tau + c`` with ``a = |w|^2 - slope^2``, ``b = 2 (d0.w - r0
    slope)``, ``c = |d0|^2 - r0^2``; both sides are positive, so the inequality is ``f <
    0``. With ``c >= 0`` the first entry is the root where ``f`` falls through zero: with
    ``q = -(b + sgn(b) sqrt(disc)) / 2`` that is ``q / a`` when ``b >= 0`` and ``c / q``
    when ``b < 0`` (each root's derivative is ``-+ sgn(b) sqrt(disc)``); a touching root
    (``disc = 0``) is no loss. This also covers ``a = 0`` (a linear ``f``) without a case
    of its own.
    """
    dx, dy, wx, wy, r0, slope = sub.dx, sub.dy, sub.wx, sub.wy, sub.r0, sub.slope
    a = wx * wx + wy * wy - slope * slope
    b = 2.0 * (dx * wx + dy * wy - r0 * slope)
    c = dx * dx + dy * dy - r0 * r0
    disc = b * b - 4.0 * a * c
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        q = -0.5 * (b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b + 0.0))
        root = np.where(b >= 0.0, q / a, c / q)
        crossing = (disc > 0.0) & (root >= 0.0) & (root < sub.span)
    tau = np.where(c < 0.0, 0.0, np.where(crossing, root, np.inf))
    return np.asarray(np.where(sub.valid, tau, np.inf))


def _min_margin(sub: _Sub) -> FloatArray:
    """The minimum of ``h(tau) = |d0 + w tau| - (r0 + slope tau)`` over ``[0, span]`` on
    each sub-piece (inf where invalid).

    ``h`` is convex. With ``|w| <= slope`` it never rises, so the minimum is at the end;
    otherwise ``h'(tau) = 0`` where, measured from the closest approach ``tau_c`` with miss
    distance ``m``, ``|w| (tau - tau_c) = slope m / sqrt(|w|^2 - slope^2)``; clipped to the
    piece.
    """
    dx, dy, wx, wy, slope = sub.dx, sub.dy, sub.wx, sub.wy, sub.slope
    w2 = wx * wx + wy * wy
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        wn = np.sqrt(w2)
        tau_c = -(dx * wx + dy * wy) / w2
        miss = np.abs(dx * wy - dy * wx) / wn
        tau = tau_c + slope * miss / (np.sqrt(w2 - slope * slope) * wn)
    tau = np.where(w2 > slope * slope, tau, sub.span)
    tau = np.clip(np.nan_to_num(tau, nan=0.0, posinf=np.inf, neginf=0.0), 0.0, sub.span)
    h = np.hypot(dx + wx * tau, dy + wy * tau) - (sub.r0 + slope * tau)
    return np.asarray(np.where(sub.valid, h, np.inf))


def first_loss(path_m: Sequence[Point], speed_mps: float, start_s: float,
               tracks: Sequence[Track], params: TrafficParams, *,
               stay_radius_m: float = 0.0, until_s: float | None = None,
               leg_durations_s: Sequence[float] | None = None) -> Encounter | None:
    """The first moment separation from any track is lost, or None.

    The vehicle is at ``path_m[0]`` at ``start_s`` and flies the polyline at ``speed_mps``
    (or each leg in ``leg_durations_s[i]`` seconds; a leg of length 0 with a duration is a
    wait there), then holds at ``path_m[-1]``, anywhere within ``stay_radius_m`` of it, so
    the separation required there grows by ``stay_radius_m``. With ``speed_mps`` 0 (and
    no durations) it holds at ``path_m[0]`` throughout. The window ends at ``until_s``
    (default: ``start_s + horizon_s``), and the path is cut there. Separation is lost where
    ``|own(t) - track.position_at(t)| < track.radius_at(t)`` (+ the hold radius); solved
    exactly per piece (module notes). Already in conflict at ``start_s``: an encounter
    then. Of two tracks lost at one moment, the one first in ``tracks``.

    >>> params = TrafficParams(100.0, 100.0, 10.0, 60.0, 1.0, 50.0)
    >>> head_on = Track(TrafficReport(1, 0.0, (1000.0, 0.0), (-20.0, 0.0), None), 0.0, 1)
    >>> e = first_loss([(0.0, 0.0), (2000.0, 0.0)], 20.0, 0.0, [head_on], params)
    >>> round(e.time_s, 6), round(e.separation_m, 6), round(e.required_m, 6)
    (21.95122, 121.95122, 121.95122)
    >>> first_loss([(0.0, 500.0), (2000.0, 500.0)], 20.0, 0.0, [head_on], params) is None
    True
    """
    until = _window(start_s, until_s, params)
    pc = _pieces(path_m, speed_mps, start_s, until, stay_radius_m, leg_durations_s)
    if not tracks:
        return None
    mo = _motions(tracks, params, start_s, until)
    sub = _subs(pc, mo)
    times = sub.s0 + _loss_tau(sub)                        # (P, V, 2)
    k = int(np.argmin(times.min(axis=(0, 2))))             # the first of the earliest
    t = float(times[:, k].min())
    if not math.isfinite(t):
        return None
    j = int(np.argmin(times[:, k].min(axis=1)))
    track = tracks[int(mo.owner[k])]
    ox = float(pc.p0[j, 0] + pc.v[j, 0] * (t - pc.t0[j]))
    oy = float(pc.p0[j, 1] + pc.v[j, 1] * (t - pc.t0[j]))
    tx, ty = mo.position(k, t)
    return Encounter(track.report.icao, t, (ox, oy), (tx, ty), math.hypot(ox - tx, oy - ty),
                     mo.radius(k, t) + float(pc.extra[j]))


def min_margin_m(path_m: Sequence[Point], speed_mps: float, start_s: float,
                 tracks: Sequence[Track], params: TrafficParams, *,
                 stay_radius_m: float = 0.0, until_s: float | None = None,
                 leg_durations_s: Sequence[float] | None = None) -> float:
    """The smallest ``separation - required`` (m; positive: clear) over the motion and
    window of :func:`first_loss` and every track, found exactly on each piece (module
    notes); inf with no tracks. Ranks options that all lose separation.

    >>> params = TrafficParams(100.0, 100.0, 10.0, 60.0, 1.0, 50.0)
    >>> still = Track(TrafficReport(1, 0.0, (1000.0, 300.0), (0.0, 0.0), None), 0.0, 1)
    >>> round(min_margin_m([(0.0, 0.0), (2000.0, 0.0)], 20.0, 0.0, [still], params), 3)
    149.625
    """
    until = _window(start_s, until_s, params)
    pc = _pieces(path_m, speed_mps, start_s, until, stay_radius_m, leg_durations_s)
    if not tracks:
        return math.inf
    sub = _subs(pc, _motions(tracks, params, start_s, until))
    return float(_min_margin(sub).min())


@dataclass(frozen=True, slots=True)
class EscapePlace:
    """Where to go and hold until the traffic has passed, the way there, whether that is
    clear and by how much (:func:`escape_place`)."""

    #: where to go and hold
    center_m: Point
    #: the predicted path there (from the vehicle's position)
    path_m: tuple[Point, ...]
    #: True: first_loss is None for path + hold, and it is clear of the known obstacles and
    #: inside the bounds
    clear: bool
    #: min_margin_m of it
    margin_m: float
    #: what it is, for the log
    note: str
    #: how long each leg of ``path_m`` takes (the first one flown on at the vehicle's
    #: velocity): pass as ``leg_durations_s`` to :func:`first_loss` to check it again
    leg_durations_s: tuple[float, ...] = ()


def _inside(bounds_m: Bounds | None, c: FloatArray, margin_m: float) -> NDArray[np.bool_]:
    """Whether each centre (rows of ``c``) with a disc of ``margin_m`` lies in the bounds
    ``(x_min, y_min, x_max, y_max)``."""
    if bounds_m is None:
        return np.ones(len(c), dtype=bool)
    return np.asarray((c[:, 0] - margin_m >= bounds_m[0]) & (c[:, 0] + margin_m <= bounds_m[2])
                      & (c[:, 1] - margin_m >= bounds_m[1])
                      & (c[:, 1] + margin_m <= bounds_m[3]))


def _direction(bearing_rad: float) -> str:
    """Where a bearing from the course points, in words (``"ahead"``, ``"45 deg left"``).

    >>> _direction(0.0), _direction(math.pi / 2.0), _direction(-math.pi / 4.0)
    ('ahead', '90 deg left', '45 deg right')
    """
    deg = round(math.degrees(wrap_angle_rad(bearing_rad)))
    if deg == 0:
        return "ahead"
    if abs(deg) == 180:
        return "behind"
    return f"{abs(deg)} deg {'left' if deg > 0 else 'right'}"


def escape_place(position_m: Point, velocity_mps: Point, now_s: float, tracks: Sequence[Track],
                 params: TrafficParams, *, known: EllipseArray, bounds_m: Bounds | None,
                 speed_mps: float, lead_s: float, stay_radius_m: float,
                 goal_m: Point | None = None, turn_radius_m: float = 0.0,
                 clockwise: bool = True) -> EscapePlace:
    """Where to step aside to and hold until the traffic has passed.

    The vehicle flies on at ``velocity_mps`` for ``lead_s`` (the command's latency) to
    ``ahead``, then straight to the centre at ``speed_mps`` and holds there until
    ``now_s + horizon_s`` (a multirotor stops: ``stay_radius_m`` 0; a fixed wing orbits
    at ``stay_radius_m``). Candidates: ``ahead`` and 16 directions (the first along the
    course) on rings of 0.5, 1, 1.5, 2, 3, 4 and then 5 to 8 protection radii round it.
    Clear: no loss of separation (:func:`first_loss`) over the horizon, no leg entering
    ``known`` (the inflated obstacles), the stop point outside them or the orbit's circle
    out of them (:func:`mission.loiter.circle_enters`) — with ``turn_radius_m`` > 0 also
    the plane's way onto that orbit (``clockwise`` or not) from ``ahead`` on its course
    there (:func:`mission.orbit_capture.orbit_capture_m`: a loiter controller swings out
    past the circle when it meets it off its tangent) —, and the stop point or the whole
    circle inside ``bounds_m``. Of the clear candidates, those clear of the traffic by
    half the protection radius come first (the next reports move the prediction); among
    them the one with the shortest way, ties broken by nearness to ``goal_m`` (without
    one: the larger margin). A fixed wing's way counts the arc of its turn off its course
    at ``turn_radius_m``. None clear: the
    largest :func:`min_margin_m` of those whose own leg and hold are clear of ``known`` and
    in the bounds (the leg flown on meanwhile cannot be chosen), with ``clear`` False;
    failing that, ``ahead``, said as such. The plane's way onto its orbit is not modelled:
    holding anywhere within ``stay_radius_m`` of the centre stands for it.

    >>> params = TrafficParams(100.0, 100.0, 10.0, 60.0, 1.0, 50.0)
    >>> head_on = Track(TrafficReport(1, 0.0, (600.0, 0.0), (-20.0, 0.0), None), 0.0, 1)
    >>> p = escape_place((0.0, 0.0), (10.0, 0.0), 0.0, [head_on], params,
    ...                  known=EllipseArray([]), bounds_m=None, speed_mps=10.0, lead_s=2.0,
    ...                  stay_radius_m=0.0)
    >>> p.clear, p.note, [round(c, 3) for c in p.center_m]
    (True, 'clear: 200 m (2 x protection) 90 deg left', [20.0, 200.0])
    """
    _check_point("position_m", position_m)
    _check_point("velocity_mps", velocity_mps)
    if not (math.isfinite(speed_mps) and speed_mps > 0.0):
        raise ValueError(f"speed_mps must be a finite number > 0, got {speed_mps!r}")
    for name, value in (("lead_s", lead_s), ("stay_radius_m", stay_radius_m),
                        ("turn_radius_m", turn_radius_m)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    until = _window(now_s, None, params)
    pos = (float(position_m[0]), float(position_m[1]))
    vel = (float(velocity_mps[0]), float(velocity_mps[1]))
    ahead = (pos[0] + vel[0] * lead_s, pos[1] + vel[1] * lead_s)
    course = math.atan2(vel[1], vel[0]) if math.hypot(*vel) > EPS_M else 0.0
    # candidates: ahead, then ring by ring
    rings = np.repeat(np.asarray(_RINGS), _DIRECTIONS)
    bearings = np.tile(np.arange(_DIRECTIONS) * (2.0 * math.pi / _DIRECTIONS), len(_RINGS))
    rings = np.concatenate(([0.0], rings))
    bearings = np.concatenate(([0.0], bearings))
    dist = rings * params.protection_m
    ux, uy = np.cos(course + bearings), np.sin(course + bearings)
    centres = np.column_stack((ahead[0] + dist * ux, ahead[1] + dist * uy))
    n = len(centres)
    # the motion of each: on for lead_s, to the centre, hold (N, 3 pieces), cut at until
    t_ahead = now_s + lead_s
    t_arrive = t_ahead + dist / speed_mps
    t0 = np.column_stack((np.full(n, now_s), np.full(n, t_ahead), t_arrive))
    t1 = np.column_stack((np.full(n, t_ahead), t_arrive, np.full(n, until)))
    p0 = np.stack((np.broadcast_to(pos, (n, 2)), np.broadcast_to(ahead, (n, 2)), centres),
                  axis=1)
    v = np.stack((np.broadcast_to(vel, (n, 2)),
                  np.column_stack((speed_mps * ux, speed_mps * uy)), np.zeros((n, 2))), axis=1)
    extra = np.column_stack((np.zeros(n), np.zeros(n), np.full(n, stay_radius_m)))
    pc = _Pieces(t0, np.minimum(t1, until), p0, v, extra, t0 <= until)
    if tracks:
        sub = _subs(pc, _motions(tracks, params, now_s, until))
        lost = np.asarray(np.isfinite(_loss_tau(sub)).any(axis=(-3, -2, -1)))
        margin = np.asarray(_min_margin(sub).min(axis=(-3, -2, -1)))
    else:
        lost, margin = np.zeros(n, dtype=bool), np.full(n, np.inf)
    # the known obstacles and the bounds
    lead_ok = not len(known) or (known.first_hit(pos, ahead) < 0
                                 and not known.containing(*pos).any())
    leg_ok = ~known.segments_hit_any(np.broadcast_to(ahead, (n, 2)), centres)
    orbit = stay_radius_m > EPS_M
    if len(known) and not orbit:
        leg_ok &= known.values(centres).min(axis=1) >= 1.0
    leg_ok &= _inside(bounds_m, centres, stay_radius_m)

    if orbit and len(known):
        # only a circle that reaches an obstacle's bounding circle can enter it (with
        # room for circle_enters' circumscribed polygon, 6e-5 radii outside the circle)
        reach = np.hypot(centres[:, :1] - known.cx, centres[:, 1:] - known.cy)
        near = (reach < 1.001 * stay_radius_m + known.radius).any(axis=1)
    else:
        near = np.zeros(n, dtype=bool)

    def hold_ok(i: int) -> bool:
        # a plane's circle, and its way onto it, are checked only for the candidates that
        # get this far (simulated traffic flights 134 and 138: orbits clear of the inflated
        # obstacles, captured from near their centre with a swing 140 m past the circle,
        # 50 and 110 m into a known obstacle)
        if not orbit or not len(known):
            return True
        c = (float(centres[i, 0]), float(centres[i, 1]))
        if near[i] and circle_enters(known, c, stay_radius_m):
            return False
        if turn_radius_m <= EPS_M:
            return True
        way = orbit_capture_m(ahead, course, Orbit(c, stay_radius_m, clockwise),
                              turn_radius_m, step_m=20.0)
        return len(way) < 2 or known.polyline_min_value(np.asarray(way)) >= 1.0

    def place(i: int, clear: bool, note: str) -> EscapePlace:
        c = (float(centres[i, 0]), float(centres[i, 1]))
        return EscapePlace(c, (pos, ahead, c), clear, float(margin[i]), note,
                           (float(lead_s), float(dist[i] / speed_mps)))

    if goal_m is not None:
        tie = np.hypot(centres[:, 0] - goal_m[0], centres[:, 1] - goal_m[1])
    else:
        tie = -margin
    # a fixed wing turns onto a place off its course first: the way there is longer by the
    # arc of that turn
    way_m = dist + turn_radius_m * np.abs(np.asarray([wrap_angle_rad(float(b))
                                                      for b in bearings])) * (dist > 0.0)
    order = np.lexsort((tie, way_m))
    if lead_ok:
        clear = order[~lost[order] & leg_ok[order]]
        # a place clear by a margin first: the traffic's next reports move the prediction
        # (a turn seen, a course's noise), and a place clear by a metre is lost at once
        roomy = margin[clear] >= _ESCAPE_MARGIN_SHARE * params.protection_m
        for i in (*clear[roomy], *clear[~roomy]):
            if hold_ok(int(i)):
                return place(int(i), True, "clear: where it is after the lead"
                             if rings[i] == 0.0 else
                             f"clear: {dist[i]:.0f} m ({rings[i]:g} x protection) "
                             f"{_direction(float(bearings[i]))}")
    by_margin = np.argsort(-margin, kind="stable")
    for i in by_margin[leg_ok[by_margin]]:
        if hold_ok(int(i)):
            why = ("separation is lost on every way clear of the known obstacles and the "
                   "bounds" if lead_ok else "the leg flown on meanwhile enters a known "
                   "obstacle")
            by = f"margin {margin[i]:.0f} m" if math.isfinite(margin[i]) else "no traffic"
            return place(int(i), False, f"NO clear place ({why}): the least bad, {by}")
    return place(0, False, "NO clear place, nor one clear of the known obstacles and the "
                           "bounds: where it is after the lead")
