"""An identification of the twin's linearised models on an n x n (q2, q3) grid, in seconds.

    python tools/grid_identification.py N OUT.h5 [--config CONFIG] [--design-npz PATH]

Each configuration's FRF is the linearised closed loop's (:func:`rrrvib.sim.linearize`) on
lines 2-400 Hz, 1/16 Hz apart (a 16 s record), with 1 % complex scatter and that variance; the
fits, nominal model and uncertainty weight are the identify stage's. ``OUT.h5`` is an ``ident.h5``
that ``rrrvib synth`` takes. ``--design-npz`` also writes the y loop's design inputs (nominal,
``W_m``, band-pass, every configuration's fit) as arrays: the data of the 64-configuration test in
``tests/test_synth_design.py`` (``N = 8``).
"""

from __future__ import annotations

import argparse
from concurrent.futures import Future

import numpy as np

from rrrvib.analysis.freqresp import freqresp_points
from rrrvib.channels import twin_channels
from rrrvib.config import load_config
from rrrvib.excite.options import ExciteOptions
from rrrvib.ident.bands import resolve_frequency_bands
from rrrvib.ident.fitting import _fit_config, _identify_axis
from rrrvib.ident.identify import _channel_info, design_filter
from rrrvib.ident.options import IdentifyOptions
from rrrvib.io.artifact import write_artifact
from rrrvib.io.ident_file import ident_tree, read_ident, tf_arrays
from rrrvib.robot.params import TwinParams
from rrrvib.sim.linearize import linearize

#: relative scatter of the FRF lines (and their standard deviation)
REL_SIGMA = 0.01
LINE_SPACING_HZ = 1.0 / 16.0
LOOPS = (("y", 0, 1), ("z", 1, 2))  # loop, force-axis index of H, accelerometer channel


def grid_frfs(params: TwinParams, q_config_rad, freq_hz, seed: int = 1):
    """``(H, variance)`` (n_cfg, 2, 3, nf) of the linearised twin, forces y and z -> x, y, z."""
    H = np.zeros((len(q_config_rad), 2, 3, freq_hz.size), complex)
    for c, q in enumerate(q_config_rad):
        lin = linearize(params, q)
        for a, i in enumerate((1, 2)):
            for o in range(3):
                H[c, a, o] = freqresp_points(lin.sys_accel[o, i], freq_hz)
    var = (REL_SIGMA * np.abs(H)) ** 2
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)
    return H * (1.0 + REL_SIGMA / np.sqrt(2.0) * noise), var


def grid_identification(cfg: dict, n: int) -> tuple[dict, np.ndarray]:
    """The identify stage's result for the ``n x n`` grid spanning ``[excite]``'s q2, q3 ranges."""
    ex, params = ExciteOptions.from_config(cfg), TwinParams.from_config(cfg)
    q2, q3 = np.asarray(ex.q2_grid_rad, float), np.asarray(ex.q3_grid_rad, float)
    q = np.array([[ex.q1_rad, a, b] for a in np.linspace(q2.min(), q2.max(), n)
                  for b in np.linspace(q3.min(), q3.max(), n)])
    fs = float(params.controller.fs_hz)
    f = np.arange(2.0, 400.0 + 1e-9, LINE_SPACING_HZ)
    H, var = grid_frfs(params, q, f)
    coh = np.full(H.shape, 0.99)
    opts = resolve_frequency_bands(IdentifyOptions.from_config(cfg, source="twin"), fs)
    band = (f >= opts.fit_f_min_hz) & (f <= opts.fit_f_max_hz)
    per = {}
    for name, a, o in LOOPS:
        fits = []
        for c in range(len(q)):
            done = Future()
            done.set_result(_fit_config(f, H[c, a, o], coh[c, a, o], var[c, a, o], band,
                                        f"configuration {c + 1} axis {name}", opts))
            fits.append(done)
        per[name] = _identify_axis(f, H[:, a, o], coh[:, a, o], band, name, opts, fits)
    empty = np.zeros((len(q), len(LOOPS), 1, 3))
    ch = twin_channels(fs, [name for name, _, _ in LOOPS], q, empty, empty)
    res = {"filter": design_filter(opts, fs), "freq_hz": f, "H": H, "coherence": coh,
           "variance": var, "axes": [name for name, _, _ in LOOPS], "options": opts,
           "channels": _channel_info(ch, LOOPS, 0, opts), **per}
    return res, q


def design_arrays(path, loop: str = "y") -> dict:
    """A loop's design inputs of an ``ident.h5`` as arrays (``fit_num``/``fit_den`` padded)."""
    ident = read_ident(path, check_provenance=False)
    m = ident.models[loop]
    fits = [tf_arrays(g) for g in m.fits]
    width = max(max(len(b), len(a)) for b, a in fits)
    pad = (lambda x: np.concatenate([np.zeros(width - len(x)), x]))
    (num, den), (wnum, wden) = tf_arrays(m.G_nom), tf_arrays(m.W_m)
    return {"fs_hz": ident.fs_hz, "b": np.asarray(ident.F_ba[0]), "a": np.asarray(ident.F_ba[1]),
            "num": num, "den": den, "wm_num": wnum, "wm_den": wden,
            "fit_num": np.array([pad(b) for b, _ in fits]),
            "fit_den": np.array([pad(a) for _, a in fits]),
            "q_config_rad": np.asarray(ident.q_config_rad)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", type=int, help="grid points along q2 and along q3")
    ap.add_argument("output", help="ident.h5 to write")
    ap.add_argument("--config", default="configs/default.toml")
    ap.add_argument("--design-npz", help="also write the y loop's design inputs here")
    args = ap.parse_args(argv)
    cfg, text = load_config(args.config)
    res, q = grid_identification(cfg, args.n)
    write_artifact(args.output, "identify", ident_tree(res, q), config_text=text,
                   seed=cfg["seed"], force=True)
    if args.design_npz:
        np.savez_compressed(args.design_npz, **design_arrays(args.output))
    for name, _, _ in LOOPS:
        print(f"{name}: {len(q)} configurations, nominal configuration "
              f"{res[name]['nominal_index']}, modes {np.round(res[name]['modal_freq_hz'].min(0), 2)}"
              f"-{np.round(res[name]['modal_freq_hz'].max(0), 2)} Hz")
    print(f"wrote {args.output}" + (f", {args.design_npz}" if args.design_npz else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
