"""Compiled inner loop of the local polynomial method (one small least squares per line).

For line ``k`` and window offsets ``r = -R .. R`` (scaled to ``[-1, 1]``) the local model
``Y(k+r) = sum_a g_a r^a U(k+r) + T(r) + V(k+r)`` with a transient polynomial ``T`` of the same
degree is solved by eliminating ``T`` with the projector ``P = I - Q Q^T`` (``Q`` an orthonormal
basis of ``r^0 .. r^order`` on the window) and Cholesky on the ``(order+1)``-square normal
equations, shared by all output columns.

The projector is not applied to the data: with ``X_a = diag(r^a) U`` the normal equations are
``X_a^H P X_c = sum_j r_j^(a+c) |U_j|^2 - (Q^T X_a)^H (Q^T X_c)`` and
``X_a^H P Y = sum_j r_j^a conj(U_j) Y_j - (Q^T X_a)^H (Q^T Y)``, and the projected output
energy is ``||Y||^2 - ||Q^T Y||^2``: one pass over the window of weighted sums of the data.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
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
    p = Y.shape[1]
    nb = hi - lo + 1
    H = np.empty((nb, p), np.complex128)
    rss = np.empty((nb, p))
    inv00 = np.empty(nb)
    nq = Q.shape[1]
    # weights of tap j: W[j] = (r_j^0 .. r_j^(2 order), Q[j, m] r_j^a for m, a)
    nw = (2 * n - 1) + nq * n
    W = np.empty((L, nw))
    for j in range(L):
        r = (j - R) / R
        v = 1.0
        for a in range(2 * n - 1):
            W[j, a] = v
            v *= r
        for m in range(nq):
            for a in range(n):
                W[j, 2 * n - 1 + m * n + a] = Q[j, m] * W[j, a]
    Ur = np.ascontiguousarray(U.real)
    Ui = np.ascontiguousarray(U.imag)
    Yr = np.ascontiguousarray(Y.real)
    Yi = np.ascontiguousarray(Y.imag)
    # lines are independent: chunks in parallel give bitwise the same result on any thread count
    n_chunks = min(nb, 64)
    for c in prange(n_chunks):
        _lines(Ur, Ui, Yr, Yi, lo, c * nb // n_chunks, (c + 1) * nb // n_chunks, R, n, nq, Q, W,
               H, rss, inv00)
    return H, rss, inv00


@njit(cache=True)
def _lines(Ur, Ui, Yr, Yi, lo, i_start, i_stop, R, n, nq, Q, W, H, rss, inv00):
    """The local fits of lines ``lo + i`` for ``i`` in ``[i_start, i_stop)`` into H, rss, inv00."""
    L = 2 * R + 1
    p = Yr.shape[1]
    nw = W.shape[1]
    o = 2 * n - 1
    su = np.empty(nw)        # sums of W[j, o:] U_j: Q^T X_a (real, imaginary part)
    sui = np.empty(nw)
    suu = np.empty(o)        # sums of r_j^m |U_j|^2
    cr = np.empty((p, n))    # sums of r_j^a conj(U_j) Y_j
    ci = np.empty((p, n))
    qyr = np.empty((p, nq))  # Q^T Y
    qyi = np.empty((p, nq))
    yy = np.empty(p)
    G = np.empty((n, n), np.complex128)
    Lc = np.empty((n, n), np.complex128)
    b = np.empty((n, p + 1), np.complex128)
    z = np.empty((n, p + 1), np.complex128)
    x = np.empty((n, p + 1), np.complex128)
    scale = np.empty(n)
    rd = np.empty(n)
    for i in range(i_start, i_stop):
        k0 = lo + i - R
        for t in range(nw):
            su[t] = 0.0
            sui[t] = 0.0
        for t in range(o):
            suu[t] = 0.0
        for c in range(p):
            yy[c] = 0.0
            for a in range(n):
                cr[c, a] = 0.0
                ci[c, a] = 0.0
            for m in range(nq):
                qyr[c, m] = 0.0
                qyi[c, m] = 0.0
        for j in range(L):
            ur = Ur[k0 + j]
            ui = Ui[k0 + j]
            uu = ur * ur + ui * ui
            for t in range(o):
                suu[t] += W[j, t] * uu
            for t in range(o, nw):
                su[t] += W[j, t] * ur
                sui[t] += W[j, t] * ui
            for c in range(p):
                yr = Yr[k0 + j, c]
                yi = Yi[k0 + j, c]
                yy[c] += yr * yr + yi * yi
                pr = ur * yr + ui * yi   # conj(U) Y
                pi = ur * yi - ui * yr
                for a in range(n):
                    cr[c, a] += W[j, a] * pr
                    ci[c, a] += W[j, a] * pi
                for m in range(nq):
                    qyr[c, m] += Q[j, m] * yr
                    qyi[c, m] += Q[j, m] * yi
        # normal equations G theta = b, one right-hand side per output and e_0 for inv00
        for a in range(n):
            for c in range(n):
                sr = suu[a + c]
                si = 0.0
                for m in range(nq):
                    ia = o + m * n + a
                    ic = o + m * n + c
                    sr -= su[ia] * su[ic] + sui[ia] * sui[ic]
                    si -= su[ia] * sui[ic] - sui[ia] * su[ic]
                G[a, c] = complex(sr, si)
            for c in range(p):
                sr = cr[c, a]
                si = ci[c, a]
                for m in range(nq):
                    ia = o + m * n + a
                    sr -= su[ia] * qyr[c, m] + sui[ia] * qyi[c, m]
                    si -= su[ia] * qyi[c, m] - sui[ia] * qyr[c, m]
                b[a, c] = complex(sr, si)
            b[a, p] = 1.0 if a == 0 else 0.0
        for c in range(p):
            for m in range(nq):
                yy[c] -= qyr[c, m] * qyr[c, m] + qyi[c, m] * qyi[c, m]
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
        inv00[i] = x[0, p].real * scale[0]
        for c in range(p):
            H[i, c] = x[0, c] * scale[0]
            fit = 0.0
            for a in range(n):  # theta^H b = x^H b_s (the scales cancel)
                fit += (np.conj(x[a, c]) * b[a, c]).real
            rss[i, c] = max(yy[c] - fit, 0.0)
