"""LMI H-infinity synthesis on every COMPleib plant of a directory, with slycot for comparison.

``python bench/compleib_table.py [DIR] [--slycot-timeout S]`` runs
:func:`rrrvib.synth.hinfsyn_lmi` (engine ``"auto"``) on each ``*.mat`` of ``DIR`` (default
``tests/data/compleib``, the repository's five plants; pass the directory of the whole
collection to run all of it), recomputes the closed-loop H-infinity norm of the delivered
controller with :func:`rrrvib.synth.hinf_norm` and checks it against a dense frequency sweep
(a lower bound that shares nothing with the Hamiltonian iteration). ``control.hinfsyn`` (slycot
``sb10ad``) runs in a subprocess killed after ``--slycot-timeout`` seconds (default 20); the norm
its controller achieves is recomputed the same way. Writes ``bench/compleib_results.json`` and
prints a Markdown table.
"""

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DIR = ROOT / "tests" / "data" / "compleib"
sys.path.insert(0, str(ROOT / "tests"))  # the test plants: tests/plants.py
OUT = Path(__file__).resolve().parent / "compleib_results.json"


def _sweep_peak(CL, npts=4000):
    """Largest singular value of ``CL(jw)`` on a log grid around the closed-loop poles."""
    A, B, C, D = (np.asarray(M, float) for M in (CL.A, CL.B, CL.C, CL.D))
    lam = np.abs(np.linalg.eigvals(A)) if A.size else np.ones(1)
    lam = lam[lam > 0] if np.any(lam > 0) else np.ones(1)
    w = np.concatenate([[0.0], np.logspace(np.log10(lam.min()) - 3, np.log10(lam.max()) + 3,
                                           npts)])
    n = A.shape[0]
    best = np.linalg.norm(D, 2)
    for wi in w:
        G = C @ np.linalg.solve(1j * wi * np.eye(n) - A, B) + D if n else D
        best = max(best, np.linalg.svd(G, compute_uv=False)[0])
    return float(best)


def _closed_loop_figures(P, K, ny, nu):
    from rrrvib.synth import hinf_norm
    from rrrvib.synth.verify import closed_loop

    CL = closed_loop(P, K, ny, nu)
    poles = np.linalg.eigvals(np.asarray(CL.A, float)) if CL.nstates else np.zeros(1)
    max_re = float(np.max(poles.real))
    norm = hinf_norm(CL)[0] if max_re < 0 else float("inf")
    sweep = _sweep_peak(CL) if max_re < 0 else float("inf")
    kp = np.linalg.eigvals(np.asarray(K.A, float)) if K.nstates else np.zeros(1)
    return {"norm": float(norm), "sweep_peak": sweep, "cl_max_re": max_re,
            "k_pole_max": float(np.max(np.abs(kp))),
            "k_gain": float(np.linalg.norm(np.asarray(K.D, float), 2))}


def slycot_child(path):
    """Run in the subprocess: ``control.hinfsyn`` on one plant, one JSON line on stdout."""
    import control as ct
    from plants import compleib_plant

    P, ny, nu = compleib_plant(path)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            K, _, g_rep, _ = ct.hinfsyn(P, ny, nu)
    except Exception as exc:  # slycot refuses singular problems with various exceptions
        msg = " ".join(str(exc).split())
        out = {"status": "error", "error": f"{type(exc).__name__}: {msg}",
               "time_s": time.perf_counter() - t0}
    else:
        t_s = time.perf_counter() - t0
        fig = _closed_loop_figures(P, K, ny, nu)
        out = {"status": "ok" if fig["cl_max_re"] < 0 else "unstable",
               "gamma_reported": float(g_rep), "time_s": t_s, **fig}
    print(json.dumps(out))


def run_slycot(path, timeout):
    t0 = time.perf_counter()
    try:
        cp = subprocess.run([sys.executable, __file__, "--slycot-child", str(path)],
                            capture_output=True, text=True, timeout=timeout,
                            env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    except subprocess.TimeoutExpired:
        return {"status": "timeout", "time_s": time.perf_counter() - t0}
    lines = [ln for ln in cp.stdout.splitlines() if ln.startswith("{")]
    if cp.returncode != 0 or not lines:
        err = (cp.stderr.strip().splitlines() or ["no output"])[-1]
        return {"status": "crashed", "error": f"exit {cp.returncode}: {err}",
                "time_s": time.perf_counter() - t0}
    return json.loads(lines[-1])


def run_lmi(path):
    from rrrvib.synth import SynthesisError, hinfsyn_lmi
    from rrrvib.synth.plant_checks import partition_plant, unstabilizable_modes, \
        undetectable_modes
    from plants import compleib_plant

    P, ny, nu = compleib_plant(path)
    parts = partition_plant(P, ny, nu)
    row = {"plant": Path(path).stem, "n": int(P.nstates), "nw": int(parts.B1.shape[1]),
           "nz": int(parts.C1.shape[0]), "nmeas": ny, "ncon": nu,
           "D21_rank": int(np.linalg.matrix_rank(parts.D21)) if parts.D21.size else 0,
           "D12_rank": int(np.linalg.matrix_rank(parts.D12)) if parts.D12.size else 0,
           "unstable_open_loop": int(np.sum(np.linalg.eigvals(parts.A).real >= 0)),
           "unstabilizable": len(unstabilizable_modes(parts.A, parts.B2)),
           "undetectable": len(undetectable_modes(parts.A, parts.C2))}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            K, _, gam, info = hinfsyn_lmi(P, ny, nu, engine="auto")
    except SynthesisError as exc:
        row.update(status="failed", time_s=time.perf_counter() - t0, error_kind=exc.kind,
                   error=str(exc))
        return row
    row["time_s"] = time.perf_counter() - t0
    fig = _closed_loop_figures(P, K, ny, nu)
    steps = info["steps"]
    fallback = list(dict.fromkeys(s["step"] for s in steps if s["engine"] == "clarabel"))
    row.update(status="verified", gamma_lmi=float(info["gamma_lmi"]),
               gamma_target=float(info["gamma_target"]), gamma_returned=float(gam),
               achieved=fig["norm"], sweep_peak=fig["sweep_peak"], cl_max_re=fig["cl_max_re"],
               k_pole_max=fig["k_pole_max"], cond_I_minus_XY=float(info["cond_I_minus_XY"]),
               engine="ipm" if not fallback else "ipm + clarabel (" + ", ".join(fallback) + ")",
               steps=[{k: s.get(k) for k in ("step", "engine", "status", "iterations",
                                               "solve_s")} for s in steps])
    row["check_ok"] = bool(fig["cl_max_re"] < 0 and fig["norm"] <= row["gamma_target"]
                           * (1 + 1e-3) and fig["sweep_peak"] <= fig["norm"] * (1 + 1e-6))
    return row


def _g(x):
    return f"{x:.5g}" if x is not None and np.isfinite(x) else "-"


def table(rows):
    head = ("| plant | n | nw | nz | nmeas | ncon | gamma_lmi | achieved | t_lmi [s] | engine | "
            "slycot achieved (reported) | t_slycot [s] |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        s = r["slycot"]
        if s["status"] == "ok":
            sly = f"{_g(s['norm'])} ({_g(s['gamma_reported'])})"
        elif s["status"] == "unstable":
            sly = f"unstable closed loop ({_g(s['gamma_reported'])})"
        elif s["status"] == "timeout":
            sly = "timeout"
        else:
            err = s.get("error", s["status"])
            if "nmeas<=min(m,np)-ncon" in err:
                err = "sb10ad needs nmeas <= nw and ncon <= nz"
            elif "A-j*omega*I B2" in err:
                err = "sb10ad: [A - jwI, B2; C1, D12] rank deficient on the jw axis"
            elif "D21 had not full row rank" in err:
                err = "sb10ad: D21 not of full row rank"
            sly = "fails: " + err.replace("|", "/")[:70]
        if r["status"] == "verified":
            lmi = f"{_g(r['gamma_lmi'])} | {_g(r['achieved'])} | {r['time_s']:.2f} | {r['engine']}"
        else:
            lmi = f"{r['error_kind']}: {r['error']} | - | {r['time_s']:.2f} | -"
        t_s = f"{s['time_s']:.2f}" if s["status"] != "timeout" else "> timeout"
        lines.append(f"| {r['plant']} | {r['n']} | {r['nw']} | {r['nz']} | {r['nmeas']} | "
                     f"{r['ncon']} | {lmi} | {sly} | {t_s} |")
    return "\n".join(lines) + "\n"


def _recorded_dir(directory):
    """``directory`` relative to the repository when it lies inside it, else absolute."""
    d = Path(directory).resolve()
    try:
        return str(d.relative_to(ROOT))
    except ValueError:
        return str(d)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", nargs="?", default=str(DEFAULT_DIR))
    ap.add_argument("--slycot-timeout", type=float, default=20.0)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--slycot-child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.slycot_child:
        slycot_child(a.slycot_child)
        return
    files = sorted(Path(a.directory).glob("*.mat"))
    if not files:
        sys.exit(f"no .mat files in {a.directory}")
    rows = []
    for f in files:
        row = run_lmi(f)
        row["slycot"] = run_slycot(f, a.slycot_timeout)
        rows.append(row)
        print(f"{row['plant']}: {row['status']} {row['time_s']:.2f} s, slycot "
              f"{row['slycot']['status']}", file=sys.stderr, flush=True)
    ok = [r for r in rows if r["status"] == "verified"]
    t = [r["time_s"] for r in ok]
    summary = {"directory": _recorded_dir(a.directory), "plants": len(rows), "verified": len(ok),
               "all_checks_ok": all(r["check_ok"] for r in ok),
               "time_min_s": min(t, default=None), "time_max_s": max(t, default=None),
               "time_median_s": float(np.median(t)) if t else None,
               "slycot_ok": sum(r["slycot"]["status"] == "ok" for r in rows),
               "slycot_timeout_s": a.slycot_timeout,
               "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    Path(a.out).write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    print(table(rows))
    print(f"verified {len(ok)}/{len(rows)}; LMI time {summary['time_min_s']:.2f}-"
          f"{summary['time_max_s']:.2f} s (median {summary['time_median_s']:.2f} s); "
          f"slycot stable controller {summary['slycot_ok']}/{len(rows)}")


if __name__ == "__main__":
    main()
