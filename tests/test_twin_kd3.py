"""The twin's first y3 mode against k_d,3 at the 16 default configurations (linearised loop).

docs/twin.md ("Joint 3's derivative gain"): nominal first y3 mode 28 +- 0.5 Hz and lightly
damped, an interior maximum of its damping over k_d,3, the motion loop stable with healthy
joint-3 margins at nominal and raised k_d,3. The joint-3 margins are checked against an independent oracle: the closed loop
with joint 3's torque scaled by the gain margin has a pole on the unit circle.
"""

import numpy as np
import pytest

from rrrvib.config import load_config
from rrrvib.excite.core import design_configurations
from rrrvib.excite.options import ExciteOptions
from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize
from rrrvib.validate.twin_kd3 import joint_margins, kd3_curve, kd3_point

KD3_FACTOR = 3.0  # [validate] kd3_factor of configs/default.toml


@pytest.fixture(scope="module")
def grid():
    cfg, _ = load_config("configs/default.toml")
    params = TwinParams.from_config(cfg)
    q_all = design_configurations(ExciteOptions.from_config(cfg))
    assert q_all.shape == (16, 3)
    return params, [(kd3_point(params, q, 1.0), kd3_point(params, q, KD3_FACTOR)) for q in q_all]


def test_first_mode_at_28_hz_and_lightly_damped(grid):
    _, rows = grid
    f1 = np.array([a["freq_hz"] for a, _ in rows])
    f2 = np.array([a["freq2_hz"] for a, _ in rows])
    zeta = np.array([a["zeta"] for a, _ in rows])
    assert np.all((27.5 <= f1) & (f1 <= 28.5)), f1
    assert abs(f1.mean() - 28.0) < 0.1
    assert np.all(np.abs(f2 - 180.0) < 1.0), f2
    assert np.all(zeta <= 0.035), zeta
    assert np.all(zeta >= 0.006)          # at least the tube's own modal damping


def test_mode_damping_has_a_maximum_over_kd3(grid):
    params, rows = grid
    # the defaults sit below the maximum: x3 damps the mode and lowers its FRF peak
    for a, b in rows:
        assert b["zeta"] > a["zeta"] + 0.01, (a["zeta"], b["zeta"])
        assert b["peak_db"] < a["peak_db"] - 3.0
    curve = kd3_curve(params, np.array([0.0, 0.55, -0.5]), (1.0, 3.0, 10.0))
    zeta = [r["zeta"] for r in curve]
    assert all(r["stable"] for r in curve)
    assert zeta[1] > zeta[0] and zeta[1] > zeta[2], zeta


def test_motion_loop_stable_with_margins(grid):
    _, rows = grid
    for pair in rows:
        for r in pair:
            assert r["stable"] and r["max_pole_abs"] < 0.9999
            assert r["pm_deg"] >= 40.0, r
            assert r["gm_db"] >= 6.0, r


def test_gain_margin_puts_a_pole_on_the_unit_circle(grid):
    params, _ = grid
    lin = linearize(params, (0.0, 0.55, -0.5))
    m = joint_margins(lin, 2)
    A = np.asarray(lin.sys_torque.A)
    b3, c3 = np.asarray(lin.sys_torque.B)[:, 2], np.asarray(lin.sys_torque.C)[2, :]
    radius = []
    for db in (m.gm_db - 0.1, m.gm_db, m.gm_db + 0.1):
        k = 10.0 ** (db / 20.0)
        ev = np.linalg.eigvals(A + (k - 1.0) * np.outer(b3, c3))
        radius.append(np.max(np.abs(ev)))
        if db == m.gm_db:
            f_pole_hz = abs(np.angle(ev[np.argmax(np.abs(ev))])) * params.controller.fs_hz / (2 * np.pi)
    assert radius[0] < 1.0 < radius[2]
    assert radius[1] == pytest.approx(1.0, abs=1e-4)
    assert f_pole_hz == pytest.approx(m.gm_freq_hz, rel=1e-3)


@pytest.mark.xfail(strict=True, reason="the paper's amplification: not reproduced by the twin "
                   "(docs/twin.md, 'Joint 3's derivative gain', the measured bound)")
def test_raised_kd3_raises_the_frf_peak_3_db(grid):
    _, rows = grid
    assert all(b["peak_db"] - a["peak_db"] >= 3.0 for a, b in rows)


def test_kd3_peak_gain_against_a_dense_frequency_response(grid):
    import control as ct

    from rrrvib.validate.experiments import raised_kd3
    from rrrvib.validate.twin_kd3 import kd3_peak_gain_db

    params, rows = grid
    q = np.array([[0.0, 0.55, -0.5], [0.0, 0.2, -2.0]])
    gains = kd3_peak_gain_db(params, q, KD3_FACTOR)

    def peak_db(p, qc):  # python-control on a dense grid around the mode, no refinement
        lin = linearize(p, qc)
        f = np.linspace(24.0, 32.0, 16001)
        resp = ct.frequency_response(lin.sys_accel_true[1, 1], 2 * np.pi * f)
        return 20 * np.log10(np.max(np.abs(np.squeeze(resp.magnitude))))

    for g, qc in zip(gains, q):
        oracle = peak_db(raised_kd3(params, KD3_FACTOR), qc) - peak_db(params, qc)
        assert g == pytest.approx(oracle, abs=0.01)
    # the configurations of the grid: the same numbers as its rows (q2 = 0.55, q3 = -0.5: row 7)
    assert gains[0] == pytest.approx(rows[7][1]["peak_db"] - rows[7][0]["peak_db"], abs=1e-9)
