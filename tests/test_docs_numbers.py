"""Numbers quoted in README.md and docs/*.md are the results they quote (tools/docs_numbers.py):
each marked number equals its value in data/golden.json or data/default_run.json at the
precision printed, and the markers cover the README's account of the default run."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import docs_numbers  # noqa: E402


def test_every_marked_number_matches_its_result():
    assert docs_numbers.check() == []


def test_the_readme_default_run_paragraph_is_marked():
    """Every number of "What the default run gives" carries a marker, but the targets (20 dB,
    4x, 2x, 20 dB ring-down), the count of targets, the error band (10-100 Hz), the mode's
    28 Hz name and the z3 force level (8 N), which are configuration or words."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    para = text.split("## What the default run gives", 1)[1].split("\n## ", 1)[0]
    import re

    bare = re.sub(r"<!--(?:golden|run):[^>]*-->\s*[-−+]?\d+(?:\.\d+)?", "", para)
    bare = re.sub(r"`[^`]*`|\[[^\]]*\]\([^)]*\)", "", bare)  # file names, links
    left = re.findall(r"(?<![A-Za-z_\d.])\d+(?:\.\d+)?", bare)
    assert sorted(left) == sorted(["8", "28", "20", "20", "4", "10", "100", "2"]), left
    assert len([m for m in docs_numbers.markers([ROOT / "README.md"]) if m[2] == "run"]) >= 20


@pytest.mark.parametrize("printed, value, ok", [
    ("1.82", 1.820152, True), ("1.8", 1.820152, True), ("1.821", 1.820152, False),
    ("−27.3", -27.2728, True), ("-27.2", -27.2728, False), ("0.87", 0.8672, True),
    ("24", 24, True), ("0.0", -0.01, True), ("46.2", 46.22447, True), ("46.3", 46.22447, False),
])
def test_precision_as_printed(printed, value, ok):
    assert (docs_numbers.mismatch(value, printed) is None) is ok


def test_a_drifted_number_is_reported(tmp_path):
    doc = tmp_path / "d.md"
    golden = json.loads(docs_numbers.GOLDEN.read_text())
    gamma = golden["synth"]["y"]["gamma"]
    doc.write_text(f"γ <!--golden:synth.y.gamma-->{gamma:.3f} and "
                   f"<!--golden:synth.y.gamma-->{gamma + 0.01:.3f}, "
                   "<!--run:synth.y.nonesuch-->1.0\n")
    problems = docs_numbers.check([doc])
    assert len(problems) == 2, problems
    assert "synth.y.gamma printed" in problems[0] and "no such value" in problems[1]
