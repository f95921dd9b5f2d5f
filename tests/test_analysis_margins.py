"""loop_margins against control.stability_margins; nyquist_stable against closed-loop poles."""

import warnings

import numpy as np
import control as ct
import pytest

from rrrvib.analysis import loop_margins, loop_points, nyquist_stable, nyquist_winding

DT = 1e-3


def _loops():
    s = ct.tf("s")
    c1 = 4.0 / (s * (s + 1.0) * (s + 2.0)) * 1.0  # classic: PM ~ 27 deg, GM 3.5 dB
    c2 = 50.0 * (s + 3.0) / ((s + 1.0) * (s**2 + 2 * 0.1 * 10 * s + 100.0))
    d1 = ct.c2d(ct.tf([300.0], [1.0, 30.0, 200.0, 0.0]) * 1.0, 0.01, "zoh")
    return [c1, c2, d1]


@pytest.mark.parametrize("k", range(3))
def test_margins_agree_with_python_control(k):
    L = _loops()[k]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, sm, wpc, wgc, wms = ct.stability_margins(L)
    if L.isdtime(strict=True):
        f = np.geomspace(1e-3, 0.4999 / L.dt, 20000)
    else:
        f = np.geomspace(1e-3, 1e3, 20000)
    m = loop_margins(L, f)
    assert m.pm_deg == pytest.approx(pm, abs=1e-5)
    assert m.pm_freq_hz == pytest.approx(wgc / (2 * np.pi), rel=1e-6)
    if np.isfinite(gm):
        assert m.gm_db == pytest.approx(20 * np.log10(gm), abs=1e-5)
    if np.isnan(wpc):
        assert np.isnan(m.gm_freq_hz) and np.isinf(m.gm_db) and np.isinf(gm)
    else:
        assert m.gm_freq_hz == pytest.approx(wpc / (2 * np.pi), rel=1e-6)
    assert m.modulus_margin == pytest.approx(sm, rel=1e-6)
    assert m.s_max_db == pytest.approx(-20 * np.log10(sm), abs=1e-4)


def test_analytic_first_order_loop():
    # L = k / (s + 1): |L| = 1 at w = sqrt(k^2 - 1), PM = 180 - atan(w)
    k = 5.0
    L = ct.tf([k], [1.0, 1.0])
    m = loop_margins(L, np.geomspace(1e-3, 1e3, 5000), s_at_hz=1.0 / (2 * np.pi))
    wc = np.sqrt(k * k - 1)
    assert m.pm_freq_hz == pytest.approx(wc / (2 * np.pi), rel=1e-9)
    assert m.pm_deg == pytest.approx(180.0 - np.degrees(np.arctan(wc)), abs=1e-7)
    assert np.isinf(m.gm_db)
    # |S(j1)| = |(j + 1) / (j + 1 + k)|
    assert m.s_at_db == pytest.approx(20 * np.log10(abs((1j + 1) / (1j + 1 + k))), abs=1e-9)


def test_frequency_points_give_same_margins_as_parametric():
    L = ct.c2d(ct.tf([300.0], [1.0, 30.0, 200.0, 0.0]), 0.01, "zoh")
    f = np.geomspace(0.01, 49.9, 6000)
    pts = np.asarray(L(np.exp(2j * np.pi * f * 0.01)))
    mp = loop_margins(L, f)
    mf = loop_margins(pts, f)
    mfrd = loop_margins(ct.frd(pts, 2 * np.pi * f))
    for m in (mf, mfrd):
        assert m.pm_deg == pytest.approx(mp.pm_deg, abs=0.05)
        assert m.gm_db == pytest.approx(mp.gm_db, abs=0.01)
        assert m.s_max_db == pytest.approx(mp.s_max_db, abs=0.01)


def test_loop_points_sign_convention():
    s = ct.tf("s")
    P = ct.ss(1.0 / (s + 1.0))
    K = ct.ss(ct.tf([-2.0], [1.0]))
    f = np.array([0.1, 1.0])
    np.testing.assert_allclose(loop_points(P(2j * np.pi * f), f, K), 2.0 * P(2j * np.pi * f))


def _poles_stable(L):
    cl = ct.feedback(L, 1)
    p = cl.poles()
    return bool(np.all(np.abs(p) < 1.0)) if L.isdtime(strict=True) else bool(np.all(p.real < 0))


def _n_unstable(L):
    p = L.poles()
    return int(np.sum(np.abs(p) >= 1.0)) if L.isdtime(strict=True) else int(np.sum(p.real >= 0))


CASES = [  # (name, loop, closed loop stable by construction)
    ("stable ct", ct.tf([2.0], [1.0, 3.0, 3.0, 1.0]), True),        # 2/(s+1)^3
    ("unstable ct", ct.tf([10.0], [1.0, 3.0, 3.0, 1.0]), False),    # gain 10 > 8
    ("unstable OL stabilised", ct.tf([2.0, 2.0], [1.0, -1.0]), True),   # CL pole -1/3
    ("unstable OL not stabilised", ct.tf([0.5], [1.0, -1.0]), False),   # CL pole +1/2
    ("discrete stable", ct.c2d(ct.tf([2.0], [1.0, 3.0, 3.0, 1.0]), 0.05, "zoh"), True),
    ("discrete unstable", ct.c2d(ct.tf([12.0], [1.0, 3.0, 3.0, 1.0]), 0.05, "zoh"), False),
    ("discrete lightly damped", ct.c2d(ct.tf([40.0, 0.0], [1.0, 0.4, 400.0]) *
                                       ct.tf([1.0], [0.01, 1.0]), 0.005, "zoh"), True),
    ("discrete lightly damped, wrong sign", ct.c2d(ct.tf([40.0, 0.0], [1.0, 0.4, 400.0]) *
                                                   ct.tf([-1.0], [0.01, 1.0]), 0.005, "zoh"), False),
]


@pytest.mark.parametrize("name,L,expected", CASES, ids=[c[0] for c in CASES])
def test_nyquist_agrees_with_closed_loop_poles(name, L, expected):
    if L.isdtime(strict=True):
        f = np.concatenate([[0.0], np.geomspace(1e-4, 0.5 / L.dt, 20000)])
        pts = L(np.exp(2j * np.pi * f * L.dt))
    else:
        f = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 20000)])
        pts = L(2j * np.pi * f)
    stable = _poles_stable(L)
    assert stable == expected
    assert nyquist_stable(pts, _n_unstable(L)) == stable


def test_nyquist_counts_encirclements():
    # 0.5/(s-1): no encirclement, one unstable CL pole -> winding = P - Z = 1 - 1 = 0
    L = ct.tf([0.5], [1.0, -1.0])
    f = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 5000)])
    assert nyquist_winding(L(2j * np.pi * f)) == 0
    L = ct.tf([2.0, 2.0], [1.0, -1.0])
    assert nyquist_winding(L(2j * np.pi * f)) == 1
    # 10/(s+1)^3: two closed-loop RHP poles -> winding -2
    L = ct.tf([10.0], [1.0, 3.0, 3.0, 1.0])
    assert nyquist_winding(L(2j * np.pi * f)) == -2


def test_nyquist_rejects_coarse_grid():
    L = ct.tf([40.0, 0.0], [1.0, 0.4, 400.0])
    f = np.array([0.0, 1.0, 3.18, 3.2, 10.0, 100.0])
    with pytest.raises(ValueError):
        nyquist_winding(L(2j * np.pi * f) * 50)


def test_reliable_mask_limits_what_is_judged():
    # L = k / (s (s + 1)): one gain crossover, max |S| where |1 + L| is smallest
    k = 4.0
    f = np.geomspace(1e-3, 10, 4001)
    s = 2j * np.pi * f
    L = k / (s * (s + 1))
    full = loop_margins(L, f)
    wc = np.sqrt((-1 + np.sqrt(1 + 4 * k ** 2)) / 2)
    assert full.crossover_freqs_hz.size == 1
    assert full.crossover_freqs_hz[0] == pytest.approx(wc / (2 * np.pi), rel=1e-4)
    # the crossover on an unreliable line: not judged (nan), not "no crossing" (inf)
    ok = np.ones(f.size, bool)
    ok[np.argmin(np.abs(f - wc / (2 * np.pi)))] = False
    m = loop_margins(L, f, reliable=ok)
    assert np.isnan(m.pm_deg) and m.crossover_freqs_hz.size == 0
    # max |S| over the reliable points only: brute force on the masked set
    ok = f < 0.5 * full.s_max_freq_hz
    m = loop_margins(L, f, reliable=ok)
    dist = np.abs(1 + L[ok])
    assert m.modulus_margin == pytest.approx(dist.min(), rel=1e-12)
    assert m.s_max_freq_hz == pytest.approx(f[ok][np.argmin(dist)], rel=1e-12)
    # |S| at a frequency whose neighbours are unreliable is not judged
    f0 = 0.9 * full.s_max_freq_hz
    assert np.isnan(loop_margins(L, f, s_at_hz=f0, reliable=ok).s_at_db)
    s0 = loop_margins(L, f, s_at_hz=f0).s_at_db
    exact = -20 * np.log10(abs(1 + k / (2j * np.pi * f0 * (2j * np.pi * f0 + 1))))
    assert s0 == pytest.approx(exact, abs=1e-4)
    assert np.isnan(loop_margins(L, f, reliable=np.zeros(f.size, bool)).s_max_db)


def test_reliable_mask_on_phase_crossings():
    # L = k / (s (s + 1) (s + 2)): phase crossover at w = sqrt(2), |L| = k / 6 there
    k = 2.0
    f = np.geomspace(1e-3, 10, 6001)
    s = 2j * np.pi * f
    L = k / (s * (s + 1) * (s + 2))
    full = loop_margins(L, f)
    assert full.gm_db == pytest.approx(20 * np.log10(6 / k), abs=1e-3)
    assert full.gm_freq_hz == pytest.approx(np.sqrt(2) / (2 * np.pi), rel=1e-4)
    ok = np.ones(f.size, bool)
    ok[np.argmin(np.abs(f - np.sqrt(2) / (2 * np.pi)))] = False
    m = loop_margins(L, f, reliable=ok)
    assert np.isnan(m.gm_db)                 # crossed, but not between reliable lines
    assert m.pm_deg == pytest.approx(full.pm_deg, abs=1e-9)
    with pytest.raises(ValueError, match="reliable"):
        loop_margins(ct.tf([k], [1, 3, 2, 0]), f, reliable=ok)


def test_a_loop_exactly_zero_at_dc_keeps_its_crossings():
    # L(0) = 0 (a band-pass in the loop) must not hide the failing crossing beside it
    f = np.array([0.0, 1.0, 2.0, 3.0])
    L = np.array([0.0, -2 + 0.1j, -0.5 + 0.1j, -0.1])
    m = loop_margins(L, f)
    assert np.all(np.isfinite(m.phase_margins_deg)) and m.phase_margins_deg.size == 2
    # the failing one, between 1 and 2 Hz: log|L| and arg L interpolated linearly
    lg = np.log(np.abs(L[1:3]))
    t = lg[0] / (lg[0] - lg[1])
    arg = np.angle(L[1]) + t * np.angle(L[2] / L[1])
    assert abs(m.pm_deg) == pytest.approx(180 - np.degrees(arg), abs=1e-9)
    assert abs(m.pm_deg) < 30.0


def test_gain_margin_inf_when_l_only_crosses_the_positive_real_axis():
    # every line reliable, Im L changes sign only where Re L > 0: no phase crossover (inf),
    # not "not judged" (nan)
    f = np.array([1.0, 2.0, 3.0, 4.0])
    L = 0.1 * np.exp(1j * np.radians([100.0, -20.0, -30.0, -40.0]))
    m = loop_margins(L, f)
    assert np.isinf(m.gm_db) and m.gain_margins_db.size == 0
    # the same sign change between unreliable lines (one end has Re L < 0): not judged
    m = loop_margins(L, f, reliable=np.array([True, False, True, True]))
    assert np.isnan(m.gm_db)
