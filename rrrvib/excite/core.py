"""Excitation experiments on the twin: random force injected in frame 3 at static configurations.

For each configuration ``q_r`` of :func:`design_configurations` and each excited axis ``i``, the
motion controller (5) holds ``q_r`` and a band-limited random force enters through eq. (10),
``tau = tau_q(q_r) + J_up^T(q) 0_3R(q) 3f``, ``3f_i = v(t)``, ``3f_j = 0`` (Kostić, de Jager,
Steinbuch, "Robust attenuation of direct-drive robot-tip vibrations", Section 4). The recorded
accelerometer output and the injected force are what identification needs.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt

from ..axes import AXES
from ..nyquist_fractions import EXCITE_TOP
from ..robot.params import TwinParams
from ..sim.simulate import simulate_batch
from .options import ExciteOptions


def design_configurations(opts: ExciteOptions) -> np.ndarray:
    """Static configurations of the experiments, a grid over (q2, q3) at fixed q1.

    Returns
    -------
    ndarray (n_q2 * n_q3, 3)
        ``[q1, q2_i, q3_j]`` with ``q2`` the slow index (default 4 x 4 = 16 configurations).
    """
    q = [[opts.q1_rad, a, b] for a in opts.q2_grid_rad for b in opts.q3_grid_rad]
    return np.array(q, dtype=float)


def band_limited_noise(rng: np.random.Generator, n: int, fs_hz: float, band_hz, rms: float):
    """Gaussian noise band-passed (4th-order Butterworth, ``band_hz``) and scaled to ``rms``.

    The upper edge is clipped to ``EXCITE_TOP`` (0.45) fs. The filter's start-up transient is
    generated and discarded, so the returned ``n`` samples are stationary.
    """
    lo, hi = band_hz
    hi = min(hi, EXCITE_TOP * fs_hz)
    sos = butter(4, [lo, hi], btype="bandpass", fs=fs_hz, output="sos")
    n_pad = int(np.ceil(10 * fs_hz / lo))
    v = sosfilt(sos, rng.standard_normal(n + n_pad))[n_pad:]
    return v * (rms / np.std(v))


def run_excitation(params: TwinParams, opts: ExciteOptions, seed: int, progress=None) -> dict:
    """Run every excitation experiment of ``opts`` on the twin ``params``.

    Parameters
    ----------
    params : TwinParams
        The twin (``[robot]``, ``[controller]``, ``[sensor]``).
    opts : ExciteOptions
        The experiments (``[excite]``).
    seed : int
        The configuration's seed.
    progress : callable ``(done, total)``, optional
        Called after each batch of runs.

    Returns
    -------
    dict
        ``fs_hz`` (float), ``axes`` (list of str), ``q_config_rad`` (n_cfg, 3),
        ``force_3_n``, ``accel_3_m_s2``, ``encoder_rad`` (n_cfg, n_axes, n_samples, 3) float64,
        ``counts_per_rev`` (int), and with ``record_observer`` ``qd_hat_rad_s``,
        ``qdd_hat_rad_s2`` (same shape). A warm-up of ``warmup_s`` (noise already on) is
        simulated and discarded before recording.

    Notes
    -----
    Experiment ``e = i_cfg * n_axes + i_axis`` draws its force and its sensor noise from
    ``SeedSequence(seed).spawn(n_cfg * n_axes)[e]``; runs are independent, so the dataset
    depends on the seed only (not on thread count or batching).
    """
    q_cfg = design_configurations(opts)
    axes = opts.axes
    fs = params.controller.fs_hz
    n_rec = int(round(opts.duration_s * fs))
    n_warm = int(round(opts.warmup_s * fs))
    n_tot = n_warm + n_rec
    n_cfg, n_ax = len(q_cfg), len(axes)
    n_exp = n_cfg * n_ax
    children = np.random.SeedSequence(seed).spawn(n_exp)
    record = ["accel_3_m_s2", "encoder_rad"]
    if opts.record_observer:
        record += ["qd_hat_rad_s", "qdd_hat_rad_s2"]
    shape = (n_cfg, n_ax, n_rec, 3)
    out = {name: np.empty(shape) for name in record}
    force = np.zeros(shape)
    batch = opts.runs_per_batch
    done = 0
    if progress is not None:
        progress(0, n_exp)
    for start in range(0, n_exp, batch):
        exps = list(range(start, min(start + batch, n_exp)))
        nb = len(exps)
        f_ext = np.zeros((nb, n_tot, 3))
        noise_seqs = []
        q_ref = np.empty((nb, 1, 3))
        for j, e in enumerate(exps):
            ic, ia = divmod(e, n_ax)
            f_seq, n_seq = children[e].spawn(2)
            f_ext[j, :, AXES.index(axes[ia])] = band_limited_noise(
                np.random.default_rng(f_seq), n_tot, fs, opts.band_hz, opts.force_level_n(axes[ia]))
            noise_seqs.append(n_seq)
            q_ref[j, 0] = q_cfg[ic]
        zeros = np.zeros((nb, 1, 3))
        res = simulate_batch(params, q_ref, zeros, zeros, f_ext, seed_seq=noise_seqs,
                             record=record, record_start=n_warm)
        for j, e in enumerate(exps):
            ic, ia = divmod(e, n_ax)
            force[ic, ia] = f_ext[j, n_warm:]
            for name in record:
                out[name][ic, ia] = res[name][j]
        done += nb
        if progress is not None:
            progress(done, n_exp)
    result = {"fs_hz": float(fs), "axes": list(axes), "q_config_rad": q_cfg, "force_3_n": force,
              "accel_3_m_s2": out["accel_3_m_s2"], "encoder_rad": out["encoder_rad"],
              "counts_per_rev": int(params.controller.counts_per_rev)}
    if opts.record_observer:
        result["qd_hat_rad_s"] = out["qd_hat_rad_s"]
        result["qdd_hat_rad_s2"] = out["qdd_hat_rad_s2"]
    return result
