"""The frequency bands of an identification that follow from the data (``"auto"`` keys).

For imported data (:data:`~rrrvib.ident.options.IMPORT_DEFAULTS`):

- ``f_max_hz = "auto"``: :data:`~rrrvib.nyquist_fractions.EXCITE_TOP` of the sampling rate
  (0.45 fs, below the anti-aliasing roll-off); ``fit_f_max_hz = "auto"``: ``f_max_hz``;
- ``bandpass_band_hz = "auto"``: the twin's band-pass carried over to the measured structure.
  The twin's band (10-60 Hz) spans ``BAND_REL`` = (10/28, 60/28) times its 28 Hz mode; the
  automatic band spans the same ratios of the dominant resonance
  (:func:`rrrvib.analysis.modes.dominant_mode`) of each loop's nominal model in the fit band
  (from the lowest loop's mode to the highest), its top held below 0.45 fs.
- ``bandpass_transition_hz``: yulewalk spreads a vertical step over ``npt / 25`` grid points,
  which must fit between 0 and the band's lower edge (``f_lo >= fs / 100``, about) and above
  its upper edge; where they do not, linear transitions of ``f_lo / 2`` replace the steps.
"""

from __future__ import annotations

from dataclasses import replace

from ..analysis.modes import dominant_mode
from ..nyquist_fractions import EXCITE_TOP
from ..options import AUTO
from .errors import IdentificationError

__all__ = ["BAND_REL", "resolve_frequency_bands", "auto_bandpass_band"]

#: the twin's band-pass edges relative to its 28 Hz mode
BAND_REL = (10.0 / 28.0, 60.0 / 28.0)


def resolve_frequency_bands(opts, fs_hz: float):
    """``opts`` with ``f_max_hz`` and ``fit_f_max_hz`` given a value where they are ``"auto"``."""
    f_max = EXCITE_TOP * fs_hz if opts.f_max_hz == AUTO else opts.f_max_hz
    fit_max = f_max if opts.fit_f_max_hz == AUTO else opts.fit_f_max_hz
    if (f_max, fit_max) == (opts.f_max_hz, opts.fit_f_max_hz):
        return opts
    if not opts.fit_f_min_hz < fit_max <= f_max:
        raise IdentificationError(
            f"[identify] fit_f_min_hz = {opts.fit_f_min_hz:g} Hz must lie below fit_f_max_hz = "
            f"{fit_max:g} Hz (\"auto\": {EXCITE_TOP:g} of fs = {fs_hz:g} Hz)")
    return replace(opts, f_max_hz=f_max, fit_f_max_hz=fit_max)


def auto_bandpass_band(models, opts, fs_hz: float) -> tuple[tuple, float]:
    """The band-pass band and transition for ``bandpass_band_hz = "auto"``.

    Parameters
    ----------
    models : dict
        loop -> nominal model (continuous SISO).
    opts : IdentifyOptions
        With resolved ``fit_f_min_hz``, ``fit_f_max_hz``.
    fs_hz : float

    Returns
    -------
    band_hz : (float, float)
    transition_hz : float
        ``opts.bandpass_transition_hz``, or ``f_lo / 2`` where vertical steps do not fit.
    """
    modes = []
    for loop, G in models.items():
        try:
            modes.append(dominant_mode(G, (opts.fit_f_min_hz, opts.fit_f_max_hz)))
        except ValueError:
            raise IdentificationError(
                f"loop {loop}: no lightly damped resonance between {opts.fit_f_min_hz:g} and "
                f"{opts.fit_f_max_hz:g} Hz to centre [identify] bandpass_band_hz = \"auto\" on; "
                "give the band") from None
    top = EXCITE_TOP * fs_hz
    lo, hi = BAND_REL[0] * min(modes), min(BAND_REL[1] * max(modes), top)
    if not lo < hi:
        raise IdentificationError(
            f"[identify] bandpass_band_hz = \"auto\": the mode at {min(modes):g} Hz leaves no "
            f"band below {top:g} Hz ({EXCITE_TOP:g} fs); give the band")
    t = opts.bandpass_transition_hz
    nyq = fs_hz / 2
    step = nyq / 50.0  # half of yulewalk's npt / 25 spread, as a frequency
    if t == 0 and (lo < 1.05 * step or hi > nyq - 1.05 * step):
        t = min(lo / 2, (nyq - hi) / 2)
    return (float(lo), float(hi)), float(t)
