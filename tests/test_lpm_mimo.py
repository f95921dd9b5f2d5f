"""The multi-input local polynomial method: exact where its local model is, the single-input
LPM for one input, calibrated noise covariance and variance, stacked experiments."""

import numpy as np
import pytest
import scipy.signal as ss

from rrrvib.signal import frf_h1_mimo, frf_lpm, frf_lpm_mimo, lpm_mimo_bandwidth

FS = 1000.0


def _polynomial_records(rng, n, n_in, n_out, n_exp):
    """Records whose DFTs are ``Y = G U + T_e`` with ``G`` and every transient ``T_e`` a
    quadratic in the line index over the whole band: the local model is exact on every
    window. Returns ``u (n_exp, n, n_in)``, ``y``, and ``G (nf, n_out, n_in)``."""
    nf = n // 2 + 1
    x = np.arange(nf) / nf
    c = rng.standard_normal((3, n_out, n_in)) + 1j * rng.standard_normal((3, n_out, n_in))
    G = c[0] + c[1] * x[:, None, None] + c[2] * x[:, None, None] ** 2
    U = rng.standard_normal((n_exp, nf, n_in)) + 1j * rng.standard_normal((n_exp, nf, n_in))
    t = rng.standard_normal((n_exp, 3, n_out)) + 1j * rng.standard_normal((n_exp, 3, n_out))
    T = t[:, 0, None] + t[:, 1, None] * x[None, :, None] + t[:, 2, None] * x[None, :, None] ** 2
    Y = np.einsum("foi,efi->efo", G, U) + 50.0 * T
    return np.fft.irfft(U, n, axis=1), np.fft.irfft(Y, n, axis=1), G


@pytest.mark.parametrize("n_exp", [1, 2])
@pytest.mark.parametrize("noise", [False, True])
def test_exact_for_a_polynomial_frf_and_transients(n_exp, noise):
    """``return_noise`` solves every line by QR, the default the interior from window sums:
    both recover ``G`` to rounding, with a residual (noise) of zero."""
    rng = np.random.default_rng(1)
    n = 4096
    u, y, G = _polynomial_records(rng, n, 2, 3, n_exp)
    R = lpm_mimo_bandwidth(2, n_exp)
    # the DC and Nyquist lines of a real record lose their imaginary part: stay clear of them
    df = FS / n
    out = frf_lpm_mimo(u, y, FS, f_min_hz=(R + 1) * df, f_max_hz=(n // 2 - R - 1) * df,
                       return_noise=noise)
    f, H, coh, var = out[:4]
    k = np.rint(f / df).astype(int)
    assert np.max(np.abs(H - G[k])) < 1e-9 * np.max(np.abs(G))
    assert np.max(var) < 1e-18 * np.max(np.abs(G) ** 2)
    assert np.min(coh) > 1 - 1e-15
    if noise:
        assert np.max(np.abs(out[4])) < 1e-18 * np.max(np.abs(np.fft.rfft(y, axis=1)) ** 2)


def test_fir_system_with_a_transient_against_h1():
    """Two inputs, three outputs through FIR filters, the records cut from a longer run (each
    output starts mid-response: leakage). The local polynomials follow G and the transient
    far below the Hann-window H1 error (measured 4.5e-8 against 3e-3)."""
    rng = np.random.default_rng(3)
    taps = rng.standard_normal((3, 2, 4))  # (out, in, taps)
    n, skip = 8192, 100
    u_long = rng.standard_normal((n + skip, 2))
    y_long = np.stack([sum(ss.lfilter(taps[o, i], [1.0], u_long[:, i]) for i in range(2))
                       for o in range(3)], axis=1)
    u, y = u_long[skip:], y_long[skip:]
    f, H, coh, var = frf_lpm_mimo(u, y, FS, f_min_hz=10.0, f_max_hz=490.0)
    z = np.exp(-2j * np.pi * f / FS)[:, None, None, None] ** np.arange(4)
    G = np.sum(taps[None] * z, axis=-1)  # (nf, out, in)
    err_lpm = np.max(np.abs(H - G)) / np.max(np.abs(G))
    fw, Hw, _ = frf_h1_mimo(u, y, FS, nperseg=1024)
    zw = np.exp(-2j * np.pi * fw / FS)[:, None, None, None] ** np.arange(4)
    err_h1 = np.max(np.abs(Hw - np.sum(taps[None] * zw, axis=-1))) / np.max(np.abs(G))
    assert err_lpm < 1e-6 and err_h1 > 1e-4
    assert err_lpm < err_h1 / 1000


def test_one_input_one_experiment_is_the_single_input_lpm():
    rng = np.random.default_rng(9)
    b, a = ss.butter(3, [0.05, 0.4], btype="bandpass")
    u = rng.standard_normal(8192)
    y0 = ss.lfilter(b, a, u)
    y = np.column_stack([y0 + 0.1 * np.std(y0) * rng.standard_normal(u.size),
                         0.5 * y0 + 0.01 * rng.standard_normal(u.size)])
    f, H, coh, var = frf_lpm(u, y, FS, f_min_hz=0.0)  # the edges too: shifted windows
    f2, H2, coh2, var2 = frf_lpm_mimo(u, y, FS, f_min_hz=0.0)
    assert np.array_equal(f, f2) and H2.shape == (f.size, 2, 1)
    np.testing.assert_allclose(H2[:, :, 0], H, rtol=1e-10)
    np.testing.assert_allclose(var2[:, :, 0], var, rtol=1e-8)
    np.testing.assert_allclose(coh2, coh, rtol=0, atol=1e-12)


def test_window_sums_agree_with_qr_on_every_line(monkeypatch):
    from rrrvib.signal import lpm_mimo

    monkeypatch.setattr(lpm_mimo, "_CHUNK_SUMS", 700)  # the window sums in three chunks
    rng = np.random.default_rng(5)
    u = rng.standard_normal((2, 4096, 2))
    y = np.stack([ss.lfilter([0.3, 0.2], [1.0, -0.6], u[:, :, 0], axis=1)
                  - ss.lfilter([1.0], [1.0, 0.5], u[:, :, 1], axis=1),
                  u[:, :, 1] + 0.1 * rng.standard_normal((2, 4096))], axis=2)
    y[:, :, 0] += 0.05 * rng.standard_normal((2, 4096))
    f, H, coh, var = frf_lpm_mimo(u, y, FS)  # window sums inside, QR at the edges
    _, H2, coh2, var2, _ = frf_lpm_mimo(u, y, FS, return_noise=True)  # QR everywhere
    np.testing.assert_allclose(H, H2, rtol=1e-9)
    np.testing.assert_allclose(var, var2, rtol=1e-8)
    np.testing.assert_allclose(coh, coh2, rtol=0, atol=1e-12)


def test_noise_covariance_and_variance_are_calibrated():
    """Correlated white output noise of covariance S: ``C_V`` is ``n S`` per line (the
    degrees-of-freedom correction: without it the mean would be ``q / (2R + 1)`` = 8/17 of
    that), and the squared error over the variance averages to one. Measured: 1.006, 0.995."""
    rng = np.random.default_rng(11)
    n = 32768
    u = rng.standard_normal((n, 2))
    b1, a1 = ss.butter(2, 0.3)
    y0 = np.column_stack([ss.lfilter(b1, a1, u[:, 0]) + 0.5 * u[:, 1],
                          ss.lfilter([0.5, 0.5], [1.0], u[:, 1]) - 0.3 * u[:, 0]])
    S = np.array([[0.04, 0.012], [0.012, 0.01]])
    y = y0 + rng.standard_normal((n, 2)) @ np.linalg.cholesky(S).T
    f, H, coh, var, C = frf_lpm_mimo(u, y, FS, f_min_hz=5.0, f_max_hz=495.0, return_noise=True)
    np.testing.assert_allclose(C.mean(axis=0).real / n, S, rtol=0.03, atol=3e-4)
    z = np.exp(-2j * np.pi * f / FS)
    G = np.empty_like(H)
    G[:, 0, 0] = np.polyval(b1[::-1], z) / np.polyval(a1[::-1], z)
    G[:, 0, 1] = 0.5
    G[:, 1, 0] = -0.3
    G[:, 1, 1] = 0.5 + 0.5 * z
    ratio = np.mean(np.abs(H - G) ** 2) / np.mean(var)
    assert 0.9 < ratio < 1.1
    assert np.mean(np.abs(H - G) ** 2 <= 9 * var) > 0.99


def test_stacked_experiments_add_equations_not_unknowns():
    """Two experiments of the same two inputs: the window keeps the configured width (its
    26 equations hold 12 unknowns). On one window of 17 lines the FRF's 6 unknowns meet
    14 equations left by one experiment's transient, 28 with two: for complex Gaussian inputs
    ``E (X^H P X)^-1`` goes as ``1 / (m - 6)``, so the variance and the squared error fall to
    8/22 = 0.36 (measured 0.39 and 0.37)."""
    assert lpm_mimo_bandwidth(1) == 6 and lpm_mimo_bandwidth(2) == 8
    assert lpm_mimo_bandwidth(2, n_exp=2) == 6 and lpm_mimo_bandwidth(3) == 9
    assert lpm_mimo_bandwidth(2, order=1, bandwidth=3) == 4
    rng = np.random.default_rng(7)
    u = rng.standard_normal((2, 16384, 2))
    y = (ss.lfilter([1.0, 0.4], [1.0, -0.3], u[:, :, 0], axis=1) + 0.7 * u[:, :, 1]
         + 0.1 * rng.standard_normal((2, 16384)))[:, :, None]
    f, H2, _, var2 = frf_lpm_mimo(u, y, FS, bandwidth=8, f_min_hz=50.0, f_max_hz=450.0)
    _, H1, _, var1 = frf_lpm_mimo(u[0], y[0], FS, bandwidth=8, f_min_hz=50.0, f_max_hz=450.0)
    z = np.exp(-2j * np.pi * f / FS)
    G = np.stack([(1.0 + 0.4 * z) / (1.0 - 0.3 * z), np.full(f.size, 0.7)], axis=1)[:, None]
    assert 0.3 < np.mean(var2) / np.mean(var1) < 0.45
    assert 0.3 < np.mean(np.abs(H2 - G) ** 2) / np.mean(np.abs(H1 - G) ** 2) < 0.45


def test_fully_correlated_inputs_give_nan():
    rng = np.random.default_rng(2)
    u1 = rng.standard_normal(4096)
    u = np.column_stack([u1, -2.0 * u1])
    f, H, coh, var = frf_lpm_mimo(u, u1 + 0.01 * rng.standard_normal(4096), FS)
    assert np.all(np.isnan(H)) and np.all(np.isnan(var)) and np.all(np.isnan(coh))


@pytest.mark.parametrize("kwargs, match", [
    (dict(bandwidth=4), r"bandwidth R=4 gives 1 x 9 equations, not more than the 9 .* R >= 5"),
    (dict(bandwidth=0), "positive integer"), (dict(order=-1), "non-negative"),
    (dict(f_min_hz=300.0, f_max_hz=200.0), "empty frequency range")])
def test_bad_arguments(kwargs, match):
    u = np.random.default_rng(0).standard_normal((1024, 2))
    with pytest.raises(ValueError, match=match):
        frf_lpm_mimo(u, u[:, :1], FS, **kwargs)


def test_bad_signals():
    u = np.ones((1024, 2))
    with pytest.raises(ValueError, match="same experiments and samples"):
        frf_lpm_mimo(u, np.ones((1000, 1)), FS)
    with pytest.raises(ValueError, match="too short for R=8"):
        frf_lpm_mimo(u[:60], u[:60], FS)
    with pytest.raises(ValueError, match="finite"):
        frf_lpm_mimo(np.full((1024, 2), np.nan), u, FS)
