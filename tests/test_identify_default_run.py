"""Identification of the default configuration's excitation (16 configurations x 2 axes x 64 s,
the dataset `make pipeline` identifies) against the twin's truth: the linearised sampled-data
loop at every configuration."""

import numpy as np
import pytest

from rrrvib.config import load_config
from rrrvib.excite.core import run_excitation
from rrrvib.excite.options import ExciteOptions
from rrrvib.ident.identify import identify
from rrrvib.ident.options import IdentifyOptions
from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize


@pytest.fixture(scope="module")
def fit_and_truth():
    cfg, _ = load_config("configs/default.toml")
    cfg["excite"]["record_observer"] = False  # identify reads force and accelerometer only
    params = TwinParams.from_config(cfg)
    data = run_excitation(params, ExciteOptions.from_config(cfg), cfg["seed"])
    res = identify(data, IdentifyOptions.from_config(cfg))
    lts = [linearize(params, q) for q in data["q_config_rad"]]
    return res, lts


def _truth(lts, axis):
    f = np.array([getattr(lt, f"freq_{axis}_hz") for lt in lts])
    z = np.array([getattr(lt, f"damping_{axis}") for lt in lts])
    return f, z


def test_sixteen_configurations_two_axes(fit_and_truth):
    res, lts = fit_and_truth
    assert len(lts) == 16 and res["axes"] == ["y", "z"]


@pytest.mark.parametrize("axis, zeta_tol", [("y", 0.10), ("z", 0.10)])
def test_modes_against_the_linearised_twin(fit_and_truth, axis, zeta_tol):
    res, lts = fit_and_truth
    f_true, z_true = _truth(lts, axis)
    f_fit = res[axis]["modal_freq_hz"]
    z_fit = res[axis]["modal_zeta"]
    assert np.all(np.abs(f_fit[:, 0] / f_true[:, 0] - 1) <= 0.005), (f_fit[:, 0], f_true[:, 0])
    assert np.all(np.abs(z_fit[:, 0] / z_true[:, 0] - 1) <= zeta_tol), (z_fit[:, 0], z_true[:, 0])
    assert np.all(np.abs(f_fit[:, 1] / f_true[:, 1] - 1) <= 0.01), (f_fit[:, 1], f_true[:, 1])


@pytest.mark.parametrize("axis", ["y", "z"])
def test_fit_error_below_one_db_where_coherence_is_high(fit_and_truth, axis):
    res, _ = fit_and_truth
    assert np.max(res[axis]["fit_error_db"]) < 1.0, res[axis]["fit_error_db"]
