"""Baseline planners the benchmark compares SETG-TG with (section V of the paper).

One module each, all pure and seeded: :mod:`~bench.baselines.astar` (1 km 8-connected
grid), :mod:`~bench.baselines.prm`, :mod:`~bench.baselines.rrt`,
:mod:`~bench.baselines.vfh` (local, limited sensor range) and
:mod:`~bench.baselines.rrtrw` (RRT in rolling windows, for unknown worlds), plus the
optional OMPL reference :mod:`~bench.baselines.ompl_ref`. Every planner returns a
:class:`~mission.result.PlanResult` whose route has been verified against eq. (2) with
:meth:`~mission.geometry.EllipseArray.polyline_min_value`; a route that fails the check is
returned as NO_PATH ("unverified") and counts as a failure.
"""

from bench.baselines._common import finish, verified

__all__ = ["finish", "verified"]
