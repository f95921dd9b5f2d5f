"""The identification's bands that follow from the data ("auto", the defaults for imported data)."""

import control as ct
import numpy as np
import pytest
from scipy.signal import sosfreqz

from rrrvib.ident.bands import BAND_REL, auto_bandpass_band, resolve_frequency_bands
from rrrvib.ident.errors import IdentificationError
from rrrvib.ident.identify import design_filter
from rrrvib.ident.options import IdentifyOptions


def _modes(*pairs):
    """Accelerance of modes ``(f_hz, zeta, gain)``."""
    G = 0
    for f, z, g in pairs:
        w = 2 * np.pi * f
        G = G + ct.tf([g, 0, 0], [1, 2 * z * w, w * w])
    return G


def test_frequency_bands_follow_the_rate():
    opts = IdentifyOptions.from_table({}, "import")
    got = resolve_frequency_bands(opts, 2000.0)
    assert (got.f_max_hz, got.fit_f_max_hz) == (900.0, 900.0)
    # the twin's explicit values are kept as they are
    twin = IdentifyOptions.from_table({}, "twin")
    assert resolve_frequency_bands(twin, 1000.0) is twin


@pytest.mark.parametrize("fs, modes, dominant", [
    (1024.0, ((120.0, 0.004, 1.0), (310.0, 0.005, 0.3)), 120.0),
    (5000.0, ((300.0, 0.003, 0.2), (520.0, 0.002, 1.0)), 520.0),
    (2000.0, ((40.0, 0.01, 1.0), (90.0, 0.01, 0.1)), 40.0),   # steps do not fit: transitions
])
def test_auto_bandpass_is_centred_on_the_dominant_mode(fs, modes, dominant):
    opts = resolve_frequency_bands(IdentifyOptions.from_table({}, "import"), fs)
    band, t = auto_bandpass_band({"tip": _modes(*modes)}, opts, fs)
    assert band == pytest.approx((BAND_REL[0] * dominant, min(BAND_REL[1] * dominant,
                                                              0.45 * fs)), rel=1e-3)
    from dataclasses import replace

    filt = design_filter(replace(opts, bandpass_band_hz=band, bandpass_transition_hz=t), fs)
    _, h = sosfreqz(filt["sos"], worN=[dominant], fs=fs)
    assert abs(20 * np.log10(abs(h[0]))) < 1.0          # the mode passes
    # the twin's fixed 10-60 Hz band would have refused (2000 Hz) or buried the mode
    if dominant > 100:
        try:
            twin = design_filter(IdentifyOptions.from_table({}, "twin"), fs)
        except IdentificationError as exc:
            assert "bandpass_transition_hz" in str(exc) and "bandpass_band_hz" in str(exc)
        else:
            _, h = sosfreqz(twin["sos"], worN=[dominant], fs=fs)
            assert 20 * np.log10(abs(h[0])) < -20
