"""Synth on "other machines" with every default: the design follows the identified plant and
is judged on the measured FRFs; a design the measurements destabilise is refused."""

from __future__ import annotations

import numpy as np
import control as ct
import pytest

from rrrvib.analysis.loop import closed_loop_poles
from rrrvib.analysis.lti import discretize_plant
from rrrvib.errors import ConfigError
from rrrvib.specs import Specs
from rrrvib.synth.auto import (TWIN_DESIGN, design_loops, dominant_mode, plant_gain,
                               resolve_defaults)
from rrrvib.synth.options import SynthOptions
from rrrvib.synth.stage import design_axes, measured_verdict
from machines import modal_identification, modal_model, modal_tf

#: name -> (modal model, sampling rate [Hz], the dominant mode [Hz], the loop's unit)
MACHINES = {
    "120 Hz structure at 1024 Hz": (
        modal_model([120.0, 310.0], [0.005, 0.008], [1.0, 0.6], [1.0, -0.8]), 1024.0, 120.0,
        "(m/s^2)/N"),
    "2-mode 300 Hz structure at 5000 Hz": (
        modal_model([300.0, 520.0], [0.004, 0.006], [1.0, 0.6], [1.0, 0.8]), 5000.0, 300.0,
        "(m/s^2)/N"),
    "torque to velocity at 2000 Hz": (
        modal_model([80.0, 230.0], [0.006, 0.003], [0.8, 0.5], [1.0, 0.7], kind="velocity",
                    input_kind="torque"), 2000.0, 80.0, "(m/s)/(N*m)"),
}


@pytest.fixture(scope="module", params=list(MACHINES))
def machine(request):
    model, fs, mode, unit = MACHINES[request.param]
    G = modal_tf(model)
    ident = modal_identification(G, fs, unit=unit)
    designs = design_axes(ident, SynthOptions(solver="riccati"), Specs())
    return G, fs, mode, ident, designs


def test_defaults_follow_the_plant(machine):
    G, fs, mode, ident, designs = machine
    d = designs["tip"]
    assert d.mode_freq_hz == pytest.approx(mode, rel=1e-6)
    assert d.dt == pytest.approx(1.0 / fs)
    basis, w = d.info["design_basis"], d.info["weights_resolved"]
    assert basis["source"] == "import" and basis["freq_ratio"] == pytest.approx(mode / 28.0)
    assert w["wu_low_hz"] == pytest.approx(20.0 * mode / 28.0)
    assert w["wu_high_hz"] == pytest.approx(45.0 * mode / 28.0)
    # levels follow the plant's gain: a plant c times stronger, W_u c times larger
    c = plant_gain(G, mode) / 2.36
    assert w["wu_band_db"] == pytest.approx(-5.0 + 20 * np.log10(c))
    assert w["force_gain"] == pytest.approx(0.15 / c)
    assert basis["cl_band_hz"] == pytest.approx([15.0 * mode / 28.0, 60.0 * mode / 28.0])


def test_design_verified_on_every_measured_frf(machine):
    G, fs, mode, ident, designs = machine
    d = designs["tip"]
    rows = d.verification["measured"]
    assert len(rows) == 1 and d.specs["measured_frf"]["ok"]
    r = rows[0]
    # the Nyquist verdict on the measured lines against the closed-loop poles of the sampled
    # true plant with the compensator
    poles = closed_loop_poles(discretize_plant(G, 1.0 / fs), d.K_impl)
    assert r["stable"] and np.max(np.abs(poles)) < 1.0
    assert r["pm_deg"] >= 30.0 and r["s_max_db"] <= 7.0 and r["s_at_mode_db"] <= -14.0
    assert r["mode_hz"] == pytest.approx(mode, rel=0.01)
    ok, lines = measured_verdict(designs, Specs(), accept=False)
    assert ok and lines[-1] == "verdict: specs met on every measured FRF"


def test_unmodelled_resonance_on_the_data_fails_with_config_and_spec_named():
    model, fs, mode, unit = MACHINES["120 Hz structure at 1024 Hz"]
    G = modal_tf(model)
    # the second measurement holds a resonance the model lacks, 10x the plant at 150 Hz, where
    # the compensator (notch W_u 30 % wide around 120 Hz) still acts
    w, z = 2 * np.pi * 150.0, 0.005
    extra = ct.tf([10.0 * abs(complex(G(1j * w))) * 2 * z * w * w], [1.0, 2 * z * w, w * w])
    bad = ct.tf(ct.ss(G) + ct.ss(extra))
    ident = modal_identification(G, fs, G_measured=[G, bad], unit=unit)
    designs = design_axes(ident, SynthOptions(solver="riccati"), Specs())
    d = designs["tip"]
    assert d.specs["phase_margin_deg"]["ok"] and d.specs["s_max_db"]["ok"]  # the model's loop
    good, worse = d.verification["measured"]
    assert good["passed"] and not worse["passed"]
    poles = closed_loop_poles(discretize_plant(bad, 1.0 / fs), d.K_impl)
    assert worse["stable"] == bool(np.max(np.abs(poles)) < 1.0)
    ok, lines = measured_verdict(designs, Specs(), accept=False)
    assert not ok and "tip: config 01" in lines[-1] and "config 00" not in lines[-1]
    ok, lines = measured_verdict(designs, Specs(), accept=True)
    assert ok and "accepted by [synth] accept_failed_specs = true" in lines[-1]


def test_dominant_mode_is_the_highest_peak_in_the_band():
    # acceleration peaks phi^2 / (2 zeta): 120 Hz 100, 310 Hz 30; a 50 Hz mode out of the band
    G = modal_tf(modal_model([50.0, 120.0, 310.0], [0.001, 0.005, 0.008], [1.0, 1.0, 0.6],
                             [1.0, 1.0, -0.8]))
    assert dominant_mode(G, (80.0, 400.0)) == pytest.approx(120.0, rel=1e-9)
    assert dominant_mode(G, (1.0, 400.0)) == pytest.approx(50.0, rel=1e-9)
    with pytest.raises(ValueError, match="no lightly damped resonance between 400 and 500 Hz"):
        dominant_mode(G, (400.0, 500.0))
    with pytest.raises(ValueError, match=r"^the nominal model has no lightly damped resonance "
                                         r"between 400 and 500 Hz: set \[specs\] mode_hz"):
        resolve_defaults(SynthOptions(), Specs(), G, source="import", band_hz=(400.0, 500.0))


def test_axes_default_and_unknown_loop():
    assert design_loops(SynthOptions(), ("y", "z"), "twin") == ("y",)
    assert design_loops(SynthOptions(), ("tip", "base"), "import") == ("tip", "base")
    assert design_loops(SynthOptions(axes=("base",)), ("tip", "base"), "import") == ("base",)
    with pytest.raises(ConfigError, match=r"^\[synth\] axes: 'y' is not a loop of the "
                                          r"identification \(its loops: tip, base\)$"):
        design_loops(SynthOptions(axes=("y",)), ("tip", "base"), "import")


def test_twin_auto_is_the_twin_design():
    from plants import tip_plant

    opts, specs, basis = resolve_defaults(SynthOptions(), Specs(), tip_plant())
    assert {k: getattr(opts, k) for k in TWIN_DESIGN} == TWIN_DESIGN
    assert specs.mode_hz == 28.0 and basis.freq_ratio == 1.0 and basis.gain_ratio == 1.0


def _cli(*args):
    from click.testing import CliRunner
    from rrrvib.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def test_cli_exits_1_when_the_measured_frf_is_destabilised(tmp_path):
    from plants import ANALYTIC_SYNTH_CONFIG, analytic_identification
    from rrrvib.io.artifact import write_artifact

    tree = analytic_identification()
    f = tree["frf"]["freq_hz"]
    w, z = 2 * np.pi * 50.0, 0.01
    s = 2j * np.pi * f
    tree["frf"]["H"][1, 0, 1] += 10.0 * 2 * z * w * w / (s * s + 2 * z * w * s + w * w)
    ident = write_artifact(tmp_path / "ident.h5", "identify", tree,
                           config_text=ANALYTIC_SYNTH_CONFIG, seed=7)
    before = sorted(p.name for p in tmp_path.iterdir())
    r = _cli("synth", ident, "-o", tmp_path / "synth.h5")
    assert r.exit_code == 1, r.output
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rrrvib synth: error: ")
    assert "y: config 01: unstable (Nyquist)" in err[0] and "config 00" not in err[0]
    assert "nothing written" in err[0] and "accept_failed_specs" in err[0]
    assert "y: 2 measured FRFs: 1 stable" in r.stdout
    assert "  FAILED y: config 01: unstable (Nyquist)" in r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    cfg = tmp_path / "accept.toml"
    cfg.write_text(ANALYTIC_SYNTH_CONFIG + "accept_failed_specs = true\n")
    r = _cli("synth", ident, "-c", cfg, "-o", tmp_path / "synth.h5")
    assert r.exit_code == 0, r.output
    assert "accepted by [synth] accept_failed_specs = true" in r.stdout
    assert (tmp_path / "synth.h5").is_file()


def test_band_pass_that_misses_the_mode_is_refused_with_the_key_named():
    from plants import bandpass_ba
    from rrrvib.synth.stage import check_filter_passes_mode
    from scipy.signal import freqz

    F = bandpass_ba(1000.0)                       # 10-60 Hz
    check_filter_passes_mode(F, 1000.0, 28.0, "y")
    rel_db = 20 * np.log10(abs(freqz(*F, worN=[120.0], fs=1000.0)[1][0])
                           / np.max(np.abs(freqz(*F, worN=4096, fs=1000.0)[1])))
    assert rel_db < -3.0                          # the oracle: the filter's own response
    with pytest.raises(ConfigError, match=r"^loop tip: the identification's band-pass is -\d+ dB "
                                          r"below its peak at the 120.0 Hz mode; identify "
                                          r"again with \[identify\] bandpass_band_hz around it "
                                          r"\(e.g. \[43, 257\]\)$"):
        check_filter_passes_mode(F, 1000.0, 120.0, "tip")


def test_a_plant_far_from_unit_gain_is_designed_in_the_twins_numbers():
    # the 80 Hz velocity machine read as a displacement sensor with a 1e-6 gain: the design
    # is posed on P / c (c the gain relative to the twin's) and is the same loop
    model, fs, mode, unit = MACHINES["torque to velocity at 2000 Hz"]
    G = modal_tf(model)
    designs = {}
    for k in (1.0, 1e-6):
        ident = modal_identification(k * G, fs, unit=unit)
        designs[k] = design_axes(ident, SynthOptions(), Specs())["tip"]
    a, b = designs[1.0], designs[1e-6]
    assert b.info["plant_scale"] == pytest.approx(1e-6 * a.info["plant_scale"], rel=1e-9)
    assert [s["engine"] for s in b.info["steps"]] == ["ipm"] * 4  # no step needs Clarabel
    assert b.gamma == pytest.approx(a.gamma, rel=1e-3)
    # the compensator is 1e6 times stronger, the loop the same
    f = np.geomspace(5.0, 0.45 * fs, 400)
    from rrrvib.analysis.freqresp import freqresp_points

    La = freqresp_points(a.K_impl, f) * 1.0
    Lb = freqresp_points(b.K_impl, f) * 1e-6
    np.testing.assert_allclose(Lb, La, rtol=2e-2, atol=1e-3 * np.max(np.abs(La)))
    assert b.verification["measured"][0]["passed"]
