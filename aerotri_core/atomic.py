"""Atomic writing: files staged in a folder beside their target and moved into place with
``os.replace``, so a run that fails or is killed leaves the previous files as they were.

At the bottom of the import graph: every writer of the package (outputs, imports, exports,
project files, measurement tables, rasters) stages through here.

**One writer at a time per folder.** The moves into a folder happen under an exclusive lock of
that folder (``folder_lock``: ``flock`` on the folder itself on POSIX, on a lock file
``.aerotri-lock`` where that is not possible or on Windows), with SIGTERM, SIGHUP and SIGINT
held. Two writers that finish at the same time therefore commit one after the other, each
whole: the folder never holds a mix of two runs. A writer that owns a set of file names (``own``,
e.g. the outputs of ``run``) removes, in the same locked step, the files of those names that it
did not write itself — the folder then holds its files and nothing left of an earlier run of
another kind; files of any other name are never touched. Staging takes as long as the run; the
lock is held only for the renames, so a second writer waits milliseconds, not a run.
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import socket
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from pathlib import Path

from .errors import AerotriError

LOCK_NAME = ".aerotri-lock"  # the lock file, where a folder cannot be locked itself


# what a failed write means, in words a user acts on (the file system's errno → the fault)
FAULTS = {
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "the disk quota is exceeded",
    errno.EFBIG: "the file size limit is reached",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "the file system is read-only",
    errno.EIO: "an input/output error of the disk",
}
SIDECARS = (".aux.xml", ".ovr")  # what GDAL and QGIS write beside a raster; stale once the raster is replaced


def fault_of(err: int | None, text: str = "") -> str | None:
    """The file-system fault behind an errno or an error text (GDAL's and libtiff's messages carry
    ``strerror``), in words: "the disk is full (No space left on device)"; None when neither says."""
    for code, words in FAULTS.items():
        if err == code or (text and os.strerror(code).lower() in text.lower()):
            return f"{words} ({os.strerror(code)})"
    return None


def describe_os_error(exc: OSError) -> str:
    """An OSError as one phrase: the fault in words when it is one of ``FAULTS``, else its strerror."""
    return fault_of(exc.errno, str(exc.strerror or "")) or str(exc.strerror or exc)


@contextmanager
def staged(out_dir, prefix: str = ".aerotri-staging-", own: Iterable[str] = (),
           owned: Callable[[str], bool] | None = None):
    """A staging folder inside ``out_dir``; when the block succeeds, every file written into it
    is moved into ``out_dir`` with ``os.replace`` (atomic per file), else nothing is moved.

    The moves are ``commit``'s: under the folder's lock, with the signals held; files of ``out_dir``
    whose names are in ``own`` but were not staged are removed with them.

    :param owned: the names of this kind of output (``name → bool``): files of ``out_dir`` that it
        claims and that this run did not write are removed too (an earlier result's leftovers), in
        the same locked step; and the sidecars (``SIDECARS``: ``.aux.xml``, ``.ovr``) of every file
        written or removed. None: only ``own``'s names are removed.

    Yields (staging folder, list of moved paths — filled on success; removed files are not in it).
    A failure of the moves is named (``FAULTS``: disk full, quota, file size limit, permission);
    the staging folder is removed on every path out.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(out, prefix)
        stage = Path(tempfile.mkdtemp(prefix=f"{prefix}{_owner()}-", dir=out))
    except OSError as exc:
        raise AerotriError(f"output folder {out} cannot be written: {describe_os_error(exc)}") from None
    moved: list[Path] = []
    try:
        yield stage, moved
        moved += commit(stage, out, own, owned)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def stale_outputs(out_dir, written: Iterable[str], owned: Callable[[str], bool]) -> list[str]:
    """Names of files in ``out_dir`` that ``owned`` claims and that are not in ``written``, with
    their sidecars (staging folders and hidden files are never claimed)."""
    keep = set(written)
    try:
        entries = [p for p in Path(out_dir).iterdir() if p.is_file() and not p.name.startswith(".")]
    except OSError:
        return []
    stale = [p.name for p in entries if p.name not in keep and owned(p.name)]
    return stale + [n + s for n in stale for s in SIDECARS]


def remove_files(out_dir, names: Iterable[str]) -> None:
    """Remove these files of ``out_dir`` where they exist (a file already gone is no error)."""
    for name in names:
        try:
            os.unlink(Path(out_dir) / name)
        except FileNotFoundError:
            pass


def commit(stage, out_dir, own: Iterable[str] = (), owned: Callable[[str], bool] | None = None) -> list[Path]:
    """Move every file of the folder ``stage`` into ``out_dir`` (``os.replace``, mode 0644) and
    remove the files of ``out_dir`` named in ``own`` that ``stage`` does not have — one step
    under ``out_dir``'s exclusive lock (``folder_lock``) with SIGTERM, SIGHUP, SIGINT held. With
    ``owned`` (``staged``'s), also the files it claims that were not staged and the sidecars of
    every file written or removed. Returns the paths moved into place, in name order."""
    stage, out = Path(stage), Path(out_dir)
    moved: list[Path] = []
    try:
        with folder_lock(out), _signals_held():  # one writer at a time; a SIGTERM waits until all is in place
            names = sorted(p.name for p in stage.iterdir())
            stale = stale_outputs(out, names, owned) if owned is not None else []
            for name in names:
                os.chmod(stage / name, 0o644)
                os.replace(stage / name, out / name)
                moved.append(out / name)
            for name in sorted(set(own) - set(names)):
                old = out / name
                if old.is_symlink() or old.is_file():
                    old.unlink()
            if owned is not None:
                remove_files(out, stale + [n + s for n in names for s in SIDECARS])
    except OSError as exc:
        raise AerotriError(f"files cannot be written to {out}: {describe_os_error(exc)}") from None
    return moved


@contextmanager
def folder_lock(folder, shared: bool = False):
    """An advisory lock of ``folder`` among aerotri's writers (exclusive) and readers that want a
    folder no writer is changing (``shared``): POSIX ``flock`` on the folder itself, else on a lock
    file ``.aerotri-lock`` inside it; Windows: ``msvcrt.locking`` on that file. Waits for the lock.
    Where no lock can be taken (a file system without locks) the block runs unlocked."""
    folder = Path(folder)
    fd = None
    try:
        if sys.platform == "win32":  # pragma: no cover - Windows
            import msvcrt

            try:
                fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
                msvcrt.locking(fd, msvcrt.LK_LOCK, 1)
            except OSError:
                if fd is not None:
                    os.close(fd)
                fd = None
        else:
            import fcntl

            mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
            for path, flags in ((folder, os.O_RDONLY), (folder / LOCK_NAME, os.O_RDWR | os.O_CREAT)):
                try:
                    fd = os.open(path, flags, 0o644)
                    fcntl.flock(fd, mode)
                    break
                except OSError:
                    if fd is not None:
                        os.close(fd)
                    fd = None
        yield
    finally:
        if fd is not None:
            os.close(fd)  # closing the descriptor releases the lock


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


def write_text_files(out_dir, files: dict[str, str], prefix: str = ".aerotri-staging-",
                     own: Iterable[str] = ()) -> list[Path]:
    """Write ``{name: text}`` into ``out_dir`` atomically (``staged``, the files of ``own`` not
    written removed); return the paths, in the order given."""
    with staged(out_dir, prefix, own) as (stage, _):
        for name, text in files.items():
            (stage / name).write_text(text, encoding="utf-8")
    return [Path(out_dir) / name for name in files]
