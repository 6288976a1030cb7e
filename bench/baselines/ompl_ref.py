"""Optional external reference: OMPL's RRT* and BIT* (``pip install ompl``), equal budgets.

Only used when the ``ompl`` package imports (:func:`available`); nothing else in the project
needs it. The state space is the bounds (``RealVectorStateSpace(2)``); a state is valid when
it lies outside every inflated ellipse grown by ``margin_frac`` of the map side (10 m on a
100 km map), and motions are checked at ``resolution_frac`` of the space's extent (100 m):
the sagitta of a 100 m chord on a km-sized ellipse is well under the margin, so a
discretely checked motion does not clip an obstacle. The objective is path length; the
planner runs for ``budget_s`` seconds (the whole budget: both are anytime planners) with
OMPL's RNG seeded. The solution path is then verified exactly like every baseline route.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.baselines._common import Bounds, finish, no_path
from mission.geometry import Ellipse, EllipseArray, Point
from mission.result import PlanResult

__all__ = ["OMPLParams", "available", "plan"]

ALGORITHMS = ("rrtstar", "bitstar")


@dataclass(frozen=True, slots=True)
class OMPLParams:
    """OMPL run parameters: algorithm, time budget, clearance margin, check resolution."""

    algorithm: str = "bitstar"
    budget_s: float = 1.0
    margin_frac: float = 1e-4
    resolution_frac: float = 1e-3
    seed: int = 0


def available() -> bool:
    """True when the optional ``ompl`` package can be imported."""
    return importlib.util.find_spec("ompl") is not None


def plan(start_m: Point, goal_m: Point, obstacles: Sequence[Ellipse], *, bounds_m: Bounds,
         params: OMPLParams | None = None) -> PlanResult:
    """Run OMPL's RRT* or BIT* for the budget; NO_PATH without ``ompl`` or a solution."""
    prm = params or OMPLParams()
    name = f"{'rrt*' if prm.algorithm == 'rrtstar' else 'bit*'} (ompl)"
    if prm.algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {prm.algorithm!r}")
    if not available():
        return no_path(name, "ompl is not installed (pip install ompl)")
    ob = importlib.import_module("ompl.base")
    og = importlib.import_module("ompl.geometric")
    ou = importlib.import_module("ompl.util")

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(prm.seed + 1)
    exact = EllipseArray(obstacles)
    side = max(bounds_m[2] - bounds_m[0], bounds_m[3] - bounds_m[1])
    grown = EllipseArray([e.inflated(prm.margin_frac * side) for e in obstacles])
    space = ob.RealVectorStateSpace(2)
    rb = ob.RealVectorBounds(2)
    rb.setLow(0, bounds_m[0])
    rb.setHigh(0, bounds_m[2])
    rb.setLow(1, bounds_m[1])
    rb.setHigh(1, bounds_m[3])
    space.setBounds(rb)
    ss = og.SimpleSetup(space)

    def valid(state: Any) -> bool:
        if not len(grown):
            return True
        return not bool(grown.containing(float(state[0]), float(state[1])).any())

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(prm.resolution_frac)
    st = space.allocState()
    st[0], st[1] = start_m
    gl = space.allocState()
    gl[0], gl[1] = goal_m
    ss.setStartAndGoalStates(st, gl)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.RRTstar(si) if prm.algorithm == "rrtstar" else og.BITstar(si)
    ss.setPlanner(planner)
    ss.solve(prm.budget_s)
    if not ss.haveExactSolutionPath():
        return no_path(name, f"no exact solution in {prm.budget_s:g} s")
    path = ss.getSolutionPath()
    pts = np.array([[path.getState(i)[0], path.getState(i)[1]]
                    for i in range(path.getStateCount())], dtype=float)
    return finish(name, pts, exact, bounds_m, message=f"{len(pts)} states, {prm.budget_s:g} s")
