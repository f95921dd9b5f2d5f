"""Transfer-function fit: pole recovery, fit error, refinement, input checks."""

import numpy as np
import pytest
import control
import scipy.signal as ss

from rrrvib.ident import fit_tf, frf_weight, modal_parameters
from rrrvib.signal import frf_lpm

F1, Z1, F2, Z2, FHP = 28.0, 0.02, 180.0, 0.01, 3.0


def true_plant():
    """Sensor high-pass (3 Hz) times an accelerance with modes at 28 and 180 Hz."""
    w1, w2, wh = 2 * np.pi * F1, 2 * np.pi * F2, 2 * np.pi * FHP
    s = control.tf("s")
    modes = s ** 2 / (s ** 2 + 2 * Z1 * w1 * s + w1 ** 2) \
        + 0.4 * s ** 2 / (s ** 2 + 2 * Z2 * w2 * s + w2 ** 2)
    return control.minreal(s / (s + wh) * modes, verbose=False)


@pytest.fixture(scope="module")
def noisy_frf():
    rng = np.random.default_rng(3)
    f = np.arange(5.0, 400.0, 1 / 64)  # LPM resolution of a 64 s record
    H0 = true_plant()(2j * np.pi * f)
    noise = 0.05 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2)
    return f, H0, H0 * (1 + noise)


def _check_modes(G, f_tol=0.005, z_tol=0.10):
    fn, zeta = modal_parameters(G)
    assert fn.size == 2
    np.testing.assert_allclose(fn, [F1, F2], rtol=f_tol)
    np.testing.assert_allclose(zeta, [Z1, Z2], rtol=z_tol)


def test_recovers_poles_and_fit_error(noisy_frf):
    f, H0, H = noisy_frf
    G, info = fit_tf(f, H, nb=5, na=5, f_min_hz=10.0, f_max_hz=300.0)
    _check_modes(G)
    assert np.all(np.real(G.poles()) < 0)
    band = (f >= 10) & (f <= 300)
    err_db = 20 * np.log10(np.abs(G(2j * np.pi * f[band]) / H0[band]))
    assert np.max(np.abs(err_db)) < 1.0          # measured 0.07 dB
    # (the real sensor pole is not identifiable from >= 10 Hz data: numerator
    # zeros trade off against it; it lands well below 10 Hz)
    assert np.min(np.abs(G.poles())) / (2 * np.pi) < 10.0
    assert info["sk_cond"] < 1e6


def test_refinement_lowers_the_cost_of_the_sk_fixed_point(noisy_frf):
    f, _, H = noisy_frf
    _, info = fit_tf(f, H, f_min_hz=10.0, f_max_hz=300.0)
    _, info_sk = fit_tf(f, H, f_min_hz=10.0, f_max_hz=300.0, refine=False)
    assert info["cost"] < info_sk["cost"]
    assert info_sk["cost"] == pytest.approx(info["cost_sk"])


def test_end_to_end_from_time_domain_record():
    # ZOH-sampled plant driven by white noise, 5 % output noise, 64 s at 1 kHz,
    # LPM estimate, variance weights, fit over 10-300 Hz.
    rng = np.random.default_rng(1)
    G0 = true_plant()
    bd, ad, _ = ss.cont2discrete((G0.num[0][0], G0.den[0][0]), 1e-3, method="zoh")
    u = rng.standard_normal(64000)
    y = ss.lfilter(bd.ravel(), ad, u)
    y = y + 0.05 * np.std(y) * rng.standard_normal(u.size)
    f, H, coh, var = frf_lpm(u, y, 1000.0, f_min_hz=5.0, f_max_hz=400.0)
    G, _ = fit_tf(f, H, weight=frf_weight(H, var=var), f_min_hz=10.0, f_max_hz=300.0)
    _check_modes(G)


def test_known_delay_is_removed():
    G0 = control.tf([1.0, 0.0, 0.0], [1.0, 2 * 0.05 * 300.0, 300.0 ** 2])
    f = np.linspace(5.0, 150.0, 600)
    tau = 0.0005
    H = G0(2j * np.pi * f) * np.exp(-2j * np.pi * f * tau)
    G, _ = fit_tf(f, H, nb=2, na=2, delay_s=tau)
    fn, zeta = modal_parameters(G)
    assert fn[0] == pytest.approx(300.0 / (2 * np.pi), rel=1e-7)
    assert zeta[0] == pytest.approx(0.05, rel=1e-6)


def test_modal_parameters_sorted():
    s = control.tf("s")
    G = 1 / ((s ** 2 + 2 * 0.1 * 50 * s + 50 ** 2) * (s ** 2 + 2 * 0.01 * 5 * s + 25) * (s + 3))
    fn, zeta = modal_parameters(G)
    np.testing.assert_allclose(fn, [5 / (2 * np.pi), 50 / (2 * np.pi)], rtol=1e-9)
    np.testing.assert_allclose(zeta, [0.01, 0.1], rtol=1e-7)


def test_frf_weight():
    H = np.ones(3)
    np.testing.assert_allclose(frf_weight(H, coh=[0.5, 0.9, 0.0]), [1 / 3, 1.0, 0.0])
    np.testing.assert_allclose(frf_weight(H, var=[1.0, 4.0, 0.25]), [0.5, 0.25, 1.0])
    with pytest.raises(ValueError, match="coh or var"):
        frf_weight(H)


@pytest.mark.parametrize("kwargs, match", [
    (dict(nb=-1), "non-negative"),
    (dict(na=0), "at least 1"),
    (dict(nb=8, na=4), "improper"),
    (dict(weight=-np.ones(50)), "weight"),
    (dict(f_min_hz=1e4), "too few"),
])
def test_bad_arguments(kwargs, match):
    f = np.linspace(1.0, 100.0, 50)
    H = 1.0 / (1 + 1j * f / 10)
    with pytest.raises(ValueError, match=match):
        fit_tf(f, H, **kwargs)


def test_bad_data():
    f = np.linspace(1.0, 100.0, 50)
    H = 1.0 / (1 + 1j * f / 10)
    with pytest.raises(ValueError, match="equal length"):
        fit_tf(f[:-1], H)
    with pytest.raises(ValueError, match="positive"):
        fit_tf(f - 5.0, H)
    with pytest.raises(ValueError, match="non-finite"):
        fit_tf(f, np.r_[H[:-1], np.nan])
    with pytest.raises(ValueError, match="modal_parameters"):
        modal_parameters(np.ones(3))


def test_plot_envelope_keeps_every_bin_extreme():
    from rrrvib.ident.plots import envelope_indices

    rng = np.random.default_rng(2)
    f = np.linspace(0.1, 400.0, 25000)
    v = rng.normal(size=f.size)
    v[12345] = 50.0                                   # a sharp peak must survive
    i = envelope_indices(f, v, n_bins=300)
    assert 12345 in i and i.size < 0.1 * f.size
    assert i[0] == 0 and i[-1] == f.size - 1 and np.all(np.diff(i) > 0)
    edges = np.geomspace(f[0], f[-1] * (1 + 1e-12), 301)
    b = np.searchsorted(edges, f, side="right") - 1
    for k in (0, 150, 299):
        sel = np.flatnonzero(b == k)
        if sel.size:
            assert sel[np.argmax(v[sel])] in i and sel[np.argmin(v[sel])] in i


def test_refinement_jacobian_matches_central_differences():
    """The analytic Jacobian of the weighted log error against central differences of the
    residual, for a model with a real pole and two pairs at a point away from any fit."""
    from rrrvib.ident.tf_fit import _LogError

    rng = np.random.default_rng(4)
    f = np.geomspace(10.0, 300.0, 400)
    x = 1j * f / f[-1]
    G0 = control.tf([0.8, 0.1, 0.0], [1.0, 2 * 0.02 * 176.0, 176.0 ** 2])
    H = G0(2j * np.pi * f) * (1 + 0.05 * rng.standard_normal(f.size))
    w = rng.uniform(0.2, 1.0, f.size)
    err = _LogError(x, H, w, nb=5, nr=1, npairs=2)
    theta = np.r_[rng.standard_normal(6), np.log(0.05), np.log([0.1, 0.03, 0.6, 0.01])]
    J = err.jac(theta)
    h = 1e-6
    J_fd = np.stack([(err.resid(theta + h * e) - err.resid(theta - h * e)) / (2 * h)
                     for e in np.eye(theta.size)], axis=1)
    assert J.shape == (2 * f.size, theta.size)
    assert np.max(np.abs(J - J_fd)) <= 1e-5 * np.max(np.abs(J_fd))
