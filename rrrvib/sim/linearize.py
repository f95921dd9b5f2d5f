"""The sampled-data closed loop linearised about a static configuration: the twin's "truth".

The continuous robot is linearised about the rest state of :func:`static_equilibrium`
(central differences of the compiled dynamics), discretised exactly under ZOH at the control
rate, and closed with the same discrete parts that :mod:`rrrvib.sim.kernel` runs: encoder
(quantisation left out), observer, computed-torque controller eq. (5), accelerometer (cross-talk
and high-pass, noise left out), optional compensator eq. (7) and the force path eq. (10). The
sample ordering is the kernel's, so for small signals ``simulate`` and the model agree to the
integration error.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import expm

from ..analysis.freqresp import freqresp_points
from ..robot.flexible import N_WORK, state_derivative_nb
from ..robot.kinematics import force_map_nb
from ..robot.params import TwinParams
from ..robot.sensors import highpass_coefficients, observer_matrices
from ..robot.controller import computed_torque_nb
from .equilibrium import static_equilibrium
from .kernel import specific_force_nb
from .simulate import compensator_matrices


@dataclass(frozen=True)
class LinearTwin:
    """Linearised closed loop at one configuration.

    Attributes
    ----------
    sys_accel : control.StateSpace
        Discrete (``dt = 1/fs``) model from ``f_ext_3`` [N] (3) to the accelerometer output [m/s^2]
        (3), cross-talk and 3 Hz high-pass included: what :func:`simulate` returns as
        ``accel_3_m_s2`` without noise.
    sys_accel_true : control.StateSpace
        Same input, output the true specific force of the tip in frame 3 (no sensor dynamics).
    sys_torque : control.StateSpace
        Discrete model from a torque disturbance added at the robot's joints [N m] (3) to the
        torque the controller commands, ``tau_q`` of eq. (5) plus the compensator's eq. (10)
        share [N m] (3). Loop ``j`` broken at joint ``j``'s torque, the others closed:
        ``L_j = -T_jj / (1 + T_jj)`` (:func:`joint_loop`).
    poles_z : ndarray
        All closed-loop poles (z-plane).
    freq_y_hz, damping_y, freq_z_hz, damping_z : ndarray (2,)
        Frequency [Hz] and damping ratio of the closed-loop modes dominated by the first and
        second bending mode along y3 and along z3 (``s = ln(z) / T``).
    q_eq_rad : ndarray (3,)
        Joint angles at rest; ``modal_eq_m`` (4,) the static sag; ``tau_eq_nm`` (3,) the torques.
    plant_a, plant_b, plant_c, plant_d : ndarray
        The continuous linearised robot ``x_d = A x + B tau``, ``a_3 = C x + D tau`` about rest,
        state ``(zeta, zeta_d)`` (14).
    """

    sys_accel: control.StateSpace
    sys_accel_true: control.StateSpace
    sys_torque: control.StateSpace
    poles_z: np.ndarray
    freq_y_hz: np.ndarray
    damping_y: np.ndarray
    freq_z_hz: np.ndarray
    damping_z: np.ndarray
    q_eq_rad: np.ndarray
    modal_eq_m: np.ndarray
    tau_eq_nm: np.ndarray
    plant_a: np.ndarray
    plant_b: np.ndarray
    plant_c: np.ndarray
    plant_d: np.ndarray


_STEP_X = np.r_[np.full(3, 1e-6), np.full(4, 1e-8), np.full(3, 1e-5), np.full(4, 1e-6)]
_STEP_TAU = 1e-4


def linearize_plant(params: TwinParams, zeta_eq, tau_eq):
    """Continuous linearisation ``(A, B, C, D)`` of the robot and its tip specific force."""
    p = params.pack()
    M, b, work, zdd = np.empty((7, 7)), np.empty(7), np.empty(N_WORK), np.empty(7)
    x_eq = np.concatenate([zeta_eq, np.zeros(7)])

    def f(x, tau):
        xd = np.empty(14)
        state_derivative_nb(x, tau, p, xd, M, b, work, zdd)
        return xd

    def y(x, tau):
        out = np.empty(3)
        specific_force_nb(x, tau, p, out, M, b, work, zdd)
        return out

    A, C = np.empty((14, 14)), np.empty((3, 14))
    for i in range(14):
        e = np.zeros(14)
        e[i] = _STEP_X[i]
        A[:, i] = (f(x_eq + e, tau_eq) - f(x_eq - e, tau_eq)) / (2 * e[i])
        C[:, i] = (y(x_eq + e, tau_eq) - y(x_eq - e, tau_eq)) / (2 * e[i])
    B, D = np.empty((14, 3)), np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = _STEP_TAU
        B[:, j] = (f(x_eq, tau_eq + e) - f(x_eq, tau_eq - e)) / (2 * _STEP_TAU)
        D[:, j] = (y(x_eq, tau_eq + e) - y(x_eq, tau_eq - e)) / (2 * _STEP_TAU)
    return A, B, C, D


def zoh(A, B, dt):
    """Exact zero-order-hold discretisation ``(Phi, Gamma)``."""
    n, m = B.shape
    E = np.zeros((n + m, n + m))
    E[:n, :n], E[:n, n:] = A, B
    F = expm(E * dt)
    return F[:n, :n], F[:n, n:]


def linearize(params: TwinParams, q_config, compensator=None) -> LinearTwin:
    """Sampled-data closed loop about the static configuration ``q_config``.

    Parameters
    ----------
    params : TwinParams
    q_config : array_like (3,)
        Joint reference held by the motion controller [rad].
    compensator : tuple (A, B, C, D) or discrete StateSpace, optional
        Vibration compensator (accelerometer output -> force in frame 3), closed as in
        :func:`rrrvib.sim.simulate.simulate_batch` (fully ramped in).

    Returns
    -------
    LinearTwin

    Notes
    -----
    State of the discrete model: robot ``x_k`` (14), torque of the previous period (the
    accelerometer samples ``a(t_k^-)``) (3), observer (9), high-pass (3), compensator (n_c).
    The eq. (10) force map ``J_up^T 0_3R`` is evaluated at rest (its variation multiplies the
    zero rest force). Kostić, de Jager, Steinbuch, "Robust attenuation of direct-drive
    robot-tip vibrations", eqs. (5), (7), (8), (10).
    """
    q_config = np.asarray(q_config, dtype=float)
    c, s = params.controller, params.sensor
    T = 1.0 / c.fs_hz
    zeta_eq, tau_eq = static_equilibrium(params, q_config)
    Ac_, Bc_, Ca, Da = linearize_plant(params, zeta_eq, tau_eq)
    Phi, Gam = zoh(Ac_, Bc_, T)
    # controller linear maps about rest: dtau = Kq denc + Kv dqd_hat
    pm = params.pack(mismatch=True)
    zero = np.zeros(3)
    Kq, Kv = np.empty((3, 3)), np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1.0
        tp, tm = np.empty(3), np.empty(3)
        computed_torque_nb(q_config, zero, zero, zeta_eq[:3] + e, zero, c.kp, c.kd, pm, tp)
        computed_torque_nb(q_config, zero, zero, zeta_eq[:3] - e, zero, c.kp, c.kd, pm, tm)
        Kq[:, j] = (tp - tm) / 2
        computed_torque_nb(q_config, zero, zero, zeta_eq[:3], e, c.kp, c.kd, pm, tp)
        computed_torque_nb(q_config, zero, zero, zeta_eq[:3], -e, c.kp, c.kd, pm, tm)
        Kv[:, j] = (tp - tm) / 2
    Fm = np.empty((3, 3))
    force_map_nb(zeta_eq[:3].copy(), params.pack(), Fm)
    _, L_obs, A_obs = observer_matrices(c.fs_hz, c.observer_bandwidth_hz)
    hp_a, hp_b = highpass_coefficients(c.fs_hz, s.highpass_hz)
    X = np.asarray(s.crosstalk, dtype=float)
    Acm, Bcm, Ccm, Dcm = compensator_matrices(compensator)
    nc = Acm.shape[0]
    # state blocks
    sl = {}
    idx = 0
    for name, size in (("x", 14), ("tp", 3), ("xo", 9), ("xh", 3), ("xc", nc)):
        sl[name] = slice(idx, idx + size)
        idx += size
    nz = idx

    def sel(name):
        E = np.zeros((sl[name].stop - sl[name].start, nz))
        E[:, sl[name]] = np.eye(E.shape[0])
        return E

    Ex, Etp, Exo, Exh, Exc = (sel(n) for n in ("x", "tp", "xo", "xh", "xc"))
    Cq = np.zeros((3, 14))
    Cq[:, :3] = np.eye(3)
    E_enc = Cq @ Ex
    E_y = Ca @ Ex + Da @ Etp
    E_u = X @ E_y
    E_s = hp_b * E_u + hp_b * (hp_a - 1.0) * Exh
    Ao_blk = np.kron(np.eye(3), A_obs)
    L_blk = np.kron(np.eye(3), L_obs.reshape(3, 1))
    E_xhat = Ao_blk @ Exo + L_blk @ E_enc
    Sv = np.kron(np.eye(3), np.array([[0.0, 1.0, 0.0]]))
    E_uc = Ccm @ Exc + Dcm @ E_s
    E_tau = Kq @ E_enc + Kv @ (Sv @ E_xhat) + Fm @ E_uc
    A_cl = np.vstack([Phi @ Ex + Gam @ E_tau, E_tau, E_xhat, hp_a * Exh + E_u,
                      Acm @ Exc + Bcm @ E_s])
    B_cl = np.vstack([Gam @ Fm, Fm, np.zeros((9, 3)), np.zeros((3, 3)), np.zeros((nc, 3))])
    sys_s = control.ss(A_cl, B_cl, E_s, np.zeros((3, 3)), T)
    sys_t = control.ss(A_cl, B_cl, E_y, np.zeros((3, 3)), T)
    B_tau = np.vstack([Gam, np.eye(3), np.zeros((12 + nc, 3))])
    sys_tau = control.ss(A_cl, B_tau, E_tau, np.zeros((3, 3)), T)
    poles, vecs = np.linalg.eig(A_cl)
    freq, damp = _classify_modes(poles, vecs, T, params, max(c.bandwidth_hz))
    return LinearTwin(sys_accel=sys_s, sys_accel_true=sys_t, sys_torque=sys_tau, poles_z=poles,
                      freq_y_hz=freq[:2], damping_y=damp[:2], freq_z_hz=freq[2:],
                      damping_z=damp[2:], q_eq_rad=zeta_eq[:3].copy(),
                      modal_eq_m=zeta_eq[3:].copy(), tau_eq_nm=tau_eq, plant_a=Ac_, plant_b=Bc_,
                      plant_c=Ca, plant_d=Da)


def joint_loop(lin: LinearTwin, joint: int, freq_hz) -> np.ndarray:
    """Loop of the motion controller broken at one joint's torque, the other joints closed.

    Parameters
    ----------
    lin : LinearTwin
    joint : int
        0, 1 or 2.
    freq_hz : array_like
        Frequencies [Hz], below the Nyquist frequency.

    Returns
    -------
    ndarray, complex
        ``L_j`` on ``freq_hz``, negative-feedback convention (``S = 1 / (1 + L_j)``): from the
        closed-loop ``T_jj`` of ``sys_torque`` (disturbance ``d`` -> commanded ``u``, applied
        ``u + d``), ``u = -L_j (u + d)`` gives ``L_j = -T_jj / (1 + T_jj)``. The sampled path
        (ZOH, encoder, observer, computation order) is the one the kernel runs.
    """
    T_jj = freqresp_points(lin.sys_torque[joint, joint], freq_hz)
    return -T_jj / (1.0 + T_jj)


def z_to_s(poles_z, dt):
    """Map discrete poles to ``(freq_hz, damping)`` through ``s = ln(z) / dt``."""
    z = np.asarray(poles_z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        sp = np.log(np.where(z == 0, np.finfo(float).tiny, z)) / dt
    wn = np.abs(sp)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -sp.real / wn, 1.0)
    return wn / (2 * np.pi), zeta


def _classify_modes(poles, vecs, dt, params, bw_hz):
    """Pick the poles dominated by modal coordinates dy1, dy2, dz1, dz2 (in that order).

    Score of pole i for coordinate j: the energy of coordinate j (strain + kinetic) in the
    eigenvector as a fraction of the robot's mechanical energy in it; each coordinate takes the
    highest-scoring pole among the oscillatory poles above the motion-control band.
    """
    from ..robot.flexible import mass_bias_nb
    from ..robot.params import P_KY, P_KZ
    p = params.pack()
    kdiag = np.array([p[P_KY], p[P_KY + 2], p[P_KZ], p[P_KZ + 2]])
    Kfull = np.zeros((7, 7))
    Kfull[3:5, 3:5] = [[p[P_KY], p[P_KY + 1]], [p[P_KY + 1], p[P_KY + 2]]]
    Kfull[5:7, 5:7] = [[p[P_KZ], p[P_KZ + 1]], [p[P_KZ + 1], p[P_KZ + 2]]]
    M, b = np.empty((7, 7)), np.empty(7)
    mass_bias_nb(np.zeros(7), np.zeros(7), p, M, b)
    fr, ze = z_to_s(poles, dt)
    cand = np.where((poles.imag > 0) & (np.abs(poles) > 1e-9) & (fr > 1.5 * bw_hz))[0]
    freq, damp = np.full(4, np.nan), np.full(4, np.nan)
    if cand.size == 0:
        return freq, damp
    zeta, zetad = vecs[:7, cand], vecs[7:14, cand]
    total = (np.real(np.einsum("ic,ij,jc->c", zetad.conj(), M, zetad))
             + np.real(np.einsum("ic,ij,jc->c", zeta.conj(), Kfull, zeta)))
    mdiag = np.diag(M)[3:7]
    energy = kdiag[:, None] * np.abs(zeta[3:7]) ** 2 + mdiag[:, None] * np.abs(zetad[3:7]) ** 2
    score = energy / np.maximum(total, 1e-300)
    taken = set()
    for j in np.argsort(-score.max(axis=1)):
        for col in np.argsort(-score[j]):
            if col not in taken:
                taken.add(col)
                freq[j], damp[j] = fr[cand[col]], ze[cand[col]]
                break
    return freq, damp
