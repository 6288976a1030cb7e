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

_BEST_LEGEND_MAX = 200


def _ellipse_collection(ax: Any, centres: Any, a: Any, b: Any, theta_deg: Any,
                        **style: Any) -> None:
    """All ellipses as one :class:`~matplotlib.collections.EllipseCollection` (data units)."""
    from matplotlib.collections import EllipseCollection

    coll = EllipseCollection(2.0 * a, 2.0 * b, theta_deg, units="xy", offsets=centres,
                             offset_transform=ax.transData, **style)
    ax.add_collection(coll)


def plot_report(report: RouteReport, world: World, path: Path | str) -> None:
    """Draw ``report`` for ``world`` into the image file ``path`` (PNG, SVG, PDF ...).

    Obstacles are drawn as collections (one artist for all footprints, one for all inflated
    outlines), so thousands of obstacles cost about as much as a few.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    unit = world.unit_m
    fig = Figure(figsize=(10, 8), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    obstacles = world.obstacles
    polys = [np.asarray(o.polygon) / unit for o in obstacles if o.polygon is not None]
    enclosing = [o.ellipse for o in obstacles if o.polygon is not None]
    plain = [o.ellipse for o in obstacles if o.polygon is None]
    handles: list[Any] = []

    def arrays(ells: list[Any], grow_m: float) -> tuple[Any, Any, Any, Any]:
        centres = np.array([[e.cx_m, e.cy_m] for e in ells]).reshape(-1, 2) / unit
        a = np.array([e.a_m + grow_m for e in ells]) / unit
        b = np.array([e.b_m + grow_m for e in ells]) / unit
        return centres, a, b, np.degrees([e.theta_rad for e in ells])

    # Inflated outlines under the footprints: where obstacles overlap, a footprint hides
    # its neighbours' outlines.
    if plain:
        _ellipse_collection(ax, *arrays(plain, 0.0), facecolors="0.55", edgecolors="0.3",
                            linewidths=0.5, zorder=1.5)
    if polys:
        ax.add_collection(PolyCollection(polys, closed=True, facecolors="0.55",
                                         edgecolors="0.3", linewidths=0.5, zorder=1.5))
        _ellipse_collection(ax, *arrays(enclosing, 0.0), facecolors="none", edgecolors="0.3",
                            linewidths=0.7, zorder=1.6)
        handles.append(Line2D([], [], color="0.3", lw=0.7, label="enclosing ellipse"))
    if obstacles:
        handles.insert(0, Patch(facecolor="0.55", edgecolor="0.3", label="obstacle"))
        _ellipse_collection(ax, *arrays([o.ellipse for o in obstacles], world.r_safe_m),
                            facecolors="none", edgecolors="0.25", linewidths=0.8,
                            linestyles="--", zorder=1.0)
        handles.append(Line2D([], [], color="0.25", lw=0.8, ls="--",
                              label=f"inflated (r_safe {world.r_safe_m / unit:g} {world.units})"))
    # Unknown obstacles (sensed in flight, not planned around): dashed outlines, few enough to
    # draw one line each.
    for k, obs in enumerate(world.unknown_obstacles):
        ring = obs.ellipse.boundary(180)
        ring = np.vstack((ring, ring[:1])) / unit
        ax.plot(ring[:, 0], ring[:, 1], color="tab:orange", lw=1.2, ls="--",
                label="unknown obstacle (sensed in flight; not planned around)"
                if k == 0 else None)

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
    line_handles, _labels = ax.get_legend_handles_labels()
    # "best" searches the data for an empty corner: seconds with thousands of obstacles.
    ax.legend(handles=handles + line_handles, fontsize=8, framealpha=0.9,
              loc="best" if len(obstacles) <= _BEST_LEGEND_MAX else "upper left")
    ax.grid(True, lw=0.3)
    fig.subplots_adjust(left=0.08, right=0.97, bottom=0.07, top=0.94)  # no layout pass
    try:
        fig.savefig(str(path))
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: cannot write the plot ({exc})") from exc
