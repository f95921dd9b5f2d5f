"""The notch-shaped control weight of imported data and the gap to the nearest other mode."""

from __future__ import annotations

import numpy as np
import control as ct
import pytest

from rrrvib.analysis.modes import neighbour_distance
from rrrvib.synth.weights import notch_control_weight


def _db(W, f):
    return 20 * np.log10(abs(complex(W(2j * np.pi * f))))


def test_notch_levels_and_width():
    W = notch_control_weight(150.0, -6.0, 30.0, 0.04)
    assert _db(W, 150.0) == pytest.approx(-6.0, abs=1e-9)
    assert _db(W, 1e-3) == pytest.approx(30.0, abs=1e-6)
    assert _db(W, 1e7) == pytest.approx(30.0, abs=1e-6)
    # |W| at w0 (1 + d) for a second-order section: |(2 zn d + j(2d + d^2)) / ...| exactly
    zn, zd = 0.04 * 10 ** (-36 / 20), 0.04
    for d in (0.01, 0.04, 0.2):
        w = 1.0 + d
        num = abs(1 - w * w + 2j * zn * w)
        den = abs(1 - w * w + 2j * zd * w)
        assert _db(W, 150.0 * w) == pytest.approx(30.0 + 20 * np.log10(num / den), abs=1e-9)
    assert np.all(np.real(W.poles()) < 0) and np.all(np.real(W.zeros()) < 0)
    with pytest.raises(ValueError, match="band_db must be below"):
        notch_control_weight(150.0, 30.0, 30.0, 0.04)


def _modes(*pairs):
    G = None
    for f, z in pairs:
        w = 2 * np.pi * f
        g = ct.tf([1.0, 0.0, 0.0], [1.0, 2 * z * w, w * w])
        G = g if G is None else G + g
    return G


def test_neighbour_distance():
    G = _modes((100.0, 0.01), (130.0, 0.005), (80.0, 0.02), (300.0, 0.5))
    # the nearest other lightly damped mode of 100 Hz is 80 Hz (20 %); 300 Hz is overdamped
    wn = np.abs(G.poles())
    f80 = float(np.min(wn[np.abs(wn / (2 * np.pi) - 80.0) < 1]) / (2 * np.pi))
    f100 = float(np.min(wn[np.abs(wn / (2 * np.pi) - 100.0) < 1]) / (2 * np.pi))
    assert neighbour_distance(G, f100) == pytest.approx(abs(f80 / f100 - 1), rel=1e-9)
    assert neighbour_distance(_modes((100.0, 0.01)), 100.0) == float("inf")


def test_notch_only_where_another_resonance_is_in_the_band():
    from rrrvib.specs import Specs
    from rrrvib.synth.auto import resolve_defaults, wu_shape_for
    from rrrvib.synth.options import SynthOptions

    near = _modes((100.0, 0.005), (130.0, 0.005))   # 1.3x: inside 20/28 .. 45/28 of 100 Hz
    far = _modes((100.0, 0.005), (170.0, 0.005))    # 1.7x: outside
    assert wu_shape_for(near, 100.0, 100 * 20 / 28, 100 * 45 / 28) == "notch"
    assert wu_shape_for(far, 100.0, 100 * 20 / 28, 100 * 45 / 28) == "band"
    opts, _, _ = resolve_defaults(SynthOptions(), Specs(mode_hz=100.0), near, source="import",
                                  band_hz=(10.0, 400.0))
    assert opts.wu_shape == "notch" and opts.wu_notch_rel == pytest.approx(
        neighbour_distance(near, 100.0) / 3, rel=1e-9)
    opts, _, _ = resolve_defaults(SynthOptions(), Specs(mode_hz=100.0), far, source="import",
                                  band_hz=(10.0, 400.0))
    assert opts.wu_shape == "band"
    # the twin's data keeps the twin's band whatever its modes
    opts, _, _ = resolve_defaults(SynthOptions(), Specs(mode_hz=100.0), near)
    assert opts.wu_shape == "band" and opts.wu_notch_rel == 0.3
    # a user's shape is kept
    opts, _, _ = resolve_defaults(SynthOptions(wu_shape="notch"), Specs(), far,
                                  source="import", band_hz=(10.0, 400.0))
    assert opts.wu_shape == "notch"
