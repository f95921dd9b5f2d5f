"""The records the FRF estimators take: their shape, and the DFT lines of a frequency band."""

from __future__ import annotations

import numpy as np

__all__ = ["as_records", "band_lines"]


def as_records(x, name: str) -> np.ndarray:
    """``x`` (``(n,)``, ``(n, p)`` or ``(n_exp, n, p)``) as ``(n_exp, n, p)`` finite floats."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[None, :, None]
    elif x.ndim == 2:
        x = x[None]
    elif x.ndim != 3:
        raise ValueError(f"{name} must have shape (n,), (n, p) or (n_exp, n, p), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains non-finite values")
    return x


def band_lines(n: int, fs: float, f_min_hz: float | None, f_max_hz: float | None):
    """``(k, df)``: the DFT lines ``k`` of an ``n``-sample record at ``fs`` Hz within
    ``[f_min_hz, f_max_hz]`` (default: the first non-DC line to Nyquist) and the line spacing
    ``df = fs / n`` [Hz]."""
    nyq = n // 2
    df = fs / n
    k_lo = 1 if f_min_hz is None else max(0, int(np.ceil(f_min_hz / df - 1e-9)))
    k_hi = nyq if f_max_hz is None else min(nyq, int(np.floor(f_max_hz / df + 1e-9)))
    if k_hi < k_lo:
        raise ValueError(f"empty frequency range [{f_min_hz}, {f_max_hz}] Hz")
    return np.arange(k_lo, k_hi + 1), df
