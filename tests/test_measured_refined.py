"""The Nyquist count on a measured FRF whose lines are coarser than a resonance: the gaps filled
by the identified model's shape, checked against the closed-loop poles of the sampled plant."""

from __future__ import annotations

import numpy as np
import control as ct
import pytest

from rrrvib.analysis.freqresp import freqresp_points
from rrrvib.analysis.loop import closed_loop_poles
from rrrvib.analysis.lti import discretize_plant
from rrrvib.analysis.measured import judge_measured, refined_loop
from rrrvib.specs import Specs

FS = 1000.0


def _plant(f0=100.3, zeta=1e-3, f_bg=260.0):
    """Acceleration of two modes: a sharp one (half-power width 0.2 Hz) and a damped one."""
    def mode(f, z, g):
        w = 2 * np.pi * f
        return ct.tf([g, 0.0, 0.0], [1.0, 2 * z * w, w * w])
    return mode(f0, zeta, 1.0) + mode(f_bg, 0.05, 0.5)


def _lines():
    return np.arange(1.0, 0.5 * FS, 1.0)  # 1 Hz lines, 5 times the resonance's width


#: closed loop stable for -0.1 and -0.03, unstable for the others (its poles)
@pytest.mark.parametrize("gain", [-1.0, -0.3, -0.1, -0.03, 0.03, 0.3])
def test_filled_nyquist_count_matches_the_closed_loop_poles(gain):
    P_d = discretize_plant(ct.ss(_plant()), 1.0 / FS)
    # a compensator acting near the mode: gain times a band-pass at 100 Hz
    K = gain * ct.ss(ct.c2d(ct.tf([2 * np.pi * 20.0, 0.0],
                                  [1.0, 2 * np.pi * 20.0, (2 * np.pi * 100.0) ** 2]),
                            1.0 / FS, "tustin"))
    f = _lines()
    P = freqresp_points(P_d, f)
    plain, _ = judge_measured("x", f, P, K, Specs(), mode_ref_hz=100.3)
    assert not plain["nyquist_resolved"]  # the lines alone cannot count
    row, _ = judge_measured("x", f, P, K, Specs(), mode_ref_hz=100.3, model=P_d)
    assert row["nyquist_filled_gaps"] >= 1 and row["nyquist_resolved"]
    stable = bool(np.max(np.abs(closed_loop_poles(P_d, K))) < 1.0)
    assert stable == (gain in (-0.1, -0.03))  # both verdicts are exercised
    assert row["stable"] == stable
    # margins and |S| stay those of the lines
    for k in ("pm_deg", "s_max_db", "s_at_mode_db"):
        assert row[k] == plain[k] or (np.isnan(row[k]) and np.isnan(plain[k]))


def test_a_model_that_misses_the_measurement_fills_nothing():
    P_d = discretize_plant(ct.ss(_plant()), 1.0 / FS)
    wrong = discretize_plant(ct.ss(_plant(f0=102.0)), 1.0 / FS)  # its mode 1.7 % off
    K = ct.ss(ct.tf([-0.5], [1.0], 1.0 / FS))
    f = _lines()
    P = freqresp_points(P_d, f)
    f_all, L_all, n = refined_loop(f, P, K, wrong)
    assert n == 0 and f_all.size == f.size
    row, _ = judge_measured("x", f, P, K, Specs(), mode_ref_hz=100.3, model=wrong)
    assert not row["nyquist_resolved"] and not row["stable"]


def test_filled_points_follow_the_model_between_the_lines():
    P_d = discretize_plant(ct.ss(_plant()), 1.0 / FS)
    K = ct.ss(ct.tf([-0.5], [1.0], 1.0 / FS))
    f = _lines()
    # a measurement 10 % above the model with a 5 degree lag: c is constant, so the filled
    # points are the model times c exactly
    c = 1.1 * np.exp(-1j * np.radians(5.0))
    f_all, L_all, n = refined_loop(f, c * freqresp_points(P_d, f), K, P_d)
    assert n >= 1
    inner = ~np.isin(f_all, f)
    expect = -c * freqresp_points(P_d, f_all[inner]) * freqresp_points(K, f_all[inner])
    np.testing.assert_allclose(L_all[inner], expect, rtol=1e-9)
