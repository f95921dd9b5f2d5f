"""The per-configuration fit and the one-configuration uncertainty on machines nobody tuned for.

The corpus (:mod:`rrrvib.testing.corpus`) gives the truth: modes and damping ratios of a modal
structure and its exact sampled (zero-order-hold) frequency response. The FRFs fitted here are
that truth plus complex Gaussian noise of a stated size, or the average over the periods of a
simulated multisine record; the fit does not know the structure.

A damping ratio counts as resolved by the lines where the half-power band ``2 zeta f`` spans at
least ``RESOLVED_LINES`` line spacings (rrrvib.ident.resonances).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rrrvib.ident.errors import IdentificationError
from rrrvib.ident.fitting import _fit_config, _identify_axis
from rrrvib.ident.options import IdentifyOptions
from rrrvib.ident.resonances import RESOLVED_LINES
from rrrvib.ident.uncertainty import frequency_response
from rrrvib.testing.corpus import SAMPLE_RATES_HZ, make_case, random_model

N_MODELS = 20


class _Done:
    """A finished fit, as ``identify`` hands the futures of its worker to ``_identify_axis``."""

    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _lines(fs_hz, period):
    """The excited lines of the corpus' default multisine band, 20 Hz to 0.45 fs."""
    k = np.arange(int(np.ceil(20.0 * period / fs_hz)), int(0.45 * period) + 1)
    return k * fs_hz / period


def _noisy(h, rel, rng):
    """``h`` plus circular complex noise of standard deviation ``rel |h| + rel median|h| / 10``
    (a floor keeps the anti-resonances noisy); returns the noisy FRF and its variance."""
    sigma = rel * np.abs(h) + 0.1 * rel * np.median(np.abs(h))
    noise = sigma / np.sqrt(2) * (rng.standard_normal(h.size) + 1j * rng.standard_normal(h.size))
    return h + noise, sigma ** 2


def _opts(f, **kw):
    kw = {"fit_nb": "auto", "fit_na": "auto", **kw}
    return IdentifyOptions(f_min_hz=0.99 * f[0], f_max_hz=f[-1], fit_f_min_hz=f[0],
                           fit_f_max_hz=f[-1], **kw)


def _fit(f, h, var, opts, name="case", coh=None):
    band = (f >= opts.fit_f_min_hz) & (f <= opts.fit_f_max_hz)
    coh = np.full(f.size, 0.99) if coh is None else coh
    return _fit_config(f, h, coh, var, band, name, opts)


def _compare(model, fit, spacing_hz):
    """``(frequency errors, damping errors of the resolved modes)`` relative to the truth."""
    assert fit.freq_hz.size == model.freq_hz.size, (model.freq_hz, fit.freq_hz)
    ef = np.abs(fit.freq_hz / model.freq_hz - 1)
    resolved = 2 * model.zeta * model.freq_hz >= RESOLVED_LINES * spacing_hz
    ez = np.abs(fit.zeta / model.zeta - 1)[resolved]
    return ef, ez


@pytest.fixture(scope="module")
def corpus_fits():
    """Auto-order fits of N_MODELS random structures (2-8 modes in 40-400 Hz) at every corpus
    rate, 2 % noise, 2048-sample periods."""
    rows = []
    for seed in range(N_MODELS):
        fs = SAMPLE_RATES_HZ[seed % 4]
        rng = np.random.default_rng(seed)
        model = random_model(rng)
        f = _lines(fs, 2048)
        h, var = _noisy(model.frf_zoh(f, fs)[:, 0, 0], 0.02, rng)
        rows.append((model, fs / 2048, _fit(f, h, var, _opts(f), f"seed {seed}")))
    return rows


def test_auto_order_recovers_every_mode_of_random_structures(corpus_fits):
    n_modes = [m.freq_hz.size for m, _, _ in corpus_fits]
    assert min(n_modes) <= 3 and max(n_modes) >= 7  # the corpus spans 2-8 modes
    worst_f = worst_z = 0.0
    for model, spacing, fit in corpus_fits:
        ef, ez = _compare(model, fit, spacing)
        worst_f = max(worst_f, ef.max())
        worst_z = max(worst_z, ez.max(initial=0.0))
        assert fit.na >= 2 * model.freq_hz.size
    assert worst_f < 0.005, worst_f
    assert worst_z < 0.25, worst_z


def test_fit_quality_is_reported_and_within_the_noise(corpus_fits):
    for _, _, fit in corpus_fits:
        q = fit.quality()
        # 2 % noise: about 0.17 dB per line in the median, far below the threshold
        assert 0.05 < q["median_db"] < 0.5 and q["max_db"] >= q["median_db"]
        assert q["excess_db"] <= IdentifyOptions().fit_error_max_db
        assert q["modes_hz"].size == q["zeta"].size == q["zeta_hp"].size


def test_damping_agrees_with_the_half_power_bandwidth_where_resolved(corpus_fits):
    # the half-power bandwidth of the measured lines and of the fitted response on the same
    # lines (both biased alike by a neighbouring mode), and of the truth's damping
    pairs = [(z, zh, zf) for _, _, fit in corpus_fits
             for z, zh, zf in zip(fit.zeta, fit.zeta_hp, fit.zeta_hp_fit) if np.isfinite(zh)]
    assert len(pairs) >= 10
    z, zh, zf = np.array(pairs).T
    assert np.all(np.abs(zf / zh - 1) < 0.25), zf / zh
    assert np.median(np.abs(z / zh - 1)) < 0.1


@pytest.mark.parametrize("fs_hz", SAMPLE_RATES_HZ)
def test_exact_frf_gives_the_modes_and_dampings(fs_hz):
    model = random_model(np.random.default_rng(int(fs_hz)), n_modes=6)
    f = _lines(fs_hz, 4096)
    h = model.frf_zoh(f, fs_hz)[:, 0, 0]
    fit = _fit(f, h, np.zeros(f.size), _opts(f))
    ef, ez = _compare(model, fit, fs_hz / 4096)
    assert ef.max() < 1e-4 and np.all(np.abs(fit.zeta / model.zeta - 1) < 0.03)
    assert fit.max_db < 0.3


def _period_average(case):
    """FRF on the excited lines from a periodic record: DFT per period, mean over the periods,
    variance of the mean from the period-to-period scatter."""
    p, n_p = case.period, case.n_periods
    U = np.fft.rfft(case.u[0, :, 0].reshape(n_p, p), axis=1)[:, case.lines]
    Y = np.fft.rfft(case.y[0, :, 0].reshape(n_p, p), axis=1)[:, case.lines]
    Hp = Y / U
    h = Hp.mean(axis=0)
    var = np.sum(np.abs(Hp - h) ** 2, axis=0) / (n_p * (n_p - 1))
    coh = np.abs(h) ** 2 / (np.abs(h) ** 2 + var)  # signal / (signal + noise) of the mean
    return case.lines * case.fs_hz / p, h, var, coh


@pytest.mark.parametrize("seed, fs_hz, kind, f_max_hz", [(201, 1024.0, "acceleration", None),
                                                         (202, 2000.0, "velocity", None),
                                                         (203, 5000.0, "displacement", 150.0)])
def test_multisine_record_with_sensor_noise(seed, fs_hz, kind, f_max_hz):
    case = make_case(seed, fs_hz=fs_hz, excitation="multisine", period=2048, n_samples=8 * 2048,
                     output_kind=kind, noise_rel=0.02)
    f, h, var, coh = _period_average(case)
    opts = _opts(f)
    if f_max_hz:  # a displacement's response sinks into the noise above a few hundred Hz
        opts = dataclasses.replace(opts, fit_f_max_hz=f_max_hz)
    fit = _fit(f, h, var, opts, coh=coh)
    ef, ez = _compare(case.model, fit, fs_hz / 2048)
    assert ef.max() < 0.005 and ez.max(initial=0.0) < 0.25, (ef, ez)


def _four_modes():
    return random_model(np.random.default_rng(7), n_modes=4, f_range_hz=(60.0, 300.0))


def test_too_low_user_order_fails_naming_the_threshold():
    model = _four_modes()
    f = _lines(1000.0, 2048)
    h = model.frf_zoh(f, 1000.0)[:, 0, 0]
    with pytest.raises(IdentificationError, match=r"fit_error_max_db = 3") as err:
        _fit(f, h, np.zeros(f.size), _opts(f, fit_nb=4, fit_na=4), "configuration 1 loop tip")
    assert "configuration 1 loop tip" in str(err.value) and "fit_na" in str(err.value)
    fit = _fit(f, h, np.zeros(f.size), _opts(f, fit_nb=8, fit_na=8))  # the modes' order passes
    assert fit.freq_hz.size == 4 and fit.excess_db < 3.0


def test_one_configuration_weight_covers_an_unmodelled_mode():
    model = _four_modes()
    fs = 1000.0
    f = _lines(fs, 2048)
    rng = np.random.default_rng(3)
    h_true = model.frf_zoh(f, fs)[:, 0, 0]
    h, var = _noisy(h_true, 0.01, rng)
    # a user order that leaves out one mode, accepted by a lax threshold
    opts = _opts(f, fit_nb=6, fit_na=6, fit_error_max_db=100.0)
    fit = _fit(f, h, var, opts)
    assert fit.freq_hz.size == 3
    missing = [fk for fk in model.freq_hz if np.min(np.abs(fit.freq_hz / fk - 1)) > 0.01]
    assert len(missing) == 1
    coh = np.full((1, f.size), 0.99)
    out = _identify_axis(f, h[None], coh, np.ones(f.size, bool), "tip", opts, [_Done(fit)])
    w_m = np.abs(frequency_response(out["W_m"], f))
    resid = np.abs(h_true / frequency_response(fit.model, f) - 1)  # against the truth
    near = np.abs(f / missing[0] - 1) < 0.02
    assert resid[near].max() > 0.5  # the unmodelled mode is a large model error ...
    assert np.all(w_m[near] >= resid[near])  # ... and W_m covers it
    assert np.all(w_m >= 0.999 * opts.uncertainty_floor)
    assert out["fit_quality"][0]["max_db"] == out["fit_error_db"][0] > 3.0


def test_one_configuration_weight_is_never_vacuous():
    model = _four_modes()
    f = _lines(2000.0, 2048)
    h = model.frf_zoh(f, 2000.0)[:, 0, 0]
    opts = _opts(f)
    fit = _fit(f, h, np.zeros(f.size), opts)
    assert fit.max_db < 0.05  # exact data, exact fit: the residual alone would give W_m ~ 0
    out = _identify_axis(f, h[None], np.full((1, f.size), 0.99), np.ones(f.size, bool), "tip",
                         opts, [_Done(fit)])
    w_m = np.abs(frequency_response(out["W_m"], f))
    assert w_m.min() >= 0.999 * opts.uncertainty_floor


def _real_poles_hz(G):
    p = np.asarray(G.poles())
    return np.sort(np.abs(p[np.abs(p.imag) < 1e-9 * np.abs(p)].real)) / (2 * np.pi)


def test_sensor_high_pass_only_where_the_data_show_one():
    fs = 1024.0
    model = random_model(np.random.default_rng(11), n_modes=3, f_range_hz=(40.0, 200.0))
    period = 4096
    k = np.arange(int(np.ceil(5.0 * period / fs)), int(0.45 * period) + 1)
    f = k * fs / period
    h = model.frf_zoh(f, fs)[:, 0, 0]
    s = 2j * np.pi * f
    corner_hz = 3.0
    h_hp = h * s / (s + 2 * np.pi * corner_hz)  # a piezo sensor's first-order high-pass
    opts = _opts(f)
    fit_hp = _fit(f, h_hp, np.zeros(f.size), opts)
    low = _real_poles_hz(fit_hp.model)
    assert np.min(np.abs(low / corner_hz - 1)) < 0.05, low
    fit = _fit(f, h, np.zeros(f.size), opts)
    for got in (fit, fit_hp):
        np.testing.assert_allclose(got.freq_hz, model.freq_hz, rtol=1e-3)
    # without a high-pass in the data: no real pole in the band's low end or below it
    assert np.all(_real_poles_hz(fit.model) > 0.5 * f[0]), _real_poles_hz(fit.model)


def test_a_real_pole_collapsing_onto_s_0_is_refused():
    from rrrvib.ident.fitting import _check_real_poles
    import control

    opts = IdentifyOptions()  # fit_f_min_hz 10 Hz: 0.1 Hz is the lowest real pole
    G = control.tf([1.0, 0.0, 0.0], np.polymul([1.0, 2 * np.pi * 1e-3], [1.0, 2.0, 1e4]))
    with pytest.raises(IdentificationError, match=r"lower \[identify\] fit_na and fit_nb"):
        _check_real_poles(G, "configuration 1 axis y", opts)
    ok = control.tf([1.0, 0.0, 0.0], np.polymul([1.0, 2 * np.pi * 3.0], [1.0, 2.0, 1e4]))
    assert _check_real_poles(ok, "configuration 1 axis y", opts)


def test_orders_auto_and_explicit_options():
    from rrrvib.errors import ConfigError

    assert IdentifyOptions().fit_na == 5 == IdentifyOptions().fit_nb  # the twin's
    imported = IdentifyOptions.from_table({"coherence_min": 0.5}, source="import")
    assert imported.fit_na == "auto" == imported.fit_nb and imported.coherence_min == 0.5
    assert IdentifyOptions.from_table(None, source="import").fit_nb == "auto"
    given = IdentifyOptions.from_table({"fit_nb": 7, "fit_na": 8}, source="import")
    assert (given.fit_nb, given.fit_na) == (7, 8)  # the user's orders are honoured
    with pytest.raises(ConfigError, match=r"\[identify\] fit_na must be \"auto\" or an integer"):
        IdentifyOptions.from_table({"fit_na": "five"})
    with pytest.raises(ConfigError, match=r"give both orders"):
        IdentifyOptions.from_table({"fit_na": 6}, source="import")
    with pytest.raises(ConfigError, match=r"fit_error_max_db must be"):
        dataclasses.replace(IdentifyOptions(), fit_error_max_db=0.0)


@pytest.mark.parametrize("seed, fs_hz, n_samples", [(303, 2000.0, 16384), (305, 1000.0, 8192)])
def test_random_record_through_the_local_polynomial_estimate(seed, fs_hz, n_samples):
    from rrrvib.signal import frf_lpm

    case = make_case(seed, fs_hz=fs_hz, excitation="random", period=None, n_samples=n_samples,
                     noise_rel=0.01)
    opts = IdentifyOptions(f_min_hz=15.0, f_max_hz=0.45 * fs_hz, fit_f_min_hz=20.0,
                           fit_f_max_hz=0.45 * fs_hz, fit_nb="auto", fit_na="auto")
    f, H, coh, var = frf_lpm(case.u[0, :, 0], case.y[0, :, 0], fs_hz,
                             bandwidth=opts.lpm_bandwidth, order=opts.lpm_order,
                             f_min_hz=opts.f_min_hz, f_max_hz=opts.f_max_hz)
    band = (f >= opts.fit_f_min_hz) & (f <= opts.fit_f_max_hz)
    fit = _fit_config(f, H, coh, var, band, "case", opts)
    ef, ez = _compare(case.model, fit, fs_hz / n_samples)
    assert ef.max() < 0.005 and ez.max(initial=0.0) < 0.25, (ef, ez)
