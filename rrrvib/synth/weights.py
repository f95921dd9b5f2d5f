"""Mixed-sensitivity weights: performance on S, control effort / roll-off on K S, robustness on T.

All weights are continuous, stable, minimum-phase and biproper ``control.TransferFunction``
objects; the design discretises them. A weight is the inverse of the bound it imposes: with
``||W S||_inf <= gamma``, ``|S(j omega)| <= gamma / |W(j omega)|``.
"""

from __future__ import annotations

import numpy as np
import control as ct

from ..ident.uncertainty import bounding_weight

__all__ = ["performance_weight", "control_weight", "notch_control_weight", "robustness_weight",
           "db"]


def db(x) -> np.ndarray:
    """``20 log10 |x|``."""
    return 20.0 * np.log10(np.abs(x))


def _undb(x_db: float) -> float:
    return 10.0 ** (x_db / 20.0)


def performance_weight(peak_freq_hz: float, s_peak_db: float, s_max_db: float,
                       rel_width: float) -> ct.TransferFunction:
    """Performance weight ``W_p`` on the sensitivity, peaked at the first mode.

    Parameters
    ----------
    peak_freq_hz : float
        Frequency of the attenuation target [Hz] (the first flexible mode).
    s_peak_db : float
        Bound on ``|S|`` at ``peak_freq_hz`` for ``gamma = 1`` [dB], e.g. ``-20``.
    s_max_db : float
        Bound on ``|S|`` far from the peak for ``gamma = 1`` [dB], e.g. ``6``.
    rel_width : float
        Relative half-width of the attenuation band (the damping ratio of the weight's poles):
        ``|W_p|`` stays within 3 dB of its peak over about ``f (1 +- rel_width)``.

    Returns
    -------
    control.TransferFunction
        ``W_p(s) = k (s^2 + 2 zeta_n w s + w^2) / (s^2 + 2 zeta_d w s + w^2)`` with
        ``k = 10^(-s_max_db/20)``, ``zeta_d = rel_width`` and
        ``zeta_n / zeta_d = 10^((s_max_db - s_peak_db)/20)``, so ``|W_p(j w)| = 1/|S|_peak``.

    Notes
    -----
    A second-order peaking weight expresses "attenuate the 28 Hz vibration" of Kostic, de Jager
    and Steinbuch (section 4, Fig. 11) without demanding attenuation elsewhere, where the
    waterbed effect forces ``|S| > 1``.
    """
    if s_peak_db >= s_max_db:
        raise ValueError("performance_weight: s_peak_db must be below s_max_db")
    if rel_width <= 0:
        raise ValueError("performance_weight: rel_width must be positive")
    w = 2.0 * np.pi * peak_freq_hz
    k = _undb(-s_max_db)
    zd = rel_width
    zn = zd * _undb(s_max_db - s_peak_db)
    return ct.tf([k, 2 * zn * w * k, w * w * k], [1.0, 2 * zd * w, w * w])


def _lag(f_corner_hz: float, ratio: float, order: int) -> ct.TransferFunction:
    """``order`` lag sections: gain ``ratio`` at DC, about 1 above ``f_corner_hz``."""
    r = ratio ** (1.0 / order)
    w_hi = 2.0 * np.pi * f_corner_hz  # frequency from which the weight is ~1
    w_lo = w_hi / r
    one = ct.tf([1.0, w_hi], [1.0, w_lo])
    out = ct.tf([1.0], [1.0])
    for _ in range(order):
        out = out * one
    return out


def _lead(f_corner_hz: float, ratio: float, order: int) -> ct.TransferFunction:
    """``order`` lead sections: about 1 below ``f_corner_hz``, gain ``ratio`` at infinity."""
    r = ratio ** (1.0 / order)
    w_lo = 2.0 * np.pi * f_corner_hz  # frequency up to which the weight is ~1
    w_hi = w_lo * r
    one = ct.tf([1.0 / w_lo, 1.0], [1.0 / w_hi, 1.0])
    out = ct.tf([1.0], [1.0])
    for _ in range(order):
        out = out * one
    return out


def control_weight(band_db: float, low_hz: float, low_db: float, high_hz: float, high_db: float,
                   *, order_low: int = 2, order_high: int = 1) -> ct.TransferFunction:
    """Control weight ``W_u`` on ``K S`` (force per unit acceleration disturbance).

    Parameters
    ----------
    band_db : float
        ``|W_u|`` in the active band [dB]; the bound on ``|K S|`` there is ``-band_db``
        [dB re 1 N/(m/s^2)].
    low_hz : float
        ``|W_u|`` is back to ``band_db`` above this frequency [Hz].
    low_db : float
        ``|W_u|`` at DC [dB] (keeps the compensator out of the band of the reference motions).
    high_hz : float
        ``|W_u|`` starts to rise above this frequency [Hz] (roll-off before the second mode).
    high_db : float
        ``|W_u|`` at infinite frequency [dB].
    order_low, order_high : int
        Number of first-order sections of the low-frequency lag and the high-frequency lead.

    Returns
    -------
    control.TransferFunction
        ``W_u(s) = k prod((s + w_b)/(s + w_b/r_l)) prod((s/w_h + 1)/(s/(w_h r_h) + 1))``,
        ``k = 10^(band_db/20)``, stable, minimum phase and biproper (``D12`` full rank).
    """
    k = _undb(band_db)
    w = ct.tf([k], [1.0])
    if order_low > 0 and low_db > band_db:
        w = w * _lag(low_hz, _undb(low_db - band_db), order_low)
    if order_high > 0 and high_db > band_db:
        w = w * _lead(high_hz, _undb(high_db - band_db), order_high)
    return ct.tf(w)


def notch_control_weight(center_hz: float, band_db: float, out_db: float,
                         rel_width: float) -> ct.TransferFunction:
    """Control weight ``W_u`` on ``K S`` that lets the compensator act only near one mode.

    Parameters
    ----------
    center_hz : float
        The mode to attenuate [Hz].
    band_db : float
        ``|W_u|`` at ``center_hz`` [dB] (the bound on ``|K S|`` there is ``-band_db``).
    out_db : float
        ``|W_u|`` far from ``center_hz`` [dB], at DC and at infinity.
    rel_width : float
        Relative half-width of the notch (the damping ratio of the weight's poles):
        ``|W_u|`` is within 3 dB of ``out_db`` about ``rel_width`` away from ``center_hz``.

    Returns
    -------
    control.TransferFunction
        ``W_u(s) = k (s^2 + 2 zeta_n w s + w^2) / (s^2 + 2 zeta_d w s + w^2)``, ``k =
        10^(out_db/20)``, ``zeta_d = rel_width``, ``zeta_n = zeta_d 10^((band_db -
        out_db)/20)``: stable, minimum phase, biproper, two states.

    Notes
    -----
    A structure with other lightly damped modes near the one to attenuate gives them loop gain
    through any compensator that is active over a band (:func:`control_weight`); with this
    weight the controller's activity is confined to the mode, the notch narrower than the gap
    to the nearest other mode (:func:`rrrvib.synth.auto.resolve_defaults`).
    """
    if not band_db < out_db:
        raise ValueError("notch_control_weight: band_db must be below out_db")
    if rel_width <= 0:
        raise ValueError("notch_control_weight: rel_width must be positive")
    w = 2.0 * np.pi * center_hz
    k = _undb(out_db)
    zd = float(rel_width)
    zn = zd * _undb(band_db - out_db)
    return ct.tf([k, 2 * zn * w * k, w * w * k], [1.0, 2 * zd * w, w * w])


def robustness_weight(W_m, scale: float = 1.0, order: int = 0,
                      band_hz: tuple[float, float] = (1.0, 490.0),
                      tustin: tuple[float, float] | None = None) -> ct.TransferFunction:
    """Weight ``W_t`` on the complementary sensitivity from the multiplicative bound ``W_m``.

    ``||W_m T||_inf < 1`` is the robust-stability condition for ``G = G_nom (1 + Delta W_m)``,
    ``||Delta||_inf <= 1``; ``scale`` (default 1) relaxes or tightens the weight used in
    synthesis. With ``order > 0`` the weight is a low-order upper bound of ``|W_m|`` over
    ``band_hz`` (``order`` real zero/pole pairs, fitted like the identified bound by
    :func:`rrrvib.ident.uncertainty.bounding_weight`, or ``W_m`` itself if it has at most
    ``order`` states; then raised by the largest shortfall on a four times denser grid, every
    the largest local maxima refined): every state of ``W_t`` is a state of the
    generalized plant and of the full-order compensator. ``tustin = (alpha, dt)``: the weight
    will be discretised by ``s = alpha (z - 1) / (z + 1)``; it is then fitted where each
    frequency of ``band_hz`` lands, so that the discrete weight bounds ``|W_m|`` on the discrete
    loop's frequencies.
    """
    W_m = ct.tf(W_m)
    if isinstance(order, bool) or int(order) != order or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    if order:
        W_m = _upper_bound(W_m, int(order), band_hz, tustin)
    return ct.tf(scale * W_m)


def _upper_bound(W_m, order: int, band_hz, tustin):
    """``order``-pair weight (``W_m`` itself if it has no more states) whose magnitude at the
    Tustin-warped frequencies bounds ``|W_m|`` over ``band_hz``; see :func:`robustness_weight`."""
    lo, hi = band_hz
    if tustin is not None and not hi < 0.5 / tustin[1]:
        raise ValueError(f"band_hz must end below the Nyquist frequency {0.5 / tustin[1]:g} Hz")
    poles = W_m.poles()
    if np.any(np.real(poles) >= 0):
        raise ValueError("W_m must be stable (every pole in the open left half-plane)")
    corners = np.abs(np.concatenate([poles, W_m.zeros()])) / (2 * np.pi)
    corners = corners[(corners > lo) & (corners < hi)]

    def warped(f):
        if tustin is None:
            return f
        alpha, dt = tustin
        return alpha * np.tan(np.pi * f * dt) / (2 * np.pi)

    def grid(n):
        return np.unique(np.concatenate([np.geomspace(lo, hi, n), corners]))

    W = W_m      # small enough already: only the frequency warping is made up for
    if order < ct.ss(W_m).nstates:
        f = grid(2000)
        W = bounding_weight(warped(f), np.abs(W_m(2j * np.pi * f)), order=order, n_peaks=0)

    num_m, den_m = (np.asarray(x[0][0], float) for x in (W_m.num, W_m.den))
    Wt = ct.tf(W)
    num_w, den_w = (np.asarray(x[0][0], float) for x in (Wt.num, Wt.den))

    def shortfall(f):
        """``|W_m(j w)| / |W(j w')|`` at ``f`` (``w'`` warped), by ``numpy.polyval``."""
        f = np.asarray(f, float)
        s_m, s_w = 2j * np.pi * f, 2j * np.pi * warped(f)
        return (np.abs(np.polyval(num_m, s_m) / np.polyval(den_m, s_m))
                / np.abs(np.polyval(num_w, s_w) / np.polyval(den_w, s_w)))

    # local maxima of the shortfall on a denser grid; the few that may hold the global
    # maximum are refined between their neighbours (two points on either side: a corner
    # may sit next to a grid point)
    f4 = grid(8000)
    r = shortfall(f4)
    worst = float(np.max(r))
    peaks = np.flatnonzero((r >= np.roll(r, 1)) & (r >= np.roll(r, -1)))
    for k in _candidates(peaks, r):
        a, b = f4[max(k - 2, 0)], f4[min(k + 2, f4.size - 1)]
        worst = max(worst, _refine_max(shortfall, a, b))
    return W * max(1.0, worst)


#: local maxima refined by :func:`_upper_bound`: at least the largest ones on the grid
REFINE_MAX_COUNT = 8


def _candidates(peaks, r):
    """Indices of the local maxima ``peaks`` of ``r`` worth refining: the
    :data:`REFINE_MAX_COUNT` largest, and every other one whose value plus its rise over the
    lowest of its two neighbours on either side (what refining between them can add on a grid
    that resolves the curve) exceeds ``max(r)``."""
    order = peaks[np.argsort(r[peaks])[::-1]]
    n = r.size
    low = np.min([r[np.clip(order + d, 0, n - 1)] for d in (-2, -1, 1, 2)], axis=0)
    reach = r[order] + (r[order] - low)
    rest = order[REFINE_MAX_COUNT:]
    return np.concatenate([order[:REFINE_MAX_COUNT],
                           rest[reach[REFINE_MAX_COUNT:] > np.max(r)]])


def _refine_max(fun, a: float, b: float, n: int = 33, rounds: int = 12) -> float:
    """Maximum of the vectorised ``fun`` on ``[a, b]``: ``n`` points, then ``rounds`` times
    the two intervals around the best point sampled again (the bracket shrinks ``(n - 1) / 2``
    times per round, to about ``1e-10 b`` after 12 rounds of 33 points)."""
    best = -np.inf
    for _ in range(rounds):
        x = np.linspace(a, b, n)
        y = fun(x)
        k = int(np.argmax(y))
        best = max(best, float(y[k]))
        a, b = x[max(k - 1, 0)], x[min(k + 1, n - 1)]
        if b - a <= 1e-10 * b:
            break
    return best
