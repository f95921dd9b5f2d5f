"""Continuous-time transfer-function fit to a measured FRF.

Sanathanan-Koerner (SK) iterations in the scaled variable ``x = s / omega0``
give a starting model; a Gauss-Newton (Levenberg-Marquardt) refinement of the
weighted logarithmic error over a stable pole parametrisation gives the
least-squares optimum, which the SK fixed point is not (Whitfield 1987).
"""

from __future__ import annotations

import numpy as np
import control
from scipy.optimize import least_squares

__all__ = ["fit_tf", "modal_parameters", "frf_weight", "DEFAULT_NB", "DEFAULT_NA"]

#: Default orders of the "sensor high-pass + two modes" structure:
#: one real sensor pole (3 Hz) and two lightly damped pairs (28, 180 Hz),
#: numerator of the same degree (acceleration response: direct feedthrough).
DEFAULT_NB = 5
DEFAULT_NA = 5


def frf_weight(H, *, coh=None, var=None, coh_max: float = 0.999):
    """Per-line weight ``1 / sigma`` of the relative (log) FRF error.

    Parameters
    ----------
    H : array_like
        FRF estimate.
    coh : array_like, optional
        Coherence; weight ``sqrt(coh / (1 - coh))`` (coherence clipped to
        ``[0, coh_max]``), proportional to the inverse relative standard
        deviation of an H1 estimate.
    var : array_like, optional
        Variance ``E|H_hat - H|^2`` (e.g. from ``frf_lpm``); weight
        ``|H| / sqrt(var)``. Takes precedence over ``coh``.

    Returns
    -------
    ndarray
        Non-negative weights, normalised to a maximum of 1.
    """
    H = np.asarray(H)
    if var is not None:
        var = np.asarray(var, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.abs(H) / np.sqrt(var)
        # A zero variance (noise-free data) would dominate; cap at 1e3 x median.
        finite = np.isfinite(w)
        cap = 1e3 * np.median(w[finite]) if np.any(finite) else 1.0
        w = np.where(finite, np.minimum(w, cap), cap)
    elif coh is not None:
        c = np.clip(np.asarray(coh, dtype=float), 0.0, coh_max)
        w = np.sqrt(c / (1.0 - c))
    else:
        raise ValueError("frf_weight needs coh or var")
    m = np.max(w)
    return w / m if m > 0 else w


def _check_fit_inputs(freq_hz, H, weight, nb, na):
    f = np.asarray(freq_hz, dtype=float)
    H = np.asarray(H)
    if f.ndim != 1 or H.shape != f.shape:
        raise ValueError(
            f"freq_hz and H must be 1-D of equal length, got {f.shape} and {H.shape}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("freq_hz must be finite and positive (Hz)")
    if not np.all(np.isfinite(H)):
        raise ValueError("H contains non-finite values")
    if np.any(H == 0):
        raise ValueError("H has exact zeros: the relative error is undefined there")
    for name, v in (("nb", nb), ("na", na)):
        if isinstance(v, bool) or int(v) != v or v < 0:
            raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    if na < 1:
        raise ValueError("na must be at least 1")
    if nb > na + 2:
        raise ValueError(f"nb={nb} > na+2={na + 2}: improper models are not fitted")
    if weight is None:
        w = np.ones_like(f)
    else:
        w = np.asarray(weight, dtype=float)
        if w.shape != f.shape or np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ValueError("weight must be finite, non-negative and shaped like freq_hz")
    n_used = int(np.count_nonzero(w > 0))
    n_par = nb + 1 + na
    if 2 * n_used <= n_par:
        raise ValueError(
            f"{n_used} weighted lines are too few for {n_par} parameters (nb={nb}, na={na})")
    return f, H.astype(complex), w, int(nb), int(na)


def _sk(x, H, w, nb, na, n_iter, tol):
    """Sanathanan-Koerner iterations; returns (b, a) in x (ascending powers), info."""
    xb = x[:, None] ** np.arange(nb + 1)[None, :]
    xa = x[:, None] ** np.arange(na)[None, :]
    xn = x ** na
    a = np.zeros(na)
    a_prev_poly = np.ones_like(x)
    conds = []
    it = 0
    for it in range(1, n_iter + 1):
        rw = w / (np.abs(H) * np.abs(a_prev_poly))
        M = np.concatenate((xb, -H[:, None] * xa), axis=1) * rw[:, None]
        rhs = H * xn * rw
        Mr = np.concatenate((M.real, M.imag), axis=0)
        rr = np.concatenate((rhs.real, rhs.imag))
        cn = np.linalg.norm(Mr, axis=0)
        cn[cn == 0] = 1.0
        sol, _, _, sv = np.linalg.lstsq(Mr / cn, rr, rcond=None)
        conds.append(float(sv[0] / sv[-1]))
        sol = sol / cn
        b_new, a_new = sol[:nb + 1], sol[nb + 1:]
        change = np.linalg.norm(a_new - a) / max(np.linalg.norm(a_new), 1e-300)
        a, b = a_new, b_new
        a_prev_poly = xa @ a + xn
        if change < tol:
            break
    return b, np.concatenate((a, [1.0])), {"sk_iterations": it, "sk_cond": conds[-1]}


def _split_poles(poles):
    """Stable factors: real poles (x + c, c > 0) and pairs (omega, zeta > 0)."""
    reals, pairs = [], []
    tol = 1e-9
    for p in poles:
        if abs(p.imag) <= tol * max(abs(p), 1e-300):
            reals.append(max(-p.real, 0.0) or 1e-6)
        elif p.imag > 0:
            wn = abs(p)
            zeta = -p.real / wn
            pairs.append((wn, zeta if zeta > 0 else abs(zeta) or 1e-4))
    return reals, pairs


def _den_from_factors(reals, pairs):
    a = np.array([1.0])
    for c in reals:
        a = np.polymul(a, [1.0, c])
    for wn, z in pairs:
        a = np.polymul(a, [1.0, 2 * z * wn, wn * wn])
    return a  # descending powers of x


def _numerator_ls(x, H, w, nb, a_desc, delay_phase):
    """Best numerator for a fixed denominator (weighted relative error)."""
    A = np.polyval(a_desc, x)
    xb = x[:, None] ** np.arange(nb + 1)[None, :]
    rw = w / np.abs(H)
    M = xb * (delay_phase / A)[:, None] * rw[:, None]
    rhs = H * rw
    Mr = np.concatenate((M.real, M.imag), axis=0)
    rr = np.concatenate((rhs.real, rhs.imag))
    cn = np.linalg.norm(Mr, axis=0)
    cn[cn == 0] = 1.0
    sol, *_ = np.linalg.lstsq(Mr / cn, rr, rcond=None)
    return sol / cn  # ascending


class _LogError:
    """Weighted log error ``w log(G(x) / H)`` of the refinement (real and imaginary parts
    stacked) and its Jacobian, over ``theta = (b_0 .. b_nb, log c_i, (log omega_k, log zeta_k))``
    with ``G = sum b_i x^i / (prod (x + c_i) prod (x^2 + 2 zeta_k omega_k x + omega_k^2))``."""

    def __init__(self, x, H, w, nb: int, nr: int, npairs: int):
        self.x, self.H, self.w = x, H, w
        self.nb, self.nr, self.npairs = nb, nr, npairs
        self.xb = x[:, None] ** np.arange(nb + 1)[None, :]

    def unpack(self, theta):
        nb, nr = self.nb, self.nr
        b = theta[:nb + 1]
        c = np.exp(np.clip(theta[nb + 1:nb + 1 + nr], -50.0, 50.0))
        uv = np.clip(theta[nb + 1 + nr:].reshape(self.npairs, 2), -50.0, 50.0)
        return b, c, np.exp(uv[:, 0]), np.exp(uv[:, 1])

    def resid(self, theta):
        # log(G / H) as one logarithm of the ratio: the principal value is the phase error
        # wrapped to (-pi, pi], the log-magnitude error is exact
        x = self.x
        b, c, wn, z = self.unpack(theta)
        A = self.H.copy()
        for ci in c:
            A *= x + ci
        for wi, zi in zip(wn, z):
            A *= x * x + 2 * zi * wi * x + wi * wi
        e = np.log((self.xb @ b) / A)
        return np.concatenate((self.w * e.real, self.w * e.imag))

    def jac(self, theta):
        x, xb = self.x, self.xb
        b, c, wn, z = self.unpack(theta)
        B = xb @ b
        cols = [xb / B[:, None]]
        for ci in c:
            cols.append((-ci / (x + ci))[:, None])
        for wi, zi in zip(wn, z):
            q = x * x + 2 * zi * wi * x + wi * wi
            cols.append((-(2 * zi * wi * x + 2 * wi * wi) / q)[:, None])
            cols.append((-(2 * zi * wi * x) / q)[:, None])
        J = np.concatenate(cols, axis=1) * self.w[:, None]
        return np.concatenate((J.real, J.imag), axis=0)


def fit_tf(freq_hz, H, *, nb: int = DEFAULT_NB, na: int = DEFAULT_NA, weight=None,
           f_min_hz: float | None = None, f_max_hz: float | None = None,
           delay_s: float = 0.0, n_sk: int = 20, sk_tol: float = 1e-8,
           refine: bool = True, max_nfev: int = 40, max_lines: int | None = 2000,
           poles0=None):
    """Fit a continuous-time transfer function ``B(s)/A(s)`` to FRF data.

    Parameters
    ----------
    freq_hz : array_like, shape (nf,)
        Frequencies in Hz (positive).
    H : array_like, shape (nf,)
        Complex FRF (e.g. m/s^2 per N).
    nb, na : int, optional
        Numerator and denominator degrees. Default 5 / 5: "sensor high-pass
        + two modes" (one real pole, two complex pairs, direct feedthrough).
    weight : array_like, optional
        Per-line weight of the relative error, ``1 / sigma_rel`` (see
        :func:`frf_weight`; coherence- or variance-based). Zero excludes a
        line. Default uniform.
    f_min_hz, f_max_hz : float, optional
        Fit band; lines outside get weight 0.
    delay_s : float, optional
        Known pure delay of the data, ``H ~= G(s) exp(-s delay)``; the
        returned model ``G`` excludes it (e.g. half a sample for a ZOH-held
        excitation). Default 0.
    n_sk : int, optional
        Maximum number of SK iterations (default 20).
    sk_tol : float, optional
        Relative change of the denominator that stops SK.
    refine : bool, optional
        Refine by nonlinear least squares (default True).
    max_nfev : int, optional
        Evaluation budget of the refinement (default 40).
    max_lines : int or None, optional
        If more lines are weighted, every ``ceil(n / max_lines)``-th is used
        (no averaging, so no smoothing bias at the resonances). Default 2000;
        None uses all.
    poles0 : array_like of complex, shape (na,), optional
        Starting poles [rad/s] (complex ones with their conjugates) instead of the SK
        iterations, e.g. a previous fit's poles and one more pair.

    Returns
    -------
    G : control.TransferFunction
        Stable model (all poles in the open left half-plane), monic
        denominator.
    info : dict
        ``omega_scale_rad_s`` (the scaling ``omega0``), ``sk_iterations``,
        ``sk_cond`` (condition number of the last column-scaled SK problem),
        ``sk_poles`` (poles after SK, before stabilisation), ``cost_sk`` and
        ``cost`` (weighted sum of squared log errors before/after
        refinement), ``nfev``, ``max_abs_err_db`` and ``max_abs_phase_deg``
        over the weighted lines, ``n_lines``.

    Raises
    ------
    ValueError
        On shape mismatch, non-finite data, zeros in ``H``, negative
        weights, too few lines for the orders, or improper orders.

    Notes
    -----
    With ``x = s / omega0`` (``omega0`` the largest fitted angular
    frequency), SK iteration ``i`` minimises
    ``sum_k |w_k (B(x_k) - H_k A(x_k))|^2 / |H_k A_{i-1}(x_k)|^2`` with
    ``A`` monic (Sanathanan & Koerner, IEEE TAC 8(1):56-58, 1963; the
    scaling keeps the problem conditioned, cf. Levy's unscaled problem).
    Unstable SK poles are reflected into the left half-plane. The
    refinement minimises ``sum_k w_k^2 |log(G(x_k) e^{-s_k tau} / H_k)|^2``
    (log-magnitude and phase error) by Levenberg-Marquardt with an analytic
    Jacobian, over numerator coefficients and stable factors ``x + e^c`` and
    ``x^2 + 2 zeta omega x + omega^2`` with ``omega = e^u``,
    ``zeta = e^v`` (stable for every parameter value). Whitfield (Int. J.
    Control 46(3), 1987) shows the SK fixed point is not this optimum.

    Examples
    --------
    >>> import numpy as np, control
    >>> G0 = control.tf([1.0, 0.0, 0.0], [1.0, 2 * 0.02 * 176.0, 176.0 ** 2])
    >>> f = np.linspace(5.0, 100.0, 400)
    >>> H = G0(2j * np.pi * f)
    >>> G, info = fit_tf(f, H, nb=2, na=2)
    >>> fn, zeta = modal_parameters(G)
    >>> bool(abs(fn[0] - 176.0 / (2 * np.pi)) < 1e-6 and abs(zeta[0] - 0.02) < 1e-8)
    True
    """
    f, H, w, nb, na = _check_fit_inputs(freq_hz, H, weight, nb, na)
    w = w.copy()
    if f_min_hz is not None:
        w[f < f_min_hz] = 0.0
    if f_max_hz is not None:
        w[f > f_max_hz] = 0.0
    use = w > 0
    if 2 * np.count_nonzero(use) <= nb + 1 + na:
        raise ValueError("too few lines in the fit band for the model orders")
    f, H, w = f[use], H[use], w[use]
    if max_lines is not None and f.size > max_lines:
        stride = int(np.ceil(f.size / max_lines))
        f, H, w = f[::stride], H[::stride], w[::stride]
    omega = 2 * np.pi * f
    omega0 = float(np.max(omega))
    x = 1j * omega / omega0
    delay_phase = np.exp(-1j * omega * delay_s)
    Hc = H / delay_phase  # data with the known delay removed

    if poles0 is None:
        b_sk, a_sk, info = _sk(x, Hc, w, nb, na, n_sk, sk_tol)
        sk_poles = np.roots(a_sk[::-1]) * omega0
        reals, pairs = _split_poles(np.roots(a_sk[::-1]))
    else:
        sk_poles = np.asarray(poles0, dtype=complex)
        if sk_poles.shape != (na,):
            raise ValueError(f"poles0 must hold na = {na} poles, got {sk_poles.size}")
        info = {"sk_iterations": 0, "sk_cond": np.nan}
        reals, pairs = _split_poles(sk_poles / omega0)
        if len(reals) + 2 * len(pairs) != na:
            raise ValueError("poles0 must hold each complex pole with its conjugate")
    a_desc = _den_from_factors(reals, pairs)
    b_asc = _numerator_ls(x, H, w, nb, a_desc, delay_phase)

    nr, npairs = len(reals), len(pairs)
    err = _LogError(x, Hc, w, nb, nr, npairs)
    unpack, resid, jac = err.unpack, err.resid, err.jac

    theta0 = np.concatenate((
        b_asc, np.log(np.asarray(reals, dtype=float)),
        np.log(np.asarray(pairs, dtype=float)).ravel() if npairs else np.zeros(0)))
    r0 = resid(theta0)
    info["cost_sk"] = float(0.5 * r0 @ r0)
    theta, nfev = theta0, 0
    if refine:
        sol = least_squares(resid, theta0, jac=jac, method="lm", max_nfev=max_nfev,
                            xtol=1e-10, ftol=1e-10, gtol=1e-10, x_scale="jac")
        if sol.cost <= info["cost_sk"]:
            theta = sol.x
        nfev = int(sol.nfev)
    r = resid(theta)
    info["cost"] = float(0.5 * r @ r)
    info["nfev"] = nfev
    b, c, wn, z = unpack(theta)
    a_desc = _den_from_factors(list(c), list(zip(wn, z)))
    # Back to s: x = s / omega0.
    num_s = b[::-1] / omega0 ** np.arange(nb, -1, -1)
    den_s = a_desc / omega0 ** np.arange(na, -1, -1)
    lead = den_s[0]
    G = control.tf(num_s / lead, den_s / lead)
    Gf = np.polyval(G.num[0][0], 1j * omega) / np.polyval(G.den[0][0], 1j * omega) * delay_phase
    err = Gf / H
    info.update(
        omega_scale_rad_s=omega0, sk_poles=sk_poles, n_lines=int(f.size),
        max_abs_err_db=float(np.max(np.abs(20 * np.log10(np.abs(err))))),
        max_abs_phase_deg=float(np.max(np.abs(np.degrees(np.angle(err))))))
    return G, info


def modal_parameters(tf):
    """Natural frequencies (Hz) and damping ratios of the complex pole pairs.

    Parameters
    ----------
    tf : control.TransferFunction or control.StateSpace
        Continuous-time SISO model.

    Returns
    -------
    freq_hz : ndarray
        ``|p| / (2 pi)`` of each pole with positive imaginary part, sorted
        ascending.
    zeta : ndarray
        ``-Re(p) / |p|`` of the same poles.
    """
    if not isinstance(tf, (control.TransferFunction, control.StateSpace)):
        raise ValueError(f"modal_parameters expects a control LTI model, got {type(tf)}")
    if not tf.isctime():
        raise ValueError("modal_parameters expects a continuous-time model")
    p = np.asarray(tf.poles(), dtype=complex)
    p = p[p.imag > 1e-9 * np.maximum(np.abs(p), 1e-300)]
    wn = np.abs(p)
    order = np.argsort(wn)
    return wn[order] / (2 * np.pi), -p.real[order] / wn[order]
