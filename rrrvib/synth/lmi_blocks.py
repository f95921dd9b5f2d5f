"""The LMIs of H-infinity output-feedback synthesis as numbers: the numpy side of the formulation.

Scherer, Gahinet & Chilali, "Multiobjective output-feedback control via LMI optimization",
IEEE Trans. Automatic Control 42(7), 1997, 896-911 (SGC below), and Gahinet & Apkarian, "A
linear matrix inequality approach to H-infinity control", Int. J. Robust Nonlinear Control 4
(1994) 421-448 (GA below). For a plant with ``D22 = 0`` the change of controller variables
(SGC eq. (28)-(29))::

    A(v) = [[A X + B2 Ch,  A + B2 Dh C2],        B(v) = [[B1 + B2 Dh D21],
            [Ah,           Y A + Bh C2 ]]                [Y B1 + Bh D21 ]]
    C(v) = [C1 X + D12 Ch,  C1 + D12 Dh C2]      D(v) = D11 + D12 Dh D21
    X(v) = [[X, I], [I, Y]]

makes the bounded-real lemma of the closed loop affine in ``v = (X, Y, Ah, Bh, Ch, Dh)`` and
``gamma`` (SGC eq. (34))::

    [[A(v) + A(v)^T,  B(v),        C(v)^T   ],
     [B(v)^T,         -gamma I,    D(v)^T   ],   <  0,       X(v) > 0,
     [C(v),           D(v),        -gamma I ]]

and pole clustering in an LMI region ``{s : L + M s + M^T conj(s) < 0}`` (Chilali & Gahinet,
"H-infinity design with pole placement constraints: an LMI approach", IEEE TAC 41(3), 1996)
becomes ``[L_ij X(v) + M_ij A(v) + M_ji A(v)^T]_ij < 0`` (SGC eq. (35)).

This module evaluates those blocks for numbers (the structured interior-point engine builds on
them); :mod:`rrrvib.synth.lmi_cvxpy` writes the same blocks as cvxpy expressions.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["lmi_regions", "w_plane_region", "ga_bases", "ga_lmis_np", "sgc_fixed_lyapunov"]


def lmi_regions(region, scale=1.0):
    """Characteristic matrices ``(L, M)`` of the LMI regions described by a dict.

    Parameters
    ----------
    region : dict or None
        Any of ``decay_rad_s`` (``Re s <= -a``), ``max_real_rad_s`` (``Re s >= -h``),
        ``radius_rad_s`` (``|s| <= r``) and ``disk_rad_s = (q, r)`` (``|s + q| <= r``).
    scale : float
        Frequency scale ``w0`` of the solved problem (``s = w0 s'``): the regions are returned in
        ``s'``.

    Returns
    -------
    list of (L, M) pairs of numpy arrays.
    """
    out = []
    if not region:
        return out
    known = {"decay_rad_s", "max_real_rad_s", "radius_rad_s", "disk_rad_s"}
    unknown = set(region) - known
    if unknown:
        raise ValueError(f"unknown region key(s) {sorted(unknown)}; expected {sorted(known)}")
    if region.get("decay_rad_s") is not None:
        a = float(region["decay_rad_s"]) / scale
        out.append((np.array([[2.0 * a]]), np.array([[1.0]])))
    if region.get("max_real_rad_s") is not None:
        h = float(region["max_real_rad_s"]) / scale
        out.append((np.array([[-2.0 * h]]), np.array([[-1.0]])))
    disks = []
    if region.get("radius_rad_s") is not None:
        disks.append((0.0, float(region["radius_rad_s"])))
    if region.get("disk_rad_s") is not None:
        q, r = region["disk_rad_s"]
        disks.append((float(q), float(r)))
    for q, r in disks:
        q, r = q / scale, r / scale
        out.append((np.array([[-r, q], [q, -r]]), np.array([[0.0, 1.0], [0.0, 0.0]])))
    return out


def w_plane_region(region, alpha):
    """Region of the w-plane problem of a discrete plant: ``radius_z`` becomes a disk in ``s``.

    Parameters
    ----------
    region : dict or None
        As for :func:`lmi_regions`, plus ``radius_z`` (``|z| <= rho``, ``0 < rho < 1``).
    alpha : float
        ``2 / dt`` of the bilinear map ``z = (alpha + s) / (alpha - s)`` [rad/s].

    Returns
    -------
    dict or None
        The region in ``s``; ``radius_z`` replaced by ``disk_rad_s``, the disk whose diameter
        joins the images of ``z = -rho`` and ``z = +rho`` (the map sends circles to circles and
        keeps the real axis).
    """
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


def ga_bases(p):
    """Orthonormal bases ``N_X`` of ``ker [B2^T, D12^T]`` and ``N_Y`` of ``ker [C2, D21]``."""
    return (sla.null_space(np.hstack([p.B2.T, p.D12.T])),
            sla.null_space(np.hstack([p.C2, p.D21])))


def ga_lmis_np(p, X, Y, gamma, bases=None):
    """The projected LMIs of :func:`rrrvib.synth.lmi_cvxpy.ga_lmis` (GA Thm 4.3) evaluated for numbers ``X``, ``Y``, ``gamma``.

    Returns the list ``[L_X(X, gamma), L_Y(Y, gamma)]`` (an entry is None when its null space is
    trivial); both are ``< 0`` at a feasible point.
    """
    NX, NY = ga_bases(p) if bases is None else bases
    nw, nz = p.B1.shape[1], p.C1.shape[0]
    out = [None, None]
    if NX.shape[1]:
        XC = X @ p.C1.T
        M = np.block([[p.A @ X + X @ p.A.T, XC, p.B1],
                      [XC.T, -gamma * np.eye(nz), p.D11],
                      [p.B1.T, p.D11.T, -gamma * np.eye(nw)]])
        r = NX.shape[1]
        T = np.zeros((M.shape[0], r + nw))
        T[:NX.shape[0], :r] = NX
        T[NX.shape[0]:, r:] = np.eye(nw)
        out[0] = T.T @ M @ T
    if NY.shape[1]:
        YB = Y @ p.B1
        M = np.block([[p.A.T @ Y + Y @ p.A, YB, p.C1.T],
                      [YB.T, -gamma * np.eye(nw), p.D11.T],
                      [p.C1, p.D11, -gamma * np.eye(nz)]])
        r = NY.shape[1]
        T = np.zeros((M.shape[0], r + nz))
        T[:NY.shape[0], :r] = NY
        T[NY.shape[0]:, r:] = np.eye(nz)
        out[1] = T.T @ M @ T
    return out


def sgc_fixed_lyapunov(p, X, Y, gamma):
    """The H-infinity LMI of SGC eq. (34) for fixed ``X``, ``Y`` as ``Psi + sym(P W Q^T)``.

    With ``W = [[Ah, Bh], [Ch, Dh]]`` the left-hand side of :func:`rrrvib.synth.lmi_cvxpy.hinf_lmi` is
    ``Psi + P W Q^T + Q W^T P^T`` where, in the block order ``(x, w, z)``::

        P = [[0, B2], [I, 0], [0, 0], [0, D12]],   Q = [[I, 0], [0, C2^T], [0, D21^T], [0, 0]]

    and ``Psi`` is the left-hand side at ``W = 0``.

    Returns
    -------
    (Psi, P, Q) : numpy arrays of shapes (k, k), (k, n + ncon), (k, n + nmeas),
    ``k = 2 n + nw + nz``.
    """
    n, nw, nz = p.n, p.B1.shape[1], p.C1.shape[0]
    ncon, nmeas = p.B2.shape[1], p.C2.shape[0]
    k = 2 * n + nw + nz
    A0 = np.block([[p.A @ X, p.A], [np.zeros((n, n)), Y @ p.A]])
    B0 = np.vstack([p.B1, Y @ p.B1])
    C0 = np.hstack([p.C1 @ X, p.C1])
    Psi = np.block([[A0 + A0.T, B0, C0.T],
                    [B0.T, -gamma * np.eye(nw), p.D11.T],
                    [C0, p.D11, -gamma * np.eye(nz)]])
    P = np.zeros((k, n + ncon))
    P[:n, n:] = p.B2
    P[n:2 * n, :n] = np.eye(n)
    P[2 * n + nw:, n:] = p.D12
    Q = np.zeros((k, n + nmeas))
    Q[:n, :n] = np.eye(n)
    Q[n:2 * n, n:] = p.C2.T
    Q[2 * n:2 * n + nw, n:] = p.D21.T
    return 0.5 * (Psi + Psi.T), P, Q
