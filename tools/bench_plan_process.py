"""Wall time of the whole ``companion plan WORLD`` process (no ``--plot``), per world.

Usage::

    python tools/bench_plan_process.py [--repeats 5] [--out out/plan_process.json]
                                       [--against OLD_TREE]

For every world under ``configs/worlds`` and ``configs/bench`` the process is started
``--repeats`` times with this tree first on ``PYTHONPATH``; the world's figure is the median
wall time, and the median of the ``plan time`` the process prints (planning, smoothing and
checks), so that the rest (interpreter start, imports, reading the world, printing) shows
as the difference. ``--against OLD_TREE`` runs the same command from ``OLD_TREE``
alternating world by world and repeat by repeat, so that the ratio is not skewed by a
busy machine. Bytecode is written as on a user's machine (``PYTHONDONTWRITEBYTECODE`` is
removed) and one untimed run per tree warms the cache.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
_PLAN_MS = re.compile(r"^plan time: ([0-9.]+) ms", re.MULTILINE)


def _files() -> list[Path]:
    return sorted((ROOT / "configs" / "worlds").glob("*.yaml")) + sorted(
        (ROOT / "configs" / "bench").glob("*.yaml"))


def _run(tree: Path, world: Path) -> tuple[float, float]:
    """One ``companion plan`` process from ``tree``: (wall s, printed plan ms or nan)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(tree)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "companion", "plan", str(world)], cwd=tree,
                          env=env, capture_output=True, text=True, timeout=600, check=False)
    wall_s = time.perf_counter() - t0
    found = _PLAN_MS.search(done.stdout)
    return wall_s, float(found.group(1)) if found else float("nan")


def _measure(trees: dict[str, Path], repeats: int) -> list[dict[str, Any]]:
    for tree in trees.values():
        _run(tree, _files()[0])  # warm the bytecode cache
    rows: list[dict[str, Any]] = []
    for world in _files():
        samples: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        for _ in range(repeats):
            for name, tree in trees.items():
                samples[name].append(_run(tree, world))
        row: dict[str, Any] = {"world": world.stem}
        for name, runs in samples.items():
            row[f"{name}_s"] = statistics.median(s for s, _ in runs)
            row[f"{name}_plan_ms"] = statistics.median(ms for _, ms in runs)
        rows.append(row)
        print(" ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in row.items()), flush=True)
    return rows


def _summary(rows: list[dict[str, Any]], names: list[str]) -> list[str]:
    lines = ["| tree | worlds | process s, median | p90 | max | plan ms, median | "
             "process - plan, median s | worlds <= 0.4 s |", "|---|---|---|---|---|---|---|---|"]
    for name in names:
        wall = sorted(r[f"{name}_s"] for r in rows)
        plan = [r[f"{name}_plan_ms"] for r in rows]
        rest = [r[f"{name}_s"] - r[f"{name}_plan_ms"] / 1e3 for r in rows]
        p90 = wall[min(len(wall) - 1, int(0.9 * len(wall)))]
        lines.append(f"| {name} | {len(wall)} | {statistics.median(wall):.3f} | {p90:.3f} | "
                     f"{wall[-1]:.3f} | {statistics.median(plan):.1f} | "
                     f"{statistics.median(rest):.3f} | {sum(w <= 0.4 for w in wall)} |")
    if len(names) == 2:
        ratios = [r[f"{names[1]}_s"] / r[f"{names[0]}_s"] for r in rows]
        lines.append(f"\n{names[1]}/{names[0]} process time per world: median "
                     f"{statistics.median(ratios):.2f}x (range {min(ratios):.2f}-"
                     f"{max(ratios):.2f}x)")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "plan_process.json")
    parser.add_argument("--against", type=Path, help="an older tree to time alternately")
    args = parser.parse_args(argv)
    trees = {"new": ROOT}
    if args.against is not None:
        trees = {"old": args.against.resolve(), "new": ROOT}
    rows = _measure(trees, args.repeats)
    summary = _summary(rows, list(trees))
    print("\n".join(summary))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"repeats": args.repeats, "load_avg": os.getloadavg(),
                                    "rows": rows, "summary": summary}, indent=1),
                        encoding="utf-8")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
