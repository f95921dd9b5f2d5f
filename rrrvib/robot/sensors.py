"""Sensors of the twin: incremental encoders, the joint-state observer and the accelerometer.

- Encoder: the angle rounded to the nearest count, ``2 pi / counts_per_rev`` rad per count.
- Observer: per joint, a discrete "current" estimator of ``(q, qd, qdd)`` for a triple
  integrator driven by the encoder reading (the paper reconstructs qd, qdd with a linear observer
  that filters the quantisation noise). Its error poles are a 3rd-order Butterworth pattern at
  ``observer_bandwidth_hz``, far enough above 28 Hz that the first link mode shows in qd3, qdd3.
- Accelerometer: ``y = HP(C a) + n`` with ``a`` the tip's specific force in frame 3, ``C`` the
  cross-talk matrix, ``HP`` a first-order high-pass (IEPE discharge) at ``highpass_hz``
  discretised at the control rate with the exact pole, ``n`` white Gaussian noise.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def observer_matrices(fs_hz: float, bandwidth_hz: float):
    """Joint observer ``xhat_k = Aobs xhat_{k-1} + Lobs y_k`` for one joint.

    Parameters
    ----------
    fs_hz : float
        Sample rate.
    bandwidth_hz : float
        Radius of the Butterworth pattern of the estimation-error poles (s-plane), mapped by
        ``z = exp(s T)``.

    Returns
    -------
    A_model : ndarray (3, 3)
        Triple-integrator model ``[[1, T, T^2/2], [0, 1, T], [0, 0, 1]]``.
    L : ndarray (3,)
        Gain of ``xhat_k = xbar_k + L (y_k - xbar_k[0])``, ``xbar_k = A_model xhat_{k-1}``.
    A_obs : ndarray (3, 3)
        ``(I - L C) A_model``, the estimator's own dynamics (its eigenvalues are the poles).

    Notes
    -----
    The estimate is unbiased for signals that are polynomials of degree <= 2 in time; at 28 Hz a
    150 Hz pattern passes ``qd`` with a gain within a few per cent of 1.
    """
    T = 1.0 / fs_hz
    A = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    wo = 2 * np.pi * bandwidth_hz
    s = wo * np.array([-1.0, np.exp(1j * 2 * np.pi / 3), np.exp(-1j * 2 * np.pi / 3)])
    target = np.real(np.poly(np.exp(s * T)))
    CA = C @ A

    def charpoly(L):
        return np.real(np.poly(A - np.outer(L, CA)))

    c0 = charpoly(np.zeros(3))
    G = np.column_stack([charpoly(e) - c0 for e in np.eye(3)])[1:]
    L = np.linalg.solve(G, (target - c0)[1:])
    A_obs = A - np.outer(L, CA)
    return A, L, A_obs


def highpass_coefficients(fs_hz: float, corner_hz: float):
    """First-order high-pass ``H(z) = b (1 - z^-1) / (1 - a z^-1)``, ``a = exp(-2 pi fc T)``,
    ``b = (1 + a) / 2`` (unit gain at Nyquist). Returns ``(a, b)``."""
    a = float(np.exp(-2 * np.pi * corner_hz / fs_hz))
    return a, 0.5 * (1.0 + a)


@njit(cache=True)
def quantise_nb(q, step, out):
    """Encoder reading: nearest count times the count angle."""
    for j in range(q.shape[0]):
        out[j] = np.floor(q[j] / step + 0.5) * step
