"""Import a channels-form manifest: declared inputs and outputs of any machine.

Each record's columns are found (by the manifest's ``columns``, else by the channels' own
names), checked (numeric, real, finite, equal lengths, an excited input, no constant output,
a uniform time column) and stacked into the channels layout of the excitation dataset
(:func:`rrrvib.io.excite_file.excite_channels_tree`): records with the same ``q_rad`` (all of
them when no record gives one) are the experiments of one configuration, in manifest order.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataFormatError
from ..io import budget
from ..io.budget import GB
from .manifest import Manifest, Record
from .readers import Table, float_column, read_table
from .timebase import sample_rate

__all__ = ["MIN_SAMPLES", "import_channels", "find_column"]

#: Shortest record accepted [samples]; identification needs far more (docs/errors.md).
MIN_SAMPLES = 256


def _have(table: Table) -> str:
    names = list(table.names or []) + [k for k in table.variables
                                        if k not in (table.names or [])]
    if not names and table.matrix is not None:
        return f"{table.matrix.shape[1]} unnamed columns"
    return ", ".join(names) or "none"


def _hint(channel: str) -> str:
    return f"map it with columns = {{{channel} = \"<name>\"}} or columns = {{{channel} = <index>}}"


def _by_index(table: Table, rec: Record, channel: str, index: int):
    if table.matrix is None:
        raise DataFormatError(f"{rec.where}: columns.{channel} = {index}: the file holds "
                              f"variables ({_have(table)}), not a matrix of columns; map the "
                              "channel by its variable name")
    width = table.matrix.shape[1]
    if not 1 <= index <= width:
        raise DataFormatError(f"{rec.where}: columns.{channel} = {index} is outside the file's "
                              f"{width} columns (1-based, 1 to {width})")
    return table.matrix[:, index - 1], index - 1, f"column {index}"


def _by_name(table: Table, name: str):
    if table.names is not None and name in table.names:
        j = table.names.index(name)
        return table.matrix[:, j], j, f"column {name!r}"
    if name in table.variables:
        return table.variables[name], None, f"variable {name!r}"
    return None


def find_column(table: Table, rec: Record, channel: str, required: bool = True):
    """``(values, matrix column index or None, label)`` of ``channel`` in ``table``, or
    ``None`` when it is absent and not ``required``."""
    cols = rec.columns
    if isinstance(cols, dict) and channel in cols:
        spec = cols[channel]
        if isinstance(spec, int):
            return _by_index(table, rec, channel, spec)
        found = _by_name(table, spec)
        if found is None:
            raise DataFormatError(f"{rec.where}: columns.{channel} = {spec!r}: no such column "
                                  f"(have {_have(table)})")
        return found
    if isinstance(cols, tuple):
        if table.matrix is None:
            raise DataFormatError(f"{rec.where}: columns lists names in file order, but the "
                                  f"file holds variables ({_have(table)}); map channels by "
                                  f"name: columns = {{{channel} = \"<variable>\"}}")
        width = table.matrix.shape[1]
        if len(cols) != width:
            raise DataFormatError(f"{rec.where}: columns lists {len(cols)} names, the file has "
                                  f"{width} columns")
        if channel in cols:
            j = cols.index(channel)
            return table.matrix[:, j], j, f"column {j + 1}"
        if required:
            raise DataFormatError(f"{rec.where}: {channel!r} is not in columns = "
                                  f"{list(cols)}; name its column {channel!r} there")
    else:
        found = _by_name(table, channel)
        if found is not None:
            return found
    if not required:
        return None
    if table.matrix is not None and table.names is None and cols is None:
        raise DataFormatError(f"{rec.where}: the file's {table.matrix.shape[1]} columns have no "
                              f"names; name them in file order with columns = [...] or map "
                              f"{channel!r} with columns = {{{channel} = <index>}}")
    raise DataFormatError(f"{rec.where}: no column {channel!r} (have {_have(table)}); "
                          + _hint(channel))


def _record(man: Manifest, rec: Record, limit_bytes: float):
    """``(fs_hz or None, relative uncertainty, u (n, n_in), y (n, n_out))`` of one record."""
    table = read_table(rec.path, matrix=rec.matrix, limit_bytes=limit_bytes)
    where = f"{rec.path}"
    found = {}
    for ch in man.inputs + man.outputs:
        values, _, label = find_column(table, rec, ch.name)
        found[ch.name] = (float_column(where, f"{label} ({ch.name})", values), label)
    time = find_column(table, rec, man.time_column, required=False) if man.time_column \
        else None
    if time is not None:
        t = float_column(where, f"{time[2]} (time)", time[0])
        found[man.time_column] = (t, time[2])
    shapes = {name: np.shape(v) for name, (v, _) in found.items()}
    if any(len(s) != 1 for s in shapes.values()) or len({s[0] for s in shapes.values()}) != 1:
        desc = ", ".join(f"{name}={s}" for name, s in shapes.items())
        raise DataFormatError(f"{where}: columns have mismatched lengths ({desc}); every "
                              "channel needs one sample per time step")
    for name, (v, label) in found.items():
        bad = ~np.isfinite(v)
        if bad.any():
            raise DataFormatError(f"{where}: {label} ({name}) has NaN/Inf at sample "
                                  f"{int(np.argmax(bad))}")
    n = next(iter(shapes.values()))[0]
    if n < MIN_SAMPLES:
        raise DataFormatError(f"{where}: record of {n} samples is too short (need >= "
                              f"{MIN_SAMPLES})")

    def constant(v):
        return np.ptp(v) <= 1e-12 * max(1.0, float(np.max(np.abs(v))))

    if all(constant(found[c.name][0]) for c in man.inputs):
        names = ", ".join(f"{found[c.name][1]} ({c.name})" for c in man.inputs)
        raise DataFormatError(f"{where}: {names} constant: no excitation in this record")
    for c in man.outputs:
        if constant(found[c.name][0]):
            raise DataFormatError(f"{where}: {found[c.name][1]} ({c.name}) is constant: no "
                                  "response recorded; map the output to another column")
    fs = rel = None
    if time is not None:
        precision = table.precision(time[1]) if time[1] is not None else None
        fs, rel = sample_rate(found[man.time_column][0], precision, where,
                              f"{time[2]} (time)")
        if man.fs_hz is not None and abs(fs - man.fs_hz) > max(1e-6, 3 * rel) * man.fs_hz:
            raise DataFormatError(f"{where}: time column gives {fs:.6g} Hz, manifest says "
                                  f"fs_hz = {man.fs_hz:g}")
    u = np.column_stack([found[c.name][0] for c in man.inputs])
    y = np.column_stack([found[c.name][0] for c in man.outputs])
    return fs, u, y


def import_channels(man: Manifest, *,
                    limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> dict:
    """Read every record of ``man`` into the arrays of the channels layout.

    Returns
    -------
    dict
        ``layout`` ("channels"), ``fs_hz``, ``q_config_rad`` (n_cfg, n_q), ``input`` (n_cfg,
        n_exp, N, n_in), ``output`` (n_cfg, n_exp, N, n_out), ``input_names`` / ``_kinds`` /
        ``_units``, ``output_names`` / ``_kinds`` / ``_units``, ``loop_names``,
        ``loop_input``, ``loop_output``, ``period_samples`` and ``files`` (the record files
        read, resolved, in manifest order).
    """
    path = man.path
    groups: dict[tuple, list] = {}
    rates = []
    held = 0
    for rec in man.records:
        fs, u, y = _record(man, rec, limit_bytes)
        held += 2 * (u.nbytes + y.nbytes)  # the records and their stacked copy
        if held > limit_bytes:
            raise DataFormatError(f"{path}: the records up to record {rec.index + 1} need "
                                  f"{held / GB:.3g} GB, limit {limit_bytes / GB:g} GB "
                                  f"({budget.KEY})")
        rates.append((fs if fs is not None else man.fs_hz, rec))
        groups.setdefault(rec.q_rad or (), []).append((rec, u, y))
    if any(fs is None for fs, _ in rates):
        rec = next(r for fs, r in rates if fs is None)
        if not man.time_column:
            raise DataFormatError(f"{rec.path}: time_column = \"\" and no fs_hz in the manifest: "
                                  "add fs_hz = <rate in Hz>")
        raise DataFormatError(f"{rec.path}: no time column {man.time_column!r} and no fs_hz in "
                              "the manifest: add fs_hz = <rate in Hz> (or map the time "
                              f"column: columns = {{{man.time_column} = <index>}})")
    fs0 = rates[0][0]
    for fs, rec in rates:
        if abs(fs - fs0) > 1e-6 * fs0:
            raise DataFormatError(f"{path}: records have different sampling rates "
                                  f"{sorted({round(f, 6) for f, _ in rates})} Hz")
    counts = {k: len(v) for k, v in groups.items()}
    if len(set(counts.values())) != 1:
        lo = min(counts, key=counts.get)
        raise DataFormatError(
            f"{path}: configuration q_rad = {list(lo)} has {counts[lo]} record(s), another has "
            f"{max(counts.values())}; every configuration needs the same number of experiments")
    lengths = {u.shape[0] for recs in groups.values() for _, u, _ in recs}
    if len(lengths) != 1:
        raise DataFormatError(
            f"{path}: records differ in length ({min(lengths)} to {max(lengths)} samples); "
            "trim them to a common length")
    n = lengths.pop()
    if man.period_samples and (man.period_samples > n or n % man.period_samples):
        raise DataFormatError(f"{path}: period_samples = {man.period_samples} does not divide "
                              f"the records' {n} samples; trim them to a whole number of "
                              "periods or correct period_samples")
    keys = list(groups)
    n_q = len(keys[0])
    return {
        "layout": "channels",
        "fs_hz": float(fs0),
        "q_config_rad": np.array(keys, dtype=float).reshape(len(keys), n_q),
        "input": np.stack([np.stack([u for _, u, _ in groups[k]]) for k in keys]),
        "output": np.stack([np.stack([y for _, _, y in groups[k]]) for k in keys]),
        "input_names": [c.name for c in man.inputs],
        "input_kinds": [c.kind for c in man.inputs],
        "input_units": [c.unit for c in man.inputs],
        "output_names": [c.name for c in man.outputs],
        "output_kinds": [c.kind for c in man.outputs],
        "output_units": [c.unit for c in man.outputs],
        "loop_names": [lp.name for lp in man.loops],
        "loop_input": [lp.input for lp in man.loops],
        "loop_output": [lp.output for lp in man.loops],
        "period_samples": int(man.period_samples),
        "files": [rec.path for rec in man.records],
    }
