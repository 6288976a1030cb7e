"""Picture of a flight: the world, what was known, sensed and never sensed, the routes, the
flown track and the replans (for ``companion fly --plot`` and the demo)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from companion.errors import OutputError
from companion.flight_record import FlightReport, traffic_separations
from companion.plot import length_text
from mission.flight_route import RouteReason
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile
from mission.world import World

__all__ = ["plot_flight"]


def plot_flight(world: World, report: FlightReport, path: Path | str, *,
                title: str | None = None, vehicle: VehicleProfile | None = None) -> Path:
    """Save a PNG of the flight over the world; returns the path.

    Known obstacles are gold, sensed pop-ups red, never-sensed ones grey (hatched), each with
    its inflated outline dashed; obstacles fitted to a range sensor's returns are dark red
    outlines (each version); the initial route is black dashed, later uploaded routes
    thin green, the reported track blue, replans numbered red crosses, the companion's
    holds orange circles. ADS-B traffic (judged by ``vehicle``'s protection radius, the
    default profile's when None): each aircraft's reports as a thin line with its
    callsign, every predicted loss of separation the companion stepped aside for as the
    aircraft's and our predicted places joined by a dotted line, and below the map the
    separation over vehicle time against the protection radius. The title gives the
    companion's own verdict: the goal, and
    "OBSTACLE ENTERED: <labels>" when the track entered a known or sensed obstacle, else
    the minimum clearance and its obstacle.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    out = Path(path)  # its folder exists: checked by the command (companion.outputs)
    unit = world.unit_m
    height = (9 * (world.bounds_m[3] - world.bounds_m[1])
              / max(world.bounds_m[2] - world.bounds_m[0], 1e-9) * 0.9 + 0.6)
    sep_ax = None
    if report.traffic:
        fig, (ax, sep_ax) = plt.subplots(2, 1, figsize=(9, height + 2.6),
                                         gridspec_kw={"height_ratios": [height, 2.2]})
    else:
        fig, ax = plt.subplots(figsize=(9, height))
    sensed = set(report.sensed)
    drawn: set[str] = set()

    def draw(ell_pts: np.ndarray, infl_pts: np.ndarray, kind: str) -> None:
        style: dict[str, Any] = {
            "known": {"facecolor": "gold", "edgecolor": "darkgoldenrod", "alpha": 0.7},
            "sensed": {"facecolor": "tomato", "edgecolor": "darkred", "alpha": 0.7},
            "unseen": {"facecolor": "lightgrey", "edgecolor": "grey", "alpha": 0.6,
                       "hatch": "//"},
        }[kind]
        label = {"known": "known obstacle", "sensed": "sensed (pop-up) obstacle",
                 "unseen": "never sensed"}[kind]
        ax.fill(ell_pts[:, 0] / unit, ell_pts[:, 1] / unit,
                label=label if kind not in drawn else None, **style)
        ax.plot(np.append(infl_pts[:, 0], infl_pts[0, 0]) / unit,
                np.append(infl_pts[:, 1], infl_pts[0, 1]) / unit, ls="--", lw=0.6,
                color=style["edgecolor"])
        drawn.add(kind)

    for o in world.obstacles:
        draw(o.ellipse.boundary(120), o.ellipse.inflated(world.r_safe_m).boundary(120),
             "known")
    for o in world.unknown_obstacles:
        draw(o.ellipse.boundary(120), o.ellipse.inflated(world.r_safe_m).boundary(120),
             "sensed" if o.label in sensed else "unseen")
    in_world = {o.label for o in world.unknown_obstacles}
    for label, e in report.sensed_real:  # a range sensor's fits: every version, outlined
        if label not in in_world:
            pts = e.boundary(120)
            ax.plot(np.append(pts[:, 0], pts[0, 0]) / unit, np.append(pts[:, 1], pts[0, 1])
                    / unit, "-", color="darkred", lw=0.7,
                    label="fitted to range returns" if "fitted" not in drawn else None)
            drawn.add("fitted")
    if report.initial_route_m:
        r0 = np.array(report.initial_route_m)
        ax.plot(r0[:, 0] / unit, r0[:, 1] / unit, "k--", lw=1.2, label="initial route")
    for i, route in enumerate(report.routes_m[1:]):
        rr = np.array(route)
        ax.plot(rr[:, 0] / unit, rr[:, 1] / unit, "-", color="seagreen", lw=0.8, alpha=0.8,
                label="replanned routes" if i == 0 else None)
    if report.track:
        tr = np.array([(p.x_m, p.y_m) for p in report.track])
        ax.plot(tr[:, 0] / unit, tr[:, 1] / unit, "-", color="royalblue", lw=2.0,
                label="flown track (reported)")
    ok = [r for r in report.replans if r.ok and r.reason is not RouteReason.EXTEND]
    for r in ok:
        ax.plot(r.position_m[0] / unit, r.position_m[1] / unit, "x", color="red", ms=10, mew=2)
        ax.annotate(str(r.index), (r.position_m[0] / unit, r.position_m[1] / unit),
                    textcoords="offset points", xytext=(5, 5), color="red", fontsize=9)
    if ok:
        ax.plot([], [], "x", color="red", ms=8, mew=2, label="replan (pop-up conflict)")
    ext = [r for r in report.replans if r.ok and r.reason is RouteReason.EXTEND]
    if ext:
        pts = np.array([r.position_m for r in ext])
        ax.plot(pts[:, 0] / unit, pts[:, 1] / unit, ".", color="purple", ms=5,
                label="next legs planned (unknown world)")
    for i, h in enumerate(report.holds):
        if not h.accepted:
            continue
        circle = Circle((h.center_m[0] / unit, h.center_m[1] / unit), h.radius_m / unit,
                            fill=False, color="darkorange", lw=1.2,
                            label="companion's hold" if i == 0 else None)
        ax.add_patch(circle)
    if report.traffic:
        _draw_traffic(ax, sep_ax, report, vehicle or DEFAULT_VEHICLE, unit)
    ax.plot(world.start_m[0] / unit, world.start_m[1] / unit, "^", color="tab:green", ms=12,
            label="start")
    ax.plot(world.goal_m[0] / unit, world.goal_m[1] / unit, "*", color="tab:purple", ms=16,
            label="goal")
    x0, y0, x1, y1 = world.bounds_m
    ax.set_xlim(x0 / unit, x1 / unit)
    ax.set_ylim(y0 / unit, y1 / unit)
    ax.set_aspect("equal")
    ax.set_xlabel(f"east [{world.units}]")
    ax.set_ylabel(f"north [{world.units}]")
    n_rep = len(ok)
    status = "goal reached" if report.reached_goal else "goal NOT reached"
    verdict = report.verdict
    if report.entered:
        judged = f"OBSTACLE ENTERED: {', '.join(report.entered)}"
    elif verdict is not None and verdict.closest is not None:
        judged = (f"min clearance {length_text(verdict.closest.real_m, world)} "
                  f"({verdict.closest.label})")
    else:
        judged = "no obstacle known"
    ax.set_title(title or f"{world.name}: {report.flavour}, {report.strategy}, {status}, "
                 f"{judged}\n{n_rep} replan{'' if n_rep == 1 else 's'}, "
                 f"{len(report.holds)} hold{'' if len(report.holds) == 1 else 's'}, "
                 f"{length_text(report.flown_m, world)} flown",
                 color="red" if report.entered else "black")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    if sep_ax is not None:
        sep_ax.legend(loc="best", fontsize=7)
        sep_ax.grid(True, lw=0.3)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=110)
    except (OSError, ValueError) as exc:
        raise OutputError(f"{out}: cannot write the plot ({exc})") from exc
    finally:
        plt.close(fig)
    return out


def _draw_traffic(ax: Any, sep_ax: Any, report: FlightReport, vehicle: VehicleProfile,
                  unit: float) -> None:
    """The traffic's reports and predicted conflicts on the map; separation below."""
    track_t = np.array([p.boot_s for p in report.track])
    for k, log in enumerate(report.traffic):
        color = f"C{(k + 4) % 10}"
        name = f"{log.icao:06X}" + (f" {log.callsign}" if log.callsign else "")
        if log.points:
            pts = np.array([(p.x_m, p.y_m) for p in log.points])
            ax.plot(pts[:, 0] / unit, pts[:, 1] / unit, "-", color=color, lw=0.9,
                    label=f"traffic {name} (reports)")
            ax.plot(pts[-1, 0] / unit, pts[-1, 1] / unit, ">", color=color, ms=6)
        for c in log.conflicts:
            ax.plot([c.traffic_m[0] / unit, c.own_m[0] / unit],
                    [c.traffic_m[1] / unit, c.own_m[1] / unit], ":", color=color, lw=1.0)
            ax.plot(c.traffic_m[0] / unit, c.traffic_m[1] / unit, "x", color=color, ms=7)
        if len(track_t) == 0:
            continue
        seps = [traffic_separations([p], [log], max_gap_s=vehicle.traffic_stale_s)
                for p in report.track]
        t = [p.boot_s for p, s in zip(report.track, seps, strict=True) if s]
        d = [s[0].min_m for s in seps if s]
        if t:
            sep_ax.plot(t, d, "-", color=color, lw=1.0, label=name)
    if report.traffic and any(log.conflicts for log in report.traffic):
        ax.plot([], [], "x:", color="grey", label="predicted loss of separation (traffic, us)")
    sep_ax.axhline(vehicle.traffic_protection_m, color="red", lw=1.0, ls="--",
                   label=f"protection {vehicle.traffic_protection_m:.0f} m")
    sep_ax.set_xlabel("vehicle time [s]")
    sep_ax.set_ylabel("separation [m]")
    sep_ax.set_yscale("log")
