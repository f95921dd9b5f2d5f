"""Where an FRF's lines fail to resolve the Nyquist curve, and the message that says so."""

from __future__ import annotations

import numpy as np

from rrrvib.analysis.judge import judge_loop
from rrrvib.analysis.measured import unresolved_nyquist
from rrrvib.analysis.nyquist import worst_step
from rrrvib.specs import Specs


def _resonant_loop(f, f0=100.0, zeta=1e-4, gain=500.0):
    """``L`` of a very sharp resonance (half-power width 0.02 Hz, |L| = 10 half a line away)
    on the lines ``f``."""
    s, w = 2j * np.pi * f, 2 * np.pi * f0
    return gain * 2 * zeta * w * s / (s * s + 2 * zeta * w * s + w * w)


def test_coarse_lines_across_a_sharp_resonance_are_named():
    f = np.arange(1.0, 400.0, 1.0) + 0.5  # 1 Hz lines, the resonance between 99.5 and 100.5
    L = _resonant_loop(f)
    k, step = worst_step(1.0 + L)
    assert (f[k], f[k + 1]) == (99.5, 100.5)
    # the phase of 1 + L on either side, measured independently of worst_step
    expect = abs(np.angle((1 + L[k + 1]) / (1 + L[k])))
    assert step == expect and step > np.pi / 2
    row = judge_loop("x", f, L, Specs())
    assert not row["nyquist_resolved"] and row["nyquist_step_hz"] == (99.5, 100.5)
    assert unresolved_nyquist(row) == (f"stability not resolved (Nyquist): 1 + L turns by {np.degrees(expect):.0f} "
                   "deg between the lines at 99.5 and 100.5 Hz; measure finer lines there "
                   "(a longer record or excitation period)")


def test_an_end_off_the_real_axis_asks_for_a_wider_band():
    f = np.linspace(20.0, 400.0, 2000)
    L = np.full(f.shape, 2j)  # 1 + L at 63 deg from the real axis at both ends
    row = judge_loop("x", f, L, Specs())
    assert row["nyquist_step_hz"][0] == row["nyquist_step_hz"][1] in (20.0, 400.0)
    assert row["nyquist_step_deg"] == np.degrees(2 * np.arctan(2.0))
    assert unresolved_nyquist(row).endswith(
        "with 1 + L 63 deg off the real axis; measure a band reaching nearer 0 Hz and the "
        "Nyquist frequency ([identify] f_min_hz, f_max_hz)")
