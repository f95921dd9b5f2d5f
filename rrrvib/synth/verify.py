"""Independent checks of an H-infinity design: the closed loop, its poles and its H-infinity norm.

Nothing here uses the LMI machinery of :mod:`rrrvib.synth.lmi`: the norm comes from the
Hamiltonian-eigenvalue iteration of Bruinsma and Steinbuch, so a controller returned by the LMI
route is checked by a method that shares none of its numerics.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from control import StateSpace

from ..analysis.lti import is_discrete, ss_matrices

__all__ = ["hinf_norm", "closed_loop", "verify_controller", "bilinear_d2c", "bilinear_c2d"]


def bilinear_d2c(sys, alpha):
    """Map a discrete-time system to continuous time by the bilinear transform.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete-time system, no eigenvalue of ``A`` at ``z = -1``.
    alpha : float
        Map constant in rad/s: ``z = (alpha + s) / (alpha - s)``; ``alpha = 2 / dt`` is Tustin's
        rule, ``alpha = w_p / tan(w_p dt / 2)`` prewarps at ``w_p``.

    Returns
    -------
    control.StateSpace
        Continuous-time system with ``Gc(s) = Gd((alpha + s) / (alpha - s))``; it has the same
        order, the same H-infinity norm and is stable exactly when ``sys`` is.

    Notes
    -----
    With ``F = (I + A)^{-1}``: ``Ac = alpha (A - I) F``, ``Bc = sqrt(2 alpha) F B``,
    ``Cc = sqrt(2 alpha) C F``, ``Dc = D - C F B`` (e.g. Zhou, Doyle & Glover, *Robust and Optimal
    Control*, 1996, Sec. 21.1).
    """
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    F = np.linalg.solve(np.eye(n) + A, np.eye(n))
    r = np.sqrt(2.0 * alpha)
    return StateSpace(alpha * (A - np.eye(n)) @ F, r * F @ B, r * C @ F, D - C @ F @ B)


def bilinear_c2d(sys, alpha, dt):
    """Map a continuous-time system to discrete time, the inverse of :func:`bilinear_d2c`.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system, no eigenvalue of ``A`` at ``s = alpha``.
    alpha : float
        Map constant in rad/s (see :func:`bilinear_d2c`).
    dt : float
        Sample time of the result in s.

    Returns
    -------
    control.StateSpace
        ``Gd(z) = Gc(alpha (z - 1) / (z + 1))`` with sample time ``dt``.

    Notes
    -----
    With ``E = (alpha I - A)^{-1}``: ``Ad = (alpha I + A) E``, ``Bd = sqrt(2 alpha) E B``,
    ``Cd = sqrt(2 alpha) C E``, ``Dd = D + C E B``.
    """
    A, B, C, D = ss_matrices(sys)
    n = A.shape[0]
    E = np.linalg.solve(alpha * np.eye(n) - A, np.eye(n))
    r = np.sqrt(2.0 * alpha)
    return StateSpace((alpha * np.eye(n) + A) @ E, r * E @ B, r * C @ E, D + C @ E @ B, dt)


def _sigma_max(A, B, C, D, w):
    n = A.shape[0]
    if n == 0:
        return np.linalg.norm(D, 2)
    G = D + C @ np.linalg.solve(1j * w * np.eye(n) - A, B)
    return np.linalg.norm(G, 2)


def _hamiltonian_freqs(A, B, C, D, gam, tol_im):
    """Frequencies (>= 0) where some singular value of G(jw) equals gam."""
    m, p = B.shape[1], C.shape[0]
    R = D.T @ D - gam ** 2 * np.eye(m)
    S = D @ D.T - gam ** 2 * np.eye(p)
    Ri = np.linalg.inv(R)
    H = np.block([[A - B @ Ri @ D.T @ C, -gam * B @ Ri @ B.T],
                  [gam * C.T @ np.linalg.solve(S, C), -A.T + C.T @ D @ Ri @ B.T]])
    lam = np.linalg.eigvals(H)
    on_axis = np.abs(lam.real) <= tol_im * np.maximum(1.0, np.abs(lam))
    return np.unique(np.round(np.abs(lam[on_axis].imag), 12))


def _hinf_norm_ct(A, B, C, D, tol):
    n = A.shape[0]
    sd = np.linalg.norm(D, 2) if D.size else 0.0
    if n == 0 or not np.any(B) or not np.any(C):
        return sd, np.inf if sd > 0 else 0.0
    # Diagonal state scaling and frequency scaling s = w0 s' keep the Hamiltonian well posed.
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    A = (A * scale) / scale[:, None]
    B = B / scale[:, None]
    C = C * scale
    lam = np.linalg.eigvals(A)
    mags = np.abs(lam)
    nz = mags[mags > 1e-12 * max(1.0, mags.max())]
    w0 = np.sqrt(nz.max() * nz.min()) if nz.size else 1.0
    A, B = A / w0, B / w0
    lam = lam / w0
    # Initial lower bound at DC, infinity and the pole frequencies (Bruinsma & Steinbuch 1990).
    cand = [0.0] + [abs(l) for l in lam] + [abs(l.imag) for l in lam if l.imag != 0]
    best_w, best = np.inf, sd
    for w in cand:
        s = _sigma_max(A, B, C, D, w)
        if s > best:
            best, best_w = s, w
    if best == 0.0:
        return 0.0, 0.0
    tol_im = 1e-7
    for _ in range(100):
        gam = (1.0 + 2.0 * tol) * best
        freqs = _hamiltonian_freqs(A, B, C, D, gam, tol_im)
        if freqs.size == 0:
            break
        pts = np.concatenate([freqs, 0.5 * (freqs[:-1] + freqs[1:])]) if freqs.size > 1 else freqs
        vals = [_sigma_max(A, B, C, D, w) for w in pts]
        k = int(np.argmax(vals))
        if vals[k] <= best:
            break  # eigenvalues flagged on the axis are spurious: no gain above the bound
        best, best_w = vals[k], pts[k]
    # Polish the peak with a golden-section search in log frequency around best_w.
    if np.isfinite(best_w) and best_w > 0:
        lo, hi = np.log(best_w) - 0.05, np.log(best_w) + 0.05
        g = (np.sqrt(5.0) - 1.0) / 2.0
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = _sigma_max(A, B, C, D, np.exp(a)), _sigma_max(A, B, C, D, np.exp(b))
        for _ in range(60):
            if fa > fb:
                hi, b, fb = b, a, fa
                a = hi - g * (hi - lo)
                fa = _sigma_max(A, B, C, D, np.exp(a))
            else:
                lo, a, fa = a, b, fb
                b = lo + g * (hi - lo)
                fb = _sigma_max(A, B, C, D, np.exp(b))
        if max(fa, fb) > best:
            best, best_w = max(fa, fb), np.exp(a if fa > fb else b)
    return best, best_w * w0


def hinf_norm(sys, tol=1e-6):
    """H-infinity norm of a stable LTI system and the frequency of its peak.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time, or discrete-time with ``dt > 0``.
    tol : float
        Relative accuracy of the norm.

    Returns
    -------
    norm : float
        ``sup_w sigma_max(G(jw))`` (continuous) or ``sup_theta sigma_max(G(e^{j theta}))``
        (discrete); ``inf`` when the system is not asymptotically stable.
    peak_freq : float
        Frequency of the peak in rad/s (``inf`` when the peak is at infinite frequency in
        continuous time, ``nan`` for an unstable system).

    Notes
    -----
    Continuous time: the two-step iteration of Bruinsma & Steinbuch, "A fast algorithm to
    compute the H-infinity norm of a transfer function matrix", Systems & Control Letters 14
    (1990) 287-293 (after Boyd, Balakrishnan & Kabamba 1989): ``gamma`` is a singular value of
    ``G(jw)`` exactly when ``jw`` is an eigenvalue of the Hamiltonian ``H(gamma)``; the lower
    bound is raised to the largest singular value at the midpoints of those frequencies until
    ``H((1 + 2 tol) gamma)`` has no imaginary eigenvalue. The peak is then polished by a
    golden-section search, so the value returned is one that ``G`` attains.
    Discrete time: the bilinear map ``z = (1 + s / alpha) / (1 - s / alpha)`` with
    ``alpha = 2 / dt`` sends the unit circle onto the imaginary axis, leaves the norm unchanged
    and the peak at ``w_d = 2 atan(w_c / alpha) / dt``.
    """
    if not isinstance(sys, StateSpace):
        from control import ss
        sys = ss(sys)
    A, B, C, D = ss_matrices(sys)
    if is_discrete(sys):
        lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
        if lam.size and np.max(np.abs(lam)) >= 1.0:
            return np.inf, np.nan
        alpha = 2.0 / sys.dt
        sc = bilinear_d2c(sys, alpha) if A.size else sys
        norm, wc = _hinf_norm_ct(*ss_matrices(sc), tol) if A.size else (np.linalg.norm(D, 2), 0.0)
        wd = 2.0 * np.arctan(wc / alpha) / sys.dt if np.isfinite(wc) else np.pi / sys.dt
        return float(norm), float(wd)
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
    if lam.size and np.max(lam.real) >= 0.0:
        return np.inf, np.nan
    norm, w = _hinf_norm_ct(A, B, C, D, tol)
    return float(norm), float(w)


def closed_loop(P, K, nmeas, ncon):
    """Lower LFT of a generalized plant with a controller, ``u = K y`` (positive feedback).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant; its last ``nmeas`` outputs are measurements ``y`` and its last ``ncon``
        inputs are controls ``u``. ``D22`` may be nonzero.
    K : control.StateSpace
        Controller from ``y`` (``nmeas`` inputs) to ``u`` (``ncon`` outputs), same ``dt`` as ``P``.
    nmeas, ncon : int
        Numbers of measurements and controls.

    Returns
    -------
    control.StateSpace
        Closed loop from ``w`` to ``z`` with state ``[x; x_K]``, the convention of
        ``control.hinfsyn``.

    Raises
    ------
    ValueError
        When the loop is ill posed (``I - D_K D22`` singular) or the dimensions do not match.
    """
    A, B, C, D = ss_matrices(P)
    Ak, Bk, Ck, Dk = ss_matrices(K)
    nw, nz = B.shape[1] - ncon, C.shape[0] - nmeas
    if Dk.shape != (ncon, nmeas):
        raise ValueError(f"controller has {Dk.shape[1]} inputs and {Dk.shape[0]} outputs, "
                         f"expected nmeas={nmeas} inputs and ncon={ncon} outputs")
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21, D22 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw], D[nz:, nw:]
    W = np.eye(ncon) - Dk @ D22
    if np.linalg.cond(W) > 1e12:
        raise ValueError("closed loop is ill posed: I - D_K D22 is singular")
    E = np.linalg.inv(W)
    Fx, Fk, Fw = E @ Dk @ C2, E @ Ck, E @ Dk @ D21
    Acl = np.block([[A + B2 @ Fx, B2 @ Fk],
                    [Bk @ (C2 + D22 @ Fx), Ak + Bk @ D22 @ Fk]])
    Bcl = np.vstack([B1 + B2 @ Fw, Bk @ (D21 + D22 @ Fw)])
    Ccl = np.hstack([C1 + D12 @ Fx, D12 @ Fk])
    Dcl = D11 + D12 @ Fw
    return StateSpace(Acl, Bcl, Ccl, Dcl, P.dt)


def verify_controller(P, K, nmeas, ncon, gamma_claimed, rtol=1e-3):
    """Check a controller against its claimed H-infinity level, independently of how it was made.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant (continuous, or discrete with ``dt > 0``).
    K : control.StateSpace
        Controller, ``u = K y`` (positive feedback, as ``control.hinfsyn``).
    nmeas, ncon : int
        Numbers of measurements and controls.
    gamma_claimed : float
        The level the controller is claimed to achieve.
    rtol : float
        Relative tolerance on the norm check.

    Returns
    -------
    dict
        ``ok`` (bool), ``stable`` (bool), ``max_pole`` (largest real part in rad/s, or largest
        modulus for discrete time), ``norm`` (recomputed closed-loop H-infinity norm),
        ``peak_freq_rad_s``, ``gamma_claimed``, ``rtol`` and ``reason`` (empty when ``ok``).
    """
    CL = closed_loop(P, K, nmeas, ncon)
    poles = np.linalg.eigvals(CL.A) if CL.nstates else np.zeros(0)
    disc = is_discrete(P)
    if poles.size:
        max_pole = float(np.max(np.abs(poles))) if disc else float(np.max(poles.real))
    else:
        max_pole = 0.0 if disc else -np.inf
    stable = (max_pole < 1.0) if disc else (max_pole < 0.0)
    norm, wpk = hinf_norm(CL) if stable else (np.inf, np.nan)
    ok = bool(stable and norm <= gamma_claimed * (1.0 + rtol))
    if not stable:
        reason = (f"closed loop unstable: max |z| = {max_pole:.6g}" if disc
                  else f"closed loop unstable: max Re(s) = {max_pole:.6g} rad/s")
    elif not ok:
        reason = f"closed-loop H-infinity norm {norm:.6g} exceeds claimed {gamma_claimed:.6g}"
    else:
        reason = ""
    return {"ok": ok, "stable": bool(stable), "max_pole": max_pole, "norm": float(norm),
            "peak_freq_rad_s": float(wpk), "gamma_claimed": float(gamma_claimed),
            "rtol": float(rtol), "reason": reason}
