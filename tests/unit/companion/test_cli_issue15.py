"""Issue 15, the items that need no vehicle: exit codes, help, outputs, files, options.

Every command runs in-process through :func:`companion.cli.main`; none of these opens a
link (a test that would reach the link asserts it did not: no "waiting for" line).
"""

from __future__ import annotations

import re
import socket
import tomllib
from importlib import metadata
from pathlib import Path
from typing import Any

import pytest
import yaml

from companion.cli import build_parser, main
from companion.commands import CommandRefused
from companion.errors import (
    ConfigError,
    FlightNotCompleted,
    LinkError,
    LinkTimeoutError,
    MissionUploadError,
    ObstacleEntered,
    OutputError,
)
from companion.exit_codes import EPILOG, ExitCode, exit_code_for
from companion.link import Endpoint, Scheme
from companion.mission_files import read_qgc_plan
from mission.errors import ConstraintViolation, InvalidWorldError, NoPathError

ROOT = Path(__file__).resolve().parents[3]
WORLDS = ROOT / "configs" / "worlds"
VEHICLES = ROOT / "configs" / "vehicles"
DEFAULT = str(WORLDS / "default.yaml")
COMMANDS = ["plan", "upload", "download", "fly", "status", "abort", "bench"]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def _one_clean_error(err: str) -> str:
    """The single error line of a failed command (no traceback, no link opened)."""
    assert "Traceback" not in err
    assert "waiting for the autopilot" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


# -- item 9: exit codes ---------------------------------------------------------------------
@pytest.mark.parametrize(("exc", "code"), [
    (ConfigError("x"), 2), (OutputError("x"), 2), (InvalidWorldError("f", "x"), 2),
    (NoPathError("x"), 3), (ConstraintViolation("x"), 4),
    (LinkError("x"), 5), (LinkTimeoutError("x"), 5),
    (MissionUploadError("x", result=None, step="item 3"), 5),
    (MissionUploadError("x", result=None, step="validate"), 2),
    (MissionUploadError("x", result=None, step="verify"), 4),
    (MissionUploadError("x", result=1, step="count"), 6),
    (CommandRefused("x", command=400, result=4), 6),
    (FlightNotCompleted("x"), 7), (ObstacleEntered("x"), 8),
    (KeyboardInterrupt(), 130), (KeyError("bug"), 1),
])
def test_exit_code_by_exception_type(exc: BaseException, code: int) -> None:
    assert exit_code_for(exc) == code


def test_exit_codes_are_the_documented_ones() -> None:
    assert {c.name: int(c) for c in ExitCode} == {
        "OK": 0, "INTERNAL": 1, "BAD_INPUT": 2, "NO_PATH": 3, "CHECK_FAILED": 4, "LINK": 5,
        "REFUSED": 6, "NOT_REACHED": 7, "OBSTACLE_ENTERED": 8, "SEPARATION_LOST": 9,
        "INTERRUPTED": 130}
    for code in ExitCode:
        if code is not ExitCode.OK:
            assert f"{int(code)} " in EPILOG


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_every_help_lists_the_exit_codes(command: str | None,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--help"] if command is None else [command, "--help"]
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert " ".join(EPILOG.split()) in text


# -- item 11: --version, logging options after the sub-command --------------------------------
def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"companion {metadata.version('appatt-companion')}\n"


def test_log_level_and_verbose_after_the_sub_command() -> None:
    parser = build_parser()
    assert parser.parse_args(["plan", DEFAULT, "--log-level", "debug"]).log_level == "DEBUG"
    assert parser.parse_args(["--log-level", "ERROR", "plan", DEFAULT]).log_level == "ERROR"
    assert parser.parse_args(["plan", DEFAULT, "-vv"]).verbose == 2
    assert parser.parse_args(["-v", "plan", DEFAULT]).verbose == 1
    args = parser.parse_args(["upload", DEFAULT, "--sysid", "3", "--source-system", "250",
                              "--source-component", "195"])
    assert (args.sysid, args.source_system, args.source_component) == (3, 250, 195)


# -- item 3: no tracebacks --------------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["plan", DEFAULT, "--qgc", "/nonexistent/x.plan"],
    ["plan", DEFAULT, "--wpl", "/nonexistent/x.waypoints"],
    ["plan", DEFAULT, "--out", "/nonexistent/route.json"],
    ["plan", DEFAULT, "--plot", "/nonexistent/route.png"],
    ["download", "--out", "/nonexistent/x.plan"],
    ["upload", DEFAULT, "--tlog", "/proc/t.tlog"],
    ["fly", DEFAULT, "--track", "/nonexistent/t.json"],
])
def test_unwritable_outputs_are_one_line_before_any_work(
        argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(capsys, *argv, *(["--connect", f"udpin:127.0.0.1:{_free_udp_port()}"]
                                          if argv[0] != "plan" else []))
    assert rc == ExitCode.BAD_INPUT
    line = _one_clean_error(err)
    assert argv[-1] in line and ("does not exist" in line or "cannot write" in line), line
    assert out == ""  # nothing planned, nothing printed


def test_world_file_not_utf8(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = tmp_path / "latin1.yaml"
    world.write_bytes(b"name: caf\xe9\nbounds: [0, 0, 10, 10]\nstart: [1, 1]\ngoal: [9, 9]\n")
    rc, _out, err = _run(capsys, "plan", str(world))
    assert rc == ExitCode.BAD_INPUT
    line = _one_clean_error(err)
    assert f"{world}: not UTF-8 text (byte 0xe9 at line 1)" in line


# -- item 4: --tlog creates no folder -----------------------------------------------------------
def test_tlog_in_a_missing_folder_is_refused_and_nothing_created(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tlog = tmp_path / "a" / "b" / "t.tlog"
    rc, _out, err = _run(capsys, "upload", DEFAULT, "--tlog", str(tlog), "--connect",
                         f"udpin:127.0.0.1:{_free_udp_port()}")
    assert rc == ExitCode.BAD_INPUT
    assert f"the folder {tlog.parent} does not exist" in _one_clean_error(err)
    assert not (tmp_path / "a").exists()


# -- item 5: strict profiles, every unknown key at once ------------------------------------------
def test_a_multirotor_profile_needs_its_own_figures(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    v = tmp_path / "v.yaml"
    v.write_text("type: multirotor\n")
    rc, out, err = _run(capsys, "plan", DEFAULT, "--vehicle", str(v))
    assert rc == ExitCode.BAD_INPUT and out == ""
    line = _one_clean_error(err)
    assert ("cruise_speed_mps, max_range_m, altitude_m, acceptance_radius_m, sensor_range_m, "
            "leg_limit_m: missing (required for a multirotor profile") in line


def test_a_fixed_wing_profile_needs_its_turn_radius(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    data = yaml.safe_load((VEHICLES / "fixed_wing.yaml").read_text())
    del data["min_turn_radius_m"]
    v = tmp_path / "v.yaml"
    v.write_text(yaml.safe_dump(data))
    rc, _out, err = _run(capsys, "plan", DEFAULT, "--vehicle", str(v))
    assert rc == ExitCode.BAD_INPUT
    assert "min_turn_radius_m: missing (required for a fixed_wing profile" in err


def test_profile_unknown_keys_all_at_once(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    data = yaml.safe_load((VEHICLES / "multirotor.yaml").read_text())
    v = tmp_path / "v.yaml"
    v.write_text(yaml.safe_dump({**data, "speed": 3, "turn_radius": 1}))
    rc, _out, err = _run(capsys, "plan", DEFAULT, "--vehicle", str(v))
    assert rc == ExitCode.BAD_INPUT
    assert "vehicle: unknown keys 'speed', 'turn_radius' (allowed: " in _one_clean_error(err)


def test_world_unknown_keys_all_at_once(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    data: dict[str, Any] = yaml.safe_load((WORLDS / "default.yaml").read_text())
    data["colour"] = "red"
    data["obstacles"][1]["tilt"] = 3
    data["origin"]["height"] = 1
    w = tmp_path / "w.yaml"
    w.write_text(yaml.safe_dump(data))
    rc, _out, err = _run(capsys, "plan", str(w))
    assert rc == ExitCode.BAD_INPUT
    line = _one_clean_error(err)
    assert "world: 3 unknown keys: 'colour' (allowed: " in line
    assert "'origin.height' (allowed: alt_m, lat_deg, lon_deg)" in line
    assert "'obstacles[1].tilt' (allowed: a, b, center, theta_deg)" in line


# -- item 1: the fence is checked before the link opens --------------------------------------
def test_a_fence_too_big_is_refused_before_the_link(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(capsys, "upload", str(WORLDS / "dense.yaml"), "--fence", "--connect",
                        f"udpin:127.0.0.1:{_free_udp_port()}", "--heartbeat-timeout", "1",
                        "--no-origin-check")
    assert rc == ExitCode.CHECK_FAILED
    lines = [ln for ln in err.splitlines() if "error" in ln]
    assert "waiting for the autopilot" not in err and "vehicle" not in out
    assert len(lines) == 1 and "fence not uploadable: 2880 items exceed the supported " \
        "maximum 700; --fence-shape circle needs 120 items" in lines[0]


# -- items 13, 14: plan output -------------------------------------------------------------------
def test_qgc_refuses_the_wrong_extension(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(capsys, "plan", DEFAULT, "--qgc", str(tmp_path / "x.waypoints"))
    assert rc == ExitCode.BAD_INPUT and out == ""
    assert "--qgc" in err and "expected a file ending in .plan, got '.waypoints'" in err
    assert not (tmp_path / "x.waypoints").exists()


def test_failed_check_says_the_mission_files_were_not_written_and_prints_the_plot(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = yaml.safe_load((VEHICLES / "fixed_wing.yaml").read_text())
    v = tmp_path / "short.yaml"
    v.write_text(yaml.safe_dump({**data, "max_range_m": 3000}))
    qgc, wpl, png = tmp_path / "m.plan", tmp_path / "m.waypoints", tmp_path / "p.png"
    rc, out, _err = _run(capsys, "plan", DEFAULT, "--vehicle", str(v), "--qgc", str(qgc),
                         "--wpl", str(wpl), "--plot", str(png))
    assert rc == ExitCode.CHECK_FAILED
    assert f"plot: {png}" in out.splitlines() and png.stat().st_size > 1000
    assert f"mission file: {qgc} and {wpl} NOT written (the route did not pass)" in out
    assert not qgc.exists() and not wpl.exists()


def test_km_world_report_has_one_unit_and_labels_the_clearance(
        capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _err = _run(capsys, "plan", str(WORLDS / "dense.yaml"))
    assert rc in (ExitCode.OK, ExitCode.CHECK_FAILED)
    report = out.split("checks (SI units")[0]
    assert "min clearance to the inflated outlines (obstacle + r_safe): " in report
    assert not re.search(r"\d m\b", report), report  # km world: no metres before the checks
    assert "min turn radius 0.2 km" in report and "e+" not in report


def test_plan_fence_goes_into_the_plan_file(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    qgc = tmp_path / "m.plan"
    rc, out, _err = _run(capsys, "plan", DEFAULT, "--qgc", str(qgc), "--fence")
    assert rc == ExitCode.OK and f"mission file: {qgc}" in out
    mf = read_qgc_plan(qgc)
    assert len(mf.fence) == 192 and len(mf.items) > 2  # 8 obstacles x 24-gon
    rc, _out, err = _run(capsys, "plan", DEFAULT, "--fence")
    assert rc == ExitCode.BAD_INPUT and "only a --qgc .plan file carries a geofence" in err


def test_plot_titles_have_plain_digits() -> None:
    from companion.plot import length_text
    from mission.world import world_from_mapping

    w = world_from_mapping({"bounds": [0, 0, 2e4, 2e4], "start": [1, 1], "goal": [9, 9]})
    assert length_text(10912.4, w) == "10912 m"


# -- item 10: serial URLs --------------------------------------------------------------------
@pytest.mark.parametrize(("url", "baud", "device", "rate"), [
    ("/dev/ttyUSB0", None, "/dev/ttyUSB0", 57600),
    ("/dev/ttyUSB0", 921600, "/dev/ttyUSB0", 921600),
    ("/dev/ttyUSB0,115200", None, "/dev/ttyUSB0", 115200),
    ("/dev/serial0:921600", None, "/dev/serial0", 921600),
    ("serial:/dev/ttyACM0:57600", 57600, "/dev/ttyACM0", 57600),
    ("serial:///dev/ttyAMA0:921600", None, "/dev/ttyAMA0", 921600),
])
def test_serial_urls(url: str, baud: int | None, device: str, rate: int) -> None:
    ep = Endpoint.parse(url, baud=baud)
    assert (ep.scheme, ep.host, ep.baud) == (Scheme.SERIAL, device, rate)


@pytest.mark.parametrize(("url", "baud", "message"), [
    ("/dev/ttyUSB0,57600", 921600, "says 57600 baud but --baud says 921600"),
    ("/dev/ttyUSB0,fast", None, "baud rate 'fast' is not a number"),
    ("/dev/ttyUSB0", 10, "baud rate 10 out of range"),
])
def test_bad_serial_urls(url: str, baud: int | None, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Endpoint.parse(url, baud=baud)


def test_a_missing_serial_device_is_a_link_error(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    rc, _out, err = _run(capsys, "status", "--connect", "/dev/ttyNOPE9", "--baud", "921600",
                         "--tlog", str(tmp_path / "s.tlog"))
    assert rc == ExitCode.LINK
    assert "cannot open serial:/dev/ttyNOPE9:921600" in err and "Traceback" not in err


# -- item 16: the licence metadata --------------------------------------------------------------
def test_license_is_an_spdx_expression() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"  # PEP 639 string, not the deprecated table
    assert not any(c.startswith("License ::") for c in meta["project"].get("classifiers", []))
    assert "setuptools>=77" in meta["build-system"]["requires"]


# -- item 14: a failed bench run is marked in the bar charts ---------------------------------
def test_bench_bars_mark_a_failed_run(tmp_path: Path) -> None:
    import math

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as real_plt

    from bench import tables as bench

    figures: list[Any] = []

    class _KeepFigures:
        """pyplot, but figures stay open so the test can look at what was drawn."""

        def subplots(self, *a: Any, **kw: Any) -> Any:
            fig, ax = real_plt.subplots(*a, **kw)
            figures.append((fig, ax))
            return fig, ax

        def close(self, fig: Any) -> None:
            pass

    def row(instance: str, planner: str, ok: bool, seed: int) -> dict[str, Any]:
        return {"instance": instance, "planner": planner, "ok": ok, "seed": seed,
                "length_km": 10.0 if ok else math.nan, "ratio": 1.1 if ok else math.nan,
                "time_ms": 2.0, "fallback": False, "optimum_km": 9.0, "suite": "static"}

    rows = [row("C1", "setg-tg", True, s) for s in range(2)] + \
        [row("C1", "rrt", False, s) for s in range(2)] + \
        [row("C2", "setg-tg", True, 0), row("C2", "setg-tg", False, 1)] + \
        [row("C2", "rrt", True, s) for s in range(2)]
    files = bench._bars(tmp_path, rows, "static", _KeepFigures())
    try:
        assert len(files) == 2 and all(f.stat().st_size > 1000 for f in files)
        ratio_ax = figures[0][1]
        crosses = [ln for ln in ratio_ax.lines if ln.get_marker() == "x"]
        assert len(crosses) == 1 and crosses[0].get_color() == "red"
        assert crosses[0].get_label() == "failed: no route on any seed"
        assert [t.get_text() for t in ratio_ax.texts] == ["50%"]  # C2 setg-tg: 1 of 2 seeds
    finally:
        for fig, _ax in figures:
            real_plt.close(fig)


def test_plan_plot_draws_unknown_obstacles_dashed_and_start_apart_from_goal(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    from matplotlib.figure import Figure

    drawn: list[Any] = []
    real_savefig = Figure.savefig

    def keep(self: Any, *a: Any, **kw: Any) -> Any:
        drawn.append(self)
        return real_savefig(self, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", keep)
    png = tmp_path / "p.png"
    rc, out, _err = _run(capsys, "plan", str(WORLDS / "default_popup.yaml"), "--plot", str(png))
    assert rc == ExitCode.OK and f"plot: {png}" in out
    (ax,) = drawn[0].axes
    unknown = [ln for ln in ax.lines
               if str(ln.get_label()).startswith("unknown obstacle")]
    assert len(unknown) == 1 and unknown[0].get_linestyle() == "--"
    markers = {str(ln.get_label()): ln.get_marker() for ln in ax.lines}
    assert markers["start"] != markers["goal"]
    assert "e+" not in ax.get_title()


@pytest.mark.parametrize(("reason", "code"), [
    ("PILOT_TOOK_OVER", 7), ("TIMEOUT", 7), ("UPLOAD_FAILED", 6), ("LAUNCH_FAILED", 6),
    ("NO_ROUTE", 3), ("LINK_GONE", 5),
])
def test_a_flight_ended_maps_to_the_code_of_its_reason(reason: str, code: int) -> None:
    from companion.flight_events import FinishReason
    from companion.fly_cmd import _ended
    from companion.replan import FlightEnded, _FlightTimeout

    why = FinishReason[reason]
    cls = _FlightTimeout if why in (FinishReason.LINK_GONE, FinishReason.TIMEOUT) else FlightEnded
    assert exit_code_for(_ended(cls("x", reason=why))) == code
