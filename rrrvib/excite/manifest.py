"""The manifest of ``rrrvib import``: what the user declares about their recordings.

Two forms (``docs/real-data.md``):

- the *robot* form: records with ``axis`` (the excited axis of frame 3), columns
  ``force_<axis>``, ``accel_x`` ... ``accel_z``; read by :mod:`rrrvib.excite.importer`;
- the *channels* form, for any machine: declared ``[[input]]`` (force or torque) and
  ``[[output]]`` channels (acceleration, velocity, displacement or a sensor with its unit),
  ``[[loop]]`` pairs to compensate and ``[[record]]`` files whose columns are mapped by name or
  by index (:class:`Manifest`, :func:`parse_channels`).

A manifest is the channels form when no record has ``axis``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import DataFormatError
from ..io.regular import read_small_text
from ..kinds import INPUT_KINDS, OUTPUT_KINDS, canonical_unit

__all__ = ["Channel", "Loop", "Record", "Manifest", "read_manifest", "records_of",
           "is_channels_form", "record_path", "manifest_fs_hz", "parse_channels", "TIME_COLUMN"]

#: the default name of the time column
TIME_COLUMN = "t"

_TOP_KEYS = {"fs_hz", "period_samples", "time_column", "input", "output", "loop", "record"}
_CHANNEL_KEYS = {"name", "kind", "unit"}
_LOOP_KEYS = {"name", "input", "output"}
_RECORD_KEYS = {"file", "columns", "q_rad", "matrix"}


@dataclass(frozen=True)
class Channel:
    """A declared input or output: its name, kind and the unit of its samples."""

    name: str
    kind: str
    unit: str


@dataclass(frozen=True)
class Loop:
    """An input -> output pair to compensate (one SISO compensator); indices into the
    manifest's inputs and outputs."""

    name: str
    input: int
    output: int


@dataclass(frozen=True)
class Record:
    """One ``[[record]]``: the file, how its columns map to channels, its configuration.

    ``columns`` is ``None`` (channels found by their own names), a tuple of names in file
    order, or a dict channel -> 1-based column index (int) or column / variable name (str).
    """

    index: int
    path: Path
    columns: tuple | dict | None
    q_rad: tuple | None
    matrix: str | None
    manifest: Path

    @property
    def where(self) -> str:
        """Start of a message about this record: the manifest, the record's number, its file."""
        return f"{self.manifest}: record {self.index + 1} ({self.path.name})"


@dataclass(frozen=True)
class Manifest:
    """A channels-form manifest, checked."""

    path: Path
    fs_hz: float | None
    period_samples: int
    time_column: str
    inputs: tuple
    outputs: tuple
    loops: tuple
    records: tuple

    @property
    def channel_names(self) -> tuple:
        return tuple(c.name for c in self.inputs + self.outputs)


def read_manifest(path) -> dict:
    """The parsed TOML of the manifest at ``path`` (a regular file of bounded size)."""
    path = Path(path)
    try:
        return tomllib.loads(read_small_text(path, "manifest"))
    except FileNotFoundError:
        raise DataFormatError(f"{path}: manifest not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise DataFormatError(f"{path}: cannot read manifest: {exc}") from None


def records_of(spec: dict, path: Path) -> list:
    """The ``[[record]]`` list of a manifest, each a table."""
    records = spec.get("record")
    if not isinstance(records, list) or not records:
        raise DataFormatError(f"{path}: no [[record]] entries")
    for i, rec in enumerate(records):
        if not isinstance(rec, dict):
            raise DataFormatError(f"{path}: record {i + 1}: must be a table ([[record]])")
    return records


def is_channels_form(spec: dict, path: Path) -> bool:
    """Whether the manifest is the channels form (no record has ``axis``)."""
    return not any("axis" in rec for rec in records_of(spec, path))


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def manifest_fs_hz(spec: dict, path: Path) -> float | None:
    """The manifest's ``fs_hz`` (``None`` when absent)."""
    fs = spec.get("fs_hz")
    if fs is not None and not (_number(fs) and fs > 0):
        raise DataFormatError(f"{path}: fs_hz must be a positive number")
    return None if fs is None else float(fs)


def record_path(manifest_path: Path, rec: dict, where: str) -> Path:
    """A record's ``file``, resolved against the manifest's directory."""
    if "file" not in rec:
        raise DataFormatError(f"{where}: missing 'file'")
    if not isinstance(rec["file"], str) or not rec["file"]:
        raise DataFormatError(f"{where}: 'file' must be a file name")
    try:
        return (manifest_path.parent / rec["file"]).resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise DataFormatError(f"{where}: file {rec['file']!r} cannot be resolved: "
                              f"{getattr(exc, 'strerror', None) or exc}") from None


def _unknown_keys(table: dict, allowed: set, where: str) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise DataFormatError(f"{where}: unknown key {extra[0]!r} (allowed: "
                              f"{', '.join(sorted(allowed))})")


def _name(value, where: str, key: str = "name") -> str:
    if not isinstance(value, str) or not value.strip() or value != value.strip():
        raise DataFormatError(f"{where}: {key} must be a non-empty name without surrounding "
                              f"spaces, got {value!r}")
    return value


def _named_tables(entries: list, path: Path, table: str, keys: set):
    """``(where, name, entry)`` of each ``[[table]]`` entry: a table of known ``keys`` with a
    ``name``; ``where`` starts its messages (``<manifest>: loop 'tip'``)."""
    for i, entry in enumerate(entries):
        where = f"{path}: {table} {i + 1}"
        if not isinstance(entry, dict):
            raise DataFormatError(f"{where}: must be a table ([[{table}]])")
        _unknown_keys(entry, keys, where)
        name = _name(entry.get("name"), where)
        yield f"{path}: {table} {name!r}", name, entry


def _channels(spec: dict, path: Path, table: str, kinds: dict) -> tuple:
    entries = spec.get(table)
    if entries is None or entries == []:
        raise DataFormatError(f"{path}: no [[{table}]] entries: declare each {table} with "
                              f"name, kind ({' | '.join(kinds)}) and unit")
    if not isinstance(entries, list):
        raise DataFormatError(f"{path}: '{table}' must be [[{table}]] tables")
    out = []
    for where, name, ch in _named_tables(entries, path, table, _CHANNEL_KEYS):
        kind = ch.get("kind")
        if kind not in kinds:
            raise DataFormatError(f"{where}: kind must be one of {', '.join(kinds)}, got "
                                  f"{kind!r}")
        unit = ch.get("unit")
        if unit is not None and (not isinstance(unit, str) or not unit.strip()):
            raise DataFormatError(f"{where}: unit must be a non-empty string, got {unit!r}")
        stored = canonical_unit(kind, unit)
        if stored is None:
            raise DataFormatError(f"{where}: unit {unit!r} is not the unit of a {kind}: give "
                                  f"the samples in {kinds[kind]} (unit = \"{kinds[kind]}\")")
        out.append(Channel(name, kind, stored))
    return tuple(out)


def _loops(spec: dict, path: Path, inputs: tuple, outputs: tuple) -> tuple:
    entries = spec.get("loop")
    if entries is None:
        if len(inputs) == 1 and len(outputs) == 1:
            return (Loop(outputs[0].name, 0, 0),)
        raise DataFormatError(f"{path}: {len(inputs)} inputs and {len(outputs)} outputs: "
                              "declare the loops to compensate with [[loop]] name, input, output")
    if not isinstance(entries, list) or not entries:
        raise DataFormatError(f"{path}: 'loop' must be one or more [[loop]] tables")
    in_names = [c.name for c in inputs]
    out_names = [c.name for c in outputs]
    loops, seen = [], set()
    for where, name, lp in _named_tables(entries, path, "loop", _LOOP_KEYS):
        if name in seen:
            raise DataFormatError(f"{where}: declared twice")
        seen.add(name)
        src, dst = lp.get("input"), lp.get("output")
        if src not in in_names:
            raise DataFormatError(f"{where}: input {src!r} is not a declared input (have "
                                  f"{', '.join(in_names)})")
        if dst not in out_names:
            raise DataFormatError(f"{where}: output {dst!r} is not a declared output (have "
                                  f"{', '.join(out_names)})")
        loops.append(Loop(name, in_names.index(src), out_names.index(dst)))
    return tuple(loops)


def _columns(value, where: str, names: tuple, time_column: str):
    """A record's ``columns``: ``None``, a tuple of names in file order, or a dict."""
    if value is None:
        return None
    if isinstance(value, list):
        if not value or not all(isinstance(c, str) for c in value):
            raise DataFormatError(f"{where}: columns must list the file's column names in "
                                  "order (strings), or map channels: columns = {name = index}")
        dup = sorted({c for c in value if c and value.count(c) > 1})
        if dup:
            raise DataFormatError(f"{where}: columns names {dup[0]!r} twice")
        return tuple(value)
    if isinstance(value, dict):
        out = {}
        for key, col in value.items():
            if key not in names and key != time_column:
                raise DataFormatError(f"{where}: columns.{key}: {key!r} is not a declared input "
                                      f"or output (have {', '.join(names)}"
                                      + (f", or the time column {time_column!r})"
                                         if time_column else ")"))
            if isinstance(col, bool) or not isinstance(col, (int, str)) or \
                    (isinstance(col, int) and col < 1) or (isinstance(col, str) and not col):
                raise DataFormatError(f"{where}: columns.{key} must be a 1-based column index "
                                      f"or a column name, got {col!r}")
            out[key] = col
        return out
    raise DataFormatError(f"{where}: columns must be a list of names or a table "
                          f"{{channel = index or name}}, got {type(value).__name__}")


def _q_rad(value, where: str):
    if value is None:
        return None
    if not (isinstance(value, list) and all(_number(v) for v in value)):
        raise DataFormatError(f"{where}: q_rad must be a list of finite numbers")
    return tuple(float(v) for v in value)


def parse_channels(spec: dict, path) -> Manifest:
    """Check a channels-form manifest (parsed TOML ``spec`` of the file ``path``).

    Raises
    ------
    DataFormatError
        One line naming the manifest key to change.
    """
    path = Path(path)
    records = records_of(spec, path)
    _unknown_keys(spec, _TOP_KEYS, str(path))
    fs = manifest_fs_hz(spec, path)
    period = spec.get("period_samples", 0)
    if isinstance(period, bool) or not isinstance(period, int) or period < 0 or period == 1:
        raise DataFormatError(f"{path}: period_samples must be an integer >= 2 (the period of "
                              f"the excitation in samples), got {period!r}")
    time_column = spec.get("time_column", TIME_COLUMN)
    if not isinstance(time_column, str):
        raise DataFormatError(f"{path}: time_column must be a column name (\"\" for none), "
                              f"got {time_column!r}")
    inputs = _channels(spec, path, "input", INPUT_KINDS)
    outputs = _channels(spec, path, "output", OUTPUT_KINDS)
    names = tuple(c.name for c in inputs + outputs)
    for n in names:
        if names.count(n) > 1:
            raise DataFormatError(f"{path}: channel name {n!r} is declared twice (inputs and "
                                  "outputs need distinct names)")
        if n == time_column:
            raise DataFormatError(f"{path}: channel {n!r} has the name of the time column; "
                                  "rename it or set time_column")
    loops = _loops(spec, path, inputs, outputs)
    parsed = []
    for i, rec in enumerate(records):
        where = f"{path}: record {i + 1}"
        _unknown_keys(rec, _RECORD_KEYS, where)
        file = record_path(path, rec, where)
        matrix = rec.get("matrix")
        if matrix is not None and (not isinstance(matrix, str) or not matrix):
            raise DataFormatError(f"{where}: matrix must be the name of a variable, got "
                                  f"{matrix!r}")
        parsed.append(Record(i, file, _columns(rec.get("columns"), where, names, time_column),
                             _q_rad(rec.get("q_rad"), where), matrix, path))
    given = {r.q_rad is not None for r in parsed}
    if len(given) > 1:
        first = next(r for r in parsed if (r.q_rad is None) != (parsed[0].q_rad is None))
        raise DataFormatError(f"{path}: record {first.index + 1}: q_rad must be given in every "
                              "record or in none")
    lengths = {len(r.q_rad) for r in parsed if r.q_rad is not None}
    if len(lengths) > 1:
        raise DataFormatError(f"{path}: q_rad has {min(lengths)} values in one record and "
                              f"{max(lengths)} in another; give every record the same joints")
    return Manifest(path, fs, period, time_column, inputs, outputs, loops, tuple(parsed))
