"""The Python API as users call it: the examples of docs/api.md run top to bottom, the
docstring examples (doctest), and what rrrvib.load returns checked against the file itself."""

from __future__ import annotations

import doctest
import importlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "data" / "excite_golden.h5"


def _blocks(md: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", md.read_text(encoding="utf-8"), flags=re.S)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """A working directory holding ``data/excite_golden.h5``, as the docs' examples expect."""
    (tmp_path / "data").mkdir()
    shutil.copy(GOLDEN, tmp_path / "data" / GOLDEN.name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_docs_api_examples_run(in_tmp, capsys):
    """Every ``python`` block of docs/api.md, in order, in one namespace (as in a notebook)."""
    blocks = _blocks(ROOT / "docs" / "api.md")
    assert len(blocks) >= 5
    ns: dict = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/api.md block {i}", "exec"), ns)  # noqa: S102
    out = capsys.readouterr().out
    assert "twin 1000.0 ('y', 'z') (4, 2, 16000, 3)" in out
    ident, design, res = ns["ident"], ns["design"], ns["res"]
    # the objects are the file's content: G_nom's coefficients as stored
    with h5py.File(ident.path) as fh:
        np.testing.assert_allclose(ns["G"].num[0][0], fh["nominal/y/num"][()], rtol=0, atol=0)
        H = fh["frf/H"][0, 0, 1]  # configuration 0, force y, channel y
    np.testing.assert_allclose(ns["H"].eval(2 * np.pi * ident.freq_hz[10:12]), H[10:12],
                               rtol=1e-12)
    with h5py.File(design.path) as fh:
        np.testing.assert_array_equal(ns["K"].A, fh["controller/y/implemented/A"][()])
        assert ns["c"].gamma == float(fh["controller/y/gamma"][()])
    # the |S| the docs compute with python-control agrees with validate's own (config 00)
    case = next(c for c in res.summary["cases"] if c["name"] == "y: config 00")
    printed = float(re.search(r"max \|S\| on config 0: (-?[\d.]+) dB", out).group(1))
    assert printed == pytest.approx(case["s_max_db"], abs=0.3)
    assert sorted(p.name for p in (in_tmp / "figures").iterdir()) == sorted(
        ["fig08_filter.png", "fig09_frf_y.png", "fig09_frf_z.png", "coherence_y.png",
         "coherence_z.png", "fig10_open_loop_y.png", "fig11_sensitivity_y.png"])
    assert "PASSED" in out or "FAILED" in out


_DOCTESTED = ("rrrvib", "rrrvib.api", "rrrvib.config", "rrrvib.contents", "rrrvib.validate.verdict")


@pytest.mark.parametrize("name", _DOCTESTED)
def test_docstring_examples(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    module = importlib.import_module(name)
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=True)
    assert attempted > 0 and failed == 0


@pytest.mark.parametrize("name", ["load", "run_excite", "run_identify", "run_synth",
                                  "run_validate", "run_stage", "plot", "show"])
def test_help_shows_numpydoc_with_an_example(name):
    import rrrvib

    doc = getattr(rrrvib, name).__doc__
    assert "Examples\n    --------\n    >>> import rrrvib" in doc or ">>> import rrrvib" in doc


def test_import_rrrvib_loads_nothing_else():
    code = ("import sys, rrrvib; print(sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('numpy', 'control', 'h5py', 'scipy', 'click', 'rrrvib')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout
    assert out.strip() == "['rrrvib']"


def test_load_refuses_what_is_not_a_stage_file(tmp_path):
    import rrrvib
    from rrrvib.errors import DataFormatError

    with pytest.raises(DataFormatError, match="not an HDF5 file"):
        rrrvib.load(ROOT / "README.md")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as fh:
        fh["x"] = 1
    with pytest.raises(DataFormatError, match="not an rrrvib stage file"):
        rrrvib.load(other)


def test_wrong_stage_input_and_config_errors(tmp_path):
    import rrrvib
    from rrrvib.errors import ConfigError, DataFormatError

    with pytest.raises(DataFormatError, match="is a 'excite' artifact, expected 'identify'"):
        rrrvib.run_synth(GOLDEN)
    with pytest.raises(DataFormatError, match="missing.h5: file not found"):
        rrrvib.run_stage("synth", tmp_path / "missing.h5")
    with pytest.raises(ConfigError, match=r"\[identify\] axes: cannot be written as TOML"):
        rrrvib.run_stage("identify", GOLDEN, config={"identify": {"axes": {1, 2}}})
    with pytest.raises(ConfigError, match="seed must be an integer"):
        rrrvib.run_identify(GOLDEN, config={"seed": -1}, output=tmp_path / "ident.h5")
    assert not (tmp_path / "ident.h5").exists()


def test_config_dict_is_merged_and_recorded():
    from rrrvib.config import load_config, merged_config, parse_config

    cfg0, text0 = load_config(ROOT / "configs" / "golden.toml")
    cfg, text = merged_config(text0, {"synth": {"axes": ["y", "z"]}, "seed": 7}, "golden")
    assert cfg["synth"]["axes"] == ["y", "z"] and cfg["seed"] == 7
    assert cfg["excite"] == cfg0["excite"]
    assert parse_config(text) == cfg
    full, full_text = load_config(ROOT / "configs" / "default.toml")
    from rrrvib.config import dump_config
    assert parse_config(dump_config(full)) == full
