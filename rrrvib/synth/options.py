"""The ``[synth]`` table: the mixed-sensitivity weights and the H-infinity options."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..errors import ConfigError
from ..options import AUTO, Options, auto_option, option
from .hinf import SOLVERS

#: bounds of the weights' levels [dB] and corner frequencies [Hz]
DB_MAX = 200.0
FREQ_MAX_HZ = 1e6


@dataclass(frozen=True)
class SynthOptions(Options):
    """Options of the synth stage (``[synth]``); see docs/tuning.md and docs/synthesis.md.

    Loop ``L = P C F``, ``u = -C F y``; weights ``W_p`` on ``S``, ``W_u`` on ``K S``,
    ``W_t = wt_scale W_m`` on ``T``. The first mode is found near ``[specs] mode_hz``.
    Keys set to ``"auto"`` (the default of :data:`~rrrvib.synth.auto.AUTO_KEYS` and ``axes``)
    follow from the identified plant (:func:`rrrvib.synth.auto.resolve_defaults`): the twin's
    design values for the twin's data, values scaled with the mode and the plant's gain for
    imported data.
    """

    TABLE: ClassVar[str] = "synth"
    MOVED: ClassVar[dict] = {"s_peak_db": "[synth] wp_s_peak_db",
                             "s_max_db": "[synth] wp_s_max_db",
                             "mode_freq_hz": "[specs] mode_hz",
                             "spec_pm_deg": "[specs] pm_min_deg",
                             "spec_s_mode_db": "[specs] s_at_mode_max_db",
                             "spec_s_max_db": "[specs] s_max_db"}

    #: the loops to compensate, one compensator each, by the identification's loop names
    #: ("auto": "y" for the twin's data, every loop of imported data)
    axes: tuple | str = auto_option(kind="strs", unique=True)
    #: "lmi" (LMIs, Scherer-Gahinet-Chilali) or "riccati" (slycot)
    solver: str = option("lmi", choices=SOLVERS)
    #: SDP solver of the LMIs: "ipm" (rrrvib.synth.sdp), "clarabel" (cvxpy + Clarabel),
    #: "auto": ipm, Clarabel on failure
    lmi_engine: str = option("auto", choices=("auto", "ipm", "clarabel"))
    #: delivered gamma = (1 + backoff) * optimal gamma
    backoff: float = option(0.02, lo=0.0, hi=1.0)
    #: "discrete": ZOH plant, w-plane synthesis; "continuous"
    method: str = option("discrete", choices=("discrete", "continuous"))
    #: computational delay of the real-time loop [samples]
    delay_samples: int = option(0, lo=0, hi=100)
    #: W_p: bound on |S| at the first mode (gamma = 1) [dB]
    wp_s_peak_db: float = option(-20.0, lo=-DB_MAX, hi=DB_MAX)
    #: W_p: bound on |S| away from the mode [dB]
    wp_s_max_db: float = option(5.5, lo=-DB_MAX, hi=DB_MAX)
    #: W_p: relative half-width of the attenuation band
    wp_rel_width: float = option(0.02, lo=0.0, lo_open=True, hi=1.0)
    #: W_p centre: "nominal" model's first mode, or "set": the middle of the first modes of
    #: all configurations' fits
    wp_center: str = option("nominal", choices=("nominal", "set"))
    #: W_u in the active band [dB re (m/s^2)/N] (the twin's: -5)
    wu_band_db: float | str = auto_option(kind="float", lo=-DB_MAX, hi=DB_MAX)
    #: W_u back to band level above this [Hz] (the twin's: 20)
    wu_low_hz: float | str = auto_option(kind="float", lo=0.0, lo_open=True, hi=FREQ_MAX_HZ)
    #: W_u at DC [dB] (the twin's: 40)
    wu_low_db: float | str = auto_option(kind="float", lo=-DB_MAX, hi=DB_MAX)
    wu_order_low: int = option(3, lo=0, hi=10)
    #: W_u rises above this [Hz] (the twin's: 45)
    wu_high_hz: float | str = auto_option(kind="float", lo=0.0, lo_open=True, hi=FREQ_MAX_HZ)
    #: W_u at infinity [dB] (the twin's: 30)
    wu_high_db: float | str = auto_option(kind="float", lo=-DB_MAX, hi=DB_MAX)
    wu_order_high: int = option(2, lo=0, hi=10)
    #: W_u's shape: "band" (low at wu_low_hz .. wu_high_hz, rising to wu_low_db below and
    #: wu_high_db above) or "notch" (wu_band_db at the mode, wu_high_db elsewhere, half-width
    #: wu_notch_rel); "auto": "band" for the twin's data, "notch" for imported data
    wu_shape: str = auto_option(kind="str", choices=("band", "notch"))
    #: relative half-width of the "notch" W_u ("auto": a third of the relative distance from
    #: the mode to the nearest other resonance of the nominal model, within 0.005 .. 0.3)
    wu_notch_rel: float | str = auto_option(kind="float", lo=0.0, lo_open=True, hi=1.0)
    #: W_t = wt_scale * W_m in synthesis
    wt_scale: float = option(1.0, lo=0.0, hi=1e6)
    #: W_t: real zero/pole pairs of an upper bound of |W_m| (0: W_m as identified)
    wt_order: int = option(2, lo=0, hi=20)
    #: weight of the force disturbance at the plant input [N] (the twin's: 0.15)
    force_gain: float | str = auto_option(kind="float", lo=0.0, hi=1e12)
    #: weight of a sensor-noise input on the measurement (0: none)
    noise_gain: float = option(0.0, lo=0.0, hi=1e6)
    #: accept a design whose loop fails a [specs] limit on a measured FRF (the verdict says so)
    accept_failed_specs: bool = option(False)
    #: if > 0: the robust-stability check is also reported outside f1 (1 +- this)
    rs_exclude_rel: float = option(0.0, lo=0.0, hi=1.0, hi_open=True)
    #: 0: full order; else balanced truncation of C to this order
    reduce_order: int = option(0, lo=0, hi=1000)
    perturb_freq_scale: tuple = option((0.97, 1.03), lo=0.0, lo_open=True, hi=100.0,
                                       any_length=True)
    perturb_zeta_scale: tuple = option((0.5, 2.0), lo=0.0, lo_open=True, hi=100.0,
                                       any_length=True)
    perturb_gain_scale: tuple = option((0.8, 1.2), lo=0.0, lo_open=True, hi=100.0,
                                       any_length=True)

    def check(self) -> None:
        if not self.wp_s_peak_db < self.wp_s_max_db:
            raise ConfigError(f"[synth] wp_s_peak_db = {self.wp_s_peak_db:g} must be below "
                              f"wp_s_max_db = {self.wp_s_max_db:g} (W_p peaks at the mode)")
