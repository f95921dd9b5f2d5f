"""Resonances of a measured FRF: peaks of ``|H|`` that pass a prominence (half-power) test."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

__all__ = ["Resonance", "find_resonances", "half_power_zeta"]

#: a peak must stand this far above both neighbouring minima [dB]: the half-power test
PROMINENCE_DB = 3.0
#: a half-power band resolved by the lines spans at least this many line spacings
RESOLVED_LINES = 3


@dataclass(frozen=True)
class Resonance:
    """One peak of ``|H|``.

    ``freq_hz`` is the peak line, ``zeta_hp`` the half-power estimate
    ``(f_2 - f_1) / (2 f_0)`` (NaN when the lines do not resolve the half-power band),
    ``prominence_db`` its height above the higher of the two neighbouring minima.
    """

    freq_hz: float
    zeta_hp: float
    prominence_db: float


def half_power_zeta(freq_hz, mag, i: int, *, lines: int = RESOLVED_LINES) -> float:
    """Half-power damping estimate at the peak line ``i`` of ``mag`` (linear magnitude).

    The half-power frequencies ``f_1 < f_0 < f_2`` are where ``mag`` falls to
    ``mag[i] / sqrt(2)`` on either side (linear interpolation between lines), and
    ``zeta = (f_2 - f_1) / (2 f_0)``. NaN when either crossing is missing or the band
    ``f_2 - f_1`` spans fewer than ``lines`` line spacings (not resolved).
    """
    f = np.asarray(freq_hz, float)
    m = np.asarray(mag, float)
    level = m[i] / np.sqrt(2.0)
    cross = []
    for step in (-1, 1):
        j = i
        while 0 <= j + step < m.size and m[j + step] > level:
            j += step
        k = j + step
        if not 0 <= k < m.size:
            return np.nan
        # between line j (above the level) and line k (at or below it)
        t = (m[j] - level) / (m[j] - m[k])
        cross.append(f[j] + t * (f[k] - f[j]))
    f1, f2 = cross
    spacing = np.median(np.diff(f[max(0, i - 3):i + 4])) if m.size > 1 else np.inf
    if f2 - f1 < lines * spacing:
        return np.nan
    return float((f2 - f1) / (2 * f[i]))


def find_resonances(freq_hz, H, *, rel_sigma=None, prominence_db: float = PROMINENCE_DB):
    """Resonances of an FRF: the peaks of ``|H|`` that pass the half-power test.

    Parameters
    ----------
    freq_hz : array_like, shape (nf,)
        Increasing frequencies of the (reliable) lines [Hz].
    H : array_like, shape (nf,)
        FRF on those lines.
    rel_sigma : array_like, shape (nf,), optional
        Relative standard deviation ``sigma / |H|`` of each line; a peak must then also stand
        above ``20 log10(1 + 3 sigma)`` of its line's noise, twice (peak and minimum).
    prominence_db : float
        Least prominence [dB]; the default 3 dB is the half-power test: ``|H|`` falls below
        ``|H(f_0)| / sqrt(2)`` on both sides of the peak before it rises to another, higher one.

    Returns
    -------
    list of Resonance
        Ascending in frequency.

    Notes
    -----
    Lightly damped modes separated by more than their half-power bandwidths appear as such
    peaks; a weak mode on the flank of a strong one may not, and is found by the order scan
    of :func:`rrrvib.ident.fitting._fit_config` in the residual of the fit instead.
    """
    f = np.asarray(freq_hz, float)
    mag = np.abs(np.asarray(H))
    if f.size < 3:
        return []
    db = 20 * np.log10(np.maximum(mag, 1e-300))
    idx, props = find_peaks(db, prominence=prominence_db)
    out = []
    for i, prom in zip(idx, props["prominences"]):
        if rel_sigma is not None:
            noise_db = 20 * np.log10(1 + 3 * float(np.asarray(rel_sigma)[i]))
            if prom < prominence_db + 2 * noise_db:
                continue
        out.append(Resonance(float(f[i]), half_power_zeta(f, mag, int(i)), float(prom)))
    return out
