"""Stored excitation dataset and golden results: the regression check of identify, synth and
validate's frequency-domain loops.

``python tools/golden.py``            recompute from ``data/excite_golden.h5``, compare with
                                     ``data/golden.json``; exit 1 on drift (what the tests do)
``python tools/golden.py --write``    recompute and rewrite ``data/golden.json`` (``make golden``)
``python tools/golden.py --dataset``  re-simulate the stored dataset on ``configs/golden.toml``

The dataset holds force and accelerometer channels only, as float32 (what a user's import would
hold), so the regression also exercises identification from a reduced file.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))
CONFIG = ROOT / "configs" / "golden.toml"
DATASET = ROOT / "data" / "excite_golden.h5"
GOLDEN = ROOT / "data" / "golden.json"

#: name -> (absolute tolerance, relative tolerance); a value passes if
#: ``|new - old| <= abs + rel * |old|``. Names are matched by their last path component.
TOLERANCES = {
    "modal_freq_hz": (0.02, 0.0),        # fitted modal frequencies per configuration [Hz]
    "modal_zeta": (0.0, 0.03),           # fitted damping ratios
    "fit_error_db": (0.1, 0.05),         # largest |log-magnitude misfit| of each fit [dB]
    "nominal_pole_hz": (0.02, 0.001),    # |poles| of the nominal model [Hz]
    "nominal_zeta": (0.0, 0.03),
    "nominal_mag_db": (0.1, 0.0),        # |G_nom| at the check frequencies [dB]
    "uncertainty_mag_db": (0.3, 0.0),    # |W_m| at the check frequencies [dB]
    "gamma": (0.0, 0.005),
    "pm_deg": (0.5, 0.0),
    "gm_db": (0.2, 0.0),
    "s_at_mode_db": (0.3, 0.0),
    "s_max_db": (0.2, 0.0),
    "s_max_hz": (0.5, 0.01),
    "mode_hz": (0.02, 0.0),
    "stable": (0.0, 0.0),
    "passed": (0.0, 0.0),
    "zeta_cl_min": (0.0, 0.03),          # smallest damping of the dominant closed-loop modes
}

#: frequencies where the nominal model and the uncertainty weight are compared [Hz]
CHECK_HZ = [5.0, 10.0, 20.0, 27.0, 28.0, 29.0, 40.0, 100.0, 180.0, 300.0]


def make_dataset(config=CONFIG, out=DATASET) -> Path:
    """Simulate the excitation on ``config`` and store force and acceleration as float32."""
    from rrrvib.config import load_config
    from rrrvib.excite.core import run_excitation
    from rrrvib.excite.stage import excite_setup
    from rrrvib.io.artifact import write_artifact
    from rrrvib.io.excite_file import excite_tree

    cfg, text = load_config(config)
    res = run_excitation(*excite_setup(cfg), cfg["seed"])
    tree = excite_tree(res, "twin")
    ex = tree["excite"]
    for key in ("encoder_rad", "qd_hat_rad_s", "qdd_hat_rad_s2"):
        ex.pop(key, None)
    for key in ("force_3_n", "accel_3_m_s2"):
        ex[key] = np.asarray(ex[key], np.float32)
    return write_artifact(out, "excite", tree, config_text=text, seed=cfg["seed"], force=True)


def _mag_db(sys_tf, f_hz) -> list[float]:
    from rrrvib.analysis.freqresp import freqresp_points

    return (20 * np.log10(np.abs(freqresp_points(sys_tf, f_hz)))).tolist()


def _poles(tf) -> tuple[list[float], list[float]]:
    p = np.asarray(tf.poles())
    p = p[np.imag(p) > 0] if np.any(np.imag(p) > 0) else p
    p = p[np.argsort(np.abs(p))]
    return ([float(abs(x) / (2 * np.pi)) for x in p],
            [float(-np.real(x) / abs(x)) if abs(x) > 0 else 1.0 for x in p])


def compute(dataset=DATASET, config=CONFIG) -> dict:
    """Identify, synthesise and check the loops on the stored dataset; the golden record."""
    from rrrvib.config import load_config
    from rrrvib.ident.stage import run_identify
    from rrrvib.io.excite_file import read_excite
    from rrrvib.io.ident_file import read_ident
    from rrrvib.io.artifact import read_artifact
    from rrrvib.io.synth_file import design as synth_design, read_identification
    from rrrvib.synth.stage import read_input, run_synth
    from rrrvib.validate.core import run_validation
    from rrrvib.validate.options import ValidationSetup

    cfg, text = load_config(config)
    art = read_excite(dataset)
    with tempfile.TemporaryDirectory() as tmp:
        ident_path = run_identify(art, cfg, text, Path(tmp) / "ident.h5", plots=False)
        synth_path = run_synth(read_input(ident_path), cfg, text, Path(tmp) / "synth.h5",
                               exports=False, plots=False)
        ident = read_ident(ident_path)
        synth_art = read_artifact(synth_path, "synth")
        design = synth_design(synth_art)
        frf = read_identification(synth_art).frf_arrays()
        val = run_validation(design.validation_design(), frf, ValidationSetup.from_config(cfg),
                             time_domain=False)
        out = {"dataset": Path(dataset).name, "identify": {}, "synth": {}, "validate": {}}
        for axis in ident.axes:
            m = ident.models[axis]
            pf, pz = _poles(m.G_nom)
            out["identify"][axis] = {
                "modal_freq_hz": m.modal_freq_hz.tolist(),
                "modal_zeta": m.modal_zeta.tolist(),
                "fit_error_db": m.fit_error_db.tolist(),
                "nominal_pole_hz": pf, "nominal_zeta": pz,
                "nominal_mag_db": _mag_db(m.G_nom, CHECK_HZ),
                "uncertainty_mag_db": _mag_db(m.W_m, CHECK_HZ)}
        for axis in design.axes:
            out["synth"][axis] = {"gamma": design.controllers[axis].gamma}
        for case in val["summary"]["cases"]:
            out["validate"][case["name"]] = {k: case.get(k) for k in
                                             ("stable", "pm_deg", "gm_db", "s_at_mode_db",
                                              "s_max_db", "s_max_hz", "mode_hz", "passed",
                                              "zeta_cl_min")}
        out["check_hz"] = CHECK_HZ
    return json.loads(json.dumps(out, default=float))


def _tolerance(path: str) -> tuple[float, float]:
    leaf = path.split("/")[-1].split("[")[0]
    return TOLERANCES.get(leaf, (0.0, 1e-9))


def compare(new, old, path: str = "") -> list[str]:
    """Differences of ``new`` from ``old`` beyond :data:`TOLERANCES`, one line each."""
    diffs: list[str] = []
    if isinstance(old, dict):
        if not isinstance(new, dict):
            return [f"{path}: expected a mapping"]
        for k in sorted(set(old) | set(new)):
            p = f"{path}/{k}" if path else str(k)
            if k not in new:
                diffs.append(f"{p}: missing")
            elif k not in old:
                diffs.append(f"{p}: not in the golden results")
            else:
                diffs += compare(new[k], old[k], p)
        return diffs
    if isinstance(old, list):
        if not isinstance(new, list) or len(new) != len(old):
            return [f"{path}: length {len(new) if isinstance(new, list) else '-'} != {len(old)}"]
        for i, (a, b) in enumerate(zip(new, old)):
            diffs += compare(a, b, f"{path}[{i}]")
        return diffs
    if isinstance(old, (bool, str)) or old is None:
        return [] if new == old else [f"{path}: {new!r} != golden {old!r}"]
    atol, rtol = _tolerance(path)
    if not isinstance(new, (int, float)) or isinstance(new, bool):
        return [f"{path}: {new!r} is not a number"]
    if not (np.isfinite(new) and np.isfinite(old)):
        same = (np.isnan(new) and np.isnan(old)) or new == old
        return [] if same else [f"{path}: {new!r} != golden {old!r}"]
    if not abs(new - old) <= atol + rtol * abs(old):
        return [f"{path}: {new:.6g} differs from golden {old:.6g} (tolerance {atol:g} + {rtol:g} rel)"]
    return []


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--dataset" in argv:
        print(f"wrote {make_dataset()}")
        return 0
    new = compute()
    if "--write" in argv:
        from rrrvib.io.byproducts import write_json

        write_json(GOLDEN, new, indent=1, sort_keys=True)
        print(f"wrote {GOLDEN}")
        return 0
    diffs = compare(new, json.loads(GOLDEN.read_text(encoding="utf-8")))
    for d in diffs:
        print(d)
    print("golden results reproduced" if not diffs else f"{len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
