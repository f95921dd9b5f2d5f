"""Excitation experiments on the twin: random force injected in frame 3 at static configurations.

For each configuration ``q_r`` of :func:`design_configurations` and each excited axis ``i``, the
motion controller (5) holds ``q_r`` and a band-limited random force enters through eq. (10),
``tau = tau_q(q_r) + J_up^T(q) 0_3R(q) 3f``, ``3f_i = v(t)``, ``3f_j = 0`` (Kostić, de Jager,
Steinbuch, "Robust attenuation of direct-drive robot-tip vibrations", Section 4). The recorded
accelerometer output and the injected force are what identification needs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import butter, sosfilt

from ..axes import AXES
from ..robot.params import TwinConfigError, TwinParams
from ..sim.simulate import simulate_batch

#: ``[excite]`` keys and their defaults.
EXCITE_DEFAULTS = {
    "axes": ["y", "z"],
    "duration_s": 64.0,
    "warmup_s": 2.0,
    "force_rms_n": 2.0,
    "band_hz": [2.0, 400.0],
    "q1_rad": 0.0,
    "q2_grid_rad": [0.2, 0.55, 0.9, 1.25],
    "q3_grid_rad": [-2.0, -1.5, -1.0, -0.5],
    "record_observer": True,
    "runs_per_batch": 4,
}


def excite_options(cfg: dict) -> dict:
    """The ``[excite]`` table with defaults filled in and values checked.

    Raises
    ------
    TwinConfigError
        On an unknown key or an invalid value (the message names the key).
    """
    table = dict(cfg.get("excite", {}) or {})
    unknown = sorted(set(table) - set(EXCITE_DEFAULTS))
    if unknown:
        raise TwinConfigError(f"[excite]: unknown key(s): {', '.join(unknown)}")
    opt = {**EXCITE_DEFAULTS, **table}
    axes = list(opt["axes"])
    if not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
        raise TwinConfigError(f"[excite] axes must be distinct entries of x, y, z, got {axes}")
    opt["axes"] = axes
    if not float(opt["duration_s"]) > 0:
        raise TwinConfigError(f"[excite] duration_s must be > 0, got {opt['duration_s']}")
    opt["duration_s"] = float(opt["duration_s"])
    opt["force_rms_n"] = _force_levels(opt["force_rms_n"], axes)
    opt["warmup_s"] = float(opt["warmup_s"])
    if opt["warmup_s"] < 0:
        raise TwinConfigError(f"[excite] warmup_s must be >= 0, got {opt['warmup_s']}")
    band = [float(b) for b in opt["band_hz"]]
    if len(band) != 2 or not 0 < band[0] < band[1]:
        raise TwinConfigError(f"[excite] band_hz must be [low, high] with 0 < low < high, got {band}")
    opt["band_hz"] = band
    for key in ("q2_grid_rad", "q3_grid_rad"):
        vals = [float(v) for v in np.atleast_1d(opt[key])]
        if not vals or not np.all(np.isfinite(vals)):
            raise TwinConfigError(f"[excite] {key} must be a non-empty list of angles")
        opt[key] = vals
    opt["q1_rad"] = float(opt["q1_rad"])
    if int(opt["runs_per_batch"]) < 1:
        raise TwinConfigError("[excite] runs_per_batch must be >= 1")
    opt["runs_per_batch"] = int(opt["runs_per_batch"])
    opt["record_observer"] = bool(opt["record_observer"])
    return opt


def _force_levels(value, axes: list[str]) -> dict[str, float]:
    """``force_rms_n``: one level for every axis, or a table ``{y = 2.0, z = 8.0}`` per axis."""
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(AXES))
        if unknown:
            raise TwinConfigError(f"[excite] force_rms_n: unknown axis {', '.join(unknown)}")
        missing = [a for a in axes if a not in value]
        if missing:
            raise TwinConfigError(f"[excite] force_rms_n has no level for axis {', '.join(missing)}")
        levels = {a: value[a] for a in axes}
    else:
        levels = {a: value for a in axes}
    for axis, level in levels.items():
        ok = (isinstance(level, (int, float)) and not isinstance(level, bool)
              and math.isfinite(level) and level > 0)
        if not ok:
            where = f"force_rms_n.{axis}" if isinstance(value, dict) else "force_rms_n"
            raise TwinConfigError(f"[excite] {where} must be > 0, got {level}")
    return {a: float(v) for a, v in levels.items()}


def design_configurations(cfg: dict) -> np.ndarray:
    """Static configurations of the experiments, a grid over (q2, q3) at fixed q1.

    Returns
    -------
    ndarray (n_q2 * n_q3, 3)
        ``[q1, q2_i, q3_j]`` with ``q2`` the slow index (default 4 x 4 = 16 configurations).
    """
    opt = excite_options(cfg)
    q = [[opt["q1_rad"], a, b] for a in opt["q2_grid_rad"] for b in opt["q3_grid_rad"]]
    return np.array(q, dtype=float)


def band_limited_noise(rng: np.random.Generator, n: int, fs_hz: float, band_hz, rms: float):
    """Gaussian noise band-passed (4th-order Butterworth, ``band_hz``) and scaled to ``rms``.

    The upper edge is clipped to 0.45 fs. The filter's start-up transient is generated and
    discarded, so the returned ``n`` samples are stationary.
    """
    lo, hi = band_hz
    hi = min(hi, 0.45 * fs_hz)
    sos = butter(4, [lo, hi], btype="bandpass", fs=fs_hz, output="sos")
    n_pad = int(np.ceil(10 * fs_hz / lo))
    v = sosfilt(sos, rng.standard_normal(n + n_pad))[n_pad:]
    return v * (rms / np.std(v))


def run_excitation(cfg: dict, progress=None) -> dict:
    """Run every excitation experiment of ``cfg`` on the twin.

    Parameters
    ----------
    cfg : dict
        The whole parsed configuration (``seed``, ``[robot]``, ``[controller]``, ``[sensor]``,
        ``[excite]``).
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
    ``SeedSequence(cfg["seed"]).spawn(n_cfg * n_axes)[e]``; runs are independent, so the dataset
    depends on the seed only (not on thread count or batching).
    """
    params = TwinParams.from_config(cfg)
    opt = excite_options(cfg)
    seed = int(cfg.get("seed", 0))
    q_cfg = design_configurations(cfg)
    axes = opt["axes"]
    fs = params.controller.fs_hz
    n_rec = int(round(opt["duration_s"] * fs))
    n_warm = int(round(opt["warmup_s"] * fs))
    n_tot = n_warm + n_rec
    n_cfg, n_ax = len(q_cfg), len(axes)
    n_exp = n_cfg * n_ax
    children = np.random.SeedSequence(seed).spawn(n_exp)
    record = ["accel_3_m_s2", "encoder_rad"]
    if opt["record_observer"]:
        record += ["qd_hat_rad_s", "qdd_hat_rad_s2"]
    shape = (n_cfg, n_ax, n_rec, 3)
    out = {name: np.empty(shape) for name in record}
    force = np.zeros(shape)
    batch = opt["runs_per_batch"]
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
                np.random.default_rng(f_seq), n_tot, fs, opt["band_hz"], opt["force_rms_n"][axes[ia]])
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
    if opt["record_observer"]:
        result["qd_hat_rad_s"] = out["qd_hat_rad_s"]
        result["qdd_hat_rad_s2"] = out["qdd_hat_rad_s2"]
    return result
