"""The validate stage's numerical core: frequency-domain robustness checks and time-domain tests.

:func:`run_validation` takes the compensator design, the measured FRFs and the parsed options
and returns a JSON-serialisable ``summary`` and the ``arrays`` behind every figure. The cases
are computed in :mod:`.frequency_cases`, the experiments on the twin in :mod:`.time_domain`.
No file I/O.
"""

from __future__ import annotations

import time

import numpy as np

from ..axes import AXIS_INDEX
from ..errors import ConfigError
from ..io.jsonsafe import json_safe
from .closed_loop import annotate_zeta_cl_min, closed_loop_min_zeta
from .frequency_cases import axis_cases, filter_curves, remeasured_case
from .options import ValidationSetup
from .time_domain import excite_raised_kd3, frf_from_excitation, run_experiments

__all__ = ["run_validation"]

#: Welch segment of the FRF re-measured at raised k_d,3 [samples]
KD3_FRF_NPERSEG = 4096


def _check_design(design: dict, setup: ValidationSetup) -> None:
    for a in design["axes"]:
        if a not in AXIS_INDEX:
            raise ValueError(f"design axis {a!r} is not one of x, y, z")
        if "K_impl" not in design.get(a, {}):
            raise ValueError(f"design[{a!r}] has no K_impl")
    fs, fs_twin = float(design["fs_hz"]), setup.twin.controller.fs_hz
    if abs(fs_twin - fs) > 1e-9:
        raise ConfigError(f"[controller] fs_hz = {fs_twin:g} differs from the design's "
                          f"fs_hz = {fs:g}: the twin must run at the compensator's rate")


def run_validation(design: dict, frf: dict, setup: ValidationSetup, *, progress=None,
                   time_domain: bool = True) -> dict:
    """Validate a vibration compensator on the measured FRFs and on the twin.

    Parameters
    ----------
    design : dict
        ``fs_hz``, ``axes`` (e.g. ``["y"]``) and per axis a dict with ``K_impl`` (discrete
        SISO ``control.StateSpace`` from the accelerometer channel [m/s^2] to the force on that
        axis [N], ``u = K_impl y``), ``G_nom`` (continuous nominal model ``3p''/3f``),
        ``F_ba`` (accelerometer filter ``(b, a)``), ``W_m`` (uncertainty weight, optional).
    frf : dict
        ``freq_hz`` (nf,), ``H`` (n_cfg, n_force_axes, 3, nf) complex ``3p''_j / 3f_i``,
        ``coherence`` (same shape), ``axes`` (force axes), ``q_config_rad`` (n_cfg, 3);
        optionally ``fits`` (axis -> the model fitted to each configuration, whose closed
        loop gives the case's ``zeta_cl_min``).
    setup : ValidationSetup
        The parsed ``[validate]``, ``[specs]``, twin and ``[excite]`` tables, the synthesis
        delay and the seed.
    progress : callable ``(done, total)``, optional
    time_domain : bool
        ``False``: only the loops on the nominal model and the measured FRFs (no simulation:
        no raised-``k_d,3`` re-measurement, no task, no letters); ``summary`` then holds
        ``passed``, ``checks`` (``frequency_cases``), ``cases``, ``mode_hz``,
        ``closed_loop_min_zeta``, ``options``, ``specs``.

    Returns
    -------
    dict
        ``summary`` (JSON-serialisable): ``passed``, ``checks`` (the targets and whether each
        is met), ``cases`` (one row per axis and plant: ``name``, ``kind``, ``stable``,
        ``pm_deg``, ``gm_db``, ``mm``, ``s_at_mode_db``, ``s_max_db``, ``s_max_hz``,
        ``mode_hz``, ``zeta_cl_min``, ``checks``, ``passed``, ...), ``closed_loop_min_zeta``,
        ``psd_peak_reduction_db``,
        ``psd_peak_reduction_db_kd3``, ``letters_rms_error_before_m``,
        ``letters_rms_error_after_m``, ``torque_limit_violations``, ``options``, ``specs``,
        ``wall_time_s``; ``arrays``: nested dict of numpy arrays (loop curves, FRFs, time
        histories, PSDs) for HDF5 and the figures.

    Notes
    -----
    Frequency domain (Kostic, de Jager & Steinbuch, Figs. 10-11): ``L = -P K_impl`` with ``P``
    the nominal model (ZOH-discretised, exact on the unit circle), each measured FRF, and the
    FRF re-measured at raised ``k_d,3``; stability by the Nyquist criterion on the points, the
    margins and ``|S|`` judged only on lines with coherence ``>= coherence_min``.
    Time domain (Sec. 5): the compensator of eq. (7) in the twin's loop, eq. (8).
    """
    t_start = time.perf_counter()
    _check_design(design, setup)
    opts, specs = setup.options, setup.specs
    fs = float(design["fs_hz"])
    axes = list(design["axes"])
    total = 3 * len(axes) + 3
    done = [0]

    def tick(n=1):
        done[0] += n
        if progress is not None:
            progress(min(done[0], total), total)

    q_cfg = np.asarray(frf["q_config_rad"], float)
    cases, arrays = [], {"freq": {}, "filter": {}}
    mode_by_axis = {}
    for axis in axes:
        d = design[axis]
        rows, arr, mode_by_axis[axis], nom_idx = axis_cases(axis, d, frf, fs, opts, specs,
                                                             setup.delay_samples)
        annotate_zeta_cl_min(rows, d["K_impl"], d.get("G_nom"), frf.get("fits", {}).get(axis),
                             setup.delay_samples)
        cases += rows
        arrays["freq"][axis] = arr
        tick(2)
        if not time_domain:
            continue
        q_nom = q_cfg[nom_idx] if q_cfg.size else np.asarray(opts.task_q_start_rad)
        f_k, P_k, coh_k = frf_from_excitation(excite_raised_kd3(setup, q_nom, axis), axis,
                                              KD3_FRF_NPERSEG)
        r, arr["kd3"] = remeasured_case(f"{axis}: k_d3 x{opts.kd3_factor:g}", d["K_impl"],
                                        f_k, P_k, coh_k, opts, specs, mode_by_axis[axis])
        r["q_config_rad"] = np.asarray(q_nom).tolist()
        r["zeta_cl_min"] = None             # a measured FRF: no model to take poles from
        cases.append(r)
        if d.get("F_ba") is not None:
            arrays["filter"][axis] = filter_curves(d["F_ba"], fs)
        tick()
    frequency_passed = all(c["passed"] for c in cases)
    summary = {"cases": cases, "mode_hz": mode_by_axis, "options": opts.as_dict(),
               "specs": specs.as_dict(), "closed_loop_min_zeta": closed_loop_min_zeta(cases)}
    if not time_domain:
        requirements = ["frequency_cases"]
        checks = {"frequency_cases": frequency_passed}
    else:
        requirements = list(opts.requirements)
        axis_t = "y" if "y" in mode_by_axis else next(iter(mode_by_axis))
        mode_t = mode_by_axis[axis_t]
        td_checks, td_summary, td_arrays = run_experiments(
            {a: design[a]["K_impl"] for a in axes}, setup, mode_t, tick,
            nominal_loop=arrays["freq"][axis_t].get("nominal"), q_config_rad=q_cfg)
        checks = {"frequency_cases": frequency_passed, **td_checks}
        summary.update(td_summary)
        arrays.update(td_arrays)
    summary.update({
        "passed": all(checks[k] for k in requirements),
        "checks": checks,
        "requirements": requirements,
        "failed_requirements": [k for k in requirements if not checks[k]],
        "missed_targets": [k for k, v in checks.items() if not v and k not in requirements],
        "wall_time_s": time.perf_counter() - t_start,
    })
    return {"summary": json_safe(summary), "arrays": arrays}
