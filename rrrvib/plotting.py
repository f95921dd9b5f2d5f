"""Figures without pyplot: fixed-margin layouts, a cheap log-frequency grid, long curves
decimated to their per-bin extremes, PNG output (bytes, or an atomic file).

A layout engine (``tight_layout``) measures every tick label of every axis and costs more than
the drawing; minor ticks of a log axis are five artists each; a curve of 25 000 points draws
the same at screen resolution as one through the smallest and largest value of each pixel
column. These are the pieces every stage's figures share.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["figure", "log_grid", "envelope_indices", "decimated", "joined", "mag_db", "phase_deg",
           "png_bytes", "save_png", "write_pngs"]

#: Bins of a decimated curve: about one per pixel column of a 7-inch, 110 dpi axis.
N_BINS = 600


def mag_db(x) -> np.ndarray:
    """``20 log10 |x|`` [dB], floored at -6000 dB where ``x`` is 0 (a plottable number)."""
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))


def figure(figsize, nrows: int = 1, ncols: int = 1, *, sharex: bool = False,
           left: float = 0.8, right: float = 0.2, bottom: float = 0.55, top: float = 0.35,
           wgap: float = 0.9, hgap: float = 0.15):
    """A figure outside pyplot (no figure manager, nothing to close) with an Agg canvas and an
    ``nrows`` x ``ncols`` grid of axes (squeezed as by ``Figure.subplots``: one Axes, a 1-D
    or a 2-D array).

    The margins ``left``, ``right``, ``bottom``, ``top`` and the gaps between columns (``wgap``)
    and rows (``hgap``) are in inches, so they hold the same tick labels whatever the size.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    width, height = figsize
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=True)
    ax_w = (width - left - right - (ncols - 1) * wgap) / ncols
    ax_h = (height - bottom - top - (nrows - 1) * hgap) / nrows
    if ax_w <= 0 or ax_h <= 0:
        raise ValueError(f"margins leave no room for the axes of a {width} x {height} in figure")
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, wspace=wgap / ax_w, hspace=hgap / ax_h)
    return fig, axes


def log_grid(*axes) -> None:
    """Major and minor grid of log-frequency axes, plain-number frequency labels.

    Call it once the x-limits are final (they are fixed here). The minor grid is one line
    collection per axis and no minor Tick is made; the labels need no mathtext.
    """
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
        if ax.get_yscale() == "linear":
            ax.yaxis.set_major_locator(MaxNLocator(7, steps=[1, 2, 2.5, 5, 10]))


def _bin_starts(x, n_bins: int, log: bool) -> np.ndarray:
    """First index of every non-empty one of ``n_bins`` bins (log- or linearly spaced) of the
    ascending ``x``."""
    space = np.geomspace if log else np.linspace
    hi = x[-1] * (1 + 1e-12) if log else x[-1] + 1e-12 * max(abs(x[-1] - x[0]), 1e-300)
    edges = space(x[0], hi, n_bins + 1)
    bins = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, n_bins - 1)
    return np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])


def _envelope(starts, v) -> np.ndarray:
    """Indices of the extremes of ``v`` in the bins beginning at ``starts`` (and both ends)."""
    lo = np.minimum.reduceat(np.where(np.isfinite(v), v, np.inf), starts)
    hi = np.maximum.reduceat(np.where(np.isfinite(v), v, -np.inf), starts)
    seg = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, v.size]))
    keep = (v == lo[seg]) | (v == hi[seg])
    keep[[0, -1]] = True
    return np.flatnonzero(keep)


def envelope_indices(x, values, n_bins: int = 1200, *, log: bool = True) -> np.ndarray:
    """Indices of the smallest and largest of ``values`` in each of ``n_bins`` bins of the
    ascending ``x`` (log-spaced by default): the curve drawn through them looks the same at
    screen resolution as the full one (every peak kept), at a fraction of the points."""
    x = np.asarray(x, float)
    if x.size <= 2 * n_bins:
        return np.arange(x.size)
    return _envelope(_bin_starts(x, n_bins, log), np.asarray(values, float))


def decimated(x, values, n_bins: int = N_BINS, *, log: bool = True):
    """``(x, values)`` through the per-bin extremes of :func:`envelope_indices`."""
    x, values = np.asarray(x), np.asarray(values)
    i = envelope_indices(x, values, n_bins, log=log)
    return x[i], values[i]


def joined(x, curves, n_bins: int = N_BINS, *, log: bool = True):
    """The rows of ``curves`` (n, nx) over ``x`` as one NaN-separated polyline (one artist
    instead of n), each row through its bin extremes (:func:`envelope_indices`)."""
    x = np.asarray(x, float)
    curves = np.asarray(curves, float)
    starts = _bin_starts(x, n_bins, log) if x.size > 2 * n_bins else None
    xs, ys = [], []
    for v in curves:
        i = np.arange(x.size) if starts is None else _envelope(starts, v)
        xs += [x[i], [np.nan]]
        ys += [v[i], [np.nan]]
    return np.concatenate(xs), np.concatenate(ys)


def phase_deg(H, freq_hz=None, ref_hz: float | None = None) -> np.ndarray:
    """Phase [deg] of the responses ``H`` (rows over frequency), unwrapped along frequency.

    Each row is shifted by a multiple of 360 deg so that at ``ref_hz`` (the line of
    ``freq_hz`` nearest to it; default the first) it lies in (-180, 180]: curves whose first
    lines differ (a measurement below the band it is good in) then share one branch where they
    agree.
    """
    H = np.asarray(H, complex)
    ph = np.degrees(np.unwrap(np.angle(H), axis=-1))
    if ph.shape[-1] == 0:
        return ph
    i = 0 if ref_hz is None or freq_hz is None else int(np.argmin(np.abs(np.asarray(freq_hz)
                                                                           - ref_hz)))
    at = ph[..., i:i + 1]
    return ph - 360.0 * np.round((at - np.degrees(np.angle(H[..., i:i + 1]))) / 360.0)


def png_bytes(fig, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (in memory, no file touched)."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    return buf.getvalue()


def save_png(fig, path, dpi: int = 110) -> Path:
    """Write the figure as a PNG file, atomically (:func:`rrrvib.io.byproducts.save_figure`)."""
    from .io.byproducts import save_figure

    return save_figure(fig, path, dpi=dpi)


def write_pngs(images, out_dir) -> list[Path]:
    """Write ``(file name, PNG bytes)`` pairs into ``out_dir``, each atomically."""
    from .io.byproducts import write_bytes

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [write_bytes(out_dir / name, png) for name, png in images]
