"""``companion plan``: exit 0 through the optimal fallback, exit 4 naming the shortest route."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.cli import main

BENCH = Path(__file__).resolve().parents[3] / "configs" / "bench"


def test_setg_route_over_range_exits_0_with_the_optimal_route(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(BENCH / "C20-E5-s0.yaml")]) == 0
    out = capsys.readouterr().out
    assert "planner: optimal (fallback: SETG-TG route failed route_length_m" in out
    assert "status: ok" in out


def test_range_below_the_optimum_exits_4_naming_it(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    vehicle = tmp_path / "v.yaml"
    vehicle.write_text("max_range_m: 200000\n", encoding="utf-8")
    assert main(["plan", str(BENCH / "C20-E5-s0.yaml"), "--vehicle", str(vehicle)]) == 4
    err = capsys.readouterr().err
    assert err.startswith("companion plan: check failed: SETG-TG's route failed (route_length_m")
    assert "no route can pass: the shortest collision-free route is 207.3" in err
    assert "km, over the 200 km range" in err
    assert len(err.strip().splitlines()) == 1
