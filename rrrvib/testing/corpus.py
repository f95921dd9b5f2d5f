"""Synthetic "other machines": modal models, exact experiments, the files engineers write.

A corpus case is a lightly damped modal structure (2-8 modes between 40 and 400 Hz,
ζ 0.001-0.01) driven by one or two force or torque inputs and seen by one or many sensors
(acceleration, velocity, displacement or a dimensionless sensor such as a strain gauge),
sampled at 1000, 1024, 2000 or 5000 Hz. Everything follows from an integer seed.

- :class:`ModalModel` -- the structure; exact continuous and zero-order-hold FRFs, and an exact
  ZOH simulation (each mode's 2x2 discrete system in its eigen-coordinates; periodic inputs
  start in their periodic steady state).
- :func:`multisine`, :func:`periodic_sweep` -- one period of a periodic excitation on chosen
  DFT lines (random phase, optionally odd lines only) or a linear sweep.
- :func:`make_case`, :func:`random_case`, :data:`CASES` -- a full experiment with its truth.
- :func:`write_case` -- the record in one of :data:`FORMATS` (headerless text, CSV, tab- or
  whitespace-separated with ``#``/``%`` comments, CRLF, BOM, ``.mat`` v5 and v7.3, ``.npy``,
  ``.npz``) and ``<stem>.truth.json`` / ``<stem>.truth.npz`` beside it.

``python -m rrrvib.testing.corpus DIR`` writes every case of :data:`CASES` into ``DIR``.

Notes
-----
The simulation is the exact discretisation of the continuous model for a zero-order-hold
input, so the frequency response a perfect estimator recovers from the samples is
:meth:`ModalModel.frf_zoh` (the continuous response :meth:`ModalModel.frf` differs from it by
the hold, a few per cent near Nyquist). Poles map as ``z = exp(s / fs)``, so the modes and
damping ratios of the truth are those of both.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import cont2discrete, lfilter

from ..kinds import INPUT_KINDS as INPUT_UNITS  # input kind -> unit
from ..kinds import OUTPUT_KINDS as OUTPUT_UNITS  # output kind -> unit (per newton)

__all__ = [
    "ModalModel", "Case", "multisine", "periodic_sweep", "random_model", "make_case",
    "random_case", "write_case", "write_corpus", "CASES", "FORMATS", "SAMPLE_RATES_HZ",
]

#: Sampling rates of the corpus [Hz].
SAMPLE_RATES_HZ = (1000.0, 1024.0, 2000.0, 5000.0)

_DERIVATIVE = {"displacement": 0, "sensor": 0, "velocity": 1, "acceleration": 2}


@dataclass(frozen=True)
class ModalModel:
    """A modal structure ``q_k'' + 2 ζ_k ω_k q_k' + ω_k² q_k = Σ_i phi_in[k, i] u_i``.

    Parameters
    ----------
    freq_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies [Hz].
    zeta : ndarray, shape (n_modes,)
        Damping ratios.
    phi_in : ndarray, shape (n_modes, n_in)
        Modal participation of each input.
    phi_out : ndarray, shape (n_modes, n_out)
        Mode shape at each sensor.
    output_kind : tuple of str
        ``"acceleration"``, ``"velocity"``, ``"displacement"`` or ``"sensor"`` per output; output
        ``o`` is ``output_gain[o] * Σ_k phi_out[k, o] d^p q_k / dt^p`` with ``p`` = 2, 1, 0, 0.
    output_gain : ndarray, shape (n_out,)
        Sensor sensitivity (1 for physical units; a strain-like gain for ``"sensor"``).
    input_kind : str
        ``"force"`` or ``"torque"`` (all inputs of one model are of one kind).
    """

    freq_hz: np.ndarray
    zeta: np.ndarray
    phi_in: np.ndarray
    phi_out: np.ndarray
    output_kind: tuple
    output_gain: np.ndarray
    input_kind: str = "force"

    @property
    def n_in(self) -> int:
        return self.phi_in.shape[1]

    @property
    def n_out(self) -> int:
        return self.phi_out.shape[1]

    @property
    def poles_rad_s(self) -> np.ndarray:
        """The poles of the upper half plane, ``-ζω + jω sqrt(1 - ζ²)`` [rad/s]."""
        w = 2 * np.pi * self.freq_hz
        return -self.zeta * w + 1j * w * np.sqrt(1 - self.zeta ** 2)

    def _mode_ss(self, k: int):
        """Continuous ``(A, B, C, D)`` of mode ``k``; the state is ``(q_k, q_k')``."""
        w = 2 * np.pi * self.freq_hz[k]
        z = self.zeta[k]
        a = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
        b = np.vstack((np.zeros(self.n_in), self.phi_in[k]))
        c = np.zeros((self.n_out, 2))
        d = np.zeros((self.n_out, self.n_in))
        for o, kind in enumerate(self.output_kind):
            g = self.output_gain[o] * self.phi_out[k, o]
            p = _DERIVATIVE[kind]
            if p == 2:
                c[o] = g * a[1]
                d[o] = g * self.phi_in[k]
            else:
                c[o, p] = g
        return a, b, c, d

    def transfer_function(self, i_in: int = 0, i_out: int = 0):
        """The exact continuous ``control.TransferFunction`` output ``i_out`` / input
        ``i_in`` (the modes in parallel, each its :meth:`_mode_ss`)."""
        import control as ct

        out = None
        for k in range(self.freq_hz.size):
            a, b, c, d = self._mode_ss(k)
            sec = ct.ss(a, b[:, [i_in]], c[[i_out]], d[[i_out]][:, [i_in]])
            out = sec if out is None else ct.parallel(out, sec)
        return ct.tf(ct.minreal(out, verbose=False))

    def frf(self, f_hz) -> np.ndarray:
        """Continuous frequency response, shape ``(nf, n_out, n_in)``."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)[:, None]
        w = 2 * np.pi * self.freq_hz[None, :]
        q = 1.0 / (w * w + 2 * self.zeta[None, :] * w * s + s * s)  # (nf, n_modes)
        p = np.array([_DERIVATIVE[k] for k in self.output_kind])
        out = (self.output_gain[None, :, None] * s[:, :, None] ** p[None, :, None]
               * np.einsum("fk,ko,ki->foi", q, self.phi_out, self.phi_in))
        return out if out.ndim == 3 else out[..., None]

    def discretize(self, fs_hz: float):
        """Exact ZOH discretisation per mode: list of ``(Ad, Bd, C, D)``, ``Ad`` 2x2."""
        return [cont2discrete(self._mode_ss(k), 1.0 / fs_hz, method="zoh")[:4]
                for k in range(self.freq_hz.size)]

    def frf_zoh(self, f_hz, fs_hz: float) -> np.ndarray:
        """Frequency response of the ZOH-sampled model at ``z = exp(j 2π f / fs)``.

        Returns
        -------
        ndarray, shape (nf, n_out, n_in)
            What an exact estimator recovers from the sampled input and output.
        """
        z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) / fs_hz)
        h = np.zeros((z.size, self.n_out, self.n_in), dtype=complex)
        for ad, bd, c, d in self.discretize(fs_hz):
            m = z[:, None, None] * np.eye(2)[None] - ad[None]
            h += c[None] @ np.linalg.solve(m, np.broadcast_to(bd, (z.size,) + bd.shape)) + d[None]
        return h

    def simulate(self, u, fs_hz: float, *, periodic: int | None = None) -> np.ndarray:
        """Exact response to the ZOH input ``u`` (shape ``(n, n_in)``), from rest.

        Parameters
        ----------
        u : array_like, shape (n, n_in)
            Input samples, held constant over each sample interval.
        fs_hz : float
            Sampling rate [Hz].
        periodic : int, optional
            Period in samples of ``u``; the simulation starts in the periodic steady state
            (every period of the output is the same to rounding).

        Returns
        -------
        ndarray, shape (n, n_out)
        """
        u = np.asarray(u, dtype=float)
        n = u.shape[0]
        y = np.zeros((n, self.n_out))
        for ad, bd, c, d in self.discretize(fs_hz):
            lam, v = np.linalg.eig(ad)
            s = (np.linalg.solve(v, bd) @ u.T)  # (2, n) forcing in eigen-coordinates
            z = np.empty((2, n), dtype=complex)
            for j in range(2):
                a = [1.0, -lam[j]]
                z0 = 0.0
                if periodic is not None:
                    # zero-state response over one period, then z0 = z_N / (1 - λ^N)
                    zs = lfilter([0.0, 1.0], a, s[j, :periodic])
                    z_n = lam[j] * zs[-1] + s[j, periodic - 1]
                    z0 = z_n / (1.0 - lam[j] ** periodic)
                z[j] = lfilter([0.0, 1.0], a, s[j], zi=[z0])[0]
            x = np.real(v @ z)  # (2, n)
            y += (c @ x).T + u @ d.T
        return y


def random_model(rng: np.random.Generator, *, n_modes: int | None = None, n_in: int = 1,
                 n_out: int = 1, output_kind=None, input_kind: str = "force",
                 f_range_hz=(40.0, 400.0), zeta_range=(0.001, 0.01)) -> ModalModel:
    """A modal model with modes log-uniform in ``f_range_hz``, at least 4 % apart.

    ``output_kind`` is one kind for every output or a sequence of kinds; by default all
    outputs are accelerations.
    """
    n_modes = int(rng.integers(2, 9)) if n_modes is None else int(n_modes)
    lo, hi = np.log(f_range_hz[0]), np.log(f_range_hz[1])
    while True:
        f = np.sort(np.exp(rng.uniform(lo, hi, n_modes)))
        if n_modes < 2 or np.min(np.diff(f) / f[:-1]) > 0.04:
            break
    zeta = np.exp(rng.uniform(np.log(zeta_range[0]), np.log(zeta_range[1]), n_modes))
    phi_in = rng.uniform(0.3, 1.0, (n_modes, n_in)) * rng.choice([-1.0, 1.0], (n_modes, n_in))
    phi_out = rng.uniform(0.3, 1.0, (n_modes, n_out)) * rng.choice([-1.0, 1.0], (n_modes, n_out))
    if output_kind is None:
        output_kind = "acceleration"
    kinds = (output_kind,) * n_out if isinstance(output_kind, str) else tuple(output_kind)
    if len(kinds) != n_out or any(k not in OUTPUT_UNITS for k in kinds):
        raise ValueError(f"output_kind must be one of {sorted(OUTPUT_UNITS)} per output")
    if input_kind not in INPUT_UNITS:
        raise ValueError(f"input_kind must be one of {sorted(INPUT_UNITS)}")
    # a dimensionless sensor reads about 1e-6 (micro-strain scale) per unit displacement
    gain = np.array([1e3 if k == "sensor" else 1.0 for k in kinds])
    return ModalModel(f, zeta, phi_in, phi_out, kinds, gain, input_kind)


def multisine(n_period: int, lines, rng: np.random.Generator, *, rms: float = 1.0) -> np.ndarray:
    """One period of a random-phase multisine with flat amplitude on DFT ``lines``.

    Parameters
    ----------
    n_period : int
        Period [samples].
    lines : array_like of int
        Excited DFT lines ``k`` (frequency ``k fs / n_period``), ``0 < k < n_period / 2``.
    rng : numpy.random.Generator
        Source of the phases.
    rms : float
        RMS value of the result.

    Returns
    -------
    ndarray, shape (n_period,)
    """
    lines = np.asarray(lines, dtype=int)
    spec = np.zeros(n_period // 2 + 1, dtype=complex)
    spec[lines] = np.exp(2j * np.pi * rng.uniform(size=lines.size))
    x = np.fft.irfft(spec, n_period)
    return x * (rms / np.sqrt(np.mean(x * x)))


def periodic_sweep(n_period: int, k_lo: int, k_hi: int, *, rms: float = 1.0) -> np.ndarray:
    """One period of a linear sweep from line ``k_lo`` to ``k_hi`` (a periodic chirp).

    The instantaneous frequency rises from ``k_lo fs / N`` to ``k_hi fs / N``; ``k_hi - k_lo``
    is made even so that the phase closes on a multiple of 2π at the end of the period.
    """
    if (k_hi - k_lo) % 2:
        k_hi += 1
    t = np.arange(n_period) / n_period
    x = np.sin(2 * np.pi * (k_lo * t + 0.5 * (k_hi - k_lo) * t * t))
    return x * (rms / np.sqrt(np.mean(x * x)))


@dataclass
class Case:
    """One simulated experiment and its truth.

    ``u`` has shape ``(n_exp, n, n_in)`` and ``y`` ``(n_exp, n, n_out)`` (noisy; ``y_clean``
    without the sensor noise). For periodic excitation ``period`` is the period in samples,
    ``lines`` the excited DFT lines of one period (``f = lines fs / period``); for random
    excitation both are ``None``.
    """

    name: str
    seed: int
    model: ModalModel
    fs_hz: float
    excitation: str
    u: np.ndarray
    y: np.ndarray
    y_clean: np.ndarray
    period: int | None = None
    n_periods: int | None = None
    lines: np.ndarray | None = None
    mimo_design: str | None = None
    noise_rel: float = 0.0
    input_names: list = field(default_factory=list)
    output_names: list = field(default_factory=list)

    def truth(self) -> dict:
        """The JSON-able truth of the case (modes, damping, names, units, excitation)."""
        m = self.model
        return {
            "name": self.name, "seed": self.seed, "fs_hz": self.fs_hz,
            "n_samples": int(self.u.shape[1]), "n_experiments": int(self.u.shape[0]),
            "excitation": self.excitation, "mimo_design": self.mimo_design,
            "period_samples": self.period, "n_periods": self.n_periods,
            "excited_lines": None if self.lines is None else [int(k) for k in self.lines],
            "noise_rel": self.noise_rel,
            "modes_hz": m.freq_hz.tolist(), "zeta": m.zeta.tolist(),
            "inputs": [{"name": nm, "kind": m.input_kind, "unit": INPUT_UNITS[m.input_kind]}
                       for nm in self.input_names],
            "outputs": [{"name": nm, "kind": k, "unit": OUTPUT_UNITS[k]}
                        for nm, k in zip(self.output_names, m.output_kind)],
        }

    def frf_lines(self):
        """``f_hz, H`` of the truth on the excited lines (periodic) or the 1 Hz grid (random)."""
        if self.lines is not None:
            f = self.lines * self.fs_hz / self.period
        else:
            f = np.arange(1.0, self.fs_hz / 2)
        return f, self.model.frf_zoh(f, self.fs_hz)


EXCITATIONS = ("random", "multisine", "odd_multisine", "sweep")


def _default_names(model: ModalModel):
    pre = "torque" if model.input_kind == "torque" else "force"
    ins = [pre] if model.n_in == 1 else [f"{pre}{i + 1}" for i in range(model.n_in)]
    short = {"acceleration": "accel", "velocity": "vel", "displacement": "disp", "sensor": "strain"}
    outs = [short[k] if model.n_out == 1 else f"{short[k]}{o + 1}"
            for o, k in enumerate(model.output_kind)]
    return ins, outs


def make_case(seed: int, *, name: str | None = None, fs_hz: float = 1000.0,
              excitation: str = "multisine", n_samples: int = 8192, period: int | None = 1024,
              n_in: int = 1, n_out: int = 1, n_modes: int | None = None, output_kind=None,
              input_kind: str = "force", noise_rel: float = 0.0, mimo_design: str = "hadamard",
              band_hz=None, model: ModalModel | None = None) -> Case:
    """Simulate one experiment.

    Parameters
    ----------
    seed : int
        Seeds the model (unless ``model`` is given), the excitation and the noise.
    fs_hz : float
        Sampling rate [Hz].
    excitation : {"random", "multisine", "odd_multisine", "sweep"}
        White Gaussian noise; a random-phase multisine on every line of ``band_hz``; the same on
        odd lines only (an anti-periodic signal over half a period); a periodic linear sweep.
    n_samples : int
        Samples per experiment (a whole number of periods for periodic excitation).
    period : int
        Period [samples] for periodic excitation.
    n_in, n_out, n_modes, output_kind, input_kind
        The structure (see :func:`random_model`).
    noise_rel : float
        Sensor noise: white, standard deviation ``noise_rel`` times each output's RMS.
    mimo_design : {"hadamard", "zippered"}
        With two inputs and periodic excitation: two experiments with input signs
        ``[[1, 1], [1, -1]]``, or one experiment whose inputs excite interleaved lines.
        Random excitation with several inputs uses independent noises in one experiment.
    band_hz : (float, float), optional
        Excited band (default 20 Hz to 0.45 fs for periodic excitation).
    """
    if excitation not in EXCITATIONS:
        raise ValueError(f"excitation must be one of {EXCITATIONS}, got {excitation!r}")
    rng = np.random.default_rng(seed)
    if model is None:
        model = random_model(rng, n_modes=n_modes, n_in=n_in, n_out=n_out,
                             output_kind=output_kind, input_kind=input_kind)
    n_in = model.n_in
    lines = None
    n_periods = None
    design = None
    if excitation == "random":
        period = None
        u = rng.standard_normal((1, n_samples, n_in))
    else:
        if n_samples % period:
            raise ValueError(f"n_samples={n_samples} is not a whole number of periods of {period}")
        n_periods = n_samples // period
        lo, hi = band_hz if band_hz is not None else (20.0, 0.45 * fs_hz)
        k_lo = max(1, int(np.ceil(lo * period / fs_hz)))
        k_hi = int(np.floor(hi * period / fs_hz))
        if excitation == "sweep":
            one = np.stack([np.roll(periodic_sweep(period, k_lo, k_hi), i * period // (2 * n_in))
                            for i in range(n_in)], axis=1)
            spec = np.abs(np.fft.rfft(one, axis=0))
            power = spec.max(axis=1) ** 2
            lines = np.flatnonzero(power >= 1e-3 * power.max())  # within 30 dB of the peak
            lines = lines[lines > 0]
            design = None if n_in == 1 else "hadamard"
            signs = _hadamard(n_in)
            u1 = [one * signs[e][None, :] for e in range(signs.shape[0])]
        else:
            lines = np.arange(k_lo, k_hi + 1)
            if excitation == "odd_multisine":
                lines = lines[lines % 2 == 1]
            if n_in == 1:
                u1 = [multisine(period, lines, rng)[:, None]]
            elif mimo_design == "zippered":
                design = "zippered"
                u1 = [np.stack([multisine(period, lines[i::n_in], rng) for i in range(n_in)],
                               axis=1)]
            elif mimo_design == "hadamard":
                design = "hadamard"
                one = np.stack([multisine(period, lines, rng) for _ in range(n_in)], axis=1)
                signs = _hadamard(n_in)
                u1 = [one * signs[e][None, :] for e in range(signs.shape[0])]
            else:
                raise ValueError(f"mimo_design must be 'hadamard' or 'zippered', got {mimo_design!r}")
        u = np.stack([np.tile(p, (n_periods, 1)) for p in u1])
    y_clean = np.stack([model.simulate(ue, fs_hz, periodic=period) for ue in u])
    scale = noise_rel * np.sqrt(np.mean(y_clean ** 2, axis=(0, 1)))
    y = y_clean + scale[None, None, :] * rng.standard_normal(y_clean.shape)
    ins, outs = _default_names(model)
    return Case(name or f"case{seed}", seed, model, float(fs_hz), excitation, u, y, y_clean,
                period, n_periods, lines, design, noise_rel, ins, outs)


def _hadamard(n: int) -> np.ndarray:
    if n == 1:
        return np.ones((1, 1))
    if n == 2:
        return np.array([[1.0, 1.0], [1.0, -1.0]])
    raise ValueError(f"{n} simultaneous inputs: the corpus designs experiments for 1 or 2")


def random_case(seed: int, **overrides) -> Case:
    """A case with every choice (rate, excitation, inputs, outputs, length) drawn from ``seed``."""
    rng = np.random.default_rng([seed, 1])
    fs = float(rng.choice(SAMPLE_RATES_HZ))
    exc = str(rng.choice(EXCITATIONS))
    period = int(rng.choice([1024, 2048, 4096])) if exc != "random" else None
    n = (period or 1024) * int(rng.integers(1, 9))
    kw = dict(fs_hz=fs, excitation=exc, period=period, n_samples=max(n, 1024),
              n_in=int(rng.choice([1, 1, 2])), n_out=int(rng.choice([1, 3, 8])),
              input_kind=str(rng.choice(list(INPUT_UNITS))),
              output_kind=str(rng.choice(list(OUTPUT_UNITS))),
              noise_rel=float(rng.choice([0.0, 0.01, 0.05])))
    kw.update(overrides)
    return make_case(seed, **kw)


# --------------------------------------------------------------------------------------------
# Files

#: File formats of :func:`write_case`: name -> (suffix, description).
FORMATS = {
    "txt": (".txt", "headerless, whitespace separated"),
    "csv": (".csv", "comma separated, header line"),
    "tsv": (".dat", "tab separated, '#' comment lines, header line"),
    "asc": (".asc", "whitespace separated, '%' comment lines, no header"),
    "mat5": (".mat", "MATLAB v5, one variable per signal"),
    "mat5_matrix": (".mat", "MATLAB v5, one matrix 'data' and a cell 'columns'"),
    "mat73": (".mat", "MATLAB v7.3 (HDF5), one variable per signal"),
    "mat73_matrix": (".mat", "MATLAB v7.3 (HDF5), one matrix 'data' and a char matrix 'columns'"),
    "npy": (".npy", "one 2-D array, samples x columns"),
    "npz": (".npz", "one array per signal"),
}


def write_case(case: Case, directory, fmt: str = "csv", *, time_column: bool = True,
               time_digits: int = 9, crlf: bool = False, bom: bool = False,
               stem: str | None = None) -> list[Path]:
    """Write ``case`` as test engineers do; one file per experiment, truth beside it.

    Parameters
    ----------
    case : Case
    directory : path-like
        Created if missing.
    fmt : str
        A key of :data:`FORMATS`.
    time_column : bool
        Write a first column ``t`` [s] (``arange(n) / fs``).
    time_digits : int
        Significant digits of the time column in text files (9 keeps it uniform at
        1e5 samples; 6 does not).
    crlf, bom : bool
        Text files: Windows line ends; a UTF-8 byte-order mark.
    stem : str, optional
        File stem (default the case name); experiment ``e`` of several gets ``_exp<e+1>``.

    Returns
    -------
    list of Path
        The data files (truth files ``<stem>.truth.json`` and ``<stem>.truth.npz`` are
        written too, once per case).
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {sorted(FORMATS)}, got {fmt!r}")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    stem = stem or case.name
    suffix = FORMATS[fmt][0]
    names = (["t"] if time_column else []) + case.input_names + case.output_names
    paths = []
    for e in range(case.u.shape[0]):
        n = case.u.shape[1]
        cols = ([np.arange(n) / case.fs_hz] if time_column else []) + \
            [case.u[e, :, i] for i in range(case.model.n_in)] + \
            [case.y[e, :, o] for o in range(case.model.n_out)]
        data = np.column_stack(cols)
        path = directory / (stem + (f"_exp{e + 1}" if case.u.shape[0] > 1 else "") + suffix)
        _WRITERS[fmt](path, names, data, case, time_column=time_column,
                      time_digits=time_digits, crlf=crlf, bom=bom)
        paths.append(path)
    truth = case.truth()
    truth.update(format=fmt, format_description=FORMATS[fmt][1], columns=names,
                 files=[p.name for p in paths], time_column=time_column)
    (directory / f"{stem}.truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    f, h = case.frf_lines()
    np.savez(directory / f"{stem}.truth.npz", f_hz=f, H=h, H_continuous=case.model.frf(f),
             modes_hz=case.model.freq_hz, zeta=case.model.zeta)
    return paths


def _text(path, names, data, case, *, sep, header, comment, time_column, time_digits,
          crlf, bom):
    lines = []
    if comment:
        m = case.model
        lines += [f"{comment} {case.name}: {case.excitation} excitation, fs = {case.fs_hz:g} Hz",
                  f"{comment} inputs {', '.join(case.input_names)} [{INPUT_UNITS[m.input_kind]}]",
                  f"{comment} outputs {', '.join(case.output_names)}"]
    if header:
        lines.append(sep.join(names))
    fmts = ([f"%.{time_digits}g"] if time_column else []) + ["%.9g"] * (len(names) - time_column)
    lines += [sep.join(f % v for f, v in zip(fmts, row)) for row in data]
    eol = "\r\n" if crlf else "\n"
    text = eol.join(lines) + eol
    path.write_bytes(("\ufeff" if bom else "").encode() + text.encode("utf-8"))


def _mat5(path, names, data, case, *, matrix, **_):
    from scipy.io import savemat

    if matrix:
        savemat(path, {"data": data, "columns": np.array(names, dtype=object),
                       "fs": case.fs_hz}, oned_as="column")
    else:
        savemat(path, {nm: data[:, i] for i, nm in enumerate(names)} | {"fs": case.fs_hz},
                oned_as="column")


_MAT73_HEADER = (b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Tue Dec 15 10:00:00 2026 "
                 b"HDF5 schema 1.00 .")


def _mat73(path, names, data, case, *, matrix, **_):
    """MATLAB's v7.3 layout: 512-byte user block with the MAT header, column-major arrays.

    A MATLAB ``n x k`` double is an HDF5 dataset of shape ``(k, n)`` with the attribute
    ``MATLAB_class = "double"``; a char matrix is ``uint16`` with ``MATLAB_class = "char"``.
    """
    import h5py

    def put_double(f, name, value):
        arr = np.atleast_2d(np.asarray(value, dtype=float))
        ds = f.create_dataset(name, data=arr)
        ds.attrs["MATLAB_class"] = np.bytes_("double")

    with h5py.File(path, "w", userblock_size=512) as f:
        if matrix:
            put_double(f, "data", data.T)  # MATLAB n x k -> HDF5 (k, n)
            width = max(len(s) for s in names)
            chars = np.array([[ord(c) for c in s.ljust(width)] for s in names], dtype=np.uint16)
            ds = f.create_dataset("columns", data=chars.T)  # MATLAB k x width -> (width, k)
            ds.attrs["MATLAB_class"] = np.bytes_("char")
            ds.attrs["MATLAB_int_decode"] = np.int32(2)
        else:
            for i, nm in enumerate(names):
                put_double(f, nm, data[:, i][None, :])  # MATLAB n x 1 -> HDF5 (1, n)
        put_double(f, "fs", [[case.fs_hz]])
    header = _MAT73_HEADER.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    with open(path, "r+b") as fh:
        fh.write(header.ljust(512, b"\x00"))


def _npy(path, names, data, case, **_):
    np.save(path, data)


def _npz(path, names, data, case, **_):
    np.savez(path, **{nm: data[:, i] for i, nm in enumerate(names)}, fs=case.fs_hz)


def _text_writer(sep, header, comment):
    return lambda path, names, data, case, **kw: _text(
        path, names, data, case, sep=sep, header=header, comment=comment, **kw)


_WRITERS = {
    "txt": _text_writer(" ", False, None),
    "csv": _text_writer(",", True, None),
    "tsv": _text_writer("\t", True, "#"),
    "asc": _text_writer("  ", False, "%"),
    "mat5": lambda *a, **kw: _mat5(*a, matrix=False, **kw),
    "mat5_matrix": lambda *a, **kw: _mat5(*a, matrix=True, **kw),
    "mat73": lambda *a, **kw: _mat73(*a, matrix=False, **kw),
    "mat73_matrix": lambda *a, **kw: _mat73(*a, matrix=True, **kw),
    "npy": _npy,
    "npz": _npz,
}


#: Representative cases: name -> (make_case keywords, write_case keywords).
CASES = {
    "siso_random_csv": (dict(seed=101, fs_hz=1000.0, excitation="random", n_samples=32768,
                             noise_rel=0.01), dict(fmt="csv")),
    "siso_multisine_txt": (dict(seed=102, fs_hz=1024.0, excitation="multisine", period=1024,
                                n_samples=8192, noise_rel=0.01), dict(fmt="txt", time_column=False)),
    "siso_odd_torque_vel_mat5": (dict(seed=103, fs_hz=2000.0, excitation="odd_multisine",
                                      period=2048, n_samples=16384, input_kind="torque",
                                      output_kind="velocity", noise_rel=0.01), dict(fmt="mat5")),
    "siso_sweep_strain_tsv": (dict(seed=104, fs_hz=5000.0, excitation="sweep", period=4096,
                                   n_samples=32768, output_kind="sensor", noise_rel=0.02),
                              dict(fmt="tsv", crlf=True, bom=True)),
    "siso_short_random_asc": (dict(seed=105, fs_hz=1000.0, excitation="random", n_samples=1024,
                                   noise_rel=0.01), dict(fmt="asc", time_column=False)),
    "mimo2x8_hadamard_mat73": (dict(seed=106, fs_hz=2000.0, excitation="multisine", period=2048,
                                    n_samples=16384, n_in=2, n_out=8, noise_rel=0.01),
                               dict(fmt="mat73_matrix")),
    "mimo2x2_zippered_npz": (dict(seed=107, fs_hz=1024.0, excitation="multisine", period=2048,
                                  n_samples=16384, n_in=2, n_out=2, mimo_design="zippered",
                                  noise_rel=0.01), dict(fmt="npz")),
    "siso_random_disp_npy": (dict(seed=108, fs_hz=5000.0, excitation="random", n_samples=65536,
                                  output_kind="displacement", noise_rel=0.02), dict(fmt="npy")),
    "siso_multisine_mat5_matrix": (dict(seed=109, fs_hz=1000.0, excitation="multisine",
                                        period=1000, n_samples=10000, noise_rel=0.005),
                                   dict(fmt="mat5_matrix")),
    "siso_random_csv_6digits": (dict(seed=110, fs_hz=1024.0, excitation="random",
                                     n_samples=20000, noise_rel=0.01),
                                dict(fmt="csv", time_digits=6)),
    "mimo2x8_random_mat73": (dict(seed=111, fs_hz=2000.0, excitation="random", n_samples=65536,
                                  n_in=2, n_out=8, noise_rel=0.01), dict(fmt="mat73")),
}


def write_corpus(directory, names=None) -> dict:
    """Write the cases ``names`` (default all of :data:`CASES`); returns name -> data files."""
    out = {}
    for nm in names or CASES:
        case_kw, write_kw = CASES[nm]
        out[nm] = write_case(make_case(name=nm, **case_kw), directory, **write_kw)
    return out


if __name__ == "__main__":  # pragma: no cover - exercised by hand
    if len(sys.argv) != 2:
        sys.exit("usage: python -m rrrvib.testing.corpus DIR")
    for nm, paths in write_corpus(sys.argv[1]).items():
        print(nm, " ".join(p.name for p in paths))
