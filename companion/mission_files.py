"""Mission files ground stations read: QGroundControl ``.plan``, ``QGC WPL 110``, JSON.

- ``.plan`` (QGC JSON, INTEROP §3.1): ``mission.items`` are SimpleItems with
  ``params`` = 7 values (NaN written as ``null``, lat/lon in plain degrees);
  ``plannedHomePosition`` is not an item; ``geoFence`` version 2 holds exclusion/inclusion
  ``polygons`` and ``circles``; ``rallyPoints`` version 2 holds ``points``. ComplexItems
  (survey, corridor, structure scan) are rejected with a clear message.
- ``.waypoints`` / ``.txt`` / ``.wp`` (``QGC WPL 110``, INTEROP §3.2, what Mission Planner,
  MAVProxy and ``pymavlink.mavwp`` read): 12 tab-separated columns; line 0 is home (AMSL,
  ``current = 1``), the mission items follow from index 1. A fence list is written to its
  own file in the same format without a home line (pymavlink's fence loader reads that).
- ``.json``: this project's lossless dump of the three lists and home.

All readers return a :class:`MissionFile` whose ``items`` are numbered from 0 without a home
slot (ArduPilot's is added at upload time by :func:`companion.mission_items.for_vehicle`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from companion.errors import ConfigError, OutputError
from companion.frames import deg_to_e7, e7_to_deg
from companion.messages import GLOBAL_FRAMES, MavCmd, MavFrame, MissionItem, MissionType
from companion.mission_items import HomeLocation

__all__ = [
    "MissionFile",
    "read_json",
    "read_mission_file",
    "read_qgc_plan",
    "read_wpl",
    "write_json",
    "write_mission_file",
    "write_qgc_plan",
    "write_wpl",
]

WPL_HEADER = "QGC WPL 110"
_WPL_SUFFIXES = {".waypoints", ".txt", ".wp"}
_FENCE_COMMANDS = {MavCmd.NAV_FENCE_RETURN_POINT, MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                   MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
                   MavCmd.NAV_FENCE_CIRCLE_EXCLUSION}
#: QGC AltitudeMode per frame (QGroundControlQmlGlobal.h): 1 relative, 2 absolute, 4 terrain.
_ALTITUDE_MODE = {0: 2, 5: 2, 3: 1, 6: 1, 10: 4, 11: 4}


@dataclass(frozen=True, slots=True)
class MissionFile:
    """The contents of a mission file: the three lists (each numbered from 0) and home."""

    items: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    home: HomeLocation | None = None


# -- helpers ---------------------------------------------------------------------------------
def _write_text(path: Path | str, text: str) -> None:
    """Write a file; an unwritable path is one :class:`~companion.errors.OutputError`."""
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from exc


def _nan_to_none(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


def _none_to_nan(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ConfigError(f"{where}: expected a number or null, got {v!r}")
    return float(v)


def _xy_to_file(item: MissionItem) -> tuple[float, float]:
    if item.frame in GLOBAL_FRAMES:
        return e7_to_deg(item.x), e7_to_deg(item.y)
    return float(item.x), float(item.y)


def _xy_from_file(frame: int, x: float, y: float, where: str) -> tuple[int, int]:
    if math.isnan(x) or math.isnan(y):
        return 0, 0
    if frame in GLOBAL_FRAMES:
        if not (-90.0 <= x <= 90.0 and -180.0 <= y <= 180.0):
            raise ConfigError(f"{where}: latitude/longitude out of range ({x}, {y})")
        return deg_to_e7(x), deg_to_e7(y)
    return round(x), round(y)


def _renumber(items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
    return tuple(replace(it, seq=i) for i, it in enumerate(items))


# -- QGroundControl .plan --------------------------------------------------------------------
def write_qgc_plan(path: Path | str, items: Sequence[MissionItem], *,
                   fence: Sequence[MissionItem] = (), rally: Sequence[MissionItem] = (),
                   home: HomeLocation, firmware_type: int = 12, vehicle_type: int = 1,
                   cruise_speed_mps: float = 15.0, hover_speed_mps: float = 5.0) -> None:
    """Write a QGroundControl ``.plan``.

    ``items`` are the mission items without a home slot; ``home`` becomes
    ``plannedHomePosition``; ``firmware_type`` is MAV_AUTOPILOT (3 ArduPilot, 12 PX4),
    ``vehicle_type`` MAV_TYPE (1 fixed wing, 2 quadrotor).
    """
    plan_items = []
    for it in items:
        x, y = _xy_to_file(it)
        entry: dict[str, Any] = {
            "type": "SimpleItem",
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": it.seq + 1,
            "frame": it.frame,
            "params": [_nan_to_none(it.param1), _nan_to_none(it.param2),
                       _nan_to_none(it.param3), _nan_to_none(it.param4), x, y,
                       _nan_to_none(it.z)],
        }
        if it.frame in _ALTITUDE_MODE:
            entry["Altitude"] = it.z
            entry["AltitudeMode"] = _ALTITUDE_MODE[it.frame]
            entry["AMSLAltAboveTerrain"] = None
        plan_items.append(entry)
    polygons, circles = _fence_to_qgc(fence)
    doc = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": firmware_type,
            "vehicleType": vehicle_type,
            "cruiseSpeed": cruise_speed_mps,
            "hoverSpeed": hover_speed_mps,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_amsl_m],
            "items": plan_items,
        },
        "geoFence": {"version": 2, "circles": circles, "polygons": polygons},
        "rallyPoints": {"version": 2,
                        "points": [[e7_to_deg(r.x), e7_to_deg(r.y), r.z] for r in rally]},
    }
    _write_text(path, json.dumps(doc, indent=4, allow_nan=False) + "\n")


def _fence_to_qgc(fence: Sequence[MissionItem]) -> tuple[list[Any], list[Any]]:
    polygons: list[Any] = []
    circles: list[Any] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                          MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION):
            n = max(int(it.param1), 1)
            group = fence[i:i + n]
            polygons.append({
                "version": 1,
                "inclusion": it.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                "polygon": [[e7_to_deg(g.x), e7_to_deg(g.y)] for g in group],
            })
            i += n
            continue
        if it.command in (MavCmd.NAV_FENCE_CIRCLE_EXCLUSION, MavCmd.NAV_FENCE_CIRCLE_INCLUSION):
            circles.append({
                "version": 1,
                "inclusion": it.command == MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
                "circle": {"center": [e7_to_deg(it.x), e7_to_deg(it.y)], "radius": it.param1},
            })
        i += 1
    return polygons, circles


def read_qgc_plan(path: Path | str) -> MissionFile:
    """Read a QGroundControl ``.plan``; errors name the file and the offending entry."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from exc
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise ConfigError(f"{p}: not a QGroundControl plan (fileType must be \"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or mission.get("version") != 2:
        raise ConfigError(f"{p}: mission.version must be 2, got "
                          f"{mission.get('version') if isinstance(mission, dict) else None!r}")
    home = None
    phome = mission.get("plannedHomePosition")
    if isinstance(phome, list) and len(phome) >= 2:
        home = HomeLocation(float(phome[0]), float(phome[1]),
                            float(phome[2]) if len(phome) > 2 and phome[2] is not None else 0.0)
    items: list[MissionItem] = []
    for k, entry in enumerate(mission.get("items", [])):
        where = f"{p}: mission.items[{k}]"
        kind = entry.get("type") if isinstance(entry, dict) else None
        if kind != "SimpleItem":
            raise ConfigError(f"{where}: {kind!r} items are not supported (only SimpleItem; "
                              f"convert surveys/corridors to waypoints in QGroundControl)")
        params = entry.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise ConfigError(f"{where}: params must be a list of 7 values")
        vals = [_none_to_nan(v, f"{where}.params[{i}]") for i, v in enumerate(params)]
        frame = int(entry.get("frame", MavFrame.GLOBAL_RELATIVE_ALT))
        x, y = _xy_from_file(frame, vals[4], vals[5], where)
        items.append(MissionItem(seq=len(items), frame=frame, command=int(entry["command"]),
                                 current=0, autocontinue=int(bool(entry.get("autoContinue",
                                                                            True))),
                                 param1=vals[0], param2=vals[1], param3=vals[2],
                                 param4=vals[3], x=x, y=y,
                                 z=0.0 if math.isnan(vals[6]) else vals[6]))
    fence = _fence_from_qgc(doc.get("geoFence"), p)
    rally_doc = doc.get("rallyPoints") or {}
    rally = tuple(
        MissionItem(seq=i, frame=int(MavFrame.GLOBAL_RELATIVE_ALT),
                    command=int(MavCmd.NAV_RALLY_POINT), x=deg_to_e7(float(pt[0])),
                    y=deg_to_e7(float(pt[1])), z=float(pt[2]) if len(pt) > 2 else 0.0,
                    mission_type=int(MissionType.RALLY))
        for i, pt in enumerate(rally_doc.get("points", []) if isinstance(rally_doc, dict)
                               else []))
    return MissionFile(tuple(items), fence, rally, home)


def _fence_from_qgc(geo: Any, p: Path) -> tuple[MissionItem, ...]:
    if not geo:
        return ()
    if not isinstance(geo, dict):
        raise ConfigError(f"{p}: geoFence must be an object")
    version = geo.get("version")
    if version == 1:
        return ()  # QGC silently ignores version 1 fences, so do we
    if version != 2:
        raise ConfigError(f"{p}: geoFence.version must be 2, got {version!r}")
    out: list[MissionItem] = []
    for k, poly in enumerate(geo.get("polygons", [])):
        verts = poly.get("polygon", [])
        if len(verts) < 3:
            raise ConfigError(f"{p}: geoFence.polygons[{k}] needs at least 3 vertices")
        cmd = (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION if poly.get("inclusion")
               else MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        for lat, lon in verts:
            out.append(MissionItem(seq=len(out), frame=int(MavFrame.GLOBAL), command=int(cmd),
                                   param1=float(len(verts)), x=deg_to_e7(float(lat)),
                                   y=deg_to_e7(float(lon)), mission_type=int(MissionType.FENCE)))
    for circle in geo.get("circles", []):
        c = circle["circle"]
        cmd = (MavCmd.NAV_FENCE_CIRCLE_INCLUSION if circle.get("inclusion")
               else MavCmd.NAV_FENCE_CIRCLE_EXCLUSION)
        out.append(MissionItem(seq=len(out), frame=int(MavFrame.GLOBAL), command=int(cmd),
                               param1=float(c["radius"]), x=deg_to_e7(float(c["center"][0])),
                               y=deg_to_e7(float(c["center"][1])),
                               mission_type=int(MissionType.FENCE)))
    return tuple(out)


# -- QGC WPL 110 ------------------------------------------------------------------------------
def _wpl_line(index: int, it: MissionItem, current: int) -> str:
    x, y = _xy_to_file(it)
    return (f"{index}\t{current}\t{it.frame}\t{it.command}\t{it.param1:.8f}\t{it.param2:.8f}\t"
            f"{it.param3:.8f}\t{it.param4:.8f}\t{x:.8f}\t{y:.8f}\t{it.z:.6f}\t"
            f"{it.autocontinue}")


def write_wpl(path: Path | str, items: Sequence[MissionItem], *,
              home: HomeLocation | None = None) -> None:
    """Write ``QGC WPL 110``: a mission (line 0 = ``home``, required) or a fence list
    (fence commands only, no home line)."""
    is_fence = bool(items) and all(it.command in _FENCE_COMMANDS for it in items)
    lines = [WPL_HEADER]
    offset = 0
    if not is_fence:
        if home is None:
            raise ValueError("a QGC WPL mission file needs a home position for line 0")
        home_item = MissionItem(seq=0, frame=int(MavFrame.GLOBAL),
                                command=int(MavCmd.NAV_WAYPOINT), x=deg_to_e7(home.lat_deg),
                                y=deg_to_e7(home.lon_deg), z=home.alt_amsl_m)
        lines.append(_wpl_line(0, home_item, 1))
        offset = 1
    lines.extend(_wpl_line(it.seq + offset, it, 0) for it in items)
    _write_text(path, "\n".join(lines) + "\n")


def read_wpl(path: Path | str) -> MissionFile:
    """Read ``QGC WPL 110`` (or 100): line 0 is home unless the file is a fence list."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from exc
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    if not lines or not lines[0].startswith("QGC WPL"):
        raise ConfigError(f"{p}: not a QGC WPL file (first line must be \"QGC WPL 110\")")
    if lines[0].split()[-1] not in ("110", "100"):
        raise ConfigError(f"{p}: unsupported format {lines[0]!r} (expected QGC WPL 110)")
    rows: list[MissionItem] = []
    for n, line in enumerate(lines[1:], start=2):
        cols = line.split()
        where = f"{p}: line {n}"
        if len(cols) != 12:
            raise ConfigError(f"{where}: expected 12 columns, got {len(cols)}")
        try:
            _index, current, frame, command = (int(c) for c in cols[:4])
            p1, p2, p3, p4, x, y, z = (float(c) for c in cols[4:11])
            autocontinue = int(cols[11])
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
        xi, yi = _xy_from_file(frame, x, y, where)
        rows.append(MissionItem(seq=len(rows), frame=frame, command=command, current=current,
                                autocontinue=autocontinue, param1=p1, param2=p2, param3=p3,
                                param4=p4, x=xi, y=yi, z=z))
    if rows and all(r.command in _FENCE_COMMANDS for r in rows):
        fence = tuple(replace(r, current=0, mission_type=int(MissionType.FENCE)) for r in rows)
        return MissionFile((), fence, (), None)
    if not rows:
        return MissionFile(())
    h = rows[0]
    home = HomeLocation(e7_to_deg(h.x), e7_to_deg(h.y), h.z)
    items = tuple(replace(r, current=0) for r in _renumber(rows[1:]))
    return MissionFile(items, (), (), home)


# -- JSON ------------------------------------------------------------------------------------
def _item_to_json(it: MissionItem) -> dict[str, Any]:
    d = asdict(it)
    for k, v in d.items():
        if isinstance(v, float) and math.isnan(v):
            d[k] = None
    return d


def _item_from_json(d: Any, where: str) -> MissionItem:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected an object")
    names = {f.name for f in fields(MissionItem)}
    unknown = set(d) - names
    if unknown:
        raise ConfigError(f"{where}: unknown key {sorted(unknown)[0]!r}")
    vals: dict[str, Any] = {k: (math.nan if v is None else v) for k, v in d.items()}
    try:
        return MissionItem(**vals)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def write_json(path: Path | str, mf: MissionFile) -> None:
    """Write the lossless JSON dump."""
    doc = {
        "format": "appatt-mission",
        "version": 1,
        "home": asdict(mf.home) if mf.home is not None else None,
        "mission": [_item_to_json(i) for i in mf.items],
        "fence": [_item_to_json(i) for i in mf.fence],
        "rally": [_item_to_json(i) for i in mf.rally],
    }
    _write_text(path, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def read_json(path: Path | str) -> MissionFile:
    """Read the JSON dump written by :func:`write_json`."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from exc
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != "appatt-mission":
        raise ConfigError(f"{p}: not an appatt-mission JSON file")
    home = HomeLocation(**doc["home"]) if doc.get("home") else None
    lists = [tuple(_item_from_json(d, f"{p}: {key}[{i}]") for i, d in enumerate(doc.get(key, [])))
             for key in ("mission", "fence", "rally")]
    return MissionFile(lists[0], lists[1], lists[2], home)


# -- by extension -----------------------------------------------------------------------------
#: The extensions :func:`write_mission_file` knows.
MISSION_FILE_SUFFIXES = (".plan", ".waypoints", ".txt", ".wp", ".json")


def write_mission_file(path: Path | str, mf: MissionFile, *, firmware_type: int = 12,
                       vehicle_type: int = 1, cruise_speed_mps: float = 15.0,
                       hover_speed_mps: float = 5.0) -> list[Path]:
    """Write by extension (``.plan``, ``.waypoints``/``.txt``/``.wp``, ``.json``).

    A WPL mission with a fence also writes ``<stem>.fence<suffix>``. The speeds go to a
    ``.plan``'s ``cruiseSpeed``/``hoverSpeed``. Returns the paths.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    home = mf.home or _first_position(mf.items) or HomeLocation(0.0, 0.0, 0.0)
    if suffix == ".plan":
        write_qgc_plan(p, mf.items, fence=mf.fence, rally=mf.rally, home=home,
                       firmware_type=firmware_type, vehicle_type=vehicle_type,
                       cruise_speed_mps=cruise_speed_mps, hover_speed_mps=hover_speed_mps)
        return [p]
    if suffix in _WPL_SUFFIXES:
        write_wpl(p, mf.items, home=home)
        out = [p]
        if mf.fence:
            fp = p.with_name(f"{p.stem}.fence{p.suffix}")
            write_wpl(fp, mf.fence)
            out.append(fp)
        return out
    if suffix == ".json":
        write_json(p, mf)
        return [p]
    raise ConfigError(f"{p}: unknown mission file type {suffix!r} "
                      f"(use .plan, .waypoints or .json)")


def read_mission_file(path: Path | str) -> MissionFile:
    """Read by extension (``.plan``, ``.waypoints``/``.txt``/``.wp``, ``.json``)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".plan":
        return read_qgc_plan(p)
    if suffix in _WPL_SUFFIXES:
        return read_wpl(p)
    if suffix == ".json":
        return read_json(p)
    raise ConfigError(f"{p}: unknown mission file type {suffix!r} "
                      f"(use .plan, .waypoints or .json)")


def _first_position(items: Sequence[MissionItem]) -> HomeLocation | None:
    for it in items:
        if it.frame in GLOBAL_FRAMES and (it.x or it.y):
            return HomeLocation(e7_to_deg(it.x), e7_to_deg(it.y), 0.0)
    return None
