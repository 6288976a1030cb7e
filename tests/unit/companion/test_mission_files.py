"""QGC .plan, QGC WPL 110 and JSON files: our round trips and pymavlink's mavwp loader."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from companion.errors import ConfigError
from companion.frames import LocalFrame
from companion.mission_files import (
    MissionFile,
    read_mission_file,
    read_qgc_plan,
    read_wpl,
    write_mission_file,
    write_qgc_plan,
    write_wpl,
)
from companion.mission_items import (
    Finish,
    HomeLocation,
    MissionOptions,
    build_fence,
    build_mission,
    item_mismatches,
)
from mission.geometry import Ellipse
from mission.vehicle import DEFAULT_VEHICLE

FRAME = LocalFrame(47.3977, 8.5456, 488.0)
HOME = HomeLocation(47.3977, 8.5456, 488.0)
ITEMS = build_mission(np.array([[0.0, 0.0], [1234.5, 678.9], [3000.0, -250.0]]), FRAME,
                      DEFAULT_VEHICLE)
RTL_ITEMS = build_mission(np.array([[0.0, 0.0], [500.0, 0.0]]), FRAME, DEFAULT_VEHICLE,
                          MissionOptions(finish=Finish.RTL))
FENCE = build_fence([Ellipse(1500.0, 300.0, 200.0, 80.0, 0.4)], FRAME, n_vertices=8)


def test_plan_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "m.plan"
    write_qgc_plan(path, ITEMS + RTL_ITEMS[-1:], fence=FENCE, home=HOME, firmware_type=3)
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["version"] == 2
    assert doc["mission"]["firmwareType"] == 3
    assert doc["mission"]["plannedHomePosition"] == [47.3977, 8.5456, 488.0]
    first = doc["mission"]["items"][1]
    assert first["type"] == "SimpleItem" and first["frame"] == 3 and first["command"] == 16
    assert first["params"][3] is None  # NaN yaw as null
    assert len(first["params"]) == 7 and first["AltitudeMode"] == 1
    assert doc["geoFence"]["version"] == 2
    assert doc["geoFence"]["polygons"][0]["inclusion"] is False
    assert len(doc["geoFence"]["polygons"][0]["polygon"]) == 8
    back = read_qgc_plan(path)
    expected = (*ITEMS, replace(RTL_ITEMS[-1], seq=len(ITEMS)))
    assert item_mismatches(expected, back.items) == []
    assert back.fence == FENCE
    assert back.home == HOME


def test_plan_rejects_complex_items_and_bad_versions(tmp_path: Path) -> None:
    path = tmp_path / "survey.plan"
    path.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "items": [{"type": "ComplexItem", "complexItemType": "survey"}]}}))
    with pytest.raises(ConfigError, match=r"mission.items\[0\]: 'ComplexItem' items are not "
                                          r"supported"):
        read_qgc_plan(path)
    path.write_text(json.dumps({"fileType": "Plan", "mission": {"version": 1, "items": []}}))
    with pytest.raises(ConfigError, match=r"mission\.version must be 2, got 1"):
        read_qgc_plan(path)
    path.write_text(json.dumps({"fileType": "Plan", "mission": {"version": 2, "items": []},
                                "geoFence": {"version": 3}}))
    with pytest.raises(ConfigError, match=r"geoFence\.version must be 2, got 3"):
        read_qgc_plan(path)


def test_wpl_round_trip_and_format(tmp_path: Path) -> None:
    path = tmp_path / "m.waypoints"
    write_wpl(path, ITEMS, home=HOME)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    assert lines[1].split("\t")[:4] == ["0", "1", "0", "16"]
    assert all(len(ln.split("\t")) == 12 for ln in lines[1:])
    back = read_wpl(path)
    assert back.home == HOME
    assert item_mismatches(ITEMS, back.items) == []
    assert [i.x for i in back.items] == [i.x for i in ITEMS]  # exact to 1e-7 deg


def test_wpl_files_load_in_pymavlink_mavwp(tmp_path: Path) -> None:
    from pymavlink import mavwp

    path = tmp_path / "m.waypoints"
    write_wpl(path, ITEMS, home=HOME)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(ITEMS) + 1
    home = loader.wp(0)
    assert (home.seq, home.current, home.frame, home.command) == (0, 1, 0, 16)
    for it in ITEMS:
        w = loader.wp(it.seq + 1)
        assert (w.frame, w.command, w.autocontinue) == (it.frame, it.command, it.autocontinue)
        assert round(w.x * 1e7) == it.x and round(w.y * 1e7) == it.y
        assert w.z == pytest.approx(it.z)
        assert w.param2 == pytest.approx(it.param2)
    # and what mavwp writes, we read (mavwp prints 6 decimals: 1e-6 degree)
    saved = tmp_path / "saved.waypoints"
    loader.save(str(saved))
    again = read_wpl(saved)
    assert len(again.items) == len(ITEMS)
    for a, b in zip(again.items, ITEMS, strict=True):
        assert abs(a.x - b.x) <= 10 and abs(a.y - b.y) <= 10 and a.command == b.command


def test_fence_wpl_loads_in_pymavlink_fence_loader(tmp_path: Path) -> None:
    path = tmp_path / "m.fence.waypoints"
    write_wpl(path, FENCE)
    assert read_wpl(path).fence == tuple(FENCE)
    # pymavlink's fence loader needs MAVLink 2 chosen before mavutil is imported
    code = ("from pymavlink import mavwp; import sys; f = mavwp.MissionItemProtocol_Fence(); "
            "n = f.load(sys.argv[1]); w = f.item(0); "
            "print(n, w.command, int(w.param1), round(w.x * 1e7), round(w.y * 1e7))")
    out = subprocess.run([sys.executable, "-c", code, str(path)], check=True, text=True,
                         capture_output=True, env={**os.environ, "MAVLINK20": "1"},
                         timeout=30).stdout.split()
    assert [int(v) for v in out] == [len(FENCE), 5002, 8, FENCE[0].x, FENCE[0].y]


def test_mission_file_by_extension(tmp_path: Path) -> None:
    mf = MissionFile(ITEMS, FENCE, (), HOME)
    for name in ("a.plan", "a.json"):
        written = write_mission_file(tmp_path / name, mf)
        assert written == [tmp_path / name]
        back = read_mission_file(tmp_path / name)
        assert item_mismatches(ITEMS, back.items) == [] and back.fence == FENCE
    written = write_mission_file(tmp_path / "a.waypoints", mf)
    assert written == [tmp_path / "a.waypoints", tmp_path / "a.fence.waypoints"]
    assert item_mismatches(ITEMS, read_mission_file(tmp_path / "a.waypoints").items) == []
    with pytest.raises(ConfigError, match=r"unknown mission file type '.kml'"):
        write_mission_file(tmp_path / "a.kml", mf)


def test_json_keeps_nan_as_null(tmp_path: Path) -> None:
    write_mission_file(tmp_path / "a.json", MissionFile(ITEMS, (), (), None))
    doc = json.loads((tmp_path / "a.json").read_text())
    assert doc["mission"][1]["param4"] is None
    assert math.isnan(read_mission_file(tmp_path / "a.json").items[1].param4)


def test_wpl_errors_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\n")
    with pytest.raises(ConfigError, match="line 2: expected 12 columns, got 11"):
        read_wpl(path)
    path.write_text("hello\n")
    with pytest.raises(ConfigError, match="not a QGC WPL file"):
        read_wpl(path)
