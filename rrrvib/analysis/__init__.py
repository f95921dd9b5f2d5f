"""Loop analysis shared by synthesis and validation: frequency responses, the frequency grid,
modes, margins and ``|S|``, the Nyquist test and the verdict on a loop.

Modules, each below the next that uses it:

``lti``        time base, state-space matrices, poles, ZOH discretisation
``freqresp``   fast SISO frequency response on arbitrary points
``modes``      natural frequency and damping of the lightly damped poles
``grid``       the frequency grid (log-spaced, optionally resolving the modes)
``margins``    phase, gain and modulus margins, ``|S|`` at a frequency
``nyquist``    encirclements and the Nyquist stability test
``loop``       ``L = -P K`` on points and on a resolved grid, closed-loop poles
``closed_loop_modes``  the closed loop's modes, damping and residue-based dominance in force -> tip
``judge``      a loop's row of the validation table against acceptance limits

Nothing here imports :mod:`rrrvib.synth`, :mod:`rrrvib.validate` or :mod:`rrrvib.ident`.
"""

from .closed_loop_modes import (ClosedLoopMode, closed_loop_modes, dominant_modes,
                                min_dominant_zeta)
from .freqresp import freqresp_evaluator, freqresp_points
from .grid import frequency_grid_hz
from .judge import judge_loop, margins_row
from .loop import closed_loop_poles, loop_points, parametric_loop
from .lti import count_unstable_poles, discretize_plant, is_discrete, s_plane_poles, ss_matrices
from .margins import LoopMargins, loop_margins, sensitivity_at_db
from .modes import mode_of, pole_frequencies
from .nyquist import (encirclements, nyquist_check, nyquist_resolved, nyquist_stable,
                      nyquist_winding)

__all__ = ["freqresp_points", "freqresp_evaluator", "frequency_grid_hz", "judge_loop",
           "margins_row", "loop_points", "parametric_loop", "closed_loop_poles",
           "is_discrete", "ss_matrices", "s_plane_poles", "count_unstable_poles",
           "discretize_plant", "LoopMargins", "loop_margins", "sensitivity_at_db", "mode_of",
           "pole_frequencies", "encirclements", "nyquist_check", "nyquist_resolved",
           "nyquist_stable", "nyquist_winding", "ClosedLoopMode", "closed_loop_modes",
           "dominant_modes", "min_dominant_zeta"]
