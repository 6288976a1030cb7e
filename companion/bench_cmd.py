"""``companion bench``: the paper's Tables II-IV against the baselines (issue 6).

Delegates to :mod:`bench.tables`, which prints the tables and writes the files; see its
docstring for what is measured and how.
"""

from __future__ import annotations

import argparse

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "bench"
HELP = ("benchmark SETG-TG/DETG-TG against A*, PRM, RRT, VFH, RRTRW and the optimum "
        "(tables like the paper's II-IV, CSV/JSON and plots)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--suite static|maze|dynamic|all|planner``, ``--seeds``, ``--jobs``, ``--out``, ..."""
    from bench.tables import add_arguments as bench_arguments

    bench_arguments(parser, default_suite="all")


def run(args: argparse.Namespace) -> int:
    """Run the benchmark; 0 on completion."""
    from bench.tables import run as bench_run

    return bench_run(args)
