"""CLI contract: one-line errors, exit codes, nothing written on failure."""

import pytest
from click.testing import CliRunner

from rrrvib.cli import main
from rrrvib.config import parse_config, with_seed
from rrrvib.errors import ConfigError


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_line_error(result, *fragments):
    assert result.exit_code == 1, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert "Traceback" not in result.output
    for frag in fragments:
        assert frag in lines[0], lines[0]


def test_help_lists_every_stage():
    r = invoke("--help")
    assert r.exit_code == 0
    for stage in ("excite", "import", "identify", "synth", "validate"):
        assert stage in r.output
    for stage in ("excite", "identify", "synth", "validate", "import"):
        r = invoke(stage, "--help")
        assert r.exit_code == 0 and "--force" in r.output and "--debug" in r.output


def test_usage_error_exit_2():
    assert invoke("excite").exit_code == 2            # missing -o
    assert invoke("nonsense").exit_code == 2
    assert invoke("identify", "-o", "x.h5").exit_code == 2


def test_missing_and_invalid_config(tmp_path):
    out = tmp_path / "e.h5"
    r = invoke("excite", "-c", tmp_path / "none.toml", "-o", out)
    assert r.exit_code == 2 and r.output.strip().endswith("none.toml: configuration file not found")
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = [1\n")
    one_line_error(invoke("excite", "-c", bad, "-o", out), "bad.toml", "not valid TOML")
    bad.write_text("seed = 1\n[robots]\n")
    one_line_error(invoke("excite", "-c", bad, "-o", out), "unknown top-level key", "robots")
    bad.write_text("seed = -3\n")
    one_line_error(invoke("excite", "-c", bad, "-o", out), "seed")
    assert not out.exists()


def test_existing_output_without_force_is_untouched(tmp_path):
    out = tmp_path / "e.h5"
    out.write_bytes(b"precious")
    cfg = tmp_path / "c.toml"
    cfg.write_text("seed = 1\n")
    one_line_error(invoke("excite", "-c", cfg, "-o", out), "exists", "--force")
    assert out.read_bytes() == b"precious"


def test_wrong_stage_input(tmp_path):
    junk = tmp_path / "j.h5"
    junk.write_bytes(b"\x00" * 64)
    for stage in ("identify", "synth", "validate"):
        one_line_error(invoke(stage, junk, "-o", tmp_path / "o.h5"), str(junk), "not an HDF5 file")
        r = invoke(stage, tmp_path / "missing.h5", "-o", tmp_path / "o.h5")
        assert r.exit_code == 2 and r.output.strip().endswith("missing.h5: file not found")
    assert not (tmp_path / "o.h5").exists()


def test_seed_override_recorded_in_text():
    text = "seed = 5\n# seed = 9 stays a comment\n[excite]\nseed_like = 3\n"
    cfg, new = with_seed(parse_config(text), text, 11)
    assert cfg["seed"] == 11 and parse_config(new)["seed"] == 11
    assert "seed_like = 3" in new
    with pytest.raises(ConfigError):
        with_seed(cfg, text, -1)


@pytest.mark.parametrize("section, table, message", [
    ("identify", {"fit_nb": "a"}, '[identify] fit_nb must be "auto" or an integer'),
    ("identify", {"bandpass_band_hz": 5}, "[identify] bandpass_band_hz must be \"auto\" or a list of 2"),
    ("synth", {"wp_s_max_db": "x"}, "[synth] wp_s_max_db must be a finite number"),
    ("synth", {"delay_samples": 1.5}, "[synth] delay_samples must be an integer"),
    ("synth", {"perturb_gain_scale": 3}, "[synth] perturb_gain_scale must be a non-empty list"),
    ("validate", {"letters_text": "Q"}, "[validate] letters_text: 'Q' not in the stroke font"),
])
def test_wrong_typed_config_values_are_one_clear_error(section, table, message):
    from rrrvib.errors import ConfigError
    from rrrvib.ident.options import IdentifyOptions
    from rrrvib.synth.options import SynthOptions
    from rrrvib.validate.options import ValidateOptions

    parse = {"identify": IdentifyOptions, "synth": SynthOptions,
             "validate": ValidateOptions}[section].from_table
    with pytest.raises(ConfigError) as exc:
        parse(table)
    assert str(exc.value).startswith(message)
