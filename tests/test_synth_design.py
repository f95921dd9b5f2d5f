"""Compensator design on the representative plant: specs in discrete time, generalized plant."""

import numpy as np
import control as ct
import pytest

from rrrvib.analysis import discretize_plant, mode_of
from rrrvib.synth.design import design_compensator, perturb_mode
from rrrvib.synth.auto import resolve_defaults
from rrrvib.synth.options import SynthOptions
from rrrvib.synth.genplant import mixed_sensitivity_plant
from rrrvib.synth.reduce import balanced_truncation, hankel_singular_values
from plants import bandpass_ba, perturbed_plants, representative_uncertainty_weight, tip_plant
from rrrvib.synth.verify import closed_loop
from rrrvib.specs import Specs
from rrrvib.errors import ConfigError

FS = 1000.0


@pytest.fixture(scope="module")
def design():
    return design_compensator(tip_plant(), bandpass_ba(FS), representative_uncertainty_weight(),
                              FS, solver="riccati")


def test_default_weights_meet_paper_specs_in_discrete_time(design):
    m = design.margins
    assert design.C_d.isdtime(strict=True) and design.K_impl.dt == pytest.approx(1e-3)
    assert abs(m.pm_deg) >= 30.0
    assert m.s_at_db <= -14.0
    assert m.s_max_db <= 7.0
    assert design.passed
    assert design.robust_stability["wm_t_peak"] < 1.0


def test_loop_recomputed_independently(design):
    # closed-loop poles of the sampled plant with K_impl, u = K_impl y, from scratch
    Pd = ct.c2d(tip_plant(), 1.0 / FS, "zoh")
    cl = ct.feedback(Pd, design.K_impl, sign=+1)
    assert np.max(np.abs(cl.poles())) < 1.0
    # |S| at the mode straight from the frequency response
    z = np.exp(2j * np.pi * design.mode_freq_hz / FS)
    S = 1.0 / (1.0 - complex(Pd(z)) * complex(design.K_impl(z)))
    assert 20 * np.log10(abs(S)) == pytest.approx(design.margins.s_at_db, abs=1e-6)


def test_compensator_damps_the_mode_and_stays_out_of_motion_band(design):
    Pd = discretize_plant(tip_plant(), 1.0 / FS)
    s = np.log(ct.feedback(Pd, design.K_impl, sign=+1).poles().astype(complex)) * FS
    near = [(-x.real / abs(x)) for x in s if x.imag > 0 and 25 < abs(x) / (2 * np.pi) < 31]
    _, zeta_ol = mode_of(tip_plant(), 28.0)
    assert min(near) > 2.0 * zeta_ol          # the mode is damped, not cancelled
    k = np.abs(design.K_impl(np.exp(2j * np.pi * np.array([3.0, 5.0, 28.0]) / FS)))
    assert k[0] < 0.05 * k[2] and k[1] < 0.1 * k[2]


def test_perturbed_plants_stable(design):
    assert len(design.perturbed) == 8
    for p in design.perturbed:
        assert p["stable"], p
        assert abs(p["pm_deg"]) > 20.0
        assert p["s_mode_db"] < -10.0
    # the physical perturbations of the link give the same verdict
    for desc, G in perturbed_plants():
        Pd = discretize_plant(G, 1.0 / FS)
        assert np.max(np.abs(ct.feedback(Pd, design.K_impl, sign=+1).poles())) < 1.0, desc


def test_genplant_closed_loop_equals_weighted_sensitivities(design):
    gp = design.genplant
    K = ct.ss(-1.0 * design.C_d)
    CL = closed_loop(gp, K, 1, 1)
    Wp, Wu, Wt = (ct.c2d(design.weights[k], 1.0 / FS, "tustin",
                         prewarp_frequency=2 * np.pi * design.mode_freq_hz)
                  for k in ("W_p", "W_u", "W_t"))
    PF = design.P_d * design.F_d
    for f in (5.0, 27.0, 28.0, 60.0, 180.0):
        z = np.exp(2j * np.pi * f / FS)
        L = -complex(PF(z)) * complex(K(z))
        S = 1.0 / (1.0 + L)
        T = 1.0 - S
        want = np.array([complex(Wp(z)) * S, complex(Wu(z)) * complex(K(z)) * S,
                         complex(Wt(z)) * T])
        got = np.asarray(CL(z))[:, 0]
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-9)


def test_genplant_wiring_small_continuous_example():
    s = ct.tf("s")
    G, F = 2.0 / (s + 1.0), 3.0 / (s + 4.0)
    Wp, Wu, Wt = (s + 2.0) / (s + 0.1), ct.tf([0.5], [1.0]), (s + 1.0) / (0.1 * s + 2.0)
    gp = mixed_sensitivity_plant(G, F, Wp, Wu, Wt)
    assert gp.input_labels == ["d", "u"] and gp.output_labels == ["z_p", "z_u", "z_t", "v"]
    K = ct.ss(ct.tf([-1.5, -1.0], [1.0, 5.0]))
    CL = closed_loop(gp, K, 1, 1)
    for w in (0.3, 2.0, 11.0):
        x = 1j * w
        S = 1.0 / (1.0 - complex(F(x) * G(x) * K(x)))
        want = [complex(Wp(x)) * S, complex(Wu(x) * K(x)) * S, complex(Wt(x)) * (1 - S)]
        np.testing.assert_allclose(np.asarray(CL(x))[:, 0], want, rtol=1e-10)


def test_gamma_is_the_verified_norm(design):
    rec = design.verification["genplant_check"]
    assert rec["ok"] and rec["stable"]
    assert design.gamma == pytest.approx(rec["norm"])
    # a frequency sweep of the closed loop never exceeds gamma and comes within 1 % of it
    CL = closed_loop(design.genplant, ct.ss(-1.0 * design.C_d), 1, 1)
    f = np.geomspace(0.5, 499.0, 4000)
    H = CL(np.exp(2j * np.pi * f / FS))
    peak = max(np.linalg.norm(H[:, :, k], 2) for k in range(f.size))
    # hinf_norm (tol 1e-6) certifies that H((1 + 2 tol) gamma) has no imaginary eigenvalue
    assert peak <= design.gamma * (1 + 2e-6)
    assert peak >= 0.99 * design.gamma


def test_perturb_mode_moves_only_the_mode():
    G = tip_plant()
    Gp = perturb_mode(G, 28.0, 1.03, 2.0, 1.2)
    f0, z0 = mode_of(G, 28.0)
    f1, z1 = mode_of(Gp, 28.0)
    assert f1 == pytest.approx(1.03 * f0, rel=1e-6)
    assert z1 == pytest.approx(2.0 * z0, rel=1e-6)
    x = 2j * np.pi * 2000.0
    assert abs(complex(Gp(x)) / complex(G(x))) == pytest.approx(1.2, rel=2e-3)


def test_config_rejects_unknown_keys_and_fills_defaults():
    opts = SynthOptions.from_table({"wp_s_peak_db": -18.0})
    assert opts.wp_s_peak_db == -18.0 and opts.wu_low_hz == SynthOptions().wu_low_hz == "auto"
    # "auto" on the twin's data: the twin's value
    resolved, _, _ = resolve_defaults(opts, Specs(), tip_plant())
    assert resolved.wu_low_hz == 20.0 and resolved.wp_s_peak_db == -18.0
    with pytest.raises(ConfigError, match=r"\[synth\] wp_s_peek_db: unknown key \(did you "
                                          r"mean wp_s_peak_db\?\)"):
        SynthOptions.from_table({"wp_s_peek_db": -18.0})
    with pytest.raises(ConfigError, match=r"\[synth\] s_peak_db: unknown key; it is now "
                                          r"\[synth\] wp_s_peak_db"):
        SynthOptions.from_table({"s_peak_db": -18.0})
    with pytest.raises(ConfigError, match="solver must be one of 'lmi', 'riccati'"):
        SynthOptions.from_table({"solver": "magic"})


def _peaked_uncertainty_weight():
    """A 5-state bound of the identified kind: lead-lag plus resonant sections at 47, 180 Hz."""
    s = ct.tf("s")
    W = 0.02 * (s / (2 * np.pi * 10) + 1) / (s / (2 * np.pi * 600) + 1)
    for f0, zz, zp in ((47.0, 0.3, 0.15), (180.0, 0.2, 0.05)):
        w0 = 2 * np.pi * f0
        W = W * (s ** 2 + 2 * zz * w0 * s + w0 ** 2) / (s ** 2 + 2 * zp * w0 * s + w0 ** 2)
    return W


def test_robustness_weight_bounds_the_identified_weight_with_fewer_states():
    from rrrvib.synth.weights import robustness_weight
    W_m = _peaked_uncertainty_weight()
    np.testing.assert_allclose(np.abs(robustness_weight(W_m, 0.5, 0)(2j * np.pi * 28.0)),
                               0.5 * abs(W_m(2j * np.pi * 28.0)), rtol=1e-12)
    W_t = robustness_weight(W_m, 1.0, 2, band_hz=(1.0, 490.0))
    assert ct.ss(W_t).nstates <= 2 < ct.ss(W_m).nstates
    f = np.geomspace(1.0, 490.0, 79193)         # not the grid of the fit
    ratio = np.abs(W_t(2j * np.pi * f)) / np.abs(W_m(2j * np.pi * f))
    assert ratio.min() > 1.0 - 1e-6
    # discretised by Tustin at 1 kHz (prewarped at 28 Hz), it bounds W_m up to Nyquist
    from rrrvib.synth.design import _prewarp_alpha
    from rrrvib.synth.verify import bilinear_c2d
    alpha = _prewarp_alpha(28.0, 1e-3)
    W_d = bilinear_c2d(ct.ss(robustness_weight(W_m, 1.0, 2, (1.0, 499.5), (alpha, 1e-3))),
                       alpha, 1e-3)
    f = np.geomspace(1.0, 499.5, 79193)
    ratio = np.abs(W_d(np.exp(2j * np.pi * f * 1e-3))) / np.abs(W_m(2j * np.pi * f))
    assert ratio.min() > 1.0 - 1e-6
    # no reduction to gain: a weight of at most `order` states is used as it is
    W_1 = ct.tf([0.2, 2.0], [0.001, 1.0])
    W_1t = robustness_weight(W_1, 0.5, 2)
    assert ct.ss(W_1t).nstates == 1
    np.testing.assert_allclose(np.abs(W_1t(2j * np.pi * f[::97])),
                               0.5 * np.abs(W_1(2j * np.pi * f[::97])), rtol=1e-12)
    with pytest.raises(ValueError, match="order"):
        robustness_weight(W_m, 1.0, -1)
    with pytest.raises(ValueError, match="order"):
        robustness_weight(W_m, 1.0, True)
    # a 2-state W_m with order 2 is kept, yet still bounds W_m after the frequency warping
    w0 = 2 * np.pi * 180.0
    W_2 = ct.tf([0.1, 0.1 * 0.6 * w0, 0.1 * w0 ** 2], [1.0, 0.1 * w0, w0 ** 2])
    W_d = bilinear_c2d(ct.ss(robustness_weight(W_2, 1.0, 2, (1.0, 499.5), (alpha, 1e-3))),
                       alpha, 1e-3)
    ratio = np.abs(W_d(np.exp(2j * np.pi * f * 1e-3))) / np.abs(W_2(2j * np.pi * f))
    assert ratio.min() > 1.0 - 1e-6
    with pytest.raises(ValueError, match="Nyquist"):
        robustness_weight(W_m, 1.0, 2, (1.0, 500.0), (alpha, 1e-3))
    with pytest.raises(ValueError, match="stable"):
        robustness_weight(ct.tf([1.0, 1.0], [1.0, 0.0, w0 ** 2]), 1.0, 1)
    with pytest.raises(ConfigError, match="wt_order"):
        SynthOptions.from_table({"wt_order": -2})
    with pytest.raises(ConfigError, match="wt_order"):
        SynthOptions.from_table({"wt_order": True})


def test_design_plant_order_drops_with_the_low_order_weight():
    from rrrvib.synth.design import generalized_plant
    W_m = _peaked_uncertainty_weight()
    n_m = ct.ss(W_m).nstates
    gp_full, _ = generalized_plant(tip_plant(), bandpass_ba(FS), W_m, FS, SynthOptions(wt_order=0))
    gp_low, _ = generalized_plant(tip_plant(), bandpass_ba(FS), W_m, FS, SynthOptions(wt_order=1))
    assert n_m == 5 and gp_full.nstates - gp_low.nstates == n_m - 1


def test_balanced_truncation_matches_slycot_and_keeps_specs(design):
    import slycot

    C = design.C_d
    hsv = hankel_singular_values(C)
    # slycot ab09ad, discrete, balancing-free square-root truncation to the same order
    n = C.nstates
    out = slycot.ab09ad("D", "B", "N", n, 1, 1, np.asarray(C.A), np.asarray(C.B),
                        np.asarray(C.C), nr=12)
    Nr, Ar, Br, Cr, hsv_ref = out
    np.testing.assert_allclose(hsv[:12], hsv_ref[:12], rtol=1e-6)
    Cr_mine, _ = balanced_truncation(C, 12)
    ref = ct.ss(Ar, Br, Cr, np.asarray(C.D), C.dt)
    f = np.geomspace(1.0, 499.0, 200)
    z = np.exp(2j * np.pi * f / FS)
    np.testing.assert_allclose(Cr_mine(z), ref(z), rtol=1e-6, atol=1e-9)
    # error bound: 2 * sum of the discarded Hankel singular values
    err = np.max(np.abs(Cr_mine(z) - C(z)))
    assert err <= 2 * np.sum(hsv[12:]) * (1 + 1e-9)


def test_reduced_design_verified():
    r = design_compensator(tip_plant(), bandpass_ba(FS), representative_uncertainty_weight(),
                           FS, SynthOptions(reduce_order=12), solver="riccati")
    assert r.order == 12 and r.info["full_order"] > 12
    assert r.verification["loop_stable"]
    assert abs(r.margins.pm_deg) >= 30.0 and r.margins.s_at_db <= -14.0
    assert r.margins.s_max_db <= 7.0


def test_weight_center_is_the_middle_of_the_set_first_modes():
    import control as ct

    from rrrvib.synth.design import weight_center_hz

    def mode(f_hz, zeta=0.02):
        w = 2 * np.pi * f_hz
        return ct.tf([w ** 2], [1, 2 * zeta * w, w ** 2])

    G_set = [mode(27.6), mode(28.4), mode(28.0) * mode(180.0)]
    assert weight_center_hz(SynthOptions(), 28.3, G_set) == 28.3
    assert abs(weight_center_hz(SynthOptions(wp_center="set"), 28.3, G_set) - 28.0) < 1e-9
    with pytest.raises(ValueError, match="wp_center"):
        SynthOptions.from_table({"wp_center": "mean"})


def test_closed_loop_modes_recorded_and_damped(design):
    # every recorded dominant mode is a pole of the sampled loop computed from scratch, and
    # the spec judges the smallest damping ratio among them
    Pd = ct.c2d(tip_plant(), 1.0 / FS, "zoh")
    z = ct.feedback(Pd, design.K_impl, sign=+1).poles()
    rec = design.verification["closed_loop_modes"]
    assert rec["nominal"], rec
    for md in rec["nominal"]:
        zm = np.exp(complex(*md["pole"]) / FS)
        assert np.min(np.abs(z - zm)) < 1e-8
        s = np.log(zm) * FS
        assert md["zeta"] == pytest.approx(-s.real / abs(s), rel=1e-9)
        assert 15.0 <= md["freq_hz"] <= 60.0
    zeta = min(md["zeta"] for md in rec["nominal"])
    spec = design.specs["closed_loop_zeta"]
    assert spec["value"] == pytest.approx(zeta) and spec["limit"] == Specs().cl_zeta_min
    _, zeta_ol = mode_of(tip_plant(), 28.0)
    assert spec["ok"] and zeta > 3.0 * zeta_ol


def test_design_on_a_64_configuration_identification_matches_riccati():
    """The y loop identified on the twin's linearised 8 x 8 (q2, q3) grid
    (``tools/grid_identification.py 8 OUT.h5 --design-npz``): its mixed-sensitivity plant has an
    LQG-balancing Riccati solution ``Qf`` singular to rounding (eigenvalues 3e-22 .. 7), where
    skipping the balancing left ``|B| ~ 0.1``, ``|C| ~ 2e3`` and both SDP engines failed. The
    LMI design must be verified on all 64 fits and reach slycot's optimal gamma within 1 %."""
    from pathlib import Path

    from rrrvib.synth.lmi import _scaled_problem

    z = np.load(Path(__file__).parent / "data" / "design_64_configurations.npz")
    G_nom, W_m = ct.tf(z["num"], z["den"]), ct.tf(z["wm_num"], z["wm_den"])
    fits = [ct.tf(b, a) for b, a in zip(z["fit_num"], z["fit_den"])]
    F_ba, fs = (z["b"], z["a"]), float(z["fs_hz"])
    assert len(fits) == 64 and z["q_config_rad"].shape == (64, 3)
    lmi = design_compensator(G_nom, F_ba, W_m, fs, G_set=fits, solver="lmi")
    ric = design_compensator(G_nom, F_ba, W_m, fs, G_set=fits, solver="riccati")
    assert lmi.passed and ric.passed
    assert lmi.info["steps"][0]["engine"] == "ipm" and lmi.info["steps"][0]["status"] == "optimal"
    assert lmi.info["gamma_lmi"] == pytest.approx(ric.info["gamma_opt"], rel=0.01)
    assert len(lmi.perturbed) >= 64 and all(p["stable"] for p in lmi.perturbed)
    assert abs(lmi.margins.pm_deg) >= 30.0 and lmi.robust_stability["wm_t_peak"] < 1.0
    # the LMIs are solved on a plant whose B and C are on one scale (LQG balanced)
    plant = _scaled_problem(lmi.genplant, 1, 1, None, True).plant
    A, B, C, _ = plant.matrices()
    assert 0.1 < np.abs(B).max() / np.abs(C).max() < 10.0
