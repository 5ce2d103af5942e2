"""The command line as a package of thin shells: the argument tree, the command table, exit codes."""

from __future__ import annotations

import argparse
import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from aerotri_core import Cancelled, SolutionError
from aerotri_core._version import __version__
from aerotri_core.cli import main as cli_main
from aerotri_core.cli import simulate as simulate_cli
from aerotri_core.cli.commands import COMMANDS, build_parser
from aerotri_core.simulation.simulate import CAMERAS, SimOptions

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "project.toml"


def walk(parser: argparse.ArgumentParser, path: str = ""):
    """(command path, action) for every action of ``parser`` and of every sub-parser below it;
    a sub-command itself appears as an action holding its help line."""
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            yield path, action
            continue
        helps = {a.dest: a.help for a in action._choices_actions}
        done = set()
        for name, sub in action.choices.items():
            if id(sub) in done:  # an alias (photomodeler) of a parser already walked
                continue
            done.add(id(sub))
            where = f"{path} {name}".strip()
            yield where, argparse.Action([], name, help=helps.get(name))
            yield from walk(sub, where)


def test_every_option_of_every_command_has_a_help_text():
    actions = list(walk(build_parser()))
    paths = {p for p, _ in actions}
    assert {"run", "validate", "simulate", "import odm", "import dbat", "import gcpcsv", "export"} <= paths
    missing = [f"{p}: {'/'.join(a.option_strings) or a.dest}" for p, a in actions
               if not a.help or a.help == argparse.SUPPRESS]
    assert not missing, missing
    assert len(actions) > 80  # the whole tree was walked (110 actions; simulate alone has 28 options)


def test_the_walk_finds_an_option_without_help():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="c")
    sub.add_parser("x", help="x").add_argument("--bare")
    assert [a.dest for _, a in walk(p) if not a.help] == ["bare"]
    sub.add_parser("y").add_argument("--z", help="z")
    assert [a.dest for _, a in walk(p) if not a.help] == ["bare", "y"]  # a sub-command without help


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"aerotri {__version__}"


def test_simulate_help_states_the_simulators_defaults():
    """A "(default X)" in the help of a simulate option is the SimOptions default."""
    defaults = SimOptions()
    checked = 0
    for flag, dest, typ, text in simulate_cli.VALUE_OPTIONS:
        m = re.search(r"\(default (-?[\d.]+)\)", text)
        if m:
            assert typ(m.group(1)) == getattr(defaults, dest), flag
            checked += 1
    assert checked >= 14
    sim = next(a for p, a in walk(build_parser()) if p == "simulate" and "--camera" in a.option_strings)
    assert tuple(sim.choices) == CAMERAS and f"(default {defaults.camera})" in sim.help
    assert {d for _, d, _ in simulate_cli.OFF_OPTIONS} | {d for _, d, _, _ in simulate_cli.VALUE_OPTIONS} <= \
        {f.name for f in dataclasses.fields(SimOptions)}


class _Command:
    """A command as a module of aerotri_core.cli provides it."""

    def __init__(self, name, fn):
        self.NAME, self.HELP, self._fn = name, f"test command {name}", fn

    def add_arguments(self, p):
        p.add_argument("--value", type=int, default=0, help="a number")

    def execute(self, args):
        return self._fn(args)


def test_a_new_command_is_one_line_in_the_table(monkeypatch):
    seen = []

    def frobnicate(args):
        seen.append(args.value)
        return 0

    monkeypatch.setattr("aerotri_core.cli.commands.COMMANDS", [*COMMANDS, _Command("frobnicate", frobnicate)])
    assert cli_main(["frobnicate", "--value", "7"]) == 0 and seen == [7]
    assert "test command frobnicate" in build_parser().format_help()


@pytest.mark.parametrize("error,code", [(SolutionError("diverged after 20 iterations"), 3),
                                        (Cancelled("cancelled by the user"), 4)])
def test_errors_are_one_line_with_their_exit_code(monkeypatch, capsys, error, code):
    def fail(args):
        raise error

    monkeypatch.setattr("aerotri_core.cli.commands.COMMANDS", [_Command("fail", fail)])
    assert cli_main(["fail"]) == code
    assert capsys.readouterr().err == f"error: {error}\n"


def test_validate_and_argument_errors(tmp_path, capsys):
    assert cli_main(["validate", str(SAMPLE)]) == 0
    assert "valid — 11 photos in 1 strip(s)" in capsys.readouterr().err
    assert cli_main(["validate", str(tmp_path / "none.toml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        cli_main(["run", str(SAMPLE)])  # --out is required
    assert exc.value.code == 2
    assert "--out" in capsys.readouterr().err


def test_python_m_without_a_command_is_a_usage_error():
    r = subprocess.run([sys.executable, "-m", "aerotri_core"], capture_output=True, text=True, cwd=ROOT,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and r.stderr.startswith("usage: python -m aerotri_core") and "Traceback" not in r.stderr
