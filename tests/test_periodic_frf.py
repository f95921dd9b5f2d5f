"""Periodic-excitation and multi-input H1 FRFs against the exact FRFs of corpus models."""

import numpy as np
import pytest

from rrrvib.signal import detect_period, excited_lines, frf_h1, frf_h1_mimo, frf_periodic
from rrrvib.testing.corpus import make_case


def _rel(h, h_true):
    m = np.isfinite(h)
    return np.max(np.abs(h - h_true)[m] / np.abs(h_true)[m])


@pytest.mark.parametrize("excitation,fs,period", [
    ("multisine", 1000.0, 1000), ("odd_multisine", 1024.0, 2048), ("sweep", 5000.0, 4096)])
def test_noise_free_siso_is_exact(excitation, fs, period):
    case = make_case(31, fs_hz=fs, excitation=excitation, period=period, n_samples=4 * period,
                     n_out=2, output_kind=["acceleration", "sensor"])
    u, y = case.u[0, :, 0], case.y_clean[0]
    assert detect_period(u) == period
    lines, odd = excited_lines(u, period)
    assert odd == (excitation == "odd_multisine")
    assert np.array_equal(lines, case.lines)
    f, h, h_var = frf_periodic(u, y, fs)
    assert h.shape == h_var.shape == (lines.size, 2)
    assert np.allclose(f, lines * fs / period)
    h_true = case.model.frf_zoh(f, fs)[:, :, 0]
    band = (f >= 20.0) & (f <= 0.45 * fs)  # a sweep also leaks weakly outside its band
    assert _rel(h[band], h_true[band]) < 1e-10
    assert _rel(h, h_true) < 1e-6
    assert np.max(h_var[band] / np.abs(h_true[band]) ** 2) < 1e-20  # periods identical
    _, h1, _ = frf_periodic(u, y[:, 0], fs, period=period)
    assert h1.shape == (lines.size,) and np.allclose(h1, h[:, 0], rtol=1e-12)


@pytest.mark.parametrize("design", ["hadamard", "zippered"])
def test_noise_free_two_inputs_eight_outputs(design):
    case = make_case(32, fs_hz=2000.0, excitation="multisine", period=1024, n_samples=4096,
                     n_in=2, n_out=8, mimo_design=design)
    f, h, _ = frf_periodic(case.u, case.y_clean, 2000.0)
    assert h.shape == (case.lines.size, 8, 2)
    assert _rel(h, case.model.frf_zoh(f, 2000.0)) < 1e-10
    missing = np.isnan(h[:, 0, :])
    if design == "hadamard":
        assert not missing.any()
    else:  # each input measured on its own (interleaved) lines
        assert np.array_equal(missing[:, 0], np.arange(f.size) % 2 == 1)
        assert np.array_equal(missing[:, 1], np.arange(f.size) % 2 == 0)


def test_noisy_error_is_consistent_with_its_variance():
    case = make_case(33, fs_hz=1024.0, excitation="multisine", period=1024, n_samples=16 * 1024,
                     n_in=2, n_out=4, noise_rel=0.05)
    f, h, h_var = frf_periodic(case.u, case.y, 1024.0)
    err2 = np.abs(h - case.model.frf_zoh(f, 1024.0)) ** 2
    ratio = err2 / h_var
    # |e|^2 / s^2 with s^2 from P = 16 periods: F-like, mean (P - 1) / (P - 2) = 1.07
    assert 0.9 < ratio.mean() < 1.3
    assert 0.85 < err2.mean() / h_var.mean() < 1.2
    assert np.mean(ratio > 9.0) < 0.01
    # the variance is what the sensor noise predicts: white noise of std sigma_o has
    # E|Y_k|^2 = N sigma_o^2 per period, so cov(H_o,:) = N sigma_o^2 / P (U U^H)^-1
    n, n_per = 1024, 16
    sigma = 0.05 * np.sqrt(np.mean(case.y_clean ** 2, axis=(0, 1)))
    uk = np.fft.rfft(case.u[:, :n], axis=1)[:, case.lines].transpose(1, 2, 0)  # (L, I, E)
    inv = np.linalg.inv(uk @ np.conj(uk).transpose(0, 2, 1))
    pred = n * sigma[None, :, None] ** 2 / n_per * np.real(np.diagonal(inv, axis1=1, axis2=2))[:, None, :]
    assert 0.85 < np.mean(h_var / pred) < 1.15
    assert 0.85 < np.mean(err2 / pred) < 1.15


def test_noisy_input_and_a_partial_last_period():
    case = make_case(34, fs_hz=1000.0, excitation="odd_multisine", period=500, n_samples=3000)
    rng = np.random.default_rng(0)
    u = case.u[0, :2800, 0] + 0.02 * rng.standard_normal(2800)  # 5.6 periods, 2 % noise
    assert detect_period(u) == 500
    lines, odd = excited_lines(u, 500)
    assert odd and np.array_equal(lines, case.lines)
    f, h, _ = frf_periodic(case.u[0, :2800, 0], case.y_clean[0, :2800, 0], 1000.0)
    assert f.size == case.lines.size
    assert _rel(h, case.model.frf_zoh(f, 1000.0)[:, 0, 0]) < 1e-10


def test_refusals():
    rnd = make_case(35, excitation="random", n_samples=4096)
    with pytest.raises(ValueError, match="no period found"):
        detect_period(rnd.u)
    same = make_case(36, excitation="multisine", period=512, n_samples=2048, n_in=2)
    with pytest.raises(ValueError, match="excite the same lines"):
        frf_periodic(same.u[0], same.y[0], 1000.0)
    with pytest.raises(ValueError, match="no whole period"):
        frf_periodic(same.u[0, :400], same.y[0, :400], 1000.0, period=512)
    with pytest.raises(ValueError, match="same experiments and samples"):
        frf_periodic(same.u[0], same.y[0, :100], 1000.0)


def test_h1_mimo_two_random_inputs():
    case = make_case(37, fs_hz=1000.0, excitation="random", n_samples=2 ** 16, n_in=2, n_out=3,
                     noise_rel=0.01)
    u, y = case.u[0], case.y[0]
    f, h, coh = frf_h1_mimo(u, y, 1000.0, nperseg=4096)
    assert h.shape == (2049, 3, 2) and coh.shape == (2049, 3)
    band = (f > 20.0) & (f < 450.0)
    h_true = case.model.frf_zoh(f[band], 1000.0)
    err = np.abs(h[band] - h_true) / np.abs(h_true)
    assert np.median(err) < 0.03
    assert np.median(coh[band]) > 0.98
    # one input alone: the ordinary H1 and coherence
    _, h_single, coh_single = frf_h1(u[:, 0], y, 1000.0, nperseg=4096)
    _, h_one, coh_one = frf_h1_mimo(u[:, :1], y, 1000.0, nperseg=4096)
    assert np.allclose(h_one[:, :, 0], h_single, rtol=1e-10)
    assert np.allclose(coh_one, coh_single, atol=1e-10)
    # ignoring the second input: biased and incoherent where it matters
    assert np.median(coh_single[band]) < 0.8
    # fully correlated inputs cannot be separated
    _, h_bad, coh_bad = frf_h1_mimo(np.column_stack([u[:, 0], 2 * u[:, 0]]), y, 1000.0,
                                    nperseg=1024)
    assert np.all(np.isnan(h_bad[1:])) and np.all(np.isnan(coh_bad[1:]))
