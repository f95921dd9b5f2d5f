"""The sampling rate of a record from its time column, judged against the column's precision.

A time column printed with ``p`` significant digits (``%.6g``) or ``d`` decimal places
(``%.4f``) holds each time to half a unit of its last printed place (:func:`rounding`); it is
*uniform* when every step ``t[i] - t[i-1]`` equals the median step to within the rounding of
its two ends and of the median, and every time lies on the uniform grid ``t[0] + i dt`` to
within the rounding of ``t[0]``, ``t[i]`` and the estimate of ``dt``. A binary column
(``.mat``, ``.npy``, ``.npz``) is held to a few units of its floating-point type's rounding.

The rate returned is the shortest decimal number within the precision the column gives for
``1 / dt`` (1024 Hz, not the 1023.9986 Hz of the mean step, from a 6-digit column of 20 000
samples).
"""

from __future__ import annotations

import numpy as np

from ..errors import DataFormatError

__all__ = ["rounding", "sample_rate"]


#: fewest significant digits a %g-printed time column is taken to have
MIN_DIGITS = 6


def rounding(t: np.ndarray, precision: tuple[int, int, bool] | None) -> np.ndarray:
    """Bound of each time's rounding error [s].

    Parameters
    ----------
    t : ndarray
        Times [s].
    precision : (int, int, bool) or None
        A text column's ``(significant digits, decimal places, fixed)``
        (:meth:`rrrvib.excite.readers.Table.precision`); ``None`` for binary floating-point
        data.

    Notes
    -----
    A fixed-point column (``%.4f``) is rounded to half a unit of its last place. A ``%g``
    column shows fewer digits where a time is exact (``0``, ``0.5``, ``32.767``), so it is
    taken to have the most significant digits any of its times shows, and at least
    :data:`MIN_DIGITS`.
    """
    t = np.asarray(t, dtype=float)
    mag = np.abs(t)
    if precision is None:
        return 4 * np.finfo(float).eps * np.maximum(mag, np.max(mag))
    digits, places, fixed = precision
    if fixed:
        return np.full(t.shape, 0.5 * 10.0 ** (-float(places)))
    exponent = np.floor(np.log10(np.where(mag > 0, mag, 1.0)))
    q_sig = 0.5 * 10.0 ** (exponent - max(digits, MIN_DIGITS) + 1)
    return np.where(mag > 0, q_sig, 0.0)  # %g prints zero exactly


def _shortest(fs_hz: float, dt_s: float, err_s: float) -> float:
    """The decimal with fewest significant digits whose period is within ``err_s`` of ``dt_s``."""
    for n in range(1, 16):
        cand = float(f"{fs_hz:.{n}g}")
        if cand > 0 and abs(1.0 / cand - dt_s) <= err_s:
            return cand
    return fs_hz


def _rate_of(t: np.ndarray, q: np.ndarray) -> float:
    """The shortest rate within the rounding of a stretch ``t`` of uniform times."""
    step = (t[-1] - t[0]) / (t.size - 1)
    if not step > 0 or not np.all(np.diff(t) > 0):
        return 0.0
    return _shortest(1.0 / step, step, (q[0] + q[-1]) / (t.size - 1))


def sample_rate(t, precision, where: str, label: str = "column t") -> tuple[float, float]:
    """``(fs_hz, relative uncertainty)`` of a uniform time column, else :class:`DataFormatError`.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    precision : (int, int, bool) or None
        See :func:`rounding`.
    where : str
        Start of the message (the file).
    label : str
        The column in the message (``"column t"``).

    Raises
    ------
    DataFormatError
        Not strictly increasing, or a step (or the drift from the uniform grid) beyond the
        rounding: the message names the sample that breaks it and suggests ``fs_hz`` (the
        rate of the longer uniform stretch beside it).
    """
    t = np.asarray(t, dtype=float)
    n = t.size
    dt = np.diff(t)

    def suggest(i: int) -> str:
        part = t[:i] if i >= n - i else t[i:]
        fs = _rate_of(part, rounding(part, precision)) if part.size > 1 else 0.0
        return (f"set fs_hz = {fs:.9g} and time_column = \"\" in the manifest to ignore it"
                if fs > 0 else "set fs_hz and time_column = \"\" in the manifest to ignore it")

    if n < 2 or np.any(dt <= 0):
        bad = int(np.argmax(dt <= 0)) + 1 if n >= 2 else 0
        raise DataFormatError(f"{where}: {label} is not strictly increasing (sample {bad}); "
                              f"{suggest(bad)}")
    q = rounding(t, precision)
    step = (t[-1] - t[0]) / (n - 1)
    step_err = (q[0] + q[-1]) / (n - 1)
    digits = ("the floating-point rounding" if precision is None else
              f"its {precision[1]} decimal places" if precision[2] else
              f"its {max(precision[0], MIN_DIGITS)} significant digits")
    slack = 1e-9 * step
    # the median step is off the true one by at most the rounding of two times
    typical = float(np.median(dt))
    tol_step = q[1:] + q[:-1] + 2 * np.max(q) + slack
    off = np.abs(dt - typical) > tol_step
    if off.any():
        i = int(np.argmax(off)) + 1
        raise DataFormatError(
            f"{where}: non-uniform sampling: {label} steps {dt[i - 1]:.6g} s at sample {i}, "
            f"elsewhere {typical:.6g} s (uniform to {digits}: ±{tol_step[i - 1]:.2g} s); "
            f"{suggest(i)}")
    drift = np.abs(t - t[0] - step * np.arange(n))
    tol_grid = q + q[0] + step_err * np.arange(n) + slack
    off = drift > tol_grid
    if off.any():
        i = int(np.argmax(off))
        raise DataFormatError(
            f"{where}: non-uniform sampling: {label} drifts {drift[i]:.3g} s off the uniform "
            f"grid at sample {i} (uniform to {digits}); {suggest(i)}")
    if step_err > 0.01 * step:
        raise DataFormatError(f"{where}: {label} is printed too coarsely to give the sampling "
                              f"rate ({digits}); {suggest(n)}")
    return _shortest(1.0 / step, step, step_err), step_err / step + 1e-12
