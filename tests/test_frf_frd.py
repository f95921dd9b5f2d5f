"""Measured FRFs of an identification as arrays and as control.frd objects."""

import control as ct
import numpy as np
import pytest

from rrrvib.errors import DataFormatError
from rrrvib.io.ident_file import IdentResult


def test_frd_holds_the_requested_channel_and_evaluates_on_its_lines():
    rng = np.random.default_rng(0)
    f = np.linspace(1.0, 400.0, 50)
    H = rng.normal(size=(2, 2, 3, 50)) + 1j * rng.normal(size=(2, 2, 3, 50))
    ident = IdentResult(path="ident.h5", fs_hz=1000.0, axes=("y", "z"), q_config_rad=np.zeros((2, 3)),
                        F_ba=(np.ones(1), np.ones(1)), freq_hz=f, H=H, coherence=np.ones(H.shape),
                        models={})
    G = ident.frd(1, "z")
    assert isinstance(G, ct.FrequencyResponseData)
    np.testing.assert_allclose(G.omega, 2 * np.pi * f)
    np.testing.assert_allclose(np.asarray(G.frdata).ravel(), H[1, 1, 2])
    np.testing.assert_allclose(G.eval(2 * np.pi * f[7]), H[1, 1, 2, 7])
    cross = ident.frd(0, "y", channel="z")           # y force -> z accelerometer
    np.testing.assert_allclose(np.asarray(cross.frdata).ravel(), H[0, 0, 2])
    np.testing.assert_array_equal(ident.frf(0, "z", channel="x"), H[0, 1, 0])
    with pytest.raises(DataFormatError, match="force axis 'x'"):
        ident.frd(0, "x")
