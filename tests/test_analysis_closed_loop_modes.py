"""Closed-loop modes and their dominance in force -> tip, against closed-form loops."""

import numpy as np
import control as ct
import pytest

from rrrvib.analysis.closed_loop_modes import closed_loop_modes, dominant_modes, min_dominant_zeta
from rrrvib.analysis.freqresp import freqresp_points

M, C, K = 2.0, 3.0, 2.0 * (2 * np.pi * 28.0) ** 2     # kg, N s/m, N/m


def _accel_plant(m, c, k):
    """Force [N] -> acceleration [m/s^2] of a mass-spring-damper: ``s^2 / (m s^2 + c s + k)``."""
    return ct.tf([1.0, 0.0, 0.0], [m, c, k])


def test_acceleration_and_velocity_feedback_gives_the_closed_form_loop():
    # u = -(m_a + c_v / s) y: an added mass m_a and a damper c_v, so that
    # y / d = s^2 / ((M + m_a) s^2 + (C + c_v) s + K) (and a pole at 0 with zero residue)
    m_a, c_v = 0.5, 40.0
    K_impl = ct.tf([-m_a, -c_v], [1.0, 0.0])
    modes = closed_loop_modes(_accel_plant(M, C, K), K_impl, band_hz=(10.0, 60.0))
    Mt, Ct = M + m_a, C + c_v
    wn, zeta = np.sqrt(K / Mt), Ct / (2 * np.sqrt(K * Mt))
    assert len(modes) == 1
    md = modes[0]
    assert md.freq_hz == pytest.approx(wn / (2 * np.pi), rel=1e-10)
    assert md.zeta == pytest.approx(zeta, rel=1e-10)
    p = wn * (-zeta + 1j * np.sqrt(1 - zeta ** 2))
    r = p * p / (Mt * (p - np.conj(p)))                # residue of s^2 / (Mt (s - p)(s - p*))
    assert abs(md.residue - r) < 1e-9 * abs(r)
    assert md.contribution == pytest.approx(abs(r) / (zeta * wn), rel=1e-10)
    assert md.dominant and md.relative == pytest.approx(1.0)
    assert min_dominant_zeta(modes) == pytest.approx(zeta, rel=1e-10)


def test_discrete_loop_maps_poles_exactly_and_weighs_a_weak_mode_out():
    # two modes in parallel: a loud one at 28 Hz (zeta 0.05), a barely observable lightly
    # damped one at 40 Hz (zeta 0.005, 1e-4 of the gain); K = 0, so the closed loop is the
    # ZOH plant and its poles are exp(p dt)
    fs = 1000.0
    loud = _accel_plant(1.0, 2 * 0.05 * 2 * np.pi * 28.0, (2 * np.pi * 28.0) ** 2)
    weak = 1e-4 * _accel_plant(1.0, 2 * 0.005 * 2 * np.pi * 40.0, (2 * np.pi * 40.0) ** 2)
    G = loud + weak
    K0 = ct.ss([], [], [], [[0.0]], 1.0 / fs)
    modes = closed_loop_modes(G, K0)                  # continuous G: discretised at K's dt
    f = np.array([m.freq_hz for m in modes])
    z = np.array([m.zeta for m in modes])
    assert f == pytest.approx([28.0, 40.0], rel=1e-9)
    assert z == pytest.approx([0.05, 0.005], rel=1e-7)
    assert [m.dominant for m in modes] == [True, False]
    assert modes[1].relative < 1e-3
    assert min_dominant_zeta(modes) == pytest.approx(0.05, rel=1e-7)
    assert dominant_modes(modes) == [modes[0]]
    # the contribution is the mode's term of |T_dy| at its damped frequency: the FRF of the
    # lightly damped loud mode there, within the other terms' share
    wd = 2 * np.pi * 28.0 * np.sqrt(1 - 0.05 ** 2)
    Gd = ct.c2d(ct.ss(G), 1.0 / fs, "zoh")
    h = abs(freqresp_points(Gd, wd / (2 * np.pi)))
    assert modes[0].contribution == pytest.approx(h, rel=0.05)


def test_no_mode_in_the_band_is_no_dominant_mode():
    modes = closed_loop_modes(_accel_plant(M, C, K), ct.tf([0.0], [1.0]), band_hz=(100.0, 200.0))
    assert len(modes) == 1 and not modes[0].dominant and np.isnan(modes[0].relative)
    assert np.isnan(min_dominant_zeta(modes))


def test_discrete_plant_with_continuous_compensator_is_refused():
    Gd = ct.c2d(ct.ss(_accel_plant(M, C, K)), 1e-3, "zoh")
    with pytest.raises(ValueError, match="discrete G"):
        closed_loop_modes(Gd, ct.tf([1.0], [1.0]))
