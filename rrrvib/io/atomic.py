"""Atomic output files: write to a temporary file in the target directory, then rename."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import threading
from pathlib import Path

from ..errors import OutputError

#: Set by the CLI's SIGINT handler. A KeyboardInterrupt raised inside a weakref callback or a
#: ``__del__`` (h5py has both) is swallowed by Python; this flag still stops the rename.
_interrupted = threading.Event()

#: Outputs renamed into place since :func:`reset_interrupt` (the CLI reports them on Ctrl-C).
committed: list[Path] = []


def note_interrupt() -> None:
    """Record that the user interrupted (called from a signal handler)."""
    _interrupted.set()


def reset_interrupt() -> None:
    """Forget earlier interrupts and committed outputs (start of a command)."""
    _interrupted.clear()
    committed.clear()


def interrupt_pending() -> bool:
    return _interrupted.is_set()


def _checkpoint() -> None:
    if _interrupted.is_set():
        raise KeyboardInterrupt


def check_output(path: str | Path, force: bool) -> Path:
    """Fail early if ``path`` cannot be written; return it as a :class:`Path`."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputError(f"{path}: output is a directory")
    if not parent.is_dir():
        raise OutputError(f"{path}: output directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: output directory {parent} is not writable")
    if path.exists() and not force:
        raise OutputError(f"{path}: output exists (use --force to overwrite)")
    # os.access says yes to root and knows nothing of read-only mounts: try it.
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create files in {parent}: "
                          f"{exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path, force: bool = False):
    """Yield a temporary path next to ``path``; rename it over ``path`` only on success.

    On any exception (including ``KeyboardInterrupt``) the temporary file is removed and an
    existing ``path`` is left byte-for-byte unchanged. A process killed while writing leaves
    at most a stray ``.<name>.*.tmp`` file, never a truncated ``path``.
    """
    path = check_output(path, force)
    _checkpoint()
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    except OSError as exc:
        raise OutputError(f"{path}: cannot create files in {path.parent}: "
                          f"{exc.strerror or exc}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make outputs private
    try:
        yield Path(tmp)
        _checkpoint()
        try:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            _checkpoint()
            os.replace(tmp, path)
        except OSError as exc:
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        committed.append(path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):
        dfd = os.open(path.parent or ".", os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def _fsync_file(path) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


@contextlib.contextmanager
def atomic_files(directory: str | Path, names: list[str], force: bool = False):
    """Yield a temporary directory; on success move the files written there into ``directory``.

    ``names`` are the files the caller will write (checked before anything is computed: an
    existing one needs ``force``). When ``directory`` does not exist, the temporary directory
    is created beside it and renamed to it, so the set appears at once; otherwise each file is
    renamed into ``directory``. On any exception the temporary directory is removed and
    ``directory`` is left as it was.
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise OutputError(f"{directory}: exists and is not a directory")
    if directory.is_dir():
        for name in names:
            if (directory / name).exists() and not force:
                raise OutputError(f"{directory / name}: output exists (use --force to overwrite)")
        for name in names[:1]:  # writable, also where os.access cannot tell
            check_output(directory / name, force=True)
        where = directory
    else:
        where = check_output(directory, force=False).parent
    _checkpoint()
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", suffix=".tmp", dir=where))
    except OSError as exc:
        raise OutputError(f"{directory}: cannot create files in {where}: "
                          f"{exc.strerror or exc}") from None
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield tmp
        _checkpoint()
        try:
            written = sorted(tmp.iterdir())
            for p in written:
                os.chmod(p, 0o666 & ~umask)
                _fsync_file(p)
            _checkpoint()
            if where is directory:
                for p in written:
                    os.replace(p, directory / p.name)
                    committed.append(directory / p.name)
                tmp.rmdir()
            else:
                os.chmod(tmp, 0o777 & ~umask)  # mkdtemp's 0700 would make the directory private
                os.rename(tmp, directory)
                committed.append(directory)
        except OSError as exc:
            raise OutputError(f"{directory}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
