"""Compiled kernel of the Schur complement of the ``pair`` terms of :mod:`rrrvib.synth.sdp`.

For ``F_i = s_i (p q^T + q p^T)`` with ``p = P[:, r_i]``, ``q = Q[:, c_i]`` (and, for a
symmetric matrix variable, a second pair ``r2_i, c2_i`` of the same variable) the HKM Schur
complement ``tr(F_i S^-1 F_j Z)`` is, with ``A = [P Q]^T S^-1 [P Q]`` and
``B = [P Q]^T Z [P Q]`` in the blocks ``pp, pq, qq``, a sum over the pairs of ``i`` and ``j``
of::

    s_i s_j (Aqp[c_i, r_j] Bpq[r_i, c_j] + Aqq[c_i, c_j] Bpp[r_i, r_j]
             + App[r_i, r_j] Bqq[c_i, c_j] + Apq[r_i, c_j] Bqp[c_i, r_j])

which is symmetric in ``i, j``; the kernel evaluates each entry of the lower triangle once, in
a fixed order (the result does not depend on the number of threads).
"""

from __future__ import annotations

from numba import njit

__all__ = ["pair_schur_add"]


@njit(cache=True, inline="always")
def _term(App, Apq, Aqq, Bpp, Bpq, Bqq, ri, ci, rj, cj):  # pragma: no cover - compiled
    return (Apq[rj, ci] * Bpq[ri, cj] + Aqq[ci, cj] * Bpp[ri, rj]
            + App[ri, rj] * Bqq[ci, cj] + Apq[ri, cj] * Bpq[rj, ci])


@njit(cache=True)
def pair_schur_add(App, Apq, Aqq, Bpp, Bpq, Bqq, r, c, r2, c2, twin, s, idx, M):  # pragma: no cover
    """``M[idx_i, idx_j] += tr(F_i S^-1 F_j Z)``, in the lower triangle of ``M`` only."""
    m = r.size
    for i in range(m):
        ri, ci, si, gi = r[i], c[i], s[i], idx[i]
        for j in range(i + 1):
            rj, cj = r[j], c[j]
            v = _term(App, Apq, Aqq, Bpp, Bpq, Bqq, ri, ci, rj, cj)
            if twin:
                r2i, c2i, r2j, c2j = r2[i], c2[i], r2[j], c2[j]
                v += (_term(App, Apq, Aqq, Bpp, Bpq, Bqq, ri, ci, r2j, c2j)
                      + _term(App, Apq, Aqq, Bpp, Bpq, Bqq, r2i, c2i, rj, cj)
                      + _term(App, Apq, Aqq, Bpp, Bpq, Bqq, r2i, c2i, r2j, c2j))
            v *= si * s[j]
            gj = idx[j]
            if gi >= gj:
                M[gi, gj] += v
            else:
                M[gj, gi] += v
