"""Closed-loop checks of the vibration compensator on frequency points (Figs. 10-11).

The compensator is implemented as ``u = K y`` (``u`` the force ``3f_y`` [N], ``y`` the
accelerometer output ``3p''_y`` [m/s^2]) around the plant ``P = 3p''_y / 3f_y``, so the loop
gain in the usual negative-feedback form is ``L = -P K`` and the sensitivity is
``S = 1 / (1 + L) = 1 / (1 - P K)``.

``P`` is either a parametric model (evaluated at ``s = j 2 pi f`` for a continuous model, at
``z = exp(j 2 pi f / fs)`` for a discrete one) or a measured, nonparametric FRF on its own
frequency lines; ``K`` is always the discrete implemented compensator, evaluated on the unit
circle. Everything here works on the complex points ``L(f)`` so that a model and a measurement
are judged by the same code.
"""

from __future__ import annotations

import numpy as np
import control as ct

from ..freqresp import freqresp_points, is_discrete as _is_discrete, ss_matrices as _ss_mats
from ..synth.margins import (encirclements, loop_margins as _margins, loop_points,
                             nyquist_resolved, sensitivity_at_db)

__all__ = ["freqresp_points", "open_loop_points", "encirclements", "nyquist_check",
           "loop_margins", "s_at_db", "judge_loop", "loop_grid_hz", "parametric_loop",
           "closed_loop_poles", "count_unstable_poles"]


def open_loop_points(P_points, K, freq_hz) -> np.ndarray:
    """Loop gain ``L = -P K`` on frequency points (``K`` discrete, ``u = K y``).

    Parameters
    ----------
    P_points : array_like, complex, shape (nf,)
        Plant response on ``freq_hz`` (model or measured FRF).
    K : control.StateSpace
        Discrete implemented compensator.
    freq_hz : array_like, shape (nf,)

    Returns
    -------
    ndarray, complex, shape (nf,)
        :func:`rrrvib.synth.margins.loop_points` (the loop synth verifies with).
    """
    return loop_points(P_points, freq_hz, K)


def count_unstable_poles(sys) -> int:
    """Poles outside the unit circle (discrete) or in the closed right half-plane (continuous)."""
    A = _ss_mats(sys)[0]
    if A.size == 0:
        return 0
    lam = np.linalg.eigvals(A)
    if _is_discrete(sys):
        return int(np.sum(np.abs(lam) >= 1.0))
    return int(np.sum(lam.real >= 0.0))


def nyquist_check(L, n_open_loop_unstable: int = 0) -> dict:
    """Closed-loop stability from the Nyquist curve of ``L`` on frequency points.

    Parameters
    ----------
    L : array_like, complex, shape (nf,)
        Loop gain on increasing frequencies spanning (nearly) 0 to the Nyquist frequency.
    n_open_loop_unstable : int
        Open-loop poles outside the unit circle (0 for the PD-held robot and a stable ``K``).

    Returns
    -------
    dict
        ``stable`` (bool), ``encirclements`` (counter-clockwise, full contour),
        ``n_closed_loop_unstable`` (``P - N``), ``resolved`` (the grid resolves the curve),
        ``max_step_deg``.
    """
    n, step, resid = encirclements(1.0 + np.asarray(L, complex))
    z = int(n_open_loop_unstable) - n
    resolved = nyquist_resolved(step, resid)
    return {"stable": bool(z == 0 and resolved), "encirclements": n,
            "n_closed_loop_unstable": z, "resolved": resolved,
            "max_step_deg": float(np.degrees(step))}


def loop_margins(freq_hz, L, reliable=None) -> dict:
    """Phase, gain and modulus margins and the sensitivity peak from frequency points of ``L``.

    :func:`rrrvib.synth.margins.loop_margins` on the points (the figures synth verifies with),
    as a row: ``pm_deg`` the smallest phase distance ``180 - |arg L|`` to ``-1`` over the judged
    gain crossings (``inf`` when ``|L|`` never reaches 1, ``nan`` when every crossing lies on
    unreliable lines), ``pm_hz``; ``gm_db`` the gain margin of smallest magnitude over the
    phase crossings (``-20 log10 |L|``: positive when the gain may grow, negative when a gain
    *decrease* destabilises), ``gm_hz``; ``mm`` ``min |1 + L|``; ``s_max_db``, ``s_max_hz``;
    ``n_gain_crossings``.

    Notes
    -----
    A loop around a resonance crosses ``|L| = 1`` several times and may lose stability by a
    phase error of either sign, so each crossing contributes the phase distance
    ``180 - |arg L|`` between ``L`` and ``-1`` (Kostic, de Jager & Steinbuch report the 30 deg
    of Fig. 10 this way).
    """
    m = _margins(np.asarray(L, complex), np.asarray(freq_hz, float), reliable=reliable)
    return {"pm_deg": abs(m.pm_deg), "pm_hz": m.pm_freq_hz, "gm_db": m.gm_db,
            "gm_hz": m.gm_freq_hz, "mm": m.modulus_margin, "s_max_db": m.s_max_db,
            "s_max_hz": m.s_max_freq_hz, "n_gain_crossings": int(m.crossover_freqs_hz.size)}


def s_at_db(freq_hz, L, f0, reliable=None):
    """``20 log10 |S(f0)|`` between the two lines around ``f0``
    (:func:`rrrvib.synth.margins.sensitivity_at_db`)."""
    return sensitivity_at_db(freq_hz, L, f0, reliable)


def judge_loop(name, freq_hz, L, opts, *, n_open_loop_unstable=0, reliable=None,
               s_at_mode_db=None) -> dict:
    """One row of the validation table: stability, margins, |S| and pass/fail.

    Parameters
    ----------
    name : str
    freq_hz, L : array_like
        Frequency points and loop gain ``-P K``.
    opts : ValidateOptions
        Thresholds ``pm_min_deg``, ``s_at_mode_max_db``, ``s_max_db`` and ``mode_hz``.
    n_open_loop_unstable : int
    reliable : array_like of bool, optional
        Lines that may be judged (see :func:`loop_margins`); stability uses every line.
    s_at_mode_db : float, optional
        Exact ``|S(mode_hz)|`` in dB when known (parametric loop); else interpolated.

    Returns
    -------
    dict
        ``name``, ``stable``, ``encirclements``, ``nyquist_resolved``, ``pm_deg``, ``pm_hz``,
        ``gm_db``, ``gm_hz``, ``mm``, ``s_at_mode_db``, ``s_max_db``, ``s_max_hz``,
        ``n_gain_crossings``, ``checks`` (metric -> True / False / None for not judged),
        ``passed`` (stable and no judged check failed).
    """
    f = np.asarray(freq_hz, float)
    L = np.asarray(L, complex)
    ny = nyquist_check(L, n_open_loop_unstable)
    m = loop_margins(f, L, reliable)
    s_mode = s_at_db(f, L, opts.mode_hz, reliable) if s_at_mode_db is None else float(s_at_mode_db)

    def _le(v, thr):
        return None if np.isnan(v) else bool(v <= thr)

    checks = {
        "stable": ny["stable"],
        "pm_deg": None if np.isnan(m["pm_deg"]) else bool(m["pm_deg"] >= opts.pm_min_deg),
        "s_at_mode_db": _le(s_mode, opts.s_at_mode_max_db),
        "s_max_db": _le(m["s_max_db"], opts.s_max_db),
    }
    passed = bool(ny["stable"] and all(v is not False for v in checks.values()))
    return {"name": name, "stable": ny["stable"], "encirclements": ny["encirclements"],
            "nyquist_resolved": ny["resolved"], "pm_deg": m["pm_deg"], "pm_hz": m["pm_hz"],
            "gm_db": m["gm_db"], "gm_hz": m["gm_hz"], "mm": m["mm"], "s_at_mode_db": s_mode,
            "s_max_db": m["s_max_db"], "s_max_hz": m["s_max_hz"],
            "n_gain_crossings": m["n_gain_crossings"], "checks": checks, "passed": passed}


def _pole_freqs(sys):
    """(omega_n, |sigma|) in rad/s of the poles of a system, continuous or discrete."""
    A = _ss_mats(sys)[0]
    if A.size == 0:
        return np.zeros(0), np.zeros(0)
    lam = np.linalg.eigvals(A)
    if _is_discrete(sys):
        lam = np.log(lam.astype(complex)) / sys.dt
    return np.abs(lam.imag), np.abs(lam.real)


def loop_grid_hz(systems, fs_hz, n_points=4000, f_min_hz=0.05) -> np.ndarray:
    """Frequency grid from 0 to ``fs/2`` resolving the lightly damped poles of ``systems``.

    A log-spaced base grid plus, for every pole ``-sigma + j omega``, 41 points
    ``omega + sigma tan(x)``, ``x in [-1.45, 1.45]`` (the half-power band in about 15 points).
    """
    nyq = fs_hz / 2.0
    parts = [np.array([0.0, nyq]), np.geomspace(f_min_hz, nyq, int(n_points))]
    x = np.tan(np.linspace(-1.45, 1.45, 41))
    for sys in systems:
        w, sig = _pole_freqs(sys)
        for wi, si in zip(w, sig):
            if wi <= 0 or wi / (2 * np.pi) >= nyq:
                continue
            parts.append((wi + max(si, 1e-6 * wi) * x) / (2 * np.pi))
    f = np.concatenate(parts)
    f = np.unique(f[(f >= 0) & (f <= nyq)])
    return f


def parametric_loop(P, K, fs_hz, n_points=4000, max_refine=12):
    """``L = -P K`` of a parametric plant on a grid refined until the Nyquist curve is resolved.

    Parameters
    ----------
    P : control LTI (SISO)
        Continuous plant (evaluated at ``j omega``, as the measured FRFs are) or discrete.
    K : control.StateSpace
        Discrete implemented compensator.
    fs_hz : float
    n_points : int
        Base grid size.
    max_refine : int
        Rounds of midpoint insertion where the phase of ``1 + L`` steps by more than 20 deg.

    Returns
    -------
    freq_hz, L : ndarray
    """
    f = loop_grid_hz([P, K], fs_hz, n_points)

    def _L(fr):
        return -freqresp_points(P, fr) * freqresp_points(K, fr)

    L = _L(f)
    for _ in range(max_refine):
        v = 1.0 + L
        bad = np.nonzero(np.abs(np.angle(v[1:] / v[:-1])) > np.radians(20.0))[0]
        if bad.size == 0:
            break
        fm = 0.5 * (f[bad] + f[bad + 1])
        f = np.concatenate([f, fm])
        L = np.concatenate([L, _L(fm)])
        order = np.argsort(f)
        f, L = f[order], L[order]
    return f, L


def closed_loop_poles(P, K) -> np.ndarray:
    """Poles of the discrete loop ``y = P u + d``, ``u = K y`` (``P`` discrete, same ``dt``)."""
    cl = ct.feedback(ct.ss(P), ct.ss(K), sign=1)
    A = _ss_mats(cl)[0]
    return np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
