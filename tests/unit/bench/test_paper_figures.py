"""bench.paper_figures: the paper's Tables II-IV beside ours, compared by rank, not km."""

from __future__ import annotations

import math

from bench.paper_figures import PAPER, comparison


def _row(instance: str, planner: str, km: float, ms: float = 1.0, ratio: float = 1.0,
         seed: int = 0) -> dict[str, object]:
    return {"instance": instance, "seed": seed, "planner": planner, "ok": math.isfinite(km),
            "length_km": km, "time_ms": ms, "ratio": ratio}


def test_the_paper_tables_are_complete() -> None:
    names, table = PAPER["static"]
    assert list(table) == [f"C{i}" for i in range(1, 21)]
    assert all(len(v) == len(names) for v in table.values())
    assert list(PAPER["maze"][1]) == [f"C{i}" for i in range(21, 27)]
    assert list(PAPER["unknown"][1]) == ["C30", "C31", "C32"]
    # The paper's text says SETG-TG is always the shortest; its own Table II has it longer on
    # C5 (VFH 128.79 km against 131.55), C9 (RRT 119.93 against 133.45) and C12 (PRM 309.70
    # against 310.79).
    losses = [i for i, v in table.items() if v[-1][0] > min(x[0] for x in v[:-1])]
    assert losses == ["C5", "C9", "C12"]


def test_static_comparison_ranks_ours_against_the_best_baseline() -> None:
    rows = []
    for inst, ours in (("C1", 100.0), ("C2", 120.0)):
        rows += [_row(inst, "a*", 110.0), _row(inst, "prm", 115.0), _row(inst, "rrt", 130.0),
                 _row(inst, "vfh", math.nan), _row(inst, "setg-tg alone", ours)]
    # A second seed of C1 where VFH finds the shortest route: ours / best is 100 / 90 there,
    # and the median of the two seeds' ratios (0.909 and 1.111) is 1.010, though the
    # median lengths alone (A* 110, VFH 90 on one seed) would say otherwise.
    rows += [_row("C1", "a*", 110.0, seed=1), _row("C1", "vfh", 90.0, seed=1),
             _row("C1", "setg-tg alone", 100.0, seed=1)]
    text = comparison("static", rows)
    # C1: the paper's SETG-TG 126.89 / VFH 138.67.
    assert "| C1 | 126.89 | 16 | vfh 138.67 | 0.915 | 100.00 | " in text
    assert "(best on most of 2 seeds) | 1.010 |" in text
    assert ("| C2 | 131.87 | 2 | prm 136.82 | 0.964 | 120.00 | a* (best on most of 1 seed) "
            "| 1.091 |") in text
    assert ("The paper's SETG-TG is the shortest of its planners on 2 of 2 instances; ours "
            "(no fallback) is on 0 of 2") in text
    assert "longer on C1 (1.010, mostly a*), C2 (1.091, mostly a*)" in text


def test_unknown_and_maze_comparisons_and_no_table_for_pop_ups() -> None:
    rows = [_row("C30", "rrtrw", 150.0), _row("C30", "vfh", 121.9),
            _row("C30", "setg-tg replan", 119.4), _row("C30", "detg-tg", 119.3)]
    text = comparison("unknown", rows)
    assert ("| C30 | 132.98 | 6220 | vfh 154.36 | 0.861 | 119.30 | vfh (best on most of 1 seed) "
            "| 0.979 |") in text
    maze = comparison("maze", [_row("C21", "setg-tg alone", 102.1, ratio=1.031)])
    assert "| C21 | 154.50 | 26 | 102.10 | 1.031 | 1.0 |" in maze
    assert "within 1.031 of the optimum" in maze
    assert comparison("popup", rows) == ""
    assert comparison("static", []) == ""
