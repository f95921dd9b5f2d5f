"""HDF5 adapter of the identify stage."""

from __future__ import annotations

from concurrent.futures import wait
from pathlib import Path

import numpy as np

from ..errors import DataFormatError
from ..io.artifact import Artifact, write_artifact
from ..io.atomic import check_output
from ..io.background import in_background
from ..io.byproducts import by_product, prepare_dir
from ..io.inputs import read_stage_input
from .identify import identify

STAGE = "identify"


def read_input(path) -> Artifact:
    """The identify stage's input: an excitation dataset (the force and accelerometer records)."""
    return read_stage_input(STAGE, path)


def excitation_arrays(art: Artifact) -> dict:
    """The ``/excite`` group of an excitation artifact as the dict :func:`identify` takes."""
    ex = art.get("excite")
    return {"fs_hz": float(ex["fs_hz"]), "axes": [str(a) for a in np.atleast_1d(ex["axes"])],
            "q_config_rad": ex["q_config_rad"], "force_3_n": ex["force_3_n"],
            "accel_3_m_s2": ex["accel_3_m_s2"]}


def tf_arrays(tf) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of a SISO TransferFunction (descending powers of s)."""
    return np.asarray(tf.num[0][0], dtype=float), np.asarray(tf.den[0][0], dtype=float)


def _padded(rows: list[np.ndarray]) -> np.ndarray:
    width = max(len(r) for r in rows)
    return np.array([np.concatenate([np.zeros(width - len(r)), r]) for r in rows])


def result_tree(res: dict, q_config_rad) -> dict:
    """The identify artifact's content from :func:`identify`'s result."""
    filt = res["filter"]
    opts = res["options"]
    tree: dict = {
        "fs_hz": np.float64(filt["fs_hz"]),
        "axes": np.asarray(res["axes"], dtype=str),
        "q_config_rad": np.asarray(q_config_rad, dtype=float),
        "filter": {"@attrs": {"order": opts.bandpass_order, "band_hz": list(opts.bandpass_band_hz),
                              "highpass_hz": opts.bandpass_highpass_hz, "design": "yulewalk"},
                   "b": filt["b"], "a": filt["a"], "sos": filt["sos"],
                   "b_yulewalk": filt["b_yw"], "a_yulewalk": filt["a_yw"]},
        "frf": {"@attrs": {"estimator": opts.estimator, "units": "(m/s^2)/N",
                           "index_order": "config, force axis, accelerometer channel x/y/z, line"},
                "freq_hz": res["freq_hz"], "H": res["H"], "coherence": res["coherence"],
                "variance": res["variance"]},
        "fit": {}, "nominal": {}, "uncertainty": {},
    }
    for axis in res["axes"]:
        ax = res[axis]
        nums, dens = zip(*(tf_arrays(m) for m in ax["models"]))
        tree["fit"][axis] = {"num": _padded(nums), "den": _padded(dens),
                             "modal_freq_hz": ax["modal_freq_hz"], "modal_zeta": ax["modal_zeta"],
                             "fit_error_db": ax["fit_error_db"]}
        num, den = tf_arrays(ax["G_nom"])
        tree["nominal"][axis] = {"@attrs": {"config_index": ax["nominal_index"],
                                            "rule": "minimax relative distance to the other fits"},
                                 "num": num, "den": den}
        wnum, wden = tf_arrays(ax["W_m"])
        tree["uncertainty"][axis] = {"@attrs": {"against": opts.uncertainty_against},
                                     "num": wnum, "den": wden, "rel_err": ax["rel_err"],
                                     "reliable": ax["reliable"].astype(np.int8)}
    return tree


def run_identify(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
                 plots: bool = True) -> Path:
    """Identify the excitation dataset ``art`` and write the identify artifact ``output``."""
    check_output(output, force)
    fig_dir = Path(output).parent / "figures"
    if plots:  # a figures path that cannot be a directory fails now, not after the write
        prepare_dir(fig_dir, "figures")
    data = excitation_arrays(art)
    res = identify(data, cfg)
    if plots:  # drawn in memory meanwhile (the HDF5 write releases the interpreter)
        from .plots import render_identify_figures, save_figures

        figures = in_background(render_identify_figures, res, name="identify-figures")
    try:
        path = write_artifact(output, STAGE, result_tree(res, data["q_config_rad"]),
                              config_text=config_text, seed=cfg["seed"], inputs={"excite": art},
                              force=force)
    except BaseException:
        if plots:  # what the drawing thread warns belongs to this failed command, not after it
            wait([figures])
        raise
    if plots:
        with by_product(fig_dir):  # the identification itself is written and complete
            save_figures(figures.result(), fig_dir)
    return path


def frf_frd(art: Artifact, config: int, axis: str, channel: str | None = None):
    """A measured FRF of an identify artifact as a ``control.FrequencyResponseData``.

    ``3p''_channel / 3f_axis`` of configuration ``config`` (``channel`` defaults to ``axis``;
    another channel gives the cross-axis FRF), on ``2 pi frf/freq_hz`` rad/s.
    """
    import control as ct

    axes = [str(a) for a in np.atleast_1d(art.get("axes"))]
    if axis not in axes:
        raise DataFormatError(f"{art.path}: no FRF for force axis {axis!r} (have {axes})")
    channels = ("x", "y", "z")
    ch = channels.index(channel or axis)
    H = np.asarray(art.get("frf/H"))[config, axes.index(axis), ch]
    return ct.frd(H, 2 * np.pi * np.asarray(art.get("frf/freq_hz"), float))
