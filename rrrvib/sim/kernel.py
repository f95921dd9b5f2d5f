"""Compiled time integration of the composed loop: robot + sensors + controller + compensator.

One control period ``k`` (sample time ``t_k = k T``):

1. sample the sensors: encoder ``q_enc = quantise(q(t_k))``; accelerometer
   ``y_k = HP(C a(t_k^-)) + n_k`` with ``a(t_k^-)`` the tip specific force in frame 3 under the
   torque held over the previous period;
2. observer ``xhat_k = A_obs xhat_{k-1} + L q_enc`` per joint (gives ``qd_hat``, ``qdd_hat``);
3. motion controller eq. (5) ``tau_q``;
4. compensator ``u_k = C x_c + D v_k``, ``x_c <- A x_c + B v_k`` on ``v_k = y_k - y_ref,k``
   (``y_ref`` the expected accelerometer output of the reference motion, zero by default; off
   before ``enable``; state reset to zero at ``enable``, output ramped in linearly over
   ``n_ramp`` samples);
5. ``tau_cmd = tau_q + J_up^T(q_enc) 0_3R(q_enc) (f_ext_k + u_k)`` (eqs. 7, 8, 10), saturated
   at the torque limits;
6. fixed-step RK4 of the 7-DOF robot over ``[t_k, t_{k+1}]`` with ``tau`` held (ZOH) in
   ``n_sub`` sub-steps.

Runs are independent (``prange`` over runs, no shared reductions), so results are bitwise the
same for any number of threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..robot.controller import computed_torque_ws_nb
from ..robot.flexible import (N_WORK, accelerations_nb, state_derivative_nb,
                               tip_specific_force_nb)
from ..robot.kinematics import force_map_ws_nb, rotation_03_nb, tip_position_nb
from ..robot.params import P_PHIL
from ..robot.sensors import quantise_nb


@njit(cache=True)
def rk4_step_nb(x, tau, p, h, k1, k2, k3, k4, xt, M, b, work, zdd):
    """One classical Runge-Kutta step of length ``h`` of the robot state ``x`` (14,), in place."""
    n = x.shape[0]
    state_derivative_nb(x, tau, p, k1, M, b, work, zdd)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    state_derivative_nb(xt, tau, p, k2, M, b, work, zdd)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    state_derivative_nb(xt, tau, p, k3, M, b, work, zdd)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    state_derivative_nb(xt, tau, p, k4, M, b, work, zdd)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def specific_force_nb(x, tau, p, out, M, b, work, zdd):
    """Tip specific force in frame 3 at state ``x`` under joint torque ``tau``."""
    accelerations_nb(x[:7], x[7:], tau, p, zdd, M, b, work)
    tip_specific_force_nb(x[:7], x[7:], zdd, p, out)


@njit(cache=True)
def free_response_nb(x0, p, h, n_steps, n_every):
    """Integrate the robot with zero joint torque; return the states every ``n_every`` steps."""
    x = x0.copy()
    n_out = n_steps // n_every + 1
    out = np.empty((n_out, x.shape[0]))
    k1, k2, k3, k4, xt = (np.empty(14), np.empty(14), np.empty(14), np.empty(14), np.empty(14))
    M, b, work, zdd = np.empty((7, 7)), np.empty(7), np.empty(N_WORK), np.empty(7)
    tau = np.zeros(3)
    out[0] = x
    j = 1
    for i in range(1, n_steps + 1):
        rk4_step_nb(x, tau, p, h, k1, k2, k3, k4, xt, M, b, work, zdd)
        if i % n_every == 0:
            out[j] = x
            j += 1
    return out


@njit(cache=True)
def _run_one(r, p, pm, kp, kd, tlim, enc_step, A_obs, L_obs, hp_a, hp_b, xtalk, noise,
             q_ref, qd_ref, qdd_ref, f_ext, y_ref, Ac, Bc, Cc, Dc, enable, n_ramp, x0, tau0, n_sub,
             dt, rec0, o_q, o_enc, o_qd, o_qdd, o_acc, o_tau, o_cmd, o_fc, o_tip, o_modal, viol):
    n = f_ext.shape[1]
    n_ref = q_ref.shape[1]
    nc = Ac.shape[0]
    h = dt / n_sub
    x = x0[r].copy()
    tau_prev = tau0[r].copy()
    k1, k2, k3, k4, xt = (np.empty(14), np.empty(14), np.empty(14), np.empty(14), np.empty(14))
    M, b, work, zdd = np.empty((7, 7)), np.empty(7), np.empty(N_WORK), np.empty(7)
    asf = np.empty(3)
    u = np.empty(3)
    yacc = np.empty(3)
    xh = np.empty(3)
    enc = np.empty(3)
    xhat = np.zeros((3, 3))
    xnew = np.empty(3)
    tq = np.empty(3)
    tcmd = np.empty(3)
    tau = np.empty(3)
    fvec = np.empty(3)
    fc = np.zeros(3)
    Fm = np.empty((3, 3))
    R = np.empty((3, 3))
    tip = np.empty(3)
    xc = np.zeros(nc)
    xc_new = np.zeros(nc)
    uc = np.zeros(3)
    yc = np.empty(3)
    n_yref = y_ref.shape[1]
    Hs, hs, vs, zs, zds, Ms, bs, frs = (np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(7),
                                        np.empty(7), np.empty((7, 7)), np.empty(7), np.empty(3))
    Js = np.empty((3, 3))
    # sensor and observer start in steady state at the initial condition
    specific_force_nb(x, tau_prev, p, asf, M, b, work, zdd)
    for i in range(3):
        acc = 0.0
        for j in range(3):
            acc += xtalk[i, j] * asf[j]
        xh[i] = acc / (1.0 - hp_a)
    quantise_nb(x[:3], enc_step, enc)
    for j in range(3):
        xhat[j, 0] = enc[j]
        xhat[j, 1] = x[7 + j]
        xhat[j, 2] = 0.0
    count = 0
    for k in range(n):
        # 1. sensors
        if k > 0:
            specific_force_nb(x, tau_prev, p, asf, M, b, work, zdd)
        for i in range(3):
            acc = 0.0
            for j in range(3):
                acc += xtalk[i, j] * asf[j]
            u[i] = acc
        for i in range(3):
            yacc[i] = hp_b * u[i] + hp_b * (hp_a - 1.0) * xh[i] + noise[r, k, i]
            xh[i] = hp_a * xh[i] + u[i]
        quantise_nb(x[:3], enc_step, enc)
        # 2. observer
        if k > 0:
            for j in range(3):
                for i in range(3):
                    xnew[i] = (A_obs[i, 0] * xhat[j, 0] + A_obs[i, 1] * xhat[j, 1]
                               + A_obs[i, 2] * xhat[j, 2] + L_obs[i] * enc[j])
                for i in range(3):
                    xhat[j, i] = xnew[i]
        # 3. motion controller, eq. (5)
        kr = k if k < n_ref else n_ref - 1
        computed_torque_ws_nb(q_ref[r, kr], qd_ref[r, kr], qdd_ref[r, kr], enc, xhat[:, 1],
                              kp, kd, pm, tq, Hs, hs, vs, zs, zds, Ms, bs, frs)
        # 4. compensator (bumpless enable)
        if k >= enable[r]:
            ky = k if k < n_yref else n_yref - 1
            for j in range(3):
                yc[j] = yacc[j] - y_ref[r, ky, j]
            if k == enable[r]:
                for i in range(nc):
                    xc[i] = 0.0
            ramp = (k - enable[r] + 1) / n_ramp
            if ramp > 1.0:
                ramp = 1.0
            for i in range(3):
                acc = 0.0
                for j in range(nc):
                    acc += Cc[i, j] * xc[j]
                for j in range(3):
                    acc += Dc[i, j] * yc[j]
                uc[i] = acc
                fc[i] = ramp * acc
            for i in range(nc):
                acc = 0.0
                for j in range(nc):
                    acc += Ac[i, j] * xc[j]
                for j in range(3):
                    acc += Bc[i, j] * yc[j]
                xc_new[i] = acc
            for i in range(nc):
                xc[i] = xc_new[i]
        # 5. eq. (10) + (7): force in frame 3 through J_up^T 0_3R at the measured angles
        force_map_ws_nb(enc, p, Fm, Js, R)
        for i in range(3):
            fvec[i] = f_ext[r, k, i] + fc[i]
        over = False
        for i in range(3):
            acc = tq[i]
            for j in range(3):
                acc += Fm[i, j] * fvec[j]
            tcmd[i] = acc
            if acc > tlim[i]:
                tau[i] = tlim[i]
                over = True
            elif acc < -tlim[i]:
                tau[i] = -tlim[i]
                over = True
            else:
                tau[i] = acc
        if over:
            count += 1
        # record the sample
        if k >= rec0:
            kk = k - rec0
            if o_q.shape[1] > 1:
                for i in range(3):
                    o_q[r, kk, i] = x[i]
            if o_enc.shape[1] > 1:
                for i in range(3):
                    o_enc[r, kk, i] = enc[i]
            if o_qd.shape[1] > 1:
                for i in range(3):
                    o_qd[r, kk, i] = xhat[i, 1]
            if o_qdd.shape[1] > 1:
                for i in range(3):
                    o_qdd[r, kk, i] = xhat[i, 2]
            if o_acc.shape[1] > 1:
                for i in range(3):
                    o_acc[r, kk, i] = yacc[i]
            if o_tau.shape[1] > 1:
                for i in range(3):
                    o_tau[r, kk, i] = tau[i]
            if o_cmd.shape[1] > 1:
                for i in range(3):
                    o_cmd[r, kk, i] = tcmd[i]
            if o_fc.shape[1] > 1:
                for i in range(3):
                    o_fc[r, kk, i] = fc[i]
            if o_tip.shape[1] > 1:
                tip_position_nb(x[:3], p, tip)
                rotation_03_nb(x[:3], R)
                wy = p[P_PHIL] * x[3] + p[P_PHIL + 1] * x[4]
                wz = p[P_PHIL] * x[5] + p[P_PHIL + 1] * x[6]
                for i in range(3):
                    o_tip[r, kk, i] = tip[i] + R[i, 1] * wy + R[i, 2] * wz
            if o_modal.shape[1] > 1:
                for i in range(4):
                    o_modal[r, kk, i] = x[3 + i]
        # 6. integrate over the period with the torque held
        for s in range(n_sub):
            rk4_step_nb(x, tau, p, h, k1, k2, k3, k4, xt, M, b, work, zdd)
        for i in range(3):
            tau_prev[i] = tau[i]
    viol[r] = count


@njit(parallel=True, cache=True)
def simulate_kernel(p, pm, kp, kd, tlim, enc_step, A_obs, L_obs, hp_a, hp_b, xtalk, noise,
                    q_ref, qd_ref, qdd_ref, f_ext, y_ref, Ac, Bc, Cc, Dc, enable, n_ramp, x0,
                    tau0, n_sub, dt, rec0, o_q, o_enc, o_qd, o_qdd, o_acc, o_tau, o_cmd, o_fc,
                    o_tip, o_modal, viol):
    """Simulate ``f_ext.shape[0]`` independent runs of the composed loop (see module doc)."""
    n_runs = f_ext.shape[0]
    for r in prange(n_runs):
        _run_one(r, p, pm, kp, kd, tlim, enc_step, A_obs, L_obs, hp_a, hp_b, xtalk, noise,
                 q_ref, qd_ref, qdd_ref, f_ext, y_ref, Ac, Bc, Cc, Dc, enable, n_ramp, x0, tau0,
                 n_sub, dt, rec0, o_q, o_enc, o_qd, o_qdd, o_acc, o_tau, o_cmd, o_fc, o_tip,
                 o_modal, viol)
