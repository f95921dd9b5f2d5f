"""Run the whole toolchain on the corpus of other machines, as a user would.

Each case of :data:`rrrvib.testing.corpus.CASES` is written as its files, with the manifest a
user writes for them, then ``rrrvib import``, ``identify``, ``synth`` and ``validate`` run on
it through the command line with the built-in defaults. The table compares the identified modes
with the truth and gives each stage's exit status, the margins on the measured FRFs and the
first line of any message.

    python tools/corpus_run.py DIR [--cases NAME ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rrrvib.testing.corpus import CASES, make_case  # noqa: E402
from rrrvib.testing.manifests import write_channels_import  # noqa: E402


def _cli(*args, cwd) -> tuple[int, str, str, float]:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "rrrvib.cli", *args], cwd=cwd,
                       capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr.strip(), time.perf_counter() - t0


def _mode_errors(ident_path, truth) -> dict:
    """The identified modes of each loop against the truth's nearest mode."""
    import rrrvib

    ident = rrrvib.load(ident_path)
    f_true, z_true = np.asarray(truth["modes_hz"]), np.asarray(truth["zeta"])
    out = {}
    for loop, m in ident.models.items():
        f = np.asarray(m.modal_freq_hz, float).ravel()
        z = np.asarray(m.modal_zeta, float).ravel()
        rows = []
        for fi, zi in zip(f, z):
            k = int(np.argmin(np.abs(f_true - fi)))
            rows.append((float(fi), float(100 * (fi / f_true[k] - 1)),
                         float(100 * (zi / z_true[k] - 1))))
        found = {int(np.argmin(np.abs(f_true - fi))) for fi in f}
        out[loop] = {"modes": rows, "n_true": int(f_true.size), "n_found": len(found)}
    return out


def _true_loop_poles(d: Path, case) -> dict:
    """Per loop, the largest closed-loop pole magnitude of the compensator on the case's true
    modal plant (ZOH at the case's rate): the oracle of the verdict on the measured FRF."""
    import control as ct

    from rrrvib.analysis.loop import closed_loop_poles
    from rrrvib.analysis.lti import discretize_plant
    from rrrvib.io.ident_file import read_ident
    from rrrvib.io.synth_file import read_synth

    ident, synth = read_ident(d / "ident.h5"), read_synth(d / "synth.h5")
    out = {}
    for loop, c in synth.controllers.items():
        i = list(ident.axes).index(loop)
        G = case.model.transfer_function(int(ident.loop_input[i]), int(ident.loop_output[i]))
        P_d = discretize_plant(ct.ss(G), 1.0 / case.fs_hz)
        out[loop] = float(np.max(np.abs(closed_loop_poles(P_d, c.K_impl))))
    return out


def run_case(name: str, root: Path) -> dict:
    case_kw, write_kw = CASES[name]
    d = root / name
    d.mkdir(parents=True, exist_ok=True)
    case = make_case(name=name, **case_kw)
    manifest = write_channels_import(case, d, **write_kw).name
    truth = json.loads((d / f"{name}.truth.json").read_text())
    row = {"case": name, "truth_modes_hz": truth["modes_hz"], "truth_zeta": truth["zeta"]}
    steps = [("import", ["import", manifest, "-o", "excite.h5", "--force"]),
             ("identify", ["identify", "excite.h5", "-o", "ident.h5", "--force"]),
             ("synth", ["synth", "ident.h5", "-o", "synth.h5", "--force"]),
             ("validate", ["validate", "synth.h5", "-o", "validate.h5", "--force"])]
    for stage, args in steps:
        rc, out, err, dt = _cli(*args, cwd=d)
        row[stage] = {"rc": rc, "s": round(dt, 2), "message": err.splitlines()[-1] if err else "",
                      "stdout_tail": out.strip().splitlines()[-12:]}
        if stage == "identify" and rc == 0:
            row["modes"] = _mode_errors(d / "ident.h5", truth)
        if stage == "synth" and rc == 0:
            row["true_plant_max_abs_z"] = _true_loop_poles(d, case)
        if rc != 0:
            break
    if (d / "validate.h5").exists() and row.get("validate", {}).get("rc") == 0:
        s = d / "summary.json"
        if s.exists():
            row["summary"] = json.loads(s.read_text())
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    rows = []
    for name in a.cases:
        r = run_case(name, a.dir)
        rows.append(r)
        last = [s for s in ("import", "identify", "synth", "validate") if s in r][-1]
        status = " ".join(f"{s}:{r[s]['rc']}({r[s]['s']}s)" for s in
                          ("import", "identify", "synth", "validate") if s in r)
        print(f"{name:28s} {status}")
        for loop, m in r.get("modes", {}).items():
            worst_f = max((abs(x[1]) for x in m["modes"]), default=float("nan"))
            worst_z = max((abs(x[2]) for x in m["modes"]), default=float("nan"))
            print(f"    loop {loop}: {m['n_found']}/{m['n_true']} modes, worst |df| {worst_f:.3f} %,"
                  f" worst |dzeta| {worst_z:.1f} %")
        for loop, z in r.get("true_plant_max_abs_z", {}).items():
            print(f"    loop {loop}: closed loop on the true plant max |z| {z:.6f} "
                  f"({'stable' if z < 1.0 else 'UNSTABLE'})")
        if r[last]["rc"] != 0:
            print(f"    {last}: {r[last]['message']}")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
