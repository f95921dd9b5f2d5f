"""Per-configuration fit and per-loop nominal model and uncertainty of the identify stage."""

from __future__ import annotations

import numpy as np

from .errors import IdentificationError
from .options import IdentifyOptions
from .tf_fit import fit_tf, frf_weight, modal_parameters
from .uncertainty import frequency_response, multiplicative_uncertainty, nominal_model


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
