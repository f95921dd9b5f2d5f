"""Regression on the stored dataset: identify, synth and validate's loop checks reproduce
data/golden.json within tools/golden.py TOLERANCES (regenerate on purpose with `make golden`)."""

import copy
import json

import pytest

import golden


@pytest.fixture(scope="module")
def results():
    return golden.compute()


@pytest.fixture(scope="module")
def stored():
    return json.loads(golden.GOLDEN.read_text(encoding="utf-8"))


def test_stored_dataset_is_small():
    assert golden.DATASET.stat().st_size < 5e6


def test_golden_results_reproduced(results, stored):
    diffs = golden.compare(results, stored)
    assert not diffs, "\n".join(diffs)


def test_golden_covers_the_figures(stored):
    y = stored["identify"]["y"]
    assert len(y["modal_freq_hz"]) == 4
    for f1, f2 in y["modal_freq_hz"]:
        assert 27.5 <= f1 <= 28.5 and 175.0 <= f2 <= 185.0
    assert 1.0 < stored["synth"]["y"]["gamma"] < 3.0
    nominal = stored["validate"]["y: nominal"]
    assert nominal["passed"] and nominal["pm_deg"] >= 30.0 and nominal["s_at_mode_db"] <= -14.0


@pytest.mark.parametrize("key, index, delta", [
    ("modal_freq_hz", (0, 0), 0.05),      # first mode of config 0 moved by 0.05 Hz
    ("modal_zeta", (2, 0), 0.002),        # its damping by 8 %
    ("nominal_mag_db", (4,), 0.5),        # |G_nom(28 Hz)| by 0.5 dB
])
def test_changed_fit_is_caught(results, key, index, delta):
    changed = copy.deepcopy(results)
    node = changed["identify"]["y"][key]
    for i in index[:-1]:
        node = node[i]
    node[index[-1]] += delta
    diffs = golden.compare(changed, results)
    assert len(diffs) == 1 and key in diffs[0]


def test_changed_gamma_and_margin_are_caught(results):
    changed = copy.deepcopy(results)
    changed["synth"]["y"]["gamma"] *= 1.01
    changed["validate"]["y: nominal"]["pm_deg"] += 1.0
    assert len(golden.compare(changed, results)) == 2


def test_compare_tolerates_rounding(results):
    changed = copy.deepcopy(results)
    changed["identify"]["y"]["modal_freq_hz"][0][0] += 0.005
    changed["synth"]["y"]["gamma"] *= 1.001
    assert golden.compare(changed, results) == []
