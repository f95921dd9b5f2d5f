"""The composed closed loop in the time domain, used by excitation and by validation alike.

``simulate_batch`` runs independent experiments in parallel; ``simulate`` is its one-run form.
Both wire the same parts (robot, encoder, observer, motion controller eq. (5), accelerometer,
vibration compensator eq. (7), injected force eq. (10)) through one compiled loop,
:func:`rrrvib.sim.kernel.simulate_kernel`.
"""

from __future__ import annotations

import numpy as np

from ..robot.params import TwinParams
from ..robot.sensors import highpass_coefficients, observer_matrices
from .equilibrium import static_equilibrium
from .kernel import simulate_kernel

#: Every channel :func:`simulate_batch` can return, with its width.
CHANNELS = {"q_rad": 3, "encoder_rad": 3, "qd_hat_rad_s": 3, "qdd_hat_rad_s2": 3,
            "accel_3_m_s2": 3, "tau_nm": 3, "tau_cmd_nm": 3, "f_comp_3_n": 3, "p_tip_0_m": 3,
            "modal_m": 4}


def run_seed_sequences(seed_seq, n_runs: int) -> list:
    """One :class:`numpy.random.SeedSequence` per run.

    ``seed_seq`` may be an int (``SeedSequence(seed)`` is split deterministically into
    ``n_runs`` children), a ``SeedSequence`` (same), or a sequence of ``n_runs`` SeedSequences.
    The children are built from the parent's spawn key, so repeated calls give the same streams.
    """
    if seed_seq is None:
        raise ValueError("seed_seq is required: every random draw comes from an explicit seed")
    if isinstance(seed_seq, (int, np.integer)):
        seed_seq = np.random.SeedSequence(int(seed_seq))
    if isinstance(seed_seq, np.random.SeedSequence):
        return [np.random.SeedSequence(seed_seq.entropy, spawn_key=seed_seq.spawn_key + (i,),
                                       pool_size=seed_seq.pool_size) for i in range(n_runs)]
    seqs = list(seed_seq)
    if len(seqs) != n_runs or not all(isinstance(s, np.random.SeedSequence) for s in seqs):
        raise ValueError(f"seed_seq must hold {n_runs} SeedSequence objects")
    return seqs


def _as_runs(a, name, n_runs=None, n_samples=None, allow_short=False):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"{name} must have shape (n_runs, n_samples, 3), got {a.shape}")
    if n_runs is not None and a.shape[0] != n_runs:
        raise ValueError(f"{name} has {a.shape[0]} runs, expected {n_runs}")
    if n_samples is not None and a.shape[1] != n_samples and not (allow_short and a.shape[1] == 1):
        raise ValueError(f"{name} has {a.shape[1]} samples, expected {n_samples}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(a)


def compensator_matrices(compensator):
    """``(A, B, C, D)`` float arrays of a discrete compensator (3 inputs, 3 outputs) or of none.

    Accepts a tuple ``(A, B, C, D)`` or anything with ``A, B, C, D`` attributes (e.g. a discrete
    ``control.StateSpace``); ``u = C x + D y``, ``x+ = A x + B y``.
    """
    if compensator is None:
        return np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)), np.zeros((3, 3))
    if hasattr(compensator, "A"):
        A, B, C, D = compensator.A, compensator.B, compensator.C, compensator.D
    else:
        A, B, C, D = compensator
    A, B, C, D = (np.ascontiguousarray(np.atleast_2d(np.asarray(m, dtype=np.float64)))
                  for m in (A, B, C, D))
    n = A.shape[0] if A.size else 0
    if n == 0:
        A, B, C = np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0))
    if A.shape != (n, n) or B.shape != (n, 3) or C.shape != (3, n) or D.shape != (3, 3):
        raise ValueError("compensator must map 3 accelerometer inputs to 3 force outputs: "
                         f"got A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}")
    return A, B, C, D


def simulate_batch(params: TwinParams, q_ref, qd_ref, qdd_ref, f_ext_3, *, compensator=None,
                   enable_index=None, seed_seq=None, record=None, record_start: int = 0,
                   ramp_s: float = 0.005, sensor_noise: bool = True, x0=None,
                   accel_ref_3=None) -> dict:
    """Simulate independent runs of the composed loop at the control rate.

    Parameters
    ----------
    params : TwinParams
    q_ref, qd_ref, qdd_ref : array_like (n_runs, n_samples, 3)
        Joint reference [rad, rad/s, rad/s^2] per control sample; a second dimension of 1 holds
        the reference constant.
    f_ext_3 : array_like (n_runs, n_samples, 3)
        Force injected in frame 3 [N] (eq. 10), held over each period.
    compensator : tuple (A, B, C, D) or discrete StateSpace, optional
        Vibration compensator of eq. (7) at the control rate: accelerometer output in frame 3
        [m/s^2] -> force in frame 3 [N], ``u = C x + D y``.
    enable_index : int or array_like (n_runs,), optional
        Sample at which the compensator is switched on (state reset, output ramped in over
        ``ramp_s``). Default: 0 if a compensator is given.
    seed_seq : int, SeedSequence or sequence of SeedSequence
        Seeds of the accelerometer noise, one stream per run (see :func:`run_seed_sequences`).
    record : iterable of str, optional
        Channels to return (keys of :data:`CHANNELS`); default all.
    record_start : int
        First sample recorded (earlier samples are a discarded warm-up).
    sensor_noise : bool
        Add the accelerometer noise (off gives the noise-free sensor).
    accel_ref_3 : array_like (n_runs, n_samples or 1, 3), optional
        Expected accelerometer output of the reference motion [m/s^2], subtracted from the
        measured output at the compensator's input (``v = y - accel_ref_3``), so that the
        compensator acts on the deviation from the commanded motion only; default zero.
    x0 : array_like (n_runs, 14), optional
        Initial robot state ``(zeta, zeta_d)``; default the static equilibrium at ``q_ref[:, 0]``
        with ``qd = qd_ref[:, 0]``.

    Returns
    -------
    dict
        ``t_s`` (n,), the requested channels as ``(n_runs, n, width)`` float64 arrays
        (``q_rad`` true angles, ``encoder_rad``, ``qd_hat_rad_s``, ``qdd_hat_rad_s2``,
        ``accel_3_m_s2`` accelerometer output, ``tau_nm`` applied torque, ``tau_cmd_nm`` before
        saturation, ``f_comp_3_n`` compensator force, ``p_tip_0_m`` deflected tip position,
        ``modal_m`` = ``(dy1, dy2, dz1, dz2)``), ``torque_limit_violations`` (int, samples with a
        command beyond a limit, all runs) and ``torque_limit_violations_per_run`` (n_runs,).
    """
    f_ext = _as_runs(f_ext_3, "f_ext_3")
    n_runs, n = f_ext.shape[:2]
    q_ref = _as_runs(q_ref, "q_ref", n_runs, n, allow_short=True)
    qd_ref = _as_runs(qd_ref, "qd_ref", n_runs, n, allow_short=True)
    qdd_ref = _as_runs(qdd_ref, "qdd_ref", n_runs, n, allow_short=True)
    if accel_ref_3 is None:
        y_ref = np.zeros((n_runs, 1, 3))
    else:
        y_ref = _as_runs(accel_ref_3, "accel_ref_3", n_runs, n, allow_short=True)
    if not 0 <= record_start < n:
        raise ValueError(f"record_start must be in [0, {n}), got {record_start}")
    record = list(CHANNELS) if record is None else list(record)
    unknown = sorted(set(record) - set(CHANNELS))
    if unknown:
        raise ValueError(f"unknown channel(s): {unknown}; known: {sorted(CHANNELS)}")
    c, s = params.controller, params.sensor
    dt = 1.0 / c.fs_hz
    A, B, C, D = compensator_matrices(compensator)
    if enable_index is None:
        enable_index = 0 if compensator is not None else n
    enable = np.broadcast_to(np.asarray(enable_index, dtype=np.int64), (n_runs,)).copy()
    if compensator is None:
        enable[:] = n
    n_ramp = max(1, int(round(ramp_s * c.fs_hz)))
    # initial condition
    p, pm = params.pack(), params.pack(mismatch=True)
    tau0 = np.empty((n_runs, 3))
    if x0 is None:
        x0 = np.zeros((n_runs, 14))
        cache = {}
        for r in range(n_runs):
            key = tuple(q_ref[r, 0])
            if key not in cache:
                cache[key] = static_equilibrium(params, q_ref[r, 0])
            zeta, tau = cache[key]
            x0[r, :7] = zeta
            x0[r, 7:10] = qd_ref[r, 0]
            tau0[r] = tau
    else:
        x0 = np.ascontiguousarray(np.asarray(x0, dtype=np.float64).reshape(n_runs, 14))
        for r in range(n_runs):
            tau0[r] = static_equilibrium(params, x0[r, :3])[1]
    # sensor noise, one stream per run
    noise = np.zeros((n_runs, n, 3))
    if sensor_noise and s.noise_rms_m_s2 > 0:
        for r, ss in enumerate(run_seed_sequences(seed_seq, n_runs)):
            noise[r] = np.random.default_rng(ss).normal(0.0, s.noise_rms_m_s2, size=(n, 3))
    _, L_obs, A_obs = observer_matrices(c.fs_hz, c.observer_bandwidth_hz)
    hp_a, hp_b = highpass_coefficients(c.fs_hz, s.highpass_hz)
    xtalk = np.ascontiguousarray(np.asarray(s.crosstalk, dtype=np.float64))
    n_rec = n - record_start
    outs = {}
    for name, width in CHANNELS.items():
        shape = (n_runs, n_rec, width) if name in record else (n_runs, 1, width)
        outs[name] = np.zeros(shape)
    viol = np.zeros(n_runs, dtype=np.int64)
    simulate_kernel(p, pm, c.kp, c.kd, np.asarray(params.robot.torque_limit_nm, dtype=float),
                    params.encoder_step_rad, A_obs, L_obs, hp_a, hp_b, xtalk, noise,
                    q_ref, qd_ref, qdd_ref, f_ext, y_ref, A, B, C, D, enable, n_ramp, x0, tau0,
                    int(c.substeps), dt, int(record_start), outs["q_rad"], outs["encoder_rad"],
                    outs["qd_hat_rad_s"], outs["qdd_hat_rad_s2"], outs["accel_3_m_s2"],
                    outs["tau_nm"], outs["tau_cmd_nm"], outs["f_comp_3_n"], outs["p_tip_0_m"],
                    outs["modal_m"], viol)
    result = {"t_s": (record_start + np.arange(n_rec)) * dt}
    for name in record:
        result[name] = outs[name]
    result["torque_limit_violations"] = int(viol.sum())
    result["torque_limit_violations_per_run"] = viol
    return result


def simulate(params: TwinParams, q_ref, qd_ref, qdd_ref, f_ext_3, **kwargs) -> dict:
    """One run of :func:`simulate_batch`: inputs ``(n_samples, 3)``, channels ``(n, width)``.

    ``seed_seq`` may be an int or one SeedSequence. See :func:`simulate_batch` for the rest.
    """
    arrs = [np.asarray(a, dtype=float)[None] for a in (q_ref, qd_ref, qdd_ref, f_ext_3)]
    ss = kwargs.pop("seed_seq", None)
    if isinstance(ss, np.random.SeedSequence):
        ss = [ss]
    for key in ("x0", "accel_ref_3"):
        if kwargs.get(key) is not None:
            kwargs[key] = np.asarray(kwargs[key], dtype=float)[None]
    out = simulate_batch(params, *arrs, seed_seq=ss, **kwargs)
    for k, v in list(out.items()):
        if isinstance(v, np.ndarray) and v.ndim == 3:
            out[k] = v[0]
    return out
