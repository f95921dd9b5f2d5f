"""Attack matrix of the CLI: signals at random moments, resource bombs, outputs that must not be
destroyed. Every command runs in a subprocess under a timeout; the counts are printed as JSON.

    python tools/attack_matrix.py --kills 50 --interrupts 100 --out matrix.json   # full run
    python tools/attack_matrix.py --kills 10 --interrupts 10                       # in the tests

Signals: ``rrrvib import`` (4 records of 60 000 samples), ``rrrvib identify`` of its output and
``rrrvib validate`` of a synth file (``--synth``; the early part: reading the input in the
background, importing numba and python-control) each get SIGKILL, SIGINT or SIGTERM at a
random moment, with an older output of the same name in place (``--force``). Nothing is lost
when afterwards the output is byte-for-byte the old one or a complete new artifact; after
SIGINT/SIGTERM also the exit status is 1, stderr is the one "interrupted" line and no temporary
file or created empty directory is left (SIGKILL may leave a ``.tmp``, never a broken output).
A signal sent before the CLI's watcher is installed (``/proc/PID/status`` shows the signals not
yet blocked: the interpreter's own start-up) may instead end the process with the signal's
default action or Python's ``KeyboardInterrupt`` (status -SIG or 1): counted apart as
``start_up_default_action``, still with nothing left behind and under the hang timeout. The
children start with SIGINT and SIGTERM at their default action, as in a terminal.

Bombs: small files that declare huge sizes (see :func:`bombs`); each must be refused with
exit 1 and one line, and the peak memory of the command (``wait4`` rusage) stays below
``--max-rss-mb``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

PY = sys.executable
ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1",
           PYTHONPATH=str(ROOT))
#: seconds a command may take after its signal before it counts as a hang
HANG_S = 30.0
N_SAMPLES = 60_000


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _listing(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def _handler_installed(pid: int) -> bool:
    """Whether process ``pid`` blocks SIGINT and SIGTERM (rrrvib's watcher is installed)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True  # gone, or no /proc: do not wait
    blocked = int(re.search(r"SigBlk:\s*([0-9a-f]+)", text).group(1), 16)
    return all(blocked >> (s - 1) & 1 for s in (signal.SIGINT, signal.SIGTERM))


def _terminal_dispositions() -> None:
    """SIGINT and SIGTERM at their default action in the child, as in a terminal's foreground
    job, whatever this tool inherited (a shell without job control starts a background job
    with SIGINT ignored; the kernel then discards a SIGINT before the CLI can block it)."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


def run_cli(args, cwd: Path, signal_at_s: float | None = None, sig=None, timeout_s=HANG_S,
            preexec=_terminal_dispositions, after_start: bool = False):
    """Run ``rrrvib args``; optionally send ``sig`` after ``signal_at_s`` (counted from the
    moment the CLI's signal watcher is installed if ``after_start``, i.e. past the
    interpreter's own start-up). Returns a dict with rc, stderr, hung, the peak RSS [MB], the
    seconds from the signal to the exit and whether the watcher was installed when the signal
    was sent."""
    proc = subprocess.Popen([PY, "-m", "rrrvib.cli", *map(str, args)], cwd=cwd, env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=preexec)
    t_sig = watcher = None
    if sig is not None:
        t_end = time.monotonic() + timeout_s
        while after_start and not _handler_installed(proc.pid) and time.monotonic() < t_end:
            time.sleep(0.002)
        time.sleep(signal_at_s)
        watcher = _handler_installed(proc.pid)
        t_sig = time.monotonic()
        os.kill(proc.pid, sig)  # not Popen.send_signal: its poll() would reap the child
    t0 = time.monotonic()
    hung = False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - t0 > timeout_s:
            hung = True
            proc.kill()
            pid, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.01)
    proc.returncode = os.waitstatus_to_exitcode(status)
    stderr = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    return {"rc": proc.returncode, "stderr": stderr, "hung": hung,
            "rss_mb": usage.ru_maxrss / 1024.0,
            "exit_after_signal_s": (time.monotonic() - t_sig) if t_sig else None,
            "watcher_at_signal": watcher}


def _manifest(d: Path, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    lines = ["fs_hz = 1000.0"]
    for ic, q3 in enumerate([-1.2, -0.6]):
        for ax in "yz":
            cols = {f"force_{ax}": rng.normal(size=N_SAMPLES)}
            for c in ("accel_x", "accel_y", "accel_z"):
                cols[c] = rng.normal(size=N_SAMPLES) + 0.5 * cols[f"force_{ax}"]
            name = f"r{seed}_{ic}{ax}.npz"
            np.savez(d / name, **cols)
            lines += ["[[record]]", f'file = "{name}"', f'axis = "{ax}"',
                      f"q_rad = [0.0, 0.6, {q3}]"]
    m = d / f"manifest{seed}.toml"
    m.write_text("\n".join(lines) + "\n")
    return m


def _readable(path: Path, stage: str) -> bool:
    code = ("import sys\nfrom rrrvib.io.artifact import read_artifact\n"
            "read_artifact(sys.argv[1], sys.argv[2], check_provenance=False)\n")
    return subprocess.run([PY, "-c", code, str(path), stage], env=ENV,
                          capture_output=True).returncode == 0


class Target:
    """One command under attack: its working directory, its output, the old output's bytes."""

    def __init__(self, name, d: Path, args, out: Path, stage: str, old: bytes, duration_s):
        self.name, self.d, self.args, self.out, self.stage = name, d, args, out, stage
        self.old, self.old_sha, self.duration_s = old, hashlib.sha256(old).hexdigest(), duration_s

    def reset(self):
        for p in self.d.iterdir():
            if p.name.startswith(f".{self.out.name}."):
                p.unlink()
        for sub in ("figures", "report"):
            shutil.rmtree(self.d / sub, ignore_errors=True)
        (self.d / "summary.json").unlink(missing_ok=True)
        self.out.write_bytes(self.old)


def setup_targets(work: Path, synth: Path | None) -> list[Target]:
    d = work / "import"
    d.mkdir()
    old_m, new_m = _manifest(d, 1), _manifest(d, 2)
    t0 = time.monotonic()
    r = run_cli(["import", old_m, "-o", d / "old.h5"], d, timeout_s=300)
    assert r["rc"] == 0, r["stderr"]
    r = run_cli(["import", new_m, "-o", d / "new.h5"], d, timeout_s=300)
    assert r["rc"] == 0, r["stderr"]
    t_import = time.monotonic() - t0
    targets = [Target("import", d, ["import", new_m, "-o", d / "out.h5", "--force"],
                      d / "out.h5", "excite", (d / "old.h5").read_bytes(), t_import / 2)]
    di = work / "identify"
    di.mkdir()
    shutil.copy(d / "new.h5", di / "excite.h5")
    cfg = di / "c.toml"
    cfg.write_text("[identify]\nf_max_hz = 300.0\n")
    targets.append(Target("identify", di, ["identify", "excite.h5", "-o", di / "out.h5",
                                           "--force"], di / "out.h5", "identify",
                          b"old output, not HDF5\n", 5.0))
    if synth is not None:
        dv = work / "validate"
        dv.mkdir()
        shutil.copy(synth, dv / "synth.h5")
        targets.append(Target("validate", dv, ["validate", "synth.h5", "-o", dv / "out.h5",
                                               "--force"], dv / "out.h5", "validate",
                              b"old validate output\n", 4.0))
    return targets


def attack(target: Target, sig, at_s: float, after_start: bool = False) -> dict:
    target.reset()
    before = _listing(target.d)
    r = run_cli(target.args, target.d, at_s, sig, after_start=after_start)
    res = {"target": target.name, "signal": signal.Signals(sig).name, "at_s": round(at_s, 3),
           "rc": r["rc"], "hung": r["hung"], "exit_after_signal_s": r["exit_after_signal_s"],
           "watcher_at_signal": r["watcher_at_signal"]}
    out = target.out
    if not out.exists():
        res["lost"] = "output vanished"
    elif _sha(out) == target.old_sha:
        res["outcome"] = "old"
    elif _readable(out, target.stage):
        res["outcome"] = "new"
    else:
        res["lost"] = "output neither old nor a complete artifact"
    lines = r["stderr"].strip().splitlines()
    left = sorted(_listing(target.d) - before)
    if sig != signal.SIGKILL:
        if res.get("outcome") == "new" and r["rc"] == 0:
            res["outcome"] = "finished before the signal"
        elif not r["watcher_at_signal"] and r["rc"] in (1, -sig) and not r["hung"]:
            # within the interpreter's own start-up, before rrrvib's first line: the default
            # action (status -sig), or Python's KeyboardInterrupt (traceback, status 1 or -2)
            res["start_up"] = f"rc {r['rc']}"
        elif r["rc"] != 1 or len(lines) != 1 or "interrupted" not in lines[0]:
            res["bad_exit"] = f"rc {r['rc']}: {r['stderr'][-300:]}"
        temporaries = [p for p in left if Path(p).name.startswith(".")]
        if temporaries:
            res["left_behind"] = temporaries
        empty_dirs = [p for p in left if (target.d / p).is_dir() and not any((target.d / p).iterdir())]
        if empty_dirs:
            res["left_behind"] = res.get("left_behind", []) + empty_dirs
    else:
        res["stray_temporaries"] = sum(1 for p in left if p.endswith(".tmp"))
    return res


# ----------------------------------------------------------------------------------------
# bombs


def _excite_declared(path: Path, src: Path, shape=(4, 2, 16_000_000, 3)) -> None:
    import h5py

    shutil.copy(src, path)
    with h5py.File(path, "a") as fh:
        for key in ("force_3_n", "accel_3_m_s2", "encoder_rad"):
            if f"excite/{key}" in fh:
                del fh[f"excite/{key}"]
        q = fh["excite/q_config_rad"][()]
        axes = fh["excite/axes"].shape[0] if fh["excite/axes"].shape else 1
        shape = (q.shape[0], axes, shape[2], 3)
        for key in ("force_3_n", "accel_3_m_s2"):
            fh.create_dataset(f"excite/{key}", shape=shape, dtype="f8")


def _link(path: Path, src: Path, kind: str) -> None:
    import h5py

    shutil.copy(src, path)
    with h5py.File(path, "a") as fh:
        if kind == "cycle":
            fh["excite/back"] = fh["/"]
        elif kind == "external":
            fh["excite/extra"] = h5py.ExternalLink("elsewhere.h5", "/data")
        else:
            fh["excite/extra"] = h5py.SoftLink("/excite/fs_hz")


def _npz_bomb(path: Path, n_bytes: int) -> None:
    """A .npz whose members are zeros compressed ~1000x (a zip bomb)."""
    chunk = np.zeros(n_bytes // 8 // 4)
    np.savez_compressed(path, force_y=chunk, accel_x=chunk, accel_y=chunk, accel_z=chunk)


def _npy_lie(path: Path) -> None:
    """A .npz whose member's header declares 1e10 samples it does not hold."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (10_000_000_000,)}
    from numpy.lib import format as npy
    import io

    buf = io.BytesIO()
    npy.write_array_header_1_0(buf, header)
    with zipfile.ZipFile(path, "w") as zf:
        for name in ("force_y", "accel_x", "accel_y", "accel_z"):
            zf.writestr(f"{name}.npy", buf.getvalue() + b"\0" * 64)


def _recorded_config(path: Path, src: Path, key: str, value: str) -> None:
    import h5py

    shutil.copy(src, path)
    with h5py.File(path, "a") as fh:
        text = fh.attrs["config_toml"]
        text = text.decode() if isinstance(text, bytes) else text
        new = re.sub(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text)
        if new == text:
            new = text + f"\n[validate]\n{key} = {value}\n"
        fh.attrs["config_toml"] = new


def bombs(work: Path, excite: Path, synth: Path | None) -> list[tuple[str, list, Path]]:
    d = work / "bombs"
    d.mkdir()
    cases = []
    _excite_declared(d / "declared.h5", excite)
    cases.append(("excite file declaring never-written (n, m, 16e6, 3) datasets",
                  ["identify", "declared.h5", "-o", "i.h5"]))
    for kind in ("cycle", "external", "soft"):
        _link(d / f"{kind}.h5", excite, kind)
        cases.append((f"HDF5 {kind} link", ["identify", f"{kind}.h5", "-o", "i.h5"]))
    _npz_bomb(d / "bomb.npz", 400_000_000)
    (d / "bomb.toml").write_text('fs_hz = 1000.0\n[[record]]\nfile = "bomb.npz"\naxis = "y"\n'
                                 "q_rad = [0.0, 0.6, -1.2]\n")
    (d / "small.toml").write_text("memory_limit_gb = 0.2\n")
    cases.append((".npz zip bomb (%.1f MB expanding to 0.4 GB, limit 0.2 GB)"
                  % ((d / "bomb.npz").stat().st_size / 1e6),
                  ["import", "bomb.toml", "-c", "small.toml", "-o", "e.h5"]))
    _npy_lie(d / "lie.npz")
    (d / "lie.toml").write_text('fs_hz = 1000.0\n[[record]]\nfile = "lie.npz"\naxis = "y"\n'
                                "q_rad = [0.0, 0.6, -1.2]\n")
    cases.append((".npz member declaring 1e10 samples", ["import", "lie.toml", "-o", "e.h5"]))
    cases.append(("--config /dev/zero", ["excite", "-c", "/dev/zero", "-o", "e.h5"]))
    os.mkfifo(d / "fifo.toml")
    cases.append(("FIFO as config", ["excite", "-c", "fifo.toml", "-o", "e.h5"]))
    cases.append(("FIFO as manifest", ["import", "fifo.toml", "-o", "e.h5"]))
    (d / "long.toml").write_text("[excite]\nduration_s = 1e5\n")
    cases.append(("[excite] duration_s = 1e5", ["excite", "-c", "long.toml", "-o", "e.h5"]))
    if synth is not None:
        _recorded_config(d / "nfp.h5", synth, "n_freq_points", "1000000000")
        cases.append(("synth.h5 recording [validate] n_freq_points = 1e9",
                      ["validate", "nfp.h5", "-o", "v.h5"]))
    return [(name, args, d) for name, args in cases]


def run_bombs(cases, max_rss_mb: float) -> list[dict]:
    out = []
    for name, args, d in cases:
        before = _listing(d)
        r = run_cli(args, d, timeout_s=120)
        lines = r["stderr"].strip().splitlines()
        out.append({"case": name, "rc": r["rc"], "hung": r["hung"],
                    "peak_rss_mb": round(r["rss_mb"], 1), "message": lines[-1] if lines else "",
                    "one_line": len(lines) == 1, "bounded": r["rss_mb"] <= max_rss_mb,
                    "wrote": sorted(_listing(d) - before)})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=50, help="SIGKILL trials")
    ap.add_argument("--interrupts", type=int, default=100, help="SIGINT/SIGTERM trials")
    ap.add_argument("--synth", type=Path, default=ROOT / "runs" / "default" / "synth.h5",
                    help="a synth.h5 to validate (skipped if missing)")
    ap.add_argument("--excite", type=Path, default=None,
                    help="an excite.h5 for the HDF5 bombs (default: the import made here)")
    ap.add_argument("--max-rss-mb", type=float, default=1024.0)
    ap.add_argument("--targets", default="import,identify,validate",
                    help="commands to signal (comma-separated)")
    ap.add_argument("--no-bombs", action="store_true", help="skip the resource bombs")
    ap.add_argument("--after-start", action="store_true",
                    help="count each signal's moment from the CLI's start (its watcher "
                         "installed), not from the process's")
    ap.add_argument("--seed", type=int, default=20261216)
    ap.add_argument("--out", type=Path, default=None, help="write the full results as JSON")
    args = ap.parse_args(argv)
    rnd = random.Random(args.seed)
    synth = args.synth if args.synth and args.synth.is_file() else None
    with tempfile.TemporaryDirectory(prefix="rrrvib-attack-") as tmp:
        work = Path(tmp)
        targets = [t for t in setup_targets(work, synth if "validate" in args.targets else None)
                   if t.name in args.targets.split(",")]
        trials = []
        plan = ([signal.SIGKILL] * args.kills
                + [rnd.choice([signal.SIGINT, signal.SIGTERM]) for _ in range(args.interrupts)])
        rnd.shuffle(plan)
        for sig in plan:
            target = rnd.choice(targets)
            trials.append(attack(target, sig, rnd.uniform(0.05, 1.2 * target.duration_s),
                                 args.after_start))
        excite = args.excite or targets[0].d / "new.h5"
        bomb_results = ([] if args.no_bombs
                        else run_bombs(bombs(work, excite, synth), args.max_rss_mb))
    kills = [t for t in trials if t["signal"] == "SIGKILL"]
    ints = [t for t in trials if t["signal"] != "SIGKILL"]
    summary = {
        "sigkill": len(kills), "sigint_sigterm": len(ints),
        "interrupted_before_finishing": sum(t.get("outcome") != "finished before the signal"
                                            for t in ints),
        "hangs": sum(t["hung"] for t in trials),
        "lost": sum("lost" in t for t in trials),
        "bad_exit": sum("bad_exit" in t for t in ints),
        "before_watcher": sum(t["watcher_at_signal"] is False for t in ints),
        "start_up_default_action": sum("start_up" in t for t in ints),
        "left_behind": sum("left_behind" in t for t in ints),
        "sigkill_stray_temporaries": sum(t.get("stray_temporaries", 0) for t in kills),
        "outcomes": {o: sum(t.get("outcome") == o for t in trials)
                     for o in ("old", "new", "finished before the signal")},
        "max_exit_after_signal_s": round(max((t["exit_after_signal_s"] or 0) for t in ints), 3)
        if ints else None,
        "bombs": len(bomb_results),
        "bombs_refused_one_line": sum(b["rc"] == 1 and b["one_line"] and not b["wrote"]
                                      and not b["hung"] for b in bomb_results),
        "bombs_peak_rss_mb": max((b["peak_rss_mb"] for b in bomb_results), default=None),
    }
    print(json.dumps({"summary": summary, "bombs": bomb_results,
                      "failures": [t for t in trials if "lost" in t or "bad_exit" in t
                                   or "left_behind" in t or t["hung"]]}, indent=1))
    if args.out:
        args.out.write_text(json.dumps({"summary": summary, "trials": trials,
                                        "bombs": bomb_results}, indent=1) + "\n")
    ok = (summary["hangs"] == 0 and summary["lost"] == 0 and summary["bad_exit"] == 0
          and summary["left_behind"] == 0 and summary["bombs_refused_one_line"] == len(bomb_results)
          and all(b["bounded"] for b in bomb_results))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
