"""Synth with every default on the test machines of tests/test_synth_machines.py: per plant
gamma, the loop on the measured FRF (PM, |S| at the mode, max |S|) and the design's seconds
(wall and CPU: the CPU time is what a loaded machine changes least).

``python bench/bench_synth_machines.py [lmi|riccati]``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]


def main(solver: str = "lmi") -> None:
    from rrrvib.specs import Specs
    from rrrvib.synth.options import SynthOptions
    from rrrvib.synth.stage import design_axes
    from machines import modal_identification, modal_tf
    from test_synth_machines import MACHINES

    for name, (model, fs, _mode, unit) in MACHINES.items():
        ident = modal_identification(modal_tf(model), fs, unit=unit)
        t0, c0 = time.perf_counter(), time.process_time()
        d = design_axes(ident, SynthOptions(solver=solver), Specs())["tip"]
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        r = d.verification["measured"][0]
        print(f"{name}: mode {d.mode_freq_hz:.1f} Hz, gamma {d.gamma:.3f}, PM on data "
              f"{r['pm_deg']:.1f} deg, |S(mode)| {r['s_at_mode_db']:.1f} dB, max |S| "
              f"{r['s_max_db']:.1f} dB, {'stable' if r['stable'] else 'UNSTABLE'}, "
              f"synth {dt:.2f} s wall, {dc:.2f} s CPU ({solver})")


if __name__ == "__main__":
    main(*sys.argv[1:])
