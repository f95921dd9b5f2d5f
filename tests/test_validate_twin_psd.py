"""On the twin: the Fig. 3 task's y3 PSD reduction at the mode agrees with |S| of the linearised
loop (twin linearised at the end of the motion, the compensator's discrete response): on the
accelerometer output when the compensator regulates it, on the deviation from the expected
output when it regulates that."""

import numpy as np
import pytest

from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize
from rrrvib.synth.design import design_compensator
from plants import bandpass_ba, representative_uncertainty_weight, tip_plant
from rrrvib.validate.experiments import compensator_abcd, expected_accel_3, psd, run_task
from rrrvib.analysis import freqresp_points
from rrrvib.validate.options import ValidateOptions

FS = 1000.0


@pytest.fixture(scope="module")
def task_and_loop():
    params = TwinParams()
    d = design_compensator(tip_plant(), bandpass_ba(FS), representative_uncertainty_weight(), FS,
                           solver="riccati")
    tasks = {}
    for kind in ("accel", "deviation"):
        opts = ValidateOptions(compensator_input=kind)
        tasks[kind] = run_task(params, opts, compensator_abcd({"y": d.K_impl}), seed=3,
                               mode_hz=28.0)
    lt = linearize(params, np.asarray(opts.task_q_end_rad))
    return tasks, lt.sys_accel[1, 1], d.K_impl, params, opts


def _s_db(P_y, K, f0):
    L = -freqresp_points(P_y, [f0]) * freqresp_points(K, [f0])
    return float(-20 * np.log10(abs(1 + L[0])))


def test_psd_reduction_matches_sensitivity_of_the_linearised_twin(task_and_loop):
    tasks, P_y, K, _, _ = task_and_loop
    red = tasks["accel"]["reduction"]
    s_db = _s_db(P_y, K, red["peak_hz"])
    assert s_db < -10.0                                   # the loop attenuates the mode
    assert red["reduction_db"] == pytest.approx(-s_db, abs=3.0), (red["reduction_db"], s_db)


def test_deviation_input_attenuates_the_deviation_by_the_sensitivity(task_and_loop):
    tasks, P_y, K, params, opts = task_and_loop
    task = tasks["deviation"]
    ref = expected_accel_3(task["q_ref_rad"], task["qd_ref_rad_s"], task["qdd_ref_rad_s2"],
                           params)[:, 1]
    p = {}
    for run in ("off", "on"):
        f, p[run] = psd(task[run]["accel_3_m_s2"][:, 1] - ref, FS, opts.psd_nperseg)
    band = np.abs(f - 28.0) <= opts.psd_halfband_hz
    k = int(np.flatnonzero(band)[np.argmax(p["off"][band])])
    reduction = 10 * np.log10(p["off"][k] / p["on"][k])
    s_db = _s_db(P_y, K, f[k])
    assert reduction == pytest.approx(-s_db, abs=3.0), (reduction, s_db)
    # the measured output keeps the reference motion's own content at the mode: less reduction
    assert task["reduction"]["reduction_db"] < tasks["accel"]["reduction"]["reduction_db"]
