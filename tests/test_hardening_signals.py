"""SIGINT and SIGTERM at any moment: exit 1 promptly with one line, nothing left behind; a
sample of the attack matrix (tools/attack_matrix.py; its full run is reported in
docs/errors.md)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import attack_matrix  # noqa: E402



@pytest.mark.parametrize("sig, delay_s", [(signal.SIGTERM, 0.4), (signal.SIGINT, 0.4),
                                          (signal.SIGTERM, 1.5), (signal.SIGINT, 2.5)])
def test_early_signal_in_validate(tmp_path, analytic_synth, sig, delay_s):
    """While validate reads its input in the background and imports its libraries (where
    SIGINT used to hang at exit on h5py's lock, and SIGTERM left a .tmp and empty report/):
    exit 1 within seconds, the one line, no file written."""
    for name in ("synth.h5", "ident.h5"):
        shutil.copy(analytic_synth.with_name(name), tmp_path / name)
    # counted from the CLI's watcher (the interpreter's own start-up is a documented limit)
    r = attack_matrix.run_cli(["validate", "synth.h5", "-o", "v.h5"], tmp_path, delay_s, sig,
                              timeout_s=30, after_start=True)
    assert not r["hung"]
    if r["rc"] == 0:
        pytest.skip("validate finished before the signal")
    assert r["rc"] == 1, r["stderr"]
    assert r["stderr"].strip().splitlines() == ["rrrvib validate: error: interrupted; no output written"]
    assert r["exit_after_signal_s"] < 10
    assert sorted(os.listdir(tmp_path)) == ["ident.h5", "synth.h5"]


def test_sigterm_while_writing_cleans_up(tmp_path):
    """SIGTERM to ``rrrvib import`` while it writes: rc 1 (not -15), no temporary left."""
    d = tmp_path
    m = attack_matrix._manifest(d, 5)
    proc = subprocess.Popen([sys.executable, "-m", "rrrvib.cli", "import", str(m), "-o",
                             str(d / "e.h5")], cwd=d, env=attack_matrix.ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t_end = time.monotonic() + 120
    while not any(p.endswith(".tmp") for p in os.listdir(d)) and proc.poll() is None:
        assert time.monotonic() < t_end
        time.sleep(0.002)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    if proc.returncode == 0:
        pytest.skip("import finished before the signal")
    assert proc.returncode == 1, err
    assert err.decode().strip() == "rrrvib import: error: interrupted; no output written"
    assert not [p for p in os.listdir(d) if p.startswith(".")] and not (d / "e.h5").exists()


def test_attack_matrix_sample(tmp_path, capsys):
    """10 SIGKILL and 10 SIGINT/SIGTERM at random moments of ``rrrvib import`` once the CLI
    runs (a signal within the interpreter's own start-up is a documented limitation): 0 hangs,
    nothing lost, every interrupt one line and exit 1 with nothing left behind."""
    out = tmp_path / "m.json"
    rc = attack_matrix.main(["--kills", "10", "--interrupts", "10", "--targets", "import",
                             "--no-bombs", "--after-start", "--seed", "7", "--out", str(out)])
    summary = json.loads(out.read_text())["summary"]
    print(json.dumps(summary))
    assert summary["sigkill"] == 10 and summary["sigint_sigterm"] == 10
    assert (summary["hangs"], summary["lost"], summary["bad_exit"], summary["left_behind"]) == (0, 0, 0, 0)
    assert rc == 0


def _program(code: str, *args, cwd=None):
    """Run ``code`` then ``rrrvib.cli`` as the program ``rrrvib args`` in a fresh interpreter."""
    script = code + ("\nimport sys\nsys.argv = ['rrrvib', *sys.argv[1:]]\n"
                     "from rrrvib.cli import main\nmain()\n")
    return subprocess.run([sys.executable, "-c", script, *map(str, args)], cwd=cwd,
                          env=attack_matrix.ENV, capture_output=True, timeout=60)


def test_watcher_installed_before_heavy_imports():
    """The program blocks SIGINT and SIGTERM (its watcher takes them) before it imports
    anything but the interrupt module and what that needs: the window in which a signal gets
    Python's default handling is the interpreter's own start-up only."""
    code = """
import atexit, signal, sys
before = []
class Spy:
    @staticmethod
    def find_spec(name, path=None, target=None):
        if signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, []):
            before.append(name)
        return None
sys.meta_path.insert(0, Spy)
atexit.register(lambda: sys.stderr.write("BEFORE " + " ".join(before) + "\\n"))
"""
    r = _program(code, "--version")
    assert r.returncode == 0, r.stderr
    line = [x for x in r.stderr.decode().splitlines() if x.startswith("BEFORE")][0]
    before = set(line.split()[1:])
    assert before <= {"rrrvib", "rrrvib.cli", "rrrvib.io", "rrrvib.io.interrupt", "signal",
                      "threading", "_weakrefset", "contextlib", "__future__"}, before


def test_sigint_caught_by_python_before_the_block(tmp_path):
    """A SIGINT that Python's own handler took just before the program blocked the signals
    (raised as KeyboardInterrupt by ``pthread_sigmask``): status 1 and the one line, as from
    the watcher, not a traceback."""
    code = """
import signal
_mask = signal.pthread_sigmask
def pthread_sigmask(*args):
    _mask(*args)
    signal.pthread_sigmask = _mask
    raise KeyboardInterrupt
signal.pthread_sigmask = pthread_sigmask
"""
    r = _program(code, "show", tmp_path / "x.h5", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stderr.decode().strip() == "rrrvib show: error: interrupted; no output written"
    assert os.listdir(tmp_path) == []
