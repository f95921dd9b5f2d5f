"""The ``[specs]`` table: the acceptance limits of a compensated loop and where the mode is.

The synth stage verifies its design against these limits and the validate stage judges every
loop (nominal model, measured FRFs, raised ``k_d,3``) against the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

from .options import AUTO, Options, auto_option, option

#: the twin's first link mode, where its design's weights were tuned [Hz]
TWIN_MODE_HZ = 28.0


@dataclass(frozen=True)
class Specs(Options):
    """Acceptance limits of a loop ``L = -P K_impl`` (``[specs]``); see docs/tuning.md."""

    TABLE: ClassVar[str] = "specs"

    #: the first link mode is the complex pole pair of a model nearest to this; |S| is judged
    #: at that mode [Hz]. "auto": the twin's 28 Hz for the twin's data, the dominant resonance
    #: of the nominal model for imported data (:func:`rrrvib.synth.auto.dominant_mode`); read
    #: as 28.0 with :attr:`mode_auto` set
    mode_hz: float = auto_option(kind="float", lo=0.0, lo_open=True, hi=1e5)
    #: phase margin >= this [deg]
    pm_min_deg: float = option(30.0, lo=0.0, hi=180.0)
    #: |S| at the mode <= this [dB]
    s_at_mode_max_db: float = option(-14.0, lo=-200.0, hi=200.0)
    #: max |S| <= this [dB]
    s_max_db: float = option(7.0, lo=-200.0, hi=200.0)
    #: damping ratio of the dominant 15-60 Hz closed-loop modes (force -> tip) >= this
    #: (:mod:`rrrvib.analysis.closed_loop_modes`; synth's verification)
    cl_zeta_min: float = option(0.08, lo=0.0, hi=1.0)
    #: whether ``mode_hz`` was "auto" (then ``mode_hz`` holds the twin's mode)
    mode_auto: bool = field(default=False, init=False, compare=False)

    def check(self) -> None:
        if self.mode_hz == AUTO:
            object.__setattr__(self, "mode_hz", TWIN_MODE_HZ)
            object.__setattr__(self, "mode_auto", True)

    def at_mode(self, mode_hz: float) -> "Specs":
        """The same limits with the mode set to ``mode_hz`` [Hz] (no longer "auto")."""
        return replace(self, mode_hz=float(mode_hz))
