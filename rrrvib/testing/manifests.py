"""Manifests of ``rrrvib import`` for the cases of :mod:`rrrvib.testing.corpus`.

- :func:`user_manifest`, :func:`write_channels_import` -- the case's files as
  :func:`~rrrvib.testing.corpus.write_case` writes them and a manifest of the channels form
  (declared ``[[input]]``, ``[[output]]`` and ``[[loop]]`` tables; docs/real-data.md).
- :func:`write_robot_import` -- a single-input case in the robot form of the twin's import
  (one ``[[record]]`` with ``axis``, CSV columns ``force_<axis>``, ``accel_x`` .. ``accel_z``):
  the case's first output is the accelerometer channel of the axis; the robot form requires the
  two other channels, which are written as 2 % and 1.5 % cross-talk of it plus noise at 1 % of
  its RMS (as ``docs/examples/make_records.py`` does).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .corpus import Case, write_case

__all__ = ["user_manifest", "write_channels_import", "write_robot_import"]

#: formats of :data:`~rrrvib.testing.corpus.FORMATS` whose files do not name their columns
_NO_NAMES = ("txt", "asc", "npy")


def _toml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def user_manifest(truth: dict, *, q_rad=None) -> str:
    """The manifest a user writes for a corpus case from what they know of their experiment
    (``truth``: the case's ``<stem>.truth.json``): the channels with kind and unit, the loops
    (input ``i`` to output ``i``, when there is more than one channel), the period, the column
    names where the file has none, the rate where it has no time column."""
    lines = [] if truth["time_column"] else [f"fs_hz = {truth['fs_hz']}"]
    if truth["period_samples"]:
        lines.append(f"period_samples = {truth['period_samples']}")
    for side in ("input", "output"):
        for ch in truth[side + "s"]:
            lines += [f"[[{side}]]", f'name = "{ch["name"]}"', f'kind = "{ch["kind"]}"',
                      f'unit = "{ch["unit"]}"']
    ins, outs = truth["inputs"], truth["outputs"]
    if len(ins) > 1 or len(outs) > 1:
        for i, ch in enumerate(ins):
            lines += ["[[loop]]", f'name = "loop{i + 1}"', f'input = "{ch["name"]}"',
                      f'output = "{outs[i % len(outs)]["name"]}"']
    for f in truth["files"]:
        lines += ["[[record]]", f'file = "{f}"']
        if truth["format"] in _NO_NAMES:
            lines.append("columns = " + json.dumps(truth["columns"]))
        if q_rad is not None:
            lines.append(f"q_rad = {q_rad}")
    return "\n".join(lines) + "\n"


def write_channels_import(case: Case, directory, fmt: str = "csv", **write_kw) -> Path:
    """Write ``case`` (:func:`~rrrvib.testing.corpus.write_case`) and its channels-form
    manifest ``<name>.toml`` (:func:`user_manifest`) into ``directory``; returns the
    manifest's path."""
    directory = Path(directory)
    write_case(case, directory, fmt, **write_kw)
    truth = json.loads((directory / f"{case.name}.truth.json").read_text())
    manifest = directory / f"{case.name}.toml"
    manifest.write_text(user_manifest(truth))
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
