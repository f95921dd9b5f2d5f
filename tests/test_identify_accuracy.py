"""Identification against the twin's truth: the modes fitted on the stored dataset (the values
in data/golden.json, which tests/test_regression.py shows are reproduced) agree with the
linearised sampled-data loop at the same configurations."""

import json

import numpy as np
import pytest

import golden
from rrrvib.config import load_config
from rrrvib.io.excite_file import read_excite
from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize


@pytest.fixture(scope="module")
def truth_and_fit():
    cfg, _ = load_config(golden.CONFIG)
    params = TwinParams.from_config(cfg)
    q = np.asarray(read_excite(golden.DATASET).get("excite/q_config_rad"), float)
    lts = [linearize(params, qi) for qi in q]
    fit = json.loads(golden.GOLDEN.read_text(encoding="utf-8"))["identify"]
    return lts, fit


def test_first_y3_mode_within_half_a_percent_and_damping_within_ten(truth_and_fit):
    lts, fit = truth_and_fit
    f_true = np.array([lt.freq_y_hz[0] for lt in lts])
    z_true = np.array([lt.damping_y[0] for lt in lts])
    f_fit = np.array(fit["y"]["modal_freq_hz"])[:, 0]
    z_fit = np.array(fit["y"]["modal_zeta"])[:, 0]
    assert np.all(np.abs(f_fit / f_true - 1) <= 0.005), (f_fit, f_true)
    assert np.all(np.abs(z_fit / z_true - 1) <= 0.10), (z_fit, z_true)


def test_second_y3_mode_within_one_percent(truth_and_fit):
    lts, fit = truth_and_fit
    f_true = np.array([lt.freq_y_hz[1] for lt in lts])
    f_fit = np.array(fit["y"]["modal_freq_hz"])[:, 1]
    assert np.all(np.abs(f_fit / f_true - 1) <= 0.01), (f_fit, f_true)


def test_fit_error_below_one_db(truth_and_fit):
    _, fit = truth_and_fit
    assert max(fit["y"]["fit_error_db"]) < 1.0
