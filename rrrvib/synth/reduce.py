"""Controller order reduction by balanced truncation (square-root method)."""

from __future__ import annotations

import numpy as np
import control as ct
import scipy.linalg as sla

from ..analysis.lti import is_discrete

__all__ = ["balanced_truncation", "hankel_singular_values"]


def _stable_unstable_split(A, B, C, discrete):
    """Similarity ``A -> diag(A_s, A_u)``: ordered real Schur form, then a Sylvester solve."""
    sort = "iuc" if discrete else "lhp"
    T, Z, ns = sla.schur(A, output="real", sort=sort)
    A11, A12, A22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    # [I X; 0 I]^-1 T [I X; 0 I] is block diagonal when A11 X - X A22 = -A12
    X = sla.solve_sylvester(A11, -A22, -A12) if ns and ns < A.shape[0] else np.zeros((ns, A.shape[0] - ns))
    n = A.shape[0]
    W = np.eye(n)
    W[:ns, ns:] = X
    Wi = np.eye(n)
    Wi[:ns, ns:] = -X
    Tm = Z @ W          # new state -> old state
    Tmi = Wi @ Z.T
    A2, B2, C2 = Tmi @ A @ Tm, Tmi @ B, C @ Tm
    return ns, A2, B2, C2


def _gramians(A, B, C, discrete):
    if discrete:
        Wc = sla.solve_discrete_lyapunov(A, B @ B.T)
        Wo = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    else:
        Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    return 0.5 * (Wc + Wc.T), 0.5 * (Wo + Wo.T)


def _psd_factor(W):
    """``L`` with ``L L^T = W`` for a symmetric positive semidefinite ``W``."""
    lam, V = np.linalg.eigh(W)
    return V * np.sqrt(np.clip(lam, 0.0, None))[None, :]


def hankel_singular_values(sys) -> np.ndarray:
    """Hankel singular values of the stable part of ``sys``, in decreasing order."""
    sys = ct.ss(sys)
    A, B, C = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C))
    ns, A2, B2, C2 = _stable_unstable_split(A, B, C, is_discrete(sys))
    Wc, Wo = _gramians(A2[:ns, :ns], B2[:ns], C2[:, :ns], is_discrete(sys))
    return np.sqrt(np.clip(np.sort(np.linalg.eigvals(Wc @ Wo).real)[::-1], 0.0, None))


def balanced_truncation(sys, order: int):
    """Reduce ``sys`` to ``order`` states by balanced truncation of its stable part.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete system; unstable poles (right half plane / outside the unit
        circle) are kept exactly.
    order : int
        Number of states of the result (at least the number of unstable poles).

    Returns
    -------
    reduced : control.StateSpace
        Same time base, same ``D``.
    hsv : ndarray
        Hankel singular values of the stable part (decreasing).

    Notes
    -----
    Square-root balanced truncation (Laub, Heath, Paige and Ward, IEEE TAC 32(2), 1987; Moore
    1981): with gramians ``W_c = L_c L_c^T``, ``W_o = L_o L_o^T`` and
    ``L_o^T L_c = U Sigma V^T``, the projection ``T_r = L_c V_r Sigma_r^-1/2``,
    ``T_l = Sigma_r^-1/2 U_r^T L_o^T`` keeps the ``r`` largest Hankel singular values. The
    error is bounded by ``2 sum(sigma_{r+1..})`` in the H-infinity norm (continuous and
    discrete time). An unstable part is first separated by an ordered Schur form and a
    Sylvester equation and added back unchanged.
    """
    sys = ct.ss(sys)
    disc = is_discrete(sys)
    A, B, C, D = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C, sys.D))
    ns, A2, B2, C2 = _stable_unstable_split(A, B, C, disc)
    nu = A.shape[0] - ns
    r = int(order) - nu
    if r < 0:
        raise ValueError(f"balanced_truncation: order {order} is below the {nu} unstable poles")
    As, Bs, Cs = A2[:ns, :ns], B2[:ns], C2[:, :ns]
    Wc, Wo = _gramians(As, Bs, Cs, disc)
    Lc, Lo = _psd_factor(Wc), _psd_factor(Wo)
    U, sig, Vt = np.linalg.svd(Lo.T @ Lc)
    r = min(r, int(np.sum(sig > sig[0] * 1e-14)) if sig.size else 0)
    si = 1.0 / np.sqrt(sig[:r])
    Tr = Lc @ Vt[:r].T * si[None, :]
    Tl = (si[:, None] * U[:, :r].T) @ Lo.T
    Ar, Br, Cr = Tl @ As @ Tr, Tl @ Bs, Cs @ Tr
    if nu:
        Au, Bu, Cu = A2[ns:, ns:], B2[ns:], C2[:, ns:]
        Ar = sla.block_diag(Ar, Au)
        Br = np.vstack([Br, Bu])
        Cr = np.hstack([Cr, Cu])
    red = ct.ss(Ar, Br, Cr, D, sys.dt, inputs=sys.input_labels, outputs=sys.output_labels)
    return red, sig
