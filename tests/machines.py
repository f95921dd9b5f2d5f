"""Identifications of "other machines" built in memory: a corpus modal structure, its exact
FRF on the lines as the measured FRF and the true model as ``G_nom``.

The object returned by :func:`modal_identification` offers what synth reads of an
identification (``axes`` = loop names, ``models``, ``frf``/``frd`` per configuration and loop,
``coherence`` through ``loop_input``/``loop_output``, ``source``, ``unit``), as the
identification file of imported data holds it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import control as ct

from rrrvib.io.ident_file import IdentAxis
from rrrvib.signal.bandpass import accelerometer_bandpass
from rrrvib.testing.corpus import ModalModel

__all__ = ["MeasuredIdent", "modal_model", "modal_tf", "modal_identification", "resonance"]


def modal_model(freq_hz, zeta, phi_in, phi_out, kind="acceleration", input_kind="force"):
    """A SISO :class:`ModalModel` (one input, one output)."""
    f = np.atleast_1d(np.asarray(freq_hz, float))
    return ModalModel(f, np.broadcast_to(np.asarray(zeta, float), f.shape).copy(),
                      np.asarray(phi_in, float).reshape(-1, 1),
                      np.asarray(phi_out, float).reshape(-1, 1), (kind,), np.ones(1),
                      input_kind)


def modal_tf(model: ModalModel, i_in: int = 0, i_out: int = 0) -> ct.TransferFunction:
    """The exact continuous transfer function ``output i_out / input i_in`` of ``model``."""
    return model.transfer_function(i_in, i_out)


def resonance(freq_hz: float, zeta: float, gain: float, kind: str = "acceleration"):
    """One mode ``gain s^p / (s^2 + 2 zeta w s + w^2)`` (``p`` 2, 1, 0 for acceleration,
    velocity, displacement)."""
    w = 2 * np.pi * freq_hz
    p = {"acceleration": 2, "velocity": 1, "displacement": 0}[kind]
    return ct.tf(gain * np.eye(1, p + 1, 0).ravel(), [1.0, 2 * zeta * w, w * w])


@dataclass(frozen=True)
class MeasuredIdent:
    """What synth reads of the identification of imported data (see the module docstring)."""

    fs_hz: float
    axes: tuple
    F_ba: tuple
    freq_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    models: dict
    units: dict = field(default_factory=dict)
    path: object = "machine.h5"
    source: str = "import"

    @property
    def loop_input(self):
        return list(range(len(self.axes)))

    @property
    def loop_output(self):
        return list(range(len(self.axes)))

    @property
    def q_config_rad(self):
        return np.zeros((self.H.shape[0], 0))

    def unit(self, loop):
        return self.units.get(loop, "(m/s^2)/N")

    def frf(self, config, loop, channel=None):
        i = self.axes.index(loop)
        return self.H[config, i, i]

    def frd(self, config, loop, channel=None):
        return ct.frd(self.frf(config, loop), 2 * np.pi * self.freq_hz)


def modal_identification(G_true, fs_hz: float, *, loop: str = "tip", G_measured=(),
                         W_m=None, band_rel=(10.0 / 28.0, 60.0 / 28.0), mode_hz=None,
                         f_max_hz=None, n_lines: int = 2000, unit="(m/s^2)/N"):
    """An identification of one loop: ``G_true`` as nominal model and fit, the measured FRFs
    ``G_measured`` (default: ``G_true`` itself, one configuration) exactly on the lines (the
    response of their zero-order-hold discretisation, as sampled data give it), a band-pass centred on ``mode_hz`` (default: the lowest mode of ``G_true``) and
    ``W_m`` (default: 5 % at low frequency rising to 100 % at half the sampling rate)."""
    G_true = ct.tf(G_true)
    if mode_hz is None:
        p = G_true.poles()
        mode_hz = float(np.min(np.abs(p[p.imag > 0]))) / (2 * np.pi)
    measured = list(G_measured) or [G_true]
    f_max_hz = 0.45 * fs_hz if f_max_hz is None else f_max_hz
    f = np.linspace(1.0, f_max_hz, n_lines)
    H = np.zeros((len(measured), 1, 1, f.size), complex)
    for c, G in enumerate(measured):  # what a perfect estimator recovers from ZOH samples
        G_d = ct.c2d(ct.ss(G), 1.0 / fs_hz, "zoh")
        H[c, 0, 0] = np.asarray(G_d(np.exp(2j * np.pi * f / fs_hz))).reshape(-1)
    if W_m is None:
        wc = 2 * np.pi * 0.5 * fs_hz
        W_m = ct.tf([1.0 / wc, 0.05], [1.0 / (20 * wc), 1.0])
    filt = accelerometer_bandpass(8, (band_rel[0] * mode_hz, band_rel[1] * mode_hz), fs_hz,
                                  highpass_hz=0.1 * mode_hz)
    b, a = filt["b"], filt["a"]
    model = IdentAxis(G_nom=G_true, W_m=ct.tf(W_m), fits=[G_true] * len(measured),
                      modal_freq_hz=np.array([[mode_hz]]), modal_zeta=np.array([[0.01]]),
                      fit_error_db=None)
    return MeasuredIdent(fs_hz=float(fs_hz), axes=(loop,), F_ba=(b, a), freq_hz=f, H=H,
                         coherence=np.full(H.shape, 0.99), models={loop: model},
                         units={loop: unit})
