"""Leakage-free nonparametric FRF estimators on the full-record DFT.

Local polynomial method (LPM; Pintelon & Schoukens) and local rational
method (LRM; McKelvey & Guerin). Both work on the DFT of the whole record,
so the frequency resolution is ``fs / N``, and model the leakage (transient)
term explicitly instead of windowing it away: around each line ``k`` the
output DFT over ``2R + 1`` neighbouring lines is fitted by a low-order local
model of the FRF times the input DFT plus a smooth transient.
"""

from __future__ import annotations

import numpy as np

from .records import band_lines

__all__ = ["frf_lpm", "frf_lrm"]


def _prepare(u, y, fs, bandwidth, order, f_min_hz, f_max_hz, n_extra):
    u = np.asarray(u, dtype=float)
    if u.ndim != 1:
        raise ValueError(f"u must be a single input signal of shape (n,), got {u.shape}")
    y = np.asarray(y, dtype=float)
    if y.ndim not in (1, 2) or y.shape[0] != u.shape[0]:
        raise ValueError(
            f"y must have shape (n,) or (n, p) with n = {u.shape[0]} like u, got {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("u and y must be finite")
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs must be a positive sampling rate in Hz, got {fs!r}")
    if int(order) != order or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    if int(bandwidth) != bandwidth or bandwidth < 1:
        raise ValueError(f"bandwidth R must be a positive integer, got {bandwidth!r}")
    order, R = int(order), int(bandwidth)
    n_par = 2 * (order + 1) + n_extra
    n_lines = 2 * R + 1
    if n_lines <= n_par:
        raise ValueError(
            f"bandwidth R={R} gives {n_lines} lines, not more than the {n_par} local "
            f"parameters of order {order}; use R >= {n_par // 2}")
    n = u.shape[0]
    if n < 4 * n_lines:
        raise ValueError(f"record of {n} samples is too short for R={R}")
    squeeze = y.ndim == 1
    y2 = y[:, None] if squeeze else y
    scale = np.sqrt(np.mean(u * u)) * np.sqrt(n)
    if scale == 0:
        raise ValueError("u is identically zero: no excitation")
    U = np.fft.rfft(u) / scale
    Y = np.fft.rfft(y2, axis=0) / scale
    nyq = U.size - 1
    k, df = band_lines(n, fs, f_min_hz, f_max_hz)
    centre = np.clip(k, R, nyq - R)
    idx = centre[:, None] + np.arange(-R, R + 1)[None, :]
    return k, df, U, Y, idx, centre, R, order, squeeze, n_par


def _columns(order, rational):
    """Regressor columns as (signal, power of r): signal 0 = U, 1 = one, 2 = -Y."""
    cols = [(0, a) for a in range(order + 1)] + [(1, a) for a in range(order + 1)]
    if rational:
        cols += [(2, a) for a in range(1, order + 1)]
    return cols


def _interior_fits_lpm(lo, hi, R, order, U, Y):
    """Local polynomial fits for lines ``lo .. hi`` of every output column of ``Y`` at once.

    Without the rational terms the normal matrix depends on the input only, so its
    factorisation is shared by all outputs (and the noise column ``(G^-1)_00``); each output
    adds one right-hand side. The transient polynomials ``r^0 .. r^order`` are eliminated by
    the projector ``I - Q Q^T`` (``Q`` an orthonormal basis on the window); the loop over
    lines is compiled (:func:`rrrvib.signal.lpm_kernel.lpm_lines`), or vectorised in numpy
    for a short record (:mod:`rrrvib.signal.lpm_numpy`: faster than loading the kernel).
    """
    from . import lpm_numpy

    if (hi - lo + 1) * Y.shape[1] <= lpm_numpy.MAX_LINE_OUTPUTS:
        lpm_lines = lpm_numpy.lpm_lines
    else:
        from .lpm_kernel import lpm_lines

    nlines = 2 * R + 1
    r = np.arange(-R, R + 1) / float(R)
    q, _ = np.linalg.qr(r[:, None] ** np.arange(order + 1)[None, :])
    H, rss, inv00 = lpm_lines(np.ascontiguousarray(U, complex),
                              np.ascontiguousarray(Y, complex), int(lo), int(hi), int(R),
                              int(order), np.ascontiguousarray(q))
    sigma2 = rss / (nlines - 2 * (order + 1))
    return H, sigma2, np.broadcast_to(inv00[:, None], (inv00.size, Y.shape[1]))


def _interior_fits_qr(lo, hi, R, order, U, y):
    """Local rational fits for centred windows, solved by batched QR.

    The local rational regressor is nearly rank deficient at high
    signal-to-noise ratio (``Y r^s`` is close to the span of ``U r^a`` when
    the FRF is smooth over the window), so its normal equations would square
    an already large condition number; a QR factorisation of the projected
    columns keeps full precision.
    """
    nlines = 2 * R + 1
    r = np.arange(-R, R + 1) / float(R)
    vand = r[:, None] ** np.arange(order + 1)[None, :]
    q, _ = np.linalg.qr(vand)
    proj = np.eye(nlines) - q @ q.T
    win = np.arange(lo, hi + 1)[:, None] + np.arange(-R, R + 1)[None, :]
    uw, yw = U[win], y[win]
    cols = [uw * r ** a for a in range(order + 1)] + [-yw * r ** s for s in range(1, order + 1)]
    X = np.stack([c @ proj for c in cols], axis=2)  # proj is symmetric
    yt = yw @ proj
    n = X.shape[2]
    cn = np.sqrt(np.sum(X.real ** 2 + X.imag ** 2, axis=1))
    cn[cn == 0] = 1.0
    Qx, Rx = np.linalg.qr(X / cn[:, None, :])
    qty = np.einsum("blm,bl->bm", Qx.conj(), yt)
    eye = np.broadcast_to(np.eye(n, dtype=complex), Rx.shape)
    rinv = np.linalg.solve(Rx, eye)
    theta = np.einsum("bij,bj->bi", rinv, qty) / cn
    inv00 = np.sum(np.abs(rinv[:, 0, :]) ** 2, axis=1) / cn[:, 0] ** 2
    resid = yt - np.einsum("blm,bm->bl", X, theta)
    d = 1.0 + sum(np.outer(theta[:, order + s], r ** s) for s in range(1, order + 1))
    e = resid / d
    sigma2 = np.sum(e.real ** 2 + e.imag ** 2, axis=1) / (nlines - n - order - 1)
    return theta[:, 0], sigma2, inv00


def _edge_fit(kk, centre, R, order, U, y, rational):
    """Direct least squares for one line whose window is shifted inward."""
    cols = _columns(order, rational)
    lines = centre + np.arange(-R, R + 1)
    r = (lines - kk) / float(R)
    sig = (U[lines], np.ones(lines.size, dtype=complex), -y[lines])
    K = np.stack([sig[c] * r ** a for c, a in cols], axis=1)
    yw = y[lines]
    theta, *_ = np.linalg.lstsq(K, yw, rcond=None)
    e = yw - K @ theta
    if rational:
        e = e / (1.0 + sum(theta[2 * (order + 1) + s - 1] * r ** s for s in range(1, order + 1)))
    sigma2 = np.sum(np.abs(e) ** 2) / (lines.size - len(cols))
    inv00 = np.linalg.inv(K.conj().T @ K)[0, 0].real
    return theta[0], sigma2, inv00


def _local_fits(k, centre, idx, R, order, U, Y, rational):
    """H, noise variance and [(K^H K)^-1]_00 for every line and output (B, p)."""
    nb = k.size
    p = Y.shape[1]
    H = np.empty((nb, p), dtype=complex)
    sigma2 = np.empty((nb, p))
    inv00 = np.empty((nb, p))
    inner = np.flatnonzero(centre == k)  # a contiguous run: windows shift only at the edges
    if inner.size and not rational:
        lo, hi = k[inner[0]], k[inner[-1]]
        run = slice(inner[0], inner[-1] + 1)
        H[run], sigma2[run], inv00[run] = _interior_fits_lpm(lo, hi, R, order, U, Y)
    for j in range(p):
        if inner.size and rational:
            lo, hi = k[inner[0]], k[inner[-1]]
            H[inner, j], sigma2[inner, j], inv00[inner, j] = _interior_fits_qr(
                lo, hi, R, order, U, Y[:, j])
        for i in np.flatnonzero(centre != k):
            H[i, j], sigma2[i, j], inv00[i, j] = _edge_fit(
                k[i], centre[i], R, order, U, Y[:, j], rational)
    return H, sigma2, inv00


def _finish(k, df, U, idx, H, sigma2, inv00, squeeze):
    var = sigma2 * inv00
    suu = np.mean((U.real ** 2 + U.imag ** 2)[idx], axis=1)
    sig_pow = np.abs(H) ** 2 * suu[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = sig_pow / (sig_pow + sigma2)
    f = k * df
    if squeeze:
        return f, H[:, 0], coh[:, 0], var[:, 0]
    return f, H, coh, var


def frf_lpm(u, y, fs, *, bandwidth: int = 6, order: int = 2,
            f_min_hz: float | None = None, f_max_hz: float | None = None):
    """FRF by the local polynomial method on the full-record DFT.

    Parameters
    ----------
    u : array_like, shape (n,)
        Excitation (injected force, N).
    y : array_like, shape (n,) or (n, p)
        Response(s) (accelerations, m/s^2).
    fs : float
        Sampling rate in Hz.
    bandwidth : int, optional
        ``R``: lines on each side of the estimated line (local window of
        ``2R + 1`` lines). Default 6.
    order : int, optional
        Degree of the local polynomials of the FRF and of the transient.
        Default 2 (needs ``2R + 1 > 2 (order + 1)``).
    f_min_hz, f_max_hz : float, optional
        Frequency range returned (default: first non-DC line to Nyquist).

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies ``k fs / n`` in Hz.
    H : ndarray, shape (nf,) or (nf, p)
        FRF estimate.
    coh : ndarray
        Coherence-like signal-to-total ratio
        ``|H|^2 Suu / (|H|^2 Suu + sigma_v^2)`` per line, with ``Suu`` the
        mean ``|U|^2`` over the local window and ``sigma_v^2`` the local
        noise variance estimated from the residual.
    var : ndarray
        Variance ``E|H_hat - H|^2`` of the estimate (same units as
        ``|H|^2``), ``sigma_v^2 [(K^H K)^-1]_00``.

    Notes
    -----
    Around line ``k`` with offsets ``r = -R .. R``,
    ``Y(k+r) = sum_s g_s r^s U(k+r) + sum_s t_s r^s + V(k+r)`` is solved in
    least squares; ``H(k) = g_0``. The polynomial ``T`` absorbs the leakage
    (transient) term, which a rectangular full-record DFT otherwise spreads
    into the estimate, so no window is needed and the resolution is the full
    ``fs / n``. The noise variance is ``||e||^2 / (2R + 1 - n_theta)``.
    Windows are shifted inward at the band edges.

    R. Pintelon, J. Schoukens, G. Vandersteen, K. Barbe, "Estimation of
    nonparametric noise and FRF models for multivariable systems",
    Mech. Syst. Signal Process. 24(3):573-595, 2010; Pintelon & Schoukens,
    *System Identification: A Frequency Domain Approach*, 2nd ed., ch. 7.
    """
    k, df, U, Y, idx, centre, R, order, squeeze, _ = _prepare(
        u, y, fs, bandwidth, order, f_min_hz, f_max_hz, 0)
    H, sigma2, inv00 = _local_fits(k, centre, idx, R, order, U, Y, rational=False)
    return _finish(k, df, U, idx, H, sigma2, inv00, squeeze)


def frf_lrm(u, y, fs, *, bandwidth: int = 6, order: int = 2,
            f_min_hz: float | None = None, f_max_hz: float | None = None):
    """FRF by the local rational method on the full-record DFT.

    Same arguments and returns as :func:`frf_lpm`; the local model is
    rational, ``Y = (N(r) U + M(r)) / D(r) + V`` with ``N``, ``M`` of degree
    ``order`` and ``D = 1 + sum_{s>=1} d_s r^s`` of degree ``order``.

    Notes
    -----
    The model is linearised as ``D Y = N U + M`` and solved in least squares
    per line (McKelvey & Guerin); ``H(k) = N(0) / D(0) = n_0``. A local
    rational model follows a lightly damped resonance over a wider window
    than a polynomial of the same number of parameters, so it keeps less bias
    at the peak for a given ``R``; its linearisation adds a small noise bias
    at low signal-to-noise ratio. The residual of the linearised equation is
    divided by ``D(r)`` before estimating the noise variance. The returned
    variance uses the linearised regressor and is conservative (about twice
    the actual mean squared error in tests at 20 dB SNR).

    T. McKelvey and G. Guerin, "Non-parametric frequency response estimation
    using a local rational model", Proc. 16th IFAC Symposium on System
    Identification (SYSID), Brussels, 2012, pp. 49-54.
    """
    k, df, U, Y, idx, centre, R, order, squeeze, _ = _prepare(
        u, y, fs, bandwidth, order, f_min_hz, f_max_hz, order)
    H, sigma2, inv00 = _local_fits(k, centre, idx, R, order, U, Y, rational=True)
    return _finish(k, df, U, idx, H, sigma2, inv00, squeeze)
