"""The corpus of other machines: exact simulation, excitations, files and truth."""

import csv
import json

import h5py
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.io import loadmat
from scipy.signal import cont2discrete, dlsim

from rrrvib.testing.corpus import (
    CASES, FORMATS, SAMPLE_RATES_HZ, make_case, random_case, random_model, write_case)


def _full_ss(model):
    blocks = [model._mode_ss(k) for k in range(model.freq_hz.size)]
    return (sl.block_diag(*[b[0] for b in blocks]), np.vstack([b[1] for b in blocks]),
            np.hstack([b[2] for b in blocks]), sum(b[3] for b in blocks))


def test_models_span_the_specified_ranges():
    n_modes, f, z = [], [], []
    for seed in range(60):
        m = random_model(np.random.default_rng(seed))
        n_modes.append(m.freq_hz.size)
        f.extend(m.freq_hz)
        z.extend(m.zeta)
    assert min(n_modes) == 2 and max(n_modes) == 8
    assert 40.0 <= min(f) < 50.0 and 350.0 < max(f) <= 400.0
    assert 0.001 <= min(z) < 0.0012 and 0.009 < max(z) <= 0.01


def test_simulation_is_the_exact_zoh_state_space():
    m = random_model(np.random.default_rng(4), n_in=2, n_out=4,
                     output_kind=["acceleration", "velocity", "displacement", "sensor"])
    fs = 1024.0
    u = np.random.default_rng(5).standard_normal((700, 2))
    sysd = cont2discrete(_full_ss(m), 1.0 / fs, method="zoh")
    _, y_ref, _ = dlsim(sysd[:4] + (1.0 / fs,), u)
    y = m.simulate(u, fs)
    assert np.max(np.abs(y - y_ref)) < 1e-11 * np.max(np.abs(y_ref))
    # the discrete poles are exp(s / fs) of the continuous modes
    lam = np.linalg.eigvals(sysd[0])
    want = np.exp(np.concatenate([m.poles_rad_s, np.conj(m.poles_rad_s)]) / fs)
    assert np.max(np.min(np.abs(lam[:, None] - want[None, :]), axis=0)) < 1e-12


def test_frfs_against_the_state_space_and_the_zoh_alias_sum():
    m = random_model(np.random.default_rng(8), n_out=3,
                     output_kind=["acceleration", "velocity", "displacement"])
    f = np.linspace(30.0, 450.0, 50)
    a, b, c, d = _full_ss(m)
    s = 2j * np.pi * f
    h_ss = np.stack([c @ np.linalg.solve(sk * np.eye(a.shape[0]) - a, b) + d for sk in s])
    assert np.max(np.abs(m.frf(f) - h_ss) / np.abs(h_ss)) < 1e-10
    # ZOH sampling: H_d(w) = sum_m G(j(w + m ws)) (1 - exp(-j (w + m ws) T)) / (j (w + m ws) T)
    fs = 1000.0
    shifts = f[:, None] + fs * np.arange(-4000, 4001)[None, :]
    g = m.frf(shifts.ravel()).reshape(f.size, -1, 3, 1)[:, :, 1:, 0]  # velocity, displacement
    jw_t = 2j * np.pi * shifts / fs
    h_alias = np.sum(g * ((1 - np.exp(-jw_t)) / jw_t)[:, :, None], axis=1)
    h_zoh = m.frf_zoh(f, fs)[:, 1:, 0]
    assert np.max(np.abs(h_zoh - h_alias) / np.abs(h_zoh)) < 1e-4  # series truncated at 4000


def test_periodic_steady_state_matches_the_dft():
    m = random_model(np.random.default_rng(8), n_out=2, output_kind=["acceleration", "velocity"])
    case = make_case(9, model=m, fs_hz=1000.0, excitation="multisine", period=1000,
                     n_samples=3000)
    y = case.y_clean[0]
    assert np.max(np.abs(y[1000:] - y[:-1000])) < 1e-11 * np.max(np.abs(y))  # steady state
    uk = np.fft.rfft(case.u[0, :1000, 0])[case.lines]
    yk = np.fft.rfft(y[:1000], axis=0)[case.lines]
    _, h = case.frf_lines()
    assert np.max(np.abs(yk / uk[:, None] - h[:, :, 0]) / np.abs(h[:, :, 0])) < 1e-10


def test_excitations_have_their_lines():
    odd = make_case(1, excitation="odd_multisine", period=1024, n_samples=2048)
    u = odd.u[0, :, 0]
    assert np.allclose(u[512:1024], -u[:512], atol=1e-12)  # anti-periodic over half a period
    spec = np.abs(np.fft.rfft(u[:1024]))
    assert np.all(odd.lines % 2 == 1)
    assert np.max(np.delete(spec, odd.lines)) < 1e-10 * spec.max()
    assert odd.lines[0] * 1000.0 / 1024 >= 20.0 and odd.lines[-1] * 1000.0 / 1024 <= 450.0
    had = make_case(2, excitation="multisine", n_in=2, n_out=3, period=512, n_samples=1024)
    assert had.u.shape == (2, 1024, 2) and had.mimo_design == "hadamard"
    assert np.allclose(had.u[1, :, 0], had.u[0, :, 0]) and np.allclose(had.u[1, :, 1], -had.u[0, :, 1])
    zip_ = make_case(2, excitation="multisine", n_in=2, n_out=3, period=512, n_samples=1024,
                     mimo_design="zippered")
    s = np.abs(np.fft.rfft(zip_.u[0, :512], axis=0))
    assert zip_.u.shape[0] == 1
    assert np.max(s[zip_.lines[0::2], 1]) < 1e-10 * s.max()
    assert np.max(s[zip_.lines[1::2], 0]) < 1e-10 * s.max()


def test_noise_level_and_determinism():
    a = make_case(12, excitation="random", n_samples=1024, n_out=3, noise_rel=0.05)
    b = make_case(12, excitation="random", n_samples=1024, n_out=3, noise_rel=0.05)
    assert np.array_equal(a.y, b.y) and np.array_equal(a.model.freq_hz, b.model.freq_hz)
    noise_rms = np.sqrt(np.mean((a.y - a.y_clean) ** 2, axis=(0, 1)))
    y_rms = np.sqrt(np.mean(a.y_clean ** 2, axis=(0, 1)))
    assert np.allclose(noise_rms / y_rms, 0.05, rtol=0.1)
    cases = [random_case(s) for s in range(6)]
    assert all(c.fs_hz in SAMPLE_RATES_HZ and c.u.shape[1] >= 1024 for c in cases)


def _case():
    return make_case(21, name="m", fs_hz=2000.0, excitation="multisine", period=256,
                     n_samples=1024, n_in=2, n_out=3, input_kind="torque",
                     output_kind="velocity", noise_rel=0.01)


def _expected(case, e=0):
    n = case.u.shape[1]
    return np.column_stack([np.arange(n) / case.fs_hz, case.u[e], case.y[e]])


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_files_read_back_with_standard_readers(tmp_path, fmt):
    case = _case()
    paths = write_case(case, tmp_path, fmt)
    assert len(paths) == 2 and paths[1].name == f"m_exp2{FORMATS[fmt][0]}"
    names = ["t", "torque1", "torque2", "vel1", "vel2", "vel3"]
    want = _expected(case, 1)
    p = paths[1]
    if fmt in ("txt", "asc"):
        got = np.loadtxt(p, comments="%")
    elif fmt == "csv":
        with open(p, newline="") as fh:
            rows = list(csv.reader(fh))
        assert rows[0] == names
        got = np.array(rows[1:], dtype=float)
    elif fmt == "tsv":
        text = p.read_text()
        assert text.startswith("# m: multisine")
        assert text.splitlines()[3].split("\t") == names
        got = np.loadtxt(p, comments="#", skiprows=4, delimiter="\t")
    elif fmt == "mat5":
        raw = loadmat(p)
        assert raw["vel2"].shape == (1024, 1)
        got = np.column_stack([raw[k][:, 0] for k in names])
    elif fmt == "mat5_matrix":
        raw = loadmat(p, squeeze_me=True)
        assert list(raw["columns"]) == names
        got = raw["data"]
    elif fmt.startswith("mat73"):
        assert p.read_bytes()[:19] == b"MATLAB 7.3 MAT-file"
        with h5py.File(p, "r") as f:
            if fmt == "mat73":
                assert f["vel2"].shape == (1, 1024)  # MATLAB 1024 x 1, column-major
                assert f["vel2"].attrs["MATLAB_class"] == b"double"
                got = np.column_stack([f[k][0] for k in names])
            else:
                assert f["data"].shape == (6, 1024)
                cols = ["".join(map(chr, r)).strip() for r in f["columns"][()].T]
                assert cols == names
                got = f["data"][()].T
    elif fmt == "npy":
        got = np.load(p)
    else:
        with np.load(p) as raw:
            got = np.column_stack([raw[k] for k in names])
    assert got.shape == want.shape
    assert np.allclose(got, want, rtol=1e-8, atol=1e-12)
    truth = json.loads((tmp_path / "m.truth.json").read_text())
    assert truth["columns"] == names and truth["files"] == ["m_exp1" + p.suffix, p.name]
    assert truth["inputs"][0] == {"name": "torque1", "kind": "torque", "unit": "N*m"}
    assert truth["outputs"][2]["unit"] == "m/s" and truth["period_samples"] == 256
    assert np.allclose(truth["modes_hz"], case.model.freq_hz)
    with np.load(tmp_path / "m.truth.npz") as t:
        assert t["H"].shape == (len(truth["excited_lines"]), 3, 2)


def test_text_variants_crlf_bom_and_coarse_time(tmp_path):
    case = make_case(3, fs_hz=1024.0, excitation="random", n_samples=20000)
    (p,) = write_case(case, tmp_path, "csv", crlf=True, bom=True, time_digits=6)
    raw = p.read_bytes()
    assert raw.startswith(b"\xef\xbb\xbft,force,accel\r\n")
    assert raw.count(b"\r\n") == 20001
    t = np.array([float(r.split(b",")[0]) for r in raw.splitlines()[1:]])
    dt = np.diff(t)
    assert dt.max() - dt.min() > 5e-6  # 6 digits of k / 1024 s: spacing uneven by 1e-5 s
    (q,) = write_case(case, tmp_path, "txt", time_column=False, stem="bare")
    assert np.loadtxt(q).shape == (20000, 2)


def test_named_cases_cover_the_brief():
    kinds = {(kw["excitation"], kw.get("n_in", 1)) for kw, _ in CASES.values()}
    assert {("random", 1), ("multisine", 1), ("odd_multisine", 1), ("sweep", 1),
            ("multisine", 2)} <= kinds
    assert min(kw["n_samples"] for kw, _ in CASES.values()) == 1024
    assert {w["fmt"] for _, w in CASES.values()} >= {"txt", "mat5_matrix", "mat73_matrix"}
