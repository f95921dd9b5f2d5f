"""Export of the implemented compensator: MATLAB ``.mat`` and second-order sections (JSON).

The exported system is ``K_impl`` (accelerometer [m/s^2] -> force [N], ``u = K_impl y``), the
bandpass ``F`` followed by ``-C``. The pure functions build the dictionaries; ``export_mat`` and
``export_sos_json`` write them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import control as ct
import scipy.linalg as sla
import scipy.io
import scipy.signal as sps

__all__ = ["mat_dict", "ss_to_zpk", "sos_dict", "sos_filter", "export_mat", "export_sos_json"]


def mat_dict(result) -> dict:
    """MATLAB variables of a :class:`~rrrvib.synth.design.DesignResult`.

    ``Ak, Bk, Ck, Dk, Ts``: ``K_impl`` (``u = K_impl y``, ``ss(Ak, Bk, Ck, Dk, Ts)`` in MATLAB);
    ``Ac, Bc, Cc, Dc``: the compensator ``C`` alone (filtered acceleration -> force, loop
    ``P C F``, ``u = -C F y``); ``b, a``: the bandpass ``F``; ``gamma``, ``fs_hz``.
    """
    K, C = result.K_impl, result.C_d
    b, a = result.F_ba
    return {"Ak": np.asarray(K.A, float), "Bk": np.asarray(K.B, float),
            "Ck": np.asarray(K.C, float), "Dk": np.asarray(K.D, float), "Ts": float(K.dt),
            "Ac": np.asarray(C.A, float), "Bc": np.asarray(C.B, float),
            "Cc": np.asarray(C.C, float), "Dc": np.asarray(C.D, float),
            "b": np.atleast_2d(np.asarray(b, float)), "a": np.atleast_2d(np.asarray(a, float)),
            "gamma": float(result.gamma), "fs_hz": 1.0 / float(K.dt)}


def ss_to_zpk(sys):
    """Zeros, poles and gain of a SISO state-space system.

    Zeros are the finite generalized eigenvalues of the Rosenbrock pencil
    ``([[A, B], [C, D]], [[I, 0], [0, 0]])``; the gain matches the response at a point on the
    unit circle (discrete) or the imaginary axis (continuous) away from poles and zeros.
    """
    sys = ct.ss(sys)
    A, B, C, D = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    p = np.linalg.eigvals(A) if n else np.zeros(0, complex)
    M = np.block([[A, B], [C, D]])
    N = sla.block_diag(np.eye(n), np.zeros((1, 1)))
    ev = sla.eig(M, N, right=False)
    z = ev[np.isfinite(ev) & (np.abs(ev) < 1e12)]
    z = _conj_clean(z)
    p = _conj_clean(p)
    best, k = -1.0, 0.0
    for theta in np.linspace(0.05, 3.0, 40):
        x = np.exp(1j * theta) if sys.isdtime(strict=True) else 1j * theta / float(sys.dt or 1.0)
        den = np.prod(x - p) if p.size else 1.0
        num = np.prod(x - z) if z.size else 1.0
        dist = min(np.min(np.abs(x - p)) if p.size else 1.0, np.min(np.abs(x - z)) if z.size else 1.0)
        if dist > best:
            best = dist
            k = complex(sys(x)) * den / num
    return z, p, float(np.real(k))


def _conj_clean(r, tol=1e-9):
    """Make nearly-real roots real and pair complex roots exactly."""
    r = np.asarray(r, complex)
    out = []
    used = np.zeros(r.size, bool)
    for i, x in enumerate(r):
        if used[i]:
            continue
        used[i] = True
        if abs(x.imag) <= tol * max(1.0, abs(x)):
            out.append(complex(x.real, 0.0))
            continue
        cand = [j for j in range(r.size) if not used[j]]
        j = cand[int(np.argmin(np.abs(r[cand] - np.conj(x))))]
        used[j] = True
        m = 0.5 * (x + np.conj(r[j]))
        out += [m, np.conj(m)]
    return np.asarray(out, complex)


def _sections(z, p):
    """Unit-gain causal second-order sections of ``prod(z - z_i) / prod(z - p_i)``."""
    sos = sps.zpk2sos(z, p, 1.0, pairing="nearest")
    delay = len(p) - len(z)  # zpk2sos pads zeros at the origin: undo the advance
    for row in sos:
        while delay > 0 and row[2] == 0.0 and (row[0] != 0.0 or row[1] != 0.0):
            row[:3] = [0.0, row[0], row[1]]
            delay -= 1
    if delay:
        raise ValueError("sos export: improper or unpaired delay in the compensator")
    return sos


def sos_dict(result) -> dict:
    """Second-order sections of ``K_impl`` for a real-time target.

    Returns
    -------
    dict
        ``fs_hz``; ``sos``: rows ``[b0, b1, b2, 1, a1, a2]`` (the bandpass first, then the
        compensator); ``gain``: the output is ``gain * sosfilt(sos, y)``; ``input``, ``output``
        (signal names and units) and ``n_sections``.
    """
    b, a = result.F_ba
    zf, pf, kf = sps.tf2zpk(np.asarray(b, float), np.asarray(a, float))
    from .reduce import balanced_truncation
    # zeros of a balanced realisation are accurate to rounding (1e-13 instead of 1e-8)
    C_bal, _ = balanced_truncation(result.C_d, result.C_d.nstates)
    zc, pc, kc = ss_to_zpk(C_bal)
    sos = np.vstack([_sections(zf, pf), _sections(zc, pc)])
    gain = -kf * kc
    return {"fs_hz": 1.0 / float(result.K_impl.dt), "sos": sos.tolist(), "gain": float(gain),
            "n_sections": int(sos.shape[0]), "input": "accel_3y [m/s^2]", "output": "f3_y [N]",
            "convention": "u = gain * sosfilt(sos, y); rows [b0, b1, b2, 1, a1, a2]"}


def sos_filter(sections: dict, y) -> np.ndarray:
    """Run exported sections on a sampled accelerometer signal ``y`` [m/s^2] -> force [N]."""
    return float(sections["gain"]) * sps.sosfilt(np.asarray(sections["sos"], float),
                                                np.asarray(y, float))


def export_mat(result, path, provenance: dict | None = None) -> Path:
    """Write :func:`mat_dict` to a MATLAB ``.mat`` file (``scipy.io.savemat``).

    ``provenance`` (text values: rrrvib version, input sha256, config, verification record)
    is stored as the string variables ``prov_<key>``.
    """
    from ..io.atomic import atomic_path
    from ..io.byproducts import may_replace

    path = Path(path)
    data = mat_dict(result)
    data.update({f"prov_{k}": str(v) for k, v in (provenance or {}).items()})
    with atomic_path(path, force=may_replace(path)) as tmp:
        scipy.io.savemat(tmp, data, appendmat=False)
    return path


def export_sos_json(result, path, provenance: dict | None = None) -> Path:
    """Write :func:`sos_dict` as JSON, with ``provenance`` under the key ``"provenance"``."""
    from ..io.byproducts import write_json

    data = sos_dict(result)
    if provenance:
        data["provenance"] = provenance
    return write_json(path, data, indent=1)
