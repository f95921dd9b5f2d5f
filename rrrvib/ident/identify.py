"""The identify stage's numerical core: excitation arrays in, models and FRFs out.

Per configuration and excited axis i (paper sec. 4, eq. 10): the FRFs ³p̈_j/³f_i from the
injected force to all three accelerometer channels (the diagonal j = i is the plant, the others
the cross-talk), a continuous-time fit of the diagonal, its modal parameters, then per axis the
nominal model and a multiplicative uncertainty weight; plus the accelerometer band-pass (Fig. 8).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..axes import AXIS_INDEX
from ..signal import accelerometer_bandpass, frf_h1, frf_lpm, frf_lrm
from .errors import IdentificationError
from .fitting import _fit_config, _identify_axis
from .options import IdentifyOptions


def design_filter(opts: IdentifyOptions, fs_hz: float) -> dict:
    """The accelerometer band-pass of Fig. 8 (yulewalk, optional extra high-pass)."""
    hp = opts.bandpass_highpass_hz or None
    try:
        return accelerometer_bandpass(opts.bandpass_order, opts.bandpass_band_hz, fs_hz,
                                      transition_hz=opts.bandpass_transition_hz, highpass_hz=hp,
                                      highpass_order=opts.bandpass_highpass_order)
    except ValueError as exc:
        raise IdentificationError(f"[identify] band-pass design: {exc}") from None


def estimate_frf(u, y, fs_hz: float, opts: IdentifyOptions):
    """``(f, H (nf, 3), coh (nf, 3), var (nf, 3))`` of one record by the configured estimator."""
    if opts.estimator == "h1":
        f, H, coh = frf_h1(u, y, fs_hz, window=opts.h1_window, nperseg=opts.h1_nperseg)
        keep = (f >= max(opts.f_min_hz, f[1])) & (f <= opts.f_max_hz)
        n_avg = max(1, 2 * (len(u) // opts.h1_nperseg) - 1)
        var = np.abs(H) ** 2 * (1 - coh) / np.maximum(coh, 1e-12) / (2 * n_avg)
        return f[keep], H[keep], coh[keep], var[keep]
    est = frf_lpm if opts.estimator == "lpm" else frf_lrm
    return est(u, y, fs_hz, bandwidth=opts.lpm_bandwidth, order=opts.lpm_order,
               f_min_hz=opts.f_min_hz, f_max_hz=opts.f_max_hz)


def _check_record(u, name: str, fs_hz: float, opts: IdentifyOptions) -> None:
    if not np.any(u) or np.std(u) <= 1e-12 * max(1.0, np.max(np.abs(u))):
        raise IdentificationError(f"{name}: no excitation (the injected force is zero or constant)")
    n = len(u)
    if opts.estimator == "h1" and n < 2 * opts.h1_nperseg:
        raise IdentificationError(
            f"{name}: record of {n} samples is too short for h1_nperseg = {opts.h1_nperseg} "
            f"({fs_hz / opts.h1_nperseg:.3g} Hz lines need at least {2 * opts.h1_nperseg} samples)")
    lines = n * (opts.fit_f_max_hz - opts.fit_f_min_hz) / fs_hz
    if opts.estimator != "h1" and lines < 20 * (2 * opts.lpm_bandwidth + 1):
        raise IdentificationError(
            f"{name}: record of {n} samples ({n / fs_hz:.3g} s) is too short: "
            f"{fs_hz / n:.3g} Hz lines cannot resolve the modes (need >= {20 * (2 * opts.lpm_bandwidth + 1)} "
            "lines in the fit band)")
    if n * 1.0 / fs_hz < 4.0 / opts.fit_f_min_hz:
        raise IdentificationError(f"{name}: record of {n / fs_hz:.3g} s is too short")


def identify(data: dict, opts: IdentifyOptions, *, progress=None) -> dict:
    """Identify every configuration and axis of an excitation dataset.

    Parameters
    ----------
    data : dict
        ``fs_hz``, ``axes``, ``q_config_rad`` (n_cfg, 3), ``force_3_n`` and ``accel_3_m_s2``
        (n_cfg, n_axes, n_samples, 3), as in the ``/excite`` group of an excitation dataset.
    opts : IdentifyOptions
        The ``[identify]`` table.

    Returns
    -------
    dict
        ``filter`` (b, a, sos, ...), ``freq_hz``, ``H`` (n_cfg, n_axes, 3, nf) complex,
        ``coherence`` and ``variance`` (same shape), and per axis ``models`` (list of
        TransferFunction), ``modal_freq_hz`` / ``modal_zeta`` (n_cfg, n_modes),
        ``fit_error_db`` (n_cfg,), ``G_nom``, ``nominal_index``, ``W_m``, ``rel_err`` (n_cfg, nf),
        ``reliable`` (n_cfg, nf) bool.
    """
    fs = float(data["fs_hz"])
    axes = [str(a) for a in data["axes"]]
    force, accel = data["force_3_n"], data["accel_3_m_s2"]
    n_cfg, n_ax = force.shape[:2]
    if n_cfg == 0 or n_ax == 0:
        raise IdentificationError(f"the excitation dataset holds {n_cfg} configurations and "
                                  f"{n_ax} excited axes: nothing to identify (need >= 1 of each)")
    if opts.f_max_hz >= fs / 2:
        raise IdentificationError(f"[identify] f_max_hz = {opts.f_max_hz} must be below Nyquist ({fs / 2} Hz)")
    H = coh = var = freq = band = None
    total, done = n_cfg * n_ax, 0
    # each configuration's fit runs in a worker thread while the next FRFs are estimated (the
    # LPM kernel releases the interpreter); failures are raised below in configuration order
    pool = ThreadPoolExecutor(max_workers=1)
    fits = {}
    try:
        for c in range(n_cfg):
            for a, axis in enumerate(axes):
                ch = AXIS_INDEX[axis]
                u = force[c, a, :, ch]
                _check_record(u, f"configuration {c + 1} axis {axis}", fs, opts)
                f, Hc, cc, vc = estimate_frf(u, accel[c, a], fs, opts)
                if H is None:
                    freq = f
                    shape = (n_cfg, n_ax, 3, f.size)
                    H, coh, var = np.zeros(shape, complex), np.zeros(shape), np.zeros(shape)
                    band = (freq >= opts.fit_f_min_hz) & (freq <= opts.fit_f_max_hz)
                H[c, a], coh[c, a], var[c, a] = Hc.T, cc.T, vc.T
                fits[a, c] = pool.submit(_fit_config, freq, H[c, a, ch], coh[c, a, ch],
                                         var[c, a, ch], band, f"configuration {c + 1} axis {axis}",
                                         opts)
                done += 1
                if progress:
                    progress(done, total)
        out = {"filter": design_filter(opts, fs), "freq_hz": freq, "H": H, "coherence": coh,
               "variance": var, "axes": axes, "options": opts}
        for a, axis in enumerate(axes):
            ch = AXIS_INDEX[axis]
            out[axis] = _identify_axis(freq, H[:, a, ch], coh[:, a, ch], band, axis, opts,
                                       [fits[a, c] for c in range(n_cfg)])
    finally:  # after a failure: wait for the running fit (its warnings belong to this call)
        pool.shutdown(wait=True, cancel_futures=True)
    return out
