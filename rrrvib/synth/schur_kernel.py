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

import numpy as np
from numba import njit

__all__ = ["pair_schur_add"]


@njit(cache=True, boundscheck=False)
def pair_schur_add(App, Apq, Aqq, Bpp, Bpq, Bqq, r, c, r2, c2, twin, s, idx, M):  # pragma: no cover
    """``M[idx_i, idx_j] += tr(F_i S^-1 F_j Z)``, in the lower triangle of ``M`` only.

    Row ``i`` of the lower triangle is evaluated for all ``j <= i`` at once, one combination
    of the pairs of ``i`` and ``j`` at a time (``T[a, b]``: pair ``a`` of ``i`` with pair ``b``
    of ``j``), from the rows of the small matrices that pair ``a`` of ``i`` selects; unsigned
    indices keep negative-index tests out of the inner loop. The terms are summed as
    ``T[0, 0] + ((T[0, 1] + T[1, 0]) + T[1, 1])``.
    """
    m = r.size
    ApqT = np.ascontiguousarray(Apq.T)
    BpqT = np.ascontiguousarray(Bpq.T)
    rs = (r.astype(np.uint32), r2.astype(np.uint32))
    cs = (c.astype(np.uint32), c2.astype(np.uint32))
    nterm = 2 if twin else 1
    T = np.empty((2, 2, m))
    for i in range(m):
        for a in range(nterm):
            ri, ci = rs[a][i], cs[a][i]
            aqp, bpq, aqq, bpp = ApqT[ci], Bpq[ri], Aqq[ci], Bpp[ri]
            app, bqq, apq, bqp = App[ri], Bqq[ci], Apq[ri], BpqT[ci]
            for b in range(nterm):
                rb, cb, Tab = rs[b], cs[b], T[a, b]
                for j in range(i + 1):
                    rj, cj = rb[j], cb[j]
                    Tab[j] = (aqp[rj] * bpq[cj] + aqq[cj] * bpp[rj]
                              + app[rj] * bqq[cj] + apq[cj] * bqp[rj])
        si, gi = s[i], idx[i]
        for j in range(i + 1):
            v = T[0, 0, j]
            if twin:
                v += T[0, 1, j] + T[1, 0, j] + T[1, 1, j]
            v *= si * s[j]
            gj = idx[j]
            if gi >= gj:
                M[gi, gj] += v
            else:
                M[gj, gi] += v
