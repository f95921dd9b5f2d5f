"""Nominal model choice and multiplicative uncertainty weight."""

import numpy as np
import pytest
import control

from rrrvib.ident import (fit_tf, modal_parameters, multiplicative_uncertainty,
                          nominal_model, relative_error)
from rrrvib.ident.uncertainty import bounding_weight


def plant(f1, z1=0.02, f2=180.0, z2=0.01):
    s = control.tf("s")
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    return s / (s + 2 * np.pi * 3.0) * (
        s ** 2 / (s ** 2 + 2 * z1 * w1 * s + w1 ** 2)
        + 0.4 * s ** 2 / (s ** 2 + 2 * z2 * w2 * s + w2 ** 2))


@pytest.fixture(scope="module")
def family():
    rng = np.random.default_rng(5)
    f = np.arange(2.0, 400.0, 1 / 8)
    f1 = 28.0 * (1 + 0.01 * rng.standard_normal(8))
    f2 = 180.0 * (1 + 0.01 * rng.standard_normal(8))
    models = [plant(a, f2=b) for a, b in zip(f1, f2)]
    H = np.stack([m(2j * np.pi * f) for m in models])
    H = H * (1 + 0.01 * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)))
    mask = (f > 10) & (f < 300)
    return f, models, H, mask


def test_nominal_is_minimax_member(family):
    f, models, _, mask = family
    G, idx, info = nominal_model(f, models, mask=mask)
    assert G is models[idx]
    d = info["distance"]
    # brute force over the members, directly from the frequency responses
    R = np.stack([m(2j * np.pi * f[mask]) for m in models])
    brute = [max(np.max(np.abs(R[j] / R[i] - 1)) for j in range(len(models)))
             for i in range(len(models))]
    np.testing.assert_allclose(info["worst"], brute, rtol=1e-12)
    assert idx == int(np.argmin(brute))
    assert np.all(np.diag(d) < 1e-14)


@pytest.mark.parametrize("n_peaks", [0, 2])
def test_weight_bounds_the_data_and_is_stable_minimum_phase(family, n_peaks):
    f, models, H, mask = family
    G, _, _ = nominal_model(f, models, mask=mask)
    rel, W = multiplicative_uncertainty(f, H, G, mask, n_peaks=n_peaks)
    assert rel.shape == H.shape
    np.testing.assert_allclose(rel, relative_error(f, H, G), rtol=1e-12)
    Wm = np.abs(W(2j * np.pi * f[mask]))
    env = rel[:, mask].max(axis=0)
    assert np.all(Wm >= env * (1 - 1e-9))
    assert np.all(np.real(W.poles()) < 0) and np.all(np.real(W.zeros()) < 0)
    if n_peaks:
        # resonant sections follow the peaks: far less conservative than lead-lag
        _, W0 = multiplicative_uncertainty(f, H, G, mask, n_peaks=0)
        W0m = np.abs(W0(2j * np.pi * f[mask]))
        assert np.median(Wm / env) < np.median(W0m / env)


def test_bound_against_fitted_models(family):
    f, models, H, mask = family
    fitted = [fit_tf(f, h, f_min_hz=10.0, f_max_hz=300.0)[0] for h in H[:3]]
    for m, g in zip(fitted, models[:3]):
        np.testing.assert_allclose(modal_parameters(m)[0], modal_parameters(g)[0], rtol=2e-3)
    rel, W = multiplicative_uncertainty(f, fitted, fitted[0], mask)
    assert np.all(rel[0] < 1e-12)       # the nominal against itself
    assert np.all(np.abs(W(2j * np.pi * f[mask])) >= rel[:, mask].max(axis=0) * (1 - 1e-9))


def test_envelope_exceeds_one_near_modes_with_a_few_percent_spread():
    # 3 % spread of the first modal frequency (about 3x the half-power
    # half-bandwidth of 2 % damping): the unstructured bound exceeds 1 there.
    f = np.arange(10.0, 300.0, 1 / 8)
    models = [plant(28.0 * k) for k in (0.97, 1.0, 1.03)]
    rel = relative_error(f, models, models[1])
    env = rel.max(axis=0)
    assert env.max() > 1.0
    assert 25.0 < f[np.argmax(env)] < 31.0
    assert np.max(env[(f > 60) & (f < 150)]) < 0.2


def test_bad_inputs(family):
    f, models, H, mask = family
    with pytest.raises(ValueError, match="mask"):
        multiplicative_uncertainty(f, H, models[0], mask[:-1])
    with pytest.raises(ValueError, match="no frequency"):
        multiplicative_uncertainty(f, H, models[0], np.zeros_like(mask))
    with pytest.raises(ValueError, match="n_cfg, nf"):
        multiplicative_uncertainty(f, H[:, :-1], models[0], mask)
    with pytest.raises(ValueError, match="LTI"):
        relative_error(f, H, H[0])
    with pytest.raises(ValueError, match="empty"):
        nominal_model(f, [])


@pytest.mark.parametrize("order, n_peaks", [(2, 0), (1, 1), (3, 2)])
def test_bounding_weight_is_a_tight_bound_of_the_given_envelope(order, n_peaks):
    # envelope: a lightly damped resonance over a rising lead, known in closed form
    f = np.geomspace(1.0, 400.0, 1500)
    s = 2j * np.pi * f
    w0 = 2 * np.pi * 60.0
    env = np.abs(0.05 * (s / 30.0 + 1) / (s / 900.0 + 1)
                 * (s ** 2 + 0.4 * w0 * s + w0 ** 2) / (s ** 2 + 0.1 * w0 * s + w0 ** 2))
    W = bounding_weight(f, env, order=order, n_peaks=n_peaks)
    assert control.ss(W).nstates == order + 2 * n_peaks
    ratio = np.abs(W(s)) / env
    assert ratio.min() >= 1.0 and ratio.min() < 1.0 + 1e-6     # touches the envelope
    assert np.all(np.real(W.poles()) < 0) and np.all(np.real(W.zeros()) < 0)
    if n_peaks > 1:
        return      # more sections than peaks: the fit is ill-conditioned, not comparable
    # the same weight as the identified bound on these data
    _, W_mu = multiplicative_uncertainty(f, (1.0 + env)[None, :], control.tf([1.0], [1.0]),
                                         order=order, n_peaks=n_peaks)
    np.testing.assert_allclose(np.abs(W_mu(s)), np.abs(W(s)), rtol=1e-9)


def test_bounding_weight_bad_inputs():
    f = np.geomspace(1.0, 100.0, 50)
    with pytest.raises(ValueError, match="shape"):
        bounding_weight(f, np.ones(49))
    with pytest.raises(ValueError, match="finite"):
        bounding_weight(f, np.full(50, np.nan))
    with pytest.raises(ValueError, match="order"):
        bounding_weight(f, np.ones(50), order=-1)
    with pytest.raises(ValueError, match="positive"):
        bounding_weight(-f, np.ones(50))


def test_weight_jacobian_matches_central_differences():
    """The analytic d log|W_m(jw)| / d theta of the shape fit against central differences of
    log|W_m(jw)| evaluated from the transfer function itself (python-control)."""
    from rrrvib.ident.uncertainty import _logmag_jacobian, _weight_tf

    order, n_peaks = 2, 2
    w = 2 * np.pi * np.geomspace(2.0, 400.0, 300)
    theta = np.array([np.log(0.3), np.log(60.0), np.log(900.0), np.log(20.0), np.log(1500.0),
                      np.log(2 * np.pi * 28.0), np.log(0.04), np.log(6.0),
                      np.log(2 * np.pi * 180.0), np.log(0.02), np.log(3.0)])

    def logmag(th):
        b = th[1 + 2 * order:].reshape(n_peaks, 3)
        bumps = list(zip(np.exp(b[:, 0]), np.exp(b[:, 1]), np.exp(b[:, 1] + b[:, 2])))
        W = _weight_tf(np.exp(th[0]), np.exp(th[1:1 + order]), np.exp(th[1 + order:1 + 2 * order]),
                       bumps)
        return np.log(np.abs(W(1j * w)))

    J = _logmag_jacobian(theta, w, order, n_peaks)
    h = 1e-6
    J_fd = np.stack([(logmag(theta + h * e) - logmag(theta - h * e)) / (2 * h)
                     for e in np.eye(theta.size)], axis=1)
    assert J.shape == (w.size, theta.size)
    assert np.max(np.abs(J - J_fd)) <= 1e-6 * max(1.0, np.max(np.abs(J_fd)))
    assert np.max(np.abs(J_fd)) > 1.0  # the resonant columns are not trivially small
