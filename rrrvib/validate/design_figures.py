"""Figures of the design a validation run judged: the identified modes over the configurations,
the uncertainty weight over the models' spread, the weighted closed-loop functions under their
bounds, the compensator's Bode plot, the loops near -1 and the closed-loop poles.

Everything is computed here from the design file (:class:`~rrrvib.io.synth_file.SynthDesign`)
and its identification (:class:`~rrrvib.io.ident_file.IdentResult`) with :mod:`rrrvib.analysis`;
drawn outside pyplot (:mod:`rrrvib.plotting`). The loop convention is that of
:mod:`rrrvib.analysis.loop`: ``u = K_impl y``, ``K_impl = -C F``, ``L = -P K_impl = P C F``,
``S = 1 / (1 + L)``, ``T = L / (1 + L)``, and the control sensitivity weighed by ``W_u`` is
``C S`` (force per filtered acceleration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import (closed_loop_poles, discretize_plant, freqresp_points, frequency_grid_hz,
                        loop_points, mode_of)
from ..plotting import decimated, figure, joined, log_grid, mag_db, phase_deg

__all__ = ["DESIGN_FIGURES", "design_figures", "design_rows", "loop_set"]

#: file stem (``<axis>`` replaced by the axis) -> caption
DESIGN_FIGURES = {
    "design_modes": "Identified first mode over the configurations: natural frequency and "
                    "damping ratio of each configuration's fit (both axes; the line marks the "
                    "nominal model's mode)",
    "design_uncertainty_<axis>": "Uncertainty weight |W_m| over the models' spread: relative "
                                 "error |G_i / G_nom - 1| of every configuration's fit "
                                 "(cf. Fig. 9)",
    "design_S_<axis>": "|S| of the nominal model and of every measured FRF under the "
                       "performance bound 1/|W_p| (cf. Fig. 11)",
    "design_T_<axis>": "|T| of the nominal model and of every measured FRF under the "
                       "robustness bound 1/|W_t|",
    "design_KS_<axis>": "|C S| (force per filtered acceleration) under the control bound "
                        "1/|W_u|",
    "design_C_<axis>": "Bode plot of the compensator C and of C·F (with the accelerometer "
                       "band-pass F; phase unwrapped)",
    "design_nyquist_<axis>": "Nyquist plot of the nominal and measured loops L = P C F near -1: "
                             "unit circle, 30° phase-margin sector, |S| = 6 dB circle",
    "design_poles_<axis>": "Closed-loop poles: damping ratio over natural frequency, nominal "
                           "model and every configuration's fit (open-loop modes hollow)",
}

#: |S| bound drawn around -1 on the Nyquist plot [dB] and the phase-margin sector [deg]
NYQUIST_S_DB = 6.0
NYQUIST_PM_DEG = 30.0

_MARGINS = dict(left=0.9, right=0.2, bottom=0.5, top=0.35, wgap=1.0, hgap=0.15)


@dataclass(frozen=True)
class LoopSet:
    """The loops of one axis on one frequency grid.

    Attributes
    ----------
    freq_hz : numpy.ndarray
        Grid of the parametric loops [Hz] (log-spaced, resolving the modes).
    L_nom, L_fits : numpy.ndarray
        ``L`` of the nominal model (n,) and of each configuration's fit (n_configs, n).
    meas_freq_hz, L_meas : numpy.ndarray or None
        The measured FRFs' lines [Hz] (DC dropped) and their loops (n_configs, n_lines).
    CF, C : numpy.ndarray
        ``C F = -K_impl`` and ``C`` (None without a stored ``C``) on ``freq_hz``.
    """

    freq_hz: np.ndarray
    L_nom: np.ndarray
    L_fits: np.ndarray
    meas_freq_hz: np.ndarray | None
    L_meas: np.ndarray | None
    CF: np.ndarray
    C: np.ndarray | None


def loop_set(design, ident, axis: str, n_points: int = 2500) -> LoopSet:
    """The nominal, fitted and measured loops of ``axis`` (see :class:`LoopSet`)."""
    c = design.controllers[axis]
    models = ident.models[axis]
    f = frequency_grid_hz([c.G_nom, c.K_impl], 1.0, 0.49 * design.fs_hz, n_points,
                          resolve_modes=True)
    f = f[f >= 1.0]
    CF = -freqresp_points(c.K_impl, f)
    L_nom = freqresp_points(c.G_nom, f) * CF
    L_fits = np.array([freqresp_points(G, f) * CF for G in models.fits])
    meas_f = L_meas = None
    if ident.H is not None and ident.freq_hz is not None:
        fm = np.asarray(ident.freq_hz, float)
        keep = fm > 0
        meas_f = fm[keep]
        L_meas = np.array([loop_points(ident.frf(k, axis)[keep], meas_f, c.K_impl)
                           for k in range(np.asarray(ident.H).shape[0])])
    C = None if c.C_d is None else freqresp_points(c.C_d, f)
    return LoopSet(f, L_nom, L_fits, meas_f, L_meas, CF, C)


def _figure(figsize, nrows=1, ncols=1, sharex=False):
    return figure(figsize, nrows, ncols, sharex=sharex, **_MARGINS)


def _first_mode(models):
    """(n_configs,) frequency [Hz] and damping of each fit's first mode."""
    f = np.atleast_2d(models.modal_freq_hz)
    z = np.atleast_2d(models.modal_zeta)
    return f[:, 0], z[:, 0]


def _fig_modes(ident):
    fig, axs = _figure((8, 5.2), 2, sharex=True)
    n = None
    for k, axis in enumerate(ident.axes):
        models = ident.models[axis]
        f1, z1 = _first_mode(models)
        n = np.arange(1, f1.size + 1)
        style = dict(marker="os"[k % 2], ls="-", lw=0.8, ms=5, color=f"C{k}")
        axs[0].plot(n, f1, label=f"{axis}3 fits", **style)
        axs[1].plot(n, z1, **style)
        try:
            fn, zn = mode_of(models.G_nom, float(np.median(f1)))
        except ValueError:
            continue
        axs[0].axhline(fn, color=f"C{k}", ls="--", lw=0.7, label=f"{axis}3 nominal {fn:.1f} Hz")
        axs[1].axhline(zn, color=f"C{k}", ls="--", lw=0.7)
    axs[0].set_ylabel("f1 [Hz]")
    axs[1].set_ylabel("ζ1 [-]")
    axs[1].set_xlabel("configuration")
    if n is not None:
        axs[1].set_xticks(n)
    axs[1].set_ylim(bottom=0)
    for ax in axs:
        ax.grid(True, alpha=0.3)
    axs[0].legend(fontsize=7, ncol=2)
    return fig


def _fig_uncertainty(design, ident, axis, f):
    c = design.controllers[axis]
    models = ident.models[axis]
    G0 = freqresp_points(c.G_nom, f)
    rel = np.array([np.abs(freqresp_points(G, f) / G0 - 1.0) for G in models.fits])
    rel = rel[rel.max(axis=1) > 1e-9]  # the nominal configuration's own fit is G_nom
    W_db = mag_db(freqresp_points(c.W_m, f))
    fig, ax = _figure((8, 4.5))
    if rel.shape[0]:  # one configuration: its fit is the nominal model
        ax.semilogx(*joined(f, mag_db(rel)), color="0.55", lw=0.6,
                    label=f"|G_i/G_nom - 1|, {rel.shape[0]} fits")
    ax.semilogx(*decimated(f, W_db), "C3", lw=1.5, label="|W_m|")
    if "W_t" in c.weights:
        ax.semilogx(*decimated(f, mag_db(freqresp_points(c.weights["W_t"], f))), "C1--", lw=1.0,
                    label="|W_t| (synthesis)")
    ax.set_ylim(-60.0, max(10.0, float(np.max(W_db)) + 15.0))
    ax.set_xlim(f[0], f[-1])
    ax.set_ylabel("relative error [dB]")
    ax.set_xlabel("f [Hz]")
    ax.legend(fontsize=7, loc="lower right")
    log_grid(ax)
    return fig


def _fig_bound(loops, weight, kind, ylab, gamma=None):
    """``|X|`` of the nominal model and the measured FRFs with ``1/|weight|`` over it."""
    f = loops.freq_hz

    def fun(L, extra=None):
        S = 1.0 / (1.0 + L)
        if kind == "S":
            return S
        if kind == "T":
            return L * S
        return extra * S

    fig, ax = _figure((8, 4.5))
    if loops.L_meas is not None:
        fm = loops.meas_freq_hz
        extra = None
        if kind == "KS":
            extra = np.interp(fm, f, loops.C.real) + 1j * np.interp(fm, f, loops.C.imag)
        ax.semilogx(*joined(fm, mag_db(fun(loops.L_meas, extra))), color="0.6", lw=0.6,
                    label="measured FRFs")
    ax.semilogx(*decimated(f, mag_db(fun(loops.L_nom, loops.C))), "C0", lw=1.3,
                label="nominal model")
    if weight is not None:
        name = {"S": "p", "T": "t", "KS": "u"}[kind]
        bound_db = -mag_db(freqresp_points(weight, f))
        ax.semilogx(*decimated(f, bound_db), "k--", lw=1.0, label=f"1/|W_{name}|")
        if gamma is not None and np.isfinite(gamma) and gamma > 0:
            ax.semilogx(*decimated(f, bound_db + mag_db(gamma)), "k:", lw=0.9,
                        label=f"γ/|W_{name}|, γ = {gamma:.2f}")
    lo, hi = ax.get_ylim()
    ax.set_ylim(max(lo, hi - 90.0), hi)
    ax.set_ylabel(ylab)
    ax.set_xlabel("f [Hz]")
    ax.set_xlim(f[0], f[-1])
    ax.legend(fontsize=7, loc="lower right")
    log_grid(ax)
    return fig


def _fig_controller(loops, unit="N/(m/s²)"):
    f = loops.freq_hz
    fig, axs = _figure((8, 6), 2, sharex=True)
    curves = [(loops.CF, "C·F", "C3")]
    if loops.C is not None:
        curves.insert(0, (loops.C, "C", "C0"))
    for H, name, color in curves:
        axs[0].semilogx(*decimated(f, mag_db(H)), color=color, lw=1.2, label=name)
        axs[1].semilogx(*decimated(f, phase_deg(H, f, 10.0)), color=color, lw=1.2)
    axs[0].set_ylabel(f"magnitude [dB re {unit}]")
    axs[1].set_ylabel("phase [deg]")
    axs[1].set_xlabel("f [Hz]")
    axs[0].legend(fontsize=7)
    log_grid(*axs)
    return fig


def _fig_nyquist(loops):
    fig, ax = _figure((6.5, 6.2))
    th = np.linspace(0, 2 * np.pi, 721)
    ax.plot(np.cos(th), np.sin(th), color="0.3", lw=0.7, label="|L| = 1")
    r = 10.0 ** (-NYQUIST_S_DB / 20.0)
    ax.fill(-1 + r * np.cos(th), r * np.sin(th), color="C3", alpha=0.08, lw=0)
    ax.plot(-1 + r * np.cos(th), r * np.sin(th), "C3", lw=0.8,
            label=f"|S| = {NYQUIST_S_DB:.0f} dB (|1+L| = {r:.2f})")
    pm = np.radians(NYQUIST_PM_DEG)
    for sgn in (1, -1):
        ax.plot([0, -1.6 * np.cos(pm)], [0, sgn * 1.6 * np.sin(pm)], "C2", lw=0.8,
                label=f"PM = {NYQUIST_PM_DEG:.0f}° sector" if sgn == 1 else None)
    arc = np.linspace(np.pi - pm, np.pi + pm, 60)
    ax.fill(np.r_[0, np.cos(arc)], np.r_[0, np.sin(arc)], color="C2", alpha=0.08, lw=0)
    if loops.L_meas is not None:
        for k, L in enumerate(loops.L_meas):
            ax.plot(L.real, L.imag, color="0.55", lw=0.6,
                    label="measured FRFs" if k == 0 else None)
    ax.plot(loops.L_nom.real, loops.L_nom.imag, "C0", lw=1.3, label="nominal model")
    ax.plot([-1], [0], "k+", ms=12, mew=1.5)
    ax.set_xlim(-2.2, 0.4)
    ax.set_ylim(-1.3, 1.3)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    return fig


def _mode_points(p, fs_hz):
    """(f [Hz], zeta) of the upper-half-plane s-plane poles ``p`` below Nyquist."""
    p = p[(p.imag > 1e-6) & (np.abs(p) < np.pi * fs_hz)]
    w = np.abs(p)
    return w / (2 * np.pi), -p.real / w


def _s_poles(z, dt):
    return np.log(z.astype(complex)) / dt


def _fig_poles(design, ident, axis):
    c = design.controllers[axis]
    dt = 1.0 / design.fs_hz
    fig, ax = _figure((8, 4.8))
    for k, G in enumerate(ident.models[axis].fits):
        fo, zo = _mode_points(np.asarray(G.poles(), complex), design.fs_hz)
        ax.scatter(fo, zo, s=22, facecolors="none", edgecolors="0.6", lw=0.7,
                   label="open loop, fits" if k == 0 else None)
        fc, zc = _mode_points(_s_poles(closed_loop_poles(discretize_plant(G, dt), c.K_impl), dt),
                              design.fs_hz)
        ax.scatter(fc, zc, s=10, color="C0", alpha=0.6,
                   label="closed loop, fits" if k == 0 else None)
    fo, zo = _mode_points(np.asarray(c.G_nom.poles(), complex), design.fs_hz)
    ax.scatter(fo, zo, s=60, facecolors="none", edgecolors="C3", lw=1.2, label="open loop, nominal")
    fc, zc = _mode_points(_s_poles(closed_loop_poles(discretize_plant(c.G_nom, dt), c.K_impl),
                                   dt), design.fs_hz)
    ax.scatter(fc, zc, s=40, marker="x", color="C3", lw=1.5, label="closed loop, nominal")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(1.0, 0.5 * design.fs_hz)
    ax.set_ylim(1e-3, 1.5)
    ax.set_xlabel("natural frequency [Hz]")
    ax.set_ylabel("damping ratio ζ [-]")
    ax.legend(fontsize=7, loc="lower right")
    log_grid(ax)
    return fig


def design_figures(design, ident, compensator_units=None) -> dict:
    """The design's figures, file stem -> figure (:data:`DESIGN_FIGURES`, ``<axis>``
    replaced by each axis of the design); ``compensator_units``: loop -> the unit of its
    compensator, input per output (default the twin's, N/(m/s²))."""
    figs = {"design_modes": _fig_modes(ident)}
    for axis in design.axes:
        if axis not in ident.models:
            continue
        c = design.controllers[axis]
        unit = (compensator_units or {}).get(axis) or "N/(m/s²)"
        loops = loop_set(design, ident, axis)
        figs[f"design_uncertainty_{axis}"] = _fig_uncertainty(design, ident, axis,
                                                              loops.freq_hz)
        figs[f"design_S_{axis}"] = _fig_bound(loops, c.weights.get("W_p"), "S", "|S| [dB]",
                                             c.gamma)
        figs[f"design_T_{axis}"] = _fig_bound(loops, c.weights.get("W_t"), "T", "|T| [dB]",
                                             c.gamma)
        if loops.C is not None:
            figs[f"design_KS_{axis}"] = _fig_bound(loops, c.weights.get("W_u"), "KS",
                                                   f"|C S| [dB re {unit}]", c.gamma)
        figs[f"design_C_{axis}"] = _fig_controller(loops, unit)
        figs[f"design_nyquist_{axis}"] = _fig_nyquist(loops)
        figs[f"design_poles_{axis}"] = _fig_poles(design, ident, axis)
    return figs


def design_rows(design) -> list[dict]:
    """Per axis: ``axis``, ``gamma``, ``order`` (states of C, or of K_impl without C),
    ``mode_hz`` and ``zeta`` of the nominal model's first mode."""
    rows = []
    for axis in design.axes:
        c = design.controllers[axis]
        order = (c.C_d if c.C_d is not None else c.K_impl).nstates
        try:
            p = np.asarray(c.G_nom.poles(), complex)
            p = p[p.imag > 1e-9]
            f, z = mode_of(c.G_nom, float(np.min(np.abs(p)) / (2 * np.pi)))
        except ValueError:
            f = z = float("nan")
        rows.append({"axis": axis, "gamma": c.gamma, "order": int(order),
                     "order_K_impl": int(c.K_impl.nstates), "mode_hz": f, "zeta": z})
    return rows
