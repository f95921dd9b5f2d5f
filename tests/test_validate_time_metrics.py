"""The time-domain figures of a validation against analytic oracles: the ring-down time of a
decaying sinusoid, band-limited RMS by Parseval, the compensator's band of a known |S|, the
closed-loop damping of an open loop, and the twin's raised-k_d3 FRF peak gain."""

import numpy as np
import control as ct
import pytest

from rrrvib.analysis.margins import attenuation_band_hz
from rrrvib.validate.closed_loop import annotate_zeta_cl_min, closed_loop_min_zeta
from rrrvib.validate.experiments import band_rms, ringdown_floor_s, ringdown_time_s

FS = 1000.0


@pytest.mark.parametrize("zeta", [0.025, 0.05, 0.1])
def test_ringdown_of_a_decaying_sinusoid_is_ln10_over_zeta_omega(zeta):
    f0 = 28.0
    w = 2 * np.pi * f0
    t = np.arange(0.0, 4.0, 1.0 / FS)
    tau = t - 1.0
    x = np.where(tau >= 0, np.exp(-zeta * w * tau) * np.sin(w * np.sqrt(1 - zeta ** 2) * tau), 0)
    x = x + 0.3 * np.sin(2 * np.pi * 5.0 * t)          # outside the band: ignored
    band = (f0 - 8.0, f0 + 8.0)                        # [validate] ringdown_halfband_hz
    r = ringdown_time_s(x, FS, band, 1000)
    assert r["ringdown_s"] == pytest.approx(np.log(10.0) / (zeta * w), rel=0.04)
    if zeta <= 0.05:  # 40 dB takes twice as long (at zeta 0.1 the band-pass's own skirt shows)
        r40 = ringdown_time_s(x, FS, band, 1000, drop_db=40.0)
        assert r40["ringdown_s"] == pytest.approx(2 * np.log(10.0) / (zeta * w), rel=0.04)


def test_ringdown_floor_is_the_band_pass_own_decay():
    # an impulse has no mode: what is measured is the filter; narrower / steeper rings longer
    wide = ringdown_floor_s(FS, (20.0, 36.0))
    assert 0.03 < wide < 0.08
    assert ringdown_floor_s(FS, (24.0, 32.0), order=4) > 3 * wide
    # the measured decay of a zeta = 0.1 mode at 28 Hz (0.131 s) lies well above the floor
    assert wide < 0.5 * np.log(10.0) / (0.1 * 2 * np.pi * 28.0)


def test_ringdown_is_none_when_the_envelope_has_not_fallen():
    t = np.arange(0.0, 2.0, 1.0 / FS)
    x = np.exp(-0.002 * 2 * np.pi * 28.0 * t) * np.sin(2 * np.pi * 28.0 * t)
    assert ringdown_time_s(x, FS, (24.0, 32.0), 0)["ringdown_s"] is None


def test_band_rms_matches_parseval_on_a_multisine():
    n = 8000                                   # 8 s: every component has whole periods
    t = np.arange(n) / FS
    amps = {5.0: 1.0, 28.0: 0.4, 60.0: 0.25, 150.0: 0.7}
    x = sum(a * np.sin(2 * np.pi * f * t + f) for f, a in amps.items())
    xz = np.stack([x, np.zeros(n), 0.5 * x], axis=1)[:, [0, 2]]
    window = (t >= 2.0) & (t < 6.0)
    # Parseval on the FFT of the window: the power of the bins in the band
    X = np.fft.rfft(xz[window], axis=0)
    fk = np.fft.rfftfreq(int(window.sum()), 1.0 / FS)
    for band, inside in (((24.0, 32.0), (28.0,)), ((10.0, 100.0), (28.0, 60.0))):
        sel = (fk >= band[0]) & (fk <= band[1])
        parseval = np.sqrt(2 * np.sum(np.abs(X[sel]) ** 2) / window.sum() ** 2)
        analytic = np.sqrt(1.25 * sum(amps[f] ** 2 / 2 for f in inside))
        assert parseval == pytest.approx(analytic, rel=1e-9)
        assert band_rms(xz, FS, band, window) == pytest.approx(analytic, rel=0.02)


def test_attenuation_band_of_a_known_sensitivity():
    f = np.linspace(10.0, 50.0, 8001)
    s_db = -20.0 + 30.0 * ((f - 28.0) / 5.0) ** 2
    L = 10.0 ** (-s_db / 20.0) - 1.0             # S = 1 / (1 + L) real and positive
    lo, hi = attenuation_band_hz(f, L, 28.3, -6.0)
    half = 5.0 * np.sqrt(14.0 / 30.0)
    assert lo == pytest.approx(28.0 - half, abs=1e-5)
    assert hi == pytest.approx(28.0 + half, abs=1e-5)
    assert attenuation_band_hz(f, L, 40.0, -6.0) is None


def _accel_plant(f_hz, zeta):
    w = 2 * np.pi * f_hz
    return ct.tf([0.2, 0.0, 0.0], [1.0, 2 * zeta * w, w * w])


def test_zeta_cl_min_of_an_open_loop_is_the_plants_damping():
    K0 = ct.ss([], [], [], [[0.0]], 1.0 / FS)  # no compensation: the closed loop is the plant
    rows = [{"kind": "nominal"}, {"kind": "measured"}, {"kind": "measured"}, {"kind": "kd3"}]
    annotate_zeta_cl_min(rows, K0, _accel_plant(28.0, 0.03),
                         [_accel_plant(27.5, 0.02), _accel_plant(28.5, 0.045)])
    # ZOH maps the poles exactly (z = e^{pT}), so the damping ratios are the plants'
    assert [r["zeta_cl_min"] for r in rows[:3]] == pytest.approx([0.03, 0.02, 0.045], rel=1e-8)
    assert rows[3]["zeta_cl_min"] is None
    assert closed_loop_min_zeta(rows) == pytest.approx(0.02, rel=1e-8)
    assert closed_loop_min_zeta([{"zeta_cl_min": None}]) is None
