"""Local polynomial / rational FRF estimators: exactness, peak bias, variance."""

import numpy as np
import pytest
import scipy.signal as ss

from rrrvib.signal import frf_h1, frf_lpm, frf_lrm

FS = 1000.0


def _mode_system():
    """ZOH discretisation of a 28 Hz, zeta = 0.02 mode (accelerance-like)."""
    w = 2 * np.pi * 28.0
    num, den = [1.0, 0.0, 0.0], [1.0, 2 * 0.02 * w, w * w]
    bd, ad, _ = ss.cont2discrete((num, den), 1 / FS, method="zoh")
    return bd.ravel(), ad


@pytest.fixture(scope="module")
def mode_record():
    rng = np.random.default_rng(2)
    bd, ad = _mode_system()
    u = rng.standard_normal(64000)
    return u, ss.lfilter(bd, ad, u), (bd, ad)


def test_peak_bias_lpm_lrm_below_welch(mode_record):
    u, y, (bd, ad) = mode_record
    f, H, _, _ = frf_lpm(u, y, FS, f_min_hz=20.0, f_max_hz=40.0)
    _, H2, _, _ = frf_lrm(u, y, FS, f_min_hz=20.0, f_max_hz=40.0)
    _, P = ss.freqz(bd, ad, worN=f, fs=FS)
    near = (f > 27.0) & (f < 29.0)
    err_lpm = np.max(np.abs(H / P - 1)[near])
    err_lrm = np.max(np.abs(H2 / P - 1)[near])
    fw, Hw, _ = frf_h1(u, y, FS, nperseg=4096)
    _, Pw = ss.freqz(bd, ad, worN=fw, fs=FS)
    nearw = (fw > 27.0) & (fw < 29.0)
    err_welch = np.max(np.abs(Hw / Pw - 1)[nearw])
    # measured: LPM 6e-4, LRM 1e-7, Welch/Hann 4096 about 0.08 (noise-free data)
    assert err_lpm < 0.005
    assert err_lrm < 1e-4
    assert err_welch > 0.03
    assert err_lpm < err_welch / 10


def test_lpm_exact_for_smooth_system_with_transient():
    # A short record with a nonzero initial state (strong leakage): the local
    # transient polynomial absorbs it, so the estimate is exact to rounding.
    rng = np.random.default_rng(4)
    b, a = ss.butter(2, 0.2)
    u = rng.standard_normal(4096)
    zi = ss.lfilter_zi(b, a) * 5.0
    y, _ = ss.lfilter(b, a, u, zi=zi)
    f, H, _, var = frf_lpm(u, y, FS, bandwidth=6, order=2)
    _, P = ss.freqz(b, a, worN=f, fs=FS)
    assert np.median(np.abs(H / P - 1)) < 1e-6
    assert np.median(var) < 1e-10 * np.median(np.abs(P) ** 2)


@pytest.mark.parametrize("estimator, lo, hi", [(frf_lpm, 0.7, 1.4), (frf_lrm, 0.35, 1.0)])
def test_variance_matches_actual_error(estimator, lo, hi):
    # mean |H - P|^2 / var: measured 1.0 for LPM; the linearised LRM variance
    # is conservative (measured 0.55: its noisy -Y r^s regressors inflate
    # [(K^H K)^-1]_00), which only makes fit weights more uniform.
    rng = np.random.default_rng(9)
    b, a = ss.butter(3, [0.05, 0.4], btype="bandpass")
    u = rng.standard_normal(32768)
    y0 = ss.lfilter(b, a, u)
    y = y0 + 0.1 * np.std(y0) * rng.standard_normal(u.size)
    f, H, coh, var = estimator(u, y, FS, f_min_hz=50.0, f_max_hz=180.0)
    _, P = ss.freqz(b, a, worN=f, fs=FS)
    z = np.abs(H - P) ** 2 / var
    assert lo < np.mean(z) < hi
    # SNR 20 dB in the pass band: coherence of the local model near 0.99
    assert 0.97 < np.median(coh) < 1.0


def test_multiple_outputs_and_shapes(mode_record):
    u, y, _ = mode_record
    Y = np.column_stack((y, 2.0 * y))
    f, H, coh, var = frf_lpm(u, Y, FS, f_max_hz=100.0)
    assert H.shape == coh.shape == var.shape == (f.size, 2)
    np.testing.assert_allclose(H[:, 1], 2.0 * H[:, 0], rtol=1e-9)
    assert np.isclose(f[1] - f[0], FS / u.size)
    f1, H1, _, _ = frf_lpm(u, y, FS, f_max_hz=100.0)
    assert H1.shape == f1.shape
    np.testing.assert_allclose(H1, H[:, 0], rtol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(bandwidth=2, order=2), "bandwidth"),
    (dict(bandwidth=0), "positive integer"),
    (dict(order=-1), "non-negative"),
    (dict(f_min_hz=300.0, f_max_hz=100.0), "empty"),
])
def test_bad_arguments(mode_record, kwargs, match):
    u, y, _ = mode_record
    with pytest.raises(ValueError, match=match):
        frf_lpm(u, y, FS, **kwargs)


def test_bad_signals(mode_record):
    u, y, _ = mode_record
    with pytest.raises(ValueError, match="shape"):
        frf_lpm(u, y[:-3], FS)
    with pytest.raises(ValueError, match="zero"):
        frf_lrm(np.zeros_like(u), y, FS)
    with pytest.raises(ValueError, match="finite"):
        frf_lpm(np.r_[u[:-1], np.nan], y, FS)


@pytest.fixture(params=["numpy", "compiled"])
def lpm_path(request, monkeypatch):
    """Run a test with the numpy line fits, then with the compiled kernel, at any size."""
    from rrrvib.signal import lpm_numpy

    monkeypatch.setattr(lpm_numpy, "MAX_LINE_OUTPUTS", 10 ** 12 if request.param == "numpy" else -1)
    return request.param


def test_interior_fits_match_direct_least_squares_for_every_output(lpm_path):
    """The shared-factorisation LPM equals a direct lstsq solve of each local window."""
    from rrrvib.signal import local_models as lm

    rng = np.random.default_rng(3)
    n = 4000
    u = rng.normal(size=n)
    y = np.stack([np.convolve(u, rng.normal(size=15), "same") + 0.1 * rng.normal(size=n)
                  for _ in range(3)], axis=1)
    k, df, U, Y, idx, centre, R, order, squeeze, _ = lm._prepare(u, y, 1000.0, 6, 2, None,
                                                                 None, 0)
    inner = np.flatnonzero(centre == k)
    lo, hi = k[inner[0]], k[inner[-1]]
    H, s2, v = lm._interior_fits_lpm(lo, hi, R, order, U, Y)
    for i in (0, 517, inner.size - 1):
        for j in range(3):
            h_ref, s2_ref, v_ref = lm._edge_fit(lo + i, lo + i, R, order, U, Y[:, j], False)
            assert abs(H[i, j] - h_ref) <= 1e-10 * abs(h_ref)
            assert abs(s2[i, j] - s2_ref) <= 1e-8 * s2_ref
            assert abs(v[i, j] - v_ref) <= 1e-10 * v_ref


@pytest.mark.parametrize("noise, transient", [(1e-5, 1e3), (1e-7, 1e3)])
def test_residual_of_a_transient_far_above_the_noise_matches_direct_least_squares(noise,
                                                                                 transient,
                                                                                 lpm_path):
    """A smooth transient 1e8-1e10 times the noise: the window-sum differences cancel, the
    residual (and so the noise variance) must still match a direct lstsq of each window."""
    from rrrvib.signal import local_models as lm

    rng = np.random.default_rng(11)
    nf, R, order = 3000, 7, 2
    k = np.arange(nf)
    U = rng.normal(size=nf) + 1j * rng.normal(size=nf)
    h = 1.0 / (1.0 + 1j * k / 500.0)
    T = transient * (1.0 + 0.3 * np.cos(2 * np.pi * k / 400.0) + 0.2j * np.sin(2 * np.pi * k / 700.0))
    V = noise * (rng.normal(size=nf) + 1j * rng.normal(size=nf))
    Y = (h * U + T + V)[:, None]
    lo, hi = R, nf - R - 1
    H, s2, _ = lm._interior_fits_lpm(lo, hi, R, order, U, Y)
    for i in (0, 1234, hi - lo):
        h_ref, s2_ref, _ = lm._edge_fit(lo + i, lo + i, R, order, U, Y[:, 0], False)
        assert abs(H[i, 0] - h_ref) <= 1e-8 * abs(h_ref)
        assert abs(s2[i, 0] - s2_ref) <= 1e-6 * s2_ref, (s2[i, 0], s2_ref)


def test_numpy_line_fits_agree_with_the_compiled_kernel():
    """The two implementations of the LPM line fits give the same numbers to rounding."""
    from rrrvib.signal.lpm_kernel import lpm_lines as compiled
    from rrrvib.signal.lpm_numpy import lpm_lines as vectorised

    rng = np.random.default_rng(5)
    for nf, p, R, order in ((700, 3, 6, 2), (900, 1, 4, 1), (800, 8, 8, 3)):
        r = np.arange(-R, R + 1) / R
        q = np.ascontiguousarray(np.linalg.qr(r[:, None] ** np.arange(order + 1))[0])
        U = rng.normal(size=nf) + 1j * rng.normal(size=nf)
        h = 1.0 / (1.0 + 1j * np.arange(nf) / 90.0)
        Y = np.stack([(c + 1) * h * U + 10.0 ** -(2 + c) * rng.normal(size=nf)
                      for c in range(p)], axis=1).astype(complex)
        a, b = compiled(U, Y, R, nf - R - 1, R, order, q), vectorised(U, Y, R, nf - R - 1, R,
                                                                      order, q)
        assert [x.shape for x in a] == [x.shape for x in b]
        assert np.max(np.abs(a[0] - b[0]) / np.abs(a[0])) < 1e-12
        assert np.max(np.abs(a[1] - b[1]) / a[1]) < 1e-6
        assert np.max(np.abs(a[2] - b[2]) / a[2]) < 1e-12
