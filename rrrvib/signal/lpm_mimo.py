"""The local polynomial method for several simultaneously driven inputs (multi-input LPM).

Random excitation of ``n_u`` inputs at once (two shakers), over one or several experiments
with the same inputs and outputs: per DFT line ``k`` of the full records and every output, one
local least-squares problem over the ``2R + 1`` lines around ``k`` of every experiment, with
the FRF row of all inputs and one transient per experiment as local polynomials of degree
``order``. The single-input, single-experiment case is :func:`rrrvib.signal.frf_lpm`'s.
"""

from __future__ import annotations

import numpy as np

from .records import as_records, band_lines

__all__ = ["frf_lpm_mimo", "lpm_mimo_bandwidth"]

#: lines solved together by QR (the local regressors of a chunk stay a few megabytes)
_CHUNK_LINES = 2048
#: lines solved together from window sums
_CHUNK_SUMS = 16384
#: an equilibrated normal matrix with a diagonal of its inverse above this (its condition
#: number is at least this) is solved again by QR
_COND_MAX = 1e10
#: below this fraction of the window's output energy the residual from window sums is
#: recomputed from the data
_CANCEL = 1e-9
#: a local regressor whose equilibrated triangular factor has a diagonal ratio below this is
#: rank deficient (inputs fully correlated over the window, or not excited): NaN on that line
_RANK_RTOL = 1e-10


def lpm_mimo_bandwidth(n_in: int, n_exp: int = 1, order: int = 2, bandwidth: int = 6) -> int:
    """The half-width ``R`` of the local window of :func:`frf_lpm_mimo`.

    The configured ``bandwidth``, widened until the local least squares of ``n_in`` inputs over
    ``n_exp`` experiments keeps at least the residual degrees of freedom of the single-input
    LPM with that ``bandwidth`` (``2 bandwidth + 1 - 2 (order + 1)``, and at least one).

    Parameters
    ----------
    n_in, n_exp : int
        Inputs driven at once and experiments stacked.
    order : int
        Degree of the local polynomials.
    bandwidth : int
        The single-input half-width ``R`` (lines on each side).

    Returns
    -------
    int
        The smallest ``R >= bandwidth`` with
        ``n_exp (2R + 1) - (order + 1)(n_in + n_exp) >= max(1, 2 bandwidth + 1 - 2 (order + 1))``.

    Examples
    --------
    >>> lpm_mimo_bandwidth(1), lpm_mimo_bandwidth(2), lpm_mimo_bandwidth(2, n_exp=2)
    (6, 8, 6)
    """
    n_par = (order + 1) * (n_in + n_exp)
    dof = max(1, 2 * bandwidth + 1 - 2 * (order + 1))
    need = -(-(n_par + dof) // n_exp)  # lines per experiment
    return max(int(bandwidth), need // 2)  # 2R + 1 >= need


def frf_lpm_mimo(u, y, fs, *, bandwidth: int | None = None, order: int = 2,
                 f_min_hz: float | None = None, f_max_hz: float | None = None,
                 return_noise: bool = False):
    """Multi-input FRF matrix by the local polynomial method on the full-record DFT.

    Parameters
    ----------
    u : array_like, shape (n,), (n, n_in) or (n_exp, n, n_in)
        Simultaneous excitations (force N or torque N·m), not fully correlated.
    y : array_like, shape (n,), (n, n_out) or (n_exp, n, n_out)
        Responses, the same experiments and samples as ``u``.
    fs : float
        Sampling rate in Hz.
    bandwidth : int, optional
        ``R``: lines on each side of the estimated line. Default
        :func:`lpm_mimo_bandwidth` ``(n_in, n_exp, order)``: the single-input default of 6,
        widened to keep its residual degrees of freedom.
    order : int, optional
        Degree of the local polynomials of the FRF and of the transients. Default 2.
    f_min_hz, f_max_hz : float, optional
        Frequency range returned (default: first non-DC line to Nyquist).
    return_noise : bool
        Also return the noise covariance matrix of the outputs per line.

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies ``k fs / n`` in Hz.
    H : ndarray, shape (nf, n_out, n_in)
        FRF matrix per line.
    coh : ndarray, shape (nf, n_out)
        Signal-to-total ratio of each output ``h_o S_uu h_o^H / (h_o S_uu h_o^H + C_V,oo)``
        (``S_uu`` the mean ``U U^H`` over the local windows): a multiple coherence, for one
        input the coherence of :func:`rrrvib.signal.frf_lpm`.
    var : ndarray, shape (nf, n_out, n_in)
        Variance ``E|H_hat - H|^2`` of every entry, ``C_V,oo [(K^H K)^-1]_ii``.
    noise_cov : ndarray, shape (nf, n_out, n_out)
        Only with ``return_noise``: ``C_V``, the covariance of the output noise in the records'
        DFT ``Y(k) = sum_t y(t) exp(-j 2 pi k t / n)`` (white noise of variance ``s^2`` gives
        ``n s^2`` on the diagonal).

    Raises
    ------
    ValueError
        Bad shapes, non-finite samples, or a record too short for the window
        (``n < 4 (2R + 1)`` samples) or a window that does not determine the local model.

    Notes
    -----
    Around line ``k`` with offsets ``r = -R .. R`` (scaled to ``[-1, 1]``), for experiment
    ``e`` and output row ``y_o``,

    ``Y_e,o(k+r) = sum_i G_oi(k+r) U_e,i(k+r) + T_e,o(k+r) + V_e,o(k+r)``,
    ``G_oi(k+r) = sum_{a<=order} g_oi,a r^a``, ``T_e,o(k+r) = sum_{a<=order} t_e,o,a r^a``,

    is solved in least squares over the ``n_exp (2R + 1)`` equations; ``H_oi(k) = g_oi,0``. The
    regressor ``K`` (the inputs times powers of ``r``, and one block of powers per
    experiment's transient) depends on the inputs only, so one QR factorisation per line
    serves every output. It has ``(order + 1)(n_in + n_exp)`` columns: with one experiment,
    ``(order + 1)(n_in + 1)`` unknowns per output, so ``2R + 1`` must exceed that; more
    experiments add equations and transients, not FRF unknowns. The residuals ``E``
    (``n_exp (2R + 1) x n_out``) give the noise covariance ``C_V = E^H E / q`` with the
    degrees of freedom ``q = n_exp (2R + 1) - (order + 1)(n_in + n_exp)``, an unbiased
    estimate of the noise covariance for a locally exact model, and the covariance of the
    estimate ``cov(vec G) = C_V (x) [(K^H K)^-1]_GG`` (its diagonal is ``var``). Windows are
    shifted inward at the band edges, as in :func:`rrrvib.signal.frf_lpm`.

    Pintelon & Schoukens, *System Identification: A Frequency Domain Approach*, 2nd ed.,
    Wiley-IEEE Press 2012, sec. 7.2 (the local polynomial method, multiple-input
    multiple-output); R. Pintelon, J. Schoukens, G. Vandersteen, K. Barbé, "Estimation of
    nonparametric noise and FRF models for multivariable systems — Part I: Theory",
    Mech. Syst. Signal Process. 24(3):573-595, 2010.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal((4096, 2))
    >>> y = np.column_stack([u[:, 0] - 0.5 * u[:, 1], 2.0 * u[:, 1]])
    >>> f, H, coh, var = frf_lpm_mimo(u, y, 1000.0)
    >>> H.shape, bool(np.allclose(H[100], [[1.0, -0.5], [0.0, 2.0]]))
    ((2048, 2, 2), True)
    """
    u3 = as_records(u, "u")
    y3 = as_records(y, "y")
    if y3.shape[:2] != u3.shape[:2]:
        raise ValueError(f"u and y must hold the same experiments and samples, got {u3.shape[:2]}"
                         f" and {y3.shape[:2]} (n_exp, n)")
    n_exp, n, n_in = u3.shape
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs must be a positive sampling rate in Hz, got {fs!r}")
    if int(order) != order or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    order = int(order)
    if bandwidth is None:
        bandwidth = lpm_mimo_bandwidth(n_in, n_exp, order)
    if int(bandwidth) != bandwidth or bandwidth < 1:
        raise ValueError(f"bandwidth R must be a positive integer, got {bandwidth!r}")
    R = int(bandwidth)
    L = 2 * R + 1
    n_col = (order + 1) * (n_in + n_exp)
    dof = n_exp * L - n_col
    if dof < 1:
        raise ValueError(
            f"bandwidth R={R} gives {n_exp} x {L} equations, not more than the {n_col} local "
            f"parameters of {n_in} inputs and {n_exp} transients of order {order}; use "
            f"R >= {lpm_mimo_bandwidth(n_in, n_exp, order, 1)}")
    if n < 4 * L:
        raise ValueError(f"record of {n} samples is too short for R={R}")
    U = np.fft.rfft(u3, axis=1)  # (n_exp, nf, n_in)
    Y = np.fft.rfft(y3, axis=1)
    nyq = U.shape[1] - 1
    k, df = band_lines(n, fs, f_min_hz, f_max_hz)
    shift = np.clip(k, R, nyq - R) - k  # windows shifted inward at the edges
    n_out = Y.shape[2]
    H = np.empty((k.size, n_out, n_in), complex)
    var = np.empty((k.size, n_out, n_in))
    coh = np.empty((k.size, n_out))
    cov = np.empty((k.size, n_out, n_out), complex) if return_noise else None
    direct = np.ones(k.size, bool)
    inner = np.flatnonzero(shift == 0)  # a contiguous run: windows shift only at the edges
    for s in range(0, inner.size if not return_noise else 0, _CHUNK_SUMS):
        run = inner[s:s + _CHUNK_SUMS]
        H[run], var[run], coh[run], direct[run] = _interior_fits(U, Y, k[run[0]], k[run[-1]],
                                                                 R, order, dof)
    for d in np.unique(shift):
        rows = np.flatnonzero(direct & (shift == d))
        for s in range(0, rows.size, _CHUNK_LINES):
            b = rows[s:s + _CHUNK_LINES]
            Hb, vb, cb, Cb = _local_fits(U, Y, k[b] + d, d, R, order, dof, return_noise)
            H[b], var[b], coh[b] = Hb, vb, cb
            if return_noise:
                cov[b] = Cb
    out = (k * df, H, coh, var)
    return out + (cov,) if return_noise else out


def _interior_fits(U, Y, lo, hi, R, order, dof):
    """``H``, ``var``, ``coh`` of the centred windows of lines ``lo .. hi`` from window sums,
    and the lines to solve again directly (:func:`_local_fits`).

    With ``X_ia = diag(r^a) U_i`` and the transient projector ``P = I - Q_T Q_T^T``, the normal
    equations ``G g = b`` of one output are sums over the experiments of
    ``X_ia^H P X_jc = sum_l r_l^(a+c) conj(U_i) U_j - sum_m conj(A_iam) A_jcm`` and
    ``X_ia^H P Y_o = sum_l r_l^a conj(U_i) Y_o - sum_m conj(A_iam) (Q_T^T Y_o)_m``
    (``A_iam = (Q_T^T X_ia)_m``), and the residual energy is
    ``||P Y_o||^2 - g^H b``: weighted window sums of per-line data, each a correlation along
    the lines. Lines whose equilibrated ``G`` is near singular, or whose residual cancelled
    (below ~1e-9 of the window's output energy), are solved again by QR.
    """
    n_exp, _, n_in = U.shape
    n_out = Y.shape[2]
    n = order + 1
    n_g = n_in * n
    L = 2 * R + 1
    nb = hi - lo + 1
    r = np.arange(-R, R + 1) / float(R)
    powers = r[:, None] ** np.arange(2 * n - 1)[None, :]  # (L, 2 order + 1)
    q_t, _ = np.linalg.qr(powers[:, :n])
    span = slice(lo - R, hi + R + 1)

    def wsum(seq, w):  # sum_l w_l seq(line + l - R) for every line
        return np.convolve(seq, w[::-1], "valid")

    G = np.zeros((n_g, n_g, nb), complex)  # lines last while summing
    b = np.zeros((n_g, n_out, nb), complex)
    yy_raw = np.zeros((n_out, nb))
    yyp = np.zeros((n_out, nb))
    suu = np.zeros((n_in, n_in, nb), complex)
    for e in range(n_exp):
        u, y = U[e, span], Y[e, span]
        A = np.array([[[wsum(u[:, i], q_t[:, m] * powers[:, a]) for m in range(n)]
                       for a in range(n)] for i in range(n_in)])  # (n_in, n, n_m, nb)
        QY = np.array([[wsum(y[:, o], q_t[:, m]) for m in range(n)] for o in range(n_out)])
        for i in range(n_in):
            for j in range(i, n_in):
                pij = np.conj(u[:, i]) * u[:, j]
                su = [wsum(pij, powers[:, s]) for s in range(2 * n - 1)]
                suu[j, i] += su[0]  # sum U_j conj(U_i)
                for a in range(n):
                    for c in range(n):
                        g = su[a + c] - np.sum(np.conj(A[i, a]) * A[j, c], axis=0)
                        G[i * n + a, j * n + c] += g
                        if j != i:
                            G[j * n + c, i * n + a] += np.conj(g)
            for o in range(n_out):
                uy = np.conj(u[:, i]) * y[:, o]
                for a in range(n):
                    b[i * n + a, o] += (wsum(uy, powers[:, a])
                                        - np.sum(np.conj(A[i, a]) * QY[o], axis=0))
        for o in range(n_out):
            yy = wsum(y[:, o].real ** 2 + y[:, o].imag ** 2, powers[:, 0])
            yy_raw[o] += yy
            yyp[o] += yy - np.sum(QY[o].real ** 2 + QY[o].imag ** 2, axis=0)
    iu = np.triu_indices(n_in, 1)
    suu[iu] = np.conj(suu[iu[1], iu[0]])
    G, b, suu = (np.moveaxis(x, 2, 0) for x in (G, b, suu / (n_exp * L)))
    yy_raw, yyp = yy_raw.T, yyp.T
    # equilibrated solve of G [g | G^-1]: D G D (D^-1 g) = D b
    scale = 1.0 / np.sqrt(np.maximum(np.real(np.diagonal(G, axis1=1, axis2=2)), 1e-300))
    Gs = G * scale[:, :, None] * scale[:, None, :]
    rhs = np.concatenate((b * scale[:, :, None],
                          np.broadcast_to(np.eye(n_g, dtype=complex), (nb, n_g, n_g))), axis=2)
    try:
        x = np.linalg.solve(Gs, rhs)
    except np.linalg.LinAlgError:  # an exactly singular line: every line solved by QR
        return (np.empty((nb, n_out, n_in), complex), np.empty((nb, n_out, n_in)),
                np.empty((nb, n_out)), np.ones(nb, bool))
    inv_s = np.real(np.diagonal(x[:, :, n_out:], axis1=1, axis2=2))  # diag of (D G D)^-1
    theta = x[:, :, :n_out] * scale[:, :, None]
    H = np.swapaxes(theta[:, 0::n, :], 1, 2)  # (nb, n_out, n_in)
    rss = yyp - np.real(np.sum(np.conj(theta) * b, axis=1))
    redo = (inv_s.max(axis=1) > _COND_MAX) | np.any(rss <= _CANCEL * yy_raw, axis=1)
    sigma2 = np.maximum(rss, 0.0) / dof
    inv_gg = inv_s[:, 0::n] * scale[:, 0::n] ** 2  # [(K^H K)^-1]_ii
    var = sigma2[:, :, None] * inv_gg[:, None, :]
    sig = np.real(np.sum(np.matmul(H, suu) * H.conj(), axis=2))
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = sig / (sig + sigma2)
    return H, var, coh, redo


def _local_fits(U, Y, centre, d, R, order, dof, noise):
    """``H (m, n_out, n_in)``, ``var``, ``coh (m, n_out)`` and ``C_V (m, n_out, n_out)`` (None
    unless ``noise``) of the lines ``centre - d`` from the windows ``centre - R .. centre + R``.

    The transients are eliminated by the projector ``P = I - Q_T Q_T^T`` on each experiment's
    window (``Q_T`` an orthonormal basis of ``r^0 .. r^order``): the FRF coefficients of
    ``min ||P (Y - X g)||`` are those of the full least squares, and the ``G`` block of
    ``(K^H K)^-1`` is ``(X^H P X)^-1`` (a Schur complement).
    """
    n_exp, _, n_in = U.shape
    n_out = Y.shape[2]
    n = order + 1
    L = 2 * R + 1
    m = len(centre)
    r = (np.arange(-R, R + 1) + d) / float(R)  # offsets from the estimated line
    powers = r[:, None] ** np.arange(n)[None, :]  # (L, n)
    q_t, _ = np.linalg.qr(powers)
    proj = np.eye(L) - q_t @ q_t.T
    win = np.arange(-R, R + 1)[:, None] + centre[None, :]  # (L, m)
    # window-first layout: one real matrix product applies P to every window
    Uw = U[:, win, :].transpose(1, 2, 0, 3)  # (L, m, n_exp, n_in)
    X = Uw[..., None] * powers[:, None, None, None, :]  # (L, m, n_exp, n_in, n)
    Yw = Y[:, win, :].transpose(1, 2, 0, 3)  # (L, m, n_exp, n_out)

    def project(a):
        flat = np.ascontiguousarray(a).reshape(L, -1).view(float)
        return (proj @ flat).view(complex).reshape(a.shape)

    n_g = n_in * n
    PX = project(X).reshape(L, m, n_exp, n_g).transpose(1, 2, 0, 3).reshape(m, n_exp * L, n_g)
    PY = project(Yw).transpose(1, 2, 0, 3).reshape(m, n_exp * L, n_out)
    cn = np.sqrt(np.sum(PX.real ** 2 + PX.imag ** 2, axis=1))  # column equilibration
    cn[cn == 0] = 1.0
    Q, Rk = np.linalg.qr(PX / cn[:, None, :])
    diag = np.abs(np.diagonal(Rk, axis1=1, axis2=2))
    deficient = diag.min(axis=1) <= _RANK_RTOL * diag.max(axis=1)
    Rk[deficient] = np.eye(n_g)  # solved, then set NaN
    qy = np.matmul(np.conj(np.swapaxes(Q, 1, 2)), PY)  # (m, n_g, n_out)
    Rinv = np.linalg.solve(Rk, np.broadcast_to(np.eye(n_g, dtype=complex), Rk.shape))
    g0 = Rinv[:, 0::n, :]  # rows of the coefficients r^0 of each input
    H = np.swapaxes(np.matmul(g0, qy) / cn[:, 0::n, None], 1, 2)  # (m, n_out, n_in)
    E = PY - np.matmul(Q, qy)  # residuals (m, n_exp L, n_out)
    sigma2 = np.sum(E.real ** 2 + E.imag ** 2, axis=1) / dof  # (m, n_out)
    cov = np.matmul(np.conj(np.swapaxes(E, 1, 2)), E) / dof if noise else None
    inv_gg = np.sum(g0.real ** 2 + g0.imag ** 2, axis=2) / cn[:, 0::n] ** 2  # (m, n_in)
    var = sigma2[:, :, None] * inv_gg[:, None, :]
    Uf = Uw.transpose(1, 2, 0, 3).reshape(m, n_exp * L, n_in)
    suu = np.matmul(np.swapaxes(Uf, 1, 2), Uf.conj()) / (n_exp * L)  # mean U U^H
    sig = np.real(np.sum(np.matmul(H, suu) * H.conj(), axis=2))
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = sig / (sig + sigma2)
    H[deficient], var[deficient], coh[deficient] = np.nan, np.nan, np.nan
    if noise:
        cov[deficient] = np.nan
    return H, var, coh, cov
