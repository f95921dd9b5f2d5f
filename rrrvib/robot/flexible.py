"""Coupled rigid-flexible dynamics of the RRR robot with a flexible last link (7 DOF).

Generalised coordinates ``zeta = (q1, q2, q3, dy1, dy2, dz1, dz2)``: the three joint angles and the
amplitudes of the first two clamped-free bending modes of the tube along y3 and along z3
(assumed modes, ``w_y(x) = sum phi_k(x) dy_k``, unit tip deflection per mode).

The equations of motion are Kane's equations of the chain

    M(zeta) zeta_dd + b(zeta, zeta_d) + [f(qd); K delta + D delta_d] = [tau; 0]

where ``b`` holds the Coriolis/centripetal and gravity terms. Link 1 rotates about z0; link 2 is
a rigid body pivoting about the shoulder; link 3 is the rigid hub at the elbow plus the tube and
the tip mass, whose kinetic energy is evaluated exactly in the (rotating) frame 3 through the
modal integrals ``e_k``, ``h_k``, ``M_kl`` of :mod:`rrrvib.robot.beam` (no lumping). With friction
and damping removed the system is conservative: :func:`energy_nb` is its Hamiltonian.

The elastic force at the tip acts on the joints through the coupling blocks ``M_q,delta``: the
y3 modes couple into joints 2 and 3 (root bending moment ``h_k``), the z3 modes into joint 1,
the mechanism of eq. (2) of Kostić, de Jager, Steinbuch, "Robust attenuation of direct-drive
robot-tip vibrations".
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .params import (P_C3X, P_D1, P_DY, P_DZ, P_E, P_EPS, P_FC, P_FV, P_G, P_H, P_I1, P_I2XX,
                     P_I2YY, P_I2ZZ, P_J3X, P_J3Y, P_J3Z, P_KY, P_KZ, P_L2, P_L3, P_LC2, P_M2,
                     P_M3, P_MM, P_P3XX, P_PHIL)

N_WORK = 32


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def mass_bias_nb(z, zd, p, M, b):
    """Mass matrix ``M`` (7, 7) and bias ``b`` (7,) (velocity products and gravity) at (z, zd)."""
    q2, q3 = z[1], z[2]
    dy0, dy1, dz0, dz1 = z[3], z[4], z[5], z[6]
    qd1, qd2, qd3 = zd[0], zd[1], zd[2]
    vy0, vy1, vz0, vz1 = zd[3], zd[4], zd[5], zd[6]
    c2, s2 = np.cos(q2), np.sin(q2)
    c3, s3 = np.cos(q3), np.sin(q3)
    c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
    qd23 = qd2 + qd3
    l2, g = p[P_L2], p[P_G]
    e0, e1 = p[P_E], p[P_E + 1]
    h0, h1 = p[P_H], p[P_H + 1]
    M00, M01, M11 = p[P_MM], p[P_MM + 1], p[P_MM + 2]
    # modal mass products
    Mdy0, Mdy1 = M00 * dy0 + M01 * dy1, M01 * dy0 + M11 * dy1
    Mdz0, Mdz1 = M00 * dz0 + M01 * dz1, M01 * dz0 + M11 * dz1
    Mvy0, Mvy1 = M00 * vy0 + M01 * vy1, M01 * vy0 + M11 * vy1
    Mvz0, Mvz1 = M00 * vz0 + M01 * vz1, M01 * vz0 + M11 * vz1
    # link 3 mass properties in frame 3 (origin at the elbow)
    m = p[P_M3]
    cx, cy, cz = p[P_C3X], e0 * dy0 + e1 * dy1, e0 * dz0 + e1 * dz1
    cdy, cdz = e0 * vy0 + e1 * vy1, e0 * vz0 + e1 * vz1
    Pxx, Pxy, Pxz = p[P_P3XX], h0 * dy0 + h1 * dy1, h0 * dz0 + h1 * dz1
    Pyy, Pzz, Pyz = dy0 * Mdy0 + dy1 * Mdy1, dz0 * Mdz0 + dz1 * Mdz1, dy0 * Mdz0 + dy1 * Mdz1
    tr = Pxx + Pyy + Pzz
    Jxx, Jyy, Jzz = tr - Pxx + p[P_J3X], tr - Pyy + p[P_J3Y], tr - Pzz + p[P_J3Z]
    Jxy, Jxz, Jyz = -Pxy, -Pxz, -Pyz

    # ---- mass matrix: link 3 = W^T Mb W with body velocities (v_e, omega, delta_d) ----
    # W_v = [[0, l2 s3, 0], [0, l2 c3, 0], [-l2 c2, 0, 0]], W_w = [[s23,0,0],[c23,0,0],[0,1,1]]
    # columns of W for q1, q2 (q3 only through W_w[2]); the modal rows are the identity.
    # body-velocity vectors of unit q1, q2, q3 rates:
    # u1 = (v=(0,0,-l2 c2), w=(s23, c23, 0)); u2 = (v=(l2 s3, l2 c3, 0), w=(0,0,1)); u3 = (0, w=(0,0,1))
    for i in range(7):
        for j in range(7):
            M[i, j] = 0.0
    # body velocities of unit joint rates: u1 = (v=(0, 0, -l2 c2), w=(s23, c23, 0)),
    # u2 = (v=(l2 s3, l2 c3, 0), w=(0, 0, 1)), u3 = (v=0, w=(0, 0, 1)); the modal rates enter
    # with the identity. u_i^T Mb u_j = m v_i.v_j - v_i.(c x w_j) + w_i.(c x v_j) + w_i.J w_j.
    v1z = -l2 * c2
    v2x, v2y = l2 * s3, l2 * c3
    w1x, w1y = s23, c23
    Jw1x, Jw1y = Jxx * w1x + Jxy * w1y, Jxy * w1x + Jyy * w1y
    cw1x, cw1y, cw1z = _cross(cx, cy, cz, w1x, w1y, 0.0)
    cw3x, cw3y = cy, -cx
    cv2x, cv2y, cv2z = _cross(cx, cy, cz, v2x, v2y, 0.0)
    M[0, 0] = m * v1z * v1z - 2.0 * v1z * cw1z + w1x * Jw1x + w1y * Jw1y
    M[0, 1] = w1x * cv2x + w1y * cv2y + w1x * Jxz + w1y * Jyz
    M[0, 2] = w1x * Jxz + w1y * Jyz
    M[1, 1] = m * (v2x * v2x + v2y * v2y) - 2.0 * (v2x * cw3x + v2y * cw3y) + Jzz
    M[1, 2] = -(v2x * cw3x + v2y * cw3y) + Jzz
    M[2, 2] = Jzz
    M[1, 0] = M[0, 1]
    M[2, 0] = M[0, 2]
    M[2, 1] = M[1, 2]
    # joint-mode coupling: y mode k: v-part (0, e_k, 0), w-part (-Mdz_k, 0, h_k);
    # z mode k: v-part (0, 0, e_k), w-part (Mdy_k, -h_k, 0)
    ek = (e0, e1)
    hk = (h0, h1)
    mdy = (Mdy0, Mdy1)
    mdz = (Mdz0, Mdz1)
    for kk in range(2):
        cyq1 = -w1x * mdz[kk]
        czq1 = v1z * ek[kk] + w1x * mdy[kk] - w1y * hk[kk]
        cyq2 = v2y * ek[kk] + hk[kk]
        M[0, 3 + kk] = M[3 + kk, 0] = cyq1
        M[0, 5 + kk] = M[5 + kk, 0] = czq1
        M[1, 3 + kk] = M[3 + kk, 1] = cyq2
        M[2, 3 + kk] = M[3 + kk, 2] = hk[kk]
    M[3, 3], M[3, 4], M[4, 3], M[4, 4] = M00, M01, M01, M11
    M[5, 5], M[5, 6], M[6, 5], M[6, 6] = M00, M01, M01, M11
    # link 1 and link 2 (rigid, pivoting about the shoulder; COM along x2)
    m2, lc2 = p[P_M2], p[P_LC2]
    I2x, J2y, J2z = p[P_I2XX], p[P_I2YY] + m2 * lc2 * lc2, p[P_I2ZZ] + m2 * lc2 * lc2
    M[0, 0] += p[P_I1] + I2x * s2 * s2 + J2y * c2 * c2
    M[1, 1] += J2z

    # ---- bias: Kane's generalised inertia forces with zeta_dd = 0, gravity included ----
    for i in range(7):
        b[i] = 0.0
    # link 2: omega, alpha in frame 2; gravity as an upward acceleration of the frame
    w0, w1, w2 = s2 * qd1, c2 * qd1, qd2
    a0, a1 = c2 * qd2 * qd1, -s2 * qd2 * qd1
    Jw0, Jw1, Jw2 = I2x * w0, J2y * w1, J2z * w2
    x0, x1, x2 = _cross(w0, w1, w2, Jw0, Jw1, Jw2)
    N0 = I2x * a0 + x0
    N1 = J2y * a1 + x1
    N2 = x2 + m2 * lc2 * g * c2
    b[0] += s2 * N0 + c2 * N1
    b[1] += N2
    # link 3
    wx, wy, wz = s23 * qd1, c23 * qd1, qd23
    vx, vy, vz = l2 * s3 * qd2, l2 * c3 * qd2, -l2 * c2 * qd1
    t0, t1, t2 = _cross(wx, wy, wz, vx, vy, vz)
    aex = l2 * c3 * qd3 * qd2 + t0 + g * s23
    aey = -l2 * s3 * qd3 * qd2 + t1 + g * c23
    aez = l2 * s2 * qd2 * qd1 + t2
    alx, aly = c23 * qd23 * qd1, -s23 * qd23 * qd1
    # F = m a_e + alpha x c + w x (w x c) + 2 w x c_d
    t0, t1, t2 = _cross(alx, aly, 0.0, cx, cy, cz)
    u0, u1, u2 = _cross(wx, wy, wz, cx, cy, cz)
    r0, r1, r2 = _cross(wx, wy, wz, u0, u1, u2)
    k0, k1, k2 = _cross(wx, wy, wz, 0.0, cdy, cdz)
    F0 = m * aex + t0 + r0 + 2 * k0
    F1 = m * aey + t1 + r1 + 2 * k1
    F2 = m * aez + t2 + r2 + 2 * k2
    # N = c x a_e + J alpha + w x (J w) + 2 (w tr(Q) - Q w),  Q = int s_d s^T dm
    t0, t1, t2 = _cross(cx, cy, cz, aex, aey, aez)
    Ja0 = Jxx * alx + Jxy * aly
    Ja1 = Jxy * alx + Jyy * aly
    Ja2 = Jxz * alx + Jyz * aly
    Jw0 = Jxx * wx + Jxy * wy + Jxz * wz
    Jw1 = Jxy * wx + Jyy * wy + Jyz * wz
    Jw2 = Jxz * wx + Jyz * wy + Jzz * wz
    r0, r1, r2 = _cross(wx, wy, wz, Jw0, Jw1, Jw2)
    hvy, hvz = h0 * vy0 + h1 * vy1, h0 * vz0 + h1 * vz1
    vyMdy, vyMdz = vy0 * Mdy0 + vy1 * Mdy1, vy0 * Mdz0 + vy1 * Mdz1
    vzMdy, vzMdz = vz0 * Mdy0 + vz1 * Mdy1, vz0 * Mdz0 + vz1 * Mdz1
    trQ = vyMdy + vzMdz
    Qw1 = hvy * wx + vyMdy * wy + vyMdz * wz
    Qw2 = hvz * wx + vzMdy * wy + vzMdz * wz
    G0 = t0 + Ja0 + r0 + 2 * (wx * trQ)
    G1 = t1 + Ja1 + r1 + 2 * (wy * trQ - Qw1)
    G2 = t2 + Ja2 + r2 + 2 * (wz * trQ - Qw2)
    b[0] += -l2 * c2 * F2 + s23 * G0 + c23 * G1
    b[1] += l2 * s3 * F0 + l2 * c3 * F1 + G2
    b[2] += G2
    # modal equations: int phi_k A_y dm, int phi_k A_z dm
    wsq = wx * wx + wy * wy + wz * wz
    cyk = (wx * h0 + wy * Mdy0 + wz * Mdz0, wx * h1 + wy * Mdy1 + wz * Mdz1)
    b[3] = e0 * aey - alx * Mdz0 + wy * cyk[0] - wsq * Mdy0 - 2 * wx * Mvz0
    b[4] = e1 * aey - alx * Mdz1 + wy * cyk[1] - wsq * Mdy1 - 2 * wx * Mvz1
    b[5] = e0 * aez + alx * Mdy0 - aly * h0 + wz * cyk[0] - wsq * Mdz0 + 2 * wx * Mvy0
    b[6] = e1 * aez + alx * Mdy1 - aly * h1 + wz * cyk[1] - wsq * Mdz1 + 2 * wx * Mvy1


@njit(cache=True)
def friction_nb(qd, p, out):
    """Joint friction ``F_v qd + F_c tanh(qd / eps)`` (3,)."""
    eps = p[P_EPS]
    for j in range(3):
        out[j] = p[P_FV + j] * qd[j] + p[P_FC + j] * np.tanh(qd[j] / eps)


@njit(cache=True)
def elastic_nb(z, zd, p, out):
    """Elastic and damping forces ``K delta + D delta_d`` of the modal coordinates (4,)."""
    for a in range(2):
        ko = P_KY if a == 0 else P_KZ
        do = P_DY if a == 0 else P_DZ
        i0 = 3 + 2 * a
        d0, d1, v0, v1 = z[i0], z[i0 + 1], zd[i0], zd[i0 + 1]
        out[2 * a] = p[ko] * d0 + p[ko + 1] * d1 + p[do] * v0 + p[do + 1] * v1
        out[2 * a + 1] = p[ko + 1] * d0 + p[ko + 2] * d1 + p[do + 1] * v0 + p[do + 2] * v1


@njit(cache=True)
def structured_solve_nb(M, x, ws):
    """Solve ``M x = rhs`` in place for the 7-DOF mass matrix by its Schur complement.

    ``M = [[A, B], [B^T, C]]`` with ``A`` the 3x3 joint block and ``C = diag(M_phi, M_phi)`` the
    constant modal-mass block: ``(A - B C^-1 B^T) qdd = r_q - B C^-1 r_delta``,
    ``delta_dd = C^-1 (r_delta - B^T qdd)``.
    """
    m00, m01, m11 = M[3, 3], M[3, 4], M[4, 4]
    det = m00 * m11 - m01 * m01
    i00, i01, i11 = m11 / det, -m01 / det, m00 / det
    # workspace: G = ws[0:12] (3x4), S = ws[12:21] (3x3), r = ws[21:24], rd = ws[24:28]
    for i in range(3):
        for a in range(2):
            b0, b1 = M[i, 3 + 2 * a], M[i, 4 + 2 * a]
            ws[4 * i + 2 * a] = b0 * i00 + b1 * i01
            ws[4 * i + 2 * a + 1] = b0 * i01 + b1 * i11
    for i in range(3):
        acc = x[i]
        for k in range(4):
            acc -= ws[4 * i + k] * x[3 + k]
        ws[21 + i] = acc
        for j in range(i, 3):
            acc = M[i, j]
            for k in range(4):
                acc -= ws[4 * i + k] * M[j, 3 + k]
            ws[12 + 3 * i + j] = acc
            ws[12 + 3 * j + i] = acc
    # 3x3 Cholesky
    l00 = np.sqrt(ws[12])
    l10 = ws[15] / l00
    l20 = ws[18] / l00
    l11 = np.sqrt(ws[16] - l10 * l10)
    l21 = (ws[19] - l20 * l10) / l11
    l22 = np.sqrt(ws[20] - l20 * l20 - l21 * l21)
    y0 = ws[21] / l00
    y1 = (ws[22] - l10 * y0) / l11
    y2 = (ws[23] - l20 * y0 - l21 * y1) / l22
    q2 = y2 / l22
    q1 = (y1 - l21 * q2) / l11
    q0 = (y0 - l10 * q1 - l20 * q2) / l00
    for k in range(4):
        ws[24 + k] = x[3 + k] - (M[0, 3 + k] * q0 + M[1, 3 + k] * q1 + M[2, 3 + k] * q2)
    x[0], x[1], x[2] = q0, q1, q2
    for a in range(2):
        r0, r1 = ws[24 + 2 * a], ws[25 + 2 * a]
        x[3 + 2 * a] = i00 * r0 + i01 * r1
        x[4 + 2 * a] = i01 * r0 + i11 * r1


@njit(cache=True)
def accelerations_nb(z, zd, tau, p, zdd, M, b, work):
    """Generalised accelerations ``zdd`` (7,) under joint torques ``tau`` (3,).

    ``work`` is a scratch array of at least :data:`N_WORK` floats.
    """
    mass_bias_nb(z, zd, p, M, b)
    friction_nb(zd, p, work)
    for j in range(3):
        zdd[j] = tau[j] - work[j] - b[j]
    elastic_nb(z, zd, p, work)
    for k in range(4):
        zdd[3 + k] = -work[k] - b[3 + k]
    structured_solve_nb(M, zdd, work[4:])


@njit(cache=True)
def tip_specific_force_nb(z, zd, zdd, p, out):
    """Specific force (acceleration minus gravity) of the deflected tip in frame 3 (3,)."""
    q2, q3 = z[1], z[2]
    qd1, qd2, qd3 = zd[0], zd[1], zd[2]
    c2, s2 = np.cos(q2), np.sin(q2)
    c3, s3 = np.cos(q3), np.sin(q3)
    c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
    qd23 = qd2 + qd3
    l2, g, L = p[P_L2], p[P_G], p[P_L3]
    pl0, pl1 = p[P_PHIL], p[P_PHIL + 1]
    wx, wy, wz = s23 * qd1, c23 * qd1, qd23
    vx, vy, vz = l2 * s3 * qd2, l2 * c3 * qd2, -l2 * c2 * qd1
    t0, t1, t2 = _cross(wx, wy, wz, vx, vy, vz)
    aex = l2 * c3 * qd3 * qd2 + t0 + g * s23 + l2 * s3 * zdd[1]
    aey = -l2 * s3 * qd3 * qd2 + t1 + g * c23 + l2 * c3 * zdd[1]
    aez = l2 * s2 * qd2 * qd1 + t2 - l2 * c2 * zdd[0]
    alx = c23 * qd23 * qd1 + s23 * zdd[0]
    aly = -s23 * qd23 * qd1 + c23 * zdd[0]
    alz = zdd[1] + zdd[2]
    sx, sy, sz = L, pl0 * z[3] + pl1 * z[4], pl0 * z[5] + pl1 * z[6]
    sdy, sdz = pl0 * zd[3] + pl1 * zd[4], pl0 * zd[5] + pl1 * zd[6]
    sddy, sddz = pl0 * zdd[3] + pl1 * zdd[4], pl0 * zdd[5] + pl1 * zdd[6]
    t0, t1, t2 = _cross(alx, aly, alz, sx, sy, sz)
    u0, u1, u2 = _cross(wx, wy, wz, sx, sy, sz)
    r0, r1, r2 = _cross(wx, wy, wz, u0, u1, u2)
    k0, k1, k2 = _cross(wx, wy, wz, 0.0, sdy, sdz)
    out[0] = aex + t0 + r0 + 2 * k0
    out[1] = aey + t1 + r1 + 2 * k1 + sddy
    out[2] = aez + t2 + r2 + 2 * k2 + sddz


@njit(cache=True)
def energy_nb(z, zd, p):
    """Total mechanical energy ``T + V_gravity + V_elastic`` [J] (zero of V_gravity at z0 = 0)."""
    M = np.empty((7, 7))
    b = np.empty(7)
    mass_bias_nb(z, zd, p, M, b)
    T = 0.0
    for i in range(7):
        for j in range(7):
            T += 0.5 * zd[i] * M[i, j] * zd[j]
    s2, c23, s23 = np.sin(z[1]), np.cos(z[1] + z[2]), np.sin(z[1] + z[2])
    g = p[P_G]
    cy = p[P_E] * z[3] + p[P_E + 1] * z[4]
    V = g * p[P_M2] * (p[P_D1] + p[P_LC2] * s2)
    V += g * (p[P_M3] * (p[P_D1] + p[P_L2] * s2) + p[P_C3X] * s23 + cy * c23)
    for a in range(2):
        ko = P_KY if a == 0 else P_KZ
        d0, d1 = z[3 + 2 * a], z[4 + 2 * a]
        V += 0.5 * (p[ko] * d0 * d0 + 2 * p[ko + 1] * d0 * d1 + p[ko + 2] * d1 * d1)
    return T + V


@njit(cache=True)
def rigid_model_ws_nb(q, qd, pm, H, h, z, zd, M, b, fr):
    """:func:`rigid_model_nb` with caller-provided scratch arrays (7,), (7,), (7, 7), (7,), (3,)."""
    for j in range(7):
        z[j] = 0.0
        zd[j] = 0.0
    for j in range(3):
        z[j] = q[j]
        zd[j] = qd[j]
    mass_bias_nb(z, zd, pm, M, b)
    friction_nb(qd, pm, fr)
    for i in range(3):
        h[i] = b[i] + fr[i]
        for j in range(3):
            H[i, j] = M[i, j]


@njit(cache=True)
def rigid_model_nb(q, qd, pm, H, h):
    """Rigid-body model of eq. (1) (tube rigid): ``H(q)`` (3, 3) and ``h(q, qd)`` (3,)."""
    rigid_model_ws_nb(q, qd, pm, H, h, np.empty(7), np.empty(7), np.empty((7, 7)), np.empty(7),
                      np.empty(3))


@njit(cache=True)
def state_derivative_nb(x, tau, p, xd, M, b, work, zdd):
    """``xd = f(x, tau)`` for the state ``x = (zeta, zeta_d)`` (14,)."""
    z = x[:7]
    zd = x[7:]
    accelerations_nb(z, zd, tau, p, zdd, M, b, work)
    for i in range(7):
        xd[i] = x[7 + i]
        xd[7 + i] = zdd[i]
