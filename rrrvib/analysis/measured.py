"""A compensator judged on a measured FRF: the loop ``L = -P K`` on the FRF's own lines.

Stability by the Nyquist criterion on every line, margins and ``|S|`` on the reliable ones,
``|S|`` at the FRF's own mode (the peak of ``|P|`` near the model's mode), against the
``[specs]`` limits (:func:`rrrvib.analysis.judge.judge_loop`).
"""

from __future__ import annotations

import numpy as np

from .judge import judge_loop
from .loop import loop_points
from .margins import sensitivity_at_db

__all__ = ["measured_mode_hz", "judge_measured", "failed_checks"]

#: the FRF's own mode is sought within this relative distance of the model's
MODE_SEARCH_REL = 0.2


def measured_mode_hz(freq_hz, P, reliable, mode_ref_hz: float) -> float:
    """Peak of ``|P|`` on reliable lines within 20 % of ``mode_ref_hz`` (else ``mode_ref_hz``)."""
    f = np.asarray(freq_hz, float)
    sel = (np.asarray(reliable, bool) & (f >= (1 - MODE_SEARCH_REL) * mode_ref_hz)
           & (f <= (1 + MODE_SEARCH_REL) * mode_ref_hz))
    if not np.any(sel):
        return float(mode_ref_hz)
    idx = np.nonzero(sel)[0]
    return float(f[idx[int(np.argmax(np.abs(np.asarray(P)[idx])))]])


def judge_measured(name: str, freq_hz, P, K_impl, specs, *, mode_ref_hz: float,
                   reliable=None, n_open_loop_unstable: int = 0) -> tuple[dict, np.ndarray]:
    """The row of one measured FRF and its loop points.

    Parameters
    ----------
    name : str
    freq_hz, P : array_like
        The FRF's lines [Hz] and values.
    K_impl : control LTI
        Implemented compensator (``u = K_impl y``).
    specs : object
        ``pm_min_deg``, ``s_at_mode_max_db``, ``s_max_db`` (e.g. :class:`rrrvib.specs.Specs`).
    mode_ref_hz : float
        The model's mode; ``|S|`` is judged at the FRF's peak near it.
    reliable : array_like of bool, optional
        Lines on which margins and ``|S|`` are judged (default: every line).
    n_open_loop_unstable : int
        Unstable poles of the loop (those of ``K_impl`` for a stable plant).

    Returns
    -------
    row : dict
        :func:`rrrvib.analysis.judge.judge_loop`'s row with ``mode_hz`` (the FRF's mode) and
        ``s_at_mode_db`` there.
    L : ndarray
    """
    f = np.asarray(freq_hz, float)
    rel = np.ones(f.shape, bool) if reliable is None else np.asarray(reliable, bool)
    L = loop_points(P, f, K_impl)
    mode = measured_mode_hz(f, P, rel, mode_ref_hz)
    row = judge_loop(name, f, L, specs, n_open_loop_unstable=n_open_loop_unstable,
                     reliable=rel, s_at_mode_db=sensitivity_at_db(f, L, mode, rel))
    sm = row["s_at_mode_db"]
    row["checks"]["s_at_mode_db"] = None if np.isnan(sm) else bool(sm <= specs.s_at_mode_max_db)
    row["passed"] = bool(row["stable"] and all(v is not False for v in row["checks"].values()))
    row["mode_hz"] = mode
    return row, L


def failed_checks(row: dict, specs) -> list[str]:
    """The failed checks of a :func:`judge_measured` row in words, with value and limit."""
    out = []
    if not row["stable"]:
        out.append("unstable (Nyquist)" if row.get("nyquist_resolved", True)
                   else "stability not resolved (Nyquist)")
    c = row["checks"]
    if c.get("pm_deg") is False:
        out.append(f"PM {row['pm_deg']:.1f} deg < {specs.pm_min_deg:g}")
    if c.get("s_at_mode_db") is False:
        out.append(f"|S| at {row['mode_hz']:.1f} Hz {row['s_at_mode_db']:.1f} dB > "
                   f"{specs.s_at_mode_max_db:g}")
    if c.get("s_max_db") is False:
        out.append(f"max |S| {row['s_max_db']:.1f} dB > {specs.s_max_db:g}")
    return out
