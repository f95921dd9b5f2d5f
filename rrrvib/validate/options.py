"""The ``[validate]`` table: thresholds, time-domain experiments and letters, with defaults.

Every key is optional; a missing key takes the default listed in :data:`DEFAULTS` (documented in
``docs/validation.md``). An unknown key, or a value of the wrong type or shape, raises
``ValueError`` naming the key.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from ..config import coerce_like
from ..errors import ConfigError

__all__ = ["DEFAULTS", "ValidateOptions", "validate_options"]

#: key -> default value; the type of the default is the type the key must have.
DEFAULTS: dict = {
    # --- frequency domain -------------------------------------------------------------------
    "mode_hz": 28.0,                 # first link mode, where |S| is judged [Hz]
    "pm_min_deg": 30.0,              # phase margin threshold [deg]
    "s_at_mode_max_db": -14.0,       # |S(mode_hz)| threshold [dB]
    "s_max_db": 7.0,                 # peak |S| threshold [dB]
    "coherence_min": 0.8,            # measured lines below this coherence are not judged
    "judge_band_hz": [5.0, 200.0],   # band in which margins and |S| of measured loops are judged
    "n_freq_points": 4000,           # grid of a parametric loop (plus points at its modes)
    # --- raised k_d3 plant (robustness, Sec. 5) ---------------------------------------------
    "kd3_factor": 3.0,               # k_d,3 multiplier of the robustness experiments
    "kd3_excite_duration_s": 16.0,   # excitation record at raised k_d,3 (nominal config only)
    # --- Fig. 3 point-to-point task ---------------------------------------------------------
    "task_q_start_rad": [0.0, 0.6, -1.2],
    "task_q_end_rad": [0.0, 0.9, -0.6],
    "task_profile": "cubic",         # "cubic", "quintic" or "cycloidal"
    "task_hold_s": 0.5,              # rest before the motion [s]
    "task_move_s": 0.5,              # motion time [s]
    "task_duration_s": 4.0,          # whole record [s]
    "task_enable_s": 0.0,            # compensator switch-on time in the "on" run [s]
    "psd_nperseg": 1024,             # Welch segment of the PSDs [samples]
    "psd_halfband_hz": 4.0,          # the mode's PSD peak is sought in mode_hz +- this [Hz]
    "psd_reduction_min_db": 20.0,    # required reduction of the y3 PSD peak [dB]
    # compensator input in the motion experiments: "deviation" (the accelerometer output minus
    # the one expected for the reference motion, eq. 9) or "accel" (the accelerometer output)
    "compensator_input": "deviation",
    # --- letters (Figs. 13-16) --------------------------------------------------------------
    "letters_text": "tue",
    "letters_origin_m": [0.45, 0.35, 0.55],  # lower-left corner of the text, frame 0 [m]
    "letters_height_m": 0.12,        # cap height of a letter [m]
    "letters_speed_max_m_s": 0.5,    # tip speed bound of the time parametrisation [m/s]
    "letters_accel_max_m_s2": 6.0,   # tip acceleration bound [m/s^2]
    "letters_profile": "cubic",      # time law of each move: "cubic", "quintic" or "cycloidal"
    "letters_lead_s": 0.5,           # rest before the first stroke [s]
    "letters_tail_s": 0.5,           # rest after the last stroke [s]
    "letters_enable_char": 1,        # compensator enabled half-way through this character
    "letters_raised_kd3": True,      # write the letters at raised k_d,3, as in the paper
    "letters_settle_s": 0.2,         # excluded from the "after" RMS error after switch-on [s]
    "letters_error_ratio_min": 2.0,  # required RMS(before) / RMS(after)
    "letters_error_band_hz": [10.0, 100.0],  # vibration band of the judged error; [0, 0]: total
    # checks that decide `passed` and the exit status; the others are reported as targets
    "requirements": ["frequency_cases", "psd_peak_reduction", "torque_limits"],
}

#: every check of a validation; ``requirements`` is a subset
CHECKS = ("frequency_cases", "psd_peak_reduction", "psd_peak_reduction_kd3",
          "letters_error_ratio", "torque_limits")


@dataclass(frozen=True)
class ValidateOptions:
    """Parsed ``[validate]`` table (attribute names are the TOML keys)."""

    mode_hz: float
    pm_min_deg: float
    s_at_mode_max_db: float
    s_max_db: float
    coherence_min: float
    judge_band_hz: tuple
    n_freq_points: int
    kd3_factor: float
    kd3_excite_duration_s: float
    task_q_start_rad: tuple
    task_q_end_rad: tuple
    task_profile: str
    task_hold_s: float
    task_move_s: float
    task_duration_s: float
    task_enable_s: float
    psd_nperseg: int
    psd_halfband_hz: float
    psd_reduction_min_db: float
    compensator_input: str
    letters_text: str
    letters_origin_m: tuple
    letters_height_m: float
    letters_speed_max_m_s: float
    letters_accel_max_m_s2: float
    letters_profile: str
    letters_lead_s: float
    letters_tail_s: float
    letters_enable_char: int
    letters_raised_kd3: bool
    letters_settle_s: float
    letters_error_ratio_min: float
    letters_error_band_hz: tuple
    requirements: tuple

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


_POSITIVE = {"mode_hz", "n_freq_points", "kd3_factor", "kd3_excite_duration_s", "task_move_s",
             "task_duration_s", "psd_nperseg", "psd_halfband_hz", "letters_height_m",
             "letters_speed_max_m_s", "letters_accel_max_m_s2", "letters_error_ratio_min"}
_NONNEGATIVE = {"task_hold_s", "task_enable_s", "letters_lead_s", "letters_tail_s",
                "letters_enable_char", "letters_settle_s"}
_PROFILES = ("quintic", "cycloidal", "cubic")


def _coerce(key, value):
    default = DEFAULTS[key]
    if key == "requirements":
        if not isinstance(value, (list, tuple)) or any(not isinstance(v, str) for v in value):
            raise ConfigError(f"[validate] {key} must be a list of check names, got {value!r}")
        return tuple(value)
    v = coerce_like("validate", key, value, default)
    return tuple(v) if isinstance(v, list) else v


def validate_options(cfg: dict) -> ValidateOptions:
    """Read the ``[validate]`` table of a parsed configuration.

    Parameters
    ----------
    cfg : dict
        The whole parsed configuration (``cfg["validate"]`` may be missing or empty).

    Returns
    -------
    ValidateOptions
        Every key of :data:`DEFAULTS`, from the table or its default.

    Raises
    ------
    ValueError
        On an unknown key or a value of the wrong type, shape or range.
    """
    table = cfg.get("validate", {}) or {}
    if not isinstance(table, dict):
        raise ConfigError("[validate] must be a table")
    unknown = sorted(set(table) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"[validate]: unknown key(s): {', '.join(unknown)}; "
                         f"known keys: {', '.join(sorted(DEFAULTS))}")
    values = {}
    for key, default in DEFAULTS.items():
        v = _coerce(key, table[key]) if key in table else (
            tuple(default) if isinstance(default, list) else default)
        if key in _POSITIVE and not v > 0:
            raise ConfigError(f"[validate] {key} must be positive, got {v!r}")
        if key in _NONNEGATIVE and not v >= 0:
            raise ConfigError(f"[validate] {key} must be non-negative, got {v!r}")
        values[key] = v
    bad = [r for r in values["requirements"] if r not in CHECKS]
    if bad:
        raise ConfigError(f"[validate] requirements: unknown check(s) {', '.join(map(str, bad))}; "
                          f"known: {', '.join(CHECKS)}")
    for key in ("task_profile", "letters_profile"):
        if values[key] not in _PROFILES:
            raise ConfigError(f"[validate] {key} must be one of {', '.join(_PROFILES)}, "
                             f"got {values[key]!r}")
    if values["compensator_input"] not in ("accel", "deviation"):
        raise ConfigError("[validate] compensator_input must be \"accel\" or \"deviation\", "
                         f"got {values['compensator_input']!r}")
    if not 0.0 <= values["coherence_min"] <= 1.0:
        raise ConfigError(f"[validate] coherence_min must be in [0, 1], got {values['coherence_min']}")
    lo, hi = values["judge_band_hz"]
    if not 0.0 <= lo < hi:
        raise ConfigError(f"[validate] judge_band_hz must be [low, high] with 0 <= low < high, "
                         f"got {[lo, hi]}")
    if values["task_hold_s"] + values["task_move_s"] >= values["task_duration_s"]:
        raise ConfigError("[validate] task_hold_s + task_move_s must be shorter than "
                         "task_duration_s")
    if not values["letters_text"].strip():
        raise ConfigError("[validate] letters_text must hold at least one character")
    from .font import GLYPHS

    missing = sorted({c for c in values["letters_text"] if c not in GLYPHS and c != " "})
    if missing:
        raise ConfigError(f"[validate] letters_text: {''.join(missing)!r} not in the stroke font "
                          f"(available: {''.join(sorted(GLYPHS)).strip()!r} and space)")
    return ValidateOptions(**values)
