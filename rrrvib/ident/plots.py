"""Figures of the identify stage: the band-pass (Fig. 8), FRFs with fits (Fig. 9), coherence."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .uncertainty import frequency_response

#: Fixed margins (figure fractions) of the two-panel and the one-panel figures: a layout engine
#: (``tight_layout``) measures every tick label of every axis and costs more than the drawing.
_MARGINS_2 = dict(left=0.13, right=0.97, bottom=0.09, top=0.92, hspace=0.08)
_MARGINS_1 = dict(left=0.11, right=0.97, bottom=0.15, top=0.87)
#: Log-frequency bins of the drawn curves: about one per pixel column of a 7-inch, 110 dpi axis.
_N_BINS = 600


def _figure(figsize, nrows: int = 1):
    """A figure outside pyplot (no figure manager, nothing to close), Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True)
    fig.subplots_adjust(**(_MARGINS_2 if nrows == 2 else _MARGINS_1))
    return fig, axes


def _bin_starts(f, n_bins: int) -> np.ndarray:
    """First index of every non-empty one of ``n_bins`` log-spaced bins of the ascending ``f``."""
    edges = np.geomspace(f[0], f[-1] * (1 + 1e-12), n_bins + 1)
    bins = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, n_bins - 1)
    return np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])


def _envelope(starts, v) -> np.ndarray:
    """Indices of the extremes of ``v`` in the bins beginning at ``starts`` (and both ends)."""
    lo = np.minimum.reduceat(np.where(np.isfinite(v), v, np.inf), starts)
    hi = np.maximum.reduceat(np.where(np.isfinite(v), v, -np.inf), starts)
    seg = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, v.size]))
    keep = (v == lo[seg]) | (v == hi[seg])
    keep[[0, -1]] = True
    return np.flatnonzero(keep)


def envelope_indices(f, values, n_bins: int = 1200) -> np.ndarray:
    """Indices of the smallest and largest of ``values`` in each of ``n_bins`` log-spaced
    frequency bins: the curve drawn through them looks the same at screen resolution as the
    full one (every peak kept), at a fraction of the points."""
    f = np.asarray(f, float)
    if f.size <= 2 * n_bins:
        return np.arange(f.size)
    return _envelope(_bin_starts(f, n_bins), np.asarray(values, float))


def _joined(f, curves, n_bins: int = _N_BINS):
    """The rows of ``curves`` (n, nf) over ``f`` as one NaN-separated polyline (one artist
    instead of n), each row through its bin extremes (:func:`envelope_indices`)."""
    f = np.asarray(f, float)
    curves = np.asarray(curves, float)
    starts = _bin_starts(f, n_bins) if f.size > 2 * n_bins else None
    xs, ys = [], []
    for v in curves:
        i = np.arange(f.size) if starts is None else _envelope(starts, v)
        xs += [f[i], [np.nan]]
        ys += [v[i], [np.nan]]
    return np.concatenate(xs), np.concatenate(ys)


def _grid(*axes) -> None:
    """Major and minor grid of log-frequency axes, plain-number frequency labels. The minor
    grid is one line collection per axis and no minor Tick is made (each is five artists; on
    three decades they cost more than the curves), and the labels need no mathtext."""
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

    for ax in axes:
        ax.grid(True, which="major", alpha=0.3)
        lo, hi = ax.get_xlim()
        ax.set_xlim(lo, hi)
        dec = 10.0 ** np.arange(np.floor(np.log10(lo)), np.ceil(np.log10(hi)) + 1)
        x = (dec[:, None] * np.arange(2, 10)[None, :]).ravel()
        x = x[(x > lo) & (x < hi)]
        seg = np.stack([np.stack([x, np.zeros_like(x)], 1), np.stack([x, np.ones_like(x)], 1)], 1)
        ax.add_collection(LineCollection(seg, colors="#b0b0b0", linewidths=0.6, alpha=0.3,
                                         transform=ax.get_xaxis_transform(), zorder=0.5),
                          autolim=False)
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_major_locator(MaxNLocator(7, steps=[1, 2, 2.5, 5, 10]))


def write_identify_figures(res: dict, out_dir) -> list[Path]:
    """Write fig08_filter.png, fig09_frf_<axis>.png and coherence_<axis>.png into ``out_dir``."""
    return save_figures(render_identify_figures(res), out_dir)


def save_figures(images, out_dir) -> list[Path]:
    """Write ``(file name, PNG bytes)`` pairs into ``out_dir``, each atomically."""
    from ..io.atomic import atomic_path

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, png in images:
        with atomic_path(out_dir / name, force=True) as tmp:
            Path(tmp).write_bytes(png)
        paths.append(out_dir / name)
    return paths


def render_identify_figures(res: dict) -> list[tuple[str, bytes]]:
    """The identify figures as ``(file name, PNG bytes)``, in memory: no file is touched, so
    they can be drawn while the stage's main file is being written."""
    from scipy.signal import sosfreqz

    paths = []
    filt = res["filter"]
    fs = filt["fs_hz"]
    w, h = sosfreqz(filt["sos"], worN=np.geomspace(0.1, fs / 2 * 0.999, 2000), fs=fs)
    fig, (ax1, ax2) = _figure((7, 5), 2)
    ax1.semilogx(w, 20 * np.log10(np.maximum(np.abs(h), 1e-12)))
    ax1.set_ylabel("magnitude [dB]")
    ax1.set_ylim(-100, 10)
    ax2.semilogx(w, np.degrees(np.unwrap(np.angle(h))))
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    _grid(ax1, ax2)
    fig.suptitle("Fig. 8: accelerometer band-pass (yulewalk)")
    paths.append(("fig08_filter.png", _png(fig)))
    f = res["freq_hz"]
    opts = res.get("options")
    f_model = np.geomspace(max(f[0], 1e-3), f[-1], 2000)
    for a, axis in enumerate(res["axes"]):
        ch = "xyz".index(axis)
        ax_res = res[axis]
        H = res["H"][:, a, ch]
        fig, (m_ax, p_ax) = _figure((7, 6), 2)
        m_ax.semilogx(*_joined(f, 20 * np.log10(np.abs(H))), color="0.6", lw=0.5)
        p_ax.semilogx(*_joined(f, np.degrees(np.angle(H))), color="0.6", lw=0.5)
        fits = [frequency_response(m, f_model) for m in ax_res["models"]]
        m_ax.semilogx(*_joined(f_model, [20 * np.log10(np.abs(r)) for r in fits]), color="C0", lw=0.8)
        p_ax.semilogx(*_joined(f_model, [np.degrees(np.angle(r)) for r in fits]), color="C0", lw=0.8)
        Gn = frequency_response(ax_res["G_nom"], f_model)
        m_ax.semilogx(f_model, 20 * np.log10(np.abs(Gn)), color="C3", lw=1.5, label="nominal")
        p_ax.semilogx(f_model, np.degrees(np.angle(Gn)), color="C3", lw=1.0)
        for ax_ in (m_ax, p_ax) if opts is not None else ():  # the band the models are fitted on
            ax_.axvspan(opts.fit_f_min_hz, opts.fit_f_max_hz, color="C2", alpha=0.07, lw=0,
                        label="fit band" if ax_ is m_ax else None)
        m_ax.legend(loc="lower right")
        m_ax.set_ylabel(f"|p̈{axis}/f{axis}| [dB (m/s²)/N]")
        p_ax.set_ylabel("phase [deg]")
        p_ax.set_xlabel("frequency [Hz]")
        _grid(m_ax, p_ax)
        fig.suptitle(f"Fig. 9: measured FRFs (grey) and fits (blue), {len(ax_res['models'])} configurations, {axis}3")
        paths.append((f"fig09_frf_{axis}.png", _png(fig)))
        fig, ax = _figure((7, 3.5))
        ax.semilogx(*_joined(f, res["coherence"][:, a, ch]), color="C0", lw=0.5)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("coherence")
        _grid(ax)
        fig.suptitle(f"Coherence of p̈{axis}/f{axis}")
        paths.append((f"coherence_{axis}.png", _png(fig)))
    return paths


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, format="png")
    return buf.getvalue()
