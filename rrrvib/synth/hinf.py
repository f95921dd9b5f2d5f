"""One entry point to the H-infinity solvers: the LMI route or slycot's Riccati route."""

from __future__ import annotations

import numpy as np
import control as ct
import scipy.linalg as sla

from .plant_checks import SynthesisError
from .verify import bilinear_c2d, bilinear_d2c, closed_loop, hinf_norm, verify_controller

__all__ = ["hinfsyn", "SOLVERS"]

SOLVERS = ("lmi", "riccati")

#: Relative width of the final gamma bracket of the Riccati bisection; also the tolerance of
#: the verification of its controller.
_GAMMA_RTOL = 1e-3
#: A level passes when the recomputed norm (to ``_NORM_TOL``) is within ``_LEVEL_RTOL`` of it.
_NORM_TOL = 1e-5
_LEVEL_RTOL = 1e-4
#: Largest level tried before the problem is declared infeasible.
_GAMMA_MAX = 1e8


def _balance(P):
    """Diagonal state scaling that balances ``A`` (``scipy.linalg.matrix_balance``)."""
    A, B, C, D = (np.asarray(x, float) for x in (P.A, P.B, P.C, P.D))
    if not A.size:
        return P
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    return ct.ss(A * scale[None, :] / scale[:, None], B / scale[:, None], C * scale[None, :], D)


def _riccati_ct(P, nmeas, ncon, backoff, gtol=_GAMMA_RTOL):
    """slycot ``sb10fd`` with a bisection on gamma.

    A level passes when ``sb10fd`` returns a controller, the closed loop is stable and its
    recomputed H-infinity norm does not exceed the level.

    Returns the controller at ``(1 + backoff) gamma_opt``, that level and ``gamma_opt``.
    """
    from slycot import sb10fd
    from slycot.exceptions import SlycotArithmeticError, SlycotError

    Pb = _balance(ct.ss(P))
    A, B, C, D = (np.asarray(x, float) for x in (Pb.A, Pb.B, Pb.C, Pb.D))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]

    def attempt(g):
        try:
            Ak, Bk, Ck, Dk = sb10fd(n, m, p, ncon, nmeas, g, A, B, C, D)[:4]
        except (SlycotArithmeticError, SlycotError, ValueError, np.linalg.LinAlgError):
            return None
        K = ct.ss(Ak, Bk, Ck, Dk)
        try:
            CL = closed_loop(Pb, K, nmeas, ncon)
        except ValueError:
            return None
        if CL.nstates and np.max(np.linalg.eigvals(CL.A).real) >= 0:
            return None
        if hinf_norm(CL, tol=_NORM_TOL)[0] > g * (1.0 + _LEVEL_RTOL):
            return None
        return K

    hi = 1.0
    while attempt(hi) is None:
        hi *= 4.0
        if hi > _GAMMA_MAX:
            raise SynthesisError("infeasible", "slycot sb10fd found no stabilising H-infinity "
                                 f"controller up to gamma = {_GAMMA_MAX:g}")
    lo = 0.0
    if hi == 1.0:
        lo = 0.5
        while lo > 1e-6 and attempt(lo) is not None:
            hi, lo = lo, lo / 4.0
    else:
        lo = hi / 4.0
    while hi - lo > gtol * hi:
        mid = 0.5 * (lo + hi)
        if attempt(mid) is None:
            lo = mid
        else:
            hi = mid
    gam_opt = hi
    gam = (1.0 + backoff) * gam_opt
    K = attempt(gam)
    if K is None:
        gam, K = gam_opt, attempt(gam_opt)
    return K, gam, gam_opt


def hinfsyn(P, nmeas: int, ncon: int, *, solver: str = "lmi", backoff: float = 0.02, **opts):
    """H-infinity synthesis with the convention of ``control.hinfsyn``.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, continuous or discrete; last ``nmeas`` outputs measured, last
        ``ncon`` inputs controls.
    nmeas, ncon : int
    solver : {"lmi", "riccati"}
        ``"lmi"``: :func:`rrrvib.synth.lmi.hinfsyn_lmi` (its ``engine``, by default the
        structured interior-point solver with cvxpy + Clarabel for a step it fails).
        ``"riccati"``: slycot ``sb10fd`` on the state-balanced plant, bisection on gamma with
        closed-loop stability and the recomputed norm as the test (relative tolerance
        :data:`_GAMMA_RTOL`), controller at the backed-off level; a discrete plant is solved in
        the w-plane (``z = (1 + w dt/2)/(1 - w dt/2)``), which preserves stability and the
        H-infinity norm, and the controller is mapped back.
    backoff : float
        Relative distance of the delivered controller's level above the optimal gamma; a
        controller at the optimum is badly conditioned.
    **opts
        Passed to ``hinfsyn_lmi``.

    Returns
    -------
    K : control.StateSpace
        Controller, ``u = K y``, same time base as ``P``.
    CL : control.StateSpace
        Closed loop ``w -> z``.
    gam : float
        The level the controller is verified to achieve (``||CL||_inf <= gam``).
    info : dict
        ``solver``, ``gamma_opt`` (riccati) and the verification record ``verify``.

    Raises
    ------
    SynthesisError
        When no controller is found or the controller fails the independent check
        (:func:`rrrvib.synth.verify.verify_controller`).
    """
    if solver == "lmi":
        from .lmi import hinfsyn_lmi
        K, CL, gam, info = hinfsyn_lmi(P, nmeas, ncon, backoff=backoff, **opts)
        info = dict(info, solver="lmi")
        return K, CL, gam, info
    if solver != "riccati":
        raise ValueError(f"hinfsyn: solver must be one of {SOLVERS}, got {solver!r}")
    P = ct.ss(P)
    if P.isdtime(strict=True):
        dt = float(P.dt)
        alpha = 2.0 / dt
        Kw, gam, gam_opt = _riccati_ct(bilinear_d2c(P, alpha), nmeas, ncon, backoff)
        K = bilinear_c2d(Kw, alpha, dt)
    else:
        K, gam, gam_opt = _riccati_ct(P, nmeas, ncon, backoff)
    rec = verify_controller(P, K, nmeas, ncon, gam, rtol=_GAMMA_RTOL)
    if not rec["ok"]:
        raise SynthesisError("verification", f"riccati controller rejected: {rec['reason']}")
    CL = closed_loop(P, K, nmeas, ncon)
    return K, CL, gam, {"solver": "riccati", "gamma_opt": gam_opt, "verify": rec}
