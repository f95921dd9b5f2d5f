"""The loop of the vibration compensator: ``L = -P K`` on frequency points, on a grid that
resolves its Nyquist curve, and its closed-loop poles.

The compensator is implemented as ``u = K y`` (``u`` the force ``3f_y`` [N], ``y`` the
accelerometer output ``3p''_y`` [m/s^2]) around the plant ``P = 3p''_y / 3f_y``, so the loop
gain in the usual negative-feedback form is ``L = -P K`` (``L = P C F`` of Kostic, de Jager
and Steinbuch, section 4, with ``K = -C F``) and the sensitivity is
``S = 1 / (1 + L) = 1 / (1 - P K)``.

``P`` is either a parametric model (evaluated at ``s = j 2 pi f`` for a continuous model, at
``z = exp(j 2 pi f / fs)`` for a discrete one) or a measured, nonparametric FRF on its own
frequency lines; ``K`` is evaluated on the unit circle when discrete. A model and a
measurement are then judged by the same code, on the complex points ``L(f)``.
"""

from __future__ import annotations

import numpy as np
import control as ct

from .freqresp import freqresp_points
from .grid import frequency_grid_hz
from .lti import ss_matrices

__all__ = ["loop_points", "parametric_loop", "closed_loop_poles"]


def loop_points(P_points, freq_hz, K_impl):
    """``L = -P K_impl`` at ``freq_hz`` from plant frequency points (e.g. a measured FRF).

    Parameters
    ----------
    P_points : array_like of complex
        Plant response [(m/s^2)/N] at ``freq_hz``.
    freq_hz : float or array_like
        Frequencies [Hz].
    K_impl : control LTI
        Implemented compensator, ``u = K_impl y`` (``-C F``), discrete or continuous.

    Returns
    -------
    ndarray, complex, shaped like ``freq_hz``
    """
    return -np.asarray(P_points, complex) * freqresp_points(ct.ss(K_impl), freq_hz)


def parametric_loop(P, K, fs_hz, n_points=4000, max_refine=12):
    """``L = -P K`` of a parametric plant on a grid refined until the Nyquist curve is resolved.

    Parameters
    ----------
    P : control LTI (SISO)
        Continuous plant (evaluated at ``j omega``, as the measured FRFs are) or discrete.
    K : control.StateSpace
        Discrete implemented compensator.
    fs_hz : float
    n_points : int
        Base grid size.
    max_refine : int
        Rounds of midpoint insertion where the phase of ``1 + L`` steps by more than 20 deg.

    Returns
    -------
    freq_hz, L : ndarray
        ``freq_hz`` from 0 to ``fs_hz / 2``, log-spaced from 0.05 Hz and resolving the poles of
        ``P`` and ``K`` (:func:`rrrvib.analysis.grid.frequency_grid_hz`).
    """
    f = frequency_grid_hz([P, K], 0.05, fs_hz / 2.0, n_points, resolve_modes=True)

    def _L(fr):
        return -freqresp_points(P, fr) * freqresp_points(K, fr)

    L = _L(f)
    for _ in range(max_refine):
        v = 1.0 + L
        bad = np.nonzero(np.abs(np.angle(v[1:] / v[:-1])) > np.radians(20.0))[0]
        if bad.size == 0:
            break
        fm = 0.5 * (f[bad] + f[bad + 1])
        f = np.concatenate([f, fm])
        L = np.concatenate([L, _L(fm)])
        order = np.argsort(f)
        f, L = f[order], L[order]
    return f, L


def closed_loop_poles(P, K) -> np.ndarray:
    """Poles of the loop ``y = P u + d``, ``u = K y`` (``P`` and ``K`` on the same time base)."""
    cl = ct.feedback(ct.ss(P), ct.ss(K), sign=1)
    A = ss_matrices(cl)[0]
    return np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
