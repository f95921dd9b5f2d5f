"""A representative force-to-tip-acceleration plant and its perturbations.

Used by the tests and the benchmarks (``bench/`` puts this directory on ``sys.path``) to
exercise the compensator design without the identification stage:
the accelerance ``3p''_y / 3f_y`` of a computed-torque PD-held rigid joint carrying a flexible
last link with two assumed modes, seen through the accelerometer's first-order high-pass.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import control as ct
import scipy.signal as sps

__all__ = ["TipPlantParams", "tip_plant", "perturbed_plants", "placeholder_bandpass", "bandpass_ba",
           "representative_uncertainty_weight"]


@dataclass(frozen=True)
class TipPlantParams:
    """Physical parameters of the representative plant (defaults: 28 Hz / 180 Hz modes).

    Attributes
    ----------
    inertia_kgm2 : rigid inertia about joint 3 [kg m^2]
    length_m : distance joint 3 -> accelerometer [m]; the force acts through ``tau = l f``
    pd_freq_hz, pd_zeta : computed-torque PD motion loop, ``Kp = wn^2``, ``Kd = 2 zeta wn``
    clamped_freq_hz : clamped-link modal frequencies [Hz] (the closed loop raises them)
    clamped_zeta : modal damping of the clamped modes
    coupling : assumed-mode coupling ``h_k = int rho A x phi_k dx + M_tip L phi_k(L)``
        [kg^0.5 m] (mass-normalised modes)
    tip_shape : ``phi_k(L)`` of the mass-normalised modes [kg^-0.5]
    highpass_hz : accelerometer discharge corner [Hz]
    gain : sensitivity factor (1 = nominal)
    """

    inertia_kgm2: float = 0.25
    length_m: float = 0.63
    pd_freq_hz: float = 7.0
    pd_zeta: float = 0.7
    clamped_freq_hz: tuple[float, float] = (26.1, 179.6)
    clamped_zeta: tuple[float, float] = (0.01, 0.02)
    coupling: tuple[float, float] = (0.19, -0.02)
    tip_shape: tuple[float, float] = (3.7, -3.7)
    highpass_hz: float = 3.0
    gain: float = 1.0


def tip_plant(params: TipPlantParams = TipPlantParams()) -> ct.StateSpace:
    """Continuous accelerance ``3p''_y / 3f_y`` [(m/s^2)/N] of the PD-held flexible link.

    Parameters
    ----------
    params : TipPlantParams

    Returns
    -------
    control.StateSpace
        7 states (hub, two modes, sensor high-pass), input ``f3_y`` [N], output ``accel_3y``
        [m/s^2].

    Notes
    -----
    Hub angle ``theta`` and modal coordinates ``q_k`` obey
    ``M [theta'', q''] + D [theta', q'] + K [theta, q] = [l f, 0, 0]`` with
    ``M = [[J, h1, h2], [h1, 1, 0], [h2, 0, 1]]``, ``K = diag(J wn^2, w1^2, w2^2)``, the PD
    damping on the hub only (non-proportional damping, as in Kostic, de Jager and Steinbuch's
    set-up where the motion loop moves and damps the first mode); the tip acceleration is
    ``l theta'' + sum phi_k(L) q_k''``, high-passed at 3 Hz by the sensor.
    """
    p = params
    wpd = 2.0 * np.pi * p.pd_freq_hz
    wc = 2.0 * np.pi * np.asarray(p.clamped_freq_hz, float)
    h1, h2 = p.coupling
    J = p.inertia_kgm2
    M = np.array([[J, h1, h2], [h1, 1.0, 0.0], [h2, 0.0, 1.0]])
    K = np.diag([J * wpd**2, wc[0] ** 2, wc[1] ** 2])
    D = np.diag([2.0 * J * p.pd_zeta * wpd, 2.0 * p.clamped_zeta[0] * wc[0],
                 2.0 * p.clamped_zeta[1] * wc[1]])
    b = np.array([[p.length_m], [0.0], [0.0]])
    c = np.array([[p.length_m, p.tip_shape[0], p.tip_shape[1]]])
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ D]])
    B = np.vstack([np.zeros((3, 1)), Mi @ b])
    C = c @ np.hstack([-Mi @ K, -Mi @ D])
    Dd = c @ Mi @ b
    body = ct.ss(A, B, C, Dd)
    whp = 2.0 * np.pi * p.highpass_hz
    sensor = ct.ss([[-whp]], [[1.0]], [[-whp]], [[1.0]])  # s / (s + whp)
    return ct.ss(p.gain * (sensor * body), inputs=["f3_y"], outputs=["accel_3y"])


def perturbed_plants(params: TipPlantParams = TipPlantParams(), *, freq_scale=(0.97, 1.03),
                     zeta_scale=(0.5, 2.0), gain_scale=(0.8, 1.2)) -> list[tuple[dict, ct.StateSpace]]:
    """Corner set of perturbed plants: modal frequencies, modal damping and gain.

    Returns every combination of the listed scale factors applied to both clamped modal
    frequencies, both clamped dampings and the gain, as ``(description, plant)`` pairs.
    """
    out = []
    for fs in freq_scale:
        for zs in zeta_scale:
            for gs in gain_scale:
                q = replace(params,
                            clamped_freq_hz=tuple(f * fs for f in params.clamped_freq_hz),
                            clamped_zeta=tuple(z * zs for z in params.clamped_zeta),
                            gain=params.gain * gs)
                out.append(({"freq_scale": fs, "zeta_scale": zs, "gain_scale": gs}, tip_plant(q)))
    return out


def bandpass_ba(fs_hz: float = 1000.0, band_hz=(10.0, 60.0), order: int = 8):
    """8th-order IIR bandpass ``(b, a)`` for the accelerometer by ``yulewalk`` on the band's
    brick-wall target (a Butterworth of the same order: :func:`placeholder_bandpass`)."""
    from rrrvib.signal.yulewalk import yulewalk

    nyq = fs_hz / 2.0
    lo, hi = band_hz[0] / nyq, band_hz[1] / nyq
    f = [0.0, lo * 0.8, lo, hi, hi * 1.25, 1.0]
    m = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]
    return yulewalk(order, f, m)


def placeholder_bandpass(fs_hz: float = 1000.0, band_hz=(10.0, 60.0), order: int = 8):
    """Butterworth bandpass ``(b, a)`` of total ``order`` (must be even) between ``band_hz``."""
    if order % 2:
        raise ValueError("placeholder_bandpass: order must be even")
    return sps.butter(order // 2, band_hz, btype="bandpass", fs=fs_hz)


def representative_uncertainty_weight(low: float = 0.2, corner_hz: float = 25.0,
                                      high: float = 2.0) -> ct.TransferFunction:
    """Multiplicative bound ``W_m`` of :func:`perturbed_plants` away from the first mode.

    ``W_m(s) = low (1 + s/w_c) / (1 + s low / (high w_c))``: ``low`` (20 % gain) at low
    frequency, rising through the second mode to ``high``. It bounds ``|G_i/G_nom - 1|`` of the
    corner set everywhere except within about +-12 % of the first mode, where the frequency and
    damping spread make the unstructured error exceed 1 (1.17 at 29 Hz); that band is covered
    by checking the perturbed plants themselves.
    """
    wc = 2.0 * np.pi * corner_hz
    return ct.tf([low / wc, low], [low / (high * wc), 1.0])


def compleib_plant(path):
    """Generalized plant of a COMPleib example (``.mat`` with A, B1, B, C1, C, D11, D12, D21).

    Returns ``(P, nmeas, ncon)`` with ``P`` a continuous ``control.StateSpace`` of inputs
    ``[w, u]`` and outputs ``[z, y]`` (``D22 = 0``), as :func:`rrrvib.synth.hinfsyn_lmi` and
    ``control.hinfsyn`` take it.
    """
    from scipy.io import loadmat

    d = loadmat(path)
    A, B1, B2, C1, C2, D11, D12, D21 = (np.atleast_2d(d[k]).astype(float)
                                        for k in ("A", "B1", "B", "C1", "C", "D11", "D12", "D21"))
    D = np.block([[D11, D12], [D21, np.zeros((C2.shape[0], B2.shape[1]))]])
    return ct.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]), D), C2.shape[0], B2.shape[1]


ANALYTIC_SYNTH_CONFIG = """seed = 7

[synth]
solver = "riccati"
"""


def _tf_arrays(sys):
    tf = ct.tf(ct.ss(sys))
    return np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)


def analytic_identification(fs_hz: float = 1000.0) -> dict:
    """An identify artifact's tree for :func:`tip_plant`: two configurations, the y axis, the
    exact FRF (coherence 0.99), the plant as fit and nominal, :func:`representative_uncertainty_weight`."""
    G, W_m = tip_plant(), representative_uncertainty_weight()
    b, a = bandpass_ba(fs_hz)
    f = np.linspace(1.0, 200.0, 400)
    h = np.asarray(G(2j * np.pi * f)).reshape(-1)
    H = np.zeros((2, 1, 3, f.size), complex)
    H[:, 0, 1] = h
    H[:, 0, 0] = 0.01 * h
    num, den = _tf_arrays(G)
    wn, wd = _tf_arrays(W_m)
    return {
        "fs_hz": np.float64(fs_hz), "axes": np.asarray(["y"]),
        "q_config_rad": np.array([[0.0, 0.6, -1.2], [0.0, 0.8, -1.0]]),
        "filter": {"b": b, "a": a, "sos": sps.tf2sos(b, a)},
        "frf": {"freq_hz": f, "H": H, "coherence": np.full(H.shape, 0.99)},
        "fit": {"y": {"num": np.vstack([num, num]), "den": np.vstack([den, 1.01 * den]),
                      "modal_freq_hz": np.array([[28.0, 180.0]] * 2),
                      "modal_zeta": np.array([[0.02, 0.02]] * 2)}},
        "nominal": {"y": {"num": num, "den": den}},
        "uncertainty": {"y": {"num": wn, "den": wd}},
    }
