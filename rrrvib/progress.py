"""The time a running stage still needs, estimated from its measured progress only.

A stage reports ``(done, total)`` after each unit of work (a batch of simulated records, a
time-domain experiment). The first unit also pays for one-off work (numba compiling the
simulator, the solvers' first import), so a rate measured over it overstates the time left
several times over (a 50 s stage used to start by announcing 2:57). :class:`RemainingTime`
therefore measures the rate from the end of the first unit on, and gives no estimate until
that rate rests on enough work: at least ``min_fraction`` of the total and ``min_elapsed_s``
seconds after the first unit.
"""

from __future__ import annotations

import time

__all__ = ["RemainingTime", "format_remaining"]


class RemainingTime:
    """Estimate of the seconds left in a job that reports ``(done, total)``.

    Parameters
    ----------
    clock : callable, optional
        Seconds of a monotonic clock (default :func:`time.monotonic`; tests pass their own).
    min_fraction : float, optional
        Share of ``total`` that must be done after the first unit before an estimate is given.
    min_elapsed_s : float, optional
        Seconds that must have passed since the first unit ended before an estimate is given.

    Examples
    --------
    >>> now = [0.0]
    >>> eta = RemainingTime(clock=lambda: now[0], min_fraction=0.1, min_elapsed_s=1.0)
    >>> eta.update(0, 10) is None                  # started
    True
    >>> now[0] = 30.0; eta.update(1, 10) is None   # first unit: 30 s, mostly compiling
    True
    >>> now[0] = 32.0; eta.update(2, 10)           # then 2 s per unit: 8 units left
    16.0
    """

    def __init__(self, clock=None, *, min_fraction: float = 0.1,
                 min_elapsed_s: float = 2.0):
        self.clock = clock or time.monotonic
        self.min_fraction = float(min_fraction)
        self.min_elapsed_s = float(min_elapsed_s)
        self._first: tuple[float, int] | None = None  # (time, done) when the first unit ended

    def update(self, done: int, total: int) -> float | None:
        """Record progress; return the estimated seconds left, or ``None`` while unknown."""
        now = self.clock()
        if done <= 0:
            return None
        if self._first is None:
            self._first = (now, done)
            return None
        t0, d0 = self._first
        if done >= total:
            return 0.0
        units, elapsed_s = done - d0, now - t0
        if units <= 0 or units < self.min_fraction * total or elapsed_s < self.min_elapsed_s:
            return None
        return (total - done) * elapsed_s / units


def format_remaining(seconds: float | None) -> str:
    """``"ETA 1:05"`` (``"ETA 1:02:05"`` past an hour), or ``"ETA --:--"`` while unknown."""
    if seconds is None:
        return "ETA --:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"ETA {h}:{m:02d}:{s:02d}" if h else f"ETA {m}:{s:02d}"
