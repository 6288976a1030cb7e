"""A picture of a planned route: obstacles, inflated obstacles, route, smoothed curve.

matplotlib is imported lazily and drawn through its Agg canvas directly (no pyplot, no
global backend switch), so importing this module costs nothing and never opens a window.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from companion.errors import OutputError
from mission.pipeline import RouteReport, RouteStatus
from mission.world import World

__all__ = ["length_text", "plot_report"]


def length_text(length_m: float, world: World) -> str:
    """A length in the world's unit for titles and legends, in plain digits.

    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 2e4, 2e4], "start": [1, 1], "goal": [9, 9]})
    >>> length_text(10912.4, w), length_text(57.25, w), length_text(3.14159, w)
    ('10912 m', '57.2 m', '3.14 m')
    """
    v = length_m / world.unit_m
    digits = 0 if abs(v) >= 100 else 1 if abs(v) >= 10 else 2
    return f"{v:.{digits}f} {world.units}"


def _closed(points: Any) -> Any:
    return np.vstack((points, points[:1]))


def plot_report(report: RouteReport, world: World, path: Path | str) -> None:
    """Draw ``report`` for ``world`` into the image file ``path`` (PNG, SVG, PDF ...)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    unit = world.unit_m
    fig = Figure(figsize=(10, 8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    first_real = first_inflated = first_enclosing = True
    for obs in world.obstacles:
        if obs.polygon is not None:
            poly = np.asarray(obs.polygon) / unit
            ax.add_patch(Polygon(poly, closed=True, facecolor="0.55", edgecolor="0.3",
                                 label="obstacle" if first_real else None))
            ring = _closed(obs.ellipse.boundary(180)) / unit
            ax.plot(ring[:, 0], ring[:, 1], color="0.3", lw=0.7,
                    label="enclosing ellipse" if first_enclosing else None)
            first_enclosing = False
        else:
            ring = _closed(obs.ellipse.boundary(180)) / unit
            ax.fill(ring[:, 0], ring[:, 1], facecolor="0.55", edgecolor="0.3",
                    label="obstacle" if first_real else None)
        first_real = False
        grown = _closed(obs.ellipse.inflated(world.r_safe_m).boundary(180)) / unit
        ax.plot(grown[:, 0], grown[:, 1], color="0.25", lw=0.8, ls="--",
                label=f"inflated (r_safe {world.r_safe_m / unit:g} {world.units})"
                if first_inflated else None)
        first_inflated = False
    first_unknown = True
    for obs in world.unknown_obstacles:
        ring = _closed(obs.ellipse.boundary(180)) / unit
        ax.plot(ring[:, 0], ring[:, 1], color="tab:orange", lw=1.2, ls="--",
                label="unknown obstacle (sensed in flight; not planned around)"
                if first_unknown else None)
        first_unknown = False

    title = f"{world.name}: no route"
    if report.plan.ok:
        wp = report.plan.waypoints_m / unit
        ax.plot(wp[:, 0], wp[:, 1], color="tab:blue", lw=1.0, ls=":", marker="o", ms=3,
                label=f"route ({report.plan.planner})")
        title = f"{world.name}: route {length_text(report.plan.length_m, world)}"
    if report.smoothed is not None:
        sm = report.smoothed.points_m / unit
        ax.plot(sm[:, 0], sm[:, 1], color="tab:red", lw=1.6, label="smoothed")
        title += f", smoothed {length_text(report.smoothed.length_m, world)}"
    if report.status is RouteStatus.FAILED:
        title += " (FAILED)"
        points = []
        if report.clearance is not None and report.clearance.clearance_m < 0.0:
            points.append(report.clearance.point_m)
        if report.flyable is not None and any(c.name == "min_turn_radius_m" and not c.ok
                                              for c in report.checks):
            points.append(report.flyable.path.min_radius_point_m)
        for i, (x, y) in enumerate(points):
            ax.plot([x / unit], [y / unit], "x", color="crimson", ms=12, mew=2.5,
                    label="failure" if i == 0 else None)
    sx, sy = world.start_m
    gx, gy = world.goal_m
    ax.plot([sx / unit], [sy / unit], "^", color="tab:green", ms=10, label="start")
    ax.plot([gx / unit], [gy / unit], "*", color="tab:purple", ms=14, label="goal")
    x0, y0, x1, y1 = (v / unit for v in world.bounds_m)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel(f"east ({world.units})")
    ax.set_ylabel(f"north ({world.units})")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    try:
        fig.savefig(str(path))
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: cannot write the plot ({exc})") from exc
