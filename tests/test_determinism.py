"""Determinism: the same configuration and seed give bitwise-identical datasets, and the numbers
do not depend on how many threads BLAS (OpenBLAS) or numba use.

Each run is a fresh ``rrrvib`` process, since thread counts are fixed when the libraries load.
"""

from __future__ import annotations

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from conftest import excite_toml

CONFIG = excite_toml(11, 3.0, [-1.2, -0.6])

#: Root attributes that legitimately differ between runs.
VOLATILE = {"created_utc", "inputs_sha256"}


def _env(threads: int) -> dict:
    n = str(threads)
    return dict(os.environ, OPENBLAS_NUM_THREADS=n, OMP_NUM_THREADS=n, MKL_NUM_THREADS=n,
                NUMBA_NUM_THREADS=n)


def _cli(threads: int, *args):
    r = subprocess.run([sys.executable, "-m", "rrrvib.cli", *map(str, args)], env=_env(threads),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r


def _contents(path) -> tuple[dict, dict]:
    """``({dataset path: array}, {object path: attrs})`` of an HDF5 file."""
    data, attrs = {}, {}
    with h5py.File(path, "r") as fh:
        attrs["/"] = {k: v for k, v in fh.attrs.items() if k not in VOLATILE}

        def visit(name, obj):
            attrs[name] = dict(obj.attrs)
            if isinstance(obj, h5py.Dataset):
                data[name] = obj[()]

        fh.visititems(visit)
    return data, attrs


def _assert_bitwise(a_path, b_path):
    (da, aa), (db, ab) = _contents(a_path), _contents(b_path)
    assert sorted(da) == sorted(db)
    for key in da:
        a, b = np.asarray(da[key]), np.asarray(db[key])
        assert a.dtype == b.dtype and a.shape == b.shape, key
        if a.dtype.kind == "O":  # strings: their bytes are object pointers, compare values
            assert a.tolist() == b.tolist(), f"dataset {key} differs"
            continue
        assert a.tobytes() == b.tobytes(), f"dataset {key} differs"
    assert set(aa) == set(ab)
    for key in aa:
        assert sorted(aa[key]) == sorted(ab[key]), key
        for name in aa[key]:
            va, vb = np.asarray(aa[key][name]), np.asarray(ab[key][name])
            assert va.tobytes() == vb.tobytes() or (va == vb).all(), f"{key} attribute {name}"
    return da


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("determinism")
    cfg = d / "tiny.toml"
    cfg.write_text(CONFIG)
    out = {}
    for name, threads in (("a1", 1), ("b1", 1), ("c2", 2)):
        sub = d / name
        sub.mkdir()
        out[name] = sub / "excite.h5"
        _cli(threads, "excite", "-c", cfg, "-o", out[name])
    return out


def test_numba_sees_the_thread_count():
    code = "import numba; print(numba.get_num_threads())"
    for n in (1, 2):
        r = subprocess.run([sys.executable, "-c", code], env=_env(n), capture_output=True,
                           text=True, timeout=120)
        assert r.stdout.strip() == str(n), r.stderr


def test_excite_same_seed_bitwise_identical(runs):
    data = _assert_bitwise(runs["a1"], runs["b1"])
    # the comparison is not vacuous: both configurations recorded a non-trivial response
    accel = data["excite/accel_3_m_s2"]
    assert accel.shape == (2, 1, 3000, 3) and np.all(np.std(accel, axis=2) > 0)
    assert not np.array_equal(accel[0], accel[1])


def test_excite_independent_of_thread_count(runs):
    """Two experiments run in parallel under NUMBA_NUM_THREADS=2 (prange over runs), one after
    the other under 1: the datasets are bitwise equal."""
    _assert_bitwise(runs["a1"], runs["c2"])


IDENTIFY = """
import sys
from rrrvib.config import parse_config
from rrrvib.ident.stage import read_input, run_identify
art = read_input(sys.argv[1])
run_identify(art, parse_config(art.config_text), art.config_text, sys.argv[2], plots=False)
"""


def test_identify_independent_of_thread_count(runs, tmp_path):
    """FRFs, fits, nominal model and uncertainty weight of the identify stage under 1 and 2
    BLAS/numba threads: bitwise equal."""
    outs = {}
    for threads in (1, 2):
        outs[threads] = tmp_path / f"ident{threads}.h5"
        r = subprocess.run([sys.executable, "-c", IDENTIFY, str(runs["a1"]), str(outs[threads])],
                           env=_env(threads), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    data = _assert_bitwise(outs[1], outs[2])
    assert np.iscomplexobj(data["frf/H"]) and data["fit/y/den"].shape[0] == 2
    assert np.all(np.isfinite(data["nominal/y/den"])) and data["frf/H"].shape[:3] == (2, 1, 3)


def test_synth_independent_of_thread_count(runs, tmp_path):
    """The compensator designed by the CLI under 1 and 2 BLAS/numba threads: every dataset of
    synth.h5 bitwise equal (the CLI runs BLAS single-threaded whatever the caller asks)."""
    cfg = tmp_path / "tiny_synth.toml"
    cfg.write_text(CONFIG + '\n[synth]\nsolver = "riccati"\n')
    ident = tmp_path / "ident.h5"
    _cli(1, "identify", runs["a1"], "-o", ident)
    data = {}
    for threads in (1, 2):
        out = tmp_path / f"synth{threads}.h5"
        _cli(threads, "synth", ident, "-c", cfg, "-o", out, "--force")  # shared figures/
        data[threads] = _contents(out)[0]
    assert sorted(data[1]) == sorted(data[2])
    for key, a in data[1].items():
        a, b = np.asarray(a), np.asarray(data[2][key])
        if a.dtype.kind == "O":  # strings: their bytes are object pointers, compare values
            assert a.tolist() == b.tolist(), key
        else:
            assert a.tobytes() == b.tobytes(), key
    assert data[1]["controller/y/discrete/A"].shape[0] > 10
