"""Fast frequency response of SISO LTI models on arbitrary frequency points.

``control``'s ``sys(x)`` evaluates one point at a time; loop checks need thousands of points
for dozens of loops, so the state-space model is diagonalised once (when its eigenvectors are
well conditioned) or solved in one batched LU over all points.
"""

from __future__ import annotations

import numpy as np
import control as ct

from .lti import is_discrete, ss_matrices

__all__ = ["freqresp_points", "freqresp_evaluator"]


def freqresp_points(sys, freq_hz):
    """Frequency response of a SISO LTI system on frequency points.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous (evaluated at ``s = j 2 pi f``) or discrete (evaluated at
        ``z = exp(j 2 pi f dt)``).
    freq_hz : float or array_like, shape (nf,)
        Frequencies in Hz.

    Returns
    -------
    complex or ndarray, complex, shape (nf,)
        A ``complex`` for a scalar ``freq_hz``.
    """
    return freqresp_evaluator(sys)(freq_hz)


def freqresp_evaluator(sys):
    """``f -> freqresp_points(sys, f)`` with the model decomposed once (for repeated calls).

    The values are the same, bit for bit, as those of :func:`freqresp_points`.
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"expected a SISO system, got {sys.noutputs}x{sys.ninputs}")
    points_of = _points_evaluator(sys)

    def evaluate(freq_hz):
        f = np.asarray(freq_hz, float)
        h = points_of(f.reshape(-1))
        return h.reshape(f.shape) if f.ndim else complex(h[0])
    return evaluate


def _points_evaluator(sys):
    """``f -> H(f)`` for a 1-D array ``f``."""
    discrete = is_discrete(sys)
    dt = sys.dt

    def points(f):
        return np.exp(2j * np.pi * f * dt) if discrete else 2j * np.pi * f

    if isinstance(sys, ct.TransferFunction):
        num, den = np.asarray(sys.num[0][0], float), np.asarray(sys.den[0][0], float)

        def tf_eval(f):
            x = points(f)
            return np.polyval(num, x) / np.polyval(den, x)
        return tf_eval
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    d = D[0, 0]
    if n == 0:
        return lambda f: np.full(f.shape, d, complex)
    # Diagonalise once when well conditioned; fall back to batched solves.
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        bt = np.linalg.solve(V, B[:, 0])
        w = C[0] @ V * bt

        def modal(f):
            x = points(f)
            return d + (w[None, :] / (x[:, None] - lam[None, :])).sum(axis=1)
        return modal

    def solve(f):
        x = points(f)
        M = x[:, None, None] * np.eye(n)[None] - A[None]
        sol = np.linalg.solve(M, np.broadcast_to(B[:, :1], (f.size, n, 1)))
        return d + (C[0][None, :] @ sol)[:, 0, 0]
    return solve
