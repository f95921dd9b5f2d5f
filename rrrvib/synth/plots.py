"""Figures of the design: open-loop Bode with margins (Fig. 10), sensitivity (Fig. 11).

Drawn outside pyplot (:mod:`rrrvib.plotting`); each function takes a
:class:`~rrrvib.synth.design.DesignResult` and an output path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.grid import frequency_grid_hz
from ..nyquist_fractions import PLOT_TOP
from ..plotting import decimated, figure, log_grid, save_png

__all__ = ["loop_on_grid", "plot_open_loop", "plot_sensitivity"]


def _figure(nrows):
    fig, axes = figure((7.0, 2.6 * nrows + 0.6), nrows, sharex=True, left=0.77, right=0.14,
                       bottom=0.55, top=0.35, hgap=0.3)
    return fig, np.atleast_1d(axes)


def loop_on_grid(result, f_min_hz: float = 1.0):
    """``(f, L)``: the loop ``P C F`` of a design on the figures' grid (2000 log-spaced
    frequencies from ``f_min_hz`` to ``PLOT_TOP`` of the sample rate)."""
    f = frequency_grid_hz(None, f_min_hz, PLOT_TOP / result.dt, 2000)
    return f, np.asarray(result.loop()(np.exp(2j * np.pi * f * result.dt)), complex)


def plot_open_loop(result, path, f_min_hz: float = 1.0, loop=None) -> Path:
    """Fig. 10 of Kostic, de Jager and Steinbuch: Bode plot of ``L = P C F`` with the margins.

    Gain crossovers are marked with their phase margins, the phase crossover with the gain
    margin. ``loop``: :func:`loop_on_grid` of ``result`` when already computed.
    """
    f, L = loop_on_grid(result, f_min_hz) if loop is None else loop
    m = result.margins
    fig, (ax_m, ax_p) = _figure(2)
    ax_m.semilogx(*decimated(f, 20 * np.log10(np.abs(L))), lw=1.2)
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_m.set_ylabel("|P C F| [dB]")
    ax_p.semilogx(*decimated(f, np.degrees(np.unwrap(np.angle(L)))), lw=1.2)
    lines = []
    for fc, pm in zip(m.crossover_freqs_hz, m.phase_margins_deg):
        ax_m.axvline(fc, color="C3", lw=0.6, ls="--")
        ax_p.axvline(fc, color="C3", lw=0.6, ls="--")
        lines.append(f"PM {abs(pm):.0f}° at {fc:.1f} Hz")
    if np.isfinite(m.gm_freq_hz):
        ax_m.axvline(m.gm_freq_hz, color="C2", lw=0.6, ls=":")
        lines.append(f"GM {m.gm_db:.1f} dB at {m.gm_freq_hz:.1f} Hz")
    # one legend-like box (crossovers a few Hz apart would print labels on top of each other)
    ax_m.text(0.02, 0.04, "\n".join(lines), transform=ax_m.transAxes, fontsize=7, va="bottom",
              bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "lw": 0.5})
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.set_title(f"open loop, |PM| = {abs(m.pm_deg):.1f}° at {m.pm_freq_hz:.1f} Hz, "
                   f"GM = {m.gm_db:.1f} dB")
    log_grid(ax_m, ax_p)
    return save_png(fig, Path(path), dpi=120)


def plot_sensitivity(result, path, f_min_hz: float = 1.0, loop=None) -> Path:
    """Fig. 11: ``|S| = |1 / (1 + P C F)|`` with the first mode and the peak marked
    (``loop`` as in :func:`plot_open_loop`)."""
    f, L = loop_on_grid(result, f_min_hz) if loop is None else loop
    S = 1.0 / (1.0 + L)
    m = result.margins
    fig, (ax,) = _figure(1)
    ax.semilogx(*decimated(f, 20 * np.log10(np.abs(S))), lw=1.2)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.plot([m.s_at_freq_hz], [m.s_at_db], "o", color="C3", ms=4)
    ax.annotate(f"{m.s_at_db:.1f} dB at {m.s_at_freq_hz:.1f} Hz", (m.s_at_freq_hz, m.s_at_db),
                xytext=(5, -10), textcoords="offset points", fontsize=7, color="C3")
    ax.plot([m.s_max_freq_hz], [m.s_max_db], "^", color="C1", ms=4)
    ax.annotate(f"max {m.s_max_db:.1f} dB", (m.s_max_freq_hz, m.s_max_db), xytext=(5, 3),
                textcoords="offset points", fontsize=7, color="C1")
    ax.set_ylabel("|S| [dB]")
    ax.set_xlabel("frequency [Hz]")
    log_grid(ax)
    return save_png(fig, Path(path), dpi=120)
