"""The README's command reference matches ``--help``: the same options, both ways."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from companion.cli import build_parser
from companion.exit_codes import ExitCode

ROOT = Path(__file__).resolve().parents[3]
#: Options every command has, documented once in the README's prose, not per synopsis.
_COMMON = {"-h", "--help", "--log-level", "-v", "--verbose"}


def _reference() -> dict[str, str]:
    """README "Command line" code block: ``{command: synopsis text}`` and ``LINK``."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Command line\n", 1)[1].split("\n## ", 1)[0]
    block = section.split("```sh\n", 1)[1].split("```", 1)[0]
    entries: dict[str, str] = {}
    key = None
    for line in block.splitlines():
        head = re.match(r"companion (\w+) ", line + " ")
        if head:
            key = head.group(1)
        elif line.startswith("LINK = "):
            key = "LINK"
        elif line.startswith("python "):
            key = None
        if key is not None:
            entries[key] = entries.get(key, "") + " " + line
    return entries


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _parser_options(p: argparse.ArgumentParser) -> set[str]:
    return {opt for a in p._actions for opt in a.option_strings if opt.startswith("--")} \
        - _COMMON


def _readme_options(synopsis: str, reference: dict[str, str]) -> set[str]:
    found = set(re.findall(r"--[a-z][a-z0-9-]*", synopsis))
    if "[LINK]" in synopsis:
        found |= set(re.findall(r"--[a-z][a-z0-9-]*", reference["LINK"]))
    return found


def test_every_command_is_in_the_readme() -> None:
    reference = _reference()
    assert set(_subparsers()) == set(reference) - {"LINK"}


@pytest.mark.parametrize("command", sorted(_subparsers()))
def test_readme_synopsis_matches_help(command: str) -> None:
    reference = _reference()
    p = _subparsers()[command]
    assert _readme_options(reference[command], reference) == _parser_options(p)
    # positionals (and their choices) appear too
    for a in p._actions:
        if a.option_strings or isinstance(a, argparse._SubParsersAction):
            continue
        if a.choices:
            assert "|".join(str(c) for c in a.choices) in reference[command]
        else:
            assert "WORLD" in reference[command], a.dest
    # every choice list of an option is spelled as in --help
    for a in p._actions:
        if a.option_strings and a.choices and a.option_strings[0] not in _COMMON:
            opt = a.option_strings[-1]
            assert f"{opt} {'|'.join(str(c) for c in a.choices)}" in reference[command], opt


def test_readme_exit_table_matches_the_codes() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| +(\d+) \| (.+) \|$", text, flags=re.M))
    assert {int(k) for k in rows} == {int(c) for c in ExitCode}
