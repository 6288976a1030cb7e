"""Ground truth of ADS-B traffic in a simulated flight: aircraft on straight lines or turns.

An :class:`Aircraft` flies at a constant speed and altitude (above home) on a straight line
or a constant-rate turn (an exact circular arc), from where it is at ``t0_s``. The turn may
be limited to a window, ``turn_from_s`` to ``turn_until_s`` (default: all the time): it
flies straight on its course before the window and straight on the course the turn left it
on after it (a manoeuvre: straight, arc, straight; position and course continuous), and
``t0_s`` may be before, inside or after the window. Its clock is
the **flight clock**: vehicle seconds since the launch (the harness shifts it by the moment
the controller's ``Launch`` put the vehicle in the air, so that an encounter timed from the
route's length meets the vehicle whatever the initial upload cost). It transmits from
``appear_s`` to ``silent_after_s`` (flight clock; inf: to the end).

Angles: ``course_deg`` is a compass course (degrees clockwise from north, as ADS-B's
heading), ``turn_deg_s`` positive turns right (clockwise). Positions are local metres
(x east, y north).

:func:`closest_approach` is the exact horizontal closest approach of the vehicle's true
track (piecewise linear between the harness's steps) to one aircraft: between two steps the
vehicle moves linearly and so does a straight-flying aircraft, so the relative motion is
linear and its minimum is solved in closed form per step. A turning aircraft's arc is
replaced by its chords on pieces short enough that the chord's sagitta (``v w dt^2 / 8``
for a piece of ``dt`` s at ``v`` m/s turning ``w`` rad/s) is below ``chord_tol_m`` (a bound
for a windowed turn too: a piece that is partly straight bends less than the full arc).

Encounters are placed on the route the companion plans first (:func:`initial_route`, the
planner it uses over the known obstacles): :func:`route_point` is where the vehicle is a
fraction of the way along it, and :func:`timed_aircraft` an aircraft that passes there at a
given moment on a course relative to the route's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.geometry import Point
from mission.planner import plan_route
from mission.world import World

__all__ = ["Aircraft", "Approach", "closest_approach", "initial_route", "route_point",
           "timed_aircraft"]

#: below this turn rate (rad/s) an aircraft flies straight
_STRAIGHT_RAD_S = 1e-12


@dataclass(frozen=True, slots=True)
class Aircraft:
    """One aircraft of the truth (module notes for the clock and the angles): it turns at
    ``turn_deg_s`` for ``turn_from_s <= t <= turn_until_s`` (flight clock; the default
    window is all time) and flies straight outside that window; ``start_m`` and
    ``course_deg`` are its state at ``t0_s``, wherever ``t0_s`` lies.

    >>> a = Aircraft(0xA00001, (0.0, 0.0), 0.0, 90.0, 50.0, 40.0)
    >>> [round(c, 6) for c in a.position_at(2.0)], [round(c, 6) for c in a.velocity_at(2.0)]
    ([100.0, 0.0], [50.0, 0.0])
    >>> q = Aircraft(0xA00002, (0.0, 0.0), 0.0, 0.0, 50.0, 40.0, turn_deg_s=3.0)
    >>> round(math.hypot(*q.position_at(60.0)), 6)  # a half circle: twice its radius
    1909.859317

    North, a right turn of 90 deg from 0 to 30 s (radius 954.93 m), then east:

    >>> m = Aircraft(0xA00003, (0.0, 0.0), 0.0, 0.0, 50.0, 40.0, turn_deg_s=3.0,
    ...              turn_from_s=0.0, turn_until_s=30.0)
    >>> [[round(c, 2) + 0.0 for c in m.position_at(t)] for t in (-10.0, 30.0, 40.0)]
    [[0.0, -500.0], [954.93, 954.93], [1454.93, 954.93]]
    >>> [round(c, 6) + 0.0 for c in m.velocity_at(40.0)]
    [50.0, 0.0]
    """

    icao: int
    #: where it is at ``t0_s``
    start_m: Point
    #: flight clock (vehicle s since the launch)
    t0_s: float
    #: compass course at ``t0_s`` (deg clockwise from north)
    course_deg: float
    speed_mps: float
    #: above home
    rel_alt_m: float
    #: constant turn rate, positive: to the right (deg/s)
    turn_deg_s: float = 0.0
    #: first transmission (flight clock); -inf: from the launch
    appear_s: float = -math.inf
    #: last transmission (flight clock); inf: never silent
    silent_after_s: float = math.inf
    callsign: str = ""
    #: the turn starts (flight clock); -inf: it always turned
    turn_from_s: float = -math.inf
    #: the turn ends (flight clock); inf: it never stops
    turn_until_s: float = math.inf

    def __post_init__(self) -> None:
        if not (0 < self.icao < 1 << 24):
            raise ValueError(f"icao must be a 24-bit address > 0, got {self.icao!r}")
        for name in ("t0_s", "course_deg", "speed_mps", "rel_alt_m", "turn_deg_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be a finite number, got {getattr(self, name)!r}")
        if self.speed_mps < 0.0:
            raise ValueError(f"speed_mps must be >= 0, got {self.speed_mps!r}")
        if len(self.start_m) != 2 or not all(math.isfinite(c) for c in self.start_m):
            raise ValueError(f"start_m must be two finite numbers, got {self.start_m!r}")
        if not self.appear_s <= self.silent_after_s:
            raise ValueError(f"silent_after_s must be >= appear_s={self.appear_s!r}, "
                             f"got {self.silent_after_s!r}")
        for name in ("turn_from_s", "turn_until_s"):
            if math.isnan(getattr(self, name)):
                raise ValueError(f"{name} must be a number or +-inf (flight clock), "
                                 f"got {getattr(self, name)!r}")
        if not self.turn_from_s <= self.turn_until_s:
            raise ValueError(f"turn_until_s must be >= turn_from_s={self.turn_from_s!r}, "
                             f"got {self.turn_until_s!r}")

    @property
    def _theta0(self) -> float:
        """The course at ``t0_s`` as a math angle (rad, counter-clockwise from east)."""
        return math.radians(90.0 - self.course_deg)

    @property
    def _omega(self) -> float:
        """The turn rate as a math rate (rad/s, positive counter-clockwise)."""
        return -math.radians(self.turn_deg_s)

    def transmits(self, t_s: float) -> bool:
        """Whether it transmits at ``t_s`` (flight clock)."""
        return self.appear_s <= t_s <= self.silent_after_s

    @property
    def _windowed(self) -> bool:
        """Whether the turn is limited in time (else it turns for all time)."""
        return self.turn_from_s > -math.inf or self.turn_until_s < math.inf

    @property
    def _straight(self) -> bool:
        """Whether it never turns (no rate, or an empty window)."""
        return abs(self._omega) < _STRAIGHT_RAD_S or self.turn_from_s == self.turn_until_s

    def _clip(self, t_s: float) -> float:
        """``t_s`` clipped to the turn window."""
        return min(max(t_s, self.turn_from_s), self.turn_until_s)

    def positions_at(self, t_s: np.ndarray) -> np.ndarray:
        """True positions at the flight times ``t_s`` (shape (n,)), shape (n, 2)."""
        t = np.asarray(t_s, dtype=float)
        dt = t - self.t0_s
        th0, w, v = self._theta0, self._omega, self.speed_mps
        x0, y0 = self.start_m
        if self._straight:
            return np.column_stack((x0 + v * math.cos(th0) * dt, y0 + v * math.sin(th0) * dt))
        if not self._windowed:
            th = th0 + w * dt
            r = v / w
            return np.column_stack((x0 + r * (np.sin(th) - math.sin(th0)),
                                    y0 - r * (np.cos(th) - math.cos(th0))))
        # straight / arc / straight: an antiderivative of the velocity is the arc's at the
        # clipped time plus the straight line from there, S(t) = r (sin th(c), -cos th(c))
        # + v (t - c) (cos th(c), sin th(c)) with c = clip(t) and th(c) = th0 + w (c - c0);
        # the position is p0 + S(t) - S(t0)
        c0 = self._clip(self.t0_s)
        c = np.clip(t, self.turn_from_s, self.turn_until_s)
        th = th0 + w * (c - c0)
        r = v / w
        run, run0 = v * (t - c), v * (self.t0_s - c0)
        cth, sth = np.cos(th), np.sin(th)
        return np.column_stack(
            (x0 + (r * (sth - math.sin(th0)) + (run * cth - run0 * math.cos(th0))),
             y0 + ((run * sth - run0 * math.sin(th0)) - r * (cth - math.cos(th0)))))

    def position_at(self, t_s: float) -> Point:
        """The true position at ``t_s`` (flight clock)."""
        p = self.positions_at(np.array([t_s]))[0]
        return (float(p[0]), float(p[1]))

    def velocity_at(self, t_s: float) -> Point:
        """The true velocity (east, north) at ``t_s`` (flight clock)."""
        if not self._windowed:  # as positions_at's straight line for a rate below 1e-12
            th = self._theta0 + self._omega * (t_s - self.t0_s)
        elif self._straight:
            th = self._theta0
        else:
            th = self._theta0 + self._omega * (self._clip(t_s) - self._clip(self.t0_s))
        return (self.speed_mps * math.cos(th), self.speed_mps * math.sin(th))


@dataclass(frozen=True, slots=True)
class Approach:
    """An aircraft's closest horizontal approach to the vehicle's true track: the distance,
    when (flight clock), where the vehicle was then, and the altitude difference (the
    aircraft's above the vehicle's)."""

    icao: int
    min_m: float
    t_s: float
    own_m: Point
    vertical_m: float


def closest_approach(aircraft: Aircraft, track_m: np.ndarray, *, own_rel_alt_m: float,
                     chord_tol_m: float = 0.01) -> Approach:
    """The exact closest approach of ``aircraft`` to the track ``track_m`` (rows ``(t_s,
    x_m, y_m)`` on the flight clock, in time order, shape (n, 3)), the vehicle at the
    constant altitude ``own_rel_alt_m`` (module notes).

    >>> track = np.array([[0.0, 0.0, 0.0], [10.0, 100.0, 0.0]])
    >>> crossing = Aircraft(1, (50.0, 500.0), 0.0, 180.0, 100.0, 70.0)
    >>> a = closest_approach(crossing, track, own_rel_alt_m=40.0)
    >>> round(a.min_m, 6), round(a.t_s, 6), a.vertical_m
    (0.0, 5.0, 30.0)
    """
    tr = np.asarray(track_m, dtype=float).reshape(-1, 3)
    if len(tr) == 0:
        raise ValueError("track_m must hold at least one row (t_s, x_m, y_m), got none")
    if abs(aircraft.turn_deg_s) > 0.0 and len(tr) > 1:
        dt = float(np.diff(tr[:, 0]).max())
        w = abs(math.radians(aircraft.turn_deg_s))
        sag = aircraft.speed_mps * w * dt * dt / 8.0
        n = max(1, math.ceil(math.sqrt(sag / chord_tol_m)))
        if n > 1:  # sub-steps of dt / n: the sagitta falls with their square
            f = np.arange(n) / n
            t0, t1 = tr[:-1], tr[1:]
            fine = (t0[:, None, :] + (t1 - t0)[:, None, :] * f[None, :, None]).reshape(-1, 3)
            tr = np.vstack((fine, tr[-1:]))
    t = tr[:, 0]
    rel = tr[:, 1:3] - aircraft.positions_at(t)
    if len(tr) == 1:
        k, tau = 0, 0.0
        d = rel[0]
    else:
        d0, d1 = rel[:-1], rel[1:]
        w_ = d1 - d0
        w2 = (w_ * w_).sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(w2 > 0.0, -(d0 * w_).sum(axis=1) / w2, 0.0)
        f = np.clip(f, 0.0, 1.0)
        dmin = d0 + w_ * f[:, None]
        dist = np.hypot(dmin[:, 0], dmin[:, 1])
        k = int(np.argmin(dist))
        tau = float(f[k])
        d = dmin[k]
    k1 = min(k + 1, len(tr) - 1)
    at = float(t[k] + tau * (t[k1] - t[k]))
    own = tr[k, 1:3] + tau * (tr[k1, 1:3] - tr[k, 1:3])
    return Approach(aircraft.icao, float(math.hypot(d[0], d[1])), at,
                    (float(own[0]), float(own[1])), aircraft.rel_alt_m - own_rel_alt_m)


def timed_aircraft(icao: int, point_m: Point, own_course_deg: float, at_s: float, *,
                   relative_deg: float, speed_mps: float, rel_alt_m: float,
                   turn_deg_s: float = 0.0, heard_before_s: float = 90.0,
                   silent_after_s: float = math.inf, callsign: str = "") -> Aircraft:
    """An aircraft that passes through ``point_m`` at ``at_s`` (flight clock) on the course
    ``own_course_deg + relative_deg`` there (0: overtaking on our course, 180: head-on, 90:
    crossing from our left to our right), heard from ``heard_before_s`` before that.

    >>> a = timed_aircraft(5, (100.0, 0.0), 90.0, 30.0, relative_deg=180.0, speed_mps=50.0,
    ...                    rel_alt_m=40.0)
    >>> [round(c, 6) for c in a.position_at(30.0)], round(a.course_deg), a.appear_s
    ([100.0, 0.0], 270, -60.0)
    """
    return Aircraft(icao, (float(point_m[0]), float(point_m[1])), at_s,
                    (own_course_deg + relative_deg) % 360.0, speed_mps, rel_alt_m,
                    turn_deg_s=turn_deg_s, appear_s=at_s - heard_before_s,
                    silent_after_s=silent_after_s, callsign=callsign)


def initial_route(world: World) -> np.ndarray:
    """The route the companion plans first over ``world``'s known obstacles (SETG-TG, as
    :meth:`mission.flight_route.RouteKeeper.initial_route` for a world without unknown
    ones), shape (n, 2); the straight line when planning fails."""
    res = plan_route(world.start_m, world.goal_m, world.inflated(), bounds_m=world.bounds_m)
    if not res.ok:
        return np.array([world.start_m, world.goal_m], dtype=float)
    return np.asarray(res.waypoints_m, dtype=float).reshape(-1, 2)


def route_point(route_m: np.ndarray, frac: float) -> tuple[Point, float, float]:
    """The point ``frac`` of the way along ``route_m`` (shape (n, 2)), the route's compass
    course there (deg) and the length flown to it (m).

    >>> p, course, along = route_point(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]),
    ...                                0.75)
    >>> [round(c, 6) for c in p], round(course, 6), round(along, 6)
    ([100.0, 50.0], 0.0, 150.0)
    """
    r = np.asarray(route_m, dtype=float).reshape(-1, 2)
    seg = np.hypot(*np.diff(r, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    s = float(np.clip(frac, 0.0, 1.0)) * float(cum[-1])
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    d = (r[k + 1] - r[k]) / max(float(seg[k]), 1e-9)
    p = r[k] + (s - cum[k]) * d
    course = (90.0 - math.degrees(math.atan2(float(d[1]), float(d[0])))) % 360.0
    return (float(p[0]), float(p[1])), course, s
