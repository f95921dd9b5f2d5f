"""The sampling rate of a record from its time column, judged against the column's precision.

A time column printed with ``p`` significant digits (``%.6g``) or ``d`` decimal places
(``%.4f``) holds each time to half a unit of its last printed place; it is *uniform* when every
step ``t[i] - t[i-1]`` equals the median step to within the rounding of its two ends and of
the median, and every
time lies on the uniform grid ``t[0] + i dt`` to within the rounding of ``t[0]``, ``t[i]`` and
the estimate of ``dt``. A binary column (``.mat``, ``.npy``, ``.npz``) is held to a few units
of its floating-point type's rounding.

The rate returned is the shortest decimal number within the precision the column gives for
``1 / dt`` (1024 Hz, not 1024.0037 Hz, from a 6-digit column).
"""

from __future__ import annotations

import numpy as np

from ..errors import DataFormatError

__all__ = ["rounding", "sample_rate"]


def rounding(t: np.ndarray, precision: tuple[int, int] | None) -> np.ndarray:
    """Bound of each time's rounding error [s].

    Parameters
    ----------
    t : ndarray
        Times [s].
    precision : (int, int) or None
        ``(significant digits, decimal places)`` printed in a text column (the most any of
        its numbers shows); ``None`` for binary floating-point data.
    """
    t = np.asarray(t, dtype=float)
    mag = np.abs(t)
    if precision is None:
        return 4 * np.finfo(float).eps * np.maximum(mag, np.max(mag))
    digits, places = precision
    with np.errstate(divide="ignore"):
        exponent = np.floor(np.log10(np.where(mag > 0, mag, 1.0)))
    q_sig = np.where(mag > 0, 0.5 * 10.0 ** (exponent - max(digits, 1) + 1), 0.0)
    q_fix = 0.5 * 10.0 ** (-float(places))
    return np.maximum(q_sig, q_fix)


def _shortest(fs_hz: float, dt_s: float, err_s: float) -> float:
    """The decimal with fewest significant digits whose period is within ``err_s`` of ``dt_s``."""
    for n in range(1, 16):
        cand = float(f"{fs_hz:.{n}g}")
        if cand > 0 and abs(1.0 / cand - dt_s) <= err_s:
            return cand
    return fs_hz


def sample_rate(t, precision, where: str, column: str = "t") -> tuple[float, float]:
    """``(fs_hz, relative uncertainty)`` of a uniform time column, else :class:`DataFormatError`.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    precision : (int, int) or None
        See :func:`rounding`.
    where : str
        Start of the message (the file).
    column : str
        The column's name in the message.

    Raises
    ------
    DataFormatError
        Not strictly increasing, or a step (or the drift from the uniform grid) beyond the
        rounding: the message names the sample that breaks it and suggests ``fs_hz``.
    """
    t = np.asarray(t, dtype=float)
    n = t.size
    dt = np.diff(t)
    if n < 2 or np.any(dt <= 0):
        bad = int(np.argmax(dt <= 0)) + 1 if n >= 2 else 0
        raise DataFormatError(f"{where}: column {column} is not strictly increasing (sample "
                              f"{bad}); set fs_hz and time_column = \"\" in the manifest to "
                              "ignore it")
    q = rounding(t, precision)
    step = (t[-1] - t[0]) / (n - 1)
    step_err = (q[0] + q[-1]) / (n - 1)
    digits = "the floating-point rounding" if precision is None else \
        f"its {precision[0]} printed digits"
    slack = 1e-9 * step
    # the median step is off the true one by at most the rounding of two times
    typical = float(np.median(dt))
    guess = _shortest(1.0 / typical, typical, 2 * float(np.max(q)) + slack)
    suggest = f"set fs_hz = {guess:.9g} and time_column = \"\" in the manifest to ignore it"
    tol_step = q[1:] + q[:-1] + 2 * np.max(q) + slack
    off = np.abs(dt - typical) > tol_step
    if off.any():
        i = int(np.argmax(off)) + 1
        raise DataFormatError(
            f"{where}: non-uniform sampling: column {column} steps {dt[i - 1]:.6g} s at sample "
            f"{i}, elsewhere {typical:.6g} s (uniform to {digits}: ±{tol_step[i - 1]:.2g} s); "
            f"{suggest}")
    drift = np.abs(t - t[0] - step * np.arange(n))
    tol_grid = q + q[0] + step_err * np.arange(n) + slack
    off = drift > tol_grid
    if off.any():
        i = int(np.argmax(off))
        raise DataFormatError(
            f"{where}: non-uniform sampling: column {column} drifts {drift[i]:.3g} s off the "
            f"uniform grid at sample {i} (uniform to {digits}); {suggest}")
    if step_err > 0.01 * step:
        raise DataFormatError(f"{where}: column {column} is printed too coarsely to give the "
                              f"sampling rate ({digits}); {suggest}")
    fs = 1.0 / step
    rel = step_err / step + 1e-12
    return _shortest(fs, step, step_err), rel
