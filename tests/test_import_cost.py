"""What the CLI and the identify stage import: the start-up cost of a short ``rrrvib identify``.

``rrrvib identify`` on a 1024-sample record has a 2 s target (bench/bench_speed_targets.py),
most of it python-control's import; the heavy libraries it does not need (the LMI solvers,
numba, and for the modules below python-control and matplotlib) must stay out of the process.
Each check runs a fresh interpreter and reads its ``sys.modules``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("cvxpy", "clarabel", "matplotlib", "numba", "control")


def _loaded(code: str, cwd=None) -> set:
    """Top-level packages in ``sys.modules`` after running ``code`` in a fresh interpreter
    (its last stdout line)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    probe = (code + "\nimport sys, json\n"
             "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         env=env, cwd=cwd, timeout=300)
    assert out.returncode == 0, out.stderr
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("module", ["rrrvib.cli", "rrrvib.ident.stage", "rrrvib.ident.options",
                                    "rrrvib.ident"])
def test_module_imports_no_heavy_library(module):
    loaded = _loaded(f"import {module}")
    assert "rrrvib" in loaded
    assert not loaded & set(HEAVY), f"{module} imports {sorted(loaded & set(HEAVY))}"


def test_the_probe_sees_a_heavy_import():
    """The probe itself: a module that does import python-control is reported."""
    assert {"control", "matplotlib"} <= _loaded("import rrrvib.ident.identify")


def test_identify_of_a_short_record_loads_no_solver_and_no_numba(tmp_path):
    """A whole ``rrrvib identify`` of a 1024-sample single-input record: python-control and
    matplotlib (models, figures) but neither the LMI solvers nor numba."""
    from rrrvib.testing.corpus import make_case
    from rrrvib.testing.manifests import write_robot_import

    case = make_case(105, name="short", excitation="random", n_samples=1024, noise_rel=0.01)
    manifest = write_robot_import(case, tmp_path)
    # 1024 samples of noise cannot resolve the lightly damped modes: the cost, not the fit
    (tmp_path / "loose.toml").write_text("[identify]\nfit_error_max_db = 200.0\n")
    code = ("import sys, runpy\n"
            "def run(*argv):\n"
            "    sys.argv = ['rrrvib', *argv]\n"
            "    try:\n"
            "        runpy.run_module('rrrvib.cli', run_name='__main__')\n"
            "    except SystemExit as exc:\n"
            "        assert exc.code in (0, None), exc.code\n"
            f"run('import', {str(manifest)!r}, '-o', 'excite.h5', '-q')\n"
            "run('identify', 'excite.h5', '-o', 'ident.h5', '-q', '-c', 'loose.toml')\n")
    loaded = _loaded(code, cwd=tmp_path)
    assert (tmp_path / "ident.h5").is_file() and (tmp_path / "figures").is_dir()
    assert {"control", "matplotlib", "h5py"} <= loaded
    assert not loaded & {"cvxpy", "clarabel", "numba"}, sorted(loaded & {"cvxpy", "clarabel",
                                                                         "numba"})
