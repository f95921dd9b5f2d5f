"""Atomic output files: write to a temporary file in the target directory, then rename.

Without ``--force`` the rename is exclusive (a hard link that fails if the output appeared
meanwhile), so two commands racing on one output cannot both "win": the second fails with
"output exists". Every temporary file alive is listed in :data:`temporaries`, so an interrupt
handler (:mod:`rrrvib.io.interrupt`) can remove them before it ends the process; it takes
:data:`commit_lock` first, so no output is renamed into place after the interrupt.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
import threading
from pathlib import Path

from ..errors import OutputError

#: Set by the CLI's interrupt handler; a write in progress checks it before its rename.
_interrupted = threading.Event()

#: Outputs renamed into place since :func:`reset_interrupt` (the CLI reports them on Ctrl-C).
committed: list[Path] = []

#: Temporary files (probe files and outputs being written) that exist now.
temporaries: set[str] = set()

#: Held while an output is renamed into place; the interrupt handler takes it before it
#: removes the temporaries, so a rename is either complete or never happens.
commit_lock = threading.RLock()

#: errno values that mean "the file system cannot take more data"
_FULL = {errno.ENOSPC: "no space left", errno.EDQUOT: "disk quota exceeded",
         errno.EFBIG: "file size limit exceeded"}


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


def remove_temporaries() -> None:
    """Remove every temporary file of this process (the interrupt handler calls it)."""
    for tmp in list(temporaries):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        temporaries.discard(tmp)


def write_failure(path, exc: BaseException) -> OutputError:
    """The one-line error for a failed write of ``path``: "cannot write ...: no space left" when
    the file system is full (h5py reports that as an ``OSError`` or, from its flush and close,
    as a ``RuntimeError`` whose text carries the errno), else the exception's first line."""
    code = getattr(exc, "errno", None)
    text = str(exc)
    for num, what in _FULL.items():
        if code == num or f"errno = {num}," in text or os.strerror(num) in text:
            return OutputError(f"{path}: cannot write: {what}")
    if getattr(exc, "strerror", None):
        first = exc.strerror
    else:
        first = text.splitlines()[0] if text.strip() else type(exc).__name__
    return OutputError(f"{path}: cannot write: {first}")


def same_file(a, b) -> bool:
    """Whether ``a`` and ``b`` name one file (same device and inode, or same resolved path)."""
    with contextlib.suppress(OSError):
        if os.path.samefile(a, b):
            return True
    return os.path.realpath(a) == os.path.realpath(b)


def check_output(path: str | Path, force: bool, inputs=()) -> Path:
    """Fail early if ``path`` cannot be written; return it as a :class:`Path`.

    Refused: an empty name, a directory or other non-regular file (a device node, FIFO or
    socket is never replaced), an existing file without ``force``, a file that is one of
    ``inputs`` (even with ``force``: the stage would destroy what it reads), and a directory
    where no file can be created.
    """
    if not str(path).strip():
        raise OutputError("-o '': the output file name is empty")
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        st = os.stat(path)
    except OSError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{path}: output is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{path}: output exists and is not a regular file (a device, FIFO or "
                          "socket is never replaced)")
    for inp in inputs:
        if inp is not None and str(inp) and same_file(path, inp):
            raise OutputError(f"{path}: output is the same file as the input {inp}")
    if not parent.is_dir():
        raise OutputError(f"{path}: output directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: output directory {parent} is not writable")
    if st is not None and not force:
        raise OutputError(f"{path}: output exists (use --force to overwrite)")
    # os.access says yes to root and knows nothing of read-only mounts: try it.
    fd, probe = _temporary(path, ".probe")
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    temporaries.discard(probe)
    return path


def _temporary(path: Path, suffix: str) -> tuple[int, str]:
    parent = path.parent if str(path.parent) else Path(".")
    # created and listed under commit_lock: once an interrupt holds it (and has removed the
    # listed temporaries) no new one can appear before the process ends
    with commit_lock:
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=parent)
        except OSError as exc:
            raise OutputError(f"{path}: cannot create files in {parent}: "
                              f"{exc.strerror or exc}") from None
        temporaries.add(tmp)
    return fd, tmp


def _rename_into_place(tmp: str, path: Path, force: bool) -> None:
    """Rename ``tmp`` to ``path``: replacing it with ``force``, else only if it does not exist."""
    if force:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise OutputError(f"{path}: output exists (written by another command meanwhile; "
                          "use --force to overwrite)") from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EMLINK, errno.ENOSYS):
            raise
        # no hard links here (e.g. FAT): claim the name exclusively, then replace it
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except FileExistsError:
            raise OutputError(f"{path}: output exists (written by another command meanwhile; "
                              "use --force to overwrite)") from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(path: str | Path, force: bool = False, inputs=()):
    """Yield a temporary path next to ``path``; rename it to ``path`` only on success.

    On any exception (including ``KeyboardInterrupt``) the temporary file is removed and an
    existing ``path`` is left byte-for-byte unchanged. A process killed while writing leaves
    at most a stray ``.<name>.*.tmp`` file, never a truncated ``path``. Without ``force`` the
    output is created exclusively: if it appeared while this one was written, this one fails.
    """
    path = check_output(path, force, inputs)
    _checkpoint()
    fd, tmp = _temporary(path, ".tmp")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make outputs private
    try:
        try:
            yield Path(tmp)
        except OSError as exc:  # writing the temporary failed (full disk, quota, I/O error)
            raise write_failure(path, exc) from None
        _checkpoint()
        try:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            with commit_lock:
                _checkpoint()
                _rename_into_place(tmp, path, force)
                temporaries.discard(tmp)
                committed.append(path)
        except OSError as exc:
            raise write_failure(path, exc) from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        temporaries.discard(tmp)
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
