"""The lightly damped modes of a model: natural frequency and damping of its complex poles."""

from __future__ import annotations

import numpy as np

from .lti import s_plane_poles

__all__ = ["mode_of", "pole_frequencies"]


def mode_of(G, freq_hint_hz: float) -> tuple[float, float]:
    """Natural frequency and damping of the complex pole pair of ``G`` nearest to a hint.

    Parameters
    ----------
    G : control LTI
        Continuous, or discrete (poles mapped by ``s = log(z) / dt``).
    freq_hint_hz : float
        The pair whose natural frequency is nearest to this [Hz] is taken.

    Returns
    -------
    freq_hz, zeta : float
        ``|p| / (2 pi)`` and ``-Re(p) / |p|`` of the pole ``p`` (upper half-plane).

    Raises
    ------
    ValueError
        When ``G`` has no complex pole pair.
    """
    p = s_plane_poles(G)
    p = p[p.imag > 1e-9]
    if not p.size:
        raise ValueError("no lightly damped (complex) pole pair")
    k = int(np.argmin(np.abs(np.abs(p) / (2 * np.pi) - freq_hint_hz)))
    wn = abs(p[k])
    return float(wn / (2 * np.pi)), float(-p[k].real / wn)


def pole_frequencies(sys) -> tuple[np.ndarray, np.ndarray]:
    """``(omega, sigma)``: ``|Im p|`` and ``|Re p|`` [rad/s] of every s-plane pole ``p``."""
    p = s_plane_poles(sys)
    return np.abs(p.imag), np.abs(p.real)
