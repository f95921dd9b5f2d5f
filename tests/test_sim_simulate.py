"""The composed time-domain loop: rest, determinism, saturation, bumpless enable, tracking."""

import numba
import numpy as np
import pytest
from scipy.signal import welch

from rrrvib.robot.params import TwinParams
from rrrvib.sim.equilibrium import static_equilibrium
from rrrvib.sim.simulate import simulate, simulate_batch

P = TwinParams()
Q = np.array([0.1, 0.55, -1.0])
Z = np.zeros((1, 3))


def test_holds_still_at_rest_without_excitation():
    fine = P.replace(controller={"counts_per_rev": 2**40})
    out = simulate(fine, Q[None], Z, Z, np.zeros((500, 3)), seed_seq=0, sensor_noise=False)
    zeta, _ = static_equilibrium(P, Q)
    assert np.max(np.abs(out["q_rad"] - zeta[:3])) < 1e-9
    assert np.max(np.abs(out["accel_3_m_s2"])) < 1e-6
    # with the real encoder the quantisation keeps the loop within a few counts of rest
    out = simulate(P, Q[None], Z, Z, np.zeros((500, 3)), seed_seq=0, sensor_noise=False)
    step = P.encoder_step_rad
    assert np.max(np.abs(out["q_rad"] - zeta[:3])) < 5 * step
    np.testing.assert_allclose(out["encoder_rad"] / step, np.round(out["encoder_rad"] / step),
                               atol=1e-6)
    assert np.std(out["accel_3_m_s2"]) < 0.1
    assert out["torque_limit_violations"] == 0
    # the tube sags under gravity by about g / omega_1^2
    assert 1e-5 < abs(zeta[3]) < 1e-3


def _batch(seed, n=400, runs=3):
    rng = np.random.default_rng(11)
    f = np.zeros((runs, n, 3))
    f[:, :, 1] = rng.normal(size=(runs, n))
    q = np.tile(Q, (runs, 1, 1))
    z = np.zeros((runs, 1, 3))
    return simulate_batch(P, q, z, z, f, seed_seq=seed,
                          record=["accel_3_m_s2", "encoder_rad", "qd_hat_rad_s"])


def test_same_seed_is_bitwise_equal_for_any_thread_count():
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = _batch(42)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        b = _batch(42)
    finally:
        numba.set_num_threads(before)
    for key in ("accel_3_m_s2", "encoder_rad", "qd_hat_rad_s"):
        assert np.array_equal(a[key], b[key])
    c = _batch(43)
    assert not np.array_equal(a["accel_3_m_s2"], c["accel_3_m_s2"])
    # the runs have their own noise streams
    assert not np.array_equal(a["accel_3_m_s2"][0], a["accel_3_m_s2"][1])


def test_saturation_is_applied_and_counted():
    f = np.zeros((300, 3))
    f[100:110, 1] = 60.0  # 60 N along y3: 38 N m on joint 3, limit 15 N m
    out = simulate(P, Q[None], Z, Z, f, seed_seq=0)
    lim = np.asarray(P.robot.torque_limit_nm)
    assert np.all(np.abs(out["tau_nm"]) <= lim + 1e-12)
    over = np.any(np.abs(out["tau_cmd_nm"]) > lim, axis=1)
    assert out["torque_limit_violations"] == over.sum() >= 10
    assert np.abs(out["tau_cmd_nm"][100:110, 2]).max() > lim[2]


def test_compensator_enable_is_bumpless():
    D = np.diag([0.0, 0.05, 0.0])
    A = np.array([[0.5]])
    B = np.array([[0.0, 1.0, 0.0]])
    C = np.array([[0.0], [0.02], [0.0]])
    rng = np.random.default_rng(5)
    f = np.zeros((400, 3))
    f[:, 1] = rng.normal(size=400)
    out = simulate(P, Q[None], Z, Z, f, seed_seq=1, compensator=(A, B, C, D),
                   enable_index=200, ramp_s=0.005)
    fc, y = out["f_comp_3_n"], out["accel_3_m_s2"]
    assert np.all(fc[:200] == 0.0)
    # state reset to zero at enable, then x+ = A x + B y; output ramped over 5 samples
    x, expect = 0.0, []
    for k in range(200, 400):
        u = 0.02 * x + 0.05 * y[k, 1]
        expect.append(min(1.0, (k - 199) / 5) * u)
        x = 0.5 * x + y[k, 1]
    np.testing.assert_allclose(fc[200:, 1], expect, rtol=1e-12, atol=1e-15)


def test_fast_motion_shows_the_first_mode_in_qd3_and_qdd3():
    """Paper Figs. 4-5: the observer's qd3, qdd3 carry the 28 Hz link vibration during motion."""
    n = 3000
    t = np.arange(n) / 1000.0
    acc = np.where(t < 0.25, 5.0, np.where(t < 0.75, -5.0, np.where(t < 1.0, 5.0, 0.0)))
    vel = np.cumsum(acc) / 1000.0
    pos = np.cumsum(vel) / 1000.0
    amp = np.array([0.3, 0.3, 1.0])
    q_ref = Q + pos[:, None] * amp
    out = simulate(P, q_ref, vel[:, None] * amp, acc[:, None] * amp, np.zeros((n, 3)), seed_seq=3)
    assert np.max(np.abs(out["q_rad"] - q_ref)) < 0.01
    assert out["torque_limit_violations"] == 0
    for key, ref in (("qd_hat_rad_s", vel), ("qdd_hat_rad_s2", acc)):
        f, pxx = welch(out[key][:, 2] - amp[2] * ref, fs=1000.0, nperseg=512)
        band = (f > 10) & (f < 150)
        assert abs(f[band][np.argmax(pxx[band])] - 28.0) < 2.5, key
        assert pxx[band].max() > 2.5 * np.median(pxx[band]), key


def test_input_shapes_are_checked():
    with pytest.raises(ValueError, match="f_ext_3"):
        simulate_batch(P, Q[None, None], Z[None], Z[None], np.zeros((1, 10, 2)), seed_seq=0)
    with pytest.raises(ValueError, match="seed_seq"):
        simulate_batch(P, Q[None, None], Z[None], Z[None], np.zeros((1, 10, 3)))
    with pytest.raises(ValueError, match="compensator"):
        simulate(P, Q[None], Z, Z, np.zeros((10, 3)), seed_seq=0,
                 compensator=(np.eye(2), np.zeros((2, 3)), np.zeros((3, 2)), np.zeros((2, 2))))


def test_compensator_acts_on_the_accelerometer_minus_the_given_reference():
    # a static compensator u = D (y - y_ref): the force it applies, read back from the
    # recorded channels, is D times the recorded accelerometer output minus the reference
    n = 300
    rng = np.random.default_rng(5)
    y_ref = np.zeros((1, n, 3))
    y_ref[0, :, 1] = 0.05 * rng.normal(size=n)
    D = np.zeros((3, 3))
    D[1, 1] = -0.4
    comp = (np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)), D)
    f = np.zeros((1, n, 3))
    f[0, :, 1] = rng.normal(size=n)
    kw = dict(compensator=comp, enable_index=0, seed_seq=[np.random.SeedSequence(3)],
              record=["accel_3_m_s2", "f_comp_3_n"], ramp_s=0.001)
    out = simulate_batch(P, Q[None, None], Z[None], Z[None], f, accel_ref_3=y_ref, **kw)
    y = out["accel_3_m_s2"][0]
    np.testing.assert_allclose(out["f_comp_3_n"][0, :, 1], -0.4 * (y[:, 1] - y_ref[0, :, 1]),
                               rtol=0, atol=1e-13)
    assert np.all(out["f_comp_3_n"][0, :, [0, 2]] == 0.0)
    # no reference is a zero reference, bit for bit
    a = simulate_batch(P, Q[None, None], Z[None], Z[None], f, **kw)
    b = simulate_batch(P, Q[None, None], Z[None], Z[None], f, accel_ref_3=np.zeros((1, 1, 3)),
                       **kw)
    assert np.array_equal(a["accel_3_m_s2"], b["accel_3_m_s2"])
    np.testing.assert_allclose(a["f_comp_3_n"][0, :, 1], -0.4 * a["accel_3_m_s2"][0, :, 1],
                               rtol=0, atol=1e-13)
    with pytest.raises(ValueError, match="accel_ref_3"):
        simulate_batch(P, Q[None, None], Z[None], Z[None], f, accel_ref_3=np.zeros((1, 7, 3)),
                       **kw)
    # the one-run form takes an (n, 3) reference
    kw1 = dict(kw, seed_seq=np.random.SeedSequence(3))
    one = simulate(P, Q[None], Z, Z, f[0], accel_ref_3=y_ref[0], **kw1)
    assert np.array_equal(one["f_comp_3_n"], out["f_comp_3_n"][0])
