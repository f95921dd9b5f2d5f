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
    from ..synth.margins import loop_points

    return loop_points(P_points, freq_hz, K)


def encirclements(one_plus_L) -> tuple[int, float, float]:
    """Counter-clockwise encirclements of the origin by ``1 + L`` on the full Nyquist contour.

    Parameters
    ----------
    one_plus_L : array_like, complex, shape (nf,)
        ``1 + L`` on increasing frequencies from (near) 0 to (near) the Nyquist frequency.

    Returns
    -------
    n_ccw : int
        Encirclements over ``theta in [-pi, pi]``, twice the winding over ``[0, pi]`` by
        conjugate symmetry.
    max_step_rad : float
        Largest phase increment of ``1 + L`` between neighbouring points; above ``pi / 2`` the
        grid does not resolve the curve and the count may be wrong.
    residual : float
        Distance of the winding over ``[0, pi]`` (in units of ``pi``) from an integer.

    Notes
    -----
    The curve of a real system is real at ``theta = 0`` and ``theta = pi``. When a grid does not
    reach these points, each end is closed to the real axis on the side where it lies (to the
    positive real axis whenever ``Re(1 + L) > 0`` there, the usual case with ``|L| < 1`` at the
    ends). The half-contour winding ``Delta arg / pi`` is then an integer ``N`` and the argument
    principle gives ``Z = P - N`` closed-loop poles outside the unit circle for ``P`` unstable
    open-loop poles (e.g. Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2005,
    Thm. 4.9, for the discrete contour).
    """
    v = np.asarray(one_plus_L, complex)
    if v.size < 2 or np.any(v == 0):
        return 0, np.inf, np.inf
    steps = np.angle(v[1:] / v[:-1])

    def _to_axis(z):
        return 0.0 if z.real >= 0 else np.pi

    start = np.angle(v[0] * np.exp(-1j * _to_axis(v[0])))     # from the axis to v[0]
    end = np.angle(np.exp(1j * _to_axis(v[-1])) / v[-1])      # from v[-1] back to the axis
    total = start + steps.sum() + end
    half = total / np.pi
    n = int(np.round(half))
    return n, float(np.max(np.abs(steps))), float(abs(half - n))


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
    resolved = bool(step < np.pi / 2 and resid < 0.1)
    return {"stable": bool(z == 0 and resolved), "encirclements": n,
            "n_closed_loop_unstable": z, "resolved": resolved,
            "max_step_deg": float(np.degrees(step))}


def _crossings(x):
    """Indices ``k`` with a sign change of ``x`` between ``k`` and ``k + 1``."""
    s = np.sign(x)
    return np.nonzero(s[:-1] * s[1:] < 0)[0]


def loop_margins(freq_hz, L, reliable=None) -> dict:
    """Phase, gain and modulus margins and the sensitivity peak from frequency points of ``L``.

    Parameters
    ----------
    freq_hz : array_like, shape (nf,)
    L : array_like, complex, shape (nf,)
        Loop gain ``-P K``.
    reliable : array_like of bool, shape (nf,), optional
        Lines that may be judged (coherent measurements inside the judged band); a crossing is
        judged only when both lines around it are reliable. Default: all.

    Returns
    -------
    dict
        ``pm_deg`` smallest phase margin over the judged gain crossings, ``180 - |arg L|`` at
        ``|L| = 1`` (``inf`` when ``|L|`` never reaches 1, ``nan`` when every crossing is on an
        unreliable line), ``pm_hz``; ``gm_db`` the gain margin of smallest magnitude over the
        phase crossings ``arg L = 180 deg`` (``-20 log10 |L|``: positive when the gain may grow,
        negative when a gain *decrease* destabilises), ``gm_hz``; ``mm`` modulus margin
        ``min |1 + L|``; ``s_max_db`` ``max 20 log10 |S|`` and ``s_max_hz``; ``n_gain_crossings``.

    Notes
    -----
    A loop around a resonance crosses ``|L| = 1`` several times and may lose stability by a
    phase error of either sign, so each crossing contributes the phase distance
    ``180 - |arg L|`` between ``L`` and ``-1`` (Kostic, de Jager & Steinbuch report the 30 deg
    of Fig. 10 this way). Crossings are located by linear interpolation in ``log |L|`` (gain)
    and in ``Im L`` (phase) between neighbouring lines.
    """
    f = np.asarray(freq_hz, float)
    L = np.asarray(L, complex)
    ok = np.ones(f.shape, bool) if reliable is None else np.asarray(reliable, bool)
    pair_ok = ok[:-1] & ok[1:]
    mag = np.abs(L)
    with np.errstate(divide="ignore"):
        lg = np.log(np.maximum(mag, 1e-300))
    pms, pm_f = [], []
    kx = _crossings(lg)
    for k in kx[pair_ok[kx]]:
        t = lg[k] / (lg[k] - lg[k + 1])
        ph = np.angle(L[k]) + t * np.angle(L[k + 1] / L[k])
        ph = np.angle(np.exp(1j * ph))
        pms.append(180.0 - abs(np.degrees(ph)))
        pm_f.append(f[k] + t * (f[k + 1] - f[k]))
    if pms:
        i = int(np.argmin(pms))
        pm, pm_hz = float(pms[i]), float(pm_f[i])
    else:
        pm, pm_hz = (np.inf if kx.size == 0 else np.nan), np.nan
    gms, gm_f = [], []
    kp = _crossings(L.imag)
    for k in kp[pair_ok[kp]]:
        t = L.imag[k] / (L.imag[k] - L.imag[k + 1])
        z = L[k] + t * (L[k + 1] - L[k])
        if z.real < 0:
            gms.append(-20.0 * np.log10(abs(z.real)))
            gm_f.append(f[k] + t * (f[k + 1] - f[k]))
    if gms:
        i = int(np.argmin(np.abs(gms)))
        gm, gm_hz = float(gms[i]), float(gm_f[i])
    else:
        gm, gm_hz = np.inf, np.nan
    S = 1.0 / (1.0 + L)
    if np.any(ok):
        sd = 20.0 * np.log10(np.abs(S))
        sd_ok = np.where(ok, sd, -np.inf)
        j = int(np.argmax(sd_ok))
        s_max_db, s_max_hz = float(sd_ok[j]), float(f[j])
        mm = float(np.min(np.abs(1.0 + L[ok])))
    else:
        s_max_db = s_max_hz = mm = np.nan
    return {"pm_deg": pm, "pm_hz": pm_hz, "gm_db": gm, "gm_hz": gm_hz, "mm": mm,
            "s_max_db": s_max_db, "s_max_hz": s_max_hz, "n_gain_crossings": len(pms)}


def s_at_db(freq_hz, L, f0, reliable=None):
    """``20 log10 |S(f0)|`` interpolated in dB between the two lines around ``f0``."""
    f = np.asarray(freq_hz, float)
    k = int(np.searchsorted(f, f0))
    if k == 0 or k >= f.size:
        return np.nan
    if reliable is not None and not (reliable[k - 1] and reliable[k]):
        return np.nan
    sd = -20.0 * np.log10(np.abs(1.0 + np.asarray(L[k - 1:k + 1], complex)))
    t = (f0 - f[k - 1]) / (f[k] - f[k - 1])
    return float(sd[0] + t * (sd[1] - sd[0]))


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
