"""Provenance recorded in every artifact: versions, time, config, seed, input hashes."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import threading
from concurrent.futures import Future
from pathlib import Path

from .. import __version__
from ..errors import ProvenanceError
from .background import in_background

FORMAT_VERSION = 1


def _sha256_now(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


_PENDING: dict[tuple, Future] = {}
_PENDING_LOCK = threading.Lock()


def file_snapshot(path: str | Path) -> tuple | None:
    """Identity of a file's current content as far as ``stat`` tells (``None`` if it is gone):
    device, inode, size, modification and change times (a rewrite in place that restores the
    mtime still changes the ctime). A stage takes it when it reads an input."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (os.path.realpath(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns,
            st.st_ctime_ns)


def check_unchanged(name: str, path: str | Path, snapshot: tuple | None) -> None:
    """Refuse to record ``path`` as input ``name`` if it changed since ``snapshot`` was taken
    (replaced, rewritten or removed while the stage ran)."""
    if snapshot is not None and file_snapshot(path) != snapshot:
        raise ProvenanceError(f"{path}: input {name} changed or was removed while the stage "
                              "ran; re-run the stage")


def prefetch_sha256(path: str | Path) -> None:
    """Start hashing ``path`` in a background thread; :func:`file_sha256` collects the result.

    Reading and hashing release the GIL, so the hash of a large input costs no wall time while
    the stage loads and processes it. A file changed since (other inode, size, mtime or ctime)
    is hashed again.
    """
    key = file_snapshot(path)
    if key is None:
        return
    with _PENDING_LOCK:
        if key not in _PENDING:
            _PENDING[key] = in_background(_sha256_now, key[0], name="sha256")


def file_sha256(path: str | Path) -> str:
    """Hex sha256 of a file's bytes (the prefetched hash when :func:`prefetch_sha256` ran)."""
    key = file_snapshot(path)
    with _PENDING_LOCK:
        fut = _PENDING.get(key) if key is not None else None
    if fut is not None:
        try:
            digest = fut.result()
        except OSError:
            digest = None
        if digest is not None and file_snapshot(path) == key:
            return digest
    return _sha256_now(path)


def provenance_attrs(stage: str, config_text: str, seed: int, inputs: dict[str, Path],
                     snapshots: dict[str, tuple] | None = None) -> dict:
    """Root attributes for a new artifact of ``stage`` made from ``inputs`` (name -> path).

    ``snapshots`` (name -> :func:`file_snapshot` taken when the input was read): an input that
    changed since is refused (:class:`ProvenanceError`), so the recorded hash is that of the
    data the stage used.
    """
    snapshots = snapshots or {}
    record = {}
    for name, p in inputs.items():
        try:
            digest = file_sha256(p)
        except OSError as exc:
            check_unchanged(name, p, snapshots.get(name))  # removed since it was read
            raise ProvenanceError(f"{p}: input {name} cannot be read to record its hash: "
                                  f"{exc.strerror or exc}") from None
        check_unchanged(name, p, snapshots.get(name))
        record[name] = {"path": os.path.abspath(p), "sha256": digest}
    return {
        "format_version": FORMAT_VERSION,
        "stage": stage,
        "rrrvib_version": __version__,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "config_toml": config_text,
        "seed": int(seed),
        "inputs_sha256": json.dumps(record, sort_keys=True),
    }


def recorded_inputs(attrs: dict) -> dict:
    """The ``inputs_sha256`` record of an artifact as a dict (name -> {path, sha256})."""
    try:
        record = json.loads(attrs.get("inputs_sha256", "{}"))
    except (TypeError, ValueError):
        return {}
    if not isinstance(record, dict):
        return {}
    return {str(k): v for k, v in record.items() if isinstance(v, dict)}


def prefetch_upstream(attrs: dict) -> None:
    """Start hashing the recorded inputs of an artifact (see :func:`check_upstream`)."""
    for rec in recorded_inputs(attrs).values():
        src = Path(str(rec.get("path", "")))
        if str(src) and src.is_file():
            prefetch_sha256(src)


def check_upstream(path: str | Path, attrs: dict) -> None:
    """Refuse an artifact whose recorded inputs have changed since it was made.

    An input that no longer exists at its recorded path is accepted (data moved or archived);
    one that exists with a different hash means the artifact is stale.
    """
    for name, rec in recorded_inputs(attrs).items():
        src = Path(str(rec.get("path", "")))
        if str(src) and src.is_file() and file_sha256(src) != rec.get("sha256"):
            raise ProvenanceError(
                f"{path}: stale: its input {name} ({src}) changed after it was made; "
                f"re-run the {attrs.get('stage', 'previous')} stage"
            )
