"""Simulated ADS-B traffic: the aircraft of the world file's ``traffic`` list.

Traffic time is the stub's simulated time since the vehicle first armed: before that the
aircraft stay at their start and nothing is sent. Each aircraft flies a straight line at
constant ground speed, or a constant-rate turn (an exact circular arc), with a constant
vertical speed (:func:`traffic_state`). Between its ``appear_s`` and ``silent_after_s`` it
sends ADSB_VEHICLE (246), as a 1090ES receiver on the vehicle would pass it on, at
:attr:`AdsbConfig.rate_hz` of simulated time, the aircraft staggered over one period so
that they do not all go out in the same step (:class:`TrafficSim`). Its position carries
seeded Gaussian noise (per axis, metres); altitude, course and speeds are exact. Fields
whose ``valid`` flag is not set are sent as 0; ADSB_FLAGS_SIMULATED is always set.

The ground truth the report judges by — the closest horizontal approach of each aircraft
to the vehicle while the vehicle is armed and airborne — is :class:`SeparationMonitor`,
exact between two recorded steps for linear motion of both (:func:`closest_approach`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl_stub.dialect import MavMessage, mavlink
from sitl_stub.geo import LocalFrame
from sitl_stub.world import AdsbValid, TrafficSpec

__all__ = [
    "ADSB_FLAGS_SIMULATED",
    "AdsbConfig",
    "Separation",
    "SeparationMonitor",
    "TrafficClock",
    "TrafficSim",
    "TrafficState",
    "closest_approach",
    "traffic_state",
]

#: ADSB_FLAGS_SIMULATED: set on every message of the stub.
ADSB_FLAGS_SIMULATED = 64
_ALTITUDE_GEOMETRIC = 1  # ADSB_ALTITUDE_TYPE_GEOMETRIC
_EMITTER_LIGHT = 1  # ADSB_EMITTER_TYPE_LIGHT
_SQUAWK_VFR = 1200  # sent, but ADSB_FLAGS_VALID_SQUAWK is not set
_EPS_S = 1e-9


@dataclass(frozen=True, slots=True)
class AdsbConfig:
    """ADSB_VEHICLE per aircraft per simulated second, position noise (standard deviation
    per axis, m) and its seed."""

    rate_hz: float = 2.0
    noise_m: float = 3.0
    seed: int = 0


@dataclass(frozen=True, slots=True)
class TrafficState:
    """An aircraft's true state: local east/north (m), altitude above home (m), course
    (compass degrees in [0, 360)), ground speed (m/s), velocity east/north/up (m/s)."""

    x_m: float
    y_m: float
    rel_alt_m: float
    course_deg: float
    speed_mps: float
    vx_mps: float
    vy_mps: float
    vz_mps: float


def traffic_state(spec: TrafficSpec, t_s: float) -> TrafficState:
    """The true state of ``spec`` at traffic time ``t_s`` (exact arc when turning).

    >>> from sitl_stub.world import AdsbValid, TrafficSpec
    >>> spec = TrafficSpec("traffic[0]", 1, "", 0.0, 0.0, 90.0, 10.0, 0.0, 40.0, 1.0, 0.0,
    ...                    None, AdsbValid(0))
    >>> s = traffic_state(spec, 5.0)
    >>> round(s.x_m, 9), round(s.y_m, 9), s.rel_alt_m, s.course_deg
    (50.0, 0.0, 45.0, 90.0)
    """
    psi0 = math.radians(spec.heading_deg)
    omega = math.radians(spec.turn_rate_dps)
    half = 0.5 * omega * t_s
    # chord of the arc: V t sin(h)/h, h = half the turn; its direction the mean course
    chord = spec.speed_mps * t_s * (math.sin(half) / half if abs(half) > 1e-12 else 1.0)
    mid = psi0 + half
    psi = psi0 + omega * t_s
    return TrafficState(
        x_m=spec.start_x_m + chord * math.sin(mid),
        y_m=spec.start_y_m + chord * math.cos(mid),
        rel_alt_m=spec.alt_m + spec.climb_mps * t_s,
        course_deg=math.degrees(psi) % 360.0,
        speed_mps=spec.speed_mps,
        vx_mps=spec.speed_mps * math.sin(psi),
        vy_mps=spec.speed_mps * math.cos(psi),
        vz_mps=spec.climb_mps,
    )


def closest_approach(
    a0: tuple[float, float],
    a1: tuple[float, float],
    b0: tuple[float, float],
    b1: tuple[float, float],
) -> tuple[float, float]:
    """Closest approach of two points moving linearly from ``a0``/``b0`` to ``a1``/``b1``
    over the same interval: ``(u, distance)``, ``u`` in [0, 1] the fraction of the interval.

    >>> closest_approach((0.0, 0.0), (10.0, 0.0), (10.0, -5.0), (0.0, 5.0))
    (0.5, 0.0)
    """
    dx0, dy0 = b0[0] - a0[0], b0[1] - a0[1]
    wx = (b1[0] - b0[0]) - (a1[0] - a0[0])
    wy = (b1[1] - b0[1]) - (a1[1] - a0[1])
    ww = wx * wx + wy * wy
    u = 0.0 if ww <= 1e-18 else min(1.0, max(0.0, -(dx0 * wx + dy0 * wy) / ww))
    return u, math.hypot(dx0 + u * wx, dy0 + u * wy)


class TrafficClock:
    """Traffic time: simulated seconds since the vehicle first armed (0 until then)."""

    def __init__(self) -> None:
        self.armed_at_s: float | None = None

    def observe(self, now_s: float, armed: bool) -> None:
        """Note the vehicle's arming state at simulated time ``now_s``."""
        if armed and self.armed_at_s is None:
            self.armed_at_s = now_s

    @property
    def started(self) -> bool:
        """True once the vehicle has armed."""
        return self.armed_at_s is not None

    def time_s(self, now_s: float) -> float:
        """Traffic time at simulated time ``now_s``."""
        return 0.0 if self.armed_at_s is None else max(0.0, now_s - self.armed_at_s)


class TrafficSim:
    """Schedules and builds the ADSB_VEHICLE messages."""

    def __init__(
        self, config: AdsbConfig, traffic: tuple[TrafficSpec, ...], frame: LocalFrame
    ) -> None:
        self.config = config
        self.traffic = traffic
        self._frame = frame
        self._rng = np.random.default_rng(config.seed)
        period = 1.0 / config.rate_hz
        n = max(1, len(traffic))
        #: next traffic time each aircraft sends; staggered over one period
        self._next_s = [s.appear_s + period * i / n for i, s in enumerate(traffic)]

    def transmitting(self, spec: TrafficSpec, t_s: float) -> bool:
        """True when ``spec`` transmits at traffic time ``t_s``."""
        after = spec.silent_after_s
        return t_s + _EPS_S >= spec.appear_s and (after is None or t_s <= after + _EPS_S)

    def due(self, t_s: float) -> list[MavMessage]:
        """The messages due at traffic time ``t_s`` (call once per step after arming)."""
        out: list[MavMessage] = []
        period = 1.0 / self.config.rate_hz
        for i, spec in enumerate(self.traffic):
            if t_s + _EPS_S < self._next_s[i] or not self.transmitting(spec, t_s):
                continue
            self._next_s[i] = max(self._next_s[i] + period, t_s)
            out.append(self.message(spec, t_s))
        return out

    def message(self, spec: TrafficSpec, t_s: float) -> MavMessage:
        """One ADSB_VEHICLE of ``spec`` at traffic time ``t_s`` (with position noise)."""
        s = traffic_state(spec, t_s)
        x, y = s.x_m, s.y_m
        if self.config.noise_m > 0:
            ex, ey = self._rng.normal(0.0, self.config.noise_m, 2)
            x, y = x + float(ex), y + float(ey)
        lat, lon = self._frame.to_geodetic(x, y)
        valid = spec.valid
        coords = AdsbValid.COORDS in valid
        return mavlink.MAVLink_adsb_vehicle_message(
            spec.icao,
            round(lat * 1e7) if coords else 0,
            round(lon * 1e7) if coords else 0,
            _ALTITUDE_GEOMETRIC,
            round((self._frame.origin.alt_m + s.rel_alt_m) * 1000.0)
            if AdsbValid.ALTITUDE in valid else 0,
            round(s.course_deg * 100.0) % 36000 if AdsbValid.HEADING in valid else 0,
            round(s.speed_mps * 100.0) if AdsbValid.VELOCITY in valid else 0,
            round(s.vz_mps * 100.0) if AdsbValid.VERTICAL_VELOCITY in valid else 0,
            spec.callsign.encode("ascii") if AdsbValid.CALLSIGN in valid else b"",
            _EMITTER_LIGHT,
            0,
            int(valid) | ADSB_FLAGS_SIMULATED,
            _SQUAWK_VFR,
        )


@dataclass(frozen=True, slots=True)
class Separation:
    """An aircraft's closest horizontal approach to the vehicle (inf / None: not yet
    measured). ``vertical_m`` is the aircraft's altitude minus the vehicle's then."""

    icao: int
    callsign: str
    min_separation_m: float
    at_t_s: float | None
    at_traffic_t_s: float | None
    vertical_m: float | None


@dataclass(frozen=True, slots=True)
class _Sample:
    t_s: float
    traffic_t_s: float
    vehicle: tuple[float, float, float]  # x, y, AMSL
    aircraft: tuple[tuple[float, float, float], ...]  # x, y, AMSL per aircraft


class SeparationMonitor:
    """Closest approach of every aircraft over the recorded steps where the vehicle is armed
    and airborne, exact between two consecutive such steps for linear motion of both."""

    def __init__(self, traffic: tuple[TrafficSpec, ...], *, ground_alt_m: float) -> None:
        self.traffic = traffic
        self._ground_alt_m = ground_alt_m
        self._prev: _Sample | None = None
        self._best: list[Separation] = [
            Separation(s.icao, s.callsign, math.inf, None, None, None) for s in traffic
        ]

    def positions(self, traffic_t_s: float) -> tuple[tuple[float, float, float], ...]:
        """Every aircraft's true (x_m, y_m, alt_m AMSL) at traffic time ``traffic_t_s``."""
        out = []
        for spec in self.traffic:
            s = traffic_state(spec, traffic_t_s)
            out.append((s.x_m, s.y_m, self._ground_alt_m + s.rel_alt_m))
        return tuple(out)

    def add(
        self,
        t_s: float,
        traffic_t_s: float,
        vehicle: tuple[float, float, float],
        *,
        active: bool,
    ) -> tuple[tuple[float, float, float], ...]:
        """Add one recorded step: the vehicle's (x_m, y_m, alt_m AMSL) at simulated time
        ``t_s``; ``active`` when armed and airborne. Returns the aircraft's positions then."""
        here = self.positions(traffic_t_s)
        if not active:
            self._prev = None
            return here
        now = _Sample(t_s, traffic_t_s, vehicle, here)
        prev = self._prev if self._prev is not None else now
        for i, (p1, q1) in enumerate(zip(prev.aircraft, now.aircraft, strict=True)):
            u, d = closest_approach(prev.vehicle[:2], vehicle[:2], p1[:2], q1[:2])
            if d < self._best[i].min_separation_m:
                va = prev.vehicle[2] + u * (vehicle[2] - prev.vehicle[2])
                aa = p1[2] + u * (q1[2] - p1[2])
                self._best[i] = Separation(
                    self._best[i].icao,
                    self._best[i].callsign,
                    d,
                    prev.t_s + u * (t_s - prev.t_s),
                    prev.traffic_t_s + u * (traffic_t_s - prev.traffic_t_s),
                    aa - va,
                )
        self._prev = now
        return here

    def results(self) -> list[Separation]:
        """One entry per aircraft, in world-file order."""
        return list(self._best)
