"""The verdict on a loop: stability, margins and ``|S|`` against acceptance limits (one row of
the validation table)."""

from __future__ import annotations

import numpy as np

from .margins import loop_margins, sensitivity_at_db
from .nyquist import nyquist_check, worst_step

__all__ = ["margins_row", "judge_loop"]


def margins_row(freq_hz, L, reliable=None) -> dict:
    """Phase, gain and modulus margins and the sensitivity peak from frequency points of ``L``.

    :func:`rrrvib.analysis.margins.loop_margins` on the points (the figures synth verifies
    with), as a row: ``pm_deg`` the smallest phase distance ``180 - |arg L|`` to ``-1`` over
    the judged gain crossings (``inf`` when ``|L|`` never reaches 1, ``nan`` when every crossing
    lies on unreliable lines), ``pm_hz``; ``gm_db`` the gain margin of smallest magnitude over
    the phase crossings (``-20 log10 |L|``: positive when the gain may grow, negative when a
    gain *decrease* destabilises), ``gm_hz``; ``mm`` ``min |1 + L|``; ``s_max_db``,
    ``s_max_hz``; ``n_gain_crossings``.

    Notes
    -----
    A loop around a resonance crosses ``|L| = 1`` several times and may lose stability by a
    phase error of either sign, so each crossing contributes the phase distance
    ``180 - |arg L|`` between ``L`` and ``-1`` (Kostic, de Jager & Steinbuch report the 30 deg
    of Fig. 10 this way).
    """
    m = loop_margins(np.asarray(L, complex), np.asarray(freq_hz, float), reliable=reliable)
    return {"pm_deg": abs(m.pm_deg), "pm_hz": m.pm_freq_hz, "gm_db": m.gm_db,
            "gm_hz": m.gm_freq_hz, "mm": m.modulus_margin, "s_max_db": m.s_max_db,
            "s_max_hz": m.s_max_freq_hz, "n_gain_crossings": int(m.crossover_freqs_hz.size)}


def judge_loop(name, freq_hz, L, opts, *, n_open_loop_unstable=0, reliable=None,
               s_at_mode_db=None) -> dict:
    """One row of the validation table: stability, margins, |S| and pass/fail.

    Parameters
    ----------
    name : str
    freq_hz, L : array_like
        Frequency points and loop gain ``-P K``.
    opts : object
        Limits ``pm_min_deg``, ``s_at_mode_max_db``, ``s_max_db`` and the mode ``mode_hz`` as
        attributes (e.g. :class:`rrrvib.specs.Specs`, the ``[specs]`` table).
    n_open_loop_unstable : int
    reliable : array_like of bool, optional
        Lines that may be judged (see :func:`margins_row`); stability uses every line.
    s_at_mode_db : float, optional
        Exact ``|S(mode_hz)|`` in dB when known (parametric loop); else interpolated
        (:func:`rrrvib.analysis.margins.sensitivity_at_db`).

    Returns
    -------
    dict
        ``name``, ``stable``, ``encirclements``, ``nyquist_resolved``, ``pm_deg``, ``pm_hz``,
        ``gm_db``, ``gm_hz``, ``mm``, ``s_at_mode_db``, ``s_max_db``, ``s_max_hz``,
        ``n_gain_crossings``, ``nyquist_step_hz`` (the lines ``(f_a, f_b)`` between which
        ``1 + L`` turns the most, ``f_a = f_b`` at a closure to the real axis at either end)
        and ``nyquist_step_deg``, ``checks`` (metric -> True / False / None for not judged),
        ``passed`` (stable and no judged check failed).
    """
    f = np.asarray(freq_hz, float)
    L = np.asarray(L, complex)
    ny = nyquist_check(L, n_open_loop_unstable)
    m = margins_row(f, L, reliable)
    s_mode = (sensitivity_at_db(f, L, opts.mode_hz, reliable) if s_at_mode_db is None
              else float(s_at_mode_db))

    def _le(v, thr):
        return None if np.isnan(v) else bool(v <= thr)

    checks = {
        "stable": ny["stable"],
        "pm_deg": None if np.isnan(m["pm_deg"]) else bool(m["pm_deg"] >= opts.pm_min_deg),
        "s_at_mode_db": _le(s_mode, opts.s_at_mode_max_db),
        "s_max_db": _le(m["s_max_db"], opts.s_max_db),
    }
    passed = bool(ny["stable"] and all(v is not False for v in checks.values()))
    k, step = worst_step(1.0 + L)
    k_a, k_b = (max(k, 0), min(k + 1, f.size - 1)) if f.size else (0, 0)
    step_hz = (float(f[k_a]), float(f[k_b])) if f.size else (np.nan, np.nan)
    return {"name": name, "stable": ny["stable"], "encirclements": ny["encirclements"],
            "nyquist_resolved": ny["resolved"], "pm_deg": m["pm_deg"], "pm_hz": m["pm_hz"],
            "gm_db": m["gm_db"], "gm_hz": m["gm_hz"], "mm": m["mm"], "s_at_mode_db": s_mode,
            "s_max_db": m["s_max_db"], "s_max_hz": m["s_max_hz"],
            "n_gain_crossings": m["n_gain_crossings"], "nyquist_step_hz": step_hz,
            "nyquist_step_deg": float(np.degrees(step)), "checks": checks, "passed": passed}
