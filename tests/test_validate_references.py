"""Reference motions of rrrvib.validate: stroke font, letters path, IK references, eq. (9)."""

import numpy as np
import pytest

from rrrvib.robot.kinematics import forward_kinematics, jacobian
from rrrvib.robot.params import TwinParams
from rrrvib.validate.font import GLYPHS, text_strokes
from rrrvib.specs import Specs
from rrrvib.validate.options import ValidateOptions
from rrrvib.validate.references import (joint_reference, letters_path, point_to_point,
                                        reference_tip_accel_3, time_law)

FS = 1000.0


@pytest.fixture(scope="module")
def params():
    return TwinParams.from_config({})


def _path(text, **kw):
    args = dict(origin_m=(0.45, 0.35, 0.55), height_m=0.12, speed_max_m_s=0.5,
                accel_max_m_s2=6.0, lead_s=0.2, tail_s=0.2, fs_hz=FS)
    args.update(kw)
    return letters_path(text, **args)


@pytest.mark.parametrize("profile", ["quintic", "cycloidal", "cubic"])
def test_time_law_derivatives(profile):
    tau = np.linspace(-0.1, 1.1, 2401)
    s, ds, dds = time_law(tau, profile)
    assert s[0] == 0.0 and s[-1] == 1.0
    inner = (tau > 0.01) & (tau < 0.99)
    np.testing.assert_allclose(np.gradient(s, tau)[inner], ds[inner], atol=2e-3)
    np.testing.assert_allclose(np.gradient(ds, tau)[inner], dds[inner], atol=2e-2)


def test_point_to_point_reaches_the_end(params):
    t, q, qd, qdd = point_to_point([0, 0.6, -1.2], [0.1, 0.9, -0.6], hold_s=0.2, move_s=0.5,
                                   duration_s=1.0, fs_hz=FS)
    np.testing.assert_allclose(q[0], [0, 0.6, -1.2])
    np.testing.assert_allclose(q[-1], [0.1, 0.9, -0.6])
    assert np.trapezoid(qd[:, 2], t) == pytest.approx(0.6, rel=1e-3)


def test_every_glyph_is_drawable():
    for ch in GLYPHS:
        strokes, owner = text_strokes(ch)
        assert all(o == 0 for o in owner)
    with pytest.raises(ValueError, match="not in the stroke font"):
        text_strokes("Q")


def test_letters_path_is_smooth_and_bounded():
    # "o": one circle, so velocity and acceleration are continuous and finite differences apply
    p = _path("o")
    dt = 1.0 / FS
    np.testing.assert_allclose(np.gradient(p["p_ref_0"], dt, axis=0)[1:-1], p["pd_ref_0"][1:-1],
                               atol=1e-4)
    np.testing.assert_allclose(np.gradient(p["pd_ref_0"], dt, axis=0)[1:-1],
                               p["pdd_ref_0"][1:-1], atol=2e-2)
    # the circle closes and has the font's radius (0.3 cap heights)
    xz = p["p_ref_0"][:, [0, 2]]
    centre = np.array([0.45 + 0.3 * 0.12, 0.55 + 0.3 * 0.12])
    np.testing.assert_allclose(np.linalg.norm(xz - centre, axis=1), 0.3 * 0.12, atol=1e-12)
    for text in ("tue", "o", "zaw"):
        q = _path(text)
        assert np.max(np.linalg.norm(q["pd_ref_0"], axis=1)) <= 0.5 + 1e-9
        assert np.max(np.linalg.norm(q["pdd_ref_0"], axis=1)) <= 6.0 + 1e-9


def test_letters_ik_reproduces_the_path(params):
    p = _path("tue")
    q, qd, qdd = joint_reference(p["p_ref_0"], p["pd_ref_0"], p["pdd_ref_0"], params)
    fk = np.array([forward_kinematics(x, params) for x in q])
    assert np.max(np.abs(fk - p["p_ref_0"])) < 1e-9
    # a vertical plane parallel to x0 z0
    assert np.ptp(p["p_ref_0"][:, 1]) < 1e-12
    assert np.ptp(fk[:, 1]) < 1e-9
    # velocities consistent with the Jacobian and with finite differences of q
    k = np.arange(0, q.shape[0], 97)
    for i in k:
        np.testing.assert_allclose(jacobian(q[i], params)[:3] @ qd[i], p["pd_ref_0"][i],
                                   atol=1e-12)
    np.testing.assert_allclose(np.gradient(q, 1 / FS, axis=0)[1:-1], qd[1:-1], atol=2e-3)


def test_reference_tip_acceleration_by_finite_differences(params):
    """eq. (9) against the second difference of the forward kinematics, rotated to frame 3."""
    from rrrvib.robot.kinematics import rotation_03

    t, q, qd, qdd = point_to_point([0.2, 0.6, -1.2], [0.5, 0.9, -0.6], hold_s=0.1, move_s=0.5,
                                   duration_s=0.8, fs_hz=FS, profile="quintic")
    a3 = reference_tip_accel_3(q, qd, qdd, params)[1:-1]
    p = np.array([forward_kinematics(x, params) for x in q])
    a0 = np.diff(p, 2, axis=0) * FS ** 2          # central second difference, O(h^2)
    a3_fd = np.einsum("nji,nj->ni", np.array([rotation_03(x) for x in q[1:-1]]), a0)
    tc = t[1:-1]
    smooth = (np.abs(tc - 0.1) > 2.5 / FS) & (np.abs(tc - 0.6) > 2.5 / FS)  # jerk steps
    assert np.max(np.abs(a3)) > 5.0
    assert np.max(np.abs(a3_fd[smooth] - a3[smooth])) < 1e-3 * np.max(np.abs(a3))


def test_options_defaults_and_unknown_keys():
    o, s = ValidateOptions.from_config({}), Specs.from_config({})
    assert s.pm_min_deg == 30.0 and s.s_at_mode_max_db == -14.0 and s.s_max_db == 7.0
    assert s.mode_hz == 28.0
    with pytest.raises(ValueError, match=r"\[specs\] pm_min: unknown key \(did you mean pm_min_deg\?\)"):
        Specs.from_table({"pm_min": 30})
    with pytest.raises(ValueError, match=r"\[validate\] pm_min_deg: unknown key; it is now \[specs\] pm_min_deg"):
        ValidateOptions.from_table({"pm_min_deg": 30})
    with pytest.raises(ValueError, match="must be a finite number"):
        Specs.from_table({"pm_min_deg": "30"})
    with pytest.raises(ValueError, match="task_profile"):
        ValidateOptions.from_table({"task_profile": "bang"})
    assert o.compensator_input == "deviation"
    with pytest.raises(ValueError, match="compensator_input"):
        ValidateOptions.from_table({"compensator_input": "error"})


def test_expected_accelerometer_output_matches_the_simulated_sensor_below_the_modes():
    # slow smooth motion of the twin without cross-talk and noise: below 10 Hz (no link
    # vibration) the simulated accelerometer and the expected output of the reference agree
    from scipy.signal import butter, sosfiltfilt

    from rrrvib.sim.simulate import simulate
    from rrrvib.validate.experiments import expected_accel_3

    P = TwinParams().replace(sensor={"crosstalk": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                                   (0.0, 0.0, 1.0))})
    _, q, qd, qdd = point_to_point([0.2, 0.6, -1.2], [0.5, 0.9, -0.6], hold_s=0.3, move_s=1.0,
                                   duration_s=2.0, fs_hz=1000.0, profile="quintic")
    y = simulate(P, q, qd, qdd, np.zeros_like(q), seed_seq=0, sensor_noise=False,
                 record=["accel_3_m_s2"])["accel_3_m_s2"]
    e = expected_accel_3(q, qd, qdd, P)
    assert np.all(e[0] == 0.0)
    sos = butter(2, 10.0, fs=1000.0, output="sos")
    low = sosfiltfilt(sos, y - e, axis=0)
    scale = np.sqrt(np.mean(sosfiltfilt(sos, y, axis=0) ** 2, axis=0))
    assert np.all(scale > 0.2)  # the motion is seen on every axis (gravity included)
    assert np.all(np.sqrt(np.mean(low ** 2, axis=0)) < 0.03 * scale)
    # leaving gravity out would not match: the sensor rotates in the gravity field
    a3 = reference_tip_accel_3(q, qd, qdd, P)
    off = sosfiltfilt(sos, y - (a3 - a3[0]), axis=0)
    assert np.max(np.sqrt(np.mean(off ** 2, axis=0)) / scale) > 0.1
