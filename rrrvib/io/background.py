"""Work in a background daemon thread, collected through a :class:`concurrent.futures.Future`.

Used where the work releases the GIL (h5py reads, hashing, the compiled LPM kernel, PNG
encoding) so that it overlaps the stage's own work; a daemon thread never keeps a failed
command alive.
"""

from __future__ import annotations

import threading
from concurrent.futures import Future


def in_background(fn, *args, name: str = "rrrvib-background") -> Future:
    """Start ``fn(*args)`` in a daemon thread; ``.result()`` returns its value or re-raises."""
    fut: Future = Future()

    def work():
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - re-raised by fut.result()
            fut.set_exception(exc)

    threading.Thread(target=work, name=name, daemon=True).start()
    return fut
