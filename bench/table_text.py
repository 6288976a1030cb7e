"""Small text helpers the benchmark tables share: medians that skip NaN, numbers, markdown."""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Sequence

__all__ = ["fmt", "md_table", "median"]


def median(values: Iterable[float]) -> float:
    """The median of the finite values, NaN when there are none."""
    vals = [v for v in values if math.isfinite(v)]
    return statistics.median(vals) if vals else math.nan


def fmt(v: float, digits: int = 2) -> str:
    """``v`` with ``digits`` decimals, ``-`` when it is not finite."""
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    """A markdown table (no trailing newline)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return "\n".join(lines)
