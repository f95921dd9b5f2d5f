"""Welch-averaged FRF estimators (H1) with scipy.signal conventions.

``csd(x, y)`` in scipy is ``conj(X) * Y`` averaged over segments, so the H1
estimate of the system from ``u`` to ``y`` is ``csd(u, y) / welch(u)``; this
module computes the segment spectra once and forms ``Puu``, ``Pyy``, ``Puy``
from them, with exactly the window, overlap and detrend semantics of
``scipy.signal.csd`` / ``welch`` / ``coherence``.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import get_window

__all__ = ["tfestimate", "frf_h1", "frf_h1_mimo", "h1_variance", "welch_segment_count"]


def _as_signal(x, name: str, n: int | None = None) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"{name} must have shape (n,) or (n, p), got {x.shape}")
    if n is not None and x.shape[0] != n:
        raise ValueError(
            f"{name} has {x.shape[0]} samples, expected {n} (same as the input)")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains non-finite values")
    return x


def welch_segment_count(n_samples: int, nperseg: int, noverlap: int | None = None) -> int:
    """Number of Welch segments scipy uses for ``n_samples`` (no padding)."""
    if noverlap is None:
        noverlap = nperseg // 2
    step = nperseg - noverlap
    return 1 + (n_samples - nperseg) // step


def _segment_spectra(x: np.ndarray, fs: float, window, nperseg: int,
                     noverlap: int, detrend) -> tuple[np.ndarray, np.ndarray, float]:
    """One-sided windowed segment FFTs, shape (n_seg, nf, p) and the window scale."""
    if isinstance(window, (str, tuple)):
        win = get_window(window, nperseg)
    else:
        win = np.asarray(window, dtype=float)
    if win.shape != (nperseg,):
        raise ValueError(f"window must have length nperseg={nperseg}, got {win.shape}")
    step = nperseg - noverlap
    nseg = 1 + (x.shape[0] - nperseg) // step
    idx = np.arange(nseg)[:, None] * step + np.arange(nperseg)[None, :]
    seg = x[idx]  # (nseg, nperseg, p)
    if detrend == "constant":
        seg = seg - seg.mean(axis=1, keepdims=True)
    elif detrend == "linear":
        t = np.arange(nperseg) - (nperseg - 1) / 2.0
        slope = np.einsum("t,stp->sp", t, seg) / np.dot(t, t)
        seg = seg - seg.mean(axis=1, keepdims=True) - slope[:, None, :] * t[None, :, None]
    elif detrend is not False and detrend is not None:
        raise ValueError(f"detrend must be False, 'constant' or 'linear', got {detrend!r}")
    spec = np.fft.rfft(seg * win[None, :, None], axis=1)
    scale = 1.0 / (fs * np.sum(win * win))
    freqs = np.fft.rfftfreq(nperseg, 1.0 / fs)
    return freqs, spec, scale


def _check_welch_args(n: int, fs, nperseg, noverlap) -> tuple[int, int]:
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs must be a positive sampling rate in Hz, got {fs!r}")
    if nperseg is None or int(nperseg) != nperseg or nperseg < 2:
        raise ValueError(f"nperseg must be an integer >= 2, got {nperseg!r}")
    nperseg = int(nperseg)
    if nperseg > n:
        raise ValueError(f"nperseg={nperseg} exceeds the record length {n}")
    if noverlap is None:
        noverlap = nperseg // 2
    if int(noverlap) != noverlap or not 0 <= noverlap < nperseg:
        raise ValueError(f"noverlap must be an integer in [0, nperseg), got {noverlap!r}")
    return nperseg, int(noverlap)


def _welch_cross(u, y, fs, window, nperseg, noverlap, detrend):
    u = _as_signal(u, "u")
    if u.ndim != 1:
        raise ValueError(f"u must be a single input signal of shape (n,), got {u.shape}")
    y = _as_signal(y, "y", u.shape[0])
    squeeze = y.ndim == 1
    y2 = y[:, None] if squeeze else y
    nperseg, noverlap = _check_welch_args(u.shape[0], fs, nperseg, noverlap)
    f, su, scale = _segment_spectra(u[:, None], fs, window, nperseg, noverlap, detrend)
    _, sy, _ = _segment_spectra(y2, fs, window, nperseg, noverlap, detrend)
    # One-sided doubling cancels in every ratio; keep density scaling of scipy.
    one_sided = np.full(f.size, 2.0)
    one_sided[0] = 1.0
    if nperseg % 2 == 0:
        one_sided[-1] = 1.0
    w = scale * one_sided[:, None]
    puu = np.mean(np.abs(su[:, :, 0]) ** 2, axis=0) * w[:, 0]
    pyy = np.mean(np.abs(sy) ** 2, axis=0) * w
    puy = np.mean(np.conj(su) * sy, axis=0) * w
    return f, puu, pyy, puy, squeeze


def tfestimate(x, y, fs, *, window="hann", nperseg, noverlap=None, detrend=False):
    """Transfer function estimate ``Txy = Pxy / Pxx`` (H1), like MATLAB's tfestimate.

    Parameters
    ----------
    x : array_like, shape (n,)
        Input signal.
    y : array_like, shape (n,) or (n, p)
        Output signal(s).
    fs : float
        Sampling rate in Hz.
    window : str, tuple or array_like, optional
        Window, as in ``scipy.signal.get_window`` (default periodic Hann).
    nperseg : int
        Segment length in samples.
    noverlap : int, optional
        Overlap in samples (default ``nperseg // 2``).
    detrend : {False, 'constant', 'linear'}, optional
        Per-segment detrending (default none, as MATLAB).

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies in Hz, ``nf = nperseg // 2 + 1``.
    Txy : ndarray, shape (nf,) or (nf, p)
        ``csd(x, y) / welch(x)`` with identical segment settings.

    Notes
    -----
    ``scipy.signal.csd(x, y)`` averages ``conj(X) Y``; the ratio to
    ``welch(x)`` is the H1 estimator, unbiased for noise on ``y``
    (Bendat & Piersol, *Random Data*, 4th ed., sec. 9.2). Swapping the
    arguments conjugates the estimate.
    """
    f, puu, _, puy, squeeze = _welch_cross(x, y, fs, window, nperseg, noverlap, detrend)
    txy = puy / puu[:, None]
    return f, (txy[:, 0] if squeeze else txy)


def frf_h1(u, y, fs, *, window="hann", nperseg, noverlap=None, detrend=False):
    """H1 frequency response estimate and coherence from input ``u`` to ``y``.

    Parameters
    ----------
    u : array_like, shape (n,)
        Excitation (here the injected force, N).
    y : array_like, shape (n,) or (n, p)
        Response(s) (here accelerations, m/s^2).
    fs : float
        Sampling rate in Hz.
    window, nperseg, noverlap, detrend
        As in :func:`tfestimate` (scipy.signal.csd semantics).

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies in Hz.
    H : ndarray, shape (nf,) or (nf, p)
        ``csd(u, y) / welch(u)``.
    coh : ndarray, shape like ``H``
        Magnitude-squared coherence ``|Puy|^2 / (Puu Pyy)``, equal to
        ``scipy.signal.coherence(u, y)`` with the same settings.

    Notes
    -----
    The variance of H1 follows from the coherence
    (Bendat & Piersol, eq. 9.90; Pintelon & Schoukens, *System
    Identification: A Frequency Domain Approach*, 2nd ed., sec. 2.5):
    ``E|H1 - H|^2 ~= |H|^2 (1 - coh) / (coh * n_d)`` for ``n_d``
    independent averages; see :func:`h1_variance`.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(8192)
    >>> y = lfilter([0.5], [1.0, -0.5], u)
    >>> f, H, coh = frf_h1(u, y, 1000.0, nperseg=512)
    >>> bool(abs(H[0].real - 1.0) < 0.05)
    True
    """
    f, puu, pyy, puy, squeeze = _welch_cross(u, y, fs, window, nperseg, noverlap, detrend)
    h = puy / puu[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.abs(puy) ** 2 / (puu[:, None] * pyy)
    if squeeze:
        return f, h[:, 0], coh[:, 0]
    return f, h, coh


def h1_variance(H, coh, n_averages: float):
    """Variance ``E|H1 - H|^2`` of an H1 estimate from its coherence.

    Parameters
    ----------
    H : array_like
        H1 estimate.
    coh : array_like
        Coherence, same shape.
    n_averages : float
        Number of independent averages (non-overlapping segments); for 50 %
        overlapped Hann segments use about ``n_segments / 1.2``.

    Returns
    -------
    ndarray
        ``|H|^2 (1 - coh) / (coh n_averages)``; real and imaginary parts each
        carry half of it.
    """
    H = np.asarray(H)
    coh = np.clip(np.asarray(coh, dtype=float), 1e-12, 1.0)
    if n_averages <= 0:
        raise ValueError(f"n_averages must be positive, got {n_averages!r}")
    return np.abs(H) ** 2 * (1.0 - coh) / (coh * n_averages)


def frf_h1_mimo(u, y, fs, *, window="hann", nperseg, noverlap=None, detrend=False,
                return_var: bool = False):
    """Multi-input H1 estimate ``H = S_yu S_uu^-1`` per line, with multiple coherence.

    Parameters
    ----------
    u : array_like, shape (n,), (n, n_in) or (n_exp, n, n_in)
        Simultaneous excitations (uncorrelated or at least not fully correlated); with several
        experiments their segments are averaged together.
    y : array_like, shape (n,), (n, n_out) or (n_exp, n, n_out)
        Responses.
    fs, window, nperseg, noverlap, detrend
        Sampling rate in Hz and Welch settings, as in :func:`tfestimate`.
    return_var : bool
        Also return the variance of every entry of ``H``.

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies in Hz.
    H : ndarray, shape (nf, n_out, n_in)
        FRF matrix per line.
    coh : ndarray, shape (nf, n_out)
        Multiple coherence of each output with all inputs, in [0, 1]; the ordinary coherence
        of :func:`frf_h1` for one input.
    var : ndarray, shape (nf, n_out, n_in)
        Only with ``return_var``: ``E|H_hat - H|^2 ~= (1 - coh_o) S_yy,o [S_uu^-1]_ii / n_d``
        with ``n_d`` the number of segments averaged.

    Notes
    -----
    With ``S_uu = E[U U^H]`` (``n_in x n_in``) and ``S_yu = E[Y U^H]`` averaged over Welch
    segments, ``H = S_yu S_uu^-1`` minimises the output error for noise on ``y``; the multiple
    coherence is ``(S_yu S_uu^-1 S_uy)_oo / S_yy,oo`` (Bendat & Piersol, *Random Data*, 4th ed.,
    sec. 7.3; Pintelon & Schoukens, *System Identification: A Frequency Domain Approach*,
    2nd ed., sec. 2.6). The variance is the residual spectrum ``(1 - coh_o) S_yy,o`` times the
    diagonal of ``S_uu^-1`` over the number of averages (Bendat & Piersol, sec. 9.3); for one
    input it is ``|H|^2 (1 - coh) / (coh n_d)``. Lines where ``S_uu`` is singular (inputs fully
    correlated or not excited) give NaN.
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim == 3 or y.ndim == 3:
        if u.shape[:2] != y.shape[:2] or u.ndim != 3 or y.ndim != 3:
            raise ValueError(f"u and y must both be (n_exp, n, p) with the same experiments and "
                             f"samples, got {u.shape} and {y.shape}")
        runs = list(zip(u, y))
    else:
        runs = [(u, y)]
    su_all, sy_all = [], []
    for ue, ye in runs:
        ue = _as_signal(ue, "u")
        ye = _as_signal(ye, "y", ue.shape[0])
        u2 = ue[:, None] if ue.ndim == 1 else ue
        y2 = ye[:, None] if ye.ndim == 1 else ye
        nperseg, noverlap = _check_welch_args(ue.shape[0], fs, nperseg, noverlap)
        f, su, _ = _segment_spectra(u2, fs, window, nperseg, noverlap, detrend)
        _, sy, _ = _segment_spectra(y2, fs, window, nperseg, noverlap, detrend)
        su_all.append(su)
        sy_all.append(sy)
    su, sy = np.concatenate(su_all), np.concatenate(sy_all)
    suu = np.einsum("sfi,sfj->fij", su, np.conj(su)) / su.shape[0]
    syu = np.einsum("sfo,sfi->foi", sy, np.conj(su)) / su.shape[0]
    syy = np.mean(np.abs(sy) ** 2, axis=0)
    h = np.full(syu.shape, np.nan, dtype=complex)
    ok = np.linalg.cond(suu) < 1e12
    # H S_uu = S_yu  <=>  S_uu^T H^T = S_yu^T
    h[ok] = np.linalg.solve(suu[ok].transpose(0, 2, 1),
                            syu[ok].transpose(0, 2, 1)).transpose(0, 2, 1)
    explained = np.real(np.einsum("foi,foi->fo", h, np.conj(syu)))
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.clip(explained / syy, 0.0, 1.0)
    coh[~ok] = np.nan
    if not return_var:
        return f, h, coh
    inv_diag = np.full(suu.shape[:2], np.nan)
    inv_diag[ok] = np.real(np.diagonal(np.linalg.inv(suu[ok]), axis1=1, axis2=2))
    resid = np.maximum(syy - explained, 0.0)  # (1 - coh) S_yy
    var = resid[:, :, None] * inv_diag[:, None, :] / su.shape[0]
    return f, h, coh, var
