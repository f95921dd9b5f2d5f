"""Inputs must be regular files: a FIFO, a device or a directory is refused before it is read
(reading ``/dev/zero`` never ends, opening a FIFO blocks until a writer comes), and text
inputs (configurations, manifests) are read up to a bound."""

from __future__ import annotations

import os
import stat

from ..errors import DataFormatError

#: largest configuration or manifest read [bytes]
MAX_TEXT_BYTES = 4 << 20


def check_regular(path, what: str = "input", error=DataFormatError) -> os.stat_result:
    """``os.stat(path)`` if ``path`` is a regular file (after symlinks), else ``error``.

    ``FileNotFoundError`` passes through for the caller's own "not found" message.
    """
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise error(f"{path}: {what} is {kind}, expected a regular file")
    return st


def read_small_text(path, what: str, error=DataFormatError,
                    max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The UTF-8 text of the regular file ``path``, refused (``error``) above ``max_bytes``.

    Opened without blocking, so a FIFO is refused rather than waited on. ``OSError`` and
    ``UnicodeDecodeError`` pass through.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode):
            check_regular(path, what, error)
            raise error(f"{path}: {what} is not a regular file")
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise error(f"{path}: {what} is larger than {max_bytes >> 20} MB")
    return data.decode("utf-8")
