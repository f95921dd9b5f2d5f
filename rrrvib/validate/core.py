"""The validate stage's numerical core: frequency-domain robustness checks and time-domain tests.

:func:`run_validation` takes the compensator design, the measured FRFs and the configuration
and returns a JSON-serialisable ``summary`` and the ``arrays`` behind every figure. No file I/O.
"""

from __future__ import annotations

import copy
import time

import numpy as np
import control as ct

from ..analysis.freqresp import freqresp_points
from ..analysis.judge import judge_loop
from ..analysis.loop import closed_loop_poles, loop_points, parametric_loop
from ..analysis.lti import count_unstable_poles, discretize_plant
from ..analysis.margins import sensitivity_at_db
from ..analysis.modes import mode_of
from ..axes import AXIS_INDEX
from ..io.jsonsafe import json_safe
from .experiments import compensator_abcd, raised_kd3, run_letters, run_task
from .options import validate_options

__all__ = ["run_validation", "nominal_plant_discrete"]


def nominal_plant_discrete(G_nom, fs_hz, cfg):
    """The nominal plant on the controller's grid: ZOH of ``G_nom`` (times the synthesis delay).

    A continuous ``G_nom`` is discretised as the synthesis does
    (:func:`rrrvib.analysis.lti.discretize_plant` with ``[synth] delay_samples``), so the
    nominal loop checked here is the loop the compensator was designed on; a discrete
    ``G_nom`` is used as it is.
    """
    G = ct.ss(G_nom)
    if G.isdtime(strict=True):
        return G
    delay = int((cfg.get("synth") or {}).get("delay_samples", 0))
    return discretize_plant(G, 1.0 / fs_hz, delay)


def _measured_mode_hz(freq_hz, P, reliable, mode_ref_hz):
    """Peak of ``|P|`` on reliable lines within 20 % of ``mode_ref_hz`` (else ``mode_ref_hz``)."""
    sel = reliable & (freq_hz >= 0.8 * mode_ref_hz) & (freq_hz <= 1.2 * mode_ref_hz)
    if not np.any(sel):
        return float(mode_ref_hz)
    idx = np.nonzero(sel)[0]
    return float(freq_hz[idx[int(np.argmax(np.abs(P[idx])))]])


def _reliable(freq_hz, coherence, opts):
    lo, hi = opts.judge_band_hz
    return (np.asarray(coherence) >= opts.coherence_min) & (freq_hz >= lo) & (freq_hz <= hi)


def _case_row(name, kind, row, mode_hz):
    keys = ("stable", "encirclements", "nyquist_resolved", "pm_deg", "pm_hz", "gm_db", "gm_hz",
            "mm", "s_at_mode_db", "s_max_db", "s_max_hz", "n_gain_crossings", "checks", "passed")
    out = {"name": name, "kind": kind, "mode_hz": mode_hz}
    out.update({k: row[k] for k in keys})
    return out


def _judge_measured(name, kind, freq_hz, P, coh, K, n_ol, opts, mode_ref_hz):
    """Row of a measured FRF: Nyquist on every line, margins and |S| on reliable lines, |S| at
    the FRF's own mode (the peak of ``|P|`` near ``mode_ref_hz``)."""
    rel = _reliable(freq_hz, coh, opts)
    L = loop_points(P, freq_hz, K)
    mode = _measured_mode_hz(freq_hz, P, rel, mode_ref_hz)
    row = judge_loop(name, freq_hz, L, opts, n_open_loop_unstable=n_ol, reliable=rel,
                     s_at_mode_db=sensitivity_at_db(freq_hz, L, mode, rel))
    sm = row["s_at_mode_db"]
    row["checks"]["s_at_mode_db"] = None if np.isnan(sm) else bool(sm <= opts.s_at_mode_max_db)
    row["passed"] = bool(row["stable"] and all(v is not False for v in row["checks"].values()))
    r = _case_row(name, kind, row, mode)
    lo, hi = opts.judge_band_hz
    band = (freq_hz >= lo) & (freq_hz <= hi)
    r["reliable_fraction"] = float(np.mean(rel[band])) if np.any(band) else 0.0
    return r, L, rel


def _frf_from_excitation(result, axis, nperseg):
    """H1 FRF ``3p''_axis / 3f_axis`` of the first configuration of an excitation result."""
    from ..signal.spectral import frf_h1

    ax = list(result["axes"]).index(axis)
    ch = AXIS_INDEX[axis]
    f_in = np.asarray(result["force_3_n"])[0, ax, :, ch]
    a_out = np.asarray(result["accel_3_m_s2"])[0, ax, :, ch]
    return frf_h1(f_in, a_out, float(result["fs_hz"]), nperseg=int(min(nperseg, f_in.size)))


def _excite_raised_kd3(cfg, q_config, opts, axes):
    """Excitation experiment at raised ``k_d,3`` in one configuration, on the twin.

    Uses :func:`rrrvib.excite.core.run_excitation` with the ``[controller] kd_scale`` of joint 3
    multiplied by ``kd3_factor``, a record of ``kd3_excite_duration_s`` and ``q_config`` as the
    only configuration.
    """
    cfg2 = copy.deepcopy(cfg)
    ctrl = cfg2.setdefault("controller", {})
    kd = list(ctrl.get("kd_scale", (1.0, 1.0, 1.0)))
    kd[2] = float(kd[2]) * opts.kd3_factor
    ctrl["kd_scale"] = kd
    from ..excite.core import run_excitation

    ex = cfg2.setdefault("excite", {})
    ex["duration_s"] = float(opts.kd3_excite_duration_s)
    ex["axes"] = list(axes)
    q = [float(v) for v in q_config]
    ex["q1_rad"], ex["q2_grid_rad"], ex["q3_grid_rad"] = q[0], [q[1]], [q[2]]
    ex["record_observer"] = False
    return run_excitation(cfg2)


def _nominal_config_index(frf, axis, G_nom, reliable_all):
    """Configuration whose measured FRF is closest to ``G_nom`` (mean squared dB error)."""
    f = np.asarray(frf["freq_hz"], float)
    ai = list(frf["axes"]).index(axis)
    g = freqresp_points(ct.ss(G_nom), f)
    H = np.asarray(frf["H"])[:, ai, AXIS_INDEX[axis]]
    err = []
    for i in range(H.shape[0]):
        m = reliable_all[i] & (np.abs(H[i]) > 0)
        d = 20 * np.log10(np.abs(H[i][m]) / np.abs(g[m])) if np.any(m) else np.array([np.inf])
        err.append(float(np.mean(d * d)))
    return int(np.argmin(err))


def run_validation(design: dict, frf: dict, cfg: dict, *, progress=None,
                   time_domain: bool = True) -> dict:
    """Validate a vibration compensator on the measured FRFs and on the twin.

    Parameters
    ----------
    design : dict
        ``fs_hz``, ``axes`` (e.g. ``["y"]``) and per axis a dict with ``K_impl`` (discrete
        SISO ``control.StateSpace`` from the accelerometer channel [m/s^2] to the force on that
        axis [N], ``u = K_impl y``), ``G_nom`` (continuous nominal model ``3p''/3f``),
        ``F_ba`` (accelerometer filter ``(b, a)``), ``W_m`` (uncertainty weight, optional).
    frf : dict
        ``freq_hz`` (nf,), ``H`` (n_cfg, n_force_axes, 3, nf) complex ``3p''_j / 3f_i``,
        ``coherence`` (same shape), ``axes`` (force axes), ``q_config_rad`` (n_cfg, 3).
    cfg : dict
        The whole parsed configuration; ``[validate]`` is read by
        :func:`rrrvib.validate.options.validate_options`, ``[robot]``, ``[controller]``,
        ``[sensor]`` build the twin.
    progress : callable ``(done, total)``, optional
    time_domain : bool
        ``False``: only the loops on the nominal model and the measured FRFs (no simulation:
        no raised-``k_d,3`` re-measurement, no task, no letters); ``summary`` then holds
        ``passed``, ``checks`` (``frequency_cases``), ``cases``, ``mode_hz``, ``options``.

    Returns
    -------
    dict
        ``summary`` (JSON-serialisable): ``passed``, ``checks`` (the targets and whether each
        is met), ``cases`` (one row per axis and plant: ``name``, ``kind``, ``stable``,
        ``pm_deg``, ``gm_db``, ``mm``, ``s_at_mode_db``, ``s_max_db``, ``s_max_hz``,
        ``mode_hz``, ``checks``, ``passed``, ...), ``psd_peak_reduction_db``,
        ``psd_peak_reduction_db_kd3``, ``letters_rms_error_before_m``,
        ``letters_rms_error_after_m``, ``torque_limit_violations``, ``options``,
        ``wall_time_s``; ``arrays``: nested dict of numpy arrays (loop curves, FRFs, time
        histories, PSDs) for HDF5 and the figures.

    Notes
    -----
    Frequency domain (Kostic, de Jager & Steinbuch, Figs. 10-11): ``L = -P K_impl`` with ``P``
    the nominal model (ZOH-discretised, exact on the unit circle), each measured FRF, and the
    FRF re-measured at raised ``k_d,3``; stability by the Nyquist criterion on the points, the
    margins and ``|S|`` judged only on lines with coherence ``>= coherence_min``.
    Time domain (Sec. 5): the compensator of eq. (7) in the twin's loop, eq. (8).
    """
    t_start = time.perf_counter()
    opts = validate_options(cfg)
    fs = float(design["fs_hz"])
    axes = list(design["axes"])
    for a in axes:
        if a not in AXIS_INDEX:
            raise ValueError(f"design axis {a!r} is not one of x, y, z")
        if "K_impl" not in design.get(a, {}):
            raise ValueError(f"design[{a!r}] has no K_impl")
    total = 3 * len(axes) + 3
    done = [0]

    def tick():
        done[0] += 1
        if progress is not None:
            progress(min(done[0], total), total)

    from ..robot.params import TwinParams

    params = TwinParams.from_config(cfg)
    if abs(params.controller.fs_hz - fs) > 1e-9:
        raise ValueError(f"design fs_hz = {fs} differs from [controller] fs_hz = "
                         f"{params.controller.fs_hz}")
    f_meas = np.asarray(frf["freq_hz"], float)
    H_all = np.asarray(frf["H"], complex)
    C_all = np.asarray(frf["coherence"], float)
    q_cfg = np.asarray(frf["q_config_rad"], float)
    frf_axes = list(frf["axes"])
    cases, arrays = [], {"freq": {}, "filter": {}}
    mode_by_axis = {}
    for axis in axes:
        d = design[axis]
        K = ct.ss(d["K_impl"])
        n_ol_K = count_unstable_poles(K)
        arr = {}
        # --- nominal model ----------------------------------------------------------------
        mode_nom = opts.mode_hz
        if d.get("G_nom") is not None:
            G = d["G_nom"]
            try:
                mode_nom = mode_of(G, opts.mode_hz)[0]
            except ValueError:          # no complex pole pair: the configured mode
                pass
            P_d = nominal_plant_discrete(G, fs, cfg)
            f_n, L_n = parametric_loop(P_d, K, fs, opts.n_freq_points)
            L_mode = -freqresp_points(P_d, [mode_nom]) * freqresp_points(K, [mode_nom])
            row = judge_loop(f"{axis}: nominal", f_n, L_n, opts,
                             n_open_loop_unstable=n_ol_K + count_unstable_poles(P_d),
                             s_at_mode_db=float(-20 * np.log10(abs(1 + L_mode[0]))))
            poles = closed_loop_poles(P_d, K)
            r = _case_row(row["name"], "nominal", row, mode_nom)
            r["max_closed_loop_pole_abs"] = float(np.max(np.abs(poles))) if poles.size else 0.0
            r["stable_by_poles"] = bool(r["max_closed_loop_pole_abs"] < 1.0)
            r["passed"] = bool(r["passed"] and r["stable_by_poles"])
            cases.append(r)
            arr["nominal"] = {"freq_hz": f_n, "L": L_n, "S_db": -20 * np.log10(np.abs(1 + L_n)),
                              "P": freqresp_points(P_d, f_n),
                              "G_nom": freqresp_points(ct.ss(G), f_n)}
        mode_by_axis[axis] = mode_nom
        tick()
        # --- measured FRFs ----------------------------------------------------------------
        if axis in frf_axes:
            ai = frf_axes.index(axis)
            ch = AXIS_INDEX[axis]
            P_m = H_all[:, ai, ch]
            coh = C_all[:, ai, ch]
            Ls, rel_all = [], []
            for i in range(P_m.shape[0]):
                r, L_i, rel = _judge_measured(f"{axis}: config {i:02d}", "measured", f_meas,
                                              P_m[i], coh[i], K, n_ol_K, opts, mode_nom)
                r["q_config_rad"] = q_cfg[i].tolist()
                cases.append(r)
                Ls.append(L_i)
                rel_all.append(rel)
            arr["measured"] = {"freq_hz": f_meas, "P": P_m, "L": np.array(Ls),
                               "S_db": -20 * np.log10(np.abs(1 + np.array(Ls))),
                               "coherence": coh, "reliable": np.array(rel_all)}
            nom_idx = (_nominal_config_index(frf, axis, d["G_nom"], rel_all)
                       if d.get("G_nom") is not None else 0)
        else:
            nom_idx = 0
        tick()
        arr["K_impl"] = {"freq_hz": f_meas if f_meas.size else np.geomspace(1.0, fs / 2, 2000),
                         "K": freqresp_points(K, f_meas if f_meas.size
                                              else np.geomspace(1.0, fs / 2, 2000))}
        arrays["freq"][axis] = arr
        if not time_domain:
            continue
        # --- plant re-measured at raised k_d3 ---------------------------------------------
        q_nom = q_cfg[nom_idx] if q_cfg.size else np.asarray(opts.task_q_start_rad)
        ex = _excite_raised_kd3(cfg, q_nom, opts, [axis])
        f_k, P_k, coh_k = _frf_from_excitation(ex, axis, 4096)
        r, L_k, rel_k = _judge_measured(f"{axis}: k_d3 x{opts.kd3_factor:g}", "kd3", f_k, P_k,
                                        coh_k, K, n_ol_K, opts, mode_nom)
        r["q_config_rad"] = np.asarray(q_nom).tolist()
        cases.append(r)
        arr["kd3"] = {"freq_hz": f_k, "P": P_k, "L": L_k, "S_db": -20 * np.log10(np.abs(1 + L_k)),
                      "coherence": coh_k, "reliable": rel_k}
        if d.get("F_ba") is not None:
            b, a = (np.atleast_1d(np.asarray(x, float)) for x in d["F_ba"])
            ff = np.geomspace(0.5, fs / 2, 1000)
            arrays["filter"][axis] = {"freq_hz": ff,
                                      "F": freqresp_points(ct.tf(b, a, 1.0 / fs), ff),
                                      "b": b, "a": a}
        tick()
    if not time_domain:
        passed = all(c["passed"] for c in cases)
        summary = {"passed": passed, "checks": {"frequency_cases": passed},
                   "requirements": ["frequency_cases"],
                   "failed_requirements": [] if passed else ["frequency_cases"],
                   "missed_targets": [], "cases": cases,
                   "mode_hz": mode_by_axis, "options": opts.as_dict(),
                   "wall_time_s": time.perf_counter() - t_start}
        return {"summary": json_safe(summary), "arrays": arrays}
    # --- time domain ------------------------------------------------------------------------
    comp = compensator_abcd({a: ct.ss(design[a]["K_impl"]) for a in axes})
    mode_t = mode_by_axis.get("y", next(iter(mode_by_axis.values())))
    seed = int(cfg.get("seed", 0))
    task = run_task(params, opts, comp, seed=seed, mode_hz=mode_t, tag=1)
    tick()
    p_kd3 = raised_kd3(params, opts.kd3_factor)
    task_k = run_task(p_kd3, opts, comp, seed=seed, mode_hz=mode_t, tag=2)
    tick()
    letters = run_letters(p_kd3 if opts.letters_raised_kd3 else params, opts, comp, seed=seed,
                          tag=3)
    tick()
    viol = {"task": int(task["torque_limit_violations"].sum()),
            "task_kd3": int(task_k["torque_limit_violations"].sum()),
            "letters": int(letters["torque_limit_violations"].sum())}
    red, red_k = task["reduction"], task_k["reduction"]
    lr = letters["rms"]
    judged = ("before_vib_m", "after_vib_m") if "before_vib_m" in lr else ("before_m", "after_m")
    ratio = lr[judged[0]] / lr[judged[1]] if lr[judged[1]] > 0 else np.inf
    checks = {
        "frequency_cases": all(c["passed"] for c in cases),
        "psd_peak_reduction": bool(red["reduction_db"] >= opts.psd_reduction_min_db),
        "psd_peak_reduction_kd3": bool(red_k["reduction_db"] >= opts.psd_reduction_min_db),
        "letters_error_ratio": bool(ratio >= opts.letters_error_ratio_min),
        "torque_limits": sum(viol.values()) == 0,
    }
    summary = {
        "passed": all(checks[k] for k in opts.requirements),
        "checks": checks,
        "requirements": list(opts.requirements),
        "failed_requirements": [k for k in opts.requirements if not checks[k]],
        "missed_targets": [k for k, v in checks.items() if not v and k not in opts.requirements],
        "cases": cases,
        "mode_hz": mode_by_axis,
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
        "letters_rms_error_ratio_judged_on": "vibration band" if judged[0] == "before_vib_m" else "total",
        "letters_rms_vibration_error_before_m": lr.get("before_vib_m"),
        "letters_rms_vibration_error_after_m": lr.get("after_vib_m"),
        "letters_rms_vibration_error_after_uncompensated_m": lr.get("after_off_vib_m"),
        "letters_rms_encoder_error_before_m": lr["before_enc_m"],
        "letters_rms_encoder_error_after_m": lr["after_enc_m"],
        "torque_limit_violations": sum(viol.values()),
        "torque_limit_violations_by_experiment": viol,
        "kd3_factor": opts.kd3_factor,
        "options": opts.as_dict(),
    }
    arrays["task"] = _task_arrays(task)
    arrays["task_kd3"] = _task_arrays(task_k)
    arrays["letters"] = _letters_arrays(letters)
    summary["wall_time_s"] = time.perf_counter() - t_start
    return {"summary": json_safe(summary), "arrays": arrays}


def _task_arrays(task):
    out = {k: task[k] for k in ("t_s", "q_ref_rad", "qd_ref_rad_s", "qdd_ref_rad_s2",
                                "accel_ref_3_m_s2")}
    out["enable_s"] = np.float64(task["enable_s"])
    for name in ("off", "on"):
        out[name] = dict(task[name])
    out["psd"] = dict(task["psd"])
    out["torque_limit_violations"] = task["torque_limit_violations"]
    return out


def _letters_arrays(let):
    out = {k: let[k] for k in ("t_s", "p_ref_0_m", "pd_ref_0_m_s", "pdd_ref_0_m_s2",
                               "char_index", "char_span_s", "q_ref_rad", "qd_ref_rad_s",
                               "qdd_ref_rad_s2", "accel_ref_3_m_s2")}
    out["enable_s"] = np.float64(let["enable_s"])
    for name in ("on", "off"):
        out[name] = dict(let[name])
    out["windows_s"] = dict(let["windows_s"])
    out["torque_limit_violations"] = let["torque_limit_violations"]
    return out
