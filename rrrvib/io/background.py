"""Work in a background daemon thread, collected through a :class:`concurrent.futures.Future`.

Used where the work releases the GIL (h5py reads, hashing, the compiled LPM kernel, PNG
encoding) so that it overlaps the stage's own work; a daemon thread never keeps a failed
command alive.
"""

from __future__ import annotations

import threading
import weakref
from concurrent.futures import Future, wait

#: work started and perhaps still running (see :func:`settle`)
_started: weakref.WeakSet = weakref.WeakSet()

#: how long a failing command waits for background work before it exits [s]
SETTLE_S = 30.0


def in_background(fn, *args, name: str = "rrrvib-background") -> Future:
    """Start ``fn(*args)`` in a daemon thread; ``.result()`` returns its value or re-raises."""
    fut: Future = Future()

    def work():
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - re-raised by fut.result()
            fut.set_exception(exc)

    _started.add(fut)
    threading.Thread(target=work, name=name, daemon=True).start()
    return fut


def settle(timeout_s: float = SETTLE_S) -> None:
    """Wait (at most ``timeout_s``) for background work still running: an HDF5 read left
    running holds h5py's lock, and h5py's exit handler would wait for it forever."""
    wait([f for f in list(_started) if not f.done()], timeout=timeout_s)
