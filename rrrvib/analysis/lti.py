"""What every loop analysis asks of an LTI model: its time base, its state-space matrices, its
poles (in the s-plane and in the unstable region) and its ZOH discretisation."""

from __future__ import annotations

import numpy as np
import control as ct

__all__ = ["is_discrete", "ss_matrices", "s_plane_poles", "count_unstable_poles",
           "discretize_plant"]


def is_discrete(sys) -> bool:
    """Whether ``sys`` is a discrete-time model (``dt > 0``, or ``dt = True`` for an unspecified
    sample time); ``dt = 0`` and ``dt = None`` are continuous."""
    return bool(sys.isdtime(strict=True))


def ss_matrices(sys):
    """``(A, B, C, D)`` of ``sys`` (state space or transfer function) as 2-D float arrays."""
    s = sys if isinstance(sys, ct.StateSpace) else ct.ss(sys)
    n = s.nstates
    m, p = s.ninputs, s.noutputs
    return (np.asarray(s.A, float).reshape(n, n), np.asarray(s.B, float).reshape(n, m),
            np.asarray(s.C, float).reshape(p, n), np.asarray(s.D, float).reshape(p, m))


def s_plane_poles(sys) -> np.ndarray:
    """Poles of ``sys`` in the s-plane [rad/s]: the eigenvalues of ``A``, mapped by
    ``s = log(z) / dt`` when ``sys`` is discrete."""
    A = ss_matrices(sys)[0]
    lam = np.linalg.eigvals(A).astype(complex) if A.size else np.zeros(0, complex)
    return np.log(lam) / sys.dt if is_discrete(sys) else lam


def count_unstable_poles(sys) -> int:
    """Poles outside the unit circle (discrete) or in the closed right half-plane (continuous)."""
    A = ss_matrices(sys)[0]
    if A.size == 0:
        return 0
    lam = np.linalg.eigvals(A)
    if is_discrete(sys):
        return int(np.sum(np.abs(lam) >= 1.0))
    return int(np.sum(lam.real >= 0.0))


def discretize_plant(G, dt: float, delay_samples: int = 0) -> ct.StateSpace:
    """ZOH discretisation of a continuous plant, times ``z^-delay_samples``."""
    Gd = ct.c2d(ct.ss(G), dt, "zoh")
    if delay_samples:
        Gd = Gd * ct.ss(ct.tf([1.0], [1.0] + [0.0] * int(delay_samples), dt))
    return ct.ss(Gd)
