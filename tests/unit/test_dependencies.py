"""Dependencies point one way: the planning core (every module of ``mission``) imports no
I/O, MAVLink, companion or benchmark code, and no command-line or process-pool machinery
(that lives in ``bench`` and ``companion``)."""

from __future__ import annotations

import ast
import importlib.util
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import mission

FORBIDDEN = ("pymavlink", "yaml", "companion", "mavsdk", "pydantic", "matplotlib", "bench",
             "sitl_stub", "tests")
#: imported by no module of mission itself (scipy brings argparse and concurrent along)
EDGE_STDLIB = ("argparse", "multiprocessing", "concurrent", "socket", "asyncio",
               "subprocess")
#: called by no module of mission: printing, files, prompts
EDGE_CALLS = ("print", "open", "input")


def _mission_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.walk_packages(mission.__path__, "mission."))


def test_every_module_of_mission_is_covered() -> None:
    names = _mission_modules()
    assert "mission.planner" in names and "mission.flight_route" in names
    assert not [n for n in names if "bench" in n or "baselines" in n], names


def test_importing_mission_pulls_in_no_edge_packages() -> None:
    modules = ["mission", *_mission_modules()]
    code = (
        f"import importlib, json, sys\nfor m in {modules!r}: importlib.import_module(m)\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert json.loads(out.stdout) == []


def test_no_module_of_mission_parses_arguments_prints_or_opens_files() -> None:
    found = []
    for name in _mission_modules():
        spec = importlib.util.find_spec(name)
        assert spec is not None and spec.origin is not None
        tree = ast.parse(Path(spec.origin).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                roots = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                roots = [(node.module or "").split(".")[0]]
            else:
                roots = []
            found += [f"{name}: import {r}" for r in roots if r in EDGE_STDLIB]
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id in EDGE_CALLS:
                found.append(f"{name}:{node.lineno}: {node.func.id}()")
    assert found == []
