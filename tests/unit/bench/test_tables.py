"""Benchmark worlds (determinism, validity) and a tiny benchmark run producing its files."""

from __future__ import annotations

import argparse
import csv
import json

import pytest
import yaml

from bench import tables as bench
from bench.dynamic import run_setg_replan, split_at
from bench.worlds import (
    DYNAMIC_INSTANCES,
    MAZE_INSTANCES,
    STATIC_INSTANCES,
    generate,
    instances,
    to_yaml,
)
from companion import bench_cmd
from mission.geometry import EllipseArray
from mission.optimal import shortest_path
from mission.world import world_from_mapping

SPECS = {s.name: s for s in instances("all")}


def test_tables_have_the_papers_instances():
    assert [s.name for s in STATIC_INSTANCES] == [f"C{i}" for i in range(1, 21)]
    assert [s.n_obstacles for s in STATIC_INSTANCES[:10]] == [10, 10, 60, 60, 80, 80,
                                                              38, 38, 38, 38]
    assert {s.side_km for s in STATIC_INSTANCES[10:]} == {200.0}
    assert [s.name for s in MAZE_INSTANCES] == [f"C{i}" for i in range(21, 27)]
    assert [s.name for s in DYNAMIC_INSTANCES] == [f"C{i}" for i in range(27, 33)]
    with pytest.raises(ValueError, match="suite must be one of"):
        instances("nope")


def test_generation_is_deterministic_and_seed_dependent():
    spec = SPECS["C4"]
    assert generate(spec, 3).mapping == generate(spec, 3).mapping
    assert generate(spec, 3).mapping != generate(spec, 4).mapping


def test_shared_maps_differ_only_in_start_and_goal():
    maps = [generate(SPECS[f"C{i}"], 1).mapping for i in (17, 18, 19, 20)]
    assert all(m["obstacles"] == maps[0]["obstacles"] for m in maps)
    assert len({(tuple(m["start"]), tuple(m["goal"])) for m in maps}) == 4


@pytest.mark.parametrize("name", ["C1", "C2", "C3", "C4", "C7", "C11", "C15", "C16",
                                  "C21", "C24", "C26", "C27", "C29", "C30", "C32"])
def test_world_files_are_valid_free_and_connected(name):
    inst = generate(SPECS[name], 0)
    text = to_yaml(inst.mapping, comment="test")
    world = world_from_mapping(yaml.safe_load(text))
    assert world == inst.world()
    every = world.inflated(include_unknown=True)
    arr = EllipseArray(every)
    for p in (world.start_m, world.goal_m):
        assert not arr.containing(*p).any()
    assert shortest_path(world.start_m, world.goal_m, every, bounds_m=world.bounds_m)
    if SPECS[name].suite == "unknown":
        assert not world.obstacles and world.unknown_obstacles
    if SPECS[name].suite == "popup":
        assert world.obstacles and world.unknown_obstacles
    if SPECS[name].suite == "static":
        assert len(world.obstacles) == SPECS[name].n_obstacles


def test_setg_replan_flies_a_verified_route():
    world = generate(SPECS["C30"], 0).world()
    r = run_setg_replan(world)
    assert r.ok, r.message
    arr = EllipseArray(world.inflated(include_unknown=True))
    assert arr.polyline_min_value(r.waypoints_m) >= 1.0


def test_split_at():
    import numpy as np

    flown, rest = split_at(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]), 3.0)
    assert flown.tolist() == [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]
    assert rest.tolist() == [[2.0, 1.0], [2.0, 2.0]]


def _args(tmp_path, **over):
    parser = argparse.ArgumentParser()
    bench_cmd.add_arguments(parser)
    argv = ["--seeds", "1", "--jobs", "1", "--out", str(tmp_path), "--no-progress",
            "--repeats", "1"]
    for key, val in over.items():
        argv += [f"--{key.replace('_', '-')}", str(val)]
    return parser.parse_args(argv)


def test_tiny_static_and_dynamic_bench_writes_its_files(tmp_path, capsys):
    args = _args(tmp_path, suite="all", instances="C2,C30")
    assert bench_cmd.run(args) == 0
    out = capsys.readouterr().out
    assert "Table II" in out and "Table IV" in out
    for f in ("rows.csv", "summary.json", "tables.md", "ratio_bars_static.png",
              "time_bars_static.png", "time_bars_unknown.png", "paths/C2.png", "paths/C30.png"):
        assert (tmp_path / f).is_file(), f
    rows = list(csv.DictReader((tmp_path / "rows.csv").open()))
    planners = {(r["instance"], r["planner"]) for r in rows}
    assert ("C2", "setg-tg") in planners and ("C2", "a*") in planners
    assert ("C30", "rrtrw") in planners and ("C30", "detg-tg") in planners
    c2 = next(r for r in rows if r["instance"] == "C2" and r["planner"] == "setg-tg")
    assert c2["ok"] == "True" and float(c2["ratio"]) >= 0.999
    assert json.loads((tmp_path / "summary.json").read_text())["seeds"] == 1


def test_tiny_planner_bench(tmp_path, capsys):
    assert bench.main(["--instances", "P1,P2", "--seeds", "1", "--jobs", "1", "--out",
                       str(tmp_path), "--no-progress", "--no-plots", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "Planner benchmark" in out and "Targets" in out
    assert (tmp_path / "tables.md").read_text().startswith("### Planner benchmark")


def test_write_worlds(tmp_path, capsys):
    args = _args(tmp_path, suite="maze", write_worlds=tmp_path / "w")
    assert bench_cmd.run(args) == 0
    files = sorted((tmp_path / "w").glob("*.yaml"))
    assert len(files) == 6
    for f in files:
        world_from_mapping(yaml.safe_load(f.read_text()))


@pytest.mark.parametrize("name", ["C2", "C9", "C23", "C31"])
def test_shipped_world_files_match_the_generator(name):
    from pathlib import Path

    inst = generate(SPECS[name], 0)
    path = Path(__file__).resolve().parents[3] / "configs" / "bench" / f"{inst.name}.yaml"
    shipped = yaml.safe_load(path.read_text())
    assert shipped == yaml.safe_load(to_yaml(inst.mapping)), (
        "regenerate: python -m bench.tables --suite all --seeds 1 --write-worlds configs/bench")


def test_both_families_are_reported_separately(tmp_path, capsys):
    assert bench.main(["--family", "both", "--instances", "P1,H1", "--seeds", "1", "--jobs",
                       "1", "--out", str(tmp_path), "--no-progress", "--no-plots",
                       "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    tuning = out.index("Tuning family")
    heldout = out.index("Held-out family")
    assert tuning < heldout
    assert "SETG-TG itself (issue 13)" in out and "Targets (issue 13)" in out
    with (tmp_path / "rows.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    by_family = {(r["family"], r["instance"], r["seed"]) for r in rows}
    assert by_family == {("tuning", "P1", "0"), ("heldout", "H1", "1000")}
    assert {r["planner"] for r in rows} == set(bench.PLANNER_SUITE_PLANNERS)
