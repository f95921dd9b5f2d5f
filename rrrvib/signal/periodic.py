"""FRFs from periodic excitation: whole periods, excited lines, period-to-period noise.

- :func:`detect_period` -- the period of a record [samples], from its own repetition.
- :func:`excited_lines` -- the DFT lines a periodic input excites, and whether only odd ones.
- :func:`frf_periodic` -- the FRF on the excited lines, averaged over periods, with its
  variance; one or several inputs (several experiments, e.g. Hadamard sign patterns, or one
  record whose inputs excite interleaved "zippered" lines).
"""

from __future__ import annotations

import numpy as np

__all__ = ["detect_period", "excited_lines", "frf_periodic"]


def _channels(x, name: str) -> np.ndarray:
    """``x`` as ``(n_exp, n, p)`` floats."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[None, :, None]
    elif x.ndim == 2:
        x = x[None]
    elif x.ndim != 3:
        raise ValueError(f"{name} must have shape (n,), (n, p) or (n_exp, n, p), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains non-finite values")
    return x


def detect_period(u, *, rtol: float = 1e-2, min_period: int = 8) -> int:
    """Period of a periodic record, in samples.

    Parameters
    ----------
    u : array_like, shape (n,), (n, p) or (n_exp, n, p)
        The excitation (all channels and experiments share the period).
    rtol : float
        Largest normalised repetition error ``rho(N)`` accepted (see Notes); 1e-2 accepts a
        measured input with about 7 % rms noise.
    min_period : int
        Shortest period considered [samples].

    Returns
    -------
    int
        The smallest ``N`` (``min_period <= N <= n / 2``) that is a local minimum of
        ``rho(N) <= rtol``.

    Raises
    ------
    ValueError
        When no shift repeats the record (random excitation, or fewer than two periods); the
        message gives the best ``rho`` found.

    Notes
    -----
    ``rho(N) = sum_t |u(t + N) - u(t)|^2 / sum_t (|u(t)|^2 + |u(t + N)|^2)`` over the overlap
    of the record with itself shifted by ``N``: 0 for an exactly periodic record, about 1 for
    noise. All shifts at once from one FFT autocorrelation.
    """
    x = _channels(u, "u")
    n = x.shape[1]
    if n < 2 * min_period:
        raise ValueError(f"record of {n} samples is too short to hold two periods")
    nfft = 2 * n
    spec = np.fft.rfft(x, nfft, axis=1)
    r = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=(0, 2)), nfft)[:n]
    e = np.cumsum(np.sum(x * x, axis=(0, 2)))
    shifts = np.arange(min_period, n // 2 + 1)
    head = e[n - shifts - 1]
    tail = e[-1] - e[shifts - 1]
    denom = head + tail
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(denom > 0, (denom - 2.0 * r[shifts]) / denom, np.inf)
    rho = np.maximum(rho, 0.0)
    left = np.concatenate(([np.inf], rho[:-1]))
    right = np.concatenate((rho[1:], [np.inf]))
    ok = np.flatnonzero((rho <= rtol) & (rho <= left) & (rho <= right))
    if ok.size == 0:
        best = int(np.argmin(rho))
        raise ValueError(
            f"no period found: the record does not repeat itself (best shift {shifts[best]} "
            f"samples, normalised repetition error {rho[best]:.3g} > {rtol:g}); declare the "
            f"period, or the excitation is not periodic")
    return int(shifts[ok[0]])


def _period_spectra(x: np.ndarray, period: int, n_skip: int) -> np.ndarray:
    """DFT of every whole period: ``(n_exp, P, period // 2 + 1, p)``; a partial tail is dropped."""
    n_per = x.shape[1] // period - n_skip
    if n_per < 1:
        raise ValueError(f"record of {x.shape[1]} samples holds no whole period of {period} "
                         f"samples after skipping {n_skip}")
    seg = x[:, n_skip * period:(n_skip + n_per) * period]
    seg = seg.reshape(x.shape[0], n_per, period, x.shape[2])
    return np.fft.rfft(seg, axis=2)


def excited_lines(u, period: int, *, rel_power: float = 1e-3, n_skip: int = 0):
    """DFT lines (of one period) a periodic input excites.

    Parameters
    ----------
    u : array_like, shape (n,), (n, n_in) or (n_exp, n, n_in)
        The excitation.
    period : int
        Period [samples]; line ``k`` is ``k fs / period`` Hz.
    rel_power : float
        A line is excited when its period-averaged power, largest over inputs and
        experiments, is at least ``rel_power`` times the strongest line's (-30 dB by default).
    n_skip : int
        Leading periods left out (transients).

    Returns
    -------
    lines : ndarray of int
        Excited lines, DC excluded.
    odd_only : bool
        True when every excited line is odd (an anti-periodic excitation over half a period,
        whose even lines show the system's even nonlinear distortions and noise).
    """
    x = _channels(u, "u")
    power = np.abs(_period_spectra(x, int(period), n_skip).mean(axis=1)) ** 2
    power = power.max(axis=(0, 2))
    power[0] = 0.0
    lines = np.flatnonzero(power >= rel_power * power.max())
    return lines, bool(lines.size and np.all(lines % 2 == 1))


def frf_periodic(u, y, fs, *, period: int | None = None, n_skip: int = 0,
                 rel_power: float = 1e-3):
    """FRF from periodic excitation on its excited lines, with its noise variance.

    Parameters
    ----------
    u : array_like, shape (n,), (n, n_in) or (n_exp, n, n_in)
        Excitation: one input, several inputs in one record, or several experiments.
    y : array_like, shape (n,), (n, n_out) or (n_exp, n, n_out)
        Response, sampled with ``u``.
    fs : float
        Sampling rate [Hz].
    period : int, optional
        Period [samples]; detected with :func:`detect_period` when omitted.
    n_skip : int
        Leading periods left out (the transient of a record that starts from rest).
    rel_power : float
        Threshold of :func:`excited_lines`, also applied per input to decide which inputs
        excite a line.

    Returns
    -------
    f : ndarray, shape (nf,)
        Excited lines [Hz].
    H : ndarray, shape (nf,), (nf, n_out) or (nf, n_out, n_in)
        FRF on the excited lines; 1-D ``u`` gives ``(nf,)`` for 1-D ``y`` and ``(nf, n_out)``
        otherwise. With interleaved (zippered) inputs, column ``j`` is NaN on the lines input
        ``j`` does not excite.
    H_var : ndarray, shape like ``H``
        ``E|H_hat - H|^2`` estimated from the spread of the per-period estimates (sample
        variance over ``P`` periods, divided by ``P``; real and imaginary parts carry half
        each); NaN with a single period.

    Raises
    ------
    ValueError
        Bad shapes, no whole period, or inputs that excite the same lines in fewer experiments
        than inputs (their contributions cannot be separated).

    Notes
    -----
    Pintelon & Schoukens, *System Identification: A Frequency Domain Approach*, 2nd ed. (2012),
    sec. 2.4-2.5 and ch. 3: over an integer number of periods of a periodic excitation the DFT
    has no leakage, and the response of the system sits only on the excited lines. Per line
    ``k`` the input and output spectra are averaged over the ``P`` periods, ``U_bar(k)``
    (``n_in x n_exp``) and ``Y_bar(k)`` (``n_out x n_exp``), and

    ``H(k) = Y_bar(k) U_bar(k)^+``  (``Y U^-1`` for a square, regular ``U``),

    which needs ``n_exp >= n_in`` experiments with a regular input matrix on every line where
    several inputs are active (e.g. the Hadamard signs ``[[1, 1], [1, -1]]``, sec. 3.7 of the
    reference), or inputs on disjoint (interleaved) lines of one experiment, where each line
    gives the column of the input that excites it. Per-period estimates ``H_p`` give the noise
    variance ``sum_p |H_p - mean H_p|^2 / (P (P - 1))``; the measured noise is the
    period-to-period variation, so no noise model is needed.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> N = 256
    >>> spec = np.zeros(N // 2 + 1, complex)
    >>> spec[1:100] = np.exp(2j * np.pi * rng.uniform(size=99))
    >>> u = np.tile(np.fft.irfft(spec, N), 4)
    >>> y = lfilter([0.5], [1.0, -0.5], np.tile(u, 2))[4 * N:]   # steady state
    >>> f, H, H_var = frf_periodic(u, y, 1000.0)
    >>> z = np.exp(2j * np.pi * f / 1000.0)
    >>> bool(np.allclose(H, 0.5 / (1 - 0.5 / z)))
    True
    """
    squeeze_in = np.ndim(u) == 1
    squeeze_out = np.ndim(y) == 1
    x = _channels(u, "u")
    yy = _channels(y, "y")
    if x.shape[:2] != yy.shape[:2]:
        raise ValueError(f"u and y must have the same experiments and samples, got "
                         f"{x.shape[:2]} and {yy.shape[:2]}")
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs must be a positive sampling rate in Hz, got {fs!r}")
    if period is None:
        period = detect_period(x)
    period = int(period)
    uk = _period_spectra(x, period, n_skip)  # (E, P, F, I)
    yk = _period_spectra(yy, period, n_skip)  # (E, P, F, O)
    lines, _ = excited_lines(x, period, rel_power=rel_power, n_skip=n_skip)
    n_exp, n_per = uk.shape[:2]
    n_in, n_out = x.shape[2], yy.shape[2]
    ubar = uk.mean(axis=1)[:, lines]  # (E, L, I)
    ybar = yk.mean(axis=1)[:, lines]
    power = np.abs(ubar) ** 2
    per_input_max = power.max(axis=(0, 1))
    active = power.max(axis=0) >= rel_power * per_input_max[None, :]  # (L, I)

    h = np.full((lines.size, n_out, n_in), np.nan, dtype=complex)
    h_var = np.full((lines.size, n_out, n_in), np.nan)
    for pattern in np.unique(active, axis=0):
        if not pattern.any():
            continue
        sel = np.flatnonzero(np.all(active == pattern, axis=1))
        cols = np.flatnonzero(pattern)
        if cols.size > n_exp:
            raise ValueError(
                f"inputs {', '.join(str(c + 1) for c in cols)} excite the same lines "
                f"(e.g. {lines[sel[0]] * fs / period:.6g} Hz) in {n_exp} experiment(s): separating "
                f"them needs {cols.size} experiments with a regular input matrix (Hadamard signs) "
                f"or inputs on interleaved lines")
        um = ubar[:, sel][:, :, cols].transpose(1, 2, 0)  # (L, I_s, E)
        ym = ybar[:, sel].transpose(1, 2, 0)  # (L, O, E)
        cond = np.linalg.cond(um)
        if np.any(cond > 1e8):
            raise ValueError(
                f"the input spectra matrix is singular at {lines[sel[np.argmax(cond)]] * fs / period:.6g}"
                f" Hz (condition {np.max(cond):.3g}): the experiments do not separate the inputs")
        h[np.ix_(sel, np.arange(n_out), cols)] = ym @ np.linalg.pinv(um)
        if n_per > 1:
            up = uk[:, :, lines[sel]][..., cols].transpose(1, 2, 3, 0)  # (P, L, I_s, E)
            yp = yk[:, :, lines[sel]].transpose(1, 2, 3, 0)  # (P, L, O, E)
            hp = yp @ np.linalg.pinv(up)  # (P, L, O, I_s)
            dev = hp - hp.mean(axis=0, keepdims=True)
            h_var[np.ix_(sel, np.arange(n_out), cols)] = (
                np.sum(np.abs(dev) ** 2, axis=0) / (n_per * (n_per - 1)))
    f = lines * (fs / period)
    if squeeze_in:
        h, h_var = h[:, :, 0], h_var[:, :, 0]
        if squeeze_out:
            h, h_var = h[:, 0], h_var[:, 0]
    return f, h, h_var
