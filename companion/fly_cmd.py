"""``companion fly``: plan, upload, arm, take off and fly to the goal, replanning in flight.

``companion fly WORLD.yaml --connect URL [--vehicle V] [--track F] [--plot F.png]``

The world's ``obstacles`` are known from the start; its ``unknown_obstacles`` are revealed by
the simulated sensor (:mod:`companion.sensor`) when their outline comes within the
profile's ``sensor_range_m`` of the position the vehicle reports. The flight loop and its
policies (replan flow per autopilot, heading, link loss) are described in
:mod:`companion.replan`. A live progress line shows position, distance to go and replans;
each replan is logged with its trigger, planning time and the time until the vehicle
acknowledged the new mission. ``--track`` writes the reported track, the routes and the
replans as JSON; ``--plot`` draws them over the world. Exit codes are those of
:class:`companion.exit_codes.ExitCode`: 0 when the goal was reached, 7 when the flight
ended without it (a mode change by the pilot or a failsafe), 5 for a link failure, 6 when
the vehicle refused arming or a command, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import sys
from pathlib import Path
from typing import Any

from companion.config import load_vehicle, load_world
from companion.errors import CompanionError, FlightNotCompleted, OutputError
from companion.exit_codes import ExitCode
from companion.frames import LocalFrame
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.mission_items import Finish
from companion.outputs import check_output
from companion.replan import Flight, FlightReport, FlyOptions, Strategy
from companion.sensor import SimulatedSensor
from companion.upload_cmd import DEFAULT_ORIGIN
from mission.world import World

__all__ = ["HELP", "NAME", "add_arguments", "report_json", "run"]

NAME = "fly"
HELP = "fly a world: plan, upload, arm, take off, replan around sensed obstacles (DETG-TG)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("world", type=Path, help="world YAML (unknown_obstacles are sensed)")
    add_link_arguments(parser)
    parser.add_argument("--vehicle", type=Path, metavar="V",
                        help="vehicle profile YAML (default: the fixed-wing profile); "
                             "sensor_range_m is R, leg_limit_m is l")
    parser.add_argument("--track", type=Path, metavar="F",
                        help="write the reported track, routes and replans as JSON")
    parser.add_argument("--plot", type=Path, metavar="F.png",
                        help="save a picture of the flight over the world")
    parser.add_argument("--strategy", choices=[s.value for s in Strategy],
                        default=Strategy.AUTO.value,
                        help="popup: fly the SETG-TG route and replan conflicting sub-paths; "
                             "unknown: Algorithm 2 legs of at most l; auto (default): unknown "
                             "when the world has no known obstacles")
    parser.add_argument("--finish", choices=[f.value for f in Finish if f is not Finish.NONE],
                        help="at the goal: loiter (fixed-wing default) or land (multirotor "
                             "default), or rtl")
    parser.add_argument("--timeout", type=float, metavar="S",
                        help="give up when the goal is not reached within S seconds")
    parser.add_argument("--ready-timeout", type=float, default=60.0, metavar="S",
                        help="seconds to wait for a ready vehicle (default 60)")
    parser.add_argument("--link-loss", type=float, default=3.0, metavar="S",
                        help="seconds without a position before the link counts as lost "
                             "(default 3)")
    parser.add_argument("--give-up", type=float, default=60.0, metavar="S",
                        help="seconds of lost link before the command stops (default 60)")
    parser.add_argument("--detour-limit", type=float, default=1.3, metavar="X",
                        help="replace a replanned SETG-TG sub-path longer than X times the "
                             "complete planner's optimum by the optimum (0: never; default 1.3)")
    parser.add_argument("--no-verify-replans", action="store_true",
                        help="skip the read-back of each replanned mission")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


class _Progress:
    """The live line on a terminal (carriage return), periodic lines otherwise."""

    def __init__(self, *, tty: bool, period_s: float = 5.0) -> None:
        self.tty = tty
        self.period_s = period_s
        self._last = -math.inf
        self._open = False

    def __call__(self, text: str) -> None:
        import time

        if text.startswith("\r"):
            if self.tty:
                sys.stdout.write(text)
                self._open = True
            else:
                now = time.monotonic()
                if now - self._last < self.period_s:
                    return
                self._last = now
                sys.stdout.write(text[1:] + "\n")
        else:
            body = text.lstrip("\n")
            if self._open:
                sys.stdout.write("\n")
                self._open = False
            sys.stdout.write(body + "\n")
        sys.stdout.flush()


def report_json(world: World, report: FlightReport) -> dict[str, Any]:
    """The ``--track`` file's content (local metres; times in seconds)."""

    def num(x: float) -> float | None:
        return None if not math.isfinite(x) else round(x, 3)

    return {
        "world": world.name,
        "flavour": report.flavour,
        "strategy": report.strategy,
        "reached_goal": report.reached_goal,
        "message": report.message,
        "wall_s": num(report.wall_s),
        "time_scale": num(report.time_scale),
        "flown_m": num(report.flown_m),
        "link_losses": report.link_losses,
        "mode_recoveries": report.mode_recoveries,
        "sensed": report.sensed,
        "never_sensed": report.unsensed,
        "initial_route_m": [[round(x, 3), round(y, 3)] for x, y in report.initial_route_m],
        "routes_m": [[[round(x, 3), round(y, 3)] for x, y in r] for r in report.routes_m],
        "replans": [
            {"index": r.index, "t_s": num(r.t_s), "vehicle_time_s": num(r.boot_s),
             "reason": r.reason, "trigger": list(r.trigger),
             "position_m": [round(r.position_m[0], 3), round(r.position_m[1], 3)],
             "plan_ms": num(r.plan_ms), "ack_ms": num(r.ack_ms),
             "current_ms": num(r.current_ms), "verify_ms": num(r.verify_ms),
             "planner": r.planner, "note": r.note, "items": r.items,
             "first_seq": r.first_seq, "ok": r.ok, "message": r.message}
            for r in report.replans
        ],
        "track": [[num(p.t_s), num(p.boot_s), round(p.x_m, 2), round(p.y_m, 2),
                   round(p.rel_alt_m, 2), p.seq] for p in report.track],
        "track_columns": ["t_s", "vehicle_time_s", "x_m", "y_m", "rel_alt_m", "seq"],
    }


def _summary(report: FlightReport) -> list[str]:
    ok = [r for r in report.replans if r.ok]
    conflicts = [r for r in ok if r.reason == "conflict"]
    lines = [
        f"flight: {'goal reached' if report.reached_goal else 'goal NOT reached'}, "
        f"{report.flown_m / 1000:.2f} km flown in {report.wall_s:.1f} s wall "
        f"(vehicle time x{report.time_scale:.1f}), {len(conflicts)} pop-up replans, "
        f"{len(ok) - len(conflicts)} leg extensions, {len(report.replans) - len(ok)} failed, "
        f"{report.link_losses} link losses",
        f"sensed: {len(report.sensed)} obstacles; never sensed: {len(report.unsensed)}",
    ]
    if ok:
        plan = sorted(r.plan_ms for r in ok)
        ack = sorted(r.ack_ms for r in ok)
        cur = sorted(r.current_ms for r in ok if math.isfinite(r.current_ms))
        lines.append(f"replan latency: plan median {plan[len(plan) // 2]:.1f} ms max "
                     f"{plan[-1]:.1f} ms; MISSION_ACK median {ack[len(ack) // 2]:.0f} ms max "
                     f"{ack[-1]:.0f} ms"
                     + (f"; current item confirmed median {cur[len(cur) // 2]:.0f} ms max "
                        f"{cur[-1]:.0f} ms" if cur else ""))
    return lines


async def _fly(args: argparse.Namespace) -> int:
    for option, path in (("--track", args.track), ("--plot", args.plot)):
        if path is not None:
            check_output(path, option)
    world = load_world(args.world)
    vehicle = load_vehicle(args.vehicle)
    frame = LocalFrame.from_origin(world.origin or DEFAULT_ORIGIN)
    sensor = SimulatedSensor(world, vehicle.sensor_range_m)
    options = FlyOptions(strategy=Strategy(args.strategy),
                         finish=Finish(args.finish) if args.finish else None,
                         ready_timeout_s=args.ready_timeout, link_loss_s=args.link_loss,
                         give_up_s=args.give_up, timeout_s=args.timeout,
                         verify_replans=not args.no_verify_replans,
                         detour_limit=args.detour_limit if args.detour_limit > 0 else None)
    progress = None if args.quiet else _Progress(tty=sys.stdout.isatty())
    config = link_config(args, NAME)
    report: FlightReport | None = None
    try:
        async with await Link.open(config) as link:
            info = await wait_for_vehicle(link, args)
            sys.stdout.write(f"vehicle {info.system_id}/{info.component_id}: "
                             f"{info.flavour.value} on {link.url}; world {world.name}, "
                             f"{len(world.obstacles)} known and {len(world.unknown_obstacles)} "
                             f"unknown obstacles\n")
            sys.stdout.flush()
            flight = Flight(link, world, vehicle, sensor, frame, options, progress)
            try:
                report = await flight.run()
            except CompanionError as exc:
                if type(exc) is CompanionError:
                    # the flight loop's plain errors are the flight ending early (the
                    # vehicle left its mission mode, no initial route): not a link fault
                    raise FlightNotCompleted(str(exc)) from exc
                raise
            finally:
                report = flight.report
    finally:
        if report is not None:
            for line in _summary(report):
                sys.stdout.write(line + "\n")
            if args.track is not None:
                try:
                    args.track.write_text(json.dumps(report_json(world, report), indent=1))
                except OSError as exc:
                    raise OutputError(f"--track {args.track}: cannot write "
                                      f"({exc.strerror or exc})") from exc
                sys.stdout.write(f"track: {args.track}\n")
            if args.plot is not None:
                from companion.fly_plot import plot_flight

                sys.stdout.write(f"plot: {plot_flight(world, report, args.plot)}\n")
            sys.stdout.flush()
    if report is not None and report.reached_goal:
        return ExitCode.OK
    return ExitCode.NOT_REACHED


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(_fly(args))
