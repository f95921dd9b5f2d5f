"""Ending a command on SIGINT or SIGTERM, promptly, whatever its threads are doing.

Both signals are blocked in the main thread (and so in every thread it starts later) and
taken by one watcher thread with :func:`signal.sigtimedwait`. The watcher does not wait for
the main thread to reach Python code (it may be inside h5py, holding h5py's lock, importing
numba, or waiting for a background read that holds that lock): it marks the command
interrupted, takes :data:`~rrrvib.io.atomic.commit_lock` so that no output is renamed into
place afterwards, removes every temporary file and the empty directories the command created,
prints one line and ends the process with :func:`os._exit` (status 1), which waits neither on
other threads nor on ``atexit`` handlers (h5py's would need the lock a reading thread holds).
No ``KeyboardInterrupt`` is ever raised inside a library.

The module imports only ``os``, ``signal``, ``sys`` and ``threading``, so that the program can
install the watcher as its first act (:func:`install_first`), before any heavy import: what
it cleans up (:mod:`~rrrvib.io.atomic`, :mod:`~rrrvib.io.byproducts`) it takes from
``sys.modules`` when it aborts; a module not imported yet has created nothing.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: how long the watcher waits for a rename in progress to finish [s]
COMMIT_WAIT_S = 30.0
#: how long it waits for buffered stdout to drain [s]
FLUSH_WAIT_S = 0.5

_state: dict = {"watcher": None, "stop": None, "mask": None, "message": None}


def _loaded(name: str):
    """The module ``rrrvib.io.<name>`` if it is imported and complete, else ``None`` (then it
    has created no file; importing it here could wait on the import lock the main thread
    holds)."""
    module = sys.modules.get(f"{__package__}.{name}")
    spec = getattr(module, "__spec__", None)
    return None if module is None or getattr(spec, "_initializing", False) else module


def abort(message) -> None:
    """Clean up and end the process: status 1, ``message()`` as the one line on stderr."""
    text = "interrupted"
    with contextlib.suppress(Exception):
        atomic = _loaded("atomic")
        if atomic is not None:
            atomic.note_interrupt()
            atomic.commit_lock.acquire(timeout=COMMIT_WAIT_S)  # held until the process ends
            atomic.remove_temporaries()
        byproducts = _loaded("byproducts")
        if byproducts is not None:
            byproducts.remove_created_dirs()
    with contextlib.suppress(Exception):
        text = message()
    # what the command printed so far, unless the main thread is stuck writing it
    flusher = threading.Thread(target=lambda: sys.stdout.flush(), daemon=True)
    with contextlib.suppress(Exception):
        flusher.start()
        flusher.join(FLUSH_WAIT_S)
    with contextlib.suppress(Exception):
        os.write(2, (text + "\n").encode("utf-8", "replace"))
    os._exit(1)


def _watch(stop: threading.Event) -> None:
    while not stop.is_set():
        if signal.sigtimedwait(SIGNALS, 0.1) is not None:
            abort(_state["message"])


def install(message) -> bool:
    """Route SIGINT and SIGTERM to :func:`abort` with ``message`` (a callable giving the line).

    Returns whether this call started the watcher (``False`` when one runs already: only the
    message changes, or when not called from the main thread: nothing changes).
    """
    if threading.current_thread() is not threading.main_thread():
        return False
    _state["message"] = message
    if _state["watcher"] is not None:
        return False
    stop = threading.Event()
    _state["mask"] = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    watcher = threading.Thread(target=_watch, args=(stop,), name="rrrvib-signals", daemon=True)
    _state.update(watcher=watcher, stop=stop)
    watcher.start()
    return True


def install_first(message) -> None:
    """:func:`install` as the program's first act: a SIGINT that Python's own handler caught
    before the signals were blocked (raised as ``KeyboardInterrupt`` here, e.g. by
    :func:`signal.pthread_sigmask`) ends the process like one taken by the watcher."""
    try:
        install(message)
    except KeyboardInterrupt:
        abort(message)


def uninstall() -> None:
    """Stop the watcher and unblock the signals (one that arrived meanwhile is delivered)."""
    watcher = _state["watcher"]
    if watcher is None:
        return
    _state["stop"].set()
    watcher.join()
    signal.pthread_sigmask(signal.SIG_SETMASK, _state["mask"])
    _state.update(watcher=None, stop=None, mask=None)


@contextlib.contextmanager
def interrupts_end_process(message):
    """While the block runs, SIGINT and SIGTERM call :func:`abort` with ``message``; a watcher
    already running (installed for the whole process) stays installed afterwards."""
    started = install(message)
    try:
        yield
    finally:
        if started:
            uninstall()
