"""The lightly damped modes of a model: natural frequency and damping of its complex poles."""

from __future__ import annotations

import numpy as np

from .lti import s_plane_poles

__all__ = ["mode_of", "dominant_mode", "other_resonances_hz", "neighbour_distance",
           "pole_frequencies", "ZETA_MAX"]

#: largest damping ratio of a pole pair counted as a resonance by :func:`dominant_mode`
ZETA_MAX = 0.3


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


def other_resonances_hz(G, mode_hz: float) -> np.ndarray:
    """Natural frequencies [Hz] of the resonances of ``G`` (complex pole pairs with damping
    ``<= ZETA_MAX``) more than 0.1 % from ``mode_hz``, increasing."""
    p = s_plane_poles(G)
    wn = np.abs(p)
    f = np.sort(wn[(p.imag > 0) & (-p.real <= ZETA_MAX * wn)] / (2 * np.pi))
    return f[np.abs(f / mode_hz - 1.0) > 1e-3]


def neighbour_distance(G, mode_hz: float) -> float:
    """Relative distance ``min |f_k / mode_hz - 1|`` from ``mode_hz`` to the nearest of
    :func:`other_resonances_hz`; ``inf`` when there is none."""
    rel = np.abs(other_resonances_hz(G, mode_hz) / mode_hz - 1.0)
    return float(np.min(rel)) if rel.size else float("inf")


def pole_frequencies(sys) -> tuple[np.ndarray, np.ndarray]:
    """``(omega, sigma)``: ``|Im p|`` and ``|Re p|`` [rad/s] of every s-plane pole ``p``."""
    p = s_plane_poles(sys)
    return np.abs(p.imag), np.abs(p.real)


def dominant_mode(G, band_hz) -> float:
    """Natural frequency [Hz] of the resonance of ``G`` with the highest peak in ``band_hz``.

    Parameters
    ----------
    G : control LTI (SISO, continuous)
    band_hz : (float, float)
        Band the resonance must lie in (the identification's lines).

    Returns
    -------
    float
        ``|p| / (2 pi)`` of the complex pole ``p`` (damping ``<= ZETA_MAX``) in the band
        maximising ``|G(j |p|)|``.

    Raises
    ------
    ValueError
        When ``G`` has no such pole pair in the band.
    """
    p = s_plane_poles(G)
    wn = np.abs(p)
    lo, hi = band_hz
    keep = (p.imag > 0) & (-p.real <= ZETA_MAX * wn) & (wn >= 2 * np.pi * lo) & \
        (wn <= 2 * np.pi * hi)
    if not np.any(keep):
        raise ValueError(f"no lightly damped resonance between {lo:g} and {hi:g} Hz")
    w = wn[keep]
    peaks = np.abs(np.asarray(G(1j * w)).reshape(-1))
    return float(w[int(np.argmax(peaks))] / (2 * np.pi))
