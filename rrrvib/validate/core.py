"""The validate stage's numerical core: frequency-domain robustness checks and time-domain tests.

:func:`run_validation` takes the compensator design, the measured FRFs and the parsed options
and returns a JSON-serialisable ``summary`` and the ``arrays`` behind every figure. The cases
are computed in :mod:`.frequency_cases`, the experiments on the twin in :mod:`.time_domain`.
No file I/O.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..axes import AXIS_INDEX
from ..errors import ConfigError
from ..io.jsonsafe import json_safe
from .closed_loop import annotate_zeta_cl_min, closed_loop_min_zeta
from .frequency_cases import axis_cases, extra_cases, filter_curves, remeasured_case
from .options import CHECKS, TWIN_CHECKS, ValidationSetup

__all__ = ["run_validation", "DEFAULT_UNIT"]

#: Welch segment of the FRF re-measured at raised k_d,3 [samples]
KD3_FRF_NPERSEG = 4096

#: the unit of a loop's FRF when the identification declares none (the twin's: accelerometer
#: per force)
DEFAULT_UNIT = "(m/s^2)/N"


def _check_design(design: dict, setup: ValidationSetup, twin: bool) -> None:
    for a in design["axes"]:
        if twin and a not in AXIS_INDEX:
            raise ConfigError(f"loop {a!r} is not a force axis x, y, z of the twin: the twin "
                              "experiments cannot run on it (set [validate] twin_experiments "
                              "= \"auto\" or false)")
        if "K_impl" not in design.get(a, {}):
            raise ValueError(f"design[{a!r}] has no K_impl")
    if not twin:
        return
    fs, fs_twin = float(design["fs_hz"]), setup.twin.controller.fs_hz
    if abs(fs_twin - fs) > 1e-9:
        raise ConfigError(f"[controller] fs_hz = {fs_twin:g} differs from the design's "
                          f"fs_hz = {fs:g}: the twin must run at the compensator's rate")


def _mode_hint_hz(d: dict, setup: ValidationSetup) -> float:
    """Where a loop's mode is sought: ``[specs] mode_hz`` when the configuration sets it to a
    number, else (absent or "auto") the mode the design was made for (its ``mode_freq_hz``),
    else the default."""
    mode, specs = d.get("mode_freq_hz"), setup.specs
    explicit = "specs.mode_hz" in setup.configured and not getattr(specs, "mode_auto", False)
    if mode is None or not np.isfinite(mode) or explicit:
        return float(specs.mode_hz)
    return float(mode)


def _judged_options(opts, setup: ValidationSetup, twin_data: bool, fs_hz: float):
    """The ``[validate]`` options the loops are judged with: on data not from the twin
    without ``judge_band_hz``, every line up to the Nyquist frequency."""
    if twin_data or "validate.judge_band_hz" in setup.configured:
        return opts
    return dataclasses.replace(opts, judge_band_hz=(0.0, fs_hz / 2))


def run_validation(design: dict, frf: dict, setup: ValidationSetup, *, progress=None,
                   time_domain: bool | None = None, extra_frfs=()) -> dict:
    """Validate a vibration compensator on the measured FRFs and, for the twin, on the twin.

    Parameters
    ----------
    design : dict
        ``fs_hz``, ``axes`` (the loops, e.g. ``["y"]``) and per loop a dict with ``K_impl``
        (discrete SISO ``control.StateSpace`` from the loop's output to its input,
        ``u = K_impl y``; twin: accelerometer channel [m/s^2] -> force on that axis [N]),
        ``G_nom`` (continuous nominal model of the loop), ``F_ba`` (output filter ``(b, a)``),
        ``W_m`` (uncertainty weight, optional), ``mode_freq_hz`` (the mode the design was made
        for, optional).
    frf : dict
        ``freq_hz`` (nf,), ``H`` (n_cfg, n_inputs, n_outputs, nf) complex output / input,
        ``coherence`` (same shape), ``axes`` (the loops), ``q_config_rad`` (n_cfg, n_q);
        optional ``loop_index`` (loop -> (input index, output index) in ``H``; default the
        twin's: force axis -> accelerometer channel of the same name), ``source``
        (``"twin"`` or ``"import"``, default ``"twin"``), ``units`` and
        ``compensator_units`` (loop -> unit string; default the twin's FRF unit, and no
        compensator unit), ``fits`` (loop -> the model fitted to each configuration, whose
        closed loop gives the case's ``zeta_cl_min``).
    setup : ValidationSetup
        The parsed ``[validate]``, ``[specs]``, twin and ``[excite]`` tables, the synthesis
        delay and the seed.
    progress : callable ``(done, total)``, optional
    time_domain : bool, optional
        Whether the experiments on the twin run (re-measurement at raised ``k_d,3``, task,
        letters, torque limits); default :meth:`ValidationSetup.twin_experiments` of the
        data's source (twin data only). ``False``: only the loops on the nominal model and the
        measured FRFs, the only check ``frequency_cases``.
    extra_frfs : sequence of dict
        Further measured FRFs to judge every loop on (the layout of ``frf`` plus a ``label``):
        a re-measurement, another day, another payload.

    Returns
    -------
    dict
        ``summary`` (JSON-serialisable): ``passed``, ``checks`` (the checks that ran and
        whether each is met), ``checks_run``, ``checks_not_run`` (check -> why),
        ``data_source``, ``twin_experiments``, ``units`` and ``compensator_units`` (loop ->
        unit of its FRF and, where declared, of its compensator), ``cases`` (one row
        per loop and plant: ``name``, ``kind`` (``nominal``, ``measured``, ``extra``,
        ``kd3``), ``stable``, ``pm_deg``, ``gm_db``, ``mm``, ``s_at_mode_db``, ``s_max_db``,
        ``s_max_hz``, ``mode_hz``, ``zeta_cl_min``, ``checks``, ``passed``, ...),
        ``closed_loop_min_zeta``, with the twin experiments
        ``psd_peak_reduction_db``, ``psd_peak_reduction_db_kd3``,
        ``letters_rms_error_before_m``, ``letters_rms_error_after_m``,
        ``torque_limit_violations``; ``options``, ``specs``, ``wall_time_s``; ``arrays``:
        nested dict of numpy arrays (loop curves, FRFs, time histories, PSDs) for HDF5 and the
        figures.

    Notes
    -----
    Frequency domain (Kostic, de Jager & Steinbuch, Figs. 10-11): ``L = -P K_impl`` with ``P``
    the nominal model (ZOH-discretised, exact on the unit circle), each measured FRF, and the
    FRF re-measured at raised ``k_d,3``; stability by the Nyquist criterion on the points, the
    margins and ``|S|`` judged only on lines with coherence ``>= coherence_min``; ``|S|`` at
    each FRF's own peak near the loop's mode.
    Time domain (Sec. 5): the compensator of eq. (7) in the twin's loop, eq. (8).
    """
    t_start = time.perf_counter()
    source = str(frf.get("source") or "twin")
    twin = setup.twin_experiments(source) if time_domain is None else bool(time_domain)
    _check_design(design, setup, twin)
    fs = float(design["fs_hz"])
    opts = _judged_options(setup.options, setup, source == "twin", fs)
    axes = list(design["axes"])
    total = (3 if twin else 2) * len(axes) + (3 if twin else 0)
    done = [0]

    def tick(n=1):
        done[0] += n
        if progress is not None:
            progress(min(done[0], total), total)

    q_cfg = np.asarray(frf["q_config_rad"], float)
    cases, arrays = [], {"freq": {}, "filter": {}}
    mode_by_axis = {}
    units = {a: str((frf.get("units") or {}).get(a) or DEFAULT_UNIT) for a in axes}
    compensator_units = {a: str(u) for a, u in (frf.get("compensator_units") or {}).items()
                         if a in axes}
    for axis in axes:
        d = design[axis]
        specs = setup.specs.at_mode(_mode_hint_hz(d, setup))
        rows, arr, mode_by_axis[axis], nom_idx = axis_cases(axis, d, frf, fs, opts, specs,
                                                            setup.delay_samples)
        annotate_zeta_cl_min(rows, d["K_impl"], d.get("G_nom"), frf.get("fits", {}).get(axis),
                             setup.delay_samples)
        cases += rows
        rows, extra = extra_cases(axis, d, list(extra_frfs), opts, specs, mode_by_axis[axis])
        for r in rows:
            r["zeta_cl_min"] = None         # a measured FRF: no model to take poles from
        cases += rows
        if extra:
            arr["extra"] = extra
        arrays["freq"][axis] = arr
        if d.get("F_ba") is not None:
            arrays["filter"][axis] = filter_curves(d["F_ba"], fs)
        tick(2)
        if not twin:
            continue
        from .time_domain import excite_raised_kd3, frf_from_excitation

        q_nom = q_cfg[nom_idx] if q_cfg.size else np.asarray(opts.task_q_start_rad)
        f_k, P_k, coh_k = frf_from_excitation(excite_raised_kd3(setup, q_nom, axis), axis,
                                              KD3_FRF_NPERSEG)
        r, arr["kd3"] = remeasured_case(f"{axis}: k_d3 x{opts.kd3_factor:g}", d["K_impl"],
                                        f_k, P_k, coh_k, opts, specs, mode_by_axis[axis])
        r["q_config_rad"] = np.asarray(q_nom).tolist()
        r["zeta_cl_min"] = None             # a measured FRF: no model to take poles from
        cases.append(r)
        tick()
    frequency_passed = all(c["passed"] for c in cases)
    summary = {"cases": cases, "mode_hz": mode_by_axis, "options": opts.as_dict(),
               "specs": setup.specs.as_dict(), "closed_loop_min_zeta": closed_loop_min_zeta(cases),
               "data_source": source,
               "twin_experiments": twin, "units": units,
               "compensator_units": compensator_units}
    checks = {"frequency_cases": frequency_passed}
    not_run = {}
    if twin:
        from .time_domain import run_experiments

        axis_t = "y" if "y" in mode_by_axis else next(iter(mode_by_axis))
        td_checks, td_summary, td_arrays = run_experiments(
            {a: design[a]["K_impl"] for a in axes}, setup, mode_by_axis[axis_t], tick,
            nominal_loop=arrays["freq"][axis_t].get("nominal"), q_config_rad=q_cfg)
        checks.update(td_checks)
        summary.update(td_summary)
        arrays.update(td_arrays)
    else:
        why = (f"no twin experiments: data from {source}" if source != "twin"
               else "no twin experiments: not requested")
        not_run = {k: why for k in TWIN_CHECKS}
    requirements = [k for k in (setup.options.requirements if time_domain is not False
                                else ("frequency_cases",)) if k in checks]
    summary.update({
        "passed": all(checks[k] for k in requirements),
        "checks": checks,
        "checks_run": [k for k in CHECKS if k in checks],
        "checks_not_run": not_run,
        "requirements": requirements,
        "failed_requirements": [k for k in requirements if not checks[k]],
        "missed_targets": [k for k, v in checks.items() if not v and k not in requirements],
        "wall_time_s": time.perf_counter() - t_start,
    })
    return {"summary": json_safe(summary), "arrays": arrays}
