"""The time-domain experiments of a validation on the twin (Kostic, de Jager & Steinbuch,
Sec. 5): the FRF re-measured at raised ``k_d,3``, the point-to-point task of Fig. 3 at nominal
and raised ``k_d,3``, and the letters of Figs. 13-16; the compensator of eq. (7) in the
twin's loop, eq. (8).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import control as ct

from ..analysis.margins import attenuation_band_hz
from ..axes import AXIS_INDEX
from .experiments import compensator_abcd, raised_kd3, run_letters, run_task
from .options import ValidationSetup
from .twin_kd3 import kd3_peak_gain_db

__all__ = ["excite_raised_kd3", "frf_from_excitation", "run_experiments"]


def excite_raised_kd3(setup: ValidationSetup, q_config, axis: str) -> dict:
    """Excitation experiment at raised ``k_d,3`` in one configuration, on the twin.

    :func:`rrrvib.excite.core.run_excitation` with the ``[controller] kd_scale`` of joint 3
    multiplied by ``kd3_factor``, a record of ``kd3_excite_duration_s`` along ``axis`` and
    ``q_config`` as the only configuration; the rest of ``[excite]`` as configured.
    """
    from ..excite.core import run_excitation

    q = [float(v) for v in q_config]
    opts = dataclasses.replace(setup.excite, duration_s=setup.options.kd3_excite_duration_s,
                               axes=(axis,), q1_rad=q[0], q2_grid_rad=(q[1],),
                               q3_grid_rad=(q[2],), record_observer=False)
    return run_excitation(raised_kd3(setup.twin, setup.options.kd3_factor), opts, setup.seed)


def frf_from_excitation(result: dict, axis: str, nperseg: int):
    """H1 FRF ``3p''_axis / 3f_axis`` of the first configuration of an excitation result."""
    from ..signal.spectral import frf_h1

    ax = list(result["axes"]).index(axis)
    ch = AXIS_INDEX[axis]
    f_in = np.asarray(result["force_3_n"])[0, ax, :, ch]
    a_out = np.asarray(result["accel_3_m_s2"])[0, ax, :, ch]
    return frf_h1(f_in, a_out, float(result["fs_hz"]), nperseg=int(min(nperseg, f_in.size)))


def _ratio(num, den):
    """``num / den`` (None when either is missing, inf for a zero ``den``)."""
    if num is None or den is None or not (np.isfinite(num) and np.isfinite(den)):
        return None
    return float(num / den) if den > 0 else float("inf")


def run_experiments(K_by_axis: dict, setup: ValidationSetup, mode_hz: float, tick=None, *,
                    nominal_loop=None, q_config_rad=None):
    """The task at nominal and raised ``k_d,3`` and the letters, with the checks they decide.

    Parameters
    ----------
    K_by_axis : dict
        Axis -> implemented compensator ``K_impl`` (discrete, accelerometer -> force).
    setup : ValidationSetup
    mode_hz : float
        Where the y3 PSD peak is sought (the nominal model's first mode).
    tick : callable, optional
        Called after each experiment.
    nominal_loop : dict, optional
        The designed loop (``freq_hz``, ``L`` on the nominal model): where its ``|S|`` is at
        most ``letters_act_s_db`` around ``mode_hz`` is the band of the letters' in-band
        comparison (None, or no such band: not judged).
    q_config_rad : array_like (n_cfg, 3), optional
        The measured configurations, at which the raised-``k_d,3`` FRF peak gain of the
        linearised twin is reported (``kd3_peak_gain_db``).

    Returns
    -------
    checks : dict
        ``psd_peak_reduction``, ``psd_peak_reduction_kd3``, ``letters_error_ratio`` (same
        window, never on / switched on, ``letters_error_band_hz``),
        ``letters_error_ratio_band`` (same, in ``act_band_hz``), ``ringdown_ratio`` (task's
        ring-down time off / on), ``torque_limits`` -> bool.
    summary : dict
        The experiments' entries of the validation summary.
    arrays : dict
        ``task``, ``task_kd3``, ``letters`` time histories and PSDs.
    """
    tick = tick or (lambda: None)
    opts, params, seed = setup.options, setup.twin, setup.seed
    act_band_hz = None
    if nominal_loop is not None:
        act_band_hz = attenuation_band_hz(nominal_loop["freq_hz"], nominal_loop["L"], mode_hz,
                                          opts.letters_act_s_db)
    comp = compensator_abcd({a: ct.ss(K) for a, K in K_by_axis.items()})
    task = run_task(params, opts, comp, seed=seed, mode_hz=mode_hz, tag=1)
    tick()
    p_kd3 = raised_kd3(params, opts.kd3_factor)
    task_k = run_task(p_kd3, opts, comp, seed=seed, mode_hz=mode_hz, tag=2)
    tick()
    letters = run_letters(p_kd3 if opts.letters_raised_kd3 else params, opts, comp, seed=seed,
                          tag=3, act_band_hz=act_band_hz)
    tick()
    viol = {"task": int(task["torque_limit_violations"].sum()),
            "task_kd3": int(task_k["torque_limit_violations"].sum()),
            "letters": int(letters["torque_limit_violations"].sum())}
    red, red_k = task["reduction"], task_k["reduction"]
    lr = letters["rms"]
    judged = ("before_vib_m", "after_vib_m") if "before_vib_m" in lr else ("before_m", "after_m")
    ratio = lr[judged[0]] / lr[judged[1]] if lr[judged[1]] > 0 else np.inf
    sw = letters["same_window"]
    ratio_vib = _ratio(sw["off_vib_m"], sw["on_vib_m"])
    ratio_band = _ratio(sw["off_band_m"], sw["on_band_m"])
    ring = {k: task["ringdown"][k]["ringdown_s"] for k in ("off", "on")}
    ring_k = {k: task_k["ringdown"][k]["ringdown_s"] for k in ("off", "on")}
    ring_ratio = _ratio(ring["off"], ring["on"])
    checks = {
        "psd_peak_reduction": bool(red["reduction_db"] >= opts.psd_reduction_min_db),
        "psd_peak_reduction_kd3": bool(red_k["reduction_db"] >= opts.psd_reduction_min_db),
        "letters_error_ratio": bool(ratio_vib is not None
                                    and ratio_vib >= opts.letters_error_ratio_min),
        "letters_error_ratio_band": bool(ratio_band is not None
                                         and ratio_band >= opts.letters_band_ratio_min),
        "ringdown_ratio": bool(ring_ratio is not None and ring_ratio >= opts.ringdown_ratio_min),
        "torque_limits": sum(viol.values()) == 0,
    }
    summary = {
        "psd_peak_reduction_db": red["reduction_db"],
        "psd_peak_hz": red["peak_hz"],
        "psd_band_reduction_db": red["band_reduction_db"],
        "psd_peak_reduction_db_kd3": red_k["reduction_db"],
        "psd_peak_hz_kd3": red_k["peak_hz"],
        "psd_band_reduction_db_kd3": red_k["band_reduction_db"],
        "letters_text": opts.letters_text,
        "letters_enable_s": letters["enable_s"],
        "letters_rms_error_before_m": lr["before_m"],
        "letters_rms_error_after_m": lr["after_m"],
        "letters_rms_error_after_uncompensated_m": lr["after_off_m"],
        "letters_rms_error_ratio": ratio,
        "letters_rms_error_ratio_judged_on": ("vibration band" if judged[0] == "before_vib_m"
                                              else "total"),
        "letters_rms_vibration_error_before_m": lr.get("before_vib_m"),
        "letters_rms_vibration_error_after_m": lr.get("after_vib_m"),
        "letters_rms_vibration_error_after_uncompensated_m": lr.get("after_off_vib_m"),
        "letters_rms_encoder_error_before_m": lr["before_enc_m"],
        "letters_rms_encoder_error_after_m": lr["after_enc_m"],
        "letters_before_after_ratio": ratio,
        "letters_same_window_ratio_10_100": ratio_vib,
        "letters_same_window_ratio_band": ratio_band,
        "letters_act_band_hz": None if act_band_hz is None else [float(v) for v in act_band_hz],
        "letters_rms_band_error_after_m": sw["on_band_m"],
        "letters_rms_band_error_after_uncompensated_m": sw["off_band_m"],
        "ringdown_s_off": ring["off"],
        "ringdown_s_on": ring["on"],
        "ringdown_ratio": ring_ratio,
        "ringdown_band_hz": [float(v) for v in task["ringdown"]["band_hz"]],
        "ringdown_floor_s": task["ringdown"]["floor_s"],
        "ringdown_s_off_kd3": ring_k["off"],
        "ringdown_s_on_kd3": ring_k["on"],
        "kd3_peak_gain_db": (None if q_config_rad is None or not np.size(q_config_rad) else
                             kd3_peak_gain_db(params, q_config_rad, opts.kd3_factor)),
        "torque_limit_violations": sum(viol.values()),
        "torque_limit_violations_by_experiment": viol,
        "kd3_factor": opts.kd3_factor,
    }
    arrays = {"task": _task_arrays(task), "task_kd3": _task_arrays(task_k),
              "letters": _letters_arrays(letters)}
    return checks, summary, arrays


def _experiment_arrays(res: dict, keys, groups) -> dict:
    """The arrays of one experiment for validate.h5: ``keys`` as they are, ``groups`` (runs,
    PSDs, windows) as sub-groups, the switch-on time and the torque-limit violations."""
    out = {k: res[k] for k in keys}
    out["enable_s"] = np.float64(res["enable_s"])
    out.update({name: dict(res[name]) for name in groups})
    out["torque_limit_violations"] = res["torque_limit_violations"]
    return out


def _task_arrays(task):
    return _experiment_arrays(task, ("t_s", "q_ref_rad", "qd_ref_rad_s", "qdd_ref_rad_s2",
                                     "accel_ref_3_m_s2"), ("off", "on", "psd"))


def _letters_arrays(let):
    return _experiment_arrays(let, ("t_s", "p_ref_0_m", "pd_ref_0_m_s", "pdd_ref_0_m_s2",
                                    "char_index", "char_span_s", "q_ref_rad", "qd_ref_rad_s",
                                    "qdd_ref_rad_s2", "accel_ref_3_m_s2"),
                              ("on", "off", "windows_s"))
