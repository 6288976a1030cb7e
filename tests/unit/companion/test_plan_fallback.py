"""``companion plan``: exit 0 through the optimal fallback, exit 4 naming the shortest route."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.cli import main

ROOT = Path(__file__).resolve().parents[3]
BENCH = ROOT / "configs" / "bench"
#: C14: the optimum about 251.2 km (see tests/unit/mission/test_pipeline.py).
C14 = BENCH / "C14-E4-s0.yaml"
#: C20: SETG-TG's route (with its decision search) about 237.9 km, the optimum about 207.4 km.
#: (C14 served until the decision search brought SETG-TG's route there to 251.5 km.)
C20 = BENCH / "C20-E5-s0.yaml"


def _fixed_wing_with_range(tmp_path: Path, range_m: float) -> Path:
    """The shipped fixed-wing profile with another max_range_m (profiles are strict)."""
    text = (ROOT / "configs" / "vehicles" / "fixed_wing.yaml").read_text(encoding="utf-8")
    lines = [f"max_range_m: {range_m:.0f}" if ln.startswith("max_range_m:") else ln
             for ln in text.splitlines()]
    path = tmp_path / "v.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_setg_route_over_range_exits_0_with_the_optimal_route(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    vehicle = _fixed_wing_with_range(tmp_path, 220_000.0)
    assert main(["plan", str(C20), "--vehicle", str(vehicle)]) == 0
    out = capsys.readouterr().out
    assert "planner: optimal (fallback: SETG-TG route failed route_length_m" in out
    assert "status: ok" in out


def test_range_below_the_optimum_exits_4_naming_it(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    vehicle = _fixed_wing_with_range(tmp_path, 200_000.0)
    assert main(["plan", str(C14), "--vehicle", str(vehicle)]) == 4
    err = capsys.readouterr().err
    assert err.startswith("companion plan: check failed: SETG-TG's route failed (route_length_m")
    assert "no route can pass: the shortest collision-free route is 251." in err
    assert "km, over the 200 km range" in err
    assert len(err.strip().splitlines()) == 1
