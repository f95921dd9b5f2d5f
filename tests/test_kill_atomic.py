"""Signals while a stage runs: SIGKILL leaves the old output or the new complete one, never a
corrupt file; Ctrl-C (SIGINT) exits 1 with one line and writes nothing.

A real ``rrrvib import`` (4 records of 60 000 samples, about 6 MB written with gzip) runs in a
subprocess; the kill lands at a random moment after its temporary output file appears, i.e.
while HDF5 data is being written, renamed or synced.
"""

from __future__ import annotations

import hashlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rrrvib.errors import RrrvibError
from rrrvib.io.excite_file import read_excite

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from attack_matrix import N_SAMPLES, _manifest  # noqa: E402  (4 records of 60 000 samples)

KILL_TRIALS = 24
PY = sys.executable
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1")

#: outcome of each kill trial, printed by the test for docs/errors.md
OUTCOMES: dict[str, int] = {}


def _import(manifest: Path, out: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen([PY, "-m", "rrrvib.cli", "import", str(manifest), "-o", str(out), *extra],
                            cwd=out.parent, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _temporaries(d: Path, name: str) -> list[str]:
    return [p for p in os.listdir(d) if p.startswith(f".{name}.")]


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _wait_for_temporary(proc, d: Path, name: str, timeout=60.0) -> bool:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if any(p.endswith(".tmp") for p in _temporaries(d, name)):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.001)
    raise AssertionError("the import never started writing")


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """Old and new outputs made without interruption, and the time the write phase takes."""
    d = tmp_path_factory.mktemp("kill")
    old_m, new_m = _manifest(d, 1), _manifest(d, 2)
    ref = d / "reference_new.h5"
    t0 = time.monotonic()
    p = _import(new_m, ref)
    assert _wait_for_temporary(p, d, ref.name)
    t_write0 = time.monotonic()
    out, err = p.communicate(timeout=120)
    write_s = time.monotonic() - t_write0
    assert p.returncode == 0, err
    out_old = d / "out.h5"
    p = _import(old_m, out_old)
    assert p.wait(timeout=120) == 0
    new = read_excite(ref)
    return {"dir": d, "old_bytes": out_old.read_bytes(), "new_manifest": new_m,
            "new_accel": new.get("excite/accel_3_m_s2"), "new_force": new.get("excite/force_3_n"),
            "write_s": write_s, "total_s": time.monotonic() - t0}


def test_sigkill_leaves_old_or_new_file(setup):
    d, out = setup["dir"], setup["dir"] / "out.h5"
    rnd = random.Random(20240501)
    old_sha = hashlib.sha256(setup["old_bytes"]).hexdigest()
    outcomes = {"old": 0, "new": 0, "killed_while_temporary_existed": 0}
    for trial in range(KILL_TRIALS):
        out.write_bytes(setup["old_bytes"])
        for t in _temporaries(d, out.name):
            os.unlink(d / t)
        p = _import(setup["new_manifest"], out, "--force")
        started = _wait_for_temporary(p, d, out.name)
        time.sleep(rnd.uniform(0.0, 1.2 * setup["write_s"]))
        during = started and p.poll() is None and any(t.endswith(".tmp") for t in _temporaries(d, out.name))
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=60)
        outcomes["killed_while_temporary_existed"] += during
        assert out.exists(), f"trial {trial}: the output vanished"
        if _sha(out) == old_sha:
            outcomes["old"] += 1
            continue
        try:
            art = read_excite(out)
        except RrrvibError as exc:
            pytest.fail(f"trial {trial}: corrupt output after SIGKILL: {exc}")
        np.testing.assert_array_equal(art.get("excite/accel_3_m_s2"), setup["new_accel"])
        np.testing.assert_array_equal(art.get("excite/force_3_n"), setup["new_force"])
        outcomes["new"] += 1
        # only the temporary of the killed write may remain, never under the output's name
        assert all(t.endswith((".tmp", ".probe")) for t in _temporaries(d, out.name))
    OUTCOMES.update(outcomes, trials=KILL_TRIALS)
    print(f"\nSIGKILL: {KILL_TRIALS} trials, {outcomes}; write phase {setup['write_s']:.2f} s")
    assert outcomes["old"] + outcomes["new"] == KILL_TRIALS
    assert outcomes["killed_while_temporary_existed"] >= KILL_TRIALS // 2


def test_sigint_while_writing(setup):
    """Ctrl-C during the HDF5 write: exit 1, one line, the old output byte-for-byte unchanged and
    the temporary file removed."""
    d, out = setup["dir"], setup["dir"] / "out.h5"
    rnd = random.Random(7)
    for trial in range(3):
        out.write_bytes(setup["old_bytes"])
        for t in _temporaries(d, out.name):
            os.unlink(d / t)
        p = _import(setup["new_manifest"], out, "--force")
        assert _wait_for_temporary(p, d, out.name)
        time.sleep(rnd.uniform(0.0, 0.3 * setup["write_s"]))
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=60)
        lines = stderr.decode().strip().splitlines()
        assert p.returncode == 1, stderr
        assert lines == ["rrrvib import: error: interrupted; no output written"], stderr
        assert stdout == b""
        assert out.read_bytes() == setup["old_bytes"]
        assert _temporaries(d, out.name) == []


def test_sigint_while_simulating(tmp_path):
    """Ctrl-C while the twin simulates (rrrvib excite): exit 1, one line, no output at all."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('seed = 3\n[excite]\naxes = ["y"]\nduration_s = 8.0\nwarmup_s = 0.5\n'
                   "q2_grid_rad = [0.6]\nq3_grid_rad = [-1.2, -0.6]\n")
    marker = tmp_path / "started"
    out = tmp_path / "e.h5"
    code = ("import pathlib, sys\nfrom rrrvib.cli import main\n"
            "pathlib.Path(sys.argv[1]).touch()\nmain(sys.argv[2:], prog_name='rrrvib')\n")
    p = subprocess.Popen([PY, "-c", code, str(marker), "excite", "-c", str(cfg), "-o", str(out)],
                         env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    t_end = time.monotonic() + 60
    while not marker.exists():
        assert p.poll() is None and time.monotonic() < t_end, p.communicate()
        time.sleep(0.005)
    time.sleep(1.0)
    assert p.poll() is None, "excite finished before the interrupt"
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 1, stderr
    assert stderr.decode().strip().splitlines() == ["rrrvib excite: error: interrupted; no output written"]
    assert sorted(os.listdir(tmp_path)) == ["c.toml", "started"]
