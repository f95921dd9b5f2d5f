"""Excitation experiments: dataset contract, seeding, eq. (10) force on one axis."""

import numpy as np
import pytest

from rrrvib.errors import ConfigError
from rrrvib.excite.core import design_configurations, run_excitation
from rrrvib.excite.options import ExciteOptions
from rrrvib.robot.params import TwinParams


def small_run(seed=9, progress=None, **excite):
    ex = {"duration_s": 0.5, "warmup_s": 0.1, "q2_grid_rad": [0.3, 1.0], "q3_grid_rad": [-1.2]}
    ex.update(excite)
    return run_excitation(TwinParams(), ExciteOptions.from_table(ex), seed, progress=progress)


@pytest.fixture(scope="module")
def dataset():
    return small_run()


def test_default_design_is_a_16_point_grid():
    q = design_configurations(ExciteOptions())
    assert q.shape == (16, 3)
    assert sorted(set(q[:, 1])) == [0.2, 0.55, 0.9, 1.25]
    assert sorted(set(q[:, 2])) == [-2.0, -1.5, -1.0, -0.5]
    opt = ExciteOptions.from_config({})
    assert opt.axes == ("y", "z") and opt.duration_s >= 60


def test_dataset_contract(dataset):
    d = dataset
    assert set(d) == {"fs_hz", "axes", "q_config_rad", "force_3_n", "accel_3_m_s2", "encoder_rad",
                      "counts_per_rev", "qd_hat_rad_s", "qdd_hat_rad_s2"}
    assert d["fs_hz"] == 1000.0 and d["axes"] == ["y", "z"] and d["counts_per_rev"] == 2**20
    shape = (2, 2, 500, 3)
    for key in ("force_3_n", "accel_3_m_s2", "encoder_rad", "qd_hat_rad_s", "qdd_hat_rad_s2"):
        assert d[key].shape == shape and d[key].dtype == np.float64
        assert np.all(np.isfinite(d[key]))
    np.testing.assert_allclose(d["q_config_rad"], [[0, 0.3, -1.2], [0, 1.0, -1.2]])
    f = d["force_3_n"]
    # eq. (10): 3f_i = v(t) on the excited axis, 3f_j = 0
    assert not f[:, 0, :, [0, 2]].any() and not f[:, 1, :, :2].any()
    assert 1.5 < np.std(f[:, 0, :, 1]) < 2.5
    step = 2 * np.pi / d["counts_per_rev"]
    k = d["encoder_rad"] / step
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)
    np.testing.assert_allclose(d["encoder_rad"][1, 0].mean(axis=0), [0, 1.0, -1.2], atol=1e-3)
    # the excited axis responds most
    a = d["accel_3_m_s2"]
    assert np.std(a[0, 0, :, 1]) > 3 * np.std(a[0, 0, :, 0])
    assert np.std(a[0, 1, :, 2]) > 3 * np.std(a[0, 1, :, 0])


def test_same_seed_same_dataset_other_seed_differs(dataset):
    again = small_run(runs_per_batch=3)
    for key in ("force_3_n", "accel_3_m_s2", "encoder_rad", "qdd_hat_rad_s2"):
        assert np.array_equal(dataset[key], again[key])
    other = small_run(seed=10)
    assert not np.array_equal(dataset["force_3_n"], other["force_3_n"])


def test_progress_and_options():
    calls = []
    d = small_run(axes=["x"], q2_grid_rad=[0.5], record_observer=False,
                  progress=lambda done, total: calls.append((done, total)))
    assert calls[0] == (0, 1) and calls[-1] == (1, 1)
    assert "qd_hat_rad_s" not in d and d["force_3_n"].shape == (1, 1, 500, 3)
    assert d["force_3_n"][0, 0, :, 0].any() and not d["force_3_n"][0, 0, :, 1:].any()


@pytest.mark.parametrize("excite, match", [
    ({"axis": ["y"]}, "axis"),
    ({"axes": ["w"]}, "axes"),
    ({"duration_s": 0}, "duration_s"),
    ({"band_hz": [100, 10]}, "band_hz"),
    ({"force_rms_n": 0.0}, "force_rms_n must be a finite number in"),
    ({"force_rms_n": {"y": 2.0}}, "no level for axis z"),
    ({"force_rms_n": {"y": 2.0, "z": -1.0}}, r"force_rms_n\.z must be a finite number in"),
    ({"force_rms_n": {"y": 2.0, "z": 1.0, "w": 1.0}}, "unknown axis w"),
    ({"force_rms_n": True}, "force_rms_n must be a finite number in"),
    ({"force_rms_n": float("inf")}, "force_rms_n must be a finite number in"),
    ({"force_rms_n": "2"}, "force_rms_n must be a finite number in"),
])
def test_bad_excite_options(excite, match):
    with pytest.raises(ConfigError, match=match):
        ExciteOptions.from_table(excite)


def test_force_level_per_axis_scales_only_that_axis(dataset):
    """A per-axis table scales each axis's record; the other axis's records are bitwise the same
    as with the scalar level (same seeds)."""
    d = small_run(force_rms_n={"y": 2.0, "z": 8.0})
    np.testing.assert_array_equal(d["force_3_n"][:, 0], dataset["force_3_n"][:, 0])
    np.testing.assert_array_equal(d["accel_3_m_s2"][:, 0], dataset["accel_3_m_s2"][:, 0])
    np.testing.assert_allclose(d["force_3_n"][:, 1], 4.0 * dataset["force_3_n"][:, 1], rtol=1e-12)
