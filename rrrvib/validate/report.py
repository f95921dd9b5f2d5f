"""Figures of the paper (Figs. 3-16) from one validation run, an offline HTML report and a
terminal table.

:func:`write_report` draws outside pyplot (:mod:`rrrvib.plotting`) into ``out_dir/report/`` and writes
``index.html`` with relative image links and inline CSS, so the directory can be copied and
opened without a network. :func:`format_table` renders the summary for the terminal.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from ..io.byproducts import write_text
from ..plotting import decimated, figure, joined, log_grid, mag_db, phase_deg, save_png
from .verdict import limits, verdict_line

#: the Bode plots' phases share the branch at this frequency [Hz] (:func:`phase_deg`)
PHASE_REF_HZ = 10.0

__all__ = ["write_report", "validation_figures", "format_table", "FIGURES", "runs_twin"]

#: file stem -> caption (paper figure numbers)
FIGURES = {
    "fig03_reference_joints": "Fig. 3: reference joint motions of the point-to-point task",
    "fig04_joint_vel_acc": "Fig. 4: observer joint velocities and accelerations (compensator off)",
    "fig05_psd_joint3": "Fig. 5: PSDs of qd3 and qdd3 (compensator off)",
    "fig06_tip_accel": "Fig. 6: reference tip accelerations (eq. 9) and accelerometer y3, z3 "
                       "(compensator off)",
    "fig07_psd_y3": "Fig. 7: PSD of the y3 accelerometer (compensator off)",
    "fig08_filter": "Fig. 8: accelerometer bandpass filter (Yule-Walker)",
    "fig09_frf": "Fig. 9: measured FRFs 3p''_y/3f_y of every configuration, nominal model",
    "fig10_open_loop": "Fig. 10: open-loop gain L = -P K_impl",
    "fig11_sensitivity": "Fig. 11: sensitivity S = 1/(1+L): nominal, measured, raised k_d3",
    "fig12_compensated": "Fig. 12: y3 acceleration with the compensator on; y3 PSD off vs on",
    "fig12b_kd3": "Robustness: y3 acceleration and PSD at raised k_d3, off vs on",
    "fig13_letters_reference": "Fig. 13: reference tip path and joint motions of the letters",
    "fig14_letters_accel": "Fig. 14: qdd3 (reference, observer) and y3 acceleration, letters",
    "fig15_letters_executed": "Fig. 15: executed tip path (compensator switched on during a "
                              "letter)",
    "fig16_letters_errors": "Fig. 16: Cartesian errors along x0 and z0",
}


def runs_twin(summary: dict) -> bool:
    """Whether the validation ran the experiments on the twin (a summary written before
    they became optional: it did)."""
    return bool(summary.get("twin_experiments", True))


def _unit(summary: dict, axis: str) -> str:
    return summary.get("units", {}).get(axis) or "(m/s^2)/N"


def _measured_captions(summary: dict, axis: str) -> dict:
    """The frequency-domain captions for data not from the twin: the loop and its unit."""
    unit = _unit(summary, axis)
    return {"fig08_filter": f"Output band-pass filter of loop {axis} (Yule-Walker)",
            "fig09_frf": f"Measured FRFs of loop {axis} [{unit}] of every configuration and "
                         "of the further measurements, nominal model",
            "fig10_open_loop": f"Open-loop gain L = -P K_impl of loop {axis}",
            "fig11_sensitivity": f"Sensitivity S = 1/(1+L) of loop {axis}: nominal, measured, "
                                 "further measured"}


def _db_pow(x):
    return 10.0 * np.log10(np.maximum(np.asarray(x), 1e-300))


def _mark_enable(ax, t_on, label=True):
    ax.axvline(t_on, color="k", ls=":", lw=1.0, label="compensator on" if label else None)


#: Fixed margins and gaps (inches) of the report's figures, room for the tick labels, the axis
#: labels and a title over the axes (see :func:`rrrvib.plotting.figure`).
_MARGINS = dict(left=0.9, right=0.2, bottom=0.5, top=0.35, wgap=1.0, hgap=0.15)


def _figure(figsize, nrows=1, ncols=1, sharex=False):
    return figure(figsize, nrows, ncols, sharex=sharex, **_MARGINS)


def _in_time(t, y):
    """A time series through its extremes per pixel column (linear bins)."""
    return decimated(t, y, log=False)


def _fig_task(A, summary):
    task = A["task"]
    t = task["t_s"]
    figs = {}
    # Fig. 3
    fig, axs = _figure((7, 6), 3, sharex=True)
    for j in range(3):
        axs[j].plot(*_in_time(t, task["q_ref_rad"][:, j]))
        axs[j].set_ylabel(f"q{j + 1},r [rad]")
    axs[-1].set_xlabel("t [s]")
    figs["fig03_reference_joints"] = fig
    # Fig. 4
    off = task["off"]
    fig, axs = _figure((9, 6), 3, 2, sharex=True)
    for j in range(3):
        axs[j, 0].plot(*_in_time(t, off["qd_hat_rad_s"][:, j]), lw=0.8, label="observer")
        axs[j, 0].plot(*_in_time(t, task["qd_ref_rad_s"][:, j]), "--", lw=0.8, label="reference")
        axs[j, 0].set_ylabel(f"qd{j + 1} [rad/s]")
        axs[j, 1].plot(*_in_time(t, off["qdd_hat_rad_s2"][:, j]), lw=0.8)
        axs[j, 1].plot(*_in_time(t, task["qdd_ref_rad_s2"][:, j]), "--", lw=0.8)
        axs[j, 1].set_ylabel(f"qdd{j + 1} [rad/s²]")
    axs[0, 0].legend(fontsize=7)
    axs[-1, 0].set_xlabel("t [s]")
    axs[-1, 1].set_xlabel("t [s]")
    figs["fig04_joint_vel_acc"] = fig
    # Fig. 5
    ps = task["psd"]
    f = ps["freq_hz"]
    fig, axs = _figure((7, 5), 2, sharex=True)
    axs[0].semilogy(f, ps["qd3_off"])
    axs[0].set_ylabel("PSD qd3 [(rad/s)²/Hz]")
    axs[1].semilogy(f, ps["qdd3_off"])
    axs[1].set_ylabel("PSD qdd3 [(rad/s²)²/Hz]")
    axs[1].set_xlabel("f [Hz]")
    axs[1].set_xlim(0, 100)
    figs["fig05_psd_joint3"] = fig
    # Fig. 6
    fig, axs = _figure((7, 5), 2, sharex=True)
    for k, (j, name) in enumerate(((1, "y3"), (2, "z3"))):
        axs[k].plot(*_in_time(t, off["accel_3_m_s2"][:, j]), lw=0.8, label="accelerometer")
        axs[k].plot(*_in_time(t, task["accel_ref_3_m_s2"][:, j]), "--", lw=1.0,
                    label="reference, eq. (9)")
        axs[k].set_ylabel(f"{name} [m/s²]")
    axs[0].legend(fontsize=7)
    axs[1].set_xlabel("t [s]")
    figs["fig06_tip_accel"] = fig
    # Fig. 7
    fig, ax = _figure((7, 4))
    ax.plot(f, _db_pow(ps["accel_y3_off"]))
    ax.set_xlim(0, 100)
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("PSD y3 [dB re (m/s²)²/Hz]")
    figs["fig07_psd_y3"] = fig
    # Fig. 12 and its robustness twin
    for key, stem, red in (("task", "fig12_compensated", summary.get("psd_peak_reduction_db")),
                           ("task_kd3", "fig12b_kd3", summary.get("psd_peak_reduction_db_kd3"))):
        tk = A[key]
        fig, axs = _figure((11, 4), 1, 2)
        axs[0].plot(*_in_time(tk["t_s"], tk["off"]["accel_3_m_s2"][:, 1]), lw=0.6, alpha=0.6,
                    label="compensator off")
        axs[0].plot(*_in_time(tk["t_s"], tk["on"]["accel_3_m_s2"][:, 1]), lw=0.8,
                    label="compensator on")
        axs[0].plot(*_in_time(tk["t_s"], tk["accel_ref_3_m_s2"][:, 1]), "k--", lw=0.8,
                    label="reference")
        axs[0].set_xlabel("t [s]")
        axs[0].set_ylabel("y3 [m/s²]")
        axs[0].legend(fontsize=7)
        p = tk["psd"]
        axs[1].plot(p["freq_hz"], _db_pow(p["accel_y3_off"]), label="off")
        axs[1].plot(p["freq_hz"], _db_pow(p["accel_y3_on"]), label="on")
        axs[1].set_xlim(0, 100)
        axs[1].set_xlabel("f [Hz]")
        axs[1].set_ylabel("PSD y3 [dB]")
        if red is not None:
            axs[1].set_title(f"peak reduction {red:.1f} dB", fontsize=9)
        sfx = "" if key == "task" else "_kd3"
        r_off, r_on = (summary.get(f"ringdown_s_{k}{sfx}") for k in ("off", "on"))
        drop = summary.get("options", {}).get("ringdown_drop_db")
        axs[0].set_title(f"ring-down ({_fmt(drop, 'g')} dB) after the motion: off "
                         f"{_fmt(r_off, '.3f')} s, on {_fmt(r_on, '.3f')} s", fontsize=9)
        axs[1].legend(fontsize=7)
        figs[stem] = fig
    return figs


def _fig_freq(A, summary):
    figs = {}
    freq = A.get("freq", {})
    axis = "y" if "y" in freq else (next(iter(freq)) if freq else None)
    filt = A.get("filter", {})
    if filt:
        fa = filt.get(axis) or next(iter(filt.values()))
        fig, axs = _figure((7, 5), 2, sharex=True)
        axs[0].semilogx(*decimated(fa["freq_hz"], mag_db(fa["F"])))
        axs[0].set_ylabel("|F| [dB]")
        axs[1].semilogx(*decimated(fa["freq_hz"], phase_deg(fa["F"])))
        axs[1].set_ylabel("phase [deg]")
        axs[1].set_xlabel("f [Hz]")
        log_grid(*axs)
        figs["fig08_filter"] = fig
    if axis is None:
        return figs
    fr = freq[axis]
    nom, meas, kd3 = fr.get("nominal"), fr.get("measured"), fr.get("kd3")
    # Fig. 9
    fig, axs = _figure((7, 6), 2, sharex=True)
    if meas is not None:
        fm, P = meas["freq_hz"][1:], meas["P"][:, 1:]
        axs[0].semilogx(*joined(fm, mag_db(P)), color="0.6", lw=0.6,
                        label=f"measured, {P.shape[0]} configurations")
        axs[1].semilogx(*joined(fm, phase_deg(P, fm, PHASE_REF_HZ)), color="0.6", lw=0.6)
    for k, ex in enumerate((fr.get("extra") or {}).values()):
        fe, Pe = ex["freq_hz"][1:], ex["P"][:, 1:]
        axs[0].semilogx(*joined(fe, mag_db(Pe)), color=f"C{k % 3}", lw=0.7, label=str(ex["label"]))
        axs[1].semilogx(*joined(fe, phase_deg(Pe, fe, PHASE_REF_HZ)), color=f"C{k % 3}", lw=0.7)
    if nom is not None:
        fn, G = nom["freq_hz"][1:], nom["G_nom"][1:]
        axs[0].semilogx(*decimated(fn, mag_db(G)), "C3", label="nominal model")
        axs[1].semilogx(*decimated(fn, phase_deg(G, fn, PHASE_REF_HZ)), "C3")
    if meas is not None or nom is not None:
        axs[0].legend(fontsize=7)
    axs[0].set_ylabel(f"|3p''_{axis}/3f_{axis}| [dB]" if runs_twin(summary)
                      else f"|P_{axis}| [dB re {_unit(summary, axis)}]")
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("f [Hz]")
    axs[1].set_xlim(1, None)
    log_grid(*axs)
    figs["fig09_frf"] = fig
    # Fig. 10 and 11
    for stem, key, ylab in (("fig10_open_loop", "L", "|L| [dB]"),
                            ("fig11_sensitivity", "S", "|S| [dB]")):
        if key == "L":
            fig, axs = _figure((7, 6), 2, sharex=True)
        else:
            fig, ax = _figure((7, 4.5))
            axs = [ax]

        def curve(fq, L, **kw):
            L = np.atleast_2d(L)[:, 1:]
            draw = joined if L.shape[0] > 1 else (lambda x, v: decimated(x, v[0]))
            y = mag_db(L) if key == "L" else -mag_db(1.0 + L)
            axs[0].semilogx(*draw(fq[1:], y), **kw)
            if key == "L":
                axs[1].semilogx(*draw(fq[1:], phase_deg(L, fq[1:], PHASE_REF_HZ)), **kw)

        if meas is not None:
            curve(meas["freq_hz"], meas["L"], color="0.65", lw=0.6, label="measured configs")
        if kd3 is not None:
            curve(kd3["freq_hz"], kd3["L"], color="C2", lw=0.9, label="raised k_d3")
        for k, ex in enumerate((fr.get("extra") or {}).values()):
            curve(ex["freq_hz"], ex["L"], color=f"C{k % 3}", lw=0.8, label=str(ex["label"]))
        if nom is not None:
            curve(nom["freq_hz"], nom["L"], color="C3", lw=1.2, label="nominal")
        axs[0].set_ylabel(ylab)
        if key == "L":
            axs[0].axhline(0.0, color="k", lw=0.5)
            axs[1].set_ylabel("phase [deg] (unwrapped)")
        else:
            specs = summary.get("specs", {})
            if specs:
                axs[0].axhline(specs["s_max_db"], color="k", ls="--", lw=0.7)
                mode = summary.get("mode_hz", {}).get(axis, specs["mode_hz"])
                axs[0].plot([mode], [specs["s_at_mode_max_db"]], "kv")
            axs[0].set_ylim(-40, 15)
        axs[-1].set_xlabel("f [Hz]")
        axs[-1].set_xlim(1, None)
        axs[0].legend(fontsize=7)
        log_grid(*axs)
        figs[stem] = fig
    return figs


def _fig_letters(A, summary):
    L = A["letters"]
    t = L["t_s"]
    t_on = float(L["enable_s"])
    on = L["on"]
    figs = {}
    # Fig. 13
    fig, axs = _figure((11, 4), 1, 2)
    axs[0].plot(L["p_ref_0_m"][:, 0], L["p_ref_0_m"][:, 2])
    axs[0].set_aspect("equal")
    axs[0].set_xlabel("x0 [m]")
    axs[0].set_ylabel("z0 [m]")
    axs[0].set_title(f"y0 = {L['p_ref_0_m'][0, 1]:.3f} m", fontsize=9)
    for j in range(3):
        axs[1].plot(*_in_time(t, L["q_ref_rad"][:, j]), label=f"q{j + 1},r")
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylabel("[rad]")
    axs[1].legend(fontsize=7)
    figs["fig13_letters_reference"] = fig
    # Fig. 14
    fig, axs = _figure((11, 4), 1, 2)
    axs[0].plot(*_in_time(t, on["qdd_hat_rad_s2"][:, 2]), lw=0.6, label="observer")
    axs[0].plot(*_in_time(t, L["qdd_ref_rad_s2"][:, 2]), "k--", lw=0.8, label="reference")
    axs[0].set_ylabel("qdd3 [rad/s²]")
    axs[1].plot(*_in_time(t, on["accel_3_m_s2"][:, 1]), lw=0.6, label="accelerometer")
    axs[1].plot(*_in_time(t, L["accel_ref_3_m_s2"][:, 1]), "k--", lw=0.8,
                label="reference, eq. (9)")
    axs[1].set_ylabel("y3 [m/s²]")
    for ax in axs:
        _mark_enable(ax, t_on)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
    figs["fig14_letters_accel"] = fig
    # Fig. 15
    fig, ax = _figure((8, 4))
    before = t < t_on
    p = on["p_tip_0_m"]
    ax.plot(L["p_ref_0_m"][:, 0], L["p_ref_0_m"][:, 2], color="0.75", lw=2.0, label="reference")
    ax.plot(p[before, 0], p[before, 2], "C3", lw=0.7, label="executed, compensator off")
    ax.plot(p[~before, 0], p[~before, 2], "C0", lw=0.7, label="executed, compensator on")
    ax.set_aspect("equal")
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("z0 [m]")
    ax.legend(fontsize=7)
    figs["fig15_letters_executed"] = fig
    # Fig. 16
    fig, axs = _figure((8, 5), 2, sharex=True)
    for k, (j, name) in enumerate(((0, "x0"), (2, "z0"))):
        axs[k].plot(*_in_time(t, 1e3 * L["off"]["err_0_m"][:, j]), color="0.7", lw=0.6,
                    label="compensator never on")
        axs[k].plot(*_in_time(t, 1e3 * on["err_0_m"][:, j]), lw=0.7,
                    label="compensator switched on")
        _mark_enable(axs[k], t_on, label=False)
        axs[k].set_ylabel(f"e_{name} [mm]")
    win = L.get("windows_s", {}).get("after")
    if win is not None:
        for ax in axs:
            ax.axvspan(float(win[0]), float(win[1]), color="C2", alpha=0.08, lw=0,
                       label="same window, both runs")
    axs[0].legend(fontsize=7)
    b, a = summary.get("letters_rms_error_before_m"), summary.get("letters_rms_error_after_m")
    if b is not None and a is not None:
        lo, hi = summary.get("options", {}).get("letters_error_band_hz", (None, None))
        axs[0].set_title(f"RMS error before {1e3 * b:.3f} mm, after {1e3 * a:.3f} mm\nsame "
                         f"window, never on / switched on: {_fmt(lo, '.0f')}-{_fmt(hi, '.0f')} Hz "
                         f"{_fmt(summary.get('letters_same_window_ratio_10_100'), '.2f')}x, "
                         f"compensator's band "
                         f"{_fmt(summary.get('letters_same_window_ratio_band'), '.2f')}x",
                         fontsize=9)
    axs[1].set_xlabel("t [s]")
    figs["fig16_letters_errors"] = fig
    return figs


def _fmt(v, spec=".1f"):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, (int, float)):
        return format(v, spec)
    return str(v)


_COLUMNS = (("name", "case", "s"), ("stable", "stable", None), ("pm_deg", "PM [deg]", ".1f"),
            ("gm_db", "GM [dB]", ".1f"), ("mode_hz", "mode [Hz]", ".1f"),
            ("s_at_mode_db", "|S| mode [dB]", ".1f"), ("s_max_db", "max|S| [dB]", ".1f"),
            ("s_max_hz", "at [Hz]", ".1f"), ("zeta_cl_min", "zeta cl", ".3f"),
            ("passed", "pass", None))


#: column -> (the option holding its limit, the comparison a pass satisfies)
_LIMITS = {"pm_deg": ("pm_min_deg", ">="), "s_at_mode_db": ("s_at_mode_max_db", "<="),
           "s_max_db": ("s_max_db", "<="), "zeta_cl_min": ("cl_zeta_min", ">=")}


def _headers(summary: dict) -> list[str]:
    """The column headers, with the thresholds of the judged columns (``PM [deg] >= 30``)."""
    opts = limits(summary)
    out = []
    for key, head, _ in _COLUMNS:
        limit, op = _LIMITS.get(key, (None, ""))
        out.append(f"{head} {op}{opts[limit]:g}" if opts.get(limit) is not None else head)
    return out


def _case_cells(c, opts: dict | None = None):
    """The cells of a case row; a failed cell shows its value and the limit (``7.04 > 7``)."""
    opts = opts or {}
    cells = []
    for key, _, spec in _COLUMNS:
        limit, op = _LIMITS.get(key, (None, ""))
        if c.get("checks", {}).get(key) is False and opts.get(limit) is not None:
            cells.append(f"{_fmt(c.get(key), '.2f')} {'<' if op == '>=' else '>'} "
                         f"{opts[limit]:g}")
        else:
            cells.append(_fmt(c.get(key), spec) if spec != "s" else str(c.get(key)))
    return cells


def format_table(summary: dict) -> str:
    """The validation summary as a fixed-width text table for the terminal.

    One row per frequency-domain case (``-`` marks a figure that is not available: no crossing,
    i.e. an infinite margin, or no reliable line), then the time-domain figures and the verdict.
    """
    head = _headers(summary)
    rows = [_case_cells(c, limits(summary)) for c in summary.get("cases", [])]
    widths = [max(len(head[i]), *(len(r[i]) for r in rows)) if rows else len(head[i])
              for i in range(len(head))]
    line = "  ".join(h.ljust(w) for h, w in zip(head, widths))
    out = [line, "-" * len(line)]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    o = summary.get("options", {})
    out.append("")
    if not runs_twin(summary):
        out.append(_not_run_line(summary))
        out.append(verdict_line(summary))
        return "\n".join(out)
    out.append(f"y3 PSD peak reduction: {_fmt(summary.get('psd_peak_reduction_db'))} dB at "
               f"{_fmt(summary.get('psd_peak_hz'))} Hz (raised k_d3: "
               f"{_fmt(summary.get('psd_peak_reduction_db_kd3'))} dB); target >= "
               f"{_fmt(o.get('psd_reduction_min_db'))} dB")
    b, a = summary.get("letters_rms_error_before_m"), summary.get("letters_rms_error_after_m")
    line = (f"letters RMS error: before {_fmt(None if b is None else 1e3 * b, '.3f')} mm, "
            f"after {_fmt(None if a is None else 1e3 * a, '.3f')} mm")
    vb, va, vo = (summary.get(f"letters_rms_vibration_error_{k}_m")
                  for k in ("before", "after", "after_uncompensated"))
    if vb is not None and va is not None:
        lo, hi = o.get("letters_error_band_hz", (None, None))
        line += (f"; {_fmt(lo, '.0f')}-{_fmt(hi, '.0f')} Hz part: before {_fmt(1e6 * vb, '.1f')} um, "
                 f"after {_fmt(1e6 * va, '.1f')} um"
                 + ("" if vo is None else f" (uncompensated, same window: {_fmt(1e6 * vo, '.1f')} um)"))
    out.append(line + "; ratio before/after "
               f"{_fmt(summary.get('letters_before_after_ratio'), '.2f')}")
    lo, hi = o.get("letters_error_band_hz", (None, None))
    band = summary.get("letters_act_band_hz") or (None, None)
    out.append(f"letters, same window never on / switched on: {_fmt(lo, '.0f')}-"
               f"{_fmt(hi, '.0f')} Hz "
               f"{_fmt(summary.get('letters_same_window_ratio_10_100'), '.2f')}"
               f" (target >= {_fmt(o.get('letters_error_ratio_min'), 'g')}), compensator's band "
               f"{_fmt(band[0])}-{_fmt(band[1])} Hz "
               f"{_fmt(summary.get('letters_same_window_ratio_band'), '.2f')} (target >= "
               f"{_fmt(o.get('letters_band_ratio_min'), 'g')})")
    out.append(f"ring-down after the task ({_fmt(o.get('ringdown_drop_db'), 'g')} dB): off "
               f"{_fmt(summary.get('ringdown_s_off'), '.3f')} s, on "
               f"{_fmt(summary.get('ringdown_s_on'), '.3f')} s, ratio "
               f"{_fmt(summary.get('ringdown_ratio'), '.2f')} (target >= "
               f"{_fmt(o.get('ringdown_ratio_min'), 'g')}); closed-loop zeta min "
               f"{_fmt(summary.get('closed_loop_min_zeta'), '.3f')}")
    out.append(f"torque-limit violations: {summary.get('torque_limit_violations')}")
    out.append(verdict_line(summary))
    return "\n".join(out)


def _not_run_line(summary: dict) -> str:
    """What a validation without the twin experiments did not check, and why."""
    not_run = summary.get("checks_not_run", {})
    why = next(iter(not_run.values()), "no twin experiments")
    return (f"measured FRFs only ({why}): not run {', '.join(not_run) or '-'}; "
            "[validate] twin_experiments = true runs them")


_CSS = """
body { font-family: sans-serif; margin: 0 auto; padding: 1em 2em; max-width: 1000px; color: #222;
       line-height: 1.4; }
nav { background: #f4f4f4; border: 1px solid #ddd; padding: 0.5em 1.5em; }
nav ol { margin: 0.3em 0; } section { margin-top: 2em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td:first-child { text-align: left; }
.fail { color: #b00; font-weight: bold; } .pass { color: #070; } .miss { color: #a60; }
figure { margin: 1.5em 0; } figcaption { font-size: 0.9em; color: #444; margin-top: 0.3em; }
img { display: block; max-width: 100%; height: auto; border: 1px solid #ddd; }
table.results td, table.results th { text-align: left; }
table.results td.num, table.results td.word { white-space: nowrap; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
details { margin: 0.8em 0; } summary { cursor: pointer; font-weight: bold; }
"""

#: figure resolution of the report [dpi]: a 7-8 in figure is 840-960 px wide, shown at its
#: natural size (wider ones are scaled down to the page)
REPORT_DPI = 120

#: (anchor, title, figure stems) of the report's figure sections, in reading order
_SECTIONS = (
    ("frequency", "Frequency domain", ("fig08_filter", "fig09_frf", "fig10_open_loop",
                                       "fig11_sensitivity")),
    ("time", "Time domain: point-to-point task", ("fig03_reference_joints",
                                                  "fig04_joint_vel_acc", "fig05_psd_joint3",
                                                  "fig06_tip_accel", "fig07_psd_y3",
                                                  "fig12_compensated", "fig12b_kd3")),
    ("letters", "Time domain: letters", ("fig13_letters_reference", "fig14_letters_accel",
                                         "fig15_letters_executed", "fig16_letters_errors")),
)


def _html_table(summary):
    head = "".join(f"<th>{html.escape(h)}</th>" for h in _headers(summary))
    rows = []
    for c in summary.get("cases", []):
        cells = _case_cells(c, limits(summary))
        cls = "pass" if c.get("passed") else "fail"
        tds = "".join(f"<td>{html.escape(x)}</td>" for x in cells[:-1])
        rows.append(f"<tr>{tds}<td class='{cls}'>{html.escape(cells[-1])}</td></tr>")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def report_paths(out_dir, axes=()) -> list[Path]:
    """Every file :func:`write_report` may write under ``out_dir/report`` (with the design
    section's figures of ``axes``)."""
    from .design_figures import DESIGN_FIGURES

    rep = Path(out_dir) / "report"
    stems = list(FIGURES)
    for key in DESIGN_FIGURES:
        stems += [key.replace("<axis>", a) for a in axes] if "<axis>" in key else [key]
    return [rep / "index.html"] + [rep / f"{stem}.png" for stem in stems]


def time_domain_rows(summary: dict) -> list[tuple[str, str, str, str, bool | None, bool]]:
    """The time-domain results as ``(check, what, target, achieved, passed, required)`` rows
    (``passed`` None: not judged in this run)."""
    o = summary.get("options", {})
    checks = summary.get("checks", {})
    req = set(summary.get("requirements", o.get("requirements", [])))
    mm = (lambda v: None if v is None else 1e3 * v)
    um = (lambda v: None if v is None else 1e6 * v)
    rows = [("frequency_cases", "every frequency-domain case (table in Frequency domain)",
             "all pass", f"{sum(bool(c.get('passed')) for c in summary.get('cases', []))} of "
                         f"{len(summary.get('cases', []))} pass")]
    for key, what, sfx in (("psd_peak_reduction", "y3 PSD peak reduction", ""),
                           ("psd_peak_reduction_kd3", "y3 PSD peak reduction, raised k_d3",
                            "_kd3")):
        rows.append((key, what, f"≥ {_fmt(o.get('psd_reduction_min_db'))} dB",
                     f"{_fmt(summary.get('psd_peak_reduction_db' + sfx))} dB at "
                     f"{_fmt(summary.get('psd_peak_hz' + sfx))} Hz"))
    band = o.get("letters_error_band_hz", (None, None))
    act = summary.get("letters_act_band_hz") or (None, None)
    rows.append(("letters_error_ratio",
                 f"letters: RMS Cartesian error, same window, never on / switched on "
                 f"({_fmt(band[0], '.0f')}-{_fmt(band[1], '.0f')} Hz)",
                 f"≥ {_fmt(o.get('letters_error_ratio_min'), '.1f')}",
                 f"{_fmt(summary.get('letters_same_window_ratio_10_100'), '.2f')} "
                 f"({_fmt(um(summary.get('letters_rms_vibration_error_after_uncompensated_m')))}"
                 f" → {_fmt(um(summary.get('letters_rms_vibration_error_after_m')))} µm)"))
    rows.append(("letters_error_ratio_band",
                 f"letters: RMS Cartesian error, same window, never on / switched on, in the "
                 f"compensator's band (|S| ≤ {_fmt(o.get('letters_act_s_db'), 'g')} dB: "
                 f"{_fmt(act[0])}-{_fmt(act[1])} Hz)",
                 f"≥ {_fmt(o.get('letters_band_ratio_min'), '.1f')}",
                 f"{_fmt(summary.get('letters_same_window_ratio_band'), '.2f')} "
                 f"({_fmt(um(summary.get('letters_rms_band_error_after_uncompensated_m')))} → "
                 f"{_fmt(um(summary.get('letters_rms_band_error_after_m')))} µm)"))
    rows.append(("letters_before_after",
                 f"letters: RMS Cartesian error before / after switch-on, one run (the paper's "
                 f"comparison; {_fmt(band[0], '.0f')}-{_fmt(band[1], '.0f')} Hz)", "reported",
                 f"{_fmt(summary.get('letters_before_after_ratio'), '.2f')} "
                 f"({_fmt(um(summary.get('letters_rms_vibration_error_before_m')))} → "
                 f"{_fmt(um(summary.get('letters_rms_vibration_error_after_m')))} µm; total "
                 f"{_fmt(mm(summary.get('letters_rms_error_before_m')), '.3f')} → "
                 f"{_fmt(mm(summary.get('letters_rms_error_after_m')), '.3f')} mm)"))
    rows.append(("ringdown_ratio",
                 f"task: ring-down time of the y3 envelope "
                 f"({_fmt((summary.get('ringdown_band_hz') or (None,))[0])}-"
                 f"{_fmt((summary.get('ringdown_band_hz') or (None, None))[1])} Hz) by "
                 f"{_fmt(o.get('ringdown_drop_db'), 'g')} dB after the motion, off / on",
                 f"≥ {_fmt(o.get('ringdown_ratio_min'), '.1f')}",
                 f"{_fmt(summary.get('ringdown_ratio'), '.2f')} "
                 f"({_fmt(summary.get('ringdown_s_off'), '.3f')} s → "
                 f"{_fmt(summary.get('ringdown_s_on'), '.3f')} s; raised k_d3 "
                 f"{_fmt(summary.get('ringdown_s_off_kd3'), '.3f')} s → "
                 f"{_fmt(summary.get('ringdown_s_on_kd3'), '.3f')} s)"))
    gains = summary.get("kd3_peak_gain_db") or []
    rows.append(("kd3_peak_gain",
                 f"twin: FRF peak at the mode, raised minus nominal k_d3 "
                 f"({len(gains)} configurations, linearised loop)", "reported",
                 "-" if not gains else f"{min(gains):+.2f} … {max(gains):+.2f} dB"))
    rows.append(("closed_loop_zeta",
                 "closed loop: smallest ζ of the dominant 15-60 Hz modes (nominal and fitted "
                 "models)", "reported",
                 _fmt(summary.get("closed_loop_min_zeta"), ".3f")))
    rows.append(("torque_limits", "torque-limit violations", "0",
                 str(summary.get("torque_limit_violations", "-"))))
    return [(k, what, target, got, checks.get(k), k in req) for k, what, target, got in rows]


def _html_time_table(summary):
    out = ["<table class='results'><tr><th>check</th><th>target</th><th>achieved</th>"
           "<th>pass</th><th>decides the verdict</th></tr>"]
    not_run = summary.get("checks_not_run", {})
    for key, what, target, got, ok, required in time_domain_rows(summary):
        if key in not_run:
            continue
        if ok is None:
            cls, word = "", "-"
        elif ok:
            cls, word = "pass", "yes"
        else:
            cls, word = ("fail", "NO") if required else ("miss", "no (target)")
        out.append(f"<tr><td>{html.escape(what)}</td><td class='num'>{html.escape(target)}</td>"
                   f"<td>{html.escape(got)}</td><td class='word {cls}'>{word}</td>"
                   f"<td>{'yes' if required else 'no'}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _html_design_table(rows):
    out = ["<table><tr><th>axis</th><th>γ (H∞ norm)</th><th>order of C</th><th>order of C·F</th>"
           "<th>nominal mode [Hz]</th><th>ζ</th></tr>"]
    for r in rows:
        out.append(f"<tr><td>{html.escape(r['axis'])}</td><td>{r['gamma']:.3f}</td>"
                   f"<td>{r['order']}</td><td>{r['order_K_impl']}</td>"
                   f"<td>{r['mode_hz']:.2f}</td><td>{r['zeta']:.4f}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _html_figure(stem, caption):
    return (f"<figure id='{stem}'><img src='{stem}.png' alt='{html.escape(caption)}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _details(title, text):
    return f"<details><summary>{html.escape(title)}</summary><pre>{html.escape(text)}</pre></details>"


def _design_captions(stems, twin: bool = True):
    from .design_figures import DESIGN_FIGURES

    out = {}
    for stem in stems:
        key = stem if stem in DESIGN_FIGURES else stem.rsplit("_", 1)[0] + "_<axis>"
        loop = stem.rsplit("_", 1)[1]
        axis = "" if stem in DESIGN_FIGURES else f", {loop}3" if twin else f", loop {loop}"
        text = DESIGN_FIGURES[key]
        if not twin:  # a machine's own input and output, not the twin's force and accelerometer
            text = (text.replace("force per filtered acceleration", "input per filtered output")
                    .replace("accelerometer band-pass", "output band-pass"))
        out[stem] = text + axis
    return out


def validation_figures(summary: dict, arrays: dict) -> dict:
    """The report's figures (file stem -> matplotlib Figure, captions in :data:`FIGURES`) from a
    validation's summary and arrays (:class:`rrrvib.io.validate_file.ValidationResult`)."""
    figs = {}
    if "task" in arrays:
        figs.update(_fig_task(arrays, summary))
    figs.update(_fig_freq(arrays, summary))
    if "letters" in arrays:
        figs.update(_fig_letters(arrays, summary))
    return figs


def write_report(result: dict, out_dir, provenance: dict, *, design=None, ident=None) -> Path:
    """Write the figures and ``report/index.html`` of a validation run.

    Parameters
    ----------
    result : dict
        The return value of :func:`rrrvib.validate.core.run_validation` (``summary`` and
        ``arrays``), or the same re-read from the validate artifact.
    out_dir : str or Path
        Directory that receives ``report/`` (created if needed).
    provenance : dict
        Shown in the report: e.g. ``inputs`` (name -> sha256), ``config_toml`` (text),
        ``versions`` (package -> version), ``created_utc``.
    design : rrrvib.io.synth_file.SynthDesign, optional
    ident : rrrvib.io.ident_file.IdentResult, optional
        The design judged and its identification: with both, the report holds a design section
        (:mod:`rrrvib.validate.design_figures`).

    Returns
    -------
    Path
        ``out_dir/report/index.html``.
    """
    summary, A = result["summary"], result["arrays"]
    rep = Path(out_dir) / "report"
    rep.mkdir(parents=True, exist_ok=True)
    figs = validation_figures(summary, A)
    design_caps, design_table = {}, ""
    if design is not None and ident is not None:
        from .design_figures import design_figures, design_rows

        dfigs = design_figures(design, ident, summary.get("compensator_units"))
        design_caps = _design_captions(dfigs, runs_twin(summary))
        figs.update(dfigs)
        design_table = _html_design_table(design_rows(design))
    captions = dict(FIGURES, **design_caps)
    twin = runs_twin(summary)
    if not twin and A.get("freq"):
        axis = "y" if "y" in A["freq"] else next(iter(A["freq"]))
        captions.update(_measured_captions(summary, axis))
    for stem, fig in figs.items():
        if stem in captions:
            save_png(fig, rep / f"{stem}.png", dpi=REPORT_DPI)
    sections = []
    if design_caps:
        sections.append(("design", "Design", design_table, tuple(design_caps)))
    for anchor, title, stems in _SECTIONS:
        lead = {"frequency": "<h3>Loops on the measured FRFs</h3>" + _html_table(summary)
                }.get(anchor, "")
        stems = tuple(s for s in stems if s in figs)
        if stems or lead:  # no empty section (imported data: no experiments on the twin)
            sections.append((anchor, title, lead, stems))
    prov = dict(provenance or {})
    cfg_text = prov.pop("config_toml", None)
    verdict_title = "Verdict and time-domain results" if twin else "Verdict"
    toc = [f"<li><a href='#verdict'>{verdict_title}</a></li>"]
    toc += [f"<li><a href='#{a}'>{html.escape(t)}</a></li>" for a, t, _, _ in sections]
    toc.append("<li><a href='#provenance'>Provenance and configuration</a></li>")
    verdict = (f"<p class='{'pass' if summary.get('passed') else 'fail'}'>"
               f"{html.escape(verdict_line(summary))}</p>")
    if not twin:
        verdict += f"<p>{html.escape(_not_run_line(summary))}</p>"
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width, initial-scale=1'>",
             "<title>rrrvib validation report</title>", f"<style>{_CSS}</style></head><body>",
             "<h1>rrrvib validation report</h1>",
             "<nav><strong>Contents</strong><ol>", *toc, "</ol></nav>",
             f"<section id='verdict'><h2>{verdict_title}</h2>", verdict,
             _html_time_table(summary), "</section>"]
    for anchor, title, lead, stems in sections:
        parts.append(f"<section id='{anchor}'><h2>{html.escape(title)}</h2>{lead}")
        parts += [_html_figure(stem, captions[stem]) for stem in stems]
        parts.append("</section>")
    parts.append("<section id='provenance'><h2>Provenance and configuration</h2>")
    parts.append(_details("Provenance (JSON)",
                          json.dumps(prov, indent=1, sort_keys=True, default=str)))
    if cfg_text:
        parts.append(_details("Configuration (TOML)", cfg_text))
    parts.append(_details("Summary (JSON)", json.dumps(summary, indent=1, sort_keys=True)))
    parts.append("</section></body></html>")
    return write_text(rep / "index.html", "\n".join(parts))
