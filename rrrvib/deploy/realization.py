"""The realisation of ``K_impl = -C F`` that a real-time target runs, and its float32 error.

The accelerometer bandpass ``F`` and the compensator ``C`` run as the synth stage's loop runs
them, in series (``v = F y``, ``u = -C v``), each as a discrete state-space system in its
balanced realisation: equal controllability and observability gramians, so rounding errors of
the state update are neither amplified on the way in nor on the way out. Each stage computes
``out_k = C x_k + D in_k``, ``x_{k+1} = A x_k + B in_k``; the sign of ``-C`` is folded into its
output matrices (an exact operation in floating point).

Measured on the default run's design (``F`` 10 states, ``C`` 24) on the test vectors of
:mod:`.test_vectors` (15 000 samples of noise, step and sine), the worst error relative to the
output rms against the float64 recursion of the stored ``K_impl``, float32 emulated with numpy
(``tests/test_export_c.py`` measures the compiled C):

============================================================  =========  =========
realisation                                                   float64    float32
============================================================  =========  =========
``F`` and ``-C``, each balanced, in series (what is exported)  1.6e-12    1.2e-5
the stored ``K_impl`` (``F`` as a cascade of sections)         0          3.8e-5
one balanced realisation of ``K_impl`` (drops 5 of 34 states)  6.8e-8     6.6e-6
17 second-order sections, direct form II transposed            1.2e-12    2.5e-4
============================================================  =========  =========

One balanced ``K_impl`` leaves out five states of nearly cancelled poles and zeros and is then
not the loop's system to float64 precision; the sections lose those near cancellations when
their coefficients are rounded to float32. The compiled C of the exported form: 1.6e-12 and
1.1e-5 (docs/deployment.md). The two balanced stages cost ``n_F^2 + n_C^2 + 2 (n_F + n_C) + 2``
multiply-adds a sample (746 here; under 1 MFLOP/s at 1 kHz).
"""

from __future__ import annotations

import numpy as np
import control as ct

from ..analysis.freqresp import freqresp_points
from ..analysis.lti import ss_matrices
from ..synth.reduce import balanced_truncation

__all__ = ["balanced_realization", "compensator_stages", "ss_recursion", "cascade_recursion"]


def balanced_realization(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of the balanced realisation of the stable discrete SISO system ``sys``.

    The full-order square-root balanced truncation of :mod:`rrrvib.synth.reduce`. States whose
    Hankel singular value is below ``1e-14`` of the largest (uncontrollable or unobservable to
    rounding) are left out; the result must then still match the response of ``sys`` to
    ``1e-10`` of its peak on a grid up to Nyquist, else ``ValueError``. Unstable systems raise
    ``ValueError`` too.
    """
    sys = ct.ss(sys)
    if sys.nstates and np.any(np.abs(np.linalg.eigvals(np.asarray(sys.A, float))) >= 1.0):
        raise ValueError("poles on or outside the unit circle")
    bal, _ = balanced_truncation(sys, sys.nstates)
    if bal.nstates != sys.nstates:
        f = np.linspace(0.0, 0.5 / float(sys.dt), 2001)
        h, hb = freqresp_points(sys, f), freqresp_points(bal, f)
        if np.max(np.abs(hb - h)) > 1e-10 * np.max(np.abs(h)):
            raise ValueError(f"{sys.nstates - bal.nstates} of its {sys.nstates} states are "
                             "uncontrollable or unobservable and balancing them changes it")
    return ss_matrices(bal)


def compensator_stages(F_d, C_d) -> list[tuple]:
    """``[F, -C]`` as balanced ``(A, B, C, D)`` stages: ``u = (-C)(F y)`` is ``K_impl y``."""
    Af, Bf, Cf, Df = balanced_realization(F_d)
    Ac, Bc, Cc, Dc = balanced_realization(C_d)
    return [(Af, Bf, Cf, Df), (Ac, Bc, -Cc, -Dc)]


def ss_recursion(A, B, C, D, y, dtype=np.float64) -> np.ndarray:
    """Run ``u_k = C x_k + D y_k``, ``x_{k+1} = A x_k + B y_k`` from ``x_0 = 0`` in ``dtype``.

    With ``dtype=np.float32`` every coefficient, the input and every operation are float32
    (numpy rounds each product and sum), as on a target with a single-precision FPU; the
    order of the summations differs from a C loop, their rounding statistics do not.

    Parameters
    ----------
    A, B, C, D : array_like
        SISO state-space matrices (shapes ``(n, n), (n, 1), (1, n), (1, 1)``).
    y : array_like, shape (N,)
        Input sequence.

    Returns
    -------
    ndarray, shape (N,), float64
        The outputs (float32 values, exactly, for ``dtype=np.float32``).
    """
    A = np.asarray(A, dtype)
    n = A.shape[0]
    B = np.asarray(B, dtype).reshape(n)
    C = np.asarray(C, dtype).reshape(n)
    d = np.asarray(D, dtype).reshape(-1)[0]
    y = np.asarray(y, dtype).reshape(-1)
    x = np.zeros(n, dtype)
    u = np.empty(y.size, dtype)
    for k, yk in enumerate(y):
        u[k] = C @ x + d * yk
        x = A @ x + B * yk
    return u.astype(np.float64)


def cascade_recursion(stages, y, dtype=np.float64) -> np.ndarray:
    """:func:`ss_recursion` of each stage in turn, the output of one the input of the next."""
    for abcd in stages:
        y = ss_recursion(*abcd, y, dtype)
    return y
