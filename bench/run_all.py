"""`make bench`: wall time and peak memory of every stage on the default config, and the LMI
H-infinity synthesis against slycot's Riccati solver on the same plants, and the speed targets
for data from other machines (bench/bench_speed_targets.py), in one run.

Each stage runs as its own `rrrvib` process (what a user runs), in a scratch run directory
(bench/_run/); its wall time is measured around the process and its peak memory is the child's
max RSS (os.wait4). Writes bench/results.json and prints a Markdown table.

    .venv/bin/python bench/run_all.py [--config configs/default.toml] [--repeat 3] [--skip-hinfsyn]
                                      [--skip-speed-targets]

A stage that takes under 10 s runs ``--repeat`` times and reports the median (every run is
kept in the JSON): on a shared machine single runs of a few seconds vary by 10-20 %, and the
first run after a change also fills numba's cache.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: stage -> (target wall time [s], argv after `rrrvib` given the run directory)
STAGES = {
    "excite": (30.0, lambda d, c: ["excite", "-c", c, "-o", f"{d}/excite.h5", "--force"]),
    "identify": (5.0, lambda d, c: ["identify", f"{d}/excite.h5", "-c", c, "-o", f"{d}/ident.h5",
                                    "--force"]),
    "synth": (3.0, lambda d, c: ["synth", f"{d}/ident.h5", "-c", c, "-o", f"{d}/synth.h5",
                                 "--force"]),
    "validate": (60.0, lambda d, c: ["validate", f"{d}/synth.h5", "-c", c, "-o",
                                     f"{d}/validate.h5", "--force", "--no-report"]),
}
PIPELINE_TARGET_S = 90.0
GAMMA_RATIO_TARGET = 1.01


def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "load_avg_1min_at_start": os.getloadavg()[0],
            "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def reference_workload() -> dict:
    """Machine-speed references measured in the same run (the machine's speed drifts by up to
    2x between runs): ``import control`` in a fresh process (most of a short stage's wall
    time is imports) and a Cholesky factorisation of a 601 x 601 matrix (the Schur complement
    of the default design plant's LMIs), single-threaded BLAS as in the stages; medians of 5."""
    import numpy as np

    imports = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import control"], check=True)
        imports.append(time.perf_counter() - t0)
    rng = np.random.default_rng(0)
    a = rng.standard_normal((601, 601))
    a = a @ a.T + 601.0 * np.eye(601)
    chol = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(20):
            np.linalg.cholesky(a)
        chol.append((time.perf_counter() - t0) / 20)
    return {"import_control_s": float(np.median(imports)),
            "cholesky_601_ms": 1e3 * float(np.median(chol))}


def time_process(argv: list[str], timeout_s: float | None = None) -> dict:
    """Run ``argv``; wall time [s], peak RSS [MB], exit status (killed after ``timeout_s``)."""
    import threading

    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    timer = threading.Timer(timeout_s, proc.kill) if timeout_s else None
    if timer is not None:
        timer.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if timer is not None:
        timer.cancel()
    err = proc.stderr.read().decode(errors="replace").strip().splitlines() if proc.stderr else []
    proc.returncode = os.waitstatus_to_exitcode(status)
    timed_out = timeout_s is not None and wall >= timeout_s and proc.returncode < 0
    return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / 1024.0,
            "cpu_s": usage.ru_utime + usage.ru_stime, "exit": proc.returncode,
            "stderr_tail": (f"killed after {timeout_s:g} s" if timed_out
                            else err[-1] if err else "")}


REPEAT_BELOW_S = 10.0


def run_stages(config: str, run_dir: Path, repeat: int = 3) -> dict:
    exe = str(Path(sys.executable).with_name("rrrvib"))
    run_dir.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, (target, argv) in STAGES.items():
        runs = [time_process([exe, *argv(str(run_dir), config)])]
        while (len(runs) < repeat and runs[0]["exit"] in (0, 1)
               and runs[0]["wall_s"] < REPEAT_BELOW_S):
            runs.append(time_process([exe, *argv(str(run_dir), config)]))
        order = sorted(range(len(runs)), key=lambda i: runs[i]["wall_s"])
        r = dict(runs[order[len(runs) // 2]])  # the median run
        r["runs_wall_s"] = [x["wall_s"] for x in runs]
        r["target_s"] = target
        # validate exits 1 when a requirement fails; its timing still counts
        r["ok"] = r["exit"] == 0 or (name == "validate" and r["exit"] == 1)
        out[name] = r
        runs_txt = ", ".join(f"{w:.2f}" for w in r["runs_wall_s"])
        print(f"  {name:9s} {r['wall_s']:7.2f} s  {r['peak_rss_mb']:7.0f} MB  exit {r['exit']}"
              f"  (runs: {runs_txt})", file=sys.stderr)
        if not r["ok"]:
            break
    return out


def markdown(results: dict) -> str:
    m = results["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
             f"load {m['load_avg_1min_at_start']:.2f} at start, "
             f"OPENBLAS_NUM_THREADS={m['openblas_num_threads']}"]
    for when in ("start", "end"):
        ref = results.get(f"reference_{when}")
        if ref:
            lines.append(f"Reference at the {when}: `import control` {ref['import_control_s']:.2f} s, "
                         f"Cholesky 601 x 601 {ref['cholesky_601_ms']:.2f} ms")
    lines += ["",
             "| stage | wall [s] | target [s] | CPU [s] | peak RSS [MB] |",
             "|---|---:|---:|---:|---:|"]
    for name, r in results["stages"].items():
        wall = f"{r['wall_s']:.1f}" if len(r.get("runs_wall_s", [])) < 2 else (
            f"{r['wall_s']:.2f} (median of {len(r['runs_wall_s'])})")
        lines.append(f"| {name} | {wall} | {r['target_s']:g} | {r['cpu_s']:.1f} | "
                     f"{r['peak_rss_mb']:.0f} |")
    p = results["pipeline"]
    lines.append(f"| **pipeline** | **{p['wall_s']:.1f}** | {p['target_s']:g} | "
                 f"{p['cpu_s']:.1f} | {p['peak_rss_mb']:.0f} |")
    hs = results.get("hinfsyn")
    if hs and hs.get("rows"):
        from bench_hinfsyn import table

        lines += ["", table(hs).rstrip("\n")]
    if results.get("speed_targets"):
        from bench_speed_targets import markdown as targets_table

        lines += ["", targets_table(results["speed_targets"])]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.toml"))
    ap.add_argument("--skip-hinfsyn", action="store_true")
    ap.add_argument("--skip-speed-targets", action="store_true",
                    help="leave out bench/bench_speed_targets.py (data from other machines)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each stage under 10 s (the median is reported)")
    ap.add_argument("--out", default=str(HERE / "results.json"))
    args = ap.parse_args(argv)
    results = {"machine": machine(), "config": args.config,
               "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "reference_start": reference_workload()}
    run_dir = HERE / "_run"
    print("stages:", file=sys.stderr)
    results["stages"] = run_stages(args.config, run_dir, max(1, args.repeat))
    sys.path.insert(0, str(HERE))
    st = results["stages"].values()
    results["pipeline"] = {"wall_s": sum(r["wall_s"] for r in st),
                           "cpu_s": sum(r["cpu_s"] for r in st),
                           "peak_rss_mb": max(r["peak_rss_mb"] for r in st),
                           "target_s": PIPELINE_TARGET_S}
    if not args.skip_hinfsyn:
        print("hinfsyn: LMI vs Riccati", file=sys.stderr)
        from bench_hinfsyn import run as run_hinfsyn

        results["hinfsyn"] = run_hinfsyn(clarabel=True)
    if not args.skip_speed_targets:
        print("speed targets: data from other machines", file=sys.stderr)
        from bench_speed_targets import run as run_speed_targets

        # the twin's design plant of this run (bench_hinfsyn reads bench/_run/ident.h5)
        results["speed_targets"] = run_speed_targets(reference=results["reference_start"],
                                                     repeat=max(1, args.repeat))
    results["reference_end"] = reference_workload()
    Path(args.out).write_text(json.dumps(results, indent=1, default=float) + "\n")
    print(markdown(results))
    shutil.rmtree(run_dir, ignore_errors=True)
    return 0 if all(r["ok"] for r in st) else 1


if __name__ == "__main__":
    sys.exit(main())
