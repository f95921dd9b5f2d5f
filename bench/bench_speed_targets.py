"""Speed targets for data from other machines, as ratios to the machine-speed reference.

Entries (``rrrvib`` processes as a user runs them, on the cases of
:mod:`rrrvib.testing.corpus`; every wall time also divided by the ``import control`` reference
of the same run, since the machine's speed drifts by up to 2x):

- ``identify_siso_1024``: ``rrrvib identify`` on ``siso_short_random_asc`` (1024 samples at
  1 kHz, one force, one accelerometer); target 2 s.
- ``synth_corpus``: ``rrrvib synth`` on the identification of every corpus case; target 3 s each.
- ``lmi_vs_riccati``: :func:`rrrvib.synth.hinfsyn_lmi` against slycot's Riccati bisection on
  the twin's design plant (:func:`bench_hinfsyn.design_plant`), both to their optimal γ (which
  must agree within 1 %); target: LMI time at most 2x Riccati's.
- ``mimo_2x8``: ``rrrvib identify`` + ``rrrvib synth`` on ``mimo2x8_hadamard_mat73`` (two
  forces, eight accelerometers, 2 kHz).

A case is imported and identified in the channels form of the manifest (its files as the corpus
writes them, :func:`rrrvib.testing.manifests.write_channels_import`) when ``rrrvib import`` and
``rrrvib identify`` accept that; otherwise a single-input case falls back to the robot form
(:func:`~rrrvib.testing.manifests.write_robot_import`), and a multi-input one is reported as not
supported yet with the refusing stage's message. The form used is recorded (``"form"``, and
``"channels_form_failed"`` with the reason when it fell back).

The targets in seconds hold on the quieter machine of the README's speed table, whose
reference was :data:`REFERENCE_IMPORT_CONTROL_S`; ``target_ratio`` is the target over that
reference, and ``meets_target`` compares the measured ratio with it.

    python bench/bench_speed_targets.py [--repeat N] [--only NAME ...] [--cases NAME ...]

prints JSON (``bench/run_all.py`` adds it to ``bench/results.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from run_all import reference_workload, time_process  # noqa: E402

#: ``import control`` [s] of the quieter phase of the README's speed table (2026-12-15)
REFERENCE_IMPORT_CONTROL_S = 1.18
SISO_CASE = "siso_short_random_asc"
MIMO_CASE = "mimo2x8_hadamard_mat73"
TARGETS_S = {"identify_siso_1024": 2.0, "synth_corpus": 3.0, "mimo_2x8": None}
LMI_TIME_RATIO_TARGET = 2.0
GAMMA_AGREEMENT = 0.01
#: a process still running after this long is killed and reported as timed out [s]
TIMEOUT_S = 600.0


def _exe() -> list[str]:
    exe = Path(sys.executable).with_name("rrrvib")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "rrrvib.cli"]


def _rrrvib(*argv, timeout_s: float = TIMEOUT_S) -> dict:
    return time_process(_exe() + [str(a) for a in argv], timeout_s=timeout_s)


def _ratio(entry: dict, reference: dict, target_s: float | None) -> dict:
    ref = reference["import_control_s"]
    entry["ratio_to_reference"] = entry["wall_s"] / ref
    if target_s is not None:
        entry["target_s"] = target_s
        entry["target_ratio"] = target_s / REFERENCE_IMPORT_CONTROL_S
        entry["meets_target"] = entry["exit"] == 0 and \
            entry["ratio_to_reference"] <= entry["target_ratio"]
    return entry


def _import(directory: Path, manifest: Path) -> dict:
    return _rrrvib("import", manifest, "-o", directory / "excite.h5", "--force", "-q")


def identified_case(name: str, directory: Path) -> dict:
    """Write the corpus case ``name`` into ``directory``, ``rrrvib import`` and ``rrrvib
    identify`` it (``directory/excite.h5``, ``directory/ident.h5``): in the channels form, and
    for a single-input case in the robot form when the channels form fails. Returns ``form``,
    ``stage`` and ``run`` of the last process (``run["exit"]`` 0: identified), and why the
    channels form failed (``channels_form_failed``) when the robot form was used."""
    from rrrvib.testing.corpus import CASES, make_case
    from rrrvib.testing.manifests import write_channels_import, write_robot_import

    case_kw, write_kw = CASES[name]
    case = make_case(name=name, **case_kw)
    out = {}
    forms = [("channels", lambda: write_channels_import(case, directory / "channels",
                                                         **write_kw))]
    if case.model.n_in == 1:
        forms.append(("robot", lambda: write_robot_import(case, directory / "robot")))
    for form, write in forms:
        if out:
            out = {"channels_form_failed": f"{out['stage']}: {out['run']['stderr_tail']}"}
        out |= {"form": form, "stage": "import", "run": _import(directory, write())}
        if out["run"]["exit"] == 0:
            out |= {"stage": "identify",
                    "run": _rrrvib("identify", directory / "excite.h5", "-o",
                                   directory / "ident.h5", "--force", "-q")}
            if out["run"]["exit"] == 0:
                break
    return out


def _failed(step: dict) -> dict:
    return {"exit": step["run"]["exit"], "error": f"{step['stage']}: {step['run']['stderr_tail']}"}


def _timed(argv, repeat: int) -> dict:
    """``argv`` run ``repeat`` times (while it succeeds); the median run, all wall times."""
    runs = [_rrrvib(*argv)]
    while len(runs) < repeat and runs[0]["exit"] == 0:
        runs.append(_rrrvib(*argv))
    median = dict(sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2])
    median["runs_wall_s"] = [r["wall_s"] for r in runs]
    return median


def _about(step: dict) -> dict:
    return {k: step[k] for k in ("form", "channels_form_failed") if k in step}


def identify_siso_1024(reference: dict, work: Path, repeat: int = 3) -> dict:
    step = identified_case(SISO_CASE, work)
    entry = {"case": SISO_CASE} | _about(step)
    if step["run"]["exit"] != 0:
        return entry | _failed(step)
    entry |= _timed(["identify", work / "excite.h5", "-o", work / "ident.h5", "--force", "-q"],
                    repeat)
    return _ratio(entry, reference, TARGETS_S["identify_siso_1024"])


def synth_corpus(reference: dict, work: Path, cases=None, repeat: int = 1) -> list[dict]:
    """Per corpus case: import, identify, then the timed ``rrrvib synth``."""
    from rrrvib.testing.corpus import CASES

    rows = []
    for name in cases or CASES:
        d = work / name
        step = identified_case(name, d)
        row = {"case": name} | _about(step)
        if step["run"]["exit"] != 0:
            rows.append(row | _failed(step))
            continue
        row["identify_wall_s"] = step["run"]["wall_s"]
        row |= _timed(["synth", d / "ident.h5", "-o", d / "synth.h5", "--force", "-q"], repeat)
        rows.append(_ratio(row, reference, TARGETS_S["synth_corpus"]))
    return rows


def lmi_vs_riccati(repeat: int = 3) -> dict:
    """Both routes to the optimal γ of the design plant; median times."""
    from bench_hinfsyn import _lmi, _median_time, _riccati, design_plant

    P, ny, nu, source = design_plant()
    _lmi(P, ny, nu, "auto")  # warm-up: numba's cached kernel loads once per process
    (g_r, _, err), t_r = _median_time(lambda: _riccati(P, ny, nu), repeat)
    info, _, t_l = _lmi(P, ny, nu, "auto", repeat)
    g_l = float(info["gamma_lmi"])
    ratio = t_l / t_r
    agree = bool(abs(g_l / g_r - 1.0) <= GAMMA_AGREEMENT) if not err else False
    return {"plant": source, "n": int(P.nstates), "gamma_lmi": g_l, "gamma_riccati": g_r,
            "riccati_error": err, "time_lmi_s": t_l, "time_riccati_s": t_r,
            "time_ratio": ratio, "target_time_ratio": LMI_TIME_RATIO_TARGET,
            "gamma_agree": agree, "meets_target": agree and ratio <= LMI_TIME_RATIO_TARGET}


def mimo_2x8(reference: dict, work: Path) -> dict:
    """identify + synth on the 2-input x 8-output case; "not supported yet" while the import or
    identify refuses it."""
    step = identified_case(MIMO_CASE, work)
    entry = {"case": MIMO_CASE} | _about(step)
    if step["run"]["exit"] != 0:
        return entry | {"supported": False, "exit": step["run"]["exit"],
                        "note": f"not supported yet: {step['stage']} refuses the record "
                                f"({step['run']['stderr_tail']})"}
    synth = _rrrvib("synth", work / "ident.h5", "-o", work / "synth.h5", "--force", "-q")
    entry |= {"supported": True, "identify": step["run"], "synth": synth, "exit": synth["exit"],
              "wall_s": step["run"]["wall_s"] + synth["wall_s"]}
    if synth["exit"] != 0:
        entry["note"] = f"synth: {synth['stderr_tail']}"
    return _ratio(entry, reference, TARGETS_S["mimo_2x8"])


ENTRIES = ("identify_siso_1024", "synth_corpus", "lmi_vs_riccati", "mimo_2x8")


def run(reference: dict | None = None, only=ENTRIES, cases=None, repeat: int = 3) -> dict:
    """Every entry of ``only``; ``reference``: :func:`run_all.reference_workload` of the run
    (measured here when not given)."""
    reference = reference or reference_workload()
    work = Path(tempfile.mkdtemp(prefix="rrrvib-bench-"))
    out = {"reference": reference, "reference_quiet_import_control_s": REFERENCE_IMPORT_CONTROL_S}
    try:
        for name in only:
            print(f"  {name}", file=sys.stderr)
            if name == "identify_siso_1024":
                out[name] = identify_siso_1024(reference, work / name, repeat)
            elif name == "synth_corpus":
                out[name] = synth_corpus(reference, work / name, cases, max(1, repeat // 3))
            elif name == "lmi_vs_riccati":
                out[name] = lmi_vs_riccati(repeat)
            elif name == "mimo_2x8":
                out[name] = mimo_2x8(reference, work / name)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out


def markdown(res: dict) -> str:
    """The entries as a Markdown table."""
    ref = res["reference"]["import_control_s"]
    lines = [f"Reference `import control` {ref:.2f} s (targets hold at "
             f"{res['reference_quiet_import_control_s']:.2f} s)", "",
             "| entry | wall [s] | / reference | target | verdict |", "|---|---:|---:|---:|---|"]

    def row(label, e):
        if "ratio_to_reference" not in e:
            return f"| {label} | – | – | – | {e.get('note') or e.get('error')} |"
        target = (f"{e['target_s']:g} s (×{e['target_ratio']:.2f})" if "target_s" in e else "–")
        verdict = "; ".join(
            ([("meets" if e["meets_target"] else "misses")] if "meets_target" in e else []) +
            ([f"exit {e['exit']}: {e.get('note') or e.get('stderr_tail', '')}"]
             if e.get("exit") else []))
        return (f"| {label} | {e['wall_s']:.2f} | {e['ratio_to_reference']:.2f} | {target} | "
                f"{verdict} |")

    if "identify_siso_1024" in res:
        e = res["identify_siso_1024"]
        lines.append(row(f"identify, 1024-sample SISO ({e['form']} form)", e))
    for e in res.get("synth_corpus", []):
        lines.append(row(f"synth, {e['case']} ({e['form']} form)", e))
    if "mimo_2x8" in res:
        lines.append(row("identify + synth, 2 x 8", res["mimo_2x8"]))
    if "lmi_vs_riccati" in res:
        e = res["lmi_vs_riccati"]
        lines.append(f"| LMI / Riccati, {e['plant']} (n = {e['n']}, γ {e['gamma_lmi']:.5g} / "
                     f"{e['gamma_riccati']:.5g}) | {e['time_lmi_s']:.2f} / "
                     f"{e['time_riccati_s']:.2f} | {e['time_ratio']:.2f} | "
                     f"×{e['target_time_ratio']:g} | "
                     f"{'meets' if e['meets_target'] else 'misses'} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", nargs="+", choices=ENTRIES, default=list(ENTRIES))
    ap.add_argument("--cases", nargs="+", default=None, help="corpus cases of synth_corpus")
    args = ap.parse_args(argv)
    res = run(only=args.only, cases=args.cases, repeat=max(1, args.repeat))
    json.dump(res, sys.stdout, indent=1, default=str)
    print("\n" + markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
