"""The LMIs of H-infinity output-feedback synthesis as cvxpy expressions, and the cvxpy +
Clarabel engine that solves the synthesis steps with them.

The blocks are those of :mod:`rrrvib.synth.lmi_blocks` (Scherer, Gahinet & Chilali 1997, SGC;
Gahinet & Apkarian 1994, GA), written with ``cp.bmat`` next to their equations. cvxpy is
imported only when one of them is built: the import alone takes about a second, and the
default engine (:mod:`rrrvib.synth.lmi_ipm`) does not need it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from .lmi_blocks import ga_bases
from .lmi_problem import EPS, FAILED, INFEASIBLE, OPTIMAL, LMIEngine, StepResult

__all__ = ["SGCVariables", "sgc_variables", "sgc_affine", "hinf_lmi", "region_lmi", "sym",
           "ga_lmis", "ClarabelEngine"]


@dataclass
class SGCVariables:
    """Decision variables of SGC: Lyapunov blocks ``X``, ``Y`` and controller data ``Ah .. Dh``."""

    X: Any
    Y: Any
    Ah: Any
    Bh: Any
    Ch: Any
    Dh: Any


def sym(M):
    """The symmetric part of a square cvxpy expression (exact for a symmetric block matrix)."""
    return 0.5 * (M + M.T)


def sgc_variables(n, ncon, nmeas):
    """Fresh cvxpy variables for a plant of order ``n`` with ``ncon`` controls, ``nmeas`` outputs."""
    import cvxpy as cp

    return SGCVariables(X=cp.Variable((n, n), symmetric=True, name="X"),
                        Y=cp.Variable((n, n), symmetric=True, name="Y"),
                        Ah=cp.Variable((n, n), name="Ah"),
                        Bh=cp.Variable((n, nmeas), name="Bh"),
                        Ch=cp.Variable((ncon, n), name="Ch"),
                        Dh=cp.Variable((ncon, nmeas), name="Dh"))


def sgc_affine(p, v):
    """The affine maps ``A(v), B(v), C(v), D(v), X(v)`` of SGC eq. (28)-(29).

    Parameters
    ----------
    p : rrrvib.synth.plant_checks.PlantParts
        Continuous-time plant blocks with ``D22 = 0``.
    v : SGCVariables

    Returns
    -------
    tuple of cvxpy expressions ``(Av, Bv, Cv, Dv, Xv)``.
    """
    import cvxpy as cp

    n = p.n
    I = np.eye(n)
    Av = cp.bmat([[p.A @ v.X + p.B2 @ v.Ch, p.A + p.B2 @ v.Dh @ p.C2],
                  [v.Ah, v.Y @ p.A + v.Bh @ p.C2]])
    Bv = cp.vstack([p.B1 + p.B2 @ v.Dh @ p.D21, v.Y @ p.B1 + v.Bh @ p.D21])
    Cv = cp.hstack([p.C1 @ v.X + p.D12 @ v.Ch, p.C1 + p.D12 @ v.Dh @ p.C2])
    Dv = p.D11 + p.D12 @ v.Dh @ p.D21
    Xv = cp.bmat([[v.X, I], [I, v.Y]])
    return Av, Bv, Cv, Dv, Xv


def hinf_lmi(Av, Bv, Cv, Dv, gamma):
    """Left-hand side of the H-infinity LMI of SGC eq. (34); ``< 0`` means ``||T_zw|| < gamma``.

    ``gamma`` may be a number or a cvxpy scalar variable. The result is symmetric.
    """
    import cvxpy as cp

    nw, nz = Bv.shape[1], Cv.shape[0]
    M = cp.bmat([[Av + Av.T, Bv, Cv.T],
                 [Bv.T, -gamma * np.eye(nw), Dv.T],
                 [Cv, Dv, -gamma * np.eye(nz)]])
    return sym(M)


def region_lmi(L, M, Av, Xv):
    """Left-hand side of the pole-region LMI ``[L_ij X(v) + M_ij A(v) + M_ji A(v)^T] < 0``."""
    import cvxpy as cp

    k = L.shape[0]
    rows = [[L[i, j] * Xv + M[i, j] * Av + M[j, i] * Av.T for j in range(k)] for i in range(k)]
    return sym(cp.bmat(rows))


def ga_lmis(p, X, Y, gamma):
    """Left-hand sides of the two projected H-infinity LMIs of Gahinet & Apkarian (1994).

    Parameters
    ----------
    p : PlantParts
        Continuous-time plant with ``D22 = 0``.
    X, Y : cvxpy symmetric variables (``R`` and ``S`` of the paper).
    gamma : float or cvxpy scalar.

    Returns
    -------
    list of symmetric cvxpy expressions, each ``< 0`` at a feasible point.

    Notes
    -----
    Gahinet & Apkarian, "A linear matrix inequality approach to H-infinity control", Int. J.
    Robust Nonlinear Control 4 (1994) 421-448, Thm 4.3: with ``N_X`` a basis of the null space
    of ``[B2^T, D12^T]`` and ``N_Y`` of ``[C2, D21]``::

        diag(N_X, I)^T [[A X + X A^T, X C1^T, B1], [C1 X, -g I, D11], [B1^T, D11^T, -g I]]
                       diag(N_X, I) < 0
        diag(N_Y, I)^T [[A^T Y + Y A, Y B1, C1^T], [B1^T Y, -g I, D11^T], [C1, D11, -g I]]
                       diag(N_Y, I) < 0

    together with ``[[X, I], [I, Y]] >= 0``. ``X`` and ``Y`` are the same as in SGC.
    """
    import cvxpy as cp

    nw, nz = p.B1.shape[1], p.C1.shape[0]
    out = []
    NX, NY = ga_bases(p)
    if NX.shape[1]:
        M = cp.bmat([[p.A @ X + X @ p.A.T, X @ p.C1.T, p.B1],
                     [p.C1 @ X, -gamma * np.eye(nz), p.D11],
                     [p.B1.T, p.D11.T, -gamma * np.eye(nw)]])
        T = sla.block_diag(NX, np.eye(nw))
        out.append(sym(T.T @ M @ T))
    if NY.shape[1]:
        M = cp.bmat([[p.A.T @ Y + Y @ p.A, Y @ p.B1, p.C1.T],
                     [p.B1.T @ Y, -gamma * np.eye(nw), p.D11.T],
                     [p.C1, p.D11, -gamma * np.eye(nz)]])
        T = sla.block_diag(NY, np.eye(nz))
        out.append(sym(T.T @ M @ T))
    return out


class ClarabelEngine(LMIEngine):
    """The steps by cvxpy + Clarabel, with certificates of infeasibility.

    Without a pole region the ``gamma`` and ``size`` steps use the projected LMIs of
    :func:`ga_lmis`, whose cones are smaller; the margin step is offered only as the ``joint``
    one, on the SGC variables, which the controller formula needs (and so is every step with a
    pole region): it delivers ``Ah .. Dh``, and no fixed-``X, Y`` ``controller`` step is needed.

    Parameters
    ----------
    plant, regions
        As for :class:`rrrvib.synth.lmi_problem.LMIEngine`.
    solver_opts : dict, optional
        Extra keyword arguments of ``cvxpy.Problem.solve`` (e.g. Clarabel tolerances).
    """

    name = "clarabel"
    # cvxpy's statuses (its own map of Clarabel's); "solver_error": cvxpy.error.SolverError
    STATUS = {"optimal": OPTIMAL, "optimal_inaccurate": OPTIMAL,
              "infeasible": INFEASIBLE, "infeasible_inaccurate": INFEASIBLE,
              "unbounded": FAILED, "unbounded_inaccurate": FAILED,
              "infeasible_or_unbounded": FAILED, "user_limit": FAILED, "solver_error": FAILED}

    def __init__(self, plant, regions=(), solver_opts=None):
        super().__init__(plant, regions)
        self.solver_opts = dict(solver_opts or {})

    def supports(self, step):
        return step.kind in ("gamma", "size") or (step.kind == "margin" and step.joint)

    def solve(self, step):
        import cvxpy as cp   # only on this route: the import alone takes about a second

        t0 = time.perf_counter()
        p = self.plant
        n, ncon, nmeas = p.n, p.B2.shape[1], p.C2.shape[0]
        g = cp.Variable(name="gamma") if step.kind == "gamma" else float(step.gamma)
        projected = step.kind != "margin" and not self.regions
        if projected:
            v = None
            X = cp.Variable((n, n), symmetric=True, name="X")
            Y = cp.Variable((n, n), symmetric=True, name="Y")
            Xv = cp.bmat([[X, np.eye(n)], [np.eye(n), Y]])
            cons = [L << -EPS * np.eye(L.shape[0]) for L in ga_lmis(p, X, Y, g)]
        else:
            v = sgc_variables(n, ncon, nmeas)
            X, Y = v.X, v.Y
            Av, Bv, Cv, Dv, Xv = sgc_affine(p, v)
            H = hinf_lmi(Av, Bv, Cv, Dv, g)
            cons = [H << -EPS * np.eye(H.shape[0])]
            cons += [region_lmi(L, M, Av, Xv) << -EPS * np.eye(2 * n * L.shape[0])
                     for L, M in self.regions]
        I2 = np.eye(2 * n)
        obj_var = None
        if step.kind == "gamma":
            cons.append(Xv >> EPS * I2)
            obj, obj_var = cp.Minimize(g), g
        elif step.kind == "size":
            obj_var = cp.Variable(name="t")
            cons += [Xv >> EPS * I2, X << obj_var * np.eye(n), Y << obj_var * np.eye(n)]
            obj = cp.Minimize(obj_var)
        else:
            obj_var = cp.Variable(name="mu")
            cons += [Xv >> obj_var * I2, X << step.t_bound * np.eye(n),
                     Y << step.t_bound * np.eye(n)]
            obj = cp.Maximize(obj_var)
        prob = cp.Problem(obj, cons)
        opts = {"solver": cp.CLARABEL, "accept_unknown": True}
        opts.update(self.solver_opts)
        try:
            prob.solve(**opts)
            solver_status = str(prob.status)
        except cp.error.SolverError:
            solver_status = "solver_error"
        total = time.perf_counter() - t0
        stats = prob.solver_stats
        solve_s = float(stats.solve_time) if stats is not None and stats.solve_time else 0.0
        res = StepResult(step, self.name, self.status(solver_status), solver_status,
                         setup_s=total - solve_s, solve_s=solve_s)
        if res.ok:
            res.X = _sym_value(X)
            res.Y = _sym_value(Y)
            res.value = float(obj_var.value)
            if v is not None:
                res.W = {k: np.asarray(getattr(v, k).value, float).reshape(getattr(v, k).shape)
                         for k in ("Ah", "Bh", "Ch", "Dh")}
        return res


def _sym_value(V):
    M = np.asarray(V.value, float)
    return 0.5 * (M + M.T)
