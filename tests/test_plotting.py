"""The shared figure pieces: layout in inches, the log-frequency grid, decimation, PNG output."""

import numpy as np
import pytest

from rrrvib.plotting import (decimated, envelope_indices, figure, joined, log_grid, png_bytes,
                             save_png)


def _bins(x, n, log):
    edges = (np.geomspace if log else np.linspace)(x[0], x[-1], n + 1)
    edges[-1] = np.nextafter(edges[-1], np.inf)
    return np.digitize(x, edges) - 1


@pytest.mark.parametrize("log", [True, False])
def test_decimation_keeps_every_bins_extremes(log):
    rng = np.random.default_rng(3)
    x = np.geomspace(0.5, 500.0, 20000) if log else np.linspace(0.0, 4.0, 20000)
    v = rng.standard_normal(x.size).cumsum()
    v[12345] = 1e3  # a lone spike
    i = envelope_indices(x, v, n_bins=250, log=log)
    assert i.size <= 2 * 250 + 2 and np.all(np.diff(i) > 0) and i[0] == 0 and i[-1] == x.size - 1
    assert 12345 in i
    b = _bins(x, 250, log)
    for k in np.unique(b):  # brute force: each bin's min and max are among the kept points
        sel = np.flatnonzero(b == k)
        kept = np.intersect1d(sel, i)
        assert v[kept].max() == v[sel].max() and v[kept].min() == v[sel].min()
        assert np.all(np.isin(kept, sel[(v[sel] == v[sel].max()) | (v[sel] == v[sel].min())])
                      | np.isin(kept, [0, x.size - 1]))
    xs, ys = decimated(x, v, n_bins=250, log=log)
    np.testing.assert_array_equal(xs, x[i])
    np.testing.assert_array_equal(ys, v[i])


def test_short_curves_and_joined_rows():
    x = np.linspace(1.0, 2.0, 50)
    np.testing.assert_array_equal(envelope_indices(x, x ** 2, n_bins=100), np.arange(50))
    f = np.geomspace(1.0, 100.0, 5000)
    rows = np.stack([np.sin(f), np.cos(3 * f)])
    xj, yj = joined(f, rows, n_bins=100)
    cut = np.flatnonzero(np.isnan(xj))
    assert cut.size == 2 and np.all(np.isnan(yj[cut]))
    for r, seg in zip(rows, np.split(np.arange(xj.size), cut + 1)[:2]):
        seg = seg[~np.isnan(xj[seg])]
        np.testing.assert_array_equal(yj[seg], r[envelope_indices(f, r, n_bins=100)])


def test_figure_margins_are_inches():
    fig, axs = figure((8.0, 5.0), 2, 3, left=1.0, right=0.5, bottom=0.6, top=0.4, wgap=0.7,
                      hgap=0.2)
    assert axs.shape == (2, 3)
    b00, b01, b12 = (axs[0, 0].get_position(), axs[0, 1].get_position(),
                     axs[1, 2].get_position())
    assert b00.x0 * 8 == pytest.approx(1.0) and (1 - b12.x1) * 8 == pytest.approx(0.5)
    assert b12.y0 * 5 == pytest.approx(0.6) and (1 - b00.y1) * 5 == pytest.approx(0.4)
    assert (b01.x0 - b00.x1) * 8 == pytest.approx(0.7)
    assert (b00.y0 - axs[1, 0].get_position().y1) * 5 == pytest.approx(0.2)
    with pytest.raises(ValueError):
        figure((2.0, 2.0), 1, 2, wgap=1.5)


def test_log_grid_makes_no_minor_ticks_and_plain_labels(tmp_path):
    fig, ax = figure((6.0, 3.0))
    ax.semilogx([0.3, 700.0], [0.0, 1.0])
    ax.set_xlim(0.3, 700.0)
    log_grid(ax)
    png = png_bytes(fig, dpi=50)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert ax.xaxis.get_minor_locator()() == [] and not ax.xaxis.get_minor_ticks(0)
    lo, hi = ax.get_xlim()
    labels = [t.get_text() for t in ax.get_xticklabels() if lo <= t.get_position()[0] <= hi]
    assert labels == ["1", "10", "100"]
    (grid,) = ax.collections  # minor lines at 2..9 per decade inside the limits, one artist
    xs = sorted(seg[0, 0] for seg in grid.get_segments())
    expect = [d * k for d in (0.01, 0.1, 1, 10, 100, 1000) for k in range(2, 10) if lo < d * k < hi]
    np.testing.assert_allclose(xs, expect)
    path = save_png(fig, tmp_path / "g.png", dpi=50)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["g.png"]  # no temporary left behind
