"""Many seeded simulated flights through a process pool, for the benchmark scripts
(:mod:`bench.sim_flights`, :mod:`bench.traffic_encounters`): a SIGTERM stops the run and
keeps the flights flown so far; a snapshot of the figures is written every few flights."""

from __future__ import annotations

import json
import multiprocessing
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["fly_all", "write_summary"]

Row = dict[str, Any]


def _worker_init() -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # Pool.terminate() must end a worker


def fly_all(run: Callable[[int], Row], idx: range, *, jobs: int, write_every: int,
            snapshot: Callable[[list[Row], float], object]) -> tuple[list[Row], float]:
    """``run(i)`` for every ``i`` of ``idx`` on ``jobs`` forked workers, in the order they
    finish; ``snapshot(rows, wall_s)`` every ``write_every`` flights. Returns the rows and
    the wall time (fewer rows when a SIGTERM stopped the run)."""
    stop = {"now": False}

    def on_term(signum: int, frame: object) -> None:
        stop["now"] = True

    signal.signal(signal.SIGTERM, on_term)
    t0 = time.monotonic()
    rows: list[Row] = []
    with multiprocessing.get_context("fork").Pool(jobs, initializer=_worker_init) as pool:
        results = pool.imap_unordered(run, idx, chunksize=1)
        while len(rows) < len(idx) and not stop["now"]:
            try:
                row = results.next(timeout=1.0)
            except multiprocessing.TimeoutError:
                continue
            rows.append(row)
            k = len(rows)
            if k % write_every == 0:
                snapshot(rows, time.monotonic() - t0)
                print(f"{k}/{len(idx)} flights, {time.monotonic() - t0:.0f} s", flush=True)
        if stop["now"]:
            print(f"stopped after {len(rows)} flights", flush=True)
            pool.terminate()
    return rows, time.monotonic() - t0


def write_summary(out: Path, stem: str, summary: dict[str, Any], rows: list[Row], md: str,
                  requested: int) -> str:
    """``<stem>.json`` (the summary and every flight) and ``<stem>.md`` in ``out``; a
    partial run's markdown says so first. Returns the markdown."""
    if len(rows) < requested:
        md = (f"**Partial: {len(rows)} of the {requested} flights requested were flown when "
              f"the run was stopped or this snapshot was written.**\n\n") + md
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps({"summary": summary, "flights": rows},
                                                 indent=1))
    (out / f"{stem}.md").write_text(md)
    return md
