"""Shared test set-up: the tool directory on ``sys.path`` (``import golden``), the small
configurations and the environment helpers several test files use.

``tests/`` itself is on ``sys.path`` when pytest collects (no ``__init__.py``), so test files
import ``plants`` (the representative test plants) and the helpers here (``from conftest
import ...``).
"""

from __future__ import annotations

import json
import os
import stat
import sys
from contextlib import contextmanager
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "tools") not in sys.path:
    sys.path.insert(0, str(ROOT / "tools"))


def excite_toml(seed: int, duration_s: float, q3_grid_rad, *, q2_grid_rad=(0.6,),
                axes=("y",), warmup_s: float = 0.5) -> str:
    """A short excitation configuration: one ``q2``, the given ``q3`` grid, ``[excite]`` only."""
    lists = {k: json.dumps(list(v)) for k, v in  # a JSON list of numbers or strings is TOML
             (("axes", axes), ("q2", q2_grid_rad), ("q3", q3_grid_rad))}
    return (f"seed = {seed}\n\n[excite]\naxes = {lists['axes']}\nduration_s = {duration_s!r}\n"
            f"warmup_s = {warmup_s!r}\nq2_grid_rad = {lists['q2']}\nq3_grid_rad = {lists['q3']}\n")


@contextmanager
def read_only(directory: Path):
    """``directory`` made read-only for the block (its mode restored after); skips the test
    when the user's privileges ignore directory modes."""
    directory.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        if os.access(directory, os.W_OK):
            pytest.skip("privileged user: directory modes do not apply")
        yield directory
    finally:
        directory.chmod(stat.S_IRWXU)


@pytest.fixture(scope="session")
def analytic_synth(tmp_path_factory) -> Path:
    """A synth.h5 (and its ident.h5 beside it) made in seconds by the synth stage on the
    analytic tip plant's identification (``plants.analytic_identification``)."""
    from plants import ANALYTIC_SYNTH_CONFIG, analytic_identification
    from rrrvib.config import parse_config
    from rrrvib.io.artifact import write_artifact
    from rrrvib.synth.stage import read_input, run_synth

    d = tmp_path_factory.mktemp("analytic")
    ident = write_artifact(d / "ident.h5", "identify", analytic_identification(),
                           config_text=ANALYTIC_SYNTH_CONFIG, seed=7)
    return run_synth(read_input(ident), parse_config(ANALYTIC_SYNTH_CONFIG),
                     ANALYTIC_SYNTH_CONFIG, d / "synth.h5", exports=False, plots=False)
