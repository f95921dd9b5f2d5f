"""Loop margins and the sensitivity, for parametric loops and for measured frequency points.

The loop is ``L = P C F`` (Kostic, de Jager and Steinbuch, section 4), negative feedback,
``S = 1 / (1 + L)``. With the implemented compensator ``K_impl = -C F`` (``u = K_impl y``),
``L = -P K_impl`` (:func:`rrrvib.analysis.loop.loop_points`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import control as ct
from scipy.optimize import brentq, minimize_scalar

from .freqresp import freqresp_evaluator
from .grid import frequency_grid_hz

__all__ = ["LoopMargins", "loop_margins", "sensitivity_at_db", "attenuation_band_hz"]


@dataclass(frozen=True)
class LoopMargins:
    """Margins of a SISO loop ``L`` (negative feedback).

    Attributes
    ----------
    pm_deg, pm_freq_hz : float
        Phase margin [deg] (the crossover with the smallest ``|PM|``, ``PM = angle(L) + 180``
        wrapped to ``[-180, 180)``) and its gain-crossover frequency [Hz]; ``inf``/``nan`` when
        ``|L|`` never crosses 1.
    gm_db, gm_freq_hz : float
        Gain margin [dB] at the phase crossover (``L`` real negative) whose ``|log GM|`` is
        smallest, and its frequency [Hz]; ``inf``/``nan`` when ``L`` never crosses the negative
        real axis.
    modulus_margin, modulus_freq_hz : float
        ``min |1 + L|`` and where it occurs.
    s_max_db, s_max_freq_hz : float
        ``max |S| = -20 log10(modulus margin)`` [dB] and where it occurs [Hz].
    s_at_db, s_at_freq_hz : float
        ``|S|`` [dB] at the requested frequency (``nan`` if none was requested).
    crossover_freqs_hz, phase_margins_deg, phase_crossover_freqs_hz, gain_margins_db : ndarray
        Every crossing found, sorted by frequency.
    """

    pm_deg: float
    pm_freq_hz: float
    gm_db: float
    gm_freq_hz: float
    modulus_margin: float
    modulus_freq_hz: float
    s_max_db: float
    s_max_freq_hz: float
    s_at_db: float
    s_at_freq_hz: float
    crossover_freqs_hz: np.ndarray = field(repr=False)
    phase_margins_deg: np.ndarray = field(repr=False)
    phase_crossover_freqs_hz: np.ndarray = field(repr=False)
    gain_margins_db: np.ndarray = field(repr=False)

    def as_dict(self) -> dict:
        """Scalar figures as a plain ``dict`` (for reports and HDF5 attributes)."""
        keys = ("pm_deg", "pm_freq_hz", "gm_db", "gm_freq_hz", "modulus_margin",
                "modulus_freq_hz", "s_max_db", "s_max_freq_hz", "s_at_db", "s_at_freq_hz")
        return {k: float(getattr(self, k)) for k in keys}


def _logabs(x):
    """``log |x|`` with ``|x| = 0`` read as the smallest positive float (a loop that is exactly 0,
    e.g. at DC through a band-pass, stays comparable with its neighbours)."""
    return np.log(np.maximum(np.abs(x), 1e-300))


def _sign_changes(x):
    return np.nonzero(np.signbit(x[:-1]) != np.signbit(x[1:]))[0]


def _at_fraction(f, i, t) -> float:
    """The frequency a fraction ``t`` of the way from ``f[i]`` to ``f[i + 1]`` (inverse of
    :func:`_fraction`)."""
    if f[i] == 0:
        return float(t * f[i + 1])
    return float(np.exp(np.log(f[i]) + t * (np.log(f[i + 1]) - np.log(f[i]))))


def _fraction(f, i, fr) -> float:
    """Position of ``fr`` between ``f[i]`` and ``f[i + 1]``, in ``log f`` (in ``f`` from 0)."""
    if f[i] == 0:
        return float(fr / f[i + 1])
    return float((np.log(fr) - np.log(f[i])) / (np.log(f[i + 1]) - np.log(f[i])))


def sensitivity_at_db(freq_hz, L_points, f0_hz: float, reliable=None) -> float:
    """``20 log10 |S(f0)|`` from frequency points of ``L``: ``L`` interpolated linearly in
    ``log f`` between the two points around ``f0`` (``nan`` outside the points, or when either
    of them is not ``reliable``)."""
    f = np.asarray(freq_hz, float)
    h = np.asarray(L_points, complex).reshape(-1)
    k = int(np.searchsorted(f, f0_hz))
    if f0_hz == f[0]:
        k = 1
    if k == 0 or k >= f.size:
        return np.nan
    if reliable is not None and not (reliable[k - 1] and reliable[k]):
        return np.nan
    t = _fraction(f, k - 1, f0_hz)
    ls = (1.0 - t) * h[k - 1] + t * h[k]
    return float(-20.0 * np.log10(abs(1.0 + ls)))


def attenuation_band_hz(freq_hz, L_points, f0_hz: float, level_db: float = -6.0):
    """The band around ``f0_hz`` where the loop attenuates: ``20 log10 |S| <= level_db``.

    Parameters
    ----------
    freq_hz : array_like (n,)
        Increasing frequencies of the points [Hz].
    L_points : array_like (n,) of complex
        The loop ``L`` on them (``S = 1 / (1 + L)``).
    f0_hz : float
        A frequency inside the band (the mode).
    level_db : float
        The band's edge ``20 log10 |S|`` [dB].

    Returns
    -------
    (low_hz, high_hz) or None
        The contiguous run of points around the point nearest ``f0_hz`` with
        ``|S| <= level_db``, its edges interpolated linearly (in dB over ``f``) between the
        last point inside and the first outside; ``None`` when ``|S|`` exceeds ``level_db`` at
        the point nearest ``f0_hz``.
    """
    f = np.asarray(freq_hz, float)
    s_db = -20.0 * np.log10(np.abs(1.0 + np.asarray(L_points, complex).reshape(-1)))
    k = int(np.argmin(np.abs(f - f0_hz)))
    inside = s_db <= level_db
    if not inside[k]:
        return None
    lo, hi = k, k
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    while hi < f.size - 1 and inside[hi + 1]:
        hi += 1

    def edge(i_in, i_out):
        if i_out < 0 or i_out >= f.size:
            return float(f[i_in])
        t = (level_db - s_db[i_in]) / (s_db[i_out] - s_db[i_in])
        return float(f[i_in] + t * (f[i_out] - f[i_in]))

    return edge(lo, lo - 1), edge(hi, hi + 1)


def loop_margins(L, freq_hz=None, *, s_at_hz: float | None = None, f_min_hz: float = 0.1,
                 f_max_hz: float | None = None, n_grid: int = 4000,
                 reliable=None) -> LoopMargins:
    """Phase, gain and modulus margins of a loop, and sensitivity figures.

    Parameters
    ----------
    L : control LTI, control.FrequencyResponseData or array_like of complex
        The loop. A parametric SISO system (continuous, or discrete up to Nyquist) is gridded
        on ``n_grid`` log-spaced points between ``f_min_hz`` and ``f_max_hz`` and every
        crossing is refined on the exact response. An FRD or an array of complex points (with
        ``freq_hz``) is used as given: crossings are interpolated linearly in ``log f`` and the
        extremes are the extreme points.
    freq_hz : array_like, optional
        Frequencies [Hz] of the points when ``L`` is an array.
    s_at_hz : float, optional
        Frequency [Hz] at which ``|S|`` is reported (e.g. the first mode).
    reliable : array_like of bool, optional
        Points that may be judged (e.g. coherent lines of a measured FRF inside the judged
        band): a crossing counts only when both points around it are reliable, the modulus
        margin and ``max |S|`` are taken over reliable points, and ``|S(s_at_hz)|`` needs both
        neighbours reliable. The phase (gain) margin is ``nan`` when ``|L|`` crosses 1 (``L``
        crosses the negative real axis) only between unreliable points (not judged), ``inf``
        when it never does. Only for frequency points (a parametric loop has no unreliable
        frequencies). Default: every point.

    Returns
    -------
    LoopMargins

    Notes
    -----
    Same definitions as ``control.stability_margins`` (smallest ``|PM|``; ``GM`` closest to
    0 dB); the modulus margin ``min |1 + L| = 1 / max |S|`` bounds both (Skogestad and
    Postlethwaite, *Multivariable Feedback Control*, 2005, sec. 2.4.3).
    """
    evaluate = None
    if isinstance(L, ct.FrequencyResponseData):
        f = np.asarray(L.omega, float) / (2 * np.pi)
        h = np.asarray(L.frdata, complex).reshape(-1)
    elif isinstance(L, ct.LTI):
        if L.ninputs != 1 or L.noutputs != 1:
            raise ValueError("loop_margins: the loop must be SISO")
        evaluate = freqresp_evaluator(L)
        f = (np.asarray(freq_hz, float) if freq_hz is not None
             else frequency_grid_hz(L, f_min_hz, f_max_hz, n_grid))
        h = evaluate(f)
    else:
        if freq_hz is None:
            raise ValueError("loop_margins: freq_hz is required with frequency points")
        f = np.asarray(freq_hz, float)
        h = np.asarray(L, complex).reshape(-1)
        if h.shape != f.shape:
            raise ValueError("loop_margins: L and freq_hz must have the same length")
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise ValueError("loop_margins: need at least two increasing frequencies")
    if reliable is not None and evaluate is not None:
        raise ValueError("loop_margins: reliable applies to frequency points, not to a model")
    ok = np.ones(f.shape, bool) if reliable is None else np.asarray(reliable, bool)
    if ok.shape != f.shape:
        raise ValueError("loop_margins: reliable must have one entry per frequency")
    pair_ok = ok[:-1] & ok[1:]
    if f[0] < 0:
        raise ValueError("loop_margins: frequencies must be non-negative")
    with np.errstate(divide="ignore"):
        lf = np.log(f)          # points are interpolated in log f (linearly from f = 0)

    def refine(fun, i):
        """Root of ``fun`` (real function of f) between grid points i and i+1."""
        if evaluate is not None and f[i] > 0:
            g = lambda x: fun(evaluate(np.exp(x)))
            try:
                return float(np.exp(brentq(g, lf[i], lf[i + 1], xtol=1e-12)))
            except ValueError:
                pass
        a, b = fun(h[i]), fun(h[i + 1])
        return _at_fraction(f, i, a / (a - b) if a != b else 0.5)

    def value_at(fr, i):
        if evaluate is not None:
            return complex(evaluate(fr))
        t = _fraction(f, i, fr)
        mag = np.exp((1 - t) * _logabs(h[i]) + t * _logabs(h[i + 1]))
        dph = np.angle(h[i + 1] * np.conj(h[i]))
        return complex(mag * np.exp(1j * (np.angle(h[i]) + t * dph)))

    # gain crossovers: log|L| = 0
    logmag = _logabs(h)
    wc, pms = [], []
    gain_x = _sign_changes(logmag)
    for i in gain_x[pair_ok[gain_x]]:
        fc = refine(_logabs, i)
        wc.append(fc)
        pms.append(np.remainder(np.angle(value_at(fc, i), deg=True), 360.0) - 180.0)
    # phase crossovers: Im L = 0 with Re L < 0
    w180, gms = [], []
    phase_unjudged = False
    for i in _sign_changes(h.imag):
        if h[i].real >= 0 and h[i + 1].real >= 0:
            continue
        if not pair_ok[i]:
            phase_unjudged = True
            continue
        fp = refine(lambda x: np.imag(x), i)
        val = value_at(fp, i)
        if val.real < 0:
            w180.append(fp)
            gms.append(-20.0 * np.log10(abs(val)))
    wc, pms, w180, gms = map(np.asarray, (wc, pms, w180, gms))

    # modulus margin
    dist = np.where(ok, np.abs(1.0 + h), np.inf)
    k = int(np.argmin(dist))
    fm, mm = (f[k], dist[k]) if ok[k] else (np.nan, np.nan)
    if evaluate is not None and ok[k] and f[k] > 0:
        lo, hi = lf[max(k - 1, 0)], lf[min(k + 1, f.size - 1)]
        lo = lo if np.isfinite(lo) else lf[k]
        res = minimize_scalar(lambda x: abs(1.0 + complex(evaluate(np.exp(x)))),
                              bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if res.fun < mm:
            fm, mm = float(np.exp(res.x)), float(res.fun)
    if pms.size:
        j = int(np.argmin(np.abs(pms)))
        pm, fpm = float(pms[j]), float(wc[j])
    else:
        pm, fpm = (np.nan if np.any(~pair_ok[gain_x]) else np.inf), np.nan
    if gms.size:
        j = int(np.argmin(np.abs(gms)))
        gm, fgm = float(gms[j]), float(w180[j])
    else:
        gm, fgm = (np.nan if phase_unjudged else np.inf), np.nan
    if s_at_hz is not None:
        if evaluate is not None:
            s_at = float(-20.0 * np.log10(abs(1.0 + complex(evaluate(s_at_hz)))))
        else:
            s_at = sensitivity_at_db(f, h, s_at_hz, ok)
    else:
        s_at, s_at_hz = np.nan, np.nan
    return LoopMargins(pm_deg=pm, pm_freq_hz=fpm, gm_db=gm, gm_freq_hz=fgm,
                       modulus_margin=float(mm), modulus_freq_hz=float(fm),
                       s_max_db=float(-20.0 * np.log10(mm)), s_max_freq_hz=float(fm),
                       s_at_db=s_at, s_at_freq_hz=float(s_at_hz),
                       crossover_freqs_hz=wc, phase_margins_deg=pms,
                       phase_crossover_freqs_hz=w180, gain_margins_db=gms)
