"""The linearised sampled-data loop: modal targets, agreement with the time simulation."""

import control
import numpy as np
import pytest

from rrrvib.excite.core import design_configurations
from rrrvib.excite.options import ExciteOptions
from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize
from rrrvib.sim.simulate import simulate

P = TwinParams()
# no encoder quantisation, so the only differences from the linear model are the integration
# error and the (small) nonlinearity of the robot
P_FINE = P.replace(controller={"counts_per_rev": 2**40})


@pytest.fixture(scope="module")
def sixteen():
    q = design_configurations(ExciteOptions())
    return q, [linearize(P, qi) for qi in q]


def test_first_y3_mode_at_28_hz_in_all_16_configurations(sixteen):
    q, lts = sixteen
    assert q.shape == (16, 3) and len({tuple(r) for r in q}) == 16
    fy = np.array([lt.freq_y_hz for lt in lts])
    zy = np.array([lt.damping_y for lt in lts])
    assert np.all(np.abs(fy[:, 0] - 28.0) <= 0.5), fy[:, 0]
    assert np.all(np.abs(fy[:, 1] / 180.0 - 1) < 0.03), fy[:, 1]
    assert np.all((zy >= 0.004) & (zy <= 0.03)), zy
    # the modes move with the configuration, as a real arm's do
    assert np.ptp(fy[:, 0]) > 0.05
    fz = np.array([lt.freq_z_hz for lt in lts])
    assert np.all((fz[:, 0] > 20) & (fz[:, 0] < 35)) and np.ptp(fz[:, 0]) > 0.1


def test_all_closed_loop_poles_stable(sixteen):
    for lt in sixteen[1]:
        assert np.max(np.abs(lt.poles_z)) < 1.0


def test_y3_frf_peaks_at_the_first_mode(sixteen):
    _, lts = sixteen
    lt = lts[5]
    f = np.linspace(15, 40, 2501)
    H = np.array([lt.sys_accel(np.exp(2j * np.pi * fi / 1000.0))[1, 1] for fi in f])
    assert abs(f[np.argmax(np.abs(H))] - lt.freq_y_hz[0]) < 0.15


def _small_force(n, seed, rms=0.05):
    rng = np.random.default_rng(seed)
    return rms * rng.normal(size=(n, 3)) * np.array([0.0, 1.0, 1.0])


def _compare(params, q, f, compensator=None):
    lt = linearize(params, q, compensator=compensator)
    z = np.zeros((1, 3))
    out = simulate(params, q[None], z, z, f, seed_seq=0, sensor_noise=False,
                   compensator=compensator, enable_index=0)
    t = np.arange(len(f)) / params.controller.fs_hz
    y_lin = control.forced_response(lt.sys_accel, t, f.T).outputs.T
    return out, lt, y_lin


def test_simulate_agrees_with_linearize_for_small_excitation():
    q = np.array([0.0, 0.55, -1.0])
    f = _small_force(3000, 1)
    out, lt, y_lin = _compare(P_FINE, q, f)
    y = out["accel_3_m_s2"]
    err = np.linalg.norm(y - y_lin, axis=0) / np.linalg.norm(y_lin, axis=0)
    assert np.all(err[1:] < 0.01), err
    assert np.std(y[:, 1]) > 1e-3
    np.testing.assert_allclose(out["q_rad"][0], lt.q_eq_rad, atol=1e-6)


def test_pure_gain_compensator_changes_the_loop_as_predicted():
    q = np.array([0.0, 0.9, -1.5])
    D = np.diag([0.0, 0.06, 0.0])  # N per m/s^2 along y3
    comp = (np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)), D)
    lt0 = linearize(P_FINE, q)
    f = _small_force(3000, 2)
    out, lt1, y_lin = _compare(P_FINE, q, f, compensator=comp)
    # the loop moved: the first y3 mode shifts measurably
    assert abs(lt1.freq_y_hz[0] - lt0.freq_y_hz[0]) > 0.3
    t = np.arange(len(f)) / 1000.0
    y_open = control.forced_response(lt0.sys_accel, t, f.T).outputs.T
    y = out["accel_3_m_s2"][:, 1]
    err_pred = np.linalg.norm(y - y_lin[:, 1]) / np.linalg.norm(y_lin[:, 1])
    err_open = np.linalg.norm(y - y_open[:, 1]) / np.linalg.norm(y_lin[:, 1])
    assert err_pred < 0.01 and err_open > 0.1, (err_pred, err_open)
    np.testing.assert_allclose(out["f_comp_3_n"][5:, 1], 0.06 * y[5:], rtol=1e-12, atol=1e-15)
