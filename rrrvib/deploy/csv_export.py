"""CSV tables of a synth artifact for spreadsheets: measured FRFs and models' responses.

Every table has one header row; each column is named ``<quantity> [<unit>]``. Phases are in
degrees: wrapped to (-180, 180] for the measured FRFs (noise makes unwrapping them
arbitrary), unwrapped along frequency for the models. Magnitudes are in dB re the unit
named in the header.

Files:

- ``configurations.csv``: index and joint angles of each measured configuration;
- ``frf_config_<NN>.csv``: per configuration ``NN`` (from 00), the FRF of every force axis to
  every accelerometer channel (magnitude, phase, coherence) on the measured lines;
- ``models_<axis>.csv``: per compensated axis, on a logarithmic grid up to Nyquist, the
  nominal model ``G_nom`` and each configuration's fit (from the identification the synth
  file records, as validate reads it), the uncertainty bound ``W_m``, the
  weights ``W_p``, ``W_u``, ``W_t``, the bandpass ``F``, the compensator ``C``, the loop
  ``L = P C F`` on the ZOH-discretised nominal plant and the sensitivity ``S = 1 / (1 + L)``.
"""

from __future__ import annotations

import io

import numpy as np
import control as ct

from ..analysis.freqresp import freqresp_points
from ..analysis.loop import loop_points
from .source import design_dict, identification, stored_compensator
from ..validate.experiments import AXIS_INDEX

__all__ = ["N_MODEL_POINTS", "csv_text", "table_names", "csv_tables", "model_responses"]

#: points of the models' logarithmic frequency grid
N_MODEL_POINTS = 1000
_CHANNELS = tuple(AXIS_INDEX)  # accelerometer channels x, y, z
_ACCEL_PER_FORCE = "dB re 1 (m/s^2)/N"


def csv_text(columns: dict, fmt: str = "%.9g") -> str:
    """CSV text: a header of the ``columns`` keys, then their equal-length values by row."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], float) for n in names])
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt=fmt)
    return buf.getvalue()


def _mag_db(h) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(h))


def _bode_columns(name: str, unit_db: str, h, *, unwrap: bool) -> dict:
    phase = np.angle(h)
    return {f"|{name}| [{unit_db}]": _mag_db(h),
            f"phase {name} [deg]": np.degrees(np.unwrap(phase) if unwrap else phase)}


def table_names(art, ident) -> list[str]:
    """The file names :func:`csv_tables` writes for ``art`` and its identification ``ident``."""
    n_cfg = int(np.shape(ident.get("q_config_rad"))[0])
    axes = [str(a) for a in np.atleast_1d(art.get("axes"))]
    return (["configurations.csv"] + [f"frf_config_{i:02d}.csv" for i in range(n_cfg)]
            + [f"models_{a}.csv" for a in axes])


def _frf_tables(ident) -> dict:
    f = np.asarray(ident.get("frf/freq_hz"), float)
    H, coh = ident.get("frf/H"), ident.get("frf/coherence")
    forces = [str(a) for a in np.atleast_1d(ident.get("axes"))]
    q = np.asarray(ident.get("q_config_rad"), float)
    tables = {"configurations.csv": csv_text(
        {"configuration [index]": np.arange(q.shape[0]), "q1 [rad]": q[:, 0], "q2 [rad]": q[:, 1],
         "q3 [rad]": q[:, 2]}, fmt="%.12g")}
    for i in range(q.shape[0]):
        cols = {"freq [Hz]": f}
        for j, fa in enumerate(forces):
            for k, ch in enumerate(_CHANNELS):
                h = np.asarray(H[i, j, k])
                cols.update(_bode_columns(f"H f{fa}->a{ch}", _ACCEL_PER_FORCE, h, unwrap=False))
                cols[f"coherence f{fa}->a{ch} [1]"] = np.asarray(coh[i, j, k], float)
        tables[f"frf_config_{i:02d}.csv"] = csv_text(cols, fmt="%.7g")
    return tables


def _fits(ident, axis: str) -> list:
    """Each configuration's fitted model of ``axis`` in the identification ``ident``."""
    return [ct.tf(n, d) for n, d in zip(ident.get(f"fit/{axis}/num"), ident.get(f"fit/{axis}/den"))]


def model_responses(G_nom, W_m, weights: dict, F_d, C_d, K_impl, P_d, fits=(),
                    n_points: int = N_MODEL_POINTS):
    """Columns of the models' frequency responses (see the module docstring).

    Parameters
    ----------
    G_nom, W_m : control LTI
        Continuous nominal model [(m/s^2)/N] and uncertainty bound [1].
    weights : dict
        ``W_p``, ``W_u``, ``W_t`` (continuous), each optional.
    F_d, C_d, K_impl, P_d : control.StateSpace
        Discrete bandpass, compensator, implemented compensator ``-C F`` and ZOH nominal
        plant at one sample time.
    fits : sequence of control LTI
        Continuous fits per configuration.
    """
    dt = float(C_d.dt)
    f = np.geomspace(0.5, 0.499 / dt, n_points)
    L = loop_points(freqresp_points(P_d, f), f, K_impl)
    cols = {"freq [Hz]": f}
    cols.update(_bode_columns("G_nom", _ACCEL_PER_FORCE, freqresp_points(ct.ss(G_nom), f),
                              unwrap=True))
    for i, G in enumerate(fits):
        cols.update(_bode_columns(f"fit_{i:02d}", _ACCEL_PER_FORCE,
                                  freqresp_points(ct.ss(G), f), unwrap=True))
    cols.update(_bode_columns("W_m", "dB", freqresp_points(ct.tf(W_m), f), unwrap=True))
    units = {"W_p": "dB", "W_u": "dB re 1 N/(m/s^2)", "W_t": "dB"}
    for name, W in weights.items():
        cols.update(_bode_columns(name, units.get(name, "dB"), freqresp_points(ct.tf(W), f),
                                  unwrap=True))
    cols.update(_bode_columns("F", "dB", freqresp_points(F_d, f), unwrap=True))
    cols.update(_bode_columns("C", "dB re 1 N/(m/s^2)", freqresp_points(C_d, f), unwrap=True))
    cols.update(_bode_columns("L", "dB", L, unwrap=True))
    cols.update(_bode_columns("S", "dB", 1.0 / (1.0 + L), unwrap=True))
    return cols


def _model_table(art, ident, axis: str) -> str:
    from ..config import parse_config
    from ..analysis.lti import discretize_plant
    from ..synth.design import filter_ss
    from ..synth.options import SynthOptions

    design = design_dict(art)
    dt = 1.0 / design["fs_hz"]
    d = design[axis]
    cfg = parse_config(art.config_text, f"{art.path} (recorded config)")
    delay = SynthOptions.from_config(cfg).delay_samples
    plant = art.get(f"plant/{axis}")
    weights = {k: ct.tf(np.asarray(plant[k]["num"], float), np.asarray(plant[k]["den"], float))
               for k in ("W_p", "W_u", "W_t") if k in plant}
    cols = model_responses(d["G_nom"], d["W_m"], weights, filter_ss(d["F_ba"], dt),
                           stored_compensator(art, axis), d["K_impl"],
                           discretize_plant(d["G_nom"], dt, delay), fits=_fits(ident, axis))
    return csv_text(cols)


def csv_tables(art, names_only: bool = False):
    """File name -> CSV text of every table (or only the names, with ``names_only``)."""
    ident = identification(art)
    if names_only:
        return table_names(art, ident)
    tables = _frf_tables(ident)
    for axis in [str(a) for a in np.atleast_1d(art.get("axes"))]:
        tables[f"models_{axis}.csv"] = _model_table(art, ident, axis)
    return tables
