"""The command line (docs/format.md §1): ``aerotri COMMAND …`` or ``python -m aerotri_core COMMAND …``.

Each command is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``execute(args) -> exit code``: a thin shell that parses its arguments, builds a typed
request for a core function and prints what came back. A new command is one module and one
line in :data:`COMMANDS`.

Exit 0 solved; 2 bad input; 3 the solution failed; 4 cancelled. Errors print one line,
never a traceback.
"""

from __future__ import annotations

import argparse
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

from .._version import __version__
from ..errors import AerotriError
from . import dem, export, import_, measure, ortho, run, simulate, validate

# the command table: one line per command, in the order --help lists them
COMMANDS = [
    run,
    validate,
    simulate,
    import_,
    export,
    measure,
    ortho,
    dem,
]


def _prog() -> str:
    return "aerotri" if Path(sys.argv[0]).name == "aerotri" else "python -m aerotri_core"


def build_parser(commands=None) -> argparse.ArgumentParser:
    """The whole argument tree: one sub-parser per command of ``commands`` (default :data:`COMMANDS`)."""
    parser = argparse.ArgumentParser(prog=_prog(), description="Analytical aerotriangulation")
    parser.add_argument("--version", action="version", version=f"aerotri {__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS if commands is None else commands:
        cmd.add_arguments(sub.add_parser(cmd.NAME, help=cmd.HELP, description=cmd.HELP))
    return parser


def main(argv=None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the command; the exit code.

    Argument errors exit through argparse (``SystemExit(2)``, with the usage).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    with _signals_as_interrupts():
        args = build_parser().parse_args(argv)
        command = next(c for c in COMMANDS if c.NAME == args.command)
        return guard(lambda: command.execute(args))


def guard(fn) -> int:
    """Run ``fn``; an :class:`AerotriError` becomes one line ``error: …`` and its exit code."""
    try:
        return fn()
    except AerotriError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Terminated as exc:  # SIGTERM, SIGHUP: like Ctrl-C (staging folders removed on the way out)
        print(f"error: terminated by {signal.Signals(exc.signum).name}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


class Terminated(KeyboardInterrupt):
    """A termination signal, raised where the program is, so that every ``finally`` runs."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


@contextmanager
def _signals_as_interrupts():
    """SIGTERM and SIGHUP raise :class:`Terminated` (exit 143 / 129) for the duration of the command."""
    def handler(signum, frame):
        raise Terminated(signum)

    saved = {}
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is None:
            continue
        try:
            saved[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # not the main thread: leave the signals alone
            pass
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)
