"""Turn time series recorded on a real robot into an excitation dataset.

A *manifest* (TOML) lists one record per configuration and excited axis::

    fs_hz = 1000.0                  # optional if every file has a time column "t"
    [[record]]
    file = "q01_y.csv"              # CSV with a header, .mat, .npy or .npz; relative to the manifest
    axis = "y"                      # the excited axis of frame 3
    q_rad = [0.0, 0.6, -1.2]        # the static configuration
    # columns = ["t", "force_y", "accel_x", "accel_y", "accel_z"]   # .npy only: column names

Each record holds the injected force ``force_<axis>`` [N, frame 3] (other force columns optional,
zero if absent), the accelerometer ``accel_x``, ``accel_y``, ``accel_z`` [m/s², frame 3], and
optionally ``t`` [s] and encoder angles ``q1``, ``q2``, ``q3`` [rad].
"""

from __future__ import annotations

import csv
import os
import tomllib
from pathlib import Path

import numpy as np

from ..axes import AXES
from ..errors import DataFormatError
from ..io import budget
from ..io.budget import GB
from ..io.regular import check_regular, read_small_text

ACCEL = ("accel_x", "accel_y", "accel_z")
FORCE = ("force_x", "force_y", "force_z")
ENCODER = ("q1", "q2", "q3")


#: Shortest record accepted [samples]; identification needs far more (docs/errors.md).
MIN_SAMPLES = 256


#: memory a CSV's text takes once parsed, per byte of file (Python strings in lists)
_CSV_BYTES_PER_BYTE = 40
#: largest expansion of zlib-compressed data (deflate's limit is about 1032:1)
_ZLIB_MAX_RATIO = 1100


def _check_size(path: Path, need_bytes: float, limit_bytes: float, what: str) -> None:
    if need_bytes > limit_bytes:
        raise DataFormatError(f"{path}: {what} needs {need_bytes / GB:.3g} GB, limit "
                              f"{limit_bytes / GB:g} GB ({budget.KEY})")


def _npy_header(fh, path: Path, name: str) -> tuple[tuple, np.dtype]:
    """Shape and dtype a ``.npy`` stream declares (read before anything is allocated)."""
    from numpy.lib import format as npy

    try:
        version = npy.read_magic(fh)
        shape, _, dtype = (npy.read_array_header_1_0(fh) if version == (1, 0)
                           else npy.read_array_header_2_0(fh))
    except ValueError as exc:
        raise DataFormatError(f"{path}: {name}: not a .npy array: {exc}") from None
    return shape, dtype


def _check_npy(path: Path, limit_bytes: float) -> None:
    """A ``.npy`` file declares no more data than it holds, and that fits the budget."""
    with open(path, "rb") as fh:
        shape, dtype = _npy_header(fh, path, path.name)
        stored = os.fstat(fh.fileno()).st_size - fh.tell()
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if declared > stored:
        raise DataFormatError(f"{path}: declares a {shape} {dtype} array ({declared} bytes) "
                              f"but holds {stored} bytes")
    _check_size(path, declared, limit_bytes, "the record")


def _check_npz(path: Path, limit_bytes: float) -> None:
    """The arrays of a ``.npz`` archive, from its zip directory and each member's ``.npy``
    header, before any is decompressed: each declares no more than its member holds, and
    together they fit the budget (a zip bomb is refused here)."""
    import zipfile

    total = 0
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            total += info.file_size
            _check_size(path, total, limit_bytes, "the archive, decompressed,")
            if not info.filename.endswith(".npy"):
                continue
            with zf.open(info) as fh:
                shape, dtype = _npy_header(fh, path, info.filename)
            declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
            if declared > info.file_size:
                raise DataFormatError(f"{path}: {info.filename} declares a {shape} {dtype} "
                                      f"array ({declared} bytes) but holds {info.file_size}")


def read_columns(path: Path, columns: list[str] | None = None, *,
                 limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> dict[str, np.ndarray]:
    """Read a record file into named columns (arrays as stored; see :func:`record_arrays`).

    Only a regular file is read, and only when what it declares (the arrays of a ``.npy`` or
    ``.npz``, the text of a ``.csv``, at most deflate's expansion of a ``.mat``) fits
    ``limit_bytes``.
    """
    suffix = path.suffix.lower()
    try:
        size = check_regular(path, "record file").st_size
    except FileNotFoundError:
        raise DataFormatError(f"{path}: file not found") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if suffix not in (".csv", ".mat", ".npz", ".npy"):
        raise DataFormatError(f"{path}: unsupported file type '{suffix}' (use .csv, .mat, .npy or .npz)")
    try:
        if suffix == ".csv":
            _check_size(path, size * _CSV_BYTES_PER_BYTE, limit_bytes, "the CSV, parsed,")
            return _read_csv(path)
        if suffix == ".mat":
            from scipy.io import loadmat

            _check_size(path, size * _ZLIB_MAX_RATIO, limit_bytes, "the .mat file, at most,")
            raw = loadmat(path, squeeze_me=True)
            return {k: np.asarray(v) for k, v in raw.items() if not k.startswith("__")}
        if suffix == ".npz":
            _check_npz(path, limit_bytes)
            with np.load(path, allow_pickle=False) as raw:
                return {k: np.asarray(raw[k]) for k in raw.files}
        _check_npy(path, limit_bytes)
        arr = np.load(path, allow_pickle=False)
        if not isinstance(arr, np.ndarray) or arr.ndim != 2:
            raise DataFormatError(f"{path}: .npy record must be 2-D (samples x columns), got "
                                  f"{getattr(arr, 'shape', type(arr).__name__)}")
        if (not isinstance(columns, list) or len(columns) != arr.shape[1]
                or not all(isinstance(c, str) for c in columns)):
            n_given = len(columns) if isinstance(columns, list) else 0
            raise DataFormatError(
                f"{path}: .npy record has {arr.shape[1]} columns; the manifest must name them "
                f"with 'columns' ({n_given} given)")
        return {name: arr[:, i] for i, name in enumerate(columns)}
    except DataFormatError:
        raise
    except MemoryError:
        raise DataFormatError(f"{path}: too large to read") from None
    except Exception as exc:  # noqa: BLE001 - a foreign file may fail in any reader's way
        text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: cannot read: {text}") from None


def _float_column(path: Path, name: str, value) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise DataFormatError(f"{path}: column {name} is complex, expected real samples")
    if arr.dtype.kind not in "fiub":
        raise DataFormatError(f"{path}: column {name} is not numeric (dtype {arr.dtype})")
    return arr.astype(float)


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise DataFormatError(f"{path}: empty CSV")
    header = [h.strip() for h in rows[0]]
    if header and header[0].startswith("\ufeff"):  # a byte-order mark (spreadsheet exports)
        header[0] = header[0][1:].strip()
    seen = set()
    for name in header:
        if name in seen:
            raise DataFormatError(f"{path}: column {name!r} appears twice in the header")
        seen.add(name)
    body = [r for r in rows[1:] if r and any(c.strip() for c in r)]
    for lineno, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise DataFormatError(f"{path}: line {lineno} has {len(row)} fields, header has {len(header)}")
    try:
        data = np.array(body, dtype=float).reshape(len(body), len(header))
    except ValueError as exc:
        raise DataFormatError(f"{path}: non-numeric value: {str(exc).splitlines()[0]}") from None
    return {name: data[:, i] for i, name in enumerate(header)}


def record_arrays(path: Path, cols: dict[str, np.ndarray], axis: str, fs_hz: float | None):
    """Check one record's columns; return ``(fs_hz, force (n, 3), accel (n, 3), encoder or None)``."""
    need = [f"force_{axis}", *ACCEL]
    missing = [c for c in need if c not in cols]
    if missing:
        raise DataFormatError(f"{path}: missing column(s) {', '.join(missing)} (have {', '.join(sorted(cols)) or 'none'})")
    used = need + [c for c in FORCE + ENCODER + ("t",) if c in cols and c not in need]
    cols = dict(cols)
    for c in used:
        cols[c] = _float_column(path, c, cols[c])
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
    if "t" in cols:
        dt = np.diff(cols["t"])
        if dt.size == 0 or np.any(dt <= 0):
            raise DataFormatError(f"{path}: column t is not strictly increasing")
        if np.ptp(dt) > 1e-6 * np.mean(dt) + 1e-12:
            raise DataFormatError(
                f"{path}: non-uniform sampling (dt from {dt.min():.6g} to {dt.max():.6g} s)")
        fs_t = 1.0 / float(np.mean(dt))
        if fs_hz is not None and abs(fs_t - fs_hz) > 1e-6 * fs_hz:
            raise DataFormatError(f"{path}: time column gives {fs_t:.6g} Hz, manifest says fs_hz = {fs_hz:g}")
        fs_hz = fs_t
    if fs_hz is None:
        raise DataFormatError(f"{path}: no time column 't' and no fs_hz in the manifest")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise DataFormatError(f"{path}: time column gives a sampling rate of {fs_hz:g} Hz")
    force = np.column_stack([cols.get(c, np.zeros(n)) for c in FORCE])
    accel = np.column_stack([cols[c] for c in ACCEL])
    enc = np.column_stack([cols[c] for c in ENCODER]) if all(c in cols for c in ENCODER) else None
    return float(fs_hz), force, accel, enc


def import_manifest(manifest_path, *, limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> dict:
    """Read a manifest and its records into the excitation result dict of :mod:`rrrvib.excite`.

    The result's ``"files"`` lists the record files read (resolved paths, in manifest order),
    whose hashes the output records. Each record file must fit ``limit_bytes``.
    """
    manifest_path = Path(manifest_path)
    try:
        spec = tomllib.loads(read_small_text(manifest_path, "manifest"))
    except FileNotFoundError:
        raise DataFormatError(f"{manifest_path}: manifest not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise DataFormatError(f"{manifest_path}: cannot read manifest: {exc}") from None
    records = spec.get("record")
    if not isinstance(records, list) or not records:
        raise DataFormatError(f"{manifest_path}: no [[record]] entries")
    fs_cfg = spec.get("fs_hz")
    if fs_cfg is not None and (isinstance(fs_cfg, bool) or not isinstance(fs_cfg, (int, float))
                               or not (np.isfinite(fs_cfg) and fs_cfg > 0)):
        raise DataFormatError(f"{manifest_path}: fs_hz must be a positive number")
    table: dict[tuple, dict[str, tuple]] = {}
    fs_seen: set[float] = set()
    files: list[Path] = []
    for i, rec in enumerate(records):
        where = f"{manifest_path}: record {i + 1}"
        if not isinstance(rec, dict):
            raise DataFormatError(f"{where}: must be a table ([[record]])")
        axis = rec.get("axis")
        if axis not in AXES:
            raise DataFormatError(f"{where}: axis must be one of x, y, z, got {axis!r}")
        q = rec.get("q_rad")
        if not (isinstance(q, list) and len(q) == 3
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
                        for v in q)):
            raise DataFormatError(f"{where}: q_rad must be a list of 3 finite numbers")
        if "file" not in rec:
            raise DataFormatError(f"{where}: missing 'file'")
        if not isinstance(rec["file"], str) or not rec["file"]:
            raise DataFormatError(f"{where}: 'file' must be a file name")
        try:
            path = (manifest_path.parent / rec["file"]).resolve()
        except (OSError, RuntimeError) as exc:  # a symlink loop
            raise DataFormatError(f"{where}: file {rec['file']!r} cannot be resolved: "
                                  f"{getattr(exc, 'strerror', None) or exc}") from None
        files.append(path)
        cols = read_columns(path, rec.get("columns"), limit_bytes=limit_bytes)
        fs, force, accel, enc = record_arrays(path, cols, axis, fs_cfg)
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
        "fs_hz": fs_seen.pop(),
        "axes": axes,
        "q_config_rad": np.array(keys, dtype=float),
        "force_3_n": stack(1),
        "accel_3_m_s2": stack(2),
        "encoder_rad": stack(3) if has_enc else None,
        "files": files,
    }
