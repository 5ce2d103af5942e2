"""Atomic writing: files staged in a folder beside their target and moved into place with
``os.replace``, so a run that fails or is killed leaves the previous files as they were.

At the bottom of the import graph: every writer of the package (outputs, imports, exports,
project files, measurement tables, rasters) stages through here.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from .errors import AerotriError


@contextmanager
def staged(out_dir, prefix: str = ".aerotri-staging-"):
    """A staging folder inside ``out_dir``; when the block succeeds, every file written into it
    is moved into ``out_dir`` with ``os.replace`` (atomic per file), else nothing is moved.

    Yields (staging folder, list of moved paths — filled on success).
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(out, prefix)
        stage = Path(tempfile.mkdtemp(prefix=f"{prefix}{_owner()}-", dir=out))
    except OSError as exc:
        raise AerotriError(f"output folder {out} cannot be written: {exc.strerror or exc}") from None
    moved: list[Path] = []
    try:
        yield stage, moved
        with _signals_held():  # a SIGTERM now waits until every file is in place
            for path in sorted(stage.iterdir()):
                os.chmod(path, 0o644)
                os.replace(path, out / path.name)
                moved.append(out / path.name)
    except OSError as exc:
        raise AerotriError(f"files cannot be written to {out}: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


@contextmanager
def _signals_held():
    """Hold SIGTERM and SIGHUP while the staged files are moved (POSIX), so that a run ended by a
    signal leaves either the old outputs or all of the new ones, never a mix."""
    held = {getattr(signal, n) for n in ("SIGTERM", "SIGHUP", "SIGINT") if hasattr(signal, n)}
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _owner() -> str:
    """host and process id, the part of a staging folder's name that tells whose it is."""
    host = "".join(c for c in socket.gethostname() if c.isalnum() or c in "-.")[:40] or "host"
    return f"{host}-{os.getpid()}"


STALE_UNTAGGED_S = 3600.0  # a staging folder without host and pid (older aerotri) is stale after an hour


def remove_stale_staging(out_dir, prefix: str = ".aerotri-staging-") -> list[Path]:
    """Remove staging folders in ``out_dir`` left by runs that were killed (SIGKILL, power loss).

    A folder is ``<prefix><host>-<pid>-<random>``; it is stale when it was made on this host by a
    process that no longer exists. Folders of other hosts (a shared disk) and of live processes
    are left alone; folders without that tag are removed when older than an hour.
    """
    out = Path(out_dir)
    removed: list[Path] = []
    host = _owner().rsplit("-", 1)[0]
    try:
        entries = [p for p in out.iterdir() if p.name.startswith(prefix) and p.is_dir()]
    except OSError:
        return removed
    for p in entries:
        tag = p.name[len(prefix):]
        owner_host, _, pid_text = tag.rpartition("-")[0].rpartition("-")
        if owner_host and pid_text.isdigit() and os.name == "posix":
            if owner_host != host or int(pid_text) == os.getpid() or _alive(int(pid_text)):
                continue
        else:
            try:
                if time.time() - p.stat().st_mtime < STALE_UNTAGGED_S:
                    continue
            except OSError:
                continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p)
    return removed


def _alive(pid: int) -> bool:
    """POSIX only (on Windows os.kill(pid, 0) would terminate the process)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists (another user's) or cannot tell: keep
    return True


def write_text_files(out_dir, files: dict[str, str], prefix: str = ".aerotri-staging-") -> list[Path]:
    """Write ``{name: text}`` into ``out_dir`` atomically; return the paths, in the order given."""
    with staged(out_dir, prefix) as (stage, _):
        for name, text in files.items():
            (stage / name).write_text(text, encoding="utf-8")
    return [Path(out_dir) / name for name in files]
