"""The lazily built A* graph of mission.optimal gives the eager Dijkstra graph's optimum."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mission import optimal
from mission.geometry import Ellipse, EllipseArray
from mission.optimal import OptimalPath, _bitangents, _PairStore
from mission.setg_tg import verify_route
from mission.world import world_from_mapping

ROOT = Path(__file__).resolve().parents[3]


def _both(monkeypatch: pytest.MonkeyPatch, start: tuple[float, float],
          goal: tuple[float, float], obstacles: list[Ellipse],
          bounds: tuple[float, float, float, float] | None
          ) -> tuple[OptimalPath | None, OptimalPath | None]:
    out = []
    for lazy in (False, True):
        monkeypatch.setattr(optimal, "LAZY", lazy)
        monkeypatch.setattr(optimal, "LAZY_MIN_OBSTACLES", 0)
        out.append(optimal.shortest_path(start, goal, obstacles, bounds_m=bounds))
    return out[0], out[1]


def _assert_same(eager: OptimalPath | None, lazy: OptimalPath | None,
                 obstacles: list[Ellipse], bounds: tuple[float, float, float, float] | None
                 ) -> None:
    assert (eager is None) == (lazy is None)
    if eager is None or lazy is None:
        return
    assert lazy.arc_length_m == pytest.approx(eager.arc_length_m, rel=1e-9)
    assert verify_route(EllipseArray(obstacles), lazy.polyline_m, bounds)


@st.composite
def _worlds(draw: st.DrawFn) -> list[Ellipse]:
    n = draw(st.integers(1, 14))
    out = []
    for _ in range(n):
        a = draw(st.floats(0.5, 4.0))
        out.append(Ellipse(draw(st.floats(3.0, 37.0)), draw(st.floats(-12.0, 12.0)), a,
                           a * draw(st.floats(0.2, 1.0)), draw(st.floats(0.0, math.pi))))
    return out


@settings(deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(_worlds(), st.booleans())
def test_lazy_and_eager_graphs_give_the_same_optimum(
        monkeypatch: pytest.MonkeyPatch, obstacles: list[Ellipse], bounded: bool) -> None:
    start, goal = (0.0, 0.0), (40.0, 0.0)
    if any(e.inflated(0.01).contains(*p) for e in obstacles for p in (start, goal)):
        return
    bounds = (-2.0, -15.0, 42.0, 15.0) if bounded else None
    eager, lazy = _both(monkeypatch, start, goal, obstacles, bounds)
    _assert_same(eager, lazy, obstacles, bounds)


@pytest.mark.parametrize("name", ["dense.yaml", "utrap.yaml", "channel.yaml", "corridor.yaml"])
def test_lazy_and_eager_graphs_agree_on_shipped_worlds(monkeypatch: pytest.MonkeyPatch,
                                                       name: str) -> None:
    world = world_from_mapping(yaml.safe_load(
        (ROOT / "configs" / "worlds" / name).read_text(encoding="utf-8")))
    obstacles = list(world.inflated())
    eager, lazy = _both(monkeypatch, world.start_m, world.goal_m, obstacles, world.bounds_m)
    assert eager is not None
    _assert_same(eager, lazy, obstacles, world.bounds_m)


def _store(n: int) -> tuple[_PairStore, EllipseArray]:
    rng = np.random.default_rng(5)
    ells = [Ellipse(float(rng.uniform(0, 50)), float(rng.uniform(0, 50)), 2.0,
                    float(rng.uniform(0.5, 2.0)), float(rng.uniform(0, math.pi)))
            for _ in range(n)]
    padded = EllipseArray(ells)
    return _PairStore(padded), padded


def test_pair_store_returns_the_pairs_tangents_whichever_ellipse_asks() -> None:
    store, padded = _store(12)
    partners = np.array([0, 4, 9], dtype=np.intp)
    ei, ej, p_i, p_j = store.tangents_of([(6, partners)])
    want = _bitangents(padded, np.array([0, 4, 6], dtype=np.intp),
                       np.array([6, 6, 9], dtype=np.intp))
    got = sorted(zip(ei.tolist(), ej.tolist(), p_i.tolist(), p_j.tolist(), strict=True))
    ref = sorted(zip(want[0].tolist(), want[1].tolist(), want[2].tolist(), want[3].tolist(),
                     strict=True))
    assert got == ref  # bit for bit: each pair is computed as (min, max)
    back = store.tangents_of([(9, np.array([6], dtype=np.intp))])
    sel = (ei == 6) & (ej == 9)
    assert np.array_equal(back[2], p_i[sel]) and np.array_equal(back[3], p_j[sel])


def test_pair_store_computes_each_ask_once(monkeypatch: pytest.MonkeyPatch) -> None:
    store, _padded = _store(8)
    asks = [(2, np.array([0, 5], dtype=np.intp)), (3, np.array([1], dtype=np.intp))]
    first = store.tangents_of(asks)
    calls: list[int] = []

    def counting(e: EllipseArray, pi: np.ndarray, pj: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        calls.append(len(pi))
        return _bitangents(e, pi, pj)

    monkeypatch.setattr(optimal, "_bitangents", counting)
    again = store.tangents_of(asks)
    assert calls == []
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a, b)
    store.tangents_of([(2, np.array([0, 5, 7], dtype=np.intp))])
    assert calls == [1]  # only the new pair (2, 7)
