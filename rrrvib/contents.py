"""What a stage file holds, as lines of text: ``rrrvib show FILE.h5`` and the end of each stage.

:func:`show_lines` gives the stage, the provenance (inputs with their hashes and whether they
are unchanged, the configuration's hash, seed, version, creation time), the headline numbers
(:mod:`rrrvib.headline`) and every dataset with its shape, type and unit, like ``h5ls`` but
for this toolchain. :func:`stage_summary_lines` is what a stage prints when it ends: the
headline numbers of the file it wrote, the files written and the elapsed time.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from .errors import DataFormatError
from .headline import headline_lines
from .io.artifact import Artifact, file_stage, read_artifact
from .io.provenance import recorded_inputs
from .io.schema import Unloaded

__all__ = ["read_any", "show_lines", "provenance_lines", "array_lines", "stage_summary_lines"]

#: unit of a dataset from the end of its name (the project's naming convention)
_SUFFIX_UNITS = (("_m_s2", "m/s^2"), ("_rad_s2", "rad/s^2"), ("_rad_s", "rad/s"),
                 ("_m_s", "m/s"), ("_hz", "Hz"), ("_rad", "rad"), ("_db", "dB"), ("_deg", "deg"), ("_n", "N"),
                 ("_nm", "N m"), ("_s", "s"), ("_m", "m"))
#: units of datasets whose name does not carry one
_NAMED_UNITS = {"frf/H": "(m/s^2)/N", "frf/variance": "((m/s^2)/N)^2", "frf/coherence": "1",
                "summary_json": "JSON text"}


def read_any(path) -> Artifact:
    """Read the rrrvib stage file at ``path`` whatever its stage (:func:`file_stage`), leaving
    large datasets on disk (their shapes and types are read)."""
    return read_artifact(path, file_stage(path), only=(), check_provenance=False)


def _input_status(rec: dict) -> str:
    from .io.provenance import file_sha256

    p = Path(str(rec.get("path", "")))
    if not p.is_file():
        return "missing"
    return "unchanged" if file_sha256(p) == rec.get("sha256") else "CHANGED since"


def provenance_lines(art: Artifact) -> list[str]:
    """Stage, format, version, creation time, config hash, seed and the recorded inputs."""
    a = art.attrs
    config = a.get("config_toml", "")
    lines = [f"stage: {a.get('stage')} (format {a.get('format_version')}), rrrvib "
             f"{a.get('rrrvib_version')}, created {a.get('created_utc')}",
             f"config: sha256 {hashlib.sha256(config.encode()).hexdigest()[:16]} "
             f"({len(config.splitlines())} lines of TOML), seed {a.get('seed')}"]
    inputs = recorded_inputs(a)
    if not inputs:
        lines.append("inputs: none")
    for name, rec in inputs.items():
        lines.append(f"input {name}: {rec.get('path')} sha256 {str(rec.get('sha256'))[:16]} "
                     f"({_input_status(rec)})")
    return lines


def _unit(key: str, units: dict) -> str:
    name = key.rsplit("/", 1)[-1]
    if key in _NAMED_UNITS:
        return _NAMED_UNITS[key]
    if name in units:
        return units[name]
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def _datasets(tree: dict, prefix: str = ""):
    for key, value in tree.items():
        if key == "@attrs":
            continue
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _datasets(value, name + "/")
        else:
            yield name, value


def _group_units(tree: dict) -> dict:
    units: dict = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            text = value.get("@attrs", {}).get("units_json")
            if isinstance(text, str):
                try:
                    units.update(json.loads(text))
                except ValueError:
                    pass
            units.update(_group_units(value))
    return units


def array_lines(art: Artifact) -> list[str]:
    """One line per dataset: path, shape, dtype and unit."""
    units = _group_units(art.data)
    rows = []
    for name, value in _datasets(art.data):
        if isinstance(value, str):
            shape, dtype = "text", f"{len(value)} chars"
        else:
            arr = value if isinstance(value, Unloaded) else np.asarray(value)
            shape = "scalar" if len(arr.shape) == 0 else " x ".join(map(str, arr.shape))
            dtype = str(arr.dtype) if arr.dtype.kind not in "UO" else "text"
        rows.append((name, shape, dtype, _unit(name, units)))
    width = [max(len(r[i]) for r in rows) for i in range(3)] if rows else [0, 0, 0]
    return [f"{n.ljust(width[0])}  {s.ljust(width[1])}  {d.ljust(width[2])}  {u}".rstrip()
            for n, s, d, u in rows]


def show_lines(path, *, arrays: bool = True) -> list[str]:
    """What the stage file at ``path`` holds: provenance, headline numbers, datasets.

    Parameters
    ----------
    path : str or pathlib.Path
        Any rrrvib stage file (excite/import, identify, synth, validate).
    arrays : bool
        List the datasets with their shapes, types and units.

    Returns
    -------
    list of str

    Raises
    ------
    DataFormatError
        Not an rrrvib stage file (:func:`read_any`).

    Examples
    --------
    >>> from rrrvib.contents import show_lines
    >>> lines = show_lines("data/excite_golden.h5")
    >>> lines[1].split()[:2]
    ['stage:', 'excite']
    """
    art = read_any(path)
    out = [f"{art.path}"] + [f"  {s}" for s in provenance_lines(art)]
    out += ["headline:"] + [f"  {s}" for s in headline_lines(art)]
    if arrays:
        out += ["datasets:"] + [f"  {s}" for s in array_lines(art)]
    return out


def _grouped(files) -> list[str]:
    """Paths in the order written, those in a sub-directory of the first one's folder counted
    as ``dir/ (n files)``."""
    files = list(dict.fromkeys(Path(f) for f in files))
    base = files[0].parent
    out, dirs = [], {}
    for f in files:
        sub = f.parent
        if sub == base or base not in sub.parents:
            out.append(str(f))
        else:
            if sub not in dirs:
                out.append(sub)
            dirs[sub] = dirs.get(sub, 0) + 1
    return [f"{p}/ ({dirs[p]} file{'s' if dirs[p] > 1 else ''})" if isinstance(p, Path) else p
            for p in out]


def stage_summary_lines(output, files, elapsed_s: float, *, verbose: bool = False) -> list[str]:
    """What a stage prints when it ends: the headline numbers of ``output``, the files the
    stage wrote (``files``, paths) and its elapsed time; ``verbose`` adds the provenance."""
    art = read_any(output)
    out = list(headline_lines(art, table=False))
    if verbose:
        out += provenance_lines(art)
    if files:
        out.append("wrote " + ", ".join(_grouped(files)))
    out.append(f"elapsed {elapsed_s:.1f} s")
    return out
