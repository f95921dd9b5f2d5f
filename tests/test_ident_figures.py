"""Identify figures: drawn in memory (no file touched), then written as PNGs of the set size."""

import struct

import control
import numpy as np
from scipy.signal import butter

from rrrvib.ident.plots import _joined, render_identify_figures, write_identify_figures


def _result():
    f = np.linspace(2.0, 400.0, 6000)
    s = 2j * np.pi * f
    models = [control.tf([1.0, 0.0, 0.0], [1.0, 2 * 0.02 * w, w * w])
              for w in 2 * np.pi * np.array([27.0, 29.0])]
    H = np.zeros((2, 1, 3, f.size), complex)
    for c, m in enumerate(models):
        H[c, 0] = np.polyval(m.num[0][0], s) / np.polyval(m.den[0][0], s)
    return {"filter": {"fs_hz": 1000.0, "sos": butter(4, [10.0, 60.0], "band", fs=1000.0,
                                                        output="sos")},
            "freq_hz": f, "H": H, "coherence": np.full(H.shape, 0.95), "axes": ["y"],
            "y": {"models": models, "G_nom": models[0]}}


def _png_size(png: bytes):
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR"
    return struct.unpack(">II", png[16:24])


def test_rendered_in_memory_then_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    images = render_identify_figures(_result())
    assert list(tmp_path.iterdir()) == []
    names = [n for n, _ in images]
    assert names == ["fig08_filter.png", "fig09_frf_y.png", "coherence_y.png"]
    sizes = [_png_size(png) for _, png in images]
    assert sizes == [(770, 550), (770, 660), (770, 385)]  # figsize x 110 dpi
    paths = write_identify_figures(_result(), tmp_path / "figures")
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(names)
    assert [_png_size(p.read_bytes()) for p in paths] == sizes


def test_joined_curves_are_nan_separated_and_keep_peaks():
    f = np.linspace(1.0, 400.0, 20000)
    curves = np.stack([np.sin(f), np.cos(f)])
    curves[1, 12345] = 9.0
    x, y = _joined(f, curves, n_bins=200)
    breaks = np.flatnonzero(np.isnan(x))
    assert breaks.size == 2 and np.all(np.isnan(y[breaks])) and breaks[-1] == x.size - 1
    first, second = y[:breaks[0]], y[breaks[0] + 1:breaks[1]]
    assert second.max() == 9.0 and first.max() == curves[0].max()
    assert x.size < 0.1 * curves.size
