"""Time-domain experiments on the twin with the discrete compensator in the loop (Sec. 5).

* :func:`run_task` — the Fig. 3 point-to-point motion twice, compensator off and on
  (Figs. 4-7, 12): accelerometer ``y3``, observer ``qd3``, ``qdd3``, their PSDs and the reduction
  of the ``y3`` PSD at the first mode.
* :func:`run_letters` — the tip writes a text on a vertical plane; the compensator is switched
  on half-way through one character (Figs. 13-16): tip path, ``qdd3``, ``y3`` and the Cartesian
  errors along ``x0`` and ``z0`` before and after.

Both wire the same simulator the excitation uses (:func:`rrrvib.sim.simulate.simulate_batch`),
with the compensator of eq. (7) mapped from its accelerometer channel to its force axis.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import welch

from ..axes import AXIS_INDEX
from .references import (joint_reference, letters_path, point_to_point,
                         reference_tip_accel_3)

__all__ = ["compensator_abcd", "raised_kd3", "psd", "psd_peak_reduction",
           "run_task", "run_letters", "rms", "band_rms", "envelope", "ringdown_time_s",
           "ringdown_floor_s",
           "vibration_component"]


def compensator_abcd(K_by_axis: dict) -> tuple:
    """Block-diagonal 3-input / 3-output compensator from SISO compensators per axis.

    Parameters
    ----------
    K_by_axis : dict
        Axis name (``"x"``, ``"y"``, ``"z"``) -> discrete SISO ``control.StateSpace`` from that
        accelerometer channel [m/s^2] to the force on that axis [N] (``u = K y``).

    Returns
    -------
    (A, B, C, D) : tuple of ndarray
        ``x+ = A x + B y``, ``u = C x + D y`` with ``y`` and ``u`` in frame 3 (3 channels).
    """
    blocks = []
    for axis, K in K_by_axis.items():
        i = AXIS_INDEX[axis]
        n = K.nstates
        A = np.asarray(K.A, float).reshape(n, n)
        B = np.zeros((n, 3))
        B[:, i] = np.asarray(K.B, float).reshape(n)
        C = np.zeros((3, n))
        C[i] = np.asarray(K.C, float).reshape(n)
        D = np.zeros((3, 3))
        D[i, i] = float(np.asarray(K.D).reshape(-1)[0])
        blocks.append((A, B, C, D))
    n = sum(b[0].shape[0] for b in blocks)
    A, B, C, D = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((3, n)), np.zeros((3, 3))
    k = 0
    for a, b, c, d in blocks:
        m = a.shape[0]
        A[k:k + m, k:k + m], B[k:k + m], C[:, k:k + m] = a, b, c
        D += d
        k += m
    return A, B, C, D


def raised_kd3(params, factor: float):
    """Twin parameters with ``k_d,3`` multiplied by ``factor`` (the robustness test of Sec. 5)."""
    kd = list(params.controller.kd_scale)
    kd[2] *= float(factor)
    return params.replace(controller={"kd_scale": tuple(kd)})


def psd(x, fs_hz, nperseg):
    """One-sided Welch PSD (Hann, 50 % overlap, mean removed), ``scipy.signal.welch``."""
    x = np.asarray(x, float)
    nperseg = int(min(nperseg, x.shape[0]))
    return welch(x, fs=fs_hz, window="hann", nperseg=nperseg, detrend="constant", axis=0)


def psd_peak_reduction(freq_hz, psd_off, psd_on, mode_hz, halfband_hz) -> dict:
    """Reduction of a PSD peak near the mode by the compensator.

    Parameters
    ----------
    freq_hz : ndarray (nf,)
    psd_off, psd_on : ndarray (nf,)
        PSDs without and with the compensator (same Welch settings).
    mode_hz, halfband_hz : float
        The peak of ``psd_off`` is sought in ``mode_hz +- halfband_hz``.

    Returns
    -------
    dict
        ``peak_hz`` (line of the uncompensated peak), ``reduction_db``
        ``10 log10(psd_off / psd_on)`` on that line, ``band_reduction_db`` the same for the
        power integrated over the band, ``psd_off_db``, ``psd_on_db`` at the peak.

    Notes
    -----
    For a linear loop the compensated output is ``S`` times the uncompensated one, so
    ``reduction_db ~= -20 log10 |S(peak_hz)|`` up to Welch leakage.
    """
    f = np.asarray(freq_hz, float)
    band = (f >= mode_hz - halfband_hz) & (f <= mode_hz + halfband_hz)
    if not np.any(band):
        raise ValueError(f"no PSD line within {mode_hz} +- {halfband_hz} Hz")
    idx = np.nonzero(band)[0]
    k = idx[int(np.argmax(psd_off[idx]))]
    return {"peak_hz": float(f[k]),
            "reduction_db": float(10.0 * np.log10(psd_off[k] / psd_on[k])),
            "band_reduction_db": float(10.0 * np.log10(psd_off[idx].sum() / psd_on[idx].sum())),
            "psd_off_db": float(10.0 * np.log10(psd_off[k])),
            "psd_on_db": float(10.0 * np.log10(psd_on[k]))}


def expected_accel_3(q, qd, qdd, params, *, accel_ref_3=None) -> np.ndarray:
    """Accelerometer output (n, 3) [m/s^2] expected for the rigid reference motion.

    The specific force of the reference tip in frame 3, eq. (9) minus gravity
    (``0_3R(q_r)^T (p_dd_r - g)``), through the sensor's high-pass (its nominal model,
    :func:`rrrvib.robot.sensors.highpass_coefficients`, started in steady state); the
    cross-talk, the noise and the link's elastic motion are what it leaves out.
    ``accel_ref_3``: eq. (9) for this reference when already computed
    (:func:`reference_tip_accel_3`).
    """
    from scipy.signal import lfilter

    from ..robot.kinematics import rotation_03
    from ..robot.sensors import highpass_coefficients

    a3 = reference_tip_accel_3(q, qd, qdd, params) if accel_ref_3 is None else accel_ref_3
    g0 = np.array([0.0, 0.0, -params.robot.gravity_m_s2])
    q = np.asarray(q, float)
    sf = np.array([a3[k] - rotation_03(q[k], params).T @ g0 for k in range(q.shape[0])])
    a, b = highpass_coefficients(params.controller.fs_hz, params.sensor.highpass_hz)
    # y_k = b (u_k - u_{k-1}) + a y_{k-1}; steady state at the first sample: y = 0
    y = lfilter([b, -b], [1.0, -a], sf - sf[:1], axis=0)
    return y


def rms(x, axis=0):
    """Root mean square (of the Euclidean norm for a trailing vector dimension)."""
    x = np.asarray(x, float)
    if x.ndim > 1:
        return float(np.sqrt(np.mean(np.sum(x * x, axis=-1))))
    return float(np.sqrt(np.mean(x * x)))


def _seeds(seed: int, tag: int, n_runs: int, same: bool):
    base = np.random.SeedSequence([int(seed), int(tag)])
    if same:
        return [base] * n_runs
    return base.spawn(n_runs)


def _compensator_reference(q, qd, qdd, a3, params, opts, n_runs):
    """What :func:`simulate_batch` subtracts at the compensator's input (None: nothing);
    ``a3`` is eq. (9) for the reference."""
    if opts.compensator_input != "deviation":
        return None
    return np.broadcast_to(expected_accel_3(q, qd, qdd, params, accel_ref_3=a3),
                           (n_runs,) + np.shape(q))


_RECORD = ["q_rad", "encoder_rad", "qd_hat_rad_s", "qdd_hat_rad_s2", "accel_3_m_s2", "tau_nm",
           "tau_cmd_nm", "f_comp_3_n", "p_tip_0_m"]


def run_task(params, opts, compensator, *, seed: int, mode_hz: float, tag: int = 1) -> dict:
    """The Fig. 3 motion with the compensator off and on.

    Parameters
    ----------
    params : rrrvib.robot.params.TwinParams
        Twin (for the robustness test: with raised ``k_d,3``, see :func:`raised_kd3`).
    opts : ValidateOptions
    compensator : tuple (A, B, C, D)
        3x3 discrete compensator (:func:`compensator_abcd`).
    seed : int
        Seed of the accelerometer noise; both runs see the same noise.
    mode_hz : float
        Centre of the band where the ``y3`` PSD peak is sought.

    Returns
    -------
    dict
        ``t_s``, ``q_ref_rad``, ``qd_ref_rad_s``, ``qdd_ref_rad_s2``, ``accel_ref_3_m_s2``
        (eq. 9), for ``off`` and ``on`` the recorded channels (``accel_3_m_s2``,
        ``qd_hat_rad_s``, ``qdd_hat_rad_s2``, ...), ``psd`` (``freq_hz``, ``accel_y3_off`` /
        ``_on``, ``accel_z3_off`` / ``_on``, ``qd3_off`` / ``_on``, ``qdd3_off`` / ``_on``),
        ``reduction`` (:func:`psd_peak_reduction` of ``y3``), ``ringdown`` (``off`` / ``on``:
        :func:`ringdown_time_s` of ``y3`` in ``mode_hz +- ringdown_halfband_hz`` from the end
        of the motion, ``band_hz``, ``floor_s`` of :func:`ringdown_floor_s`),
        ``torque_limit_violations`` (per run).
    """
    from ..sim.simulate import simulate_batch

    fs = params.controller.fs_hz
    t, q, qd, qdd = point_to_point(opts.task_q_start_rad, opts.task_q_end_rad,
                                   hold_s=opts.task_hold_s, move_s=opts.task_move_s,
                                   duration_s=opts.task_duration_s, fs_hz=fs,
                                   profile=opts.task_profile)
    n = t.size
    refs = [np.broadcast_to(a, (2, n, 3)) for a in (q, qd, qdd)]
    enable = [n, int(round(opts.task_enable_s * fs))]
    a3 = reference_tip_accel_3(q, qd, qdd, params)
    sim = simulate_batch(params, *refs, np.zeros((2, n, 3)), compensator=compensator,
                         enable_index=enable, seed_seq=_seeds(seed, tag, 2, same=True),
                         record=_RECORD,
                         accel_ref_3=_compensator_reference(q, qd, qdd, a3, params, opts, 2))
    out = {"t_s": t, "q_ref_rad": q, "qd_ref_rad_s": qd, "qdd_ref_rad_s2": qdd,
           "accel_ref_3_m_s2": a3,
           "enable_s": float(enable[1] / fs)}
    for r, name in enumerate(("off", "on")):
        out[name] = {k: sim[k][r] for k in _RECORD}
    ps = {}
    for name in ("off", "on"):
        acc = out[name]["accel_3_m_s2"]
        f, ps[f"accel_y3_{name}"] = psd(acc[:, 1], fs, opts.psd_nperseg)
        _, ps[f"accel_z3_{name}"] = psd(acc[:, 2], fs, opts.psd_nperseg)
        _, ps[f"qd3_{name}"] = psd(out[name]["qd_hat_rad_s"][:, 2], fs, opts.psd_nperseg)
        _, ps[f"qdd3_{name}"] = psd(out[name]["qdd_hat_rad_s2"][:, 2], fs, opts.psd_nperseg)
    ps["freq_hz"] = f
    out["psd"] = ps
    out["reduction"] = psd_peak_reduction(f, ps["accel_y3_off"], ps["accel_y3_on"], mode_hz,
                                          opts.psd_halfband_hz)
    k_end = int(round((opts.task_hold_s + opts.task_move_s) * fs))
    ring_band = (mode_hz - opts.ringdown_halfband_hz, mode_hz + opts.ringdown_halfband_hz)
    out["ringdown"] = {name: ringdown_time_s(out[name]["accel_3_m_s2"][:, 1], fs, ring_band,
                                             k_end, drop_db=opts.ringdown_drop_db)
                       for name in ("off", "on")}
    out["ringdown"]["band_hz"] = ring_band
    out["ringdown"]["floor_s"] = ringdown_floor_s(fs, ring_band, drop_db=opts.ringdown_drop_db)
    out["torque_limit_violations"] = np.asarray(sim["torque_limit_violations_per_run"])
    return out


def run_letters(params, opts, compensator, *, seed: int, tag: int = 3,
                act_band_hz=None) -> dict:
    """The tip writes ``opts.letters_text``; the compensator is switched on during a letter.

    Two runs share the reference and the sensor noise: ``on`` switches the compensator on
    half-way through character ``opts.letters_enable_char``; ``off`` never does (the same
    windows without compensation, for comparison).

    ``act_band_hz``: the band where the compensator acts (designed ``|S|`` at most
    ``letters_act_s_db``), in which the "after" window of both runs is also compared.

    Returns
    -------
    dict
        ``t_s``, the path (``p_ref_0_m``, ``pd_ref_0_m_s``, ``pdd_ref_0_m_s2``,
        ``char_index``, ``char_span_s``), the joint reference (``q_ref_rad``, ``qd_ref_rad_s``,
        ``qdd_ref_rad_s2``), ``accel_ref_3_m_s2`` (eq. 9), ``enable_s``, per run ``on`` /
        ``off`` the channels and ``err_0_m`` (deflected tip minus reference, frame 0) and
        ``err_enc_0_m`` (forward kinematics of the encoders minus reference); ``windows_s``
        (``before``: first stroke to switch-on, ``after``: switch-on + settle to the last
        stroke); ``rms`` (``before_m``, ``after_m``, ``after_off_m``, ``before_enc_m``,
        ``after_enc_m``, per-axis ``x0`` / ``z0`` values); ``same_window`` (the "after"
        window of ``off`` and ``on``: ``band_hz`` / ``off_band_m`` / ``on_band_m`` in
        ``act_band_hz``, ``off_vib_m`` / ``on_vib_m`` in ``letters_error_band_hz``, by
        :func:`band_rms`); ``torque_limit_violations``.
    """
    from ..robot.kinematics import forward_kinematics
    from ..sim.simulate import simulate_batch

    fs = params.controller.fs_hz
    path = letters_path(opts.letters_text, origin_m=opts.letters_origin_m,
                        height_m=opts.letters_height_m,
                        speed_max_m_s=opts.letters_speed_max_m_s,
                        accel_max_m_s2=opts.letters_accel_max_m_s2,
                        lead_s=opts.letters_lead_s, tail_s=opts.letters_tail_s, fs_hz=fs,
                        profile=opts.letters_profile)
    t = path["t_s"]
    n = t.size
    q, qd, qdd = joint_reference(path["p_ref_0"], path["pd_ref_0"], path["pdd_ref_0"], params)
    spans = path["char_span_s"]
    ch = int(min(opts.letters_enable_char, len(opts.letters_text) - 1))
    while ch > 0 and np.isnan(spans[ch, 0]):  # a space has no strokes
        ch -= 1
    t_on = 0.5 * (spans[ch, 0] + spans[ch, 1])
    k_on = int(round(t_on * fs))
    refs = [np.broadcast_to(a, (2, n, 3)) for a in (q, qd, qdd)]
    a3 = reference_tip_accel_3(q, qd, qdd, params)
    sim = simulate_batch(params, *refs, np.zeros((2, n, 3)), compensator=compensator,
                         enable_index=[k_on, n], seed_seq=_seeds(seed, tag, 2, same=True),
                         record=_RECORD,
                         accel_ref_3=_compensator_reference(q, qd, qdd, a3, params, opts, 2))
    out = {"t_s": t, "p_ref_0_m": path["p_ref_0"], "pd_ref_0_m_s": path["pd_ref_0"],
           "pdd_ref_0_m_s2": path["pdd_ref_0"], "char_index": path["char_index"],
           "char_span_s": spans, "q_ref_rad": q, "qd_ref_rad_s": qd, "qdd_ref_rad_s2": qdd,
           "accel_ref_3_m_s2": a3,
           "enable_s": float(k_on / fs), "enable_char": ch}
    for r, name in enumerate(("on", "off")):
        run = {k: sim[k][r] for k in _RECORD}
        run["err_0_m"] = run["p_tip_0_m"] - path["p_ref_0"]
        fk = np.array([forward_kinematics(x, params) for x in run["encoder_rad"]])
        run["err_enc_0_m"] = fk - path["p_ref_0"]
        out[name] = run
    t_first = np.nanmin(spans[:, 0])
    t_last = np.nanmax(spans[:, 1])
    before = (t >= t_first) & (t < t_on)
    after = (t >= t_on + opts.letters_settle_s) & (t <= t_last)
    xz = [0, 2]
    on, off = out["on"], out["off"]
    out["windows_s"] = {"before": np.array([t_first, t_on]),
                        "after": np.array([t_on + opts.letters_settle_s, t_last])}
    out["rms"] = {
        "before_m": rms(on["err_0_m"][before][:, xz]),
        "after_m": rms(on["err_0_m"][after][:, xz]),
        "after_off_m": rms(off["err_0_m"][after][:, xz]),
        "before_enc_m": rms(on["err_enc_0_m"][before][:, xz]),
        "after_enc_m": rms(on["err_enc_0_m"][after][:, xz]),
        "before_x0_m": rms(on["err_0_m"][before][:, 0]),
        "after_x0_m": rms(on["err_0_m"][after][:, 0]),
        "before_z0_m": rms(on["err_0_m"][before][:, 2]),
        "after_z0_m": rms(on["err_0_m"][after][:, 2]),
    }
    lo, hi = opts.letters_error_band_hz
    if hi > lo > 0:
        vib = {name: vibration_component(out[name]["err_0_m"], fs, (lo, hi)) for name in ("on", "off")}
        for name in ("on", "off"):
            out[name]["err_vib_0_m"] = vib[name]
        out["rms"].update(
            before_vib_m=rms(vib["on"][before][:, xz]),
            after_vib_m=rms(vib["on"][after][:, xz]),
            after_off_vib_m=rms(vib["off"][after][:, xz]))
    out["same_window"] = _same_window(out, fs, after, opts, act_band_hz)
    out["torque_limit_violations"] = np.asarray(sim["torque_limit_violations_per_run"])
    return out


def _same_window(out, fs, window, opts, act_band_hz) -> dict:
    """RMS x0/z0 error of the runs never on / switched on over one window, in the compensator's
    band and in ``letters_error_band_hz`` (NaN where a band is not given)."""
    res = {"band_hz": np.full(2, np.nan) if act_band_hz is None else np.asarray(act_band_hz,
                                                                               float)}
    for key, band in (("band", act_band_hz), ("vib", opts.letters_error_band_hz)):
        ok = band is not None and band[1] > band[0] > 0
        for name in ("off", "on"):
            res[f"{name}_{key}_m"] = (band_rms(out[name]["err_0_m"][:, [0, 2]], fs, band, window)
                                      if ok else np.nan)
    return res


def vibration_component(err, fs_hz: float, band_hz, order: int = 4) -> np.ndarray:
    """The part of a Cartesian error history in ``band_hz`` (zero-phase Butterworth band-pass).

    The compensator acts only in the band of the link's vibrations, by design (paper sec. 2);
    the quasi-static part of the tip error (the tube's sag, the motion loop's tracking error)
    is outside its reach and is reported separately.

    ``order``: of the Butterworth prototype (the band-pass has twice as many poles; filtered
    forward and backward).
    """
    from scipy.signal import butter, sosfiltfilt

    sos = butter(order, band_hz, btype="bandpass", fs=fs_hz, output="sos")
    return sosfiltfilt(sos, np.asarray(err, float), axis=0)


def band_rms(err, fs_hz: float, band_hz, window=None) -> float:
    """RMS of the ``band_hz`` part of a history over a window (x0/z0 columns summed as vectors).

    Parameters
    ----------
    err : array_like (n,) or (n, m)
        History sampled at ``fs_hz``; a trailing dimension is a vector whose Euclidean norm is
        taken (:func:`rms`).
    fs_hz : float
    band_hz : (float, float)
        Band of :func:`vibration_component` [Hz].
    window : array_like of bool (n,), optional
        Samples the RMS is taken over (default: all). The band-pass runs on the whole history
        first, so both runs of an experiment are filtered alike and the window's edges carry no
        filter transient.

    Returns
    -------
    float
        For a sum of sinusoids well inside the band (and an integer number of periods in the
        window) ``sqrt(sum A_i^2 / 2)`` over the components in the band (Parseval).
    """
    part = vibration_component(err, fs_hz, band_hz)
    return rms(part if window is None else part[np.asarray(window, bool)])


#: order of the band-pass of the ring-down envelope: a 2nd-order zero-phase band-pass of
#: mode +- 8 Hz rings 20 dB down in 0.054 s by itself (4th order, +- 4 Hz: 0.20 s, longer
#: than a zeta = 0.1 mode at 28 Hz takes), see :func:`ringdown_floor_s`
RINGDOWN_ORDER = 2


def envelope(x, fs_hz: float, band_hz, order: int = RINGDOWN_ORDER) -> np.ndarray:
    """Envelope of the ``band_hz`` part of ``x``: ``|hilbert(bandpass(x))|``
    (:func:`vibration_component` of ``order``, zero-phase)."""
    from scipy.signal import hilbert

    return np.abs(hilbert(vibration_component(np.asarray(x, float), fs_hz, band_hz, order)))


def ringdown_floor_s(fs_hz: float, band_hz, *, drop_db: float = 20.0,
                     order: int = RINGDOWN_ORDER) -> float:
    """The shortest ring-down :func:`ringdown_time_s` can measure: that of an impulse (the
    band-pass's own decay) [s]."""
    n = int(round(8.0 * fs_hz / max(band_hz[1] - band_hz[0], 1.0))) + 2
    x = np.zeros(2 * n)
    x[n // 2] = 1.0
    return ringdown_time_s(x, fs_hz, band_hz, n // 2, drop_db=drop_db, order=order)["ringdown_s"]


def ringdown_time_s(x, fs_hz: float, band_hz, start_index: int, *, drop_db: float = 20.0,
                    order: int = RINGDOWN_ORDER):
    """Time for the envelope of ``x``'s ``band_hz`` part to fall ``drop_db`` below its peak.

    Parameters
    ----------
    x : array_like (n,)
        A signal sampled at ``fs_hz`` (the tip's y3 acceleration after a motion).
    fs_hz : float
    band_hz : (float, float)
        The band of the ringing (the first mode +- a half-band) [Hz].
    start_index : int
        The sample from which the ring-down is judged (the end of the motion).
    drop_db : float
        The fall of the envelope that defines the time [dB] (20 dB: to a tenth).
    order : int
        Order of the zero-phase Butterworth band-pass (:func:`envelope`).

    Returns
    -------
    dict
        ``ringdown_s``: from the envelope's peak at or after ``start_index`` to the last sample
        at which it is still above ``peak * 10^(-drop_db / 20)`` (beats between close modes
        count until the last one has decayed), the crossing interpolated in ``log``; the
        record's last 5 % (filter end effects) are not searched. ``None`` when the envelope
        is above that level where the search ends (not decayed, or the noise floor is
        higher).
        ``peak``, ``peak_s`` (time of the peak from ``start_index``), ``floor`` (median of
        the envelope over the record's last 10 %), ``level`` (the threshold).

    Notes
    -----
    For ``x = exp(-zeta omega t) sin(omega_d t)`` the envelope is ``exp(-zeta omega t)``
    and the time is ``ln(10^(drop_db / 20)) / (zeta omega)`` (``ln 10 / (zeta omega)`` for
    20 dB). The band-pass rings too: a decay faster than :func:`ringdown_floor_s` cannot be
    told from it.
    """
    env = envelope(x, fs_hz, band_hz, order)[int(start_index):]
    k0 = int(np.argmax(env))
    peak = float(env[k0])
    level = peak * 10.0 ** (-drop_db / 20.0)
    floor = float(np.median(env[-max(1, env.size // 10):]))
    end = env.size - max(2, env.size // 20)     # the last 5 % carry the filters' end effects
    above = np.flatnonzero(env[k0:end] > level)
    last = int(above[-1]) if above.size else 0
    t = None
    if k0 + last < end - 1:                      # decayed before the record's end
        e0, e1 = np.log(env[k0 + last]), np.log(env[k0 + last + 1])
        t = float((last + (e0 - np.log(level)) / (e0 - e1)) / fs_hz)   # log-linear crossing
    return {"ringdown_s": t, "peak": peak, "peak_s": float(k0 / fs_hz), "floor": floor,
            "level": level}
