"""General H-infinity output-feedback synthesis by LMIs, verified independently.

The entry point :func:`hinfsyn_lmi` has the call and return conventions of ``control.hinfsyn``
and works where the Riccati formulae do not (``D12``/``D21`` rank deficient, ``D21 = 0``,
``D11 != 0``, ``D22 != 0``) and in discrete time.
"""

from __future__ import annotations

import time

import numpy as np
from control import StateSpace

from .lmi_blocks import (ga_bases, ga_lmis, ga_lmis_np, hinf_lmi, lmi_regions, region_lmi,
                         sgc_affine, sgc_fixed_lyapunov, sgc_variables)
from .plant_checks import SynthesisError, check_plant, partition_plant
from .sdp import LMIBlock, SDPFailure, solve_sdp
from .reconstruct import balance_plant, loop_shift_controller, sgc_controller, unscale_controller
from .verify import bilinear_c2d, bilinear_d2c, closed_loop, verify_controller

__all__ = ["hinfsyn_lmi"]

#: Strictness margin of the LMIs in the scaled problem.
_EPS = 1e-7
#: Bound on X, Y in the conditioning solve, relative to the smallest bound found.
_SIZE_SLACK = 3.0
#: Back-off factors tried after the first one when a controller fails verification.
_BACKOFF_RETRIES = (3.0, 10.0)
#: Status recorded when the SDP solver stops with an error (e.g. Clarabel NumericalError).
_SOLVER_ERROR = "solver_error"
_INFEASIBLE = ("infeasible", "infeasible_inaccurate")     # cvxpy statuses
_VERBOSE = False
#: Relative accuracy of the interior-point steps.
_IPM_TOL = {"gamma": 1e-7, "size": 1e-2, "margin": 1e-3, "controller": 1e-6}


def _solve(p, regions, stage, gamma, t_bound, solver_opts):
    """One SDP on the scaled plant ``p``; returns (values, gamma, t, status, setup_s, solve_s).

    ``stage`` is ``"gamma"`` (minimise gamma), ``"size"`` (at fixed gamma minimise ``t`` with
    ``X, Y <= t I``) or ``"margin"`` (at fixed gamma, ``X, Y <= t_bound I``, maximise the
    smallest eigenvalue of ``[[X, I], [I, Y]]``). Without pole regions the first two use the
    projected LMIs of Gahinet & Apkarian, whose cones are smaller; ``"margin"`` always uses the
    SGC variables, which the controller formula needs.
    """
    import cvxpy as cp   # only on this route: the import alone takes about a second

    t0 = time.perf_counter()
    n, ncon, nmeas = p.n, p.B2.shape[1], p.C2.shape[0]
    g = cp.Variable(name="gamma") if gamma is None else float(gamma)
    projected = stage != "margin" and not regions
    if projected:
        v = None
        X = cp.Variable((n, n), symmetric=True, name="X")
        Y = cp.Variable((n, n), symmetric=True, name="Y")
        Xv = cp.bmat([[X, np.eye(n)], [np.eye(n), Y]])
        cons = [L << -_EPS * np.eye(L.shape[0]) for L in ga_lmis(p, X, Y, g)]
    else:
        v = sgc_variables(n, ncon, nmeas)
        X, Y = v.X, v.Y
        Av, Bv, Cv, Dv, Xv = sgc_affine(p, v)
        H = hinf_lmi(Av, Bv, Cv, Dv, g)
        cons = [H << -_EPS * np.eye(H.shape[0])]
        cons += [region_lmi(L, M, Av, Xv) << -_EPS * np.eye(2 * n * L.shape[0])
                 for L, M in regions]
    I2 = np.eye(2 * n)
    t = None
    if stage == "gamma":
        cons.append(Xv >> _EPS * I2)
        obj = cp.Minimize(g)
    elif stage == "size":
        t = cp.Variable(name="t")
        cons += [Xv >> _EPS * I2, X << t * np.eye(n), Y << t * np.eye(n)]
        obj = cp.Minimize(t)
    else:
        mu = cp.Variable(name="mu")
        cons += [Xv >> mu * I2, X << t_bound * np.eye(n), Y << t_bound * np.eye(n)]
        obj = cp.Maximize(mu)
    prob = cp.Problem(obj, cons)
    opts = {"solver": cp.CLARABEL, "accept_unknown": True}
    opts.update(solver_opts or {})
    try:
        prob.solve(**opts)
        status = prob.status
    except cp.error.SolverError:
        status = _SOLVER_ERROR
    total = time.perf_counter() - t0
    stats = prob.solver_stats
    solve_s = float(stats.solve_time) if stats is not None and stats.solve_time else 0.0
    vals = None
    if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        vals = {"X": np.asarray(X.value, float), "Y": np.asarray(Y.value, float)}
        vals["X"] = 0.5 * (vals["X"] + vals["X"].T)
        vals["Y"] = 0.5 * (vals["Y"] + vals["Y"].T)
        if v is not None:
            vals.update({k: np.asarray(getattr(v, k).value, float).reshape(getattr(v, k).shape)
                         for k in ("Ah", "Bh", "Ch", "Dh")})
    gval = float(g.value) if gamma is None and vals is not None else gamma
    tval = float(t.value) if t is not None and vals is not None else None
    return vals, gval, tval, status, total - solve_s, solve_s


# --- structured interior-point route (no pole region) ---------------------------------------

def _sym_index(n):
    """Upper-triangle indices and the pair factors of a symmetric ``n x n`` variable."""
    ia, ib = np.triu_indices(n)
    return ia, ib, np.where(ia == ib, 0.5, 1.0)


def _unpack_sym(xv, n):
    ia, ib = np.triu_indices(n)
    S = np.zeros((n, n))
    S[ia, ib] = xv
    S[ib, ia] = xv
    return S


class _Projected:
    """Variables ``x = [svec X, svec Y, extra]`` and the LMIs of the projected problem."""

    def __init__(self, p):
        self.p = p
        self.n = n = p.n
        self.nt = n * (n + 1) // 2
        self.bases = ga_bases(p)
        self.ia, self.ib, self.sf = _sym_index(n)

    def XY(self, x):
        nt, n = self.nt, self.n
        return _unpack_sym(x[:nt], n), _unpack_sym(x[nt:2 * nt], n)

    def ga_blocks(self, m, gamma_idx=None, gamma=None):
        """``-L_X - eps I >= 0`` and ``-L_Y - eps I >= 0``.

        The part of ``L_X`` in ``X`` is ``Pm X Qm^T + Qm X Pm^T`` with ``Pm = T^T [A; C1; 0]``,
        ``Qm = T^T [I; 0; 0]`` (``T = diag(N_X, I)``), and likewise for ``Y`` with
        ``[A^T; B1^T; 0]``, so the entries of ``X`` enter as pair terms of
        :class:`rrrvib.synth.sdp.LMIBlock` (``P``, ``Q``); ``gamma`` enters through ``-g I``.
        """
        nt, n, p = self.nt, self.n, self.p
        g0 = 0.0 if gamma_idx is not None else gamma
        Z = np.zeros((n, n))
        L0 = ga_lmis_np(p, Z, Z, g0, self.bases)
        L1 = ga_lmis_np(p, Z, Z, g0 + 1.0, self.bases) if gamma_idx is not None else None
        out = []
        for which, off in ((0, 0), (1, nt)):
            NB = self.bases[which]
            if not NB.shape[1]:
                continue
            if which == 0:
                U = np.vstack([p.A, p.C1])
            else:
                U = np.vstack([p.A.T, p.B1.T])
            r = NB.shape[1]
            # T^T [U; 0] and T^T [I; 0; 0]: only the N_B rows of T meet them
            Pm = np.zeros((r + (p.B1.shape[1] if which == 0 else p.C1.shape[0]), n))
            Qm = np.zeros_like(Pm)
            Pm[:r] = NB.T @ U
            Qm[:r] = NB[:n].T
            L = L0[which]
            F0 = -0.5 * (L + L.T) - _EPS * np.eye(L.shape[0])
            kw = {}
            if gamma_idx is not None:
                dF = -(L1[which] - L)
                kw = {"dense_idx": np.array([gamma_idx]), "dense_F": (0.5 * (dF + dF.T))[None]}
            out.append(LMIBlock(F0=F0, pair_idx=np.arange(off, off + nt), P=-Pm, Q=Qm,
                                r=self.ia, c=self.ib, r2=self.ib, c2=self.ia, s=self.sf, **kw))
        return out

    def coupling_block(self, mu_idx=None):
        """``[[X, I], [I, Y]] - mu I >= 0`` (``mu = eps`` when ``mu_idx`` is None)."""
        n, nt = self.n, self.nt
        F0 = np.block([[np.zeros((n, n)), np.eye(n)], [np.eye(n), np.zeros((n, n))]])
        r = np.concatenate([self.ia, n + self.ia])
        c = np.concatenate([self.ib, n + self.ib])
        kw = {}
        if mu_idx is None:
            F0 = F0 - _EPS * np.eye(2 * n)
        else:
            kw = {"dense_idx": np.array([mu_idx]), "dense_F": -np.eye(2 * n)[None]}
        return LMIBlock(F0=F0, pair_idx=np.arange(2 * nt), P=np.eye(2 * n), Q=np.eye(2 * n),
                        r=r, c=c, s=np.concatenate([self.sf, self.sf]), **kw)

    def bound_blocks(self, t_idx=None, t_bound=None):
        """``t I - X >= 0`` and ``t I - Y >= 0``."""
        n, nt = self.n, self.nt
        out = []
        for off in (0, nt):
            kw = {}
            if t_idx is None:
                F0 = t_bound * np.eye(n)
            else:
                F0 = np.zeros((n, n))
                kw = {"dense_idx": np.array([t_idx]), "dense_F": np.eye(n)[None]}
            out.append(LMIBlock(F0=F0, pair_idx=np.arange(off, off + nt), P=np.eye(n),
                                Q=np.eye(n), r=self.ia, c=self.ib, s=-self.sf, **kw))
        return out


def _ipm(c, blocks, tol, level=None):
    t0 = time.perf_counter()
    res = solve_sdp(c, blocks, tol=tol, level=level, verbose=_VERBOSE)
    return res, time.perf_counter() - t0


def _fast_xy(p, stage, gamma, t_bound, tol):
    """Projected problem by the structured interior-point solver; (X, Y, value, iters, s)."""
    t0 = time.perf_counter()
    pr = _Projected(p)
    m = 2 * pr.nt + 1
    extra = 2 * pr.nt
    c = np.zeros(m)
    if stage == "gamma":
        blocks = pr.ga_blocks(m, gamma_idx=extra) + [pr.coupling_block()]
        c[extra] = 1.0
    elif stage == "size":
        blocks = (pr.ga_blocks(m, gamma=gamma) + [pr.coupling_block()]
                  + pr.bound_blocks(t_idx=extra))
        c[extra] = 1.0
    else:
        blocks = (pr.ga_blocks(m, gamma=gamma) + [pr.coupling_block(mu_idx=extra)]
                  + pr.bound_blocks(t_bound=t_bound))
        c[extra] = -1.0
    setup = time.perf_counter() - t0
    res, solve_s = _ipm(c, blocks, tol)
    X, Y = pr.XY(res.x)
    return X, Y, float(res.x[extra]), res.iterations, setup, solve_s


def _fast_controller_vars(p, X, Y, gamma, tol):
    """``Ah, Bh, Ch, Dh`` for fixed ``X, Y``: minimise the largest eigenvalue of SGC eq. (34)."""
    t0 = time.perf_counter()
    n, ncon, nmeas = p.n, p.B2.shape[1], p.C2.shape[0]
    Psi, P, Q = sgc_fixed_lyapunov(p, X, Y, gamma)
    nr, nc = n + ncon, n + nmeas
    r, cc = (a.ravel() for a in np.meshgrid(np.arange(nr), np.arange(nc), indexing="ij"))
    mW = nr * nc
    k = Psi.shape[0]
    blk = LMIBlock(F0=-Psi, dense_idx=np.array([mW]), dense_F=np.eye(k)[None],
                   pair_idx=np.arange(mW), P=P, Q=Q, r=r, c=cc, s=-np.ones(mW))
    cvec = np.zeros(mW + 1)
    cvec[mW] = 1.0
    setup = time.perf_counter() - t0
    # only the sign of the optimal largest eigenvalue matters: settle it beyond tol
    res, solve_s = _ipm(cvec, [blk], tol, level=0.0)
    W = res.x[:mW].reshape(nr, nc)
    vals = {"X": X, "Y": Y, "Ah": W[:n, :n], "Bh": W[:n, n:], "Ch": W[n:, :n], "Dh": W[n:, n:]}
    return vals, float(res.x[mW]), res.iterations, setup, solve_s


def _joint_hinf_block(p, gamma, nt, off_w):
    """``-(LHS of SGC eq. (34)) - eps I >= 0`` in ``x = [svec X, svec Y, vec W, ...]``.

    With :func:`rrrvib.synth.lmi_blocks.sgc_fixed_lyapunov` the left-hand side is
    ``Psi(X, Y) + sym(P W Q^T)``, and ``Psi(X, Y) - Psi(0, 0) = sym(Px X Qx^T) +
    sym(Py Y Qy^T)`` in the block order ``(x, x, w, z)`` with ``Px = [A; 0; 0; C1]``,
    ``Qx = [I; 0; 0; 0]``, ``Py = [0; I; 0; 0]``, ``Qy = [0; A^T; B1^T; 0]``: one pair block
    with the outer factors side by side. An entry of ``W`` carries its own term twice (factor
    1/2) so that all pairs have the twin form of the symmetric ``X`` and ``Y``.
    """
    n, nw, nz = p.n, p.B1.shape[1], p.C1.shape[0]
    ncon, nmeas = p.B2.shape[1], p.C2.shape[0]
    Psi0, Pw, Qw = sgc_fixed_lyapunov(p, np.zeros((n, n)), np.zeros((n, n)), gamma)
    k = Psi0.shape[0]
    Px, Qx, Py, Qy = (np.zeros((k, n)) for _ in range(4))
    Px[:n] = p.A
    Px[2 * n + nw:] = p.C1
    Qx[:n] = np.eye(n)
    Py[n:2 * n] = np.eye(n)
    Qy[n:2 * n] = p.A.T
    Qy[2 * n:2 * n + nw] = p.B1.T
    ia, ib, sf = _sym_index(n)
    nr, nc = n + ncon, n + nmeas
    wr, wc = (a.ravel() for a in np.meshgrid(np.arange(nr), np.arange(nc), indexing="ij"))
    r = np.concatenate([ia, n + ia, 2 * n + wr])
    c = np.concatenate([ib, n + ib, 2 * n + wc])
    r2 = np.concatenate([ib, n + ib, 2 * n + wr])
    c2 = np.concatenate([ia, n + ia, 2 * n + wc])
    sv = -np.concatenate([sf, sf, np.full(wr.size, 0.5)])
    idx = np.concatenate([np.arange(2 * nt), off_w + np.arange(nr * nc)])
    return LMIBlock(F0=-Psi0 - _EPS * np.eye(k), pair_idx=idx, P=np.hstack([Px, Py, Pw]),
                    Q=np.hstack([Qx, Qy, Qw]), r=r, c=c, r2=r2, c2=c2, s=sv)


def _fast_margin_joint(p, gamma, t_bound, tol):
    """Step (3) in ``X, Y`` and ``Ah .. Dh`` together (the full SGC LMI, as on the cvxpy
    route), for plants where the projected LMIs leave the fixed-``X, Y`` controller LMI
    without a numerically usable interior; (vals, mu, iters, setup, solve)."""
    t0 = time.perf_counter()
    n, ncon, nmeas = p.n, p.B2.shape[1], p.C2.shape[0]
    pr = _Projected(p)
    nr, nc = n + ncon, n + nmeas
    off_w = 2 * pr.nt
    m = off_w + nr * nc + 1
    blocks = ([_joint_hinf_block(p, gamma, pr.nt, off_w), pr.coupling_block(mu_idx=m - 1)]
              + pr.bound_blocks(t_bound=t_bound))
    cvec = np.zeros(m)
    cvec[m - 1] = -1.0
    setup = time.perf_counter() - t0
    res, solve_s = _ipm(cvec, blocks, tol)
    X, Y = pr.XY(res.x)
    W = res.x[off_w:off_w + nr * nc].reshape(nr, nc)
    vals = {"X": X, "Y": Y, "Ah": W[:n, :n], "Bh": W[:n, n:], "Ch": W[n:, :n], "Dh": W[n:, n:]}
    return vals, float(res.x[m - 1]), res.iterations, setup, solve_s


def _controller(ps, vals, w0, D22, alpha, dt):
    """Controller of the user's plant from the SDP values; (K, w-plane poles, info, reason)."""
    (Ak, Bk, Ck, Dk), cinfo = sgc_controller(ps, vals["X"], vals["Y"], vals["Ah"], vals["Bh"],
                                             vals["Ch"], vals["Dh"])
    Ak, Bk, Ck, Dk = unscale_controller(Ak, Bk, Ck, Dk, w0)
    try:
        Ak, Bk, Ck, Dk = loop_shift_controller(Ak, Bk, Ck, Dk, D22)
    except ValueError as exc:
        return None, None, cinfo, str(exc)
    if not all(np.all(np.isfinite(M)) for M in (Ak, Bk, Ck, Dk)):
        return None, None, cinfo, "controller reconstruction produced non-finite entries"
    poles_c = np.linalg.eigvals(Ak) if Ak.size else np.zeros(0)
    if alpha is None:
        return StateSpace(Ak, Bk, Ck, Dk), poles_c, cinfo, ""
    if np.min(np.abs(poles_c - alpha), initial=np.inf) < 1e-9 * alpha:
        return None, None, cinfo, "controller has a w-plane pole at 2/dt (pole at z = infinity)"
    return bilinear_c2d(StateSpace(Ak, Bk, Ck, Dk), alpha, dt), poles_c, cinfo, ""


def _w_plane_region(region, alpha):
    """Region for the w-plane problem of a discrete plant: ``radius_z`` becomes a disk in s."""
    if not region:
        return region
    region = dict(region)
    rho = region.pop("radius_z", None)
    if rho is not None:
        rho = float(rho)
        if not 0.0 < rho < 1.0:
            raise ValueError(f"region radius_z must lie in (0, 1), got {rho}")
        s_right = alpha * (rho - 1.0) / (rho + 1.0)      # image of z = +rho
        s_left = -alpha * (1.0 + rho) / (1.0 - rho)      # image of z = -rho
        if "disk_rad_s" in region:
            raise ValueError("region: give either radius_z or disk_rad_s, not both")
        region["disk_rad_s"] = (-0.5 * (s_right + s_left), 0.5 * (s_right - s_left))
    return region


def hinfsyn_lmi(P, nmeas, ncon, *, gamma=None, backoff=0.02, region=None, balance=True,
                solver_opts=None, engine="auto"):
    """H-infinity output-feedback synthesis by LMI optimisation, with a verified result.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, continuous time or discrete time (``dt > 0``); its last ``nmeas``
        outputs are the measurements ``y`` and its last ``ncon`` inputs the controls ``u``.
    nmeas, ncon : int
        Numbers of measurements and controls.
    gamma : float, optional
        If given, solve the feasibility problem at this level (no back-off); if None, minimise
        gamma and design at ``(1 + backoff)`` times the optimum.
    backoff : float
        Relative back-off from the optimal gamma for the conditioned re-solve (default 2 %).
    region : dict, optional
        Closed-loop pole region, any of ``decay_rad_s`` (``Re s <= -a``), ``max_real_rad_s``
        (``Re s >= -h``), ``radius_rad_s`` (``|s| <= r``), ``disk_rad_s = (q, r)``
        (``|s + q| <= r``). For a discrete plant these apply to the w-plane poles
        ``s = (2 / dt) (z - 1) / (z + 1)``, and ``radius_z`` (``|z| <= rho``) is accepted too.
    balance : bool
        Balance and frequency-scale the plant before the solve.
    solver_opts : dict, optional
        Extra keyword arguments for ``cvxpy.Problem.solve`` (e.g. Clarabel tolerances).
    engine : {"auto", "ipm", "clarabel"}
        ``"ipm"``: the structured interior-point solver of :mod:`rrrvib.synth.sdp` on the
        projected LMIs, the controller from a fixed-``X, Y`` LMI; ``"clarabel"``: cvxpy +
        Clarabel on the projected and the full SGC LMIs; ``"auto"`` (default): ``"ipm"``, and
        ``"clarabel"`` for a step the IPM does not solve (and always with a pole region).

    Returns
    -------
    K : control.StateSpace
        Controller for ``u = K y`` (positive feedback, the convention of ``control.hinfsyn``),
        same ``dt`` as ``P``, order ``P.nstates``.
    CL : control.StateSpace
        Closed loop from ``w`` to ``z``.
    gam : float
        H-infinity norm of ``CL``, recomputed by :func:`rrrvib.synth.verify.hinf_norm`.
    info : dict
        ``status`` (solver status per step), ``gamma_lmi`` (optimal gamma of the LMI, or the
        given level), ``gamma_target`` (level of the conditioned solve), ``gamma_achieved``
        (= ``gam``), ``backoff`` (used), ``cond_X``, ``cond_Y``, ``cond_I_minus_XY``,
        ``controller_pole_max_rad_s`` (largest controller pole magnitude; for discrete time the
        w-plane value, with ``controller_pole_max_abs_z``), ``w0_rad_s`` (frequency scale),
        ``method``, ``timings`` (``setup_s``, ``solve_s``, ``reconstruct_s``, ``verify_s``) and
        ``verification`` (the dict of :func:`rrrvib.synth.verify.verify_controller`).

    Raises
    ------
    SynthesisError
        ``not_stabilizable``/``not_detectable`` (PBH test on ``(A, B2)``, ``(C2, A)``),
        ``infeasible`` (no controller reaches the given ``gamma``), ``solver`` (Clarabel
        failed), ``verification`` (no controller passed the independent check), ``ill_posed``.

    Notes
    -----
    Scherer, Gahinet & Chilali, "Multiobjective output-feedback control via LMI optimization",
    IEEE TAC 42(7), 1997: the change of variables eq. (28) makes the bounded-real lemma affine
    (eq. (34)) and keeps pole-region constraints (Chilali & Gahinet, IEEE TAC 41(3), 1996) LMIs;
    the controller is recovered from ``N M^T = I - Y X`` (see
    :func:`rrrvib.synth.reconstruct.sgc_controller`). Unlike Riccati formulae (Doyle, Glover,
    Khargonekar & Francis 1989) the LMI needs no rank condition on ``D12``, ``D21`` and no
    absence of imaginary-axis zeros; where the optimum is not attained the back-off keeps the
    controller finite.

    With ``engine`` "ipm"/"auto" and no pole region, steps (1)-(3) use the projected LMIs in
    ``X, Y`` only and a fourth LMI, in ``Ah .. Dh`` with ``X, Y`` fixed
    (:func:`rrrvib.synth.lmi_blocks.sgc_fixed_lyapunov`), gives the controller variables; all
    are solved by :func:`rrrvib.synth.sdp.solve_sdp` (see docs/hinfsyn.md).

    Steps: (1) minimise gamma; (2) at ``gamma_target`` minimise ``t`` with ``X, Y <= t I``;
    (3) with ``X, Y <= 3 t I`` maximise the smallest eigenvalue of ``[[X, I], [I, Y]]``, which
    keeps ``I - X Y`` away from singular and the controller's poles moderate; (4) reconstruct,
    undo scalings, (5) verify in the plant's own time domain. A controller that fails (5) is
    re-designed at 3x and 10x the back-off; if none passes, ``SynthesisError`` is raised.

    ``D22 != 0`` is removed by a loop shift (solve for ``D22 = 0``, then
    ``K = K0 (I + D22 K0)^{-1}``). A discrete plant is mapped to the w-plane by the bilinear
    transform ``z = (alpha + s) / (alpha - s)``, ``alpha = 2 / dt``, which preserves the
    H-infinity norm and stability; the continuous controller is mapped back and the closed loop
    is verified in discrete time.
    """
    timings = {"setup_s": 0.0, "solve_s": 0.0, "reconstruct_s": 0.0, "verify_s": 0.0}
    t_start = time.perf_counter()
    parts = partition_plant(P, nmeas, ncon)
    check_plant(parts)
    discrete = parts.dt > 0
    if not discrete and region and "radius_z" in region:
        raise ValueError("region key radius_z is for discrete-time plants")
    if discrete:
        alpha = 2.0 / parts.dt
        A, B, C, D = parts.matrices()
        if np.min(np.abs(np.linalg.eigvals(A) + 1.0), initial=np.inf) < 1e-9:
            raise SynthesisError("ill_posed", "plant has a pole at z = -1; the bilinear map "
                                 "to the w-plane is undefined")
        Pc = bilinear_d2c(StateSpace(A, B, C, D, parts.dt), alpha)
        pc = partition_plant(Pc, nmeas, ncon)
        region_c = _w_plane_region(region, alpha)
        method = "sgc-bilinear"
    else:
        alpha = None
        pc = parts
        region_c = region
        method = "sgc"
    D22 = pc.D22
    pz = pc.replace(D22=np.zeros_like(D22))
    if balance:
        ps, w0 = balance_plant(pz)
    else:
        ps, w0 = pz, 1.0
    regions = lmi_regions(region_c, scale=w0)
    timings["setup_s"] += time.perf_counter() - t_start
    steps = []

    def run(stage, g, tb=None):
        vals, gv, tv, st, su, so = _solve(ps, regions, stage, g, tb, solver_opts)
        steps.append({"step": stage, "gamma": gv, "status": st, "engine": "clarabel",
                      "setup_s": su, "solve_s": so})
        timings["setup_s"] += su
        timings["solve_s"] += so
        return vals, gv, tv, st

    if engine not in ("auto", "ipm", "clarabel"):
        raise ValueError(f"engine must be 'auto', 'ipm' or 'clarabel', got {engine!r}")
    use_ipm = engine != "clarabel" and not regions
    if engine == "ipm" and regions:
        raise ValueError("engine 'ipm' does not handle pole regions; use 'auto' or 'clarabel'")

    def run_ipm(stage, g, tb=None):
        """One step by the structured IPM; None when it fails and the caller has a fallback
        (engine 'auto': Clarabel; the controller step: the joint margin step)."""
        fatal = engine == "ipm" and stage != "controller"
        try:
            if stage == "controller":
                vals, lam, its, su, so = _fast_controller_vars(ps, tb["X"], tb["Y"], g,
                                                               _IPM_TOL[stage])
                out = vals if lam < 0.0 else None
                st = "optimal" if out is not None else f"not strictly feasible (lmax {lam:.3g})"
            elif stage == "margin (joint)":
                vals, mu, its, su, so = _fast_margin_joint(ps, g, tb, _IPM_TOL["margin"])
                out = vals if mu > 0.0 else None
                st = "optimal" if out is not None else f"[[X, I], [I, Y]] singular (mu {mu:.3g})"
            else:
                X, Y, val, its, su, so = _fast_xy(ps, stage, g, tb, _IPM_TOL[stage])
                out, st = (X, Y, val), "optimal"
                if stage == "margin" and not val > 0.0:
                    out, st = None, f"[[X, I], [I, Y]] singular (mu {val:.3g})"
        except SDPFailure as exc:
            if fatal:
                raise SynthesisError("solver", f"interior-point {stage} step: {exc}") from None
            steps.append({"step": stage, "gamma": g, "status": f"ipm failed: {exc}",
                          "engine": "ipm"})
            return None
        steps.append({"step": stage, "gamma": (out[2] if stage == "gamma" and out else g),
                      "status": st, "engine": "ipm", "iterations": its,
                      "setup_s": su, "solve_s": so})
        timings["setup_s"] += su
        timings["solve_s"] += so
        if out is None and fatal:
            raise SynthesisError("solver", f"interior-point {stage} step at gamma = {g:.6g}: {st}")
        return out

    gamma_lmi = None
    if gamma is None:
        if use_ipm:
            r = run_ipm("gamma", None)
            if r is not None:
                gamma_lmi = r[2]
        if gamma_lmi is None:
            vals, gamma_lmi, _, st = run("gamma", None)
            if vals is None:
                if st in _INFEASIBLE:
                    raise SynthesisError("infeasible", "no stabilising controller satisfies the "
                                         f"constraints (gamma minimisation status '{st}')")
                raise SynthesisError("solver", f"gamma minimisation ended with status '{st}'")
        targets = [gamma_lmi * (1.0 + f * backoff) for f in (1.0,) + _BACKOFF_RETRIES]
    else:
        gamma_lmi = float(gamma)
        targets = [gamma_lmi]

    last_reason = ""
    for g_target in targets:
        candidates = []
        if use_ipm:
            r = run_ipm("size", g_target)
            t_bound = _SIZE_SLACK * max(r[2], 1.0) if r is not None else None
            if r is not None:
                r = run_ipm("margin", g_target, t_bound)
            vals = None
            if r is not None:
                vals = run_ipm("controller", g_target, {"X": r[0], "Y": r[1]})
            if vals is None and t_bound is not None:
                # no usable controller for the X, Y of the projected LMIs: solve the margin
                # step in X, Y and the controller variables together
                vals = run_ipm("margin (joint)", g_target, t_bound)
            if vals is not None:
                candidates.append((vals, "optimal"))
        if not candidates:
            vals_size, _, t_min, st = run("size", g_target)
            if vals_size is None:
                if gamma is not None:
                    if st in _INFEASIBLE:
                        raise SynthesisError("infeasible", f"no controller achieves gamma = "
                                             f"{gamma:.6g} (LMI status '{st}')")
                    raise SynthesisError("solver", f"LMI at gamma = {gamma:.6g} ended with "
                                         f"status '{st}'")
                last_reason = f"LMI at gamma = {g_target:.6g} ended with status '{st}'"
                continue
            vals_margin, _, _, st_margin = run("margin", g_target, _SIZE_SLACK * max(t_min, 1.0))
            candidates = [(vals_margin, st_margin), (vals_size, st)]
        for vals, st_used in candidates:
            if vals is None or "Ah" not in vals:
                continue
            t0 = time.perf_counter()
            K, poles_c, cinfo, why = _controller(ps, vals, w0, D22, alpha, parts.dt)
            timings["reconstruct_s"] += time.perf_counter() - t0
            if K is None:
                last_reason = why
                continue
            t0 = time.perf_counter()
            try:
                ver = verify_controller(P, K, nmeas, ncon, g_target)
            except ValueError as exc:
                ver = {"ok": False, "reason": str(exc)}
            timings["verify_s"] += time.perf_counter() - t0
            if not ver["ok"]:
                last_reason = ver["reason"]
                continue
            CL = closed_loop(P, K, nmeas, ncon)
            gam = ver["norm"]
            info = {
                "status": st_used,
                "steps": steps, "method": method, "gamma_lmi": float(gamma_lmi),
                "gamma_target": float(g_target), "gamma_achieved": float(gam),
                "backoff": float(g_target / gamma_lmi - 1.0),
                "cond_X": float(np.linalg.cond(vals["X"])),
                "cond_Y": float(np.linalg.cond(vals["Y"])),
                "cond_I_minus_XY": cinfo["cond_I_minus_XY"],
                "controller_pole_max_rad_s": float(np.max(np.abs(poles_c), initial=0.0)),
                "w0_rad_s": float(w0), "timings": timings, "verification": ver,
            }
            if discrete:
                info["alpha_rad_s"] = alpha
                pz_ = np.linalg.eigvals(np.asarray(K.A)) if K.nstates else np.zeros(0)
                info["controller_pole_max_abs_z"] = float(np.max(np.abs(pz_), initial=0.0))
            return K, CL, gam, info
    raise SynthesisError("verification", f"no controller passed verification: {last_reason}")
