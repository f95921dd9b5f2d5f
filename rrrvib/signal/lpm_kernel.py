"""Compiled inner loop of the local polynomial method (one small least squares per line).

For line ``k`` and window offsets ``r = -R .. R`` (scaled to ``[-1, 1]``) the local model
``Y(k+r) = sum_a g_a r^a U(k+r) + T(r) + V(k+r)`` with a transient polynomial ``T`` of the same
degree is solved by eliminating ``T`` with the projector ``P = I - Q Q^T`` (``Q`` an orthonormal
basis of ``r^0 .. r^order`` on the window) and Cholesky on the ``(order+1)``-square normal
equations, shared by all output columns.

The projector is not applied to the data: with ``X_a = diag(r^a) U`` the normal equations are
``X_a^H P X_c = sum_j r_j^(a+c) |U_j|^2 - (Q^T X_a)^H (Q^T X_c)`` and
``X_a^H P Y = sum_j r_j^a conj(U_j) Y_j - (Q^T X_a)^H (Q^T Y)``, and the projected output
energy is ``||Y||^2 - ||Q^T Y||^2``: weighted window sums of per-line data, each a short
correlation along the lines (vectorised), then a small solve per line. Where the residual is
below ~1e-9 of the window's output energy (a transient or model response far above the noise),
those differences have cancelled and the line's residual is computed from the data directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True, nogil=True)
def lpm_lines(U, Y, lo, hi, R, order, Q):
    """``H``, residual sum of squares and ``[(K^H K)^-1]_00`` for lines ``lo .. hi``.

    Parameters
    ----------
    U : complex (nf,)
        Input DFT.
    Y : complex (nf, p)
        Output DFTs.
    lo, hi : int
        First and last line; windows ``k - R .. k + R`` must lie inside ``U``.
    R, order : int
    Q : float (2R+1, order+1)
        Orthonormal basis of the transient polynomials on the window.

    Returns
    -------
    H : complex (nb, p), rss : float (nb, p), inv00 : float (nb,)
    """
    L = 2 * R + 1
    n = order + 1
    nq = Q.shape[1]
    p = Y.shape[1]
    nb = hi - lo + 1
    o = 2 * n - 1
    # weights of tap j: W[j] = (r_j^0 .. r_j^(2 order), Q[j, m] r_j^a for m, a)
    W = np.empty((L, o + nq * n))
    for j in range(L):
        r = (j - R) / R
        v = 1.0
        for a in range(o):
            W[j, a] = v
            v *= r
        for m in range(nq):
            for a in range(n):
                W[j, o + m * n + a] = Q[j, m] * W[j, a]
    # per-line data over the windows' span: |U|^2, U, Y, conj(U) Y, |Y|^2 (real, imaginary)
    s0 = lo - R
    ns = nb + L - 1
    seq = np.empty((3 + 5 * p, ns))
    for i in prange(ns):
        u = U[s0 + i]
        seq[0, i] = u.real * u.real + u.imag * u.imag
        seq[1, i] = u.real
        seq[2, i] = u.imag
        for c in range(p):
            y = Y[s0 + i, c]
            seq[3 + c, i] = y.real
            seq[3 + p + c, i] = y.imag
            seq[3 + 2 * p + c, i] = u.real * y.real + u.imag * y.imag
            seq[3 + 3 * p + c, i] = u.real * y.imag - u.imag * y.real
            seq[3 + 4 * p + c, i] = y.real * y.real + y.imag * y.imag
    # the window sums: (weight column, data row) of every accumulated quantity, see _solve
    n_sum = o + 2 * nq * n + 2 * nq * p + 2 * n * p + p
    wcol = np.empty(n_sum, np.int64)
    srow = np.empty(n_sum, np.int64)
    t = 0
    for m in range(o):                      # Su_m = sum r^m |U|^2
        wcol[t], srow[t] = m, 0
        t += 1
    for part in range(2):                   # A_ma = sum Q_m r^a U (real, imaginary)
        for m in range(nq):
            for a in range(n):
                wcol[t], srow[t] = o + m * n + a, 1 + part
                t += 1
    for part in range(2):                   # Qy_mc = sum Q_m Y_c
        for m in range(nq):
            for c in range(p):
                wcol[t], srow[t] = o + m * n, 3 + part * p + c
                t += 1
    for part in range(2):                   # C_ac = sum r^a conj(U) Y_c
        for a in range(n):
            for c in range(p):
                wcol[t], srow[t] = a, 3 + (2 + part) * p + c
                t += 1
    for c in range(p):                      # yy_c = sum |Y_c|^2
        wcol[t], srow[t] = 0, 3 + 4 * p + c
        t += 1
    Wq = np.empty((n_sum, L))
    for q in range(n_sum):
        for j in range(L):
            Wq[q, j] = W[j, wcol[q]]
    H = np.empty((nb, p), np.complex128)
    rss = np.empty((nb, p))
    inv00 = np.empty(nb)
    # chunks of lines: their window sums stay in cache for the solves; every line and sum is
    # computed in a fixed order, so the result is bitwise the same on any thread count
    chunk = 256
    n_chunks = (nb + chunk - 1) // chunk
    for c in prange(n_chunks):
        i0 = c * chunk
        i1 = min(nb, i0 + chunk)
        S = np.zeros((n_sum, i1 - i0))
        for q in range(n_sum):
            _correlate(S[q], seq[srow[q], i0:i1 + L - 1], Wq[q])
        _solve(S, i0, n, nq, p, H, rss, inv00, U, Y, lo, R, W, Q)
    return H, rss, inv00


@njit(cache=True)
def _correlate(out, data, w):
    """``out[i] += sum_j w[j] data[i + j]``, taps in ascending order."""
    for j in range(w.size):
        wj = w[j]
        d = data[j:j + out.size]
        for i in range(out.size):
            out[i] += wj * d[i]


@njit(cache=True, inline="always")
def _less_conj_dot(S, i, sr, si, xr, xi, sx, yr, yi, sy, nq):
    """``(sr + j si) - sum_m conj(x_m) y_m`` with ``x_m = S[xr + m sx, i] + j S[xi + m sx, i]``
    and ``y_m`` likewise (window sums of line ``i``)."""
    for m in range(nq):
        ar, ai = S[xr + m * sx, i], S[xi + m * sx, i]
        cr, ci = S[yr + m * sy, i], S[yi + m * sy, i]
        sr -= ar * cr + ai * ci
        si -= ar * ci - ai * cr
    return complex(sr, si)


#: below this fraction of the window's output energy the residual from sums is recomputed
#: directly (double precision leaves ~1e-16 of the energy; 1e-9 keeps ~7 digits of the residual)
_CANCEL = 1e-9


@njit(cache=True)
def _direct_rss(U, Y, k0, c, x, scale, W, Q):
    """``||(I - Q Q^T) (Y - sum_a theta_a r^a U)||^2`` over the window starting at line ``k0``
    for output ``c``, with ``theta_a = scale[a] x[a, c]``."""
    L, nq = Q.shape
    n = x.shape[0]
    e = np.empty(L, np.complex128)
    for j in range(L):
        m = 0j
        for a in range(n):
            m += scale[a] * x[a, c] * W[j, a]
        e[j] = Y[k0 + j, c] - m * U[k0 + j]
    for m in range(nq):
        s = 0j
        for j in range(L):
            s += Q[j, m] * e[j]
        for j in range(L):
            e[j] -= Q[j, m] * s
    out = 0.0
    for j in range(L):
        out += e[j].real * e[j].real + e[j].imag * e[j].imag
    return out


@njit(cache=True)
def _solve(S, i0, n, nq, p, H, rss, inv00, U, Y, lo, R, W, Q):
    """The local fits of lines ``i0 + i`` from their window sums ``S[:, i]``."""
    o = 2 * n - 1
    iar = o
    iai = iar + nq * n
    iqr = iai + nq * n
    iqi = iqr + nq * p
    icr = iqi + nq * p
    ici = icr + n * p
    iyy = ici + n * p
    G = np.empty((n, n), np.complex128)
    Lc = np.empty((n, n), np.complex128)
    b = np.empty((n, p + 1), np.complex128)
    z = np.empty((n, p + 1), np.complex128)
    x = np.empty((n, p + 1), np.complex128)
    scale = np.empty(n)
    rd = np.empty(n)
    for i in range(S.shape[1]):
        # normal equations G theta = b, one right-hand side per output and e_0 for inv00
        for a in range(n):
            for c in range(n):  # Su_(a+c) - sum_m conj(A_ma) A_mc
                G[a, c] = _less_conj_dot(S, i, S[a + c, i], 0.0, iar + a, iai + a, n,
                                         iar + c, iai + c, n, nq)
            for c in range(p):  # C_ac - sum_m conj(A_ma) Qy_mc
                b[a, c] = _less_conj_dot(S, i, S[icr + a * p + c, i], S[ici + a * p + c, i],
                                         iar + a, iai + a, n, iqr + c, iqi + c, p, nq)
            b[a, p] = 1.0 if a == 0 else 0.0
        # equilibrated Cholesky G = D Lc Lc^H D, D = diag(1 / scale); reciprocals, no divisions
        for a in range(n):
            scale[a] = 1.0 / np.sqrt(max(G[a, a].real, 1e-300))
        for a in range(n):
            for c in range(n):
                G[a, c] *= scale[a] * scale[c]
            for c in range(p + 1):
                b[a, c] *= scale[a]
        for jj in range(n):
            s = G[jj, jj].real
            for kk in range(jj):
                s -= Lc[jj, kk].real ** 2 + Lc[jj, kk].imag ** 2
            dj = np.sqrt(max(s, 1e-300))
            Lc[jj, jj] = dj
            rd[jj] = 1.0 / dj
            for ii in range(jj + 1, n):
                t = G[ii, jj]
                for kk in range(jj):
                    t -= Lc[ii, kk] * np.conj(Lc[jj, kk])
                Lc[ii, jj] = t * rd[jj]
        for c in range(p + 1):
            for ii in range(n):
                t = b[ii, c]
                for kk in range(ii):
                    t -= Lc[ii, kk] * z[kk, c]
                z[ii, c] = t * rd[ii]
            for ii in range(n - 1, -1, -1):
                t = z[ii, c]
                for kk in range(ii + 1, n):
                    t -= np.conj(Lc[kk, ii]) * x[kk, c]
                x[ii, c] = t * rd[ii]
        inv00[i0 + i] = x[0, p].real * scale[0]
        for c in range(p):
            H[i0 + i, c] = x[0, c] * scale[0]
            fit = 0.0
            for a in range(n):  # theta^H b = x^H b_s (the scales cancel)
                fit += (np.conj(x[a, c]) * b[a, c]).real
            yy_raw = S[iyy + c, i]
            yy = yy_raw
            for m in range(nq):
                yy -= S[iqr + m * p + c, i] ** 2 + S[iqi + m * p + c, i] ** 2
            r_ss = yy - fit
            if r_ss <= _CANCEL * yy_raw:
                # the differences of window sums lost the residual (a transient or a model
                # far above the noise): the residual of this line directly
                r_ss = _direct_rss(U, Y, lo + i0 + i - R, c, x, scale, W, Q)
            rss[i0 + i, c] = max(r_ss, 0.0)
