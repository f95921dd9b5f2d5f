"""The verdict of a validation in words: one sentence per check, from one table.

Each check of :data:`rrrvib.validate.options.CHECKS` has a sentence template here, filled from
the validation summary (``summary.json``) with the measured value, the comparison and the
limit, and marked ``(required)`` or ``(target, not required)`` after ``[validate]
requirements``. The terminal, ``rrrvib show`` and the report all print these sentences.
"""

from __future__ import annotations

import math

__all__ = ["CHECK_SENTENCES", "CASE_CHECK_SENTENCES", "limits", "case_failures",
           "check_sentence", "verdict_sentences", "verdict_line"]

#: check id -> (template for a pass, template for a failure); fields are those of
#: :func:`_fields`
CHECK_SENTENCES: dict[str, tuple[str, str]] = {
    "frequency_cases": (
        "all {n_cases} frequency-domain cases pass (stable, PM, |S| at the mode, max |S|)",
        "{n_failed_cases} of {n_cases} frequency-domain cases fail: {failed_cases}"),
    "psd_peak_reduction": (
        "PSD reduction at the mode {psd_db} dB >= {psd_min_db} dB",
        "PSD reduction at the mode {psd_db} dB < {psd_min_db} dB"),
    "psd_peak_reduction_kd3": (
        "PSD reduction at raised k_d3 {psd_kd3_db} dB >= {psd_min_db} dB",
        "PSD reduction at raised k_d3 {psd_kd3_db} dB < {psd_min_db} dB"),
    "letters_error_ratio": (
        "letters error never on / switched on, same window, {vib_band} Hz {ratio} >= "
        "{ratio_min}",
        "letters error never on / switched on, same window, {vib_band} Hz {ratio} < "
        "{ratio_min}"),
    "letters_error_ratio_band": (
        "letters error never on / switched on, same window, in the compensator's band "
        "{act_band} Hz {ratio_band} >= {ratio_band_min}",
        "letters error never on / switched on, same window, in the compensator's band "
        "{act_band} Hz {ratio_band} < {ratio_band_min}"),
    "ringdown_ratio": (
        "ring-down after the motion off/on {ring_off} s / {ring_on} s = {ring_ratio} >= "
        "{ring_min}",
        "ring-down after the motion off/on {ring_off} s / {ring_on} s = {ring_ratio} < "
        "{ring_min}"),
    "torque_limits": (
        "no torque-limit violation",
        "{violations} torque-limit violation(s)"),
}


#: check id of a frequency-domain case -> (sentence of its failure, its value in the case row,
#: its limit in the options)
CASE_CHECK_SENTENCES: dict[str, tuple[str, str | None, str | None]] = {
    "stable": ("closed loop unstable", None, None),
    "pm_deg": ("PM {value:.1f} deg < {limit:g} deg", "pm_deg", "pm_min_deg"),
    "s_at_mode_db": ("|S| at the mode {value:.2f} dB > {limit:g} dB", "s_at_mode_db",
                     "s_at_mode_max_db"),
    "s_max_db": ("max |S| {value:.2f} dB > {limit:g} dB", "s_max_db", "s_max_db"),
}


def limits(summary: dict) -> dict:
    """The thresholds of a validation summary: its ``options`` (``[validate]``) and its
    ``specs`` (``[specs]``: ``pm_min_deg``, ``s_at_mode_max_db``, ``s_max_db``)."""
    return {**summary.get("options", {}), **summary.get("specs", {})}


def case_failures(case: dict, options: dict) -> list[str]:
    """The failed checks of a frequency-domain case (a row of ``summary["cases"]``) in words,
    each with the value and the limit.

    Examples
    --------
    >>> case_failures({"checks": {"s_max_db": False, "pm_deg": True}, "s_max_db": 7.013},
    ...               {"s_max_db": 7.0})
    ['max |S| 7.01 dB > 7 dB']
    """
    out = []
    checks = dict(case.get("checks", {}))
    if case.get("stable") is False:
        checks["stable"] = False
    for check, ok in checks.items():
        if ok is not False:
            continue
        template, value, limit = CASE_CHECK_SENTENCES.get(check, (f"{check} failed", None, None))
        try:
            out.append(template.format(value=case.get(value), limit=options.get(limit)))
        except (TypeError, ValueError):  # a value or limit the summary does not hold
            out.append(f"{check} failed")
    return out


def _num(value, spec: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value, spec)


def _band(band, spec: str = ".0f") -> str:
    if not band or len(band) != 2 or any(v is None for v in band):
        return "-"
    return f"{_num(band[0], spec)}-{_num(band[1], spec)}"


def _fields(summary: dict) -> dict:
    opts = limits(summary)
    cases = summary.get("cases", [])
    failed = [f"{c.get('name')} ({', '.join(case_failures(c, opts)) or 'failed'})"
              for c in cases if not c.get("passed")]
    return {"n_cases": len(cases), "n_failed_cases": len(failed),
            "failed_cases": ", ".join(failed[:4]) + (", ..." if len(failed) > 4 else ""),
            "psd_db": _num(summary.get("psd_peak_reduction_db"), ".1f"),
            "psd_kd3_db": _num(summary.get("psd_peak_reduction_db_kd3"), ".1f"),
            "psd_min_db": _num(opts.get("psd_reduction_min_db"), "g"),
            "ratio": _num(summary.get("letters_same_window_ratio_10_100"), ".2f"),
            "ratio_min": _num(opts.get("letters_error_ratio_min"), "g"),
            "vib_band": _band(opts.get("letters_error_band_hz")),
            "ratio_band": _num(summary.get("letters_same_window_ratio_band"), ".2f"),
            "ratio_band_min": _num(opts.get("letters_band_ratio_min"), "g"),
            "act_band": _band(summary.get("letters_act_band_hz"), ".1f"),
            "ring_off": _num(summary.get("ringdown_s_off"), ".3f"),
            "ring_on": _num(summary.get("ringdown_s_on"), ".3f"),
            "ring_ratio": _num(summary.get("ringdown_ratio"), ".2f"),
            "ring_min": _num(opts.get("ringdown_ratio_min"), "g"),
            "violations": summary.get("torque_limit_violations", "-")}


def check_sentence(check: str, summary: dict) -> str:
    """The sentence for ``check`` of the validation ``summary``, with its status.

    Examples
    --------
    >>> s = {"checks": {"psd_peak_reduction_kd3": False}, "requirements": [],
    ...      "psd_peak_reduction_db_kd3": 19.78, "options": {"psd_reduction_min_db": 20.0}}
    >>> check_sentence("psd_peak_reduction_kd3", s)
    'PSD reduction at raised k_d3 19.8 dB < 20 dB (target, not required)'
    """
    passed = summary.get("checks", {}).get(check)
    templates = CHECK_SENTENCES.get(check)
    if templates is None:
        text = f"{check} {'passed' if passed else 'failed'}"
    else:
        text = templates[0 if passed else 1].format(**_fields(summary))
    required = check in summary.get("requirements", summary.get("failed_requirements", []))
    return f"{text} ({'required' if required else 'target, not required'})"


def verdict_sentences(summary: dict) -> list[str]:
    """One sentence per check: the failed requirements first, then the missed targets, then
    the checks that pass."""
    checks = summary.get("checks", {})
    failed = summary.get("failed_requirements", [k for k, v in checks.items() if not v])
    missed = [k for k in summary.get("missed_targets", []) if k not in failed]
    rest = [k for k in checks if k not in failed and k not in missed]
    return [check_sentence(k, summary) for k in (*failed, *missed, *rest)]


def verdict_line(summary: dict) -> str:
    """``PASSED`` or ``FAILED``, with the failed requirements and the missed targets in words.

    Examples
    --------
    >>> verdict_line({"passed": True, "checks": {"torque_limits": True}})
    'PASSED'
    """
    checks = summary.get("checks", {})
    failed = summary.get("failed_requirements", [k for k, v in checks.items() if not v])
    missed = [k for k in summary.get("missed_targets", []) if k not in failed]
    line = "PASSED" if summary.get("passed") else "FAILED"
    if summary.get("checks_not_run"):
        line += " (on the measured FRFs only; twin experiments not run)"
    parts = [check_sentence(k, summary) for k in (*failed, *missed)]
    return line + (": " + "; ".join(parts) if parts else "")
