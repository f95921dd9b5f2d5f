"""The ``[validate]`` table: frequency-domain judging, time-domain experiments and letters.

Every key is optional; a missing key takes the default of its field (documented in
``docs/validation.md``). An unknown key, or a value of the wrong type, shape or range, raises
:class:`~rrrvib.errors.ConfigError` naming the key. The limits a loop is judged against are the
``[specs]`` table (:class:`rrrvib.specs.Specs`), shared with synth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..errors import ConfigError
from ..options import Options, option
from ..robot.params import ANGLE_MAX_RAD

__all__ = ["CHECKS", "TWIN_CHECKS", "ValidateOptions", "ValidationSetup"]

#: every check of a validation; ``requirements`` is a subset
CHECKS = ("frequency_cases", "psd_peak_reduction", "psd_peak_reduction_kd3",
          "letters_error_ratio", "letters_error_ratio_band", "ringdown_ratio", "torque_limits")

#: the checks decided by the experiments on the twin (not run on imported data by default)
TWIN_CHECKS = CHECKS[1:]


def _auto_or_bool(value, where: str):
    if isinstance(value, bool) or value == "auto":
        return value
    raise ConfigError(f"{where} must be \"auto\", true or false, got {value!r}")

_PROFILES = ("cubic", "quintic", "cycloidal")
_ANGLE = {"lo": -ANGLE_MAX_RAD, "hi": ANGLE_MAX_RAD}
_TIME_S = {"lo": 0.0, "hi": 600.0}               # rests, switch-on times [s]
_RECORD_S = {"lo": 0.0, "lo_open": True, "hi": 3600.0}
_FREQ_HZ = {"lo": 0.0, "hi": 1e6}


@dataclass(frozen=True)
class ValidateOptions(Options):
    """Parsed ``[validate]`` table (attribute names are the TOML keys)."""

    TABLE: ClassVar[str] = "validate"
    MOVED: ClassVar[dict] = {"mode_hz": "[specs] mode_hz", "pm_min_deg": "[specs] pm_min_deg",
                             "s_at_mode_max_db": "[specs] s_at_mode_max_db",
                             "s_max_db": "[specs] s_max_db"}

    # --- which checks run ---------------------------------------------------------------------
    #: the experiments on the twin (re-measurement at raised k_d3, task, letters, torque
    #: limits): "auto" runs them for twin data only, true also for imported data (the twin's
    #: configuration then describes the machine), false never
    twin_experiments: object = option("auto", kind="custom", parse=_auto_or_bool)
    # --- frequency domain -------------------------------------------------------------------
    #: measured lines below this coherence are not judged
    coherence_min: float = option(0.8, lo=0.0, hi=1.0)
    #: band in which margins and |S| of measured loops are judged [Hz]; on imported data
    #: without this key: every measured line up to the Nyquist frequency
    judge_band_hz: tuple = option((5.0, 200.0), **_FREQ_HZ)
    #: grid of a parametric loop (plus points at its modes)
    n_freq_points: int = option(4000, lo=100, hi=10**6)
    # --- raised k_d3 plant (robustness, Sec. 5) ---------------------------------------------
    #: k_d,3 multiplier of the robustness experiments
    kd3_factor: float = option(3.0, lo=0.0, lo_open=True, hi=100.0)
    #: excitation record at raised k_d,3 (nominal config only) [s]
    kd3_excite_duration_s: float = option(16.0, **_RECORD_S)
    # --- Fig. 3 point-to-point task ---------------------------------------------------------
    task_q_start_rad: tuple = option((0.0, 0.6, -1.2), **_ANGLE)
    task_q_end_rad: tuple = option((0.0, 0.9, -0.6), **_ANGLE)
    task_profile: str = option("cubic", choices=_PROFILES)
    #: rest before the motion [s]
    task_hold_s: float = option(0.5, **_TIME_S)
    #: motion time [s]
    task_move_s: float = option(0.5, lo=0.0, lo_open=True, hi=600.0)
    #: whole record [s]
    task_duration_s: float = option(4.0, **_RECORD_S)
    #: compensator switch-on time in the "on" run [s]
    task_enable_s: float = option(0.0, lo=0.0, hi=3600.0)
    #: Welch segment of the PSDs [samples]
    psd_nperseg: int = option(1024, lo=16, hi=2**20)
    #: the mode's PSD peak is sought in mode_hz +- this [Hz]
    psd_halfband_hz: float = option(4.0, lo=0.0, lo_open=True, hi=1e4)
    #: required reduction of the y3 PSD peak [dB]
    psd_reduction_min_db: float = option(20.0, lo=-200.0, hi=200.0)
    #: fall of the y3 envelope that defines the ring-down time [dB]
    ringdown_drop_db: float = option(20.0, lo=0.0, lo_open=True, hi=200.0)
    #: the ring-down envelope's band: mode +- this [Hz]
    ringdown_halfband_hz: float = option(8.0, lo=0.0, lo_open=True, hi=1e4)
    #: required ring-down time off / on after the motion
    ringdown_ratio_min: float = option(3.0, lo=0.0, lo_open=True, hi=1e6)
    #: compensator input in the motion experiments: "deviation" (the accelerometer output
    #: minus the one expected for the reference motion, eq. 9) or "accel" (the output itself)
    compensator_input: str = option("deviation", choices=("deviation", "accel"))
    # --- letters (Figs. 13-16) --------------------------------------------------------------
    letters_text: str = option("tue")
    #: lower-left corner of the text, frame 0 [m]
    letters_origin_m: tuple = option((0.45, 0.35, 0.55), lo=-100.0, hi=100.0)
    #: cap height of a letter [m]
    letters_height_m: float = option(0.12, lo=1e-3, hi=100.0)
    #: tip speed bound of the time parametrisation [m/s]
    letters_speed_max_m_s: float = option(0.5, lo=0.0, lo_open=True, hi=100.0)
    #: tip acceleration bound [m/s^2]
    letters_accel_max_m_s2: float = option(6.0, lo=0.0, lo_open=True, hi=1e4)
    #: time law of each move
    letters_profile: str = option("cubic", choices=_PROFILES)
    #: rest before the first stroke [s]
    letters_lead_s: float = option(0.5, **_TIME_S)
    #: rest after the last stroke [s]
    letters_tail_s: float = option(0.5, **_TIME_S)
    #: compensator enabled half-way through this character
    letters_enable_char: int = option(1, lo=0, hi=10**4)
    #: write the letters at raised k_d,3, as in the paper
    letters_raised_kd3: bool = option(True)
    #: excluded from the "after" RMS error after switch-on [s]
    letters_settle_s: float = option(0.2, **_TIME_S)
    #: required RMS(never on) / RMS(switched on) over the same "after" window, in
    #: letters_error_band_hz
    letters_error_ratio_min: float = option(2.0, lo=0.0, lo_open=True, hi=1e6)
    #: vibration band of the judged error [Hz]; [0, 0]: total
    letters_error_band_hz: tuple = option((10.0, 100.0), **_FREQ_HZ)
    #: the compensator's band: where the nominal loop's |S| is at most this [dB]
    letters_act_s_db: float = option(-6.0, lo=-200.0, hi=0.0)
    #: required RMS(never on) / RMS(switched on) over the same window, in the compensator's band
    letters_band_ratio_min: float = option(4.0, lo=0.0, lo_open=True, hi=1e6)
    #: checks that decide `passed` and the exit status; the others are reported as targets
    requirements: tuple = option(("frequency_cases", "psd_peak_reduction", "torque_limits"),
                                 choices=CHECKS, unique=True, any_length=True, min_length=0)

    def check(self) -> None:
        lo, hi = self.judge_band_hz
        if not lo < hi:
            raise ConfigError(f"[validate] judge_band_hz must be [low, high] with low < high, "
                              f"got {[lo, hi]}")
        if self.task_hold_s + self.task_move_s >= self.task_duration_s:
            raise ConfigError("[validate] task_hold_s + task_move_s must be shorter than "
                              "task_duration_s")
        if not self.letters_text.strip():
            raise ConfigError("[validate] letters_text must hold at least one character")
        from .font import GLYPHS

        missing = sorted({c for c in self.letters_text if c not in GLYPHS and c != " "})
        if missing:
            raise ConfigError(f"[validate] letters_text: {''.join(missing)!r} not in the stroke "
                              f"font (available: {''.join(sorted(GLYPHS)).strip()!r} and space)")


@dataclass(frozen=True)
class ValidationSetup:
    """Everything a validation reads from a configuration, parsed once at the stage's edge.

    Attributes
    ----------
    options : ValidateOptions
        ``[validate]``.
    specs : Specs
        ``[specs]``: the limits every loop is judged against and where the mode is sought.
    twin : TwinParams
        ``[robot]``, ``[controller]``, ``[sensor]``: the twin of the time-domain experiments.
    excite : ExciteOptions
        ``[excite]``: the excitation the raised-``k_d,3`` re-measurement repeats.
    delay_samples : int
        ``[synth] delay_samples``: the loop the compensator was designed on.
    seed : int
    configured : frozenset of str
        The ``[specs]`` and ``[validate]`` keys the configuration sets (``"specs.mode_hz"``,
        ``"validate.judge_band_hz"``, ...): where a default is replaced by a value of the data
        (the design's mode, the measured band) only when the key is absent.
    """

    options: ValidateOptions
    specs: "Specs"
    twin: "TwinParams"
    excite: "ExciteOptions"
    delay_samples: int = 0
    seed: int = 0
    configured: frozenset = frozenset()

    def twin_experiments(self, source: str) -> bool:
        """Whether the experiments on the twin run for data of ``source`` (``"twin"``,
        ``"import"``): ``[validate] twin_experiments``, ``"auto"`` meaning twin data only."""
        flag = self.options.twin_experiments
        return source == "twin" if flag == "auto" else bool(flag)

    @classmethod
    def from_config(cls, cfg: dict) -> "ValidationSetup":
        """Parse the tables of a whole configuration; :class:`ConfigError` names a bad key."""
        from ..excite.options import ExciteOptions
        from ..robot.params import TwinParams
        from ..specs import Specs
        from ..synth.options import SynthOptions

        return cls(options=ValidateOptions.from_config(cfg), specs=Specs.from_config(cfg),
                   twin=TwinParams.from_config(cfg), excite=ExciteOptions.from_config(cfg),
                   delay_samples=SynthOptions.from_config(cfg).delay_samples,
                   seed=int(cfg.get("seed", 0)),
                   configured=frozenset(f"{t}.{k}" for t in ("specs", "validate")
                                        for k in cfg.get(t, {})))
