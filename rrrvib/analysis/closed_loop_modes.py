"""The modes of the closed vibration loop and how much each one rings in the tip's response.

The loop is the one of :mod:`rrrvib.analysis.loop`: ``y = P (u + d)``, ``u = K y``, with ``d``
the force disturbance at the plant input [N] and ``y`` the tip acceleration [m/s^2]. Its
disturbance response is ``T_dy = P / (1 - P K)`` (``P S``). A closed-loop pole that this
transfer barely sees (a compensator pole nearly cancelled by a zero, an unobservable weight
copy) does not make the tip ring, however lightly damped: each mode is therefore weighed by its
residue in ``T_dy``.

Dominance
---------
In the partial-fraction form ``T_dy(s) = D + sum_i r_i / (s - p_i)`` a lightly damped pair
``p_i = -sigma_i + j omega_i`` peaks on the imaginary axis at ``s = j omega_i`` with
``|r_i / (j omega_i - p_i)| = |r_i| / sigma_i``: its *contribution* to the FRF at its own
resonance [(m/s^2)/N]. For a discrete loop, ``T_dy(z) = D + sum_i r_i / (z - z_i)`` evaluated at
``z = exp(j omega_i dt)`` (``omega_i = arg z_i / dt``) gives ``|r_i| / (1 - |z_i|)``, the same
quantity. A mode whose natural frequency lies in ``band_hz`` is *dominant* when its contribution
is at least ``dominance_min`` times the largest contribution of the modes in that band.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import control as ct

from .lti import discretize_plant, is_discrete, ss_matrices

__all__ = ["ClosedLoopMode", "closed_loop_modes", "closed_loop_modes_if_computable",
           "dominant_modes", "min_dominant_zeta", "CL_BAND_HZ", "CL_DOMINANCE_MIN"]

#: Band of the tip's ringing that the closed-loop damping is judged in [Hz].
CL_BAND_HZ = (15.0, 60.0)
#: A mode in the band is dominant when its contribution is at least this fraction of the
#: band's largest (0.1: within 20 dB of the loudest closed-loop resonance).
CL_DOMINANCE_MIN = 0.1


@dataclass(frozen=True)
class ClosedLoopMode:
    """One complex pole pair of the closed loop (the upper-half-plane pole).

    Attributes
    ----------
    freq_hz : float
        Natural frequency ``|p| / (2 pi)`` of the s-plane pole ``p`` (``log(z) / dt`` for a
        discrete loop) [Hz].
    zeta : float
        Damping ratio ``-Re(p) / |p|``.
    pole : complex
        ``p`` [rad/s].
    residue : complex
        Residue of ``T_dy`` at the pole (in ``z`` for a discrete loop) [(m/s^2)/N per rad/s,
        or per unit of ``z``].
    contribution : float
        ``|r| / sigma`` (continuous) or ``|r| / (1 - |z|)`` (discrete): the pole pair's term of
        ``|T_dy|`` at its damped frequency [(m/s^2)/N].
    relative : float
        ``contribution`` over the largest contribution in the band (NaN outside the band).
    dominant : bool
        In the band with ``relative >= dominance_min``.
    """

    freq_hz: float
    zeta: float
    pole: complex
    residue: complex
    contribution: float
    relative: float
    dominant: bool

    def as_dict(self) -> dict:
        """Plain floats (complex numbers as ``[re, im]``) for a JSON record."""
        d = asdict(self)
        for k in ("pole", "residue"):
            d[k] = [float(np.real(d[k])), float(np.imag(d[k]))]
        return d


def closed_loop_modes(G, K_impl, *, band_hz=CL_BAND_HZ, dominance_min: float = CL_DOMINANCE_MIN,
                      delay_samples: int = 0) -> list[ClosedLoopMode]:
    """Complex closed-loop modes of ``y = G (u + d)``, ``u = K_impl y``, weighed in ``d -> y``.

    Parameters
    ----------
    G : control LTI (SISO)
        Plant, force [N] -> tip acceleration [m/s^2]; continuous or discrete. A continuous
        ``G`` with a discrete ``K_impl`` is ZOH-discretised at ``K_impl.dt`` (times
        ``z^-delay_samples``), as the synthesis discretises the nominal model.
    K_impl : control LTI (SISO)
        Implemented compensator, ``u = K_impl y`` (``-C F``); same time base as ``G`` unless
        ``G`` is continuous and ``K_impl`` discrete.
    band_hz : (float, float)
        Natural-frequency band in which dominance is judged [Hz].
    dominance_min : float
        Fraction of the band's largest contribution from which a mode is dominant.
    delay_samples : int
        Computational delay added to a continuous ``G`` when it is discretised.

    Returns
    -------
    list of ClosedLoopMode
        One per complex pole pair, ordered by natural frequency.

    Raises
    ------
    ValueError
        If a continuous ``K_impl`` is given with a discrete ``G``, or the closed-loop state
        matrix is defective (no eigenvector basis).

    Notes
    -----
    Residues from the eigendecomposition ``A = V diag(lambda) V^-1`` of the closed loop:
    ``r_i = (C v_i)(w_i B)``, ``w_i`` the ``i``-th row of ``V^-1``. Dominance is defined in the
    module docstring.
    """
    G, K = ct.ss(G), ct.ss(K_impl)
    if is_discrete(K) and not is_discrete(G):
        G = discretize_plant(G, float(K.dt), int(delay_samples))
    elif is_discrete(G) != is_discrete(K):
        raise ValueError("closed_loop_modes: a discrete G needs a discrete K_impl")
    discrete = is_discrete(G)
    dt = float(G.dt) if discrete else 0.0
    A, B, C, _ = ss_matrices(ct.feedback(G, K, sign=1))
    if not A.size:
        return []
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e12:
        raise ValueError("closed_loop_modes: the closed-loop state matrix is (nearly) defective")
    W = np.linalg.solve(V, B)                     # V^-1 B
    r = (C @ V)[0] * W[:, 0]
    p = np.log(lam.astype(complex)) / dt if discrete else lam.astype(complex)
    contrib = np.abs(r) / (1.0 - np.abs(lam)) if discrete else np.abs(r) / -p.real
    keep = np.flatnonzero(p.imag > 1e-9 * np.maximum(1.0, np.abs(p)))
    freq = np.abs(p) / (2 * np.pi)
    lo, hi = band_hz
    in_band = keep[(freq[keep] >= lo) & (freq[keep] <= hi)]
    ref = float(np.max(contrib[in_band])) if in_band.size else np.nan
    out = []
    for i in keep[np.argsort(freq[keep])]:
        rel = float(contrib[i] / ref) if i in in_band else np.nan
        out.append(ClosedLoopMode(freq_hz=float(freq[i]), zeta=float(-p[i].real / abs(p[i])),
                                  pole=complex(p[i]), residue=complex(r[i]),
                                  contribution=float(contrib[i]), relative=rel,
                                  dominant=bool(rel >= dominance_min)))
    return out


def dominant_modes(modes) -> list[ClosedLoopMode]:
    """The dominant modes of a :func:`closed_loop_modes` list."""
    return [m for m in modes if m.dominant]


def closed_loop_modes_if_computable(G, K_impl, **kw) -> list | None:
    """:func:`closed_loop_modes`, or ``None`` when the closed-loop state matrix is (nearly)
    defective (compensator poles that duplicate the plant's): the modes are then unknown."""
    try:
        return closed_loop_modes(G, K_impl, **kw)
    except ValueError as exc:
        if "defective" not in str(exc):
            raise
        return None


def min_dominant_zeta(modes) -> float:
    """Smallest damping ratio of the dominant modes (NaN if there is none)."""
    z = [m.zeta for m in dominant_modes(modes)]
    return float(min(z)) if z else float("nan")
