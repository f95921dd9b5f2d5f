"""The twin's first y3 mode and its motion loop against joint 3's derivative gain (Sec. 5).

The paper raises ``k_d,3`` to amplify the 28 Hz resonance and tests the compensator on the
changed plant. These functions measure, on the linearised sampled-data loop
(:func:`rrrvib.sim.linearize.linearize`), what a raise does to the twin: the first y3 mode
(frequency, damping ratio), the peak of the FRF ``3p''_y / 3f_y`` at that mode, and the margins
of the joint-3 motion loop (broken at joint 3's torque, encoder, observer and ZOH included).
"""

from __future__ import annotations

import numpy as np

from ..analysis.freqresp import freqresp_evaluator
from ..analysis.margins import loop_margins
from ..sim.linearize import LinearTwin, joint_loop, linearize
from .experiments import AXIS_INDEX, raised_kd3

__all__ = ["mode_peak", "joint_margins", "kd3_point", "kd3_curve", "kd3_peak_gain_db",
           "KD3_SCALES"]

KD3_SCALES = (0.3, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 40.0, 80.0)


def mode_peak(lin: LinearTwin, axis: str = "y", half_width_hz: float = 2.0):
    """Peak of ``|3p''_i / 3f_i|`` near the first mode along ``axis``.

    Parameters
    ----------
    lin : LinearTwin
    axis : {"y", "z"}
    half_width_hz : float
        The peak is sought within the mode's frequency +- this.

    Returns
    -------
    (freq_hz, peak_db) : tuple of float
        Where the magnitude of ``sys_accel_true`` (force along ``axis`` in frame 3 -> true tip
        acceleration along ``axis``) peaks and its value [dB re (m/s^2)/N]; the grid is refined
        twice around its maximum (resolution ~1e-5 Hz).
    """
    i = AXIS_INDEX[axis]
    f0 = float((lin.freq_y_hz if axis == "y" else lin.freq_z_hz)[0])
    evaluate = freqresp_evaluator(lin.sys_accel_true[i, i])
    lo, hi = f0 - half_width_hz, f0 + half_width_hz
    for _ in range(3):
        f = np.linspace(lo, hi, 401)
        mag = np.abs(evaluate(f))
        k = int(np.argmax(mag))
        lo, hi = f[max(k - 1, 0)], f[min(k + 1, f.size - 1)]
    return float(f[k]), float(20.0 * np.log10(mag[k]))


def joint_margins(lin: LinearTwin, joint: int = 2, freq_hz=None):
    """Margins of the motion loop broken at one joint's torque (other joints closed).

    Parameters
    ----------
    lin : LinearTwin
    joint : int
        0, 1 or 2 (joint 3).
    freq_hz : array_like, optional
        Grid [Hz]; default 4000 log-spaced points from 0.1 Hz to just below Nyquist.

    Returns
    -------
    rrrvib.analysis.margins.LoopMargins
    """
    if freq_hz is None:
        nyquist_hz = 0.5 / float(lin.sys_torque.dt)
        freq_hz = np.geomspace(0.1, 0.998 * nyquist_hz, 4000)
    freq_hz = np.asarray(freq_hz, float)
    return loop_margins(joint_loop(lin, joint, freq_hz), freq_hz)


def kd3_point(params, q_config, scale: float = 1.0) -> dict:
    """The first y3 mode, its FRF peak and the joint-3 loop with ``k_d,3`` scaled.

    Parameters
    ----------
    params : TwinParams
    q_config : array_like (3,)
        Configuration held by the motion controller [rad].
    scale : float
        Multiplier of ``k_d,3`` (:func:`rrrvib.validate.experiments.raised_kd3`).

    Returns
    -------
    dict
        ``freq_hz``, ``zeta`` (first y3 mode), ``freq2_hz`` (second), ``peak_db``,
        ``peak_freq_hz`` (:func:`mode_peak`), ``stable`` (every closed-loop pole inside the unit
        circle), ``max_pole_abs``, ``pm_deg``, ``gm_db``, ``crossover_hz``, ``gm_freq_hz``
        (joint-3 loop, :func:`joint_margins`).
    """
    p = raised_kd3(params, scale) if scale != 1.0 else params
    lin = linearize(p, q_config)
    f_pk, pk = mode_peak(lin, "y")
    m = joint_margins(lin, 2)
    r = float(np.max(np.abs(lin.poles_z)))
    return {"freq_hz": float(lin.freq_y_hz[0]), "zeta": float(lin.damping_y[0]),
            "freq2_hz": float(lin.freq_y_hz[1]), "peak_db": pk, "peak_freq_hz": f_pk,
            "stable": r < 1.0, "max_pole_abs": r, "pm_deg": m.pm_deg, "gm_db": m.gm_db,
            "crossover_hz": m.pm_freq_hz, "gm_freq_hz": m.gm_freq_hz}


def kd3_curve(params, q_config, scales=KD3_SCALES) -> list[dict]:
    """:func:`kd3_point` for each ``k_d,3`` scale (with ``"scale"`` added to each dict)."""
    return [dict(kd3_point(params, q_config, s), scale=float(s)) for s in scales]


def kd3_peak_gain_db(params, q_configs, factor: float) -> list[float]:
    """Raised minus nominal FRF peak at the first y3 mode, per configuration [dB].

    Parameters
    ----------
    params : TwinParams
    q_configs : array_like (n_cfg, 3)
        Configurations [rad].
    factor : float
        ``k_d,3`` multiplier (``[validate] kd3_factor``).

    Returns
    -------
    list of float
        ``mode_peak`` (``y``) of the linearised loop with ``k_d,3 x factor`` minus that at
        nominal ``k_d,3`` (positive: the raise amplifies the resonance, as in the paper).
    """
    raised = raised_kd3(params, factor)
    return [mode_peak(linearize(raised, q))[1] - mode_peak(linearize(params, q))[1]
            for q in np.asarray(q_configs, float).reshape(-1, 3)]
