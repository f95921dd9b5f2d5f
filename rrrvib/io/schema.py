"""The datasets each stage's artifact must hold (documented in docs/data-format.md).

A :class:`Field` path may contain ``{axis}``: it is then required once per axis listed in the
schema's ``axes_key`` dataset. The axes are the twin's x, y, z, or, in a file holding the
schema's ``loops_key`` dataset (named channels, docs/real-data.md), any loop names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import DataFormatError


@dataclass(frozen=True)
class Field:
    path: str
    kind: str = "f"          # numpy dtype kinds accepted ("f", "fc", "iu", "fiu") or "str"
    ndim: int | None = None
    finite: bool = True


@dataclass(frozen=True)
class Unloaded:
    """A dataset a partial read left on disk: its shape and dtype only."""

    shape: tuple
    dtype: np.dtype

    @property
    def ndim(self) -> int:
        return len(self.shape)


@dataclass(frozen=True)
class Schema:
    fields: tuple[Field, ...]
    axes_key: str | None = None
    check: Callable[[dict, str], None] | None = None
    #: a dataset whose presence makes the ``axes_key`` entries loop names (not only x, y, z)
    loops_key: str | None = None


def _get(tree, key):
    node = tree
    for part in key.split("/"):
        node = node[part]
    return node if isinstance(node, Unloaded) else np.asarray(node)


def _check_fs(tree: dict, key: str, source: str) -> None:
    fs = float(np.asarray(_get(tree, key)))
    if not (np.isfinite(fs) and fs > 0):
        raise DataFormatError(f"{source}: dataset '{key}' must be a positive sample rate [Hz], "
                              f"got {fs}")


def _check_excite(tree: dict, source: str) -> None:
    _check_fs(tree, "excite/fs_hz", source)
    ex = tree["excite"]
    axes = np.atleast_1d(ex["axes"])
    q = np.asarray(ex["q_config_rad"])
    if q.ndim != 2 or q.shape[1] != 3:
        raise DataFormatError(f"{source}: dataset 'excite/q_config_rad' must be (n_configs, 3), got {q.shape}")
    expect = (q.shape[0], len(axes))
    for key in ("force_3_n", "accel_3_m_s2", "encoder_rad"):
        if key not in ex:
            continue
        shape = tuple(ex[key].shape) if isinstance(ex[key], (np.ndarray, Unloaded)) else ()
        if len(shape) != 4 or shape[:2] != expect or shape[3] != 3:
            raise DataFormatError(
                f"{source}: dataset 'excite/{key}' has shape {shape}, expected "
                f"({expect[0]}, {expect[1]}, n_samples, 3)")
    if np.shape(ex["force_3_n"]) != np.shape(ex["accel_3_m_s2"]):
        raise DataFormatError(
            f"{source}: datasets 'excite/force_3_n' {np.shape(ex['force_3_n'])} and "
            f"'excite/accel_3_m_s2' {np.shape(ex['accel_3_m_s2'])} differ in shape")


def _shape(value) -> tuple:
    return tuple(value.shape) if isinstance(value, (np.ndarray, Unloaded)) else np.shape(value)


def _texts(ex: dict, key: str) -> list[str]:
    return [str(v) for v in np.atleast_1d(ex[key])]


def _check_excite_channels(tree: dict, source: str) -> None:
    """The channels layout: shapes agree, kinds and units are known, loops index channels."""
    from ..kinds import INPUT_KINDS, OUTPUT_KINDS, SENSOR

    _check_fs(tree, "excite/fs_hz", source)
    ex = tree["excite"]
    u, y = _shape(ex["input"]), _shape(ex["output"])
    if u[:3] != y[:3] or 0 in u[:3]:
        raise DataFormatError(f"{source}: datasets 'excite/input' {u} and 'excite/output' {y} "
                              "must share (n_configs, n_experiments, n_samples), none zero")
    q = _shape(ex["q_config_rad"])
    if len(q) != 2 or q[0] != u[0]:
        raise DataFormatError(f"{source}: dataset 'excite/q_config_rad' has shape {q}, "
                              f"expected ({u[0]}, n_q)")
    for side, n, kinds in (("input", u[3], INPUT_KINDS), ("output", y[3], OUTPUT_KINDS)):
        names, kind, unit = (_texts(ex, f"{side}_{k}") for k in ("names", "kinds", "units"))
        if not len(names) == len(kind) == len(unit) == n or n == 0:
            raise DataFormatError(f"{source}: 'excite/{side}' has {n} channels, "
                                  f"'{side}_names' / '_kinds' / '_units' {len(names)} / "
                                  f"{len(kind)} / {len(unit)}")
        if len(set(names)) != n or not all(names):
            raise DataFormatError(f"{source}: dataset 'excite/{side}_names' must hold distinct "
                                  "non-empty names")
        for nm, k, un in zip(names, kind, unit):
            if k not in kinds:
                raise DataFormatError(f"{source}: {side} {nm!r} has kind {k!r}, expected one "
                                      f"of {', '.join(kinds)}")
            if k != SENSOR and un != kinds[k]:
                raise DataFormatError(f"{source}: {side} {nm!r} ({k}) has unit {un!r}, "
                                      f"expected {kinds[k]!r}")
    loops = _texts(ex, "loop_names")
    li, lo = (np.atleast_1d(np.asarray(ex[k])) for k in ("loop_input", "loop_output"))
    if not loops or len(set(loops)) != len(loops) or li.shape != (len(loops),) \
            or lo.shape != (len(loops),):
        raise DataFormatError(f"{source}: 'excite/loop_names', 'loop_input', 'loop_output' "
                              "must be one entry per loop, at least one, names distinct")
    if np.any(li < 0) or np.any(li >= u[3]) or np.any(lo < 0) or np.any(lo >= y[3]):
        raise DataFormatError(f"{source}: 'excite/loop_input' / 'loop_output' index beyond "
                              f"the {u[3]} inputs / {y[3]} outputs")
    period = int(np.asarray(ex["period_samples"]))
    if period < 0 or period == 1 or (period and u[2] % period):
        raise DataFormatError(f"{source}: dataset 'excite/period_samples' = {period} does not "
                              f"divide the {u[2]} samples (0: not periodic)")


def _check_frf(tree: dict, source: str) -> None:
    H = _get(tree, "frf/H")
    f = _get(tree, "frf/freq_hz")
    if H.shape[-1] != f.shape[0]:
        raise DataFormatError(f"{source}: dataset 'frf/H' has {H.shape[-1]} lines, 'frf/freq_hz' {f.shape[0]}")
    if _get(tree, "frf/coherence").shape != H.shape:
        raise DataFormatError(f"{source}: dataset 'frf/coherence' shape differs from 'frf/H' {H.shape}")
    q = _get(tree, "q_config_rad")
    if "inputs" in tree:
        _check_channels(tree, H.shape, q.shape, source)
    elif q.shape[1:] != (3,) or H.shape[0] != q.shape[0] or H.shape[2] != 3:
        raise DataFormatError(
            f"{source}: dataset 'frf/H' has shape {H.shape}, expected ({q.shape[0]}, n_axes, 3, "
            f"n_lines) for 'q_config_rad' {q.shape}")


def _check_channels(tree: dict, h_shape: tuple, q_shape: tuple, source: str) -> None:
    """The channel datasets of an identification agree with ``frf/H`` and the loops."""
    n_in, n_out = len(np.atleast_1d(tree["inputs"])), len(np.atleast_1d(tree.get("outputs", [])))
    if len(q_shape) != 2 or h_shape[:3] != (q_shape[0], n_in, n_out):
        raise DataFormatError(
            f"{source}: dataset 'frf/H' has shape {h_shape}, expected ({q_shape[0]}, {n_in}, "
            f"{n_out}, n_lines) for 'q_config_rad' {q_shape}, {n_in} inputs, {n_out} outputs")
    for key, n in (("input_units", n_in), ("input_kinds", n_in), ("output_units", n_out),
                   ("output_kinds", n_out)):
        if key not in tree or len(np.atleast_1d(tree[key])) != n:
            raise DataFormatError(f"{source}: dataset '{key}' must list {n} entries")
    n_loop = len(_axes(tree))
    for key, n in (("loop_input", n_in), ("loop_output", n_out)):
        idx = np.atleast_1d(tree[key]) if key in tree else np.zeros(0)
        if idx.shape != (n_loop,) or idx.dtype.kind not in "iu" or np.any((idx < 0) | (idx >= n)):
            raise DataFormatError(f"{source}: dataset '{key}' must hold one index in "
                                  f"0..{n - 1} per loop ({n_loop})")


def _check_tf(tree: dict, key: str, source: str) -> None:
    """``key/num``, ``key/den``: a proper transfer function with a nonzero denominator."""
    num, den = _get(tree, f"{key}/num"), _get(tree, f"{key}/den")
    rows_n, rows_d = np.atleast_2d(num), np.atleast_2d(den)
    if rows_n.shape[0] != rows_d.shape[0]:
        raise DataFormatError(f"{source}: datasets '{key}/num' and '{key}/den' differ in rows")
    for n, d in zip(rows_n, rows_d):
        nz_d, nz_n = np.flatnonzero(d), np.flatnonzero(n)
        if not nz_d.size:
            raise DataFormatError(f"{source}: dataset '{key}/den' is zero")
        if nz_n.size and d.size - nz_d[0] < n.size - nz_n[0]:
            raise DataFormatError(f"{source}: '{key}' is not proper (numerator degree above "
                                  "denominator degree)")


def _axes(tree: dict) -> list[str]:
    return [str(a) for a in np.atleast_1d(tree["axes"])]


def _check_identify(tree: dict, source: str) -> None:
    _check_fs(tree, "fs_hz", source)
    _check_frf(tree, source)
    n_cfg = _get(tree, "q_config_rad").shape[0]
    for axis in _axes(tree):
        for part in ("nominal", "uncertainty", "fit"):
            _check_tf(tree, f"{part}/{axis}", source)
        if _get(tree, f"fit/{axis}/num").shape[0] != n_cfg:
            raise DataFormatError(f"{source}: dataset 'fit/{axis}/num' must have one row per "
                                  f"configuration ({n_cfg})")


def _check_synth(tree: dict, source: str) -> None:
    _check_fs(tree, "fs_hz", source)
    for axis in _axes(tree):
        for part in ("nominal", "uncertainty"):
            _check_tf(tree, f"plant/{axis}/{part}", source)
        for form in ("discrete", "implemented"):
            key = f"controller/{axis}/{form}"
            A, B, C, D = (_get(tree, f"{key}/{m}") for m in "ABCD")
            n = A.shape[0]
            if A.shape != (n, n) or B.shape != (n, 1) or C.shape != (1, n) or D.shape != (1, 1):
                raise DataFormatError(
                    f"{source}: '{key}' has A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}; "
                    "expected a single-input single-output state-space model")


def _each(group: str, names, kind: str = "f", ndim: int | None = None) -> tuple[Field, ...]:
    """One :class:`Field` ``group/name`` per name."""
    return tuple(Field(f"{group}/{n}", kind, ndim) for n in names)


def _tf(group: str) -> tuple[Field, ...]:
    """A SISO transfer function ``group/num``, ``group/den`` (descending powers)."""
    return _each(group, ("num", "den"), "f", 1)


def _ss(group: str) -> tuple[Field, ...]:
    """A state-space model ``group/A`` ... ``group/D``."""
    return _each(group, "ABCD", "f", 2)


#: the root datasets of a stage result: its sampling frequency and the axes of its ``{axis}`` paths
_RATE_AND_AXES = (Field("fs_hz", "f", 0), Field("axes", "str"))

#: the excitation dataset in the channels layout (``/excite`` attribute ``layout = "channels"``)
EXCITE_CHANNELS = Schema(
    fields=(
        Field("excite/fs_hz", "f", 0),
        Field("excite/q_config_rad", "f", 2),
        *_each("excite", ("input", "output"), "f", 4),
        *_each("excite", ("input_names", "input_kinds", "input_units", "output_names",
                          "output_kinds", "output_units", "loop_names"), "str"),
        *_each("excite", ("loop_input", "loop_output"), "iu", 1),
        Field("excite/period_samples", "iu", 0),
    ),
    check=_check_excite_channels,
)

SCHEMAS: dict[str, Schema] = {
    "excite": Schema(
        fields=(
            Field("excite/fs_hz", "f", 0),
            Field("excite/axes", "str"),
            Field("excite/q_config_rad", "f", 2),
            *_each("excite", ("force_3_n", "accel_3_m_s2"), "f", 4),
        ),
        axes_key="excite/axes",
        check=_check_excite,
    ),
    "identify": Schema(
        fields=(
            *_RATE_AND_AXES,
            Field("q_config_rad", "f", 2),
            *_each("filter", ("b", "a"), "f", 1),
            Field("filter/sos", "f", 2),
            Field("frf/freq_hz", "f", 1),
            Field("frf/H", "c", 4),
            Field("frf/coherence", "f", 4),
            *_each("fit/{axis}", ("num", "den", "modal_freq_hz", "modal_zeta"), "f", 2),
            *_tf("nominal/{axis}"),
            *_tf("uncertainty/{axis}"),
        ),
        axes_key="axes",
        check=_check_identify,
        loops_key="inputs",
    ),
    "synth": Schema(
        fields=(
            *_RATE_AND_AXES,
            *_ss("controller/{axis}/discrete"),
            *_ss("controller/{axis}/implemented"),
            Field("controller/{axis}/gamma", "f", 0),
            *_each("filter", ("b", "a"), "f", 1),
            *_tf("plant/{axis}/nominal"),
            *_tf("plant/{axis}/uncertainty"),
        ),
        axes_key="axes",
        check=_check_synth,
        loops_key="loop_units",
    ),
    "validate": Schema(
        fields=(
            Field("summary_json", "str"),
        ),
    ),
}


def schema_of(stage: str, tree: dict) -> Schema:
    """The schema ``tree`` of ``stage`` follows: :data:`EXCITE_CHANNELS` for an excitation
    dataset whose ``/excite`` group says ``layout = "channels"``, else ``SCHEMAS[stage]``."""
    if stage == "excite":
        group = tree.get("excite")
        attrs = group.get("@attrs", {}) if isinstance(group, dict) else {}
        if attrs.get("layout") == "channels":
            return EXCITE_CHANNELS
    return SCHEMAS[stage]
