"""The loop checks of rrrvib.analysis against closed-loop poles, dlsim and exact margins."""

import numpy as np
import control as ct
import pytest
from scipy import signal

from rrrvib.validate.experiments import psd, psd_peak_reduction
from rrrvib.analysis import (closed_loop_poles, count_unstable_poles, encirclements,
                             freqresp_points, judge_loop, loop_margins, loop_points,
                             margins_row, nyquist_check, parametric_loop)
from rrrvib.specs import Specs

FS = 1000.0
DT = 1.0 / FS


def two_mode_plant(f1=28.0, f2=180.0, z1=0.02, z2=0.02):
    """Accelerance-like plant s^2 (r1 / (s^2 + 2 z1 w1 s + w1^2) + r2 / (...)) + high-pass."""
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    m1 = ct.tf([0.2, 0, 0], [1, 2 * z1 * w1, w1 ** 2])
    m2 = ct.tf([0.05, 0, 0], [1, 2 * z2 * w2, w2 ** 2])
    hp = ct.tf([1, 0], [1, 2 * np.pi * 3.0])
    return ct.ss((m1 + m2) * hp)


def velocity_feedback(c):
    """K = c T / (z - 0.98) times a 2nd-order Butterworth bandpass 15-60 Hz (u = K y)."""
    b, a = signal.butter(2, [15.0, 60.0], btype="bandpass", fs=FS)
    return ct.ss(c * ct.tf([DT], [1.0, -0.98], DT) * ct.tf(b, a, DT))


def test_freqresp_points_matches_control():
    P = two_mode_plant()
    K = velocity_feedback(-5.0)
    f = np.array([1.0, 10.0, 27.9, 28.0, 100.0, 499.0])
    ref_p = np.array([complex(P(2j * np.pi * x)) for x in f])
    ref_k = np.array([complex(K(np.exp(2j * np.pi * x * DT))) for x in f])
    np.testing.assert_allclose(freqresp_points(P, f), ref_p, rtol=1e-9)
    np.testing.assert_allclose(freqresp_points(K, f), ref_k, rtol=1e-7, atol=1e-14)


@pytest.mark.parametrize("c", [-40.0, -20.0, -5.0, 5.0, 20.0, 60.0, 200.0, 600.0])
def test_nyquist_agrees_with_closed_loop_poles(c):
    P_d = ct.c2d(two_mode_plant(), DT, "zoh")
    K = velocity_feedback(c)
    f, L = parametric_loop(P_d, K, FS)
    n_ol = count_unstable_poles(P_d) + count_unstable_poles(K)
    ny = nyquist_check(L, n_ol)
    poles = closed_loop_poles(P_d, K)
    n_out = int(np.sum(np.abs(poles) > 1.0))
    assert ny["resolved"]
    assert ny["n_closed_loop_unstable"] == n_out
    assert ny["stable"] == (n_out == 0)


def test_gain_sweep_finds_both_stable_and_unstable_loops():
    # the parametrised cases above must not all be on one side of the boundary
    P_d = ct.c2d(two_mode_plant(), DT, "zoh")
    verdicts = {c: bool(np.max(np.abs(closed_loop_poles(P_d, velocity_feedback(c)))) < 1)
                for c in (-20.0, 600.0)}
    assert verdicts == {-20.0: True, 600.0: False}


def test_encirclements_of_a_circle():
    theta = np.linspace(0, np.pi, 400)
    # 1 + L = 0.5 + exp(j m theta) winds m times round the origin on the full contour
    for m in (1, 2, 3):
        n, step, resid = encirclements(0.5 + np.exp(1j * m * theta))
        assert n == m and resid < 1e-9
        n, _, _ = encirclements(0.5 + np.exp(-1j * m * theta))
        assert n == -m
    n, _, _ = encirclements(2.0 + np.exp(2j * theta))
    assert n == 0


def test_margins_on_points_agree_with_the_refined_model_margins():
    # the table's figures interpolate between points; the model's are refined on the exact loop
    P_d = ct.c2d(two_mode_plant(), DT, "zoh")
    for c, pm_ref in ((-20.0, None), (-400.0, 56.887), (-800.0, 28.109)):
        K = velocity_feedback(c)
        f, L = parametric_loop(P_d, K, FS, n_points=20000)
        mine = margins_row(f, L)
        ref = loop_margins(ct.ss(-1.0 * (P_d * K)), np.geomspace(0.05, 499.9, 20000))
        if pm_ref is None:                       # |L| < 1 everywhere: no gain crossover
            assert np.isinf(ref.pm_deg) and np.isinf(mine["pm_deg"])
        else:
            assert abs(ref.pm_deg) == pytest.approx(pm_ref, abs=1e-3)
            assert mine["pm_deg"] == pytest.approx(abs(ref.pm_deg), abs=0.05)
        assert mine["gm_db"] == pytest.approx(ref.gm_db, abs=0.05)
        assert mine["s_max_db"] == pytest.approx(ref.s_max_db, abs=0.05)


def test_phase_margin_of_a_known_loop():
    # L = k / (s (s + 1)) with k = 1: crossover at w^4 + w^2 = 1, PM = 180 - 90 - atan(w)
    wc = np.sqrt((np.sqrt(5) - 1) / 2)
    f = np.geomspace(1e-3, 10, 50000)
    s = 2j * np.pi * f
    m = margins_row(f, 1.0 / (s * (s + 1)))
    assert m["pm_deg"] == pytest.approx(90 - np.degrees(np.arctan(wc)), abs=1e-3)
    assert m["pm_hz"] == pytest.approx(wc / (2 * np.pi), rel=1e-4)
    assert np.isinf(m["gm_db"])


def test_destabilising_compensator_fails_the_table():
    opts = Specs()
    P_d = ct.c2d(two_mode_plant(), DT, "zoh")
    for c, expect in ((-20.0, True), (600.0, False)):
        K = velocity_feedback(c)
        f, L = parametric_loop(P_d, K, FS)
        row = judge_loop("nominal", f, L, opts)
        assert row["stable"] is expect
        if not expect:
            assert row["passed"] is False
        # the same plant as "measured" points with full coherence
        fm = np.linspace(0, 500, 4097)
        Lm = loop_points(freqresp_points(P_d, fm), fm, K)
        rowm = judge_loop("measured", fm, Lm, opts, reliable=np.ones(fm.size, bool))
        assert rowm["stable"] is expect


def test_unreliable_lines_are_not_judged():
    opts = Specs()
    P_d = ct.c2d(two_mode_plant(), DT, "zoh")
    K = velocity_feedback(-20.0)
    fm = np.linspace(0, 500, 4097)
    Lm = loop_points(freqresp_points(P_d, fm), fm, K)
    row = judge_loop("m", fm, Lm, opts, reliable=np.zeros(fm.size, bool))
    assert row["checks"]["s_max_db"] is None and row["checks"]["s_at_mode_db"] is None
    full = judge_loop("m", fm, Lm, opts, reliable=np.ones(fm.size, bool))
    assert full["checks"]["s_max_db"] is not None


def test_psd_attenuation_matches_sensitivity():
    """Closed loop by control.feedback + dlsim; |S(f1)| from the frequency points."""
    P_d = ct.c2d(two_mode_plant(z1=0.01), DT, "zoh")
    K = velocity_feedback(-20.0)
    rng = np.random.default_rng(5)
    n = 2 ** 16
    w = rng.standard_normal(n)
    # force disturbance through the plant: y_off = P w, y_on = S P w
    y_off = np.asarray(ct.forced_response(P_d, np.arange(n) * DT, w).outputs).ravel()
    cl = ct.feedback(P_d, K, sign=1)                 # y = P w / (1 - P K), u = K y
    y_on = np.asarray(ct.forced_response(cl, np.arange(n) * DT, w).outputs).ravel()
    f, p_off = psd(y_off, FS, 4096)
    _, p_on = psd(y_on, FS, 4096)
    red = psd_peak_reduction(f, p_off, p_on, 28.0, 4.0)
    L = -freqresp_points(P_d, [red["peak_hz"]]) * freqresp_points(K, [red["peak_hz"]])
    s_db = float(-20 * np.log10(abs(1 + L[0])))
    assert s_db < -5.0                     # the loop really attenuates the mode
    assert red["reduction_db"] == pytest.approx(-s_db, abs=1.5)
