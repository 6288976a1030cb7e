"""Pure vehicle kinematics: ``step(state, guidance, params, dt_s) -> state``.

Positions are local metres (x east, y north), altitude is metres AMSL, angles are radians in
the mathematical sense (heading 0 = east, counter-clockwise positive). Nothing here knows
about MAVLink, modes or missions: the autopilot turns those into a :data:`Guidance` value.

Fixed wing
    Constant airspeed ``cruise_speed_m_s`` (no wind, so ground speed = airspeed), turn rate
    limited to ``omega_max = V / R_min`` and integrated exactly along circular arcs, so the
    track's curvature radius is never below ``min_turn_radius_m``. Straight legs are
    followed with the L1 law (Park, Deyst & How 2004, in the ArduPilot ``AP_L1_Control``
    form: ``a = K_L1 V^2 / L1 sin(eta)``, ``K_L1 = 4 zeta^2``); circles with a course-field
    law. Climb and sink rates are limited.
Multirotor
    Velocity control with a speed limit and separate horizontal / vertical acceleration
    limits; legs are tracked with cross-track correction and a braking profile
    ``v <= sqrt(2 a d)`` so the vehicle stops at the end of each leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from sitl_stub.profile import VehicleProfile

__all__ = [
    "Climb",
    "Cruise",
    "FollowLeg",
    "Guidance",
    "HoldAt",
    "Idle",
    "Land",
    "Orbit",
    "VehicleParams",
    "VehicleState",
    "params_from_profile",
    "step",
    "wrap_pi",
]

_K_ALT_FW = 0.4  # 1/s, altitude error -> climb rate (fixed wing)
_K_ALT_MC = 1.0  # 1/s (multirotor)
_K_POS_MC = 0.8  # 1/s, position error -> speed near a target (multirotor)
_K_XTRACK_MC = 0.6  # 1/s, cross-track error -> lateral speed (multirotor)
_EPS_M = 1e-6


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi).

    >>> round(wrap_pi(3 * math.pi / 2), 6)
    -1.570796
    """
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Everything the kinematics need, SI units."""

    fixed_wing: bool
    cruise_speed_m_s: float
    min_turn_radius_m: float
    ground_alt_m: float
    climb_rate_m_s: float
    sink_rate_m_s: float
    accel_m_s2: float = 3.0
    vert_accel_m_s2: float = 2.5
    land_speed_m_s: float = 1.0
    l1_period_s: float = 17.0
    l1_damping: float = 0.75

    @property
    def max_turn_rate_rad_s(self) -> float:
        """``V / R_min`` for a fixed wing; unlimited (inf) for a multirotor."""
        if not self.fixed_wing or self.min_turn_radius_m <= 0.0:
            return math.inf
        return self.cruise_speed_m_s / self.min_turn_radius_m

    @property
    def l1_distance_m(self) -> float:
        """L1 look-ahead: ``zeta T V / pi`` but never shorter than the turn radius."""
        nominal = self.l1_damping * self.l1_period_s * self.cruise_speed_m_s / math.pi
        return max(nominal, self.min_turn_radius_m)

    @property
    def loiter_radius_m(self) -> float:
        """Smallest orbit the fixed wing can hold with margin to correct (1.25 R_min)."""
        return 1.25 * self.min_turn_radius_m if self.fixed_wing else 0.0


def params_from_profile(profile: VehicleProfile, *, ground_alt_m: float) -> VehicleParams:
    """Kinematic parameters for a profile (climb rates are fixed per airframe family)."""
    fw = profile.is_fixed_wing
    return VehicleParams(
        fixed_wing=fw,
        cruise_speed_m_s=profile.cruise_speed_mps,
        min_turn_radius_m=profile.min_turn_radius_m,
        ground_alt_m=ground_alt_m,
        climb_rate_m_s=5.0 if fw else 3.0,
        sink_rate_m_s=5.0 if fw else 2.0,
    )


@dataclass(frozen=True, slots=True)
class VehicleState:
    """Kinematic state; velocities are east/north/up in m/s."""

    x_m: float
    y_m: float
    alt_m: float
    heading_rad: float
    ve_m_s: float = 0.0
    vn_m_s: float = 0.0
    vz_m_s: float = 0.0
    turn_rate_rad_s: float = 0.0
    on_ground: bool = True

    @property
    def ground_speed_m_s(self) -> float:
        """Horizontal speed."""
        return math.hypot(self.ve_m_s, self.vn_m_s)


# -- guidance: what the autopilot asks for this step ---------------------------------------
@dataclass(frozen=True, slots=True)
class Idle:
    """Motors idle: stay on the ground; in the air, descend where you are."""


@dataclass(frozen=True, slots=True)
class Cruise:
    """Fixed wing: straight and level at ``alt_m``; multirotor: brake and hover."""

    alt_m: float


@dataclass(frozen=True, slots=True)
class Climb:
    """Take off / climb to ``alt_m``: fixed wing straight ahead, multirotor vertically."""

    alt_m: float


@dataclass(frozen=True, slots=True)
class FollowLeg:
    """Follow the straight leg from (from) to (to) at ``alt_m``; multirotor stops at its end."""

    from_x_m: float
    from_y_m: float
    to_x_m: float
    to_y_m: float
    alt_m: float


@dataclass(frozen=True, slots=True)
class Orbit:
    """Circle a centre; a multirotor hovers over it instead."""

    center_x_m: float
    center_y_m: float
    radius_m: float
    alt_m: float
    clockwise: bool = True


@dataclass(frozen=True, slots=True)
class HoldAt:
    """Hold a point: a multirotor hovers, a fixed wing orbits at its loiter radius (or
    ``radius_m`` when given, never tighter than the loiter radius), ``clockwise`` or not."""

    x_m: float
    y_m: float
    alt_m: float
    radius_m: float | None = None
    clockwise: bool = True


@dataclass(frozen=True, slots=True)
class Land:
    """Land at (x, y): fixed wing on the glide slope along the line from (from), then
    straight on until touchdown; multirotor flies over the point, then descends."""

    from_x_m: float
    from_y_m: float
    x_m: float
    y_m: float


Guidance = Idle | Cruise | Climb | FollowLeg | Orbit | HoldAt | Land

_GLIDE_SLOPE = 0.1  # tan of the fixed-wing approach angle (about 5.7 deg)


def step(
    state: VehicleState, guidance: Guidance, params: VehicleParams, dt_s: float
) -> VehicleState:
    """Advance the state by ``dt_s`` under ``guidance``. Deterministic and side-effect free."""
    if params.fixed_wing:
        return _step_fixed_wing(state, guidance, params, dt_s)
    return _step_multirotor(state, guidance, params, dt_s)


def _wants_air(guidance: Guidance) -> bool:
    return not isinstance(guidance, Idle | Land)


# -- fixed wing ------------------------------------------------------------------------------
def _step_fixed_wing(s: VehicleState, g: Guidance, p: VehicleParams, dt: float) -> VehicleState:
    if s.on_ground:
        if not _wants_air(g):
            return replace(s, ve_m_s=0.0, vn_m_s=0.0, vz_m_s=0.0, turn_rate_rad_s=0.0)
        s = replace(s, on_ground=False)
    v = p.cruise_speed_m_s
    omega = _fw_turn_rate(s, g, p)
    w_max = p.max_turn_rate_rad_s
    omega = max(-w_max, min(w_max, omega))
    # altitude
    target_alt, landing = _fw_target_alt(s, g, p)
    vz = max(-p.sink_rate_m_s, min(p.climb_rate_m_s, _K_ALT_FW * (target_alt - s.alt_m)))
    alt = s.alt_m + vz * dt
    # horizontal: exact integration along the arc of constant turn rate
    psi = s.heading_rad
    if abs(omega) < 1e-9:
        x = s.x_m + v * math.cos(psi) * dt
        y = s.y_m + v * math.sin(psi) * dt
        psi_new = psi
    else:
        psi_new = psi + omega * dt
        x = s.x_m + v / omega * (math.sin(psi_new) - math.sin(psi))
        y = s.y_m - v / omega * (math.cos(psi_new) - math.cos(psi))
    psi_new = wrap_pi(psi_new)
    if alt <= p.ground_alt_m:
        if landing:
            return VehicleState(x, y, p.ground_alt_m, psi_new, on_ground=True)
        alt = p.ground_alt_m
        vz = 0.0
    return VehicleState(
        x_m=x,
        y_m=y,
        alt_m=alt,
        heading_rad=psi_new,
        ve_m_s=v * math.cos(psi_new),
        vn_m_s=v * math.sin(psi_new),
        vz_m_s=vz,
        turn_rate_rad_s=omega,
        on_ground=False,
    )


def _fw_target_alt(s: VehicleState, g: Guidance, p: VehicleParams) -> tuple[float, bool]:
    if isinstance(g, Land):
        dist = math.hypot(g.x_m - s.x_m, g.y_m - s.y_m)
        ux, uy = g.x_m - g.from_x_m, g.y_m - g.from_y_m
        # past the touchdown point (along the approach line): keep descending
        past = (s.x_m - g.x_m) * ux + (s.y_m - g.y_m) * uy > 0.0
        glide = 0.0 if past else dist * _GLIDE_SLOPE
        return p.ground_alt_m + glide - 1.0, True
    if isinstance(g, Idle):
        return p.ground_alt_m - 1.0, True
    return g.alt_m, False


def _fw_turn_rate(s: VehicleState, g: Guidance, p: VehicleParams) -> float:
    if isinstance(g, FollowLeg):
        return l1_line_turn_rate(s, g.from_x_m, g.from_y_m, g.to_x_m, g.to_y_m, p)
    if isinstance(g, Land):
        return l1_line_turn_rate(s, g.from_x_m, g.from_y_m, g.x_m, g.y_m, p)
    if isinstance(g, Orbit):
        radius = max(g.radius_m, p.loiter_radius_m)
        return orbit_turn_rate(s, g.center_x_m, g.center_y_m, radius, g.clockwise, p)
    if isinstance(g, HoldAt):
        radius = p.loiter_radius_m if g.radius_m is None else max(g.radius_m, p.loiter_radius_m)
        return orbit_turn_rate(s, g.x_m, g.y_m, radius, g.clockwise, p)
    return 0.0


def l1_line_turn_rate(
    s: VehicleState, ax: float, ay: float, bx: float, by: float, p: VehicleParams
) -> float:
    """L1 guidance onto the line A->B; returns the commanded (unsaturated) turn rate."""
    v = p.cruise_speed_m_s
    l1 = p.l1_distance_m
    k_l1 = 4.0 * p.l1_damping**2
    dx, dy = bx - ax, by - ay
    length = math.hypot(dx, dy)
    psi = s.heading_rad
    if length < _EPS_M:
        nu = wrap_pi(math.atan2(by - s.y_m, bx - s.x_m) - psi)
    else:
        ux, uy = dx / length, dy / length
        apx, apy = s.x_m - ax, s.y_m - ay
        dist_a = math.hypot(apx, apy)
        along = apx * ux + apy * uy
        if dist_a > l1 and along / dist_a < -0.7071:
            # far behind A: capture A first
            nu = wrap_pi(math.atan2(ay - s.y_m, ax - s.x_m) - psi)
        else:
            xtrack = ux * apy - uy * apx  # > 0: left of the track
            nu2 = wrap_pi(math.atan2(uy, ux) - psi)
            nu1 = -math.asin(max(-0.7071, min(0.7071, xtrack / l1)))
            nu = wrap_pi(nu1 + nu2)
    nu = max(-math.pi / 2.0, min(math.pi / 2.0, nu))
    return k_l1 * v * math.sin(nu) / l1


def orbit_turn_rate(
    s: VehicleState, cx: float, cy: float, radius_m: float, clockwise: bool, p: VehicleParams
) -> float:
    """Course-field guidance onto a circle; returns the commanded turn rate."""
    v = p.cruise_speed_m_s
    direction = -1.0 if clockwise else 1.0
    rx, ry = s.x_m - cx, s.y_m - cy
    d = math.hypot(rx, ry)
    theta = math.atan2(ry, rx)
    err = d - radius_m
    width = 0.5 * p.l1_distance_m
    course = theta + direction * (math.pi / 2.0 + math.atan(err / width))
    heading_err = wrap_pi(course - s.heading_rad)
    feed_forward = direction * v / radius_m if abs(err) < width else 0.0
    return feed_forward + 2.0 * v / p.l1_distance_m * heading_err * 2.0


# -- multirotor -------------------------------------------------------------------------------
def _step_multirotor(s: VehicleState, g: Guidance, p: VehicleParams, dt: float) -> VehicleState:
    if s.on_ground:
        if not _wants_air(g) or _mc_target_alt(s, g, p) <= p.ground_alt_m + 0.05:
            return replace(s, ve_m_s=0.0, vn_m_s=0.0, vz_m_s=0.0, turn_rate_rad_s=0.0)
        s = replace(s, on_ground=False)
    vx_d, vy_d = _mc_velocity(s, g, p)
    vz_d = _mc_climb(s, g, p)
    # acceleration limits
    dvx, dvy = vx_d - s.ve_m_s, vy_d - s.vn_m_s
    dv = math.hypot(dvx, dvy)
    dv_max = p.accel_m_s2 * dt
    if dv > dv_max:
        dvx, dvy = dvx * dv_max / dv, dvy * dv_max / dv
    ve, vn = s.ve_m_s + dvx, s.vn_m_s + dvy
    dvz_max = p.vert_accel_m_s2 * dt
    vz = s.vz_m_s + max(-dvz_max, min(dvz_max, vz_d - s.vz_m_s))
    x = s.x_m + 0.5 * (s.ve_m_s + ve) * dt
    y = s.y_m + 0.5 * (s.vn_m_s + vn) * dt
    alt = s.alt_m + 0.5 * (s.vz_m_s + vz) * dt
    heading = s.heading_rad
    if math.hypot(ve, vn) > 0.5:
        heading = math.atan2(vn, ve)
    turn_rate = wrap_pi(heading - s.heading_rad) / dt
    if alt <= p.ground_alt_m:
        if not _wants_air(g):
            return VehicleState(x, y, p.ground_alt_m, heading, on_ground=True)
        alt, vz = p.ground_alt_m, max(vz, 0.0)
    return VehicleState(x, y, alt, heading, ve, vn, vz, turn_rate, on_ground=False)


def _approach_speed(dist_m: float, p: VehicleParams) -> float:
    """Speed that still lets the multirotor stop within ``dist_m``."""
    brake = 0.8 * p.accel_m_s2
    return min(p.cruise_speed_m_s, math.sqrt(2.0 * brake * dist_m), _K_POS_MC * dist_m)


def _toward(s: VehicleState, tx: float, ty: float, p: VehicleParams) -> tuple[float, float]:
    dx, dy = tx - s.x_m, ty - s.y_m
    d = math.hypot(dx, dy)
    if d < _EPS_M:
        return 0.0, 0.0
    speed = _approach_speed(d, p)
    return dx / d * speed, dy / d * speed


def _mc_velocity(s: VehicleState, g: Guidance, p: VehicleParams) -> tuple[float, float]:
    if isinstance(g, FollowLeg):
        dx, dy = g.to_x_m - g.from_x_m, g.to_y_m - g.from_y_m
        length = math.hypot(dx, dy)
        if length < 0.01:
            return _toward(s, g.to_x_m, g.to_y_m, p)
        ux, uy = dx / length, dy / length
        to_go = (g.to_x_m - s.x_m) * ux + (g.to_y_m - s.y_m) * uy
        xtrack = ux * (s.y_m - g.from_y_m) - uy * (s.x_m - g.from_x_m)
        v_along = math.copysign(_approach_speed(abs(to_go), p), to_go)
        v_cross = max(-p.cruise_speed_m_s, min(p.cruise_speed_m_s, -_K_XTRACK_MC * xtrack))
        vx = ux * v_along - uy * v_cross
        vy = uy * v_along + ux * v_cross
        norm = math.hypot(vx, vy)
        if norm > p.cruise_speed_m_s:
            vx, vy = vx * p.cruise_speed_m_s / norm, vy * p.cruise_speed_m_s / norm
        return vx, vy
    if isinstance(g, HoldAt):
        return _toward(s, g.x_m, g.y_m, p)
    if isinstance(g, Orbit):
        return _toward(s, g.center_x_m, g.center_y_m, p)
    if isinstance(g, Land):
        return _toward(s, g.x_m, g.y_m, p)
    return 0.0, 0.0


def _mc_target_alt(s: VehicleState, g: Guidance, p: VehicleParams) -> float:
    if isinstance(g, Idle | Land):
        return p.ground_alt_m
    return g.alt_m


def _mc_climb(s: VehicleState, g: Guidance, p: VehicleParams) -> float:
    if isinstance(g, Land) and math.hypot(g.x_m - s.x_m, g.y_m - s.y_m) > 1.0:
        return 0.0  # reach the touchdown point first, at the current height
    if isinstance(g, Land | Idle):
        agl = s.alt_m - p.ground_alt_m
        return -p.land_speed_m_s if agl < 10.0 else -min(p.sink_rate_m_s, 2.0 * p.land_speed_m_s)
    err = g.alt_m - s.alt_m
    return max(-p.sink_rate_m_s, min(p.climb_rate_m_s, _K_ALT_MC * err))
