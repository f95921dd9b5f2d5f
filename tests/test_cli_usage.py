"""Usage contract of every command: help with an example and defaults written one way, exit 2
for usage errors (a missing input file is one), a wrong-stage input naming the command that
makes the right one, -q/-v on every stage and on ``rrrvib run``."""

from __future__ import annotations

import re
import shutil

import h5py
import pytest
from click.testing import CliRunner

from rrrvib.cli import main

COMMANDS = ["excite", "import", "identify", "synth", "validate", "run", "export", "show"]


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.mark.parametrize("command", [None] + COMMANDS)
def test_help_has_an_example_and_one_default_style(command):
    r = invoke(*([command] if command else []), "--help")
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())  # click wraps lines
    example = re.search(r"Example[^:]*: (rrrvib [^\n]*?)(?: Options:| Commands:)", text)
    assert example, r.output
    if command:
        assert example.group(1).startswith(f"rrrvib {command}"), example.group(1)
    assert "(default" not in text.lower(), r.output          # only "[default: ...]"
    for option in re.findall(r"\[default: ([^\]]*)\]", text):
        assert option.strip() and not option.startswith("("), option


MISSING = {
    "excite": ("excite", "-c", "{d}/none.toml", "-o", "{d}/e.h5"),
    "import": ("import", "{d}/none.toml", "-o", "{d}/e.h5"),
    "import -c": ("import", "{d}/m.toml", "-c", "{d}/none.toml", "-o", "{d}/e.h5"),
    "identify": ("identify", "{d}/none.h5", "-o", "{d}/i.h5"),
    "identify -c": ("identify", "{d}/m.toml", "-c", "{d}/none.toml", "-o", "{d}/i.h5"),
    "synth": ("synth", "{d}/none.h5", "-o", "{d}/s.h5"),
    "validate": ("validate", "{d}/none.h5", "-o", "{d}/v.h5"),
    "run": ("run", "-c", "{d}/none.toml", "-d", "{d}/run"),
    "export": ("export", "{d}/none.h5", "--c", "{d}/c"),
    "show": ("show", "{d}/none.h5"),
}


@pytest.mark.parametrize("case", sorted(MISSING))
def test_missing_input_is_a_usage_error(tmp_path, case):
    """Exit 2, one line naming the file, nothing created."""
    (tmp_path / "m.toml").write_text("fs_hz = 1000.0\n")
    (tmp_path / "dangling.h5").symlink_to(tmp_path / "gone.h5")
    args = [a.format(d=tmp_path) for a in MISSING[case]]
    r = invoke(*args)
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and r.stdout == "", r.output
    command = case.split()[0]
    assert lines[0].startswith(f"rrrvib {command}: error: {tmp_path}/none."), lines[0]
    assert lines[0].endswith("not found"), lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.h5", "m.toml"]


def test_dangling_symlink_input_is_missing(tmp_path):
    (tmp_path / "i.h5").symlink_to(tmp_path / "gone.h5")
    r = invoke("synth", tmp_path / "i.h5", "-o", tmp_path / "s.h5")
    assert r.exit_code == 2 and r.stderr.strip().endswith("i.h5: file not found"), r.output


MAKER = {"excite": "rrrvib excite or rrrvib import", "identify": "rrrvib identify",
         "synth": "rrrvib synth"}
READS = {"identify": "excite", "synth": "identify", "validate": "synth", "export": "synth",
         "show": None}


@pytest.mark.parametrize("command", ["identify", "synth", "validate", "export"])
@pytest.mark.parametrize("given", ["excite", "identify", "synth", "validate"])
def test_wrong_stage_input_names_the_command_that_makes_the_right_one(tmp_path, command,
                                                                      given):
    """Any stage file given to a command reading another: exit 1, one line saying what it is,
    what is expected and which command makes that."""
    if READS[command] == given:
        pytest.skip("the right stage")
    f = tmp_path / f"{given}.h5"
    with h5py.File(f, "w") as fh:  # the root attributes are checked first
        fh.attrs["stage"] = given
    args = {"export": (command, f, "--c", tmp_path / "c")}.get(
        command, (command, f, "-o", tmp_path / "o.h5"))
    r = invoke(*args)
    assert r.exit_code == 1, r.output
    lines = r.stderr.strip().splitlines()
    assert lines == [f"rrrvib {command}: error: {f}: is a '{given}' artifact, expected "
                     f"'{READS[command]}': {MAKER[READS[command]]} makes one"], r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [f.name]


def test_run_takes_quiet_and_verbose(tmp_path, monkeypatch):
    """``rrrvib run -q`` prints nothing, without it the per-stage lines are printed; -v is
    accepted (the pipeline itself replaced by a stand-in that reports one stage)."""
    import rrrvib.pipeline

    cfg = tmp_path / "c.toml"
    cfg.write_text("seed = 3\n")
    calls = []

    def run_pipeline(config_path, run_dir, *, echo, progress, stage_done):
        echo("excite: up to date")
        calls.append(config_path)
        return True

    monkeypatch.setattr(rrrvib.pipeline, "run_pipeline", run_pipeline)
    quiet = invoke("run", "-c", cfg, "-d", tmp_path / "run", "-q")
    loud = invoke("run", "-c", cfg, "-d", tmp_path / "run", "-v")
    assert quiet.exit_code == 0 and quiet.output == "", quiet.output
    assert loud.exit_code == 0 and loud.output == "excite: up to date\n", loud.output
    assert len(calls) == 2
