"""A compensator judged on a measured FRF: the loop ``L = -P K`` on the FRF's own lines.

Stability by the Nyquist criterion on every line, margins and ``|S|`` on the reliable ones,
``|S|`` at the FRF's own mode (the peak of ``|P|`` near the model's mode), against the
``[specs]`` limits (:func:`rrrvib.analysis.judge.judge_loop`).

Where the lines are too far apart for the Nyquist count (``1 + L`` turns by 90 degrees or more
between two lines, as at a resonance narrower than the line spacing) and the identified model
of the same FRF is given, the gap is filled by the model's shape: between two lines
``P(f) = G(f) c(f)``, ``c = P / G`` interpolated in log-magnitude and phase from its values
on the two lines (:func:`refined_loop`). A gap is filled only when ``c`` changes by at most
:data:`RATIO_STEP_DB_MAX` and :data:`RATIO_STEP_DEG_MAX` across it (the model follows the
measurement there); margins and ``|S|`` stay judged on the measured lines alone.
"""

from __future__ import annotations

import numpy as np

from .freqresp import freqresp_points
from .judge import judge_loop
from .loop import loop_points
from .margins import sensitivity_at_db
from .nyquist import nyquist_check, worst_step

__all__ = ["measured_mode_hz", "judge_measured", "refined_loop", "configuration_models",
           "failed_checks", "unresolved_nyquist"]

#: gaps where ``1 + L`` turns by more than this between two lines are filled [rad]
REFINE_STEP_RAD = np.pi / 4
#: points put into a filled gap
REFINE_POINTS = 64
#: largest change of ``c = P / G`` across a filled gap [dB] and [deg]
RATIO_STEP_DB_MAX = 3.0
RATIO_STEP_DEG_MAX = 30.0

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
                   reliable=None, n_open_loop_unstable: int = 0,
                   model=None) -> tuple[dict, np.ndarray]:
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
    model : control LTI, optional
        The identified model of this FRF (continuous): fills the gaps the Nyquist count cannot
        resolve on the lines alone (:func:`refined_loop`).

    Returns
    -------
    row : dict
        :func:`rrrvib.analysis.judge.judge_loop`'s row with ``mode_hz`` (the FRF's mode),
        ``s_at_mode_db`` there and ``nyquist_filled_gaps`` (the gaps filled by the model; the
        stability and ``nyquist_step_*`` are then those of the filled curve).
    L : ndarray
    """
    f = np.asarray(freq_hz, float)
    rel = np.ones(f.shape, bool) if reliable is None else np.asarray(reliable, bool)
    L = loop_points(P, f, K_impl)
    mode = measured_mode_hz(f, P, rel, mode_ref_hz)
    row = judge_loop(name, f, L, specs, n_open_loop_unstable=n_open_loop_unstable,
                     reliable=rel, s_at_mode_db=sensitivity_at_db(f, L, mode, rel))
    row["nyquist_filled_gaps"] = 0
    if model is not None and not row["nyquist_resolved"]:
        f_all, L_all, n_filled = refined_loop(f, P, K_impl, model, rel)
        if n_filled:
            ny = nyquist_check(L_all, n_open_loop_unstable)
            k, step = worst_step(1.0 + L_all)
            row.update(stable=ny["stable"], encirclements=ny["encirclements"],
                       nyquist_resolved=ny["resolved"], nyquist_filled_gaps=n_filled,
                       nyquist_step_hz=(float(f_all[max(k, 0)]),
                                        float(f_all[min(k + 1, f_all.size - 1)])),
                       nyquist_step_deg=float(np.degrees(step)))
            row["checks"]["stable"] = ny["stable"]
    sm = row["s_at_mode_db"]
    row["checks"]["s_at_mode_db"] = None if np.isnan(sm) else bool(sm <= specs.s_at_mode_max_db)
    row["passed"] = bool(row["stable"] and all(v is not False for v in row["checks"].values()))
    row["mode_hz"] = mode
    return row, L


def configuration_models(fits, n_cfg: int, G_nom=None) -> list:
    """The model that fills the Nyquist gaps of each of ``n_cfg`` measured FRFs: the
    configuration's own fit when ``fits`` holds one per configuration, else ``G_nom``."""
    fits = list(fits or [])
    return fits if len(fits) == n_cfg else [G_nom] * n_cfg


def refined_loop(freq_hz, P, K_impl, model, reliable=None):
    """``L`` on the lines and inside the gaps where ``1 + L`` turns too far to be counted.

    Parameters
    ----------
    freq_hz, P : array_like
        The FRF's lines [Hz] and values.
    K_impl : control LTI
        Implemented compensator (``u = K_impl y``).
    model : control LTI
        The identified model of the FRF (continuous).
    reliable : array_like of bool, optional
        Only gaps between two reliable lines are filled.

    Returns
    -------
    f_all : ndarray
        The lines and the points put between them, increasing.
    L_all : ndarray
        ``L`` there: measured on the lines, ``-K G c`` between them.
    n_filled : int
        The gaps filled: ``1 + L`` turns by more than :data:`REFINE_STEP_RAD` across them and
        ``c = P / G`` changes by at most :data:`RATIO_STEP_DB_MAX` and
        :data:`RATIO_STEP_DEG_MAX`.
    """
    f = np.asarray(freq_hz, float)
    P = np.asarray(P, complex)
    rel = np.ones(f.shape, bool) if reliable is None else np.asarray(reliable, bool)
    L = loop_points(P, f, K_impl)
    v = 1.0 + L
    turn = np.abs(np.angle(v[1:] / v[:-1]))
    G = freqresp_points(model, f)
    ok = np.isfinite(G) & (np.abs(G) > 0)
    c = np.where(ok, P / np.where(ok, G, 1.0), np.nan)
    dc = c[1:] / c[:-1]
    fill = (turn > REFINE_STEP_RAD) & rel[1:] & rel[:-1] & ok[1:] & ok[:-1] \
        & (np.abs(20.0 * np.log10(np.abs(dc))) <= RATIO_STEP_DB_MAX) \
        & (np.abs(np.degrees(np.angle(dc))) <= RATIO_STEP_DEG_MAX)
    gaps = np.flatnonzero(fill)
    if not gaps.size:
        return f, L, 0
    t = np.linspace(0.0, 1.0, REFINE_POINTS + 2)[1:-1]
    f_in = (f[gaps, None] + t[None, :] * (f[gaps + 1] - f[gaps])[:, None]).ravel()
    log_c = np.log(c[gaps])[:, None] + t[None, :] * np.log(dc[gaps])[:, None]
    P_in = freqresp_points(model, f_in) * np.exp(log_c.ravel())
    f_all = np.concatenate([f, f_in])
    L_all = np.concatenate([L, loop_points(P_in, f_in, K_impl)])
    order = np.argsort(f_all, kind="stable")
    return f_all[order], L_all[order], int(gaps.size)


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
