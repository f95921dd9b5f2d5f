"""The frequency grid on which loops are evaluated."""

from __future__ import annotations

import numpy as np
import control as ct

from ..nyquist_fractions import GRID_TOP
from .lti import is_discrete
from .modes import pole_frequencies

__all__ = ["frequency_grid_hz"]


def _top_hz(sys) -> float:
    """Just below Nyquist for a discrete ``sys``; else a decade above its fastest pole."""
    if sys is not None and is_discrete(sys):
        return GRID_TOP / sys.dt
    poles = np.abs(sys.poles()) if sys is not None and sys.nstates else np.array([1.0])
    return 10.0 * max(np.max(poles), 1.0) / (2 * np.pi)


def frequency_grid_hz(systems=None, f_min_hz: float = 0.1, f_max_hz: float | None = None,
                      n: int = 4000, *, resolve_modes: bool = False) -> np.ndarray:
    """Logarithmic frequency grid [Hz], optionally resolving the lightly damped poles.

    Parameters
    ----------
    systems : control LTI, sequence of control LTI or None
        The models the grid is for.
    f_min_hz : float
        Lowest log-spaced frequency [Hz].
    f_max_hz : float, optional
        Highest frequency [Hz]. Default: the largest over ``systems`` of ``GRID_TOP / dt`` for a
        discrete model, ten times its fastest pole (at least 1 rad/s) for a continuous one.
    n : int
        Number of log-spaced points.
    resolve_modes : bool
        Add ``0``, ``f_max_hz`` and, for every pole ``-sigma + j omega`` of ``systems`` below
        ``f_max_hz``, 41 points ``omega + sigma tan(x)``, ``x in [-1.45, 1.45]`` (the
        half-power band in about 15 points); the result is sorted and unique.

    Returns
    -------
    ndarray, shape (n,) or longer with ``resolve_modes``
    """
    if systems is None or isinstance(systems, ct.LTI):
        systems = [] if systems is None else [systems]
    if f_max_hz is None:
        f_max_hz = max(_top_hz(s) for s in systems) if systems else _top_hz(None)
    f = np.geomspace(f_min_hz, f_max_hz, int(n))
    if not resolve_modes:
        return f
    parts = [np.array([0.0, f_max_hz]), f]
    x = np.tan(np.linspace(-1.45, 1.45, 41))
    for sys in systems:
        w, sig = pole_frequencies(sys)
        for wi, si in zip(w, sig):
            if wi <= 0 or wi / (2 * np.pi) >= f_max_hz:
                continue
            parts.append((wi + max(si, 1e-6 * wi) * x) / (2 * np.pi))
    f = np.concatenate(parts)
    return np.unique(f[(f >= 0) & (f <= f_max_hz)])
