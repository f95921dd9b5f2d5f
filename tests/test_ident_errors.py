"""identify's failures come in the order of the records, whatever finishes first: every record's
check before any fit, and the fits of an axis in configuration order."""

import numpy as np
import pytest
import scipy.signal as ss

from rrrvib.ident.identify import IdentificationError, identify
from rrrvib.ident.options import IdentifyOptions

FS, N = 1000.0, 8000


def _data(kinds, seed=0):
    """Two configurations, axis y: "plant" (a resonance and noise), "noise" (output unrelated
    to the force), "zero" (no force)."""
    rng = np.random.default_rng(seed)
    b, a = ss.iirpeak(28.0, 5.0, fs=FS)
    force = np.zeros((len(kinds), 1, N, 3))
    accel = np.zeros((len(kinds), 1, N, 3))
    for c, kind in enumerate(kinds):
        u = rng.standard_normal(N)
        if kind != "zero":
            force[c, 0, :, 1] = u
        y = ss.lfilter(b, a, u) + 0.2 * u if kind == "plant" else rng.standard_normal(N)
        accel[c, 0] = np.stack([rng.standard_normal(N), y, rng.standard_normal(N)], axis=1)
    return {"fs_hz": FS, "axes": ["y"], "q_config_rad": np.zeros((len(kinds), 3)),
            "force_3_n": force, "accel_3_m_s2": accel}


def test_a_record_check_wins_over_an_earlier_configurations_fit():
    with pytest.raises(IdentificationError, match="configuration 2 axis y: no excitation"):
        identify(_data(["noise", "zero"]), IdentifyOptions())


def test_the_first_failing_fit_in_configuration_order():
    with pytest.raises(IdentificationError, match="configuration 1 axis y: coherence too low"):
        identify(_data(["noise", "noise"]), IdentifyOptions())
    with pytest.raises(IdentificationError, match="configuration 2 axis y: coherence too low"):
        # orders from the data: the plant has no sensor high-pass for the twin's 5 / 5 to fit
        identify(_data(["plant", "noise"]), IdentifyOptions(fit_nb="auto", fit_na="auto"))
