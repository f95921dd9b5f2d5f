"""Manifests of ``rrrvib import`` for the cases of :mod:`rrrvib.testing.corpus`.

- :func:`write_channels_import` -- the case's files as :func:`~rrrvib.testing.corpus.write_case`
  writes them and a manifest of the channels form (declared ``[[input]]``, ``[[output]]`` and
  ``[[loop]]`` tables, columns found by their names; docs/real-data.md).
- :func:`write_robot_import` -- a single-input case in the robot form of the twin's import
  (one ``[[record]]`` with ``axis``, CSV columns ``force_<axis>``, ``accel_x`` .. ``accel_z``):
  the case's first output is the accelerometer channel of the axis; the robot form requires the
  two other channels, which are written as 2 % and 1.5 % cross-talk of it plus noise at 1 % of
  its RMS (as ``docs/examples/make_records.py`` does).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .corpus import INPUT_UNITS, OUTPUT_UNITS, Case, write_case

__all__ = ["write_channels_import", "write_robot_import"]

#: formats of :data:`~rrrvib.testing.corpus.FORMATS` whose files do not name their columns
_NO_NAMES = ("txt", "asc", "npy")


def _toml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def write_channels_import(case: Case, directory, fmt: str = "csv", loops=None,
                          **write_kw) -> Path:
    """Write ``case`` (:func:`~rrrvib.testing.corpus.write_case`) and its channels-form
    manifest ``<name>.toml`` into ``directory``; returns the manifest's path.

    ``loops``: ``(input index, output index)`` pairs to compensate (default: input ``i`` to
    output ``i`` for each input). Files that do not name their columns (headerless text,
    ``.npy``) get the record's ``columns`` list.
    """
    directory = Path(directory)
    paths = write_case(case, directory, fmt, **write_kw)
    m = case.model
    lines = [f"fs_hz = {case.fs_hz!r}", ""]
    for name in case.input_names:
        lines += ["[[input]]", f'name = "{name}"', f'kind = "{m.input_kind}"',
                  f'unit = "{INPUT_UNITS[m.input_kind]}"', ""]
    for name, kind in zip(case.output_names, m.output_kind):
        lines += ["[[output]]", f'name = "{name}"', f'kind = "{kind}"',
                  f'unit = "{OUTPUT_UNITS[kind]}"', ""]
    pairs = loops if loops is not None else [(i, i) for i in range(m.n_in)]
    if loops is not None or m.n_in > 1 or m.n_out > 1:
        for i, o in pairs:
            lines += ["[[loop]]", f'name = "{case.output_names[o]}"',
                      f'input = "{case.input_names[i]}"', f'output = "{case.output_names[o]}"',
                      ""]
    names = (["t"] if write_kw.get("time_column", True) else []) + case.input_names + \
        case.output_names
    for p in paths:
        lines += ["[[record]]", f'file = "{p.name}"']
        if fmt in _NO_NAMES:
            lines.append("columns = [" + ", ".join(f'"{n}"' for n in names) + "]")
        if fmt.endswith("_matrix"):
            lines.append('matrix = "data"')
        lines.append("")
    manifest = directory / f"{case.name}.toml"
    manifest.write_text("\n".join(lines))
    return manifest


def write_robot_import(case: Case, directory, axis: str = "y",
                       q_rad=(0.0, 0.2, -2.0), seed: int = 1) -> Path:
    """Write the first experiment of the single-input ``case`` as ``<name>_<axis>.csv`` in the
    robot form of the import (no time column), and its manifest ``<name>.toml`` (``fs_hz``);
    returns the manifest's path."""
    if case.model.n_in != 1:
        raise ValueError(f"the robot form holds one force per record; {case.name} has "
                         f"{case.model.n_in} inputs")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    u, y = case.u[0, :, 0], case.y[0, :, 0]
    rng = np.random.default_rng(seed)
    noise = 0.01 * np.sqrt(np.mean(y * y))
    cross = iter((0.02, -0.015))
    accel = {a: y if a == axis else next(cross) * y + noise * rng.standard_normal(y.size)
             for a in "xyz"}
    names = [f"force_{axis}", "accel_x", "accel_y", "accel_z"]  # the rate: the manifest's fs_hz
    data = np.column_stack([u, accel["x"], accel["y"], accel["z"]])
    csv = directory / f"{case.name}_{axis}.csv"
    np.savetxt(csv, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")
    manifest = directory / f"{case.name}.toml"
    manifest.write_text(f"fs_hz = {case.fs_hz!r}\n\n[[record]]\nfile = \"{csv.name}\"\n"
                        f"axis = \"{axis}\"\nq_rad = {_toml_list(q_rad)}\n")
    return manifest
