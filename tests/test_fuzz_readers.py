"""Fuzzing the stage readers: malformed and truncated inputs give RrrvibError, nothing else.

Small valid artifacts of every stage are written with ``write_artifact`` and then corrupted by
hypothesis: HDF5-level edits (delete a dataset, group or attribute; change a dtype or a shape;
put NaN/Inf in a signal; turn a dataset into a group) followed by byte-level damage (truncate,
flip bytes, overwrite a block, append junk). The importer gets the same treatment on its
manifest and record files. Every reader must either accept the file or raise an
:class:`~rrrvib.errors.RrrvibError`; each runs at least ``MIN_EXAMPLES`` generated files.
"""

from __future__ import annotations

import datetime

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rrrvib.errors import RrrvibError
from rrrvib.excite.stage import run_import
from rrrvib.io import excite_file
from rrrvib.io.excite_file import read_excite
from rrrvib.io.synth_file import read_synth
from rrrvib.io.validate_file import read_validation
from rrrvib.io.artifact import read_artifact, write_artifact

MIN_EXAMPLES = 200
N_EXAMPLES = 220
FUZZ = settings(max_examples=N_EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))

#: per reader: (generated files, rejected with RrrvibError) - printed by the last test
COUNTS: dict[str, list[int]] = {}


# --- small valid artifacts ------------------------------------------------------------------

def _tf_rows(rng, n_rows, order):
    den = np.array([np.real(np.poly(-rng.uniform(1, 50, order))) for _ in range(n_rows)])
    num = rng.normal(size=(n_rows, order))
    return num, den


def excite_tree(rng):
    shape = (2, 1, 64, 3)
    return excite_file.excite_tree({"fs_hz": 1000.0, "axes": ["y"], "q_config_rad": rng.normal(size=(2, 3)),
                         "force_3_n": rng.normal(size=shape), "accel_3_m_s2": rng.normal(size=shape),
                         "encoder_rad": rng.normal(size=shape), "counts_per_rev": 4096}, "fuzz")


def _frf(rng, nf=16):
    H = rng.normal(size=(2, 1, 3, nf)) + 1j * rng.normal(size=(2, 1, 3, nf))
    return {"@attrs": {"units": "(m/s^2)/N"}, "freq_hz": np.linspace(10, 100, nf), "H": H,
            "coherence": rng.uniform(0, 1, size=H.shape)}


def identify_tree(rng):
    num, den = _tf_rows(rng, 2, 4)
    n1, d1 = _tf_rows(rng, 1, 2)
    return {"fs_hz": np.float64(1000.0), "axes": np.array(["y"]), "q_config_rad": rng.normal(size=(2, 3)),
            "filter": {"@attrs": {"order": 2}, "b": rng.normal(size=3), "a": np.array([1.0, -0.5, 0.1]),
                       "sos": rng.normal(size=(1, 6))},
            "frf": _frf(rng),
            "fit": {"y": {"num": num, "den": den, "modal_freq_hz": rng.uniform(20, 200, (2, 2)),
                          "modal_zeta": rng.uniform(0, 0.1, (2, 2))}},
            "nominal": {"y": {"num": num[0], "den": den[0]}},
            "uncertainty": {"y": {"num": n1[0], "den": d1[0]}}}


def _ss(rng, n=2):
    return {"@attrs": {"dt": 1e-3}, "A": 0.5 * np.eye(n), "B": rng.normal(size=(n, 1)),
            "C": rng.normal(size=(1, n)), "D": np.zeros((1, 1))}


def synth_tree(rng):
    num, den = _tf_rows(rng, 1, 4)
    n1, d1 = _tf_rows(rng, 1, 2)
    verified = {"verified": True, "verification_json": json.dumps({"loop_stable": True})}
    return {"fs_hz": np.float64(1000.0), "axes": np.array(["y"]),
            "filter": {"b": rng.normal(size=3), "a": np.array([1.0, -0.5, 0.1])},
            "controller": {"y": {"@attrs": verified, "discrete": _ss(rng), "implemented": _ss(rng, 3),
                                 "gamma": np.float64(1.2)}},
            "plant": {"y": {"nominal": {"num": num[0], "den": den[0]},
                            "uncertainty": {"num": n1[0], "den": d1[0]}}}}


def validate_tree_(rng):
    return {"summary_json": json.dumps({"passed": True}), "arrays": {"x": rng.normal(size=20)}}


BUILDERS = {"excite": excite_tree, "identify": identify_tree, "synth": synth_tree,
            "validate": validate_tree_}

#: One reader per stage artifact. ``read_excite`` is ``read_artifact(path, "excite")``, and
#: ``read_synth`` runs ``read_artifact(path, "synth")`` before the design's own checks (the
#: verification record, the state-space models).
READERS = {
    "read_excite": ("excite", read_excite),
    "read_artifact(identify)": ("identify", lambda p: read_artifact(p, "identify")),
    "read_synth (read_artifact(synth) + design)": ("synth", read_synth),
    "read_validation": ("validate", read_validation),
}


class _FixedClock:
    """Stands in for ``datetime`` in rrrvib.io.provenance: every valid file is byte-for-byte
    the same in every run, so the derandomized corruptions hit the same bytes each time."""

    timezone = datetime.timezone

    class datetime:
        @staticmethod
        def now(tz=None):
            return datetime.datetime(2026, 1, 1, tzinfo=tz)


@pytest.fixture(scope="module")
def valid_files(tmp_path_factory):
    from rrrvib.io import provenance

    d = tmp_path_factory.mktemp("valid")
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(provenance, "_dt", _FixedClock)
        for stage, build in BUILDERS.items():
            p = d / f"{stage}.h5"
            write_artifact(p, stage, build(np.random.default_rng(1)), config_text="seed = 1\n",
                           seed=1)
            out[stage] = p.read_bytes()
    return out


# --- corruptions ----------------------------------------------------------------------------

def _paths(fh):
    names = []
    fh.visit(names.append)
    return sorted(names)


def _replacement(kind: str, old, rng):
    arr = np.asarray(old) if not isinstance(old, h5py.Group) else np.zeros(3)
    if kind == "int":
        return np.ones(arr.shape, dtype=np.int16)
    if kind == "text":
        return "not a number"
    if kind == "complex":
        return arr.astype(complex) * 1j if arr.dtype.kind in "fc" else np.ones(3, complex)
    if kind == "bool":
        return np.zeros(arr.shape, dtype=bool)
    if kind == "scalar":
        return np.float64(rng.normal())
    if kind == "empty":
        return np.zeros((0,) * max(arr.ndim, 1))
    if kind == "flatten":
        return np.ravel(arr)
    if kind == "extra_dim":
        return arr[..., None] if arr.dtype.kind != "O" else np.zeros((2, 2, 2))
    if kind == "drop_rows":
        return arr[: max(arr.shape[0] - 1, 0)] if arr.ndim else np.zeros(2)
    return np.float32(1.0)


H5_OPS = st.one_of(
    st.tuples(st.just("delete"), st.integers(0, 10**6)),
    st.tuples(st.just("delete_attr"), st.integers(0, 10**6), st.integers(0, 10**6)),
    st.tuples(st.just("replace"), st.integers(0, 10**6),
              st.sampled_from(["int", "text", "complex", "bool", "scalar", "empty", "flatten",
                               "extra_dim", "drop_rows", "float32"])),
    st.tuples(st.just("nonfinite"), st.integers(0, 10**6), st.integers(0, 10**6),
              st.sampled_from([np.nan, np.inf, -np.inf])),
    st.tuples(st.just("to_group"), st.integers(0, 10**6)),
    st.tuples(st.just("set_attr"), st.integers(0, 10**6),
              st.sampled_from(["stage", "format_version", "config_toml", "inputs_sha256", "verified",
                               "verification_json", "seed"]),
              st.sampled_from([0, 2, -1, "", "synth", "excite", "[1, 2]", '{"a": 3}',
                               "seed = [", "x = 1\n[robots]\n", 1.5, True])),
)

BYTE_OPS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)),
                                        min_size=1, max_size=8)),
    st.tuples(st.just("block"), st.floats(0.0, 1.0), st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("append"), st.binary(min_size=1, max_size=256)),
)

CORRUPTION = st.tuples(st.lists(H5_OPS, max_size=3), st.lists(BYTE_OPS, max_size=2)).filter(
    lambda c: c[0] or c[1])


def _apply_h5(path: Path, ops, rng):
    with h5py.File(path, "a") as fh:
        for op in ops:
            names = _paths(fh)
            if not names:
                return
            name = names[op[1] % len(names)]
            if op[0] == "delete":
                del fh[name]
            elif op[0] == "delete_attr":
                holders = [fh] + [fh[n] for n in names]
                obj = holders[op[1] % len(holders)]
                keys = sorted(obj.attrs)
                if keys:
                    del obj.attrs[keys[op[2] % len(keys)]]
            elif op[0] == "replace":
                new = _replacement(op[2], fh[name][()] if isinstance(fh[name], h5py.Dataset) else fh[name], rng)
                del fh[name]
                fh[name] = new
            elif op[0] == "nonfinite":
                ds = fh[name]
                if isinstance(ds, h5py.Dataset) and ds.dtype.kind in "fc" and ds.size:
                    a = ds[()]
                    a.flat[op[2] % a.size] = op[3]
                    ds[...] = a
            elif op[0] == "to_group":
                del fh[name]
                fh.create_group(name)
            elif op[0] == "set_attr":
                holders = [fh] + [fh[n] for n in names]
                holders[op[1] % len(holders)].attrs[op[2]] = op[3]


def _apply_bytes(path: Path, ops):
    data = bytearray(path.read_bytes())
    for op in ops:
        if op[0] == "truncate":
            data = data[: int(op[1] * len(data))]
        elif op[0] == "flip" and data:
            for pos, mask in op[1]:
                i = min(int(pos * len(data)), len(data) - 1)
                data[i] ^= mask
        elif op[0] == "block" and data:
            i = min(int(op[1] * len(data)), len(data) - 1)
            data[i:i + len(op[2])] = op[2]
        elif op[0] == "append":
            data += op[1]
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("name", list(READERS))
def test_reader_accepts_the_valid_file(valid_files, tmp_path, name):
    stage, reader = READERS[name]
    p = tmp_path / "ok.h5"
    p.write_bytes(valid_files[stage])
    reader(p)


@pytest.mark.parametrize("name", list(READERS))
def test_fuzz_artifact_reader(valid_files, tmp_path, name):
    stage, reader = READERS[name]
    path = tmp_path / "fuzz.h5"
    count = COUNTS.setdefault(name, [0, 0])
    rng = np.random.default_rng(0)

    @FUZZ
    @given(CORRUPTION)
    def one(corruption):
        h5_ops, byte_ops = corruption
        path.write_bytes(valid_files[stage])
        _apply_h5(path, h5_ops, rng)
        _apply_bytes(path, byte_ops)
        count[0] += 1
        try:
            reader(path)
        except RrrvibError as exc:
            msg = str(exc)
            assert msg and "\n" not in msg.strip(), msg
            count[1] += 1

    one()
    assert count[0] >= MIN_EXAMPLES
    assert count[1] > count[0] // 4      # the corruptions do reach the checks


# --- the importer ---------------------------------------------------------------------------

N_IMPORT = 400


def _columns(rng, n, axis):
    cols = {"t": np.arange(n) / 1000.0, f"force_{axis}": rng.normal(size=n)}
    for c in ("accel_x", "accel_y", "accel_z", "q1", "q2", "q3"):
        cols[c] = rng.normal(size=n)
    return cols


COLUMN_OPS = st.one_of(
    st.tuples(st.just("drop"), st.integers(0, 10**6)),
    st.tuples(st.just("shorten"), st.integers(0, 10**6), st.integers(1, N_IMPORT)),
    st.tuples(st.just("nonfinite"), st.integers(0, 10**6), st.integers(0, N_IMPORT - 1),
              st.sampled_from([np.nan, np.inf])),
    st.tuples(st.just("dtype"), st.integers(0, 10**6), st.sampled_from(["complex", "text", "2d", "scalar", "int"])),
    st.tuples(st.just("constant"), st.integers(0, 10**6)),
    st.tuples(st.just("rate"), st.floats(0.5, 2.0)),
    st.tuples(st.just("jitter"), st.integers(1, N_IMPORT - 1)),
)

MANIFEST_OPS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
    st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(1, 127)),
    st.tuples(st.just("line"), st.sampled_from([
        'fs_hz = 0', 'fs_hz = -5.0', 'fs_hz = inf', 'fs_hz = "fast"', 'fs_hz = 2000.0',
        'record = 3', '[[record]]', '[[record]]\nfile = "r0.csv"\naxis = "y"\nq_rad = [0.0, 0.6, -1.2]',
        'q_rad = [1, 2]', 'axis = "q"', 'file = 3', 'columns = ["t"]', 'q_rad = [nan, 0, 0]'])),
)

FORMATS = st.sampled_from(["csv", "npz", "mat", "npy"])

IMPORT_CASE = st.tuples(st.lists(FORMATS, min_size=1, max_size=3),
                        st.lists(st.tuples(st.integers(0, 2), COLUMN_OPS), max_size=3),
                        st.lists(st.tuples(st.integers(0, 2), BYTE_OPS), max_size=1),
                        st.lists(MANIFEST_OPS, max_size=2))


def _write_record(path: Path, cols: dict, fmt: str):
    if fmt == "csv":
        names = list(cols)
        with open(path, "w") as fh:
            fh.write(",".join(names) + "\n")
            n = max(np.size(v) for v in cols.values())
            for i in range(n):
                fh.write(",".join(str(np.ravel(cols[c])[i]) if i < np.size(cols[c]) else ""
                                  for c in names) + "\n")
    elif fmt == "npz":
        np.savez(path, **cols)
    elif fmt == "mat":
        scipy.io.savemat(path, cols)
    else:
        n = min(np.size(v) for v in cols.values())
        try:
            arr = np.column_stack([np.ravel(v)[:n] for v in cols.values()])
        except (ValueError, TypeError):
            arr = np.zeros(n)
        np.save(path, arr)


def _corrupt_columns(cols: dict, op):
    names = sorted(cols)
    if not names:
        return
    name = names[op[1] % len(names)] if op[0] not in ("rate",) else "t"
    if op[0] == "drop":
        cols.pop(name)
    elif op[0] == "shorten":
        cols[name] = np.ravel(cols[name])[: op[2]]
    elif op[0] == "nonfinite":
        a = np.array(cols[name], dtype=float).ravel()
        if a.size:
            a[op[2] % a.size] = op[3]
        cols[name] = a
    elif op[0] == "dtype":
        a = np.asarray(cols[name])
        cols[name] = {"complex": lambda: a * (1 + 1j), "text": lambda: a.astype(str),
                      "2d": lambda: np.stack([a, a], axis=-1), "scalar": lambda: np.float64(1.0),
                      "int": lambda: a.astype(np.int64)}[op[2]]()
    elif op[0] == "constant":
        cols[name] = np.full(np.shape(cols[name]), 3.0)
    elif op[0] == "rate" and "t" in cols:
        cols["t"] = np.asarray(cols["t"], dtype=float) * op[1]
    elif op[0] == "jitter" and "t" in cols:
        t = np.array(cols["t"], dtype=float).ravel()
        if t.size > op[1]:
            t[op[1]:] += 0.3e-3
        cols["t"] = t


def test_fuzz_importer(tmp_path):
    count = COUNTS.setdefault("import (manifest + records -> excite.h5)", [0, 0])
    rng_seed = iter(range(10**9))

    @FUZZ
    @given(IMPORT_CASE)
    def one(case):
        formats, col_ops, byte_ops, man_ops = case
        d = tmp_path / f"case{next(rng_seed)}"
        d.mkdir()
        rng = np.random.default_rng(0)
        lines = ["fs_hz = 1000.0"]
        all_cols = []
        for i, fmt in enumerate(formats):
            cols = _columns(rng, N_IMPORT, "y")
            all_cols.append(cols)
            for target, op in col_ops:
                if target == i:
                    _corrupt_columns(cols, op)
            name = f"r{i}.{fmt}"
            _write_record(d / name, cols, fmt)
            lines += ["[[record]]", f'file = "{name}"', 'axis = "y"', f"q_rad = [0.0, 0.6, {-1.2 + 0.1 * i}]"]
            if fmt == "npy":
                lines.append("columns = " + json.dumps(list(cols)))
        for target, op in byte_ops:
            files = sorted(d.iterdir())
            _apply_bytes(files[target % len(files)], [op])
        text = "\n".join(lines) + "\n"
        for op in man_ops:
            if op[0] == "truncate":
                text = text[: int(op[1] * len(text))]
            elif op[0] == "flip":
                if text:
                    i = min(int(op[1] * len(text)), len(text) - 1)
                    text = text[:i] + chr(ord(text[i]) ^ op[2]) + text[i + 1:]
            else:
                text += op[1] + "\n"
        manifest = d / "manifest.toml"
        manifest.write_text(text, encoding="utf-8", errors="surrogateescape")
        out = d / "excite.h5"
        count[0] += 1
        try:
            run_import(manifest, "", 0, out, force=True)
        except RrrvibError as exc:
            assert str(exc) and "\n" not in str(exc).strip(), str(exc)
            assert not out.exists()
            count[1] += 1
        else:
            art = read_excite(out)
            assert np.all(np.isfinite(art.get("excite/accel_3_m_s2")))
        assert not [p for p in os.listdir(d) if p.endswith(".tmp")]

    one()
    assert count[0] >= MIN_EXAMPLES
    assert count[1] > count[0] // 4


def test_fuzz_counts_reported(capsys):
    """Print the number of generated files per reader (docs/errors.md quotes them)."""
    with capsys.disabled():
        for name, (n, rejected) in COUNTS.items():
            print(f"\nfuzz {name}: {n} files, {rejected} rejected with RrrvibError, "
                  f"{n - rejected} accepted")
    assert all(n >= MIN_EXAMPLES for n, _ in COUNTS.values()) or not COUNTS
