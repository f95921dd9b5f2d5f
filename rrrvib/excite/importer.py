"""Turn time series recorded on a real machine into an excitation dataset.

:func:`import_manifest` reads a manifest in either form (:mod:`rrrvib.excite.manifest`): the
channels form of any machine (:mod:`rrrvib.excite.channels`) or the robot form below, one
record per configuration and excited axis of frame 3::

    fs_hz = 1000.0                  # optional if every file has a time column "t"
    [[record]]
    file = "q01_y.csv"              # text, .mat, .npy or .npz; relative to the manifest
    axis = "y"                      # the excited axis of frame 3
    q_rad = [0.0, 0.6, -1.2]        # the static configuration
    # columns = ["t", "force_y", "accel_x", "accel_y", "accel_z"]   # unnamed columns' names

Each record holds the injected force ``force_<axis>`` [N, frame 3] (other force columns optional,
zero if absent), the accelerometer ``accel_x``, ``accel_y``, ``accel_z`` [m/s², frame 3], and
optionally ``t`` [s] and encoder angles ``q1``, ``q2``, ``q3`` [rad].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..axes import AXES
from ..errors import DataFormatError
from ..io import budget
from ..io.budget import GB
from .channels import MIN_SAMPLES, import_channels
from .manifest import (TIME_COLUMN, is_channels_form, manifest_fs_hz, parse_channels,
                       read_manifest, record_path, records_of)
from .readers import float_column, named_columns, read_columns, read_table
from .timebase import sample_rate

__all__ = ["MIN_SAMPLES", "import_manifest", "read_columns", "record_arrays"]

ACCEL = ("accel_x", "accel_y", "accel_z")
FORCE = ("force_x", "force_y", "force_z")
ENCODER = ("q1", "q2", "q3")


def record_arrays(path: Path, cols: dict[str, np.ndarray], axis: str, fs_hz: float | None,
                  *, time_column: str = TIME_COLUMN, time_precision=None):
    """Check one record's columns; return ``(fs_hz, force (n, 3), accel (n, 3), encoder or None)``.

    ``time_precision``: the printed precision of a text file's time column
    (:func:`rrrvib.excite.timebase.rounding`; ``None`` for binary data).
    """
    need = [f"force_{axis}", *ACCEL]
    missing = [c for c in need if c not in cols]
    if missing:
        raise DataFormatError(f"{path}: missing column(s) {', '.join(missing)} (have "
                              f"{', '.join(sorted(cols)) or 'none'})")
    t_name = time_column if time_column and time_column in cols else None
    used = need + [c for c in FORCE + ENCODER + ((t_name,) if t_name else ())
                   if c in cols and c not in need]
    cols = dict(cols)
    for c in used:
        cols[c] = float_column(path, f"column {c}", cols[c])
    lengths = {c: np.atleast_1d(cols[c]).shape for c in used}
    if any(len(s) != 1 for s in lengths.values()) or len({s[0] for s in lengths.values()}) != 1:
        desc = ", ".join(f"{c}={s}" for c, s in lengths.items())
        raise DataFormatError(f"{path}: columns have mismatched lengths ({desc})")
    for c in used:
        bad = ~np.isfinite(cols[c])
        if bad.any():
            raise DataFormatError(f"{path}: column {c} has NaN/Inf at sample {int(np.argmax(bad))}")
    n = lengths[need[0]][0]
    if n < MIN_SAMPLES:
        raise DataFormatError(f"{path}: record of {n} samples is too short (need >= {MIN_SAMPLES})")
    u = np.atleast_1d(cols[need[0]])
    if np.ptp(u) <= 1e-12 * max(1.0, float(np.max(np.abs(u)))):
        raise DataFormatError(f"{path}: column {need[0]} is constant: no excitation on axis {axis}")
    if t_name:
        fs_t, rel = sample_rate(cols[t_name], time_precision, str(path), f"column {t_name}")
        if fs_hz is not None and abs(fs_t - fs_hz) > max(1e-6, 3 * rel) * fs_hz:
            raise DataFormatError(f"{path}: time column gives {fs_t:.6g} Hz, manifest says "
                                  f"fs_hz = {fs_hz:g}")
        fs_hz = fs_t
    if fs_hz is None:
        raise DataFormatError(f"{path}: no time column '{time_column or TIME_COLUMN}' and no "
                              "fs_hz in the manifest")
    force = np.column_stack([cols.get(c, np.zeros(n)) for c in FORCE])
    accel = np.column_stack([cols[c] for c in ACCEL])
    enc = np.column_stack([cols[c] for c in ENCODER]) if all(c in cols for c in ENCODER) else None
    return float(fs_hz), force, accel, enc


def import_manifest(manifest_path, *, limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> dict:
    """Read a manifest and its records into the excitation result dict of :mod:`rrrvib.excite`.

    A channels-form manifest gives the dict of :func:`rrrvib.excite.channels.import_channels`
    (``layout = "channels"``); the robot form the twin layout's arrays (``layout = "twin"``,
    ``axes``, ``force_3_n``, ``accel_3_m_s2``, ``encoder_rad``). The result's ``"files"``
    lists the record files read (resolved paths, in manifest order), whose hashes the output
    records. Each record file must fit ``limit_bytes``.
    """
    manifest_path = Path(manifest_path)
    spec = read_manifest(manifest_path)
    if is_channels_form(spec, manifest_path):
        return import_channels(parse_channels(spec, manifest_path), limit_bytes=limit_bytes)
    records = records_of(spec, manifest_path)
    fs_cfg = manifest_fs_hz(spec, manifest_path)
    time_column = spec.get("time_column", TIME_COLUMN)
    if not isinstance(time_column, str):
        raise DataFormatError(f"{manifest_path}: time_column must be a column name (\"\" for "
                              f"none), got {time_column!r}")
    table: dict[tuple, dict[str, tuple]] = {}
    fs_seen: set[float] = set()
    files: list[Path] = []
    for i, rec in enumerate(records):
        where = f"{manifest_path}: record {i + 1}"
        axis = rec.get("axis")
        if axis not in AXES:
            raise DataFormatError(f"{where}: axis must be one of x, y, z, got {axis!r}")
        q = rec.get("q_rad")
        if not (isinstance(q, list) and len(q) == 3
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
                        for v in q)):
            raise DataFormatError(f"{where}: q_rad must be a list of 3 finite numbers")
        path = record_path(manifest_path, rec, where)
        files.append(path)
        data = read_table(path, limit_bytes=limit_bytes)
        cols = named_columns(data, rec.get("columns"))
        precision = None
        if data.lines is not None and time_column in cols:  # a text file's time column
            names = data.names if data.names is not None else list(rec["columns"])
            precision = data.precision(names.index(time_column))
        fs, force, accel, enc = record_arrays(path, cols, axis, fs_cfg, time_column=time_column,
                                              time_precision=precision)
        fs_seen.add(round(fs, 6))
        key = tuple(float(v) for v in q)
        if axis in table.setdefault(key, {}):
            raise DataFormatError(f"{where}: configuration {list(key)} axis {axis} given twice")
        table[key][axis] = (path, force, accel, enc)
    if len(fs_seen) != 1:
        raise DataFormatError(f"{manifest_path}: records have different sampling rates {sorted(fs_seen)} Hz")
    axes = sorted({a for recs in table.values() for a in recs})
    for key, recs in table.items():
        if sorted(recs) != axes:
            raise DataFormatError(
                f"{manifest_path}: configuration {list(key)} has axes {sorted(recs)}, others have {axes}")
    lengths = {r[1].shape[0] for recs in table.values() for r in recs.values()}
    if len(lengths) != 1:
        raise DataFormatError(
            f"{manifest_path}: records differ in length ({min(lengths)} to {max(lengths)} samples); "
            "trim them to a common length")
    keys = list(table)
    stack = lambda j: np.stack([np.stack([table[k][a][j] for a in axes]) for k in keys])  # noqa: E731
    has_enc = all(r[3] is not None for recs in table.values() for r in recs.values())
    return {
        "layout": "twin",
        "fs_hz": fs_seen.pop(),
        "axes": axes,
        "q_config_rad": np.array(keys, dtype=float),
        "force_3_n": stack(1),
        "accel_3_m_s2": stack(2),
        "encoder_rad": stack(3) if has_enc else None,
        "files": files,
    }
