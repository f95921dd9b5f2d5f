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
from ..errors import RrrvibError
from ..signal import accelerometer_bandpass, frf_h1, frf_lpm, frf_lrm
from .options import IdentifyOptions
from .tf_fit import fit_tf, frf_weight, modal_parameters
from .uncertainty import frequency_response, multiplicative_uncertainty, nominal_model


class IdentificationError(RrrvibError):
    """The data cannot be identified (no excitation, too short, too noisy, unstable fit)."""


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


def _fit_config(freq, H, coh, var, band, name: str, opts: IdentifyOptions):
    """The fit of one configuration's FRF: ``(model, modal frequencies, dampings, fit error dB)``."""
    reliable = (coh >= opts.coherence_min) & band
    frac = reliable.sum() / max(1, band.sum())
    if frac < opts.min_reliable_fraction:
        raise IdentificationError(
            f"{name}: coherence too low to fit: {100 * frac:.0f} % of the lines in "
            f"{opts.fit_f_min_hz:g}-{opts.fit_f_max_hz:g} Hz have coherence >= {opts.coherence_min:g} "
            f"(need {100 * opts.min_reliable_fraction:.0f} %)")
    if opts.fit_weight == "variance":
        w = frf_weight(H, var=var)
    elif opts.fit_weight == "coherence":
        w = frf_weight(H, coh=coh)
    else:
        w = np.ones(freq.size)
    w = np.where(coh >= opts.coherence_min, w, 0.0)
    try:
        G, _ = fit_tf(freq, H, nb=opts.fit_nb, na=opts.fit_na, weight=w,
                      f_min_hz=opts.fit_f_min_hz, f_max_hz=opts.fit_f_max_hz,
                      delay_s=opts.fit_delay_s, max_lines=opts.fit_max_lines)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise IdentificationError(f"{name}: fit failed: {exc}") from None
    poles = G.poles()
    if not np.all(np.isfinite(poles)) or np.any(poles.real >= 0):
        raise IdentificationError(f"{name}: fitted model is unstable (poles {np.round(poles, 1)})")
    f_m, z_m = modal_parameters(G)
    resid = 20 * np.log10(np.abs(frequency_response(G, freq[reliable]) / H[reliable]))
    return G, f_m, z_m, float(np.max(np.abs(resid))) if resid.size else np.nan


def _identify_axis(freq, H, coh, band, axis, opts: IdentifyOptions, fits) -> dict:
    reliable = (coh >= opts.coherence_min) & band
    models, fn, zeta, err_db = [], [], [], []
    for fit in fits:  # the first failing configuration raises
        G, f_m, z_m, e = fit.result()
        models.append(G)
        fn.append(f_m)
        zeta.append(z_m)
        err_db.append(e)
    n_modes = min(len(f) for f in fn)
    if n_modes == 0:
        raise IdentificationError(f"axis {axis}: the fitted models have no resonant mode")
    mask_any = reliable.any(axis=0)
    G_nom, index, _ = nominal_model(freq, models, mask=mask_any)
    against = models if opts.uncertainty_against == "models" else H
    rel_err, W_m = multiplicative_uncertainty(freq, against, G_nom,
                                              reliable if opts.uncertainty_against == "frf" else mask_any,
                                              order=opts.uncertainty_order,
                                              n_peaks=opts.uncertainty_n_peaks)
    return {
        "models": models, "G_nom": G_nom, "nominal_index": int(index), "W_m": W_m,
        "rel_err": rel_err, "reliable": reliable,
        "modal_freq_hz": np.array([f[:n_modes] for f in fn]),
        "modal_zeta": np.array([z[:n_modes] for z in zeta]),
        "fit_error_db": np.array(err_db),
    }
