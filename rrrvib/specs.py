"""The ``[specs]`` table: the acceptance limits of a compensated loop and where the mode is.

The synth stage verifies its design against these limits and the validate stage judges every
loop (nominal model, measured FRFs, raised ``k_d,3``) against the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .options import Options, option


@dataclass(frozen=True)
class Specs(Options):
    """Acceptance limits of a loop ``L = -P K_impl`` (``[specs]``); see docs/tuning.md."""

    TABLE: ClassVar[str] = "specs"

    #: the first link mode is the complex pole pair of a model nearest to this; |S| is judged
    #: at that mode [Hz]
    mode_hz: float = option(28.0, lo=0.0, lo_open=True, hi=1e5)
    #: phase margin >= this [deg]
    pm_min_deg: float = option(30.0, lo=0.0, hi=180.0)
    #: |S| at the mode <= this [dB]
    s_at_mode_max_db: float = option(-14.0, lo=-200.0, hi=200.0)
    #: max |S| <= this [dB]
    s_max_db: float = option(7.0, lo=-200.0, hi=200.0)
    #: damping ratio of the dominant 15-60 Hz closed-loop modes (force -> tip) >= this
    #: (:mod:`rrrvib.analysis.closed_loop_modes`; synth's verification)
    cl_zeta_min: float = option(0.08, lo=0.0, hi=1.0)
