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

__all__ = ["measured_mode_hz", "judge_measured", "failed_checks", "unresolved_nyquist"]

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
                   else unresolved_nyquist(row))
    c = row["checks"]
    if c.get("pm_deg") is False:
        out.append(f"PM {row['pm_deg']:.1f} deg < {specs.pm_min_deg:g}")
    if c.get("s_at_mode_db") is False:
        out.append(f"|S| at {row['mode_hz']:.1f} Hz {row['s_at_mode_db']:.1f} dB > "
                   f"{specs.s_at_mode_max_db:g}")
    if c.get("s_max_db") is False:
        out.append(f"max |S| {row['s_max_db']:.1f} dB > {specs.s_max_db:g}")
    return out


def unresolved_nyquist(row: dict) -> str:
    """Why the FRF's lines cannot count the encirclements of ``-1``, and what to measure.

    ``1 + L`` turning by more than 90 degrees between two lines (a resonance narrower than the
    line spacing where ``|L|`` is large) needs finer lines there; at either end of the FRF the
    curve must be near the real axis to be closed, else the FRF must reach nearer 0 Hz or the
    Nyquist frequency.
    """
    f_a, f_b = row.get("nyquist_step_hz", (np.nan, np.nan))
    step = row.get("nyquist_step_deg", np.nan)
    head = "stability not resolved (Nyquist)"
    if not np.isfinite(step) or not np.isfinite(f_a):
        return head
    if f_a == f_b:
        return (f"{head}: the FRF ends at {f_a:.1f} Hz with 1 + L {step / 2:.0f} deg off the "
                "real axis; measure a band reaching nearer 0 Hz and the Nyquist frequency "
                "([identify] f_min_hz, f_max_hz)")
    return (f"{head}: 1 + L turns by {step:.0f} deg between the lines at {f_a:.1f} and "
            f"{f_b:.1f} Hz; measure finer lines there (a longer record or excitation period)")
