"""The local polynomial method's line fits in numpy, vectorised over the lines.

The same computation as the compiled kernel :func:`rrrvib.signal.lpm_kernel.lpm_lines` (window
sums of per-line data, the transient eliminated through ``Q``, an equilibrated Cholesky solve
of the ``(order+1)``-square normal equations per line, the residual recomputed from the data
where the sums cancel), written with whole-array operations instead of a loop over lines. It
agrees with the kernel to rounding (about 1e-15 relative on ``H``; tests/test_lpm.py asserts
1e-12) and, using no BLAS, is bitwise the same on any thread count. A record of a few thousand
lines takes milliseconds here, less than loading numba and the kernel's cache (0.5-1 s), so
:func:`rrrvib.signal.local_models.frf_lpm` uses it below :data:`MAX_LINE_OUTPUTS`.
"""

from __future__ import annotations

import numpy as np

#: largest ``lines x outputs`` of one call solved here (larger ones go to the compiled kernel)
MAX_LINE_OUTPUTS = 32768

#: below this fraction of the window's output energy the residual from sums is recomputed
#: directly (as in the compiled kernel)
_CANCEL = 1e-9


def _window_weights(R: int, order: int, Q: np.ndarray) -> np.ndarray:
    """``W`` (2R+1, 2 order + 1 + nq (order+1)): ``r_j^0 .. r_j^(2 order)``, then
    ``Q[j, m] r_j^a`` for ``m``, ``a``."""
    L, n = 2 * R + 1, order + 1
    r = (np.arange(L) - R) / R
    powers = np.empty((L, 2 * n - 1))
    v = np.ones(L)
    for a in range(2 * n - 1):
        powers[:, a] = v
        v = v * r
    return np.hstack((powers, (Q[:, :, None] * powers[:, None, :n]).reshape(L, -1)))


def _sum_plan(n: int, nq: int, p: int):
    """``(weight column, data row)`` of every window sum, in the order of the blocks
    ``Su_m, A_ma (re, im), Qy_mc (re, im), C_ac (re, im), yy_c``."""
    o = 2 * n - 1
    plan = [(m, 0) for m in range(o)]
    plan += [(o + m * n + a, 1 + part) for part in range(2) for m in range(nq) for a in range(n)]
    plan += [(o + m * n, 3 + part * p + c) for part in range(2) for m in range(nq)
             for c in range(p)]
    plan += [(a, 3 + (2 + part) * p + c) for part in range(2) for a in range(n)
             for c in range(p)]
    plan += [(0, 3 + 4 * p + c) for c in range(p)]
    wcol, srow = zip(*plan)
    return list(wcol), list(srow)


def _less_conj_dot(sr, si, x_re, x_im, y_re, y_im):
    """``(sr + j si) - sum_m conj(x_m) y_m`` for rows ``x_re[m] + j x_im[m]`` and likewise
    ``y``, one value per line."""
    for ar, ai, cr, ci in zip(x_re, x_im, y_re, y_im):
        sr = sr - (ar * cr + ai * ci)
        si = si - (ar * ci - ai * cr)
    return sr + 1j * si


def lpm_lines(U, Y, lo, hi, R, order, Q):
    """``H``, residual sum of squares and ``[(K^H K)^-1]_00`` for lines ``lo .. hi``.

    Parameters and returns as :func:`rrrvib.signal.lpm_kernel.lpm_lines`: ``U`` complex
    (nf,), ``Y`` complex (nf, p), windows ``k - R .. k + R`` inside ``U``, ``Q`` (2R+1,
    order+1) an orthonormal basis of the transient polynomials; returns ``H`` complex (nb, p),
    ``rss`` (nb, p), ``inv00`` (nb,).
    """
    n, nq, p = order + 1, Q.shape[1], Y.shape[1]
    nb, o = hi - lo + 1, 2 * order + 1
    W = _window_weights(R, order, Q)
    span = slice(lo - R, hi + R + 1)
    u, y = U[span], Y[span].T
    ur, ui, yr, yi = u.real, u.imag, y.real, y.imag
    # per-line data: |U|^2, U, Y, conj(U) Y, |Y|^2 (real, imaginary); their window sums S
    seq = np.vstack((ur * ur + ui * ui, ur, ui, yr, yi, ur * yr + ui * yi, ur * yi - ui * yr,
                     yr * yr + yi * yi))
    wcol, srow = _sum_plan(n, nq, p)
    S = np.empty((len(wcol), nb))
    for q, (w, row) in enumerate(zip(wcol, srow)):
        S[q] = np.convolve(seq[row], W[::-1, w], "valid")
    iar = o
    iai = iar + nq * n
    iqr = iai + nq * n
    iqi = iqr + nq * p
    icr = iqi + nq * p
    ici = icr + n * p
    iyy = ici + n * p

    def a_rows(a):  # A_ma over m, real and imaginary
        return S[iar + a:iai:n], S[iai + a:iqr:n]

    def qy_rows(c):  # Qy_mc over m
        return S[iqr + c:iqi:p], S[iqi + c:icr:p]

    # normal equations G theta = b: one right-hand side per output and e_0 for inv00
    G = np.empty((n, n, nb), complex)
    b = np.zeros((n, p + 1, nb), complex)
    for a in range(n):
        for c in range(n):
            G[a, c] = _less_conj_dot(S[a + c], 0.0, *a_rows(a), *a_rows(c))
        for c in range(p):
            b[a, c] = _less_conj_dot(S[icr + a * p + c], S[ici + a * p + c], *a_rows(a),
                                     *qy_rows(c))
    b[0, p] = 1.0
    # equilibrated Cholesky G = D Lc Lc^H D, D = diag(1 / scale)
    scale = 1.0 / np.sqrt(np.maximum(G[np.arange(n), np.arange(n)].real, 1e-300))
    G *= scale[:, None] * scale[None, :]
    b *= scale[:, None]
    Lc = np.zeros((n, n, nb), complex)
    rd = np.empty((n, nb))
    for j in range(n):
        s = G[j, j].real - sum(Lc[j, k].real ** 2 + Lc[j, k].imag ** 2 for k in range(j))
        Lc[j, j] = np.sqrt(np.maximum(s, 1e-300))
        rd[j] = 1.0 / Lc[j, j].real
        for i in range(j + 1, n):
            Lc[i, j] = (G[i, j] - sum(Lc[i, k] * np.conj(Lc[j, k]) for k in range(j))) * rd[j]
    z = np.empty_like(b)
    x = np.empty_like(b)
    for i in range(n):
        z[i] = (b[i] - sum(Lc[i, k] * z[k] for k in range(i))) * rd[i]
    for i in range(n - 1, -1, -1):
        x[i] = (z[i] - sum(np.conj(Lc[k, i]) * x[k] for k in range(i + 1, n))) * rd[i]
    H = (x[0, :p] * scale[0]).T
    inv00 = x[0, p].real * scale[0]
    # residual: projected output energy less the fit, theta^H b = x^H b_s (the scales cancel)
    fit = np.sum((np.conj(x[:, :p]) * b[:, :p]).real, axis=0)
    yy_raw = S[iyy:iyy + p]
    yy = yy_raw - sum(S[iqr + m * p:iqr + (m + 1) * p] ** 2 + S[iqi + m * p:iqi + (m + 1) * p] ** 2
                      for m in range(nq))
    rss = yy - fit
    cs, ii = np.nonzero(rss <= _CANCEL * yy_raw)
    if cs.size:  # the differences of window sums lost the residual: from the data directly
        rss[cs, ii] = _direct_rss(U, Y, lo + ii - R, cs, scale[:, ii] * x[:, cs, ii], W, Q)
    return np.ascontiguousarray(H), np.ascontiguousarray(np.maximum(rss, 0.0).T), inv00


def _direct_rss(U, Y, k0, c, theta, W, Q):
    """``||(I - Q Q^T) (Y_c - sum_a theta_a r^a U)||^2`` over the windows starting at lines
    ``k0`` (one per entry of ``c``, the output; ``theta`` (order+1, len(c)))."""
    L = Q.shape[0]
    win = k0[:, None] + np.arange(L)[None, :]
    model = sum(theta[a][:, None] * W[None, :, a] for a in range(theta.shape[0]))
    e = Y[win, c[:, None]] - model * U[win]
    for k in range(Q.shape[1]):
        e = e - np.sum(e * Q[None, :, k], axis=1)[:, None] * Q[None, :, k]  # no BLAS
    return np.sum(e.real * e.real + e.imag * e.imag, axis=1)
