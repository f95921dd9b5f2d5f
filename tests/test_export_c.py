"""``rrrvib export``: the generated C compiled with the system's compiler and run on its test
vectors against scipy, the CSV tables against the models they tabulate, bad input.

The synth file is conftest's ``analytic_synth``: the synth stage on an identification built
from the analytic test plant.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess

import control as ct
import numpy as np
import pytest
import scipy.signal as sps
from click.testing import CliRunner

from rrrvib.cli import main
from rrrvib.deploy.codegen_c import BASENAME, F32_REL_BOUND, F64_REL_BOUND, vectors_name
from rrrvib.deploy.source import read_synth, stored_compensator
from rrrvib.deploy.test_vectors import read_vectors_csv, relative_error
from plants import tip_plant

CC = shutil.which("cc") or shutil.which("gcc")


@pytest.fixture(scope="module")
def synth_file(analytic_synth):
    return analytic_synth


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def c_dir(synth_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("c") / "deploy"
    r = invoke("export", synth_file, "--c", out)
    assert r.exit_code == 0, r.output
    assert "axis y: F " in r.output and "float32 " in r.output  # the summary line
    return out


def _design(synth_file):
    """The stored compensator, bandpass and implemented compensator of axis y."""
    art = read_synth(synth_file)
    dt = 1.0 / float(art.get("fs_hz"))
    k = art.get("controller/y/implemented")
    C_d = stored_compensator(art, "y")
    K = ct.ss(k["A"], k["B"], k["C"], k["D"], dt)
    F_ba = (np.asarray(art.get("filter/b"), float), np.asarray(art.get("filter/a"), float))
    return C_d, F_ba, K, dt


def test_files_and_header_conventions(c_dir):
    names = sorted(p.name for p in c_dir.iterdir())
    assert names == sorted([f"{BASENAME}.c", f"{BASENAME}.h", f"{BASENAME}_test.c",
                            vectors_name("y")])
    head = (c_dir / f"{BASENAME}.h").read_text()
    for text in ("[m/s^2]", "[N]", "u_k  = K_impl y = -C(F(y))_k", "#define RRRVIB_FS_HZ 1.0e+03",
                 "rrrvib_comp_y_step_f32", "rrrvib_comp_y_reset_f64", "rrrvib_comp_y_init_f64"):
        assert text in head
    src = (c_dir / f"{BASENAME}.c").read_text()
    assert "#include <" not in src  # dependency-free: no libc header, no libm


@pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")
def test_c_matches_scipy_on_the_test_vectors(synth_file, c_dir, tmp_path):
    exe = tmp_path / "harness"
    subprocess.run([CC, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-o",
                    str(exe), str(c_dir / f"{BASENAME}_test.c"), str(c_dir / f"{BASENAME}.c"),
                    "-lm"], check=True, capture_output=True, text=True)
    vectors = c_dir / vectors_name("y")
    run = subprocess.run([str(exe), "y", str(vectors), "--dump"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    out = np.loadtxt(run.stdout.splitlines(), delimiter=",")
    u64, u32 = out[:, 0], out[:, 1]
    y, u_csv = read_vectors_csv(vectors)
    assert y.size == 15000 and u64.size == y.size
    # independent oracle: scipy's sosfilt of the stored bandpass (b, a), then scipy's dlsim
    # of the stored compensator C; u = -C F y
    C_d, F_ba, K, dt = _design(synth_file)
    v = sps.sosfilt(sps.tf2sos(*F_ba), y)
    _, u_ref, _ = sps.dlsim((np.asarray(C_d.A), np.asarray(C_d.B), np.asarray(C_d.C),
                          np.asarray(C_d.D), dt), v)
    u_ref = -u_ref.ravel()
    assert np.sqrt(np.mean(u_ref ** 2)) > 1e-3  # the compensator acts on these vectors
    assert relative_error(u_csv, u_ref) < 1e-11  # the vectors are the loop's K_impl
    err64, err32 = relative_error(u64, u_ref), relative_error(u32, u_ref)
    assert err64 < 1e-11
    assert err32 < F32_REL_BOUND
    assert relative_error(u64, u_csv) < F64_REL_BOUND
    # float32 really is single precision: its error is far above float64's
    assert err32 > 1e3 * err64
    print(f"C export: float64 max error {err64:.2e}, float32 {err32:.2e} of the output rms "
          f"(bound {F32_REL_BOUND:g})")


@pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")
def test_c_float32_bound_on_a_long_input(synth_file, c_dir, tmp_path):
    """The float32 worst case over 60 s of noise, steps of both signs and sines across the
    band, against the float64 recursion of K_impl (written by this test as a vector file)."""
    from rrrvib.deploy.test_vectors import vectors_csv
    from rrrvib.deploy.realization import ss_recursion

    C_d, F_ba, K, dt = _design(synth_file)
    rng = np.random.default_rng(3)
    n = 20000
    t = np.arange(n) * dt
    y = np.concatenate([5.0 * rng.standard_normal(n),
                        np.repeat(rng.choice([-2.0, 2.0], n // 500), 500),
                        sum(np.sin(2 * np.pi * f * t + f) for f in (12.0, 28.0, 45.0, 180.0))])
    u_ref = ss_recursion(K.A, K.B, K.C, K.D, y)
    vec = tmp_path / "long.csv"
    vec.write_text(vectors_csv(y, u_ref, "accel_3y_m_s2", "f3_y_n"))
    exe = tmp_path / "harness"
    subprocess.run([CC, "-std=c99", "-O2", "-o", str(exe), str(c_dir / f"{BASENAME}_test.c"),
                    str(c_dir / f"{BASENAME}.c"), "-lm"], check=True)
    run = subprocess.run([str(exe), "y", str(vec), "--dump"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    out = np.loadtxt(run.stdout.splitlines(), delimiter=",")
    err32 = relative_error(out[:, 1], u_ref)
    assert relative_error(out[:, 0], u_ref) < 1e-11
    assert err32 < F32_REL_BOUND
    print(f"C export, 60 s input: float32 max error {err32:.2e} of the output rms")


@pytest.mark.skipif(CC is None, reason="no C compiler (cc or gcc) on PATH")
def test_harness_fails_on_wrong_vectors(c_dir, tmp_path):
    exe = tmp_path / "harness"
    subprocess.run([CC, "-std=c99", "-O2", "-o", str(exe), str(c_dir / f"{BASENAME}_test.c"),
                    str(c_dir / f"{BASENAME}.c"), "-lm"], check=True)
    y, u = read_vectors_csv(c_dir / vectors_name("y"))
    bad = tmp_path / "bad.csv"
    from rrrvib.deploy.test_vectors import vectors_csv
    bad.write_text(vectors_csv(y, 1.001 * u, "accel_3y_m_s2", "f3_y_n"))
    assert subprocess.run([str(exe), "y", str(bad)], capture_output=True).returncode == 1
    assert subprocess.run([str(exe), "x", str(bad)], capture_output=True).returncode == 2


def _close_db(column_db, h):
    """A magnitude column [dB] equals ``|h|`` to 1e-7 of its peak (near zeros the dB values
    of two evaluations differ by more)."""
    np.testing.assert_allclose(10 ** (column_db / 20), np.abs(h), rtol=1e-6,
                               atol=1e-7 * np.max(np.abs(h)))


def test_csv_tables_match_the_models(synth_file, tmp_path):
    out = tmp_path / "tables"
    r = invoke("export", synth_file, "--csv", out)
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in out.iterdir()) == ["configurations.csv", "frf_config_00.csv",
                                                     "frf_config_01.csv", "models_y.csv"]
    # measured FRF, configuration 1, force y -> channel y
    import csv

    with open(out / "frf_config_01.csv") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.asarray(rows[1:], float)
    assert header[0] == "freq [Hz]"
    i = header.index("|H fy->ay| [dB re 1 (m/s^2)/N]")
    f = data[:, 0]
    h = np.asarray(tip_plant()(2j * np.pi * f)).reshape(-1)
    np.testing.assert_allclose(data[:, i], 20 * np.log10(np.abs(h)), atol=1e-4)
    np.testing.assert_allclose(data[:, i + 1], np.degrees(np.angle(h)), atol=1e-3)
    assert header[i + 2] == "coherence fy->ay [1]" and np.all(data[:, i + 2] == 0.99)
    with open(out / "models_y.csv") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.asarray(rows[1:], float)
    f = data[:, 0]
    C_d, F_ba, K, dt = _design(synth_file)
    # C and F from their own definitions: scipy's freqz of (b, a) and python-control's C(z)
    _, hF = sps.freqz(*F_ba, worN=f, fs=1.0 / dt)
    _close_db(data[:, header.index("|F| [dB]")], hF)
    hC = np.asarray(C_d(np.exp(2j * np.pi * f * dt))).reshape(-1)
    _close_db(data[:, header.index("|C| [dB re 1 N/(m/s^2)]")], hC)
    # S = 1 / (1 + L), L = P C F on the ZOH plant: |S| at the mode is the synth stage's figure
    P_d = ct.c2d(tip_plant(), dt, "zoh")
    L = np.asarray(P_d(np.exp(2j * np.pi * f * dt))).reshape(-1) * hC * hF
    _close_db(data[:, header.index("|S| [dB]")], 1.0 / (1.0 + L))
    # the fits come from ident.h5 (still at its recorded path)
    assert "|fit_01| [dB re 1 (m/s^2)/N]" in header
    for name in ("G_nom", "W_m", "W_p", "W_u", "W_t", "L"):
        assert any(c.startswith(f"|{name}|") for c in header), name


def _hashes(root):
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs + files:
            p = os.path.join(dirpath, name)
            out[os.path.relpath(p, root)] = ("dir" if os.path.isdir(p) else
                                            hashlib.sha256(open(p, "rb").read()).hexdigest())
    return out


def test_bad_input_one_line_and_nothing_written(synth_file, tmp_path):
    ident = synth_file.with_name("ident.h5")
    out = tmp_path / "out"
    out.mkdir()
    (out / f"{BASENAME}.h").write_text("an earlier header\n")
    before = _hashes(tmp_path)
    cases = [
        (("export", ident, "--c", tmp_path / "new"), "is a 'identify' artifact, expected 'synth'"),
        (("export", synth_file, "--c", out), f"{BASENAME}.h: output exists (use --force"),
        (("export", synth_file, "--csv", tmp_path / "no" / "dir"), "does not exist"),
    ]
    for args, fragment in cases:
        r = invoke(*args)
        assert r.exit_code == 1, r.output
        lines = r.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("rrrvib export: error: "), r.output
        assert fragment in lines[0], lines[0]
        assert _hashes(tmp_path) == before
    r = invoke("export", tmp_path / "missing.h5", "--c", tmp_path / "new")
    assert r.exit_code == 2 and r.output.strip().endswith("missing.h5: file not found"), r.output
    assert _hashes(tmp_path) == before
    r = invoke("export", synth_file)
    assert r.exit_code == 2 and "give --c DIR, --csv DIR or both" in r.output
    # --force replaces the earlier file, and only the export's files are added
    r = invoke("export", synth_file, "--c", out, "--force")
    assert r.exit_code == 0, r.output
    assert "an earlier header" not in (out / f"{BASENAME}.h").read_text()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_interrupted_export_leaves_nothing(synth_file, tmp_path, monkeypatch):
    """A failure while the files are written leaves no directory and no temporary files."""
    import rrrvib.deploy.codegen_c as codegen
    import rrrvib.deploy.test_vectors as test_vectors

    def boom(*_a, **_k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(codegen, "harness_source", boom)  # after the header and source
    monkeypatch.setattr(test_vectors, "N_SEGMENT", 200)
    r = invoke("export", synth_file, "--c", tmp_path / "deploy")
    assert r.exit_code == 1 and "disk on fire" in r.output
    assert list(tmp_path.iterdir()) == []
    # into an existing directory, with --force: the earlier file stays as it was
    old = tmp_path / "old"
    old.mkdir()
    (old / f"{BASENAME}.h").write_text("an earlier header\n")
    r = invoke("export", synth_file, "--c", old, "--force")
    assert r.exit_code == 1 and "disk on fire" in r.output
    assert [p.name for p in old.iterdir()] == [f"{BASENAME}.h"]
    assert (old / f"{BASENAME}.h").read_text() == "an earlier header\n"
