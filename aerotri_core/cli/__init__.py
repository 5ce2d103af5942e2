"""The command line: ``aerotri …`` and ``python -m aerotri_core …`` (docs/format.md §1).

:mod:`.commands` holds the command table, the argument tree and the error guard; each command
is a module of its own (:mod:`.run`, :mod:`.validate`, :mod:`.simulate`, :mod:`.import_`,
:mod:`.export`). ``main`` is the console-script entry point (``aerotri_core.cli:main``).
"""
from .commands import main

__all__ = ["main"]
