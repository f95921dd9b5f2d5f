"""Fast frequency response of SISO LTI models on arbitrary frequency points.

``control``'s ``sys(x)`` evaluates one point at a time; loop checks need thousands of points
for dozens of loops, so the state-space model is diagonalised once (when its eigenvectors are
well conditioned) or solved in one batched LU over all points.
"""

from __future__ import annotations

import numpy as np
import control as ct

__all__ = ["freqresp_points", "freqresp_evaluator", "ss_matrices", "is_discrete"]


def ss_matrices(sys):
    """``(A, B, C, D)`` as 2-D float arrays."""
    s = sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)
    n = s.nstates
    m, p = s.ninputs, s.noutputs
    return (np.asarray(s.A, float).reshape(n, n), np.asarray(s.B, float).reshape(n, m),
            np.asarray(s.C, float).reshape(p, n), np.asarray(s.D, float).reshape(p, m))


def is_discrete(sys) -> bool:
    return sys.dt is not None and sys.dt is not True and sys.dt > 0


def freqresp_points(sys, freq_hz) -> np.ndarray:
    """Frequency response of a SISO LTI system on frequency points.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous (evaluated at ``s = j 2 pi f``) or discrete with ``dt > 0`` (evaluated at
        ``z = exp(j 2 pi f dt)``).
    freq_hz : array_like, shape (nf,)
        Frequencies in Hz.

    Returns
    -------
    ndarray, complex, shape (nf,)
    """
    return freqresp_evaluator(sys)(freq_hz)


def freqresp_evaluator(sys):
    """``f -> freqresp_points(sys, f)`` with the model decomposed once (for repeated calls).

    The values are the same, bit for bit, as those of :func:`freqresp_points`.
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"expected a SISO system, got {sys.noutputs}x{sys.ninputs}")
    discrete = is_discrete(sys)
    dt = sys.dt

    def points(f):
        return np.exp(2j * np.pi * f * dt) if discrete else 2j * np.pi * f

    if isinstance(sys, ct.TransferFunction):
        num, den = np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)

        def tf_eval(freq_hz):
            x = points(np.asarray(freq_hz, float))
            return np.polyval(num, x) / np.polyval(den, x)
        return tf_eval
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    d = D[0, 0]
    if n == 0:
        return lambda freq_hz: np.full(np.asarray(freq_hz, float).shape, d, complex)
    # Balance and diagonalise once when well conditioned; fall back to batched solves.
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        bt = np.linalg.solve(V, B[:, 0])
        w = C[0] @ V * bt

        def modal(freq_hz):
            x = points(np.asarray(freq_hz, float))
            return d + (w[None, :] / (x[:, None] - lam[None, :])).sum(axis=1)
        return modal

    def solve(freq_hz):
        f = np.asarray(freq_hz, float)
        x = points(f)
        M = x[:, None, None] * np.eye(n)[None] - A[None]
        sol = np.linalg.solve(M, np.broadcast_to(B[:, :1], (f.size, n, 1)))
        return d + (C[0][None, :] @ sol)[:, 0, 0]
    return solve
