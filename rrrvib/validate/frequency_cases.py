"""The frequency-domain cases of a validation: the loop on the nominal model, on every measured
FRF and on the FRF re-measured at raised ``k_d,3`` (Kostic, de Jager & Steinbuch, Figs. 10-11).

``L = -P K_impl``; stability by the Nyquist criterion on the points, margins and ``|S|`` judged
only on lines with coherence ``>= coherence_min`` inside ``judge_band_hz``, against the
``[specs]`` limits. No simulation and no file I/O here.
"""

from __future__ import annotations

import numpy as np
import control as ct

from ..analysis.freqresp import freqresp_points
from ..analysis.judge import judge_loop
from ..analysis.loop import closed_loop_poles, parametric_loop
from ..analysis.lti import count_unstable_poles, discretize_plant
from ..analysis.measured import configuration_models, judge_measured
from ..analysis.modes import mode_of
from ..specs import Specs
from ..axes import AXIS_INDEX
from .options import ValidateOptions

__all__ = ["axis_cases", "extra_cases", "loop_channel", "remeasured_case",
           "nominal_plant_discrete", "filter_curves"]


def nominal_plant_discrete(G_nom, fs_hz, delay_samples: int = 0):
    """The nominal plant on the controller's grid: ZOH of ``G_nom`` times ``z^-delay_samples``.

    A continuous ``G_nom`` is discretised as the synthesis does
    (:func:`rrrvib.analysis.lti.discretize_plant` with ``[synth] delay_samples``), so the
    nominal loop checked here is the loop the compensator was designed on; a discrete
    ``G_nom`` is used as it is.
    """
    G = ct.ss(G_nom)
    if G.isdtime(strict=True):
        return G
    return discretize_plant(G, 1.0 / fs_hz, delay_samples)


def _reliable(freq_hz, coherence, opts: ValidateOptions):
    lo, hi = opts.judge_band_hz
    return (np.asarray(coherence) >= opts.coherence_min) & (freq_hz >= lo) & (freq_hz <= hi)


def _case_row(name, kind, row, mode_hz):
    keys = ("stable", "encirclements", "nyquist_resolved", "nyquist_filled_gaps", "pm_deg",
            "pm_hz", "gm_db", "gm_hz", "mm", "s_at_mode_db", "s_max_db", "s_max_hz",
            "n_gain_crossings", "checks", "passed")
    out = {"name": name, "kind": kind, "mode_hz": mode_hz}
    out.update({k: row.get(k, 0) if k == "nyquist_filled_gaps" else row[k] for k in keys})
    return out


def _judge_measured(name, kind, freq_hz, P, coh, K, n_ol, opts: ValidateOptions, specs: Specs,
                    mode_ref_hz, model=None):
    """Row of a measured FRF: Nyquist on every line (gaps too coarse to count filled by
    ``model``'s shape), margins and |S| on reliable lines, |S| at the FRF's own mode (the peak
    of ``|P|`` near ``mode_ref_hz``)."""
    rel = _reliable(freq_hz, coh, opts)
    row, L = judge_measured(name, freq_hz, P, K, specs, mode_ref_hz=mode_ref_hz, reliable=rel,
                            n_open_loop_unstable=n_ol, model=model)
    mode = row["mode_hz"]
    r = _case_row(name, kind, row, mode)
    lo, hi = opts.judge_band_hz
    band = (freq_hz >= lo) & (freq_hz <= hi)
    r["reliable_fraction"] = float(np.mean(rel[band])) if np.any(band) else 0.0
    return r, L, rel


def _nominal_case(axis, G, K, n_ol_K, fs, opts: ValidateOptions, specs: Specs, delay_samples):
    """Row and curves of the loop on the nominal model (exact on the unit circle)."""
    try:
        mode_nom = mode_of(G, specs.mode_hz)[0]
    except ValueError:          # no complex pole pair: the configured mode
        mode_nom = specs.mode_hz
    P_d = nominal_plant_discrete(G, fs, delay_samples)
    f_n, L_n = parametric_loop(P_d, K, fs, opts.n_freq_points)
    L_mode = -freqresp_points(P_d, [mode_nom]) * freqresp_points(K, [mode_nom])
    row = judge_loop(f"{axis}: nominal", f_n, L_n, specs,
                     n_open_loop_unstable=n_ol_K + count_unstable_poles(P_d),
                     s_at_mode_db=float(-20 * np.log10(abs(1 + L_mode[0]))))
    poles = closed_loop_poles(P_d, K)
    r = _case_row(row["name"], "nominal", row, mode_nom)
    r["max_closed_loop_pole_abs"] = float(np.max(np.abs(poles))) if poles.size else 0.0
    r["stable_by_poles"] = bool(r["max_closed_loop_pole_abs"] < 1.0)
    r["passed"] = bool(r["passed"] and r["stable_by_poles"])
    arr = {"freq_hz": f_n, "L": L_n, "S_db": -20 * np.log10(np.abs(1 + L_n)),
           "P": freqresp_points(P_d, f_n), "G_nom": freqresp_points(ct.ss(G), f_n)}
    return r, arr, mode_nom


def loop_channel(frf: dict, loop: str):
    """``(input index, output index)`` of ``loop`` in ``frf["H"]`` (axes 1 and 2), or ``None``
    when the FRFs do not hold the loop.

    ``frf["loop_index"]`` (loop -> pair) when given (an identification of any machine);
    else the twin's convention: the loop is a force axis, its output the accelerometer channel
    of the same name.
    """
    index = frf.get("loop_index") or {}
    if loop in index:
        i, j = index[loop]
        return int(i), int(j)
    axes = list(frf["axes"])
    if loop not in axes or loop not in AXIS_INDEX:
        return None
    return axes.index(loop), AXIS_INDEX[loop]


def _nominal_config_index(frf, axis, G_nom, reliable_all):
    """Configuration whose measured FRF is closest to ``G_nom`` (mean squared dB error)."""
    f = np.asarray(frf["freq_hz"], float)
    ai, ch = loop_channel(frf, axis)
    g = freqresp_points(ct.ss(G_nom), f)
    H = np.asarray(frf["H"])[:, ai, ch]
    err = []
    for i in range(H.shape[0]):
        m = reliable_all[i] & (np.abs(H[i]) > 0)
        d = 20 * np.log10(np.abs(H[i][m]) / np.abs(g[m])) if np.any(m) else np.array([np.inf])
        err.append(float(np.mean(d * d)))
    return int(np.argmin(err))


def axis_cases(axis: str, d: dict, frf: dict, fs: float, opts: ValidateOptions, specs: Specs,
               delay_samples: int = 0):
    """The cases of one compensated axis on the nominal model and on the measured FRFs.

    Parameters
    ----------
    axis : str
    d : dict
        ``design[axis]`` of :func:`rrrvib.validate.core.run_validation` (``K_impl``, ``G_nom``).
    frf : dict
        The measured FRFs (``freq_hz``, ``H``, ``coherence``, ``axes``, ``q_config_rad``).
    fs : float
        Controller rate [Hz].
    opts, specs : ValidateOptions, Specs
    delay_samples : int
        The synthesis' computational delay (``[synth] delay_samples``).

    Returns
    -------
    cases : list of dict
        The rows (nominal first, then one per configuration).
    arrays : dict
        ``nominal``, ``measured`` and ``K_impl`` curves.
    mode_hz : float
        The nominal model's first mode (``[specs] mode_hz`` without a model).
    nominal_index : int
        The configuration whose FRF is closest to the nominal model.
    """
    K = ct.ss(d["K_impl"])
    n_ol_K = count_unstable_poles(K)
    cases, arr = [], {}
    mode_nom = specs.mode_hz
    if d.get("G_nom") is not None:
        row, arr["nominal"], mode_nom = _nominal_case(axis, d["G_nom"], K, n_ol_K, fs, opts,
                                                      specs, delay_samples)
        cases.append(row)
    f_meas = np.asarray(frf["freq_hz"], float)
    nom_idx = 0
    if loop_channel(frf, axis) is not None:
        rows, arr["measured"] = _measured_set(axis, "measured", lambda i: f"{axis}: config {i:02d}",
                                              frf, K, n_ol_K, opts, specs, mode_nom,
                                              d.get("G_nom"))
        cases += rows
        if d.get("G_nom") is not None:
            nom_idx = _nominal_config_index(frf, axis, d["G_nom"], arr["measured"]["reliable"])
    f_K = f_meas if f_meas.size else np.geomspace(1.0, fs / 2, 2000)
    arr["K_impl"] = {"freq_hz": f_K, "K": freqresp_points(K, f_K)}
    return cases, arr, mode_nom, nom_idx


def _measured_set(axis, kind, name_of, frf, K, n_ol_K, opts, specs, mode_ref_hz, G_nom=None):
    """Rows and curves of the loop on every configuration of one set of measured FRFs; the
    Nyquist gaps of configuration ``i`` are filled by the set's own fit of it (``G_nom`` when
    the set holds no fit per configuration)."""
    ai, ch = loop_channel(frf, axis)
    f_meas = np.asarray(frf["freq_hz"], float)
    P_m = np.asarray(frf["H"], complex)[:, ai, ch]
    coh = np.asarray(frf["coherence"], float)[:, ai, ch]
    q_cfg = np.asarray(frf["q_config_rad"], float)
    models = configuration_models((frf.get("fits") or {}).get(axis), P_m.shape[0], G_nom)
    rows, Ls, rel_all = [], [], []
    for i in range(P_m.shape[0]):
        r, L_i, rel = _judge_measured(name_of(i), kind, f_meas, P_m[i], coh[i], K, n_ol_K,
                                      opts, specs, mode_ref_hz, models[i])
        r["q_config_rad"] = q_cfg[i].tolist() if q_cfg.ndim == 2 and i < len(q_cfg) else []
        rows.append(r)
        Ls.append(L_i)
        rel_all.append(rel)
    L = np.array(Ls)
    return rows, {"freq_hz": f_meas, "P": P_m, "L": L, "S_db": -20 * np.log10(np.abs(1 + L)),
                  "coherence": coh, "reliable": np.array(rel_all)}


def extra_cases(axis: str, d: dict, extra: list, opts: ValidateOptions, specs: Specs,
                mode_hz: float):
    """The cases of one loop on FRFs measured apart from the identification (a
    re-measurement, another day, another load).

    Parameters
    ----------
    axis : str
        The loop.
    d : dict
        ``design[axis]`` (``K_impl``).
    extra : list of dict
        Each ``label`` (the case names' prefix, e.g. the file's name) and the measured FRFs as
        :func:`axis_cases` takes them; a set without the loop is skipped.
    opts, specs : ValidateOptions, Specs
    mode_hz : float
        The loop's mode (each FRF's |S| is judged at its own peak near it).

    Returns
    -------
    cases : list of dict
        One row per configuration of each set (``kind`` ``"extra"``).
    arrays : dict
        ``"00"``, ``"01"``, ...: the curves of each set (with its ``label``).
    """
    K = ct.ss(d["K_impl"])
    n_ol_K = count_unstable_poles(K)
    cases, arrays = [], {}
    for k, frf in enumerate(extra):
        if loop_channel(frf, axis) is None:
            continue
        label = str(frf["label"])
        n_cfg = np.shape(frf["H"])[0]
        rows, arr = _measured_set(
            axis, "extra", (lambda i, label=label: f"{axis}: {label}" if n_cfg == 1
                            else f"{axis}: {label} config {i:02d}"),
            frf, K, n_ol_K, opts, specs, mode_hz, d.get("G_nom"))
        for r in rows:
            r["source_file"] = label
        cases += rows
        arrays[f"{k:02d}"] = dict(arr, label=label)
    return cases, arrays


def remeasured_case(name: str, K_impl, freq_hz, P, coherence, opts: ValidateOptions,
                    specs: Specs, mode_hz: float):
    """Row and curves of the loop on an FRF measured again on the twin (raised ``k_d,3``)."""
    K = ct.ss(K_impl)
    r, L, rel = _judge_measured(name, "kd3", freq_hz, P, coherence, K, count_unstable_poles(K),
                                opts, specs, mode_hz)
    arr = {"freq_hz": freq_hz, "P": P, "L": L, "S_db": -20 * np.log10(np.abs(1 + L)),
           "coherence": coherence, "reliable": rel}
    return r, arr


def filter_curves(F_ba, fs: float) -> dict:
    """Frequency response of the accelerometer filter ``(b, a)`` for the figures."""
    b, a = (np.atleast_1d(np.asarray(x, float)) for x in F_ba)
    ff = np.geomspace(0.5, fs / 2, 1000)
    return {"freq_hz": ff, "F": freqresp_points(ct.tf(b, a, 1.0 / fs), ff), "b": b, "a": a}
