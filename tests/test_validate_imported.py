"""Validation of data from another machine (an identification marked ``source = "import"``):
judged on its measured FRFs and on re-measurements given with ``--frf``, around its own
mode, with a configuration that holds no twin key, without the twin's experiments."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import control as ct
import pytest
import scipy.signal as sps

from plants import TipPlantParams, bandpass_ba, representative_uncertainty_weight, tip_plant
from rrrvib.io.artifact import write_artifact
from rrrvib.validate.options import TWIN_CHECKS

ROOT = Path(__file__).resolve().parents[1]

#: the other machine: a 56 Hz first mode (the twin's: 28 Hz), sampled at 1024 Hz (the twin's
#: controller: 1000 Hz)
FS_HZ = 1024.0
MACHINE = TipPlantParams(clamped_freq_hz=(52.0, 300.0), pd_freq_hz=10.0)
MODE_HZ = 56.07          # the plant's first mode (mode_of of tip_plant(MACHINE))

#: no [robot], [controller], [sensor], [excite] nor [validate]: nothing of the twin
CONFIG = """seed = 3

[identify]
coherence_min = 0.8

[synth]
solver = "riccati"

[specs]
mode_hz = 55.0
"""

#: an unmodelled resonance in the re-measurement: accelerance a s^2 / (s^2 + 2 zeta w s + w^2)
EXTRA_MODE_HZ, EXTRA_ZETA, EXTRA_GAIN = 90.0, 0.005, 1.0


def _tf_arrays(sys_):
    tf = ct.tf(ct.ss(sys_))
    return np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)


def _freq_hz():
    return np.linspace(1.0, FS_HZ / 2, 800)


def _measured(gains, extra_mode=False):
    """(n_cfg, 1, 3, nf) FRFs: the machine's force -> accel in output 1 of three, each
    configuration scaled by its gain; with the unmodelled resonance when ``extra_mode``."""
    f = _freq_hz()
    s = 2j * np.pi * f
    h = np.asarray(tip_plant(MACHINE)(s)).reshape(-1)
    if extra_mode:
        w = 2 * np.pi * EXTRA_MODE_HZ
        h = h + EXTRA_GAIN * s ** 2 / (s ** 2 + 2 * EXTRA_ZETA * w * s + w ** 2)
    H = np.zeros((len(gains), 1, 3, f.size), complex)
    H[:, 0, 1] = np.asarray(gains)[:, None] * h
    return H


def machine_identification(gains=(1.0, 0.99), extra_mode=False) -> dict:
    """An identify artifact's tree of the other machine: loop "y" from input "force" [N] to
    output "accel" [m/s^2], ``source = "import"``, the exact FRFs (coherence 0.99)."""
    G, W_m = tip_plant(MACHINE), representative_uncertainty_weight(corner_hz=50.0)
    b, a = bandpass_ba(FS_HZ, (20.0, 110.0))
    H = _measured(gains, extra_mode)
    n = H.shape[0]
    num, den = _tf_arrays(G)
    wn, wd = _tf_arrays(W_m)
    return {
        "fs_hz": np.float64(FS_HZ), "axes": np.asarray(["y"]),
        "q_config_rad": np.zeros((n, 3)),
        "filter": {"b": b, "a": a, "sos": sps.tf2sos(b, a)},
        "frf": {"freq_hz": _freq_hz(), "H": H, "coherence": np.full(H.shape, 0.99)},
        "fit": {"y": {"num": np.vstack([num] * n), "den": np.vstack([den] * n),
                      "modal_freq_hz": np.array([[52.0, 300.0]] * n),
                      "modal_zeta": np.array([[0.01, 0.02]] * n)}},
        "nominal": {"y": {"num": num, "den": den}},
        "uncertainty": {"y": {"num": wn, "den": wd}},
        "source": "import",
        "inputs": np.asarray(["force"]), "input_units": np.asarray(["N"]),
        "input_kinds": np.asarray(["force"]),
        "outputs": np.asarray(["accel_a", "accel", "accel_b"]),
        "output_units": np.asarray(["m/s^2"] * 3),
        "output_kinds": np.asarray(["acceleration"] * 3),
        "loop_input": np.array([0]), "loop_output": np.array([1]),
    }


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    """ident.h5 and synth.h5 of the other machine, a re-measurement of 0.5 % lower gain
    (remeasured_ok.h5) and one with an unmodelled resonance (remeasured.h5), one
    configuration each."""
    from rrrvib.config import parse_config
    from rrrvib.synth.stage import read_input, run_synth

    d = tmp_path_factory.mktemp("machine")
    ident = write_artifact(d / "ident.h5", "identify", machine_identification(),
                           config_text=CONFIG, seed=3)
    synth = run_synth(read_input(ident), parse_config(CONFIG), CONFIG, d / "synth.h5",
                      exports=False, plots=False)
    write_artifact(d / "remeasured_ok.h5", "identify", machine_identification(gains=(0.995,)),
                   config_text=CONFIG, seed=3)
    write_artifact(d / "remeasured.h5", "identify",
                   machine_identification(gains=(1.0,), extra_mode=True),
                   config_text=CONFIG, seed=3)
    return d, Path(synth)


_RUN = """
import sys
from rrrvib.cli import main
try:
    main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print("MODULES", " ".join(sorted(m for m in sys.modules if m.startswith("rrrvib."))))
sys.exit(code)
"""


def _validate(d: Path, *args):
    """``rrrvib validate`` in a fresh interpreter; (exit status, output, loaded rrrvib modules)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", _RUN, "validate", "synth.h5", *args],
                       cwd=d, env=env, capture_output=True, text=True, timeout=300)
    lines = p.stdout.splitlines()
    modules = set(lines[-1].split()[1:]) if lines and lines[-1].startswith("MODULES") else None
    return p.returncode, "\n".join(lines[:-1]) + p.stderr, modules


def _never_simulated(modules):
    assert modules is not None
    twin = {m for m in modules if m.startswith(("rrrvib.sim", "rrrvib.excite.core",
                                                "rrrvib.validate.time_domain",
                                                "rrrvib.validate.experiments",
                                                "rrrvib.validate.twin_kd3"))}
    assert twin == set()


def _max_s_db(H, K, f):
    """max |1 / (1 - H K(e^{j w T}))| [dB] from the compensator's own matrices (the oracle)."""
    z = np.exp(2j * np.pi * f / FS_HZ)
    A, B, C, D = (np.asarray(x, float) for x in (K.A, K.B, K.C, K.D))
    Kz = np.array([(C @ np.linalg.solve(zk * np.eye(A.shape[0]) - A, B) + D).item() for zk in z])
    return float(np.max(-20 * np.log10(np.abs(1 - H * Kz))))


def test_imported_design_meeting_the_specs_passes_without_the_twin(machine):
    d, synth = machine
    code, out, modules = _validate(d, "-o", "validate.h5", "--frf", "remeasured_ok.h5")
    assert code == 0, out
    _never_simulated(modules)
    assert "PASSED (on the measured FRFs only; twin experiments not run)" in out
    s = json.loads((d / "summary.json").read_text())
    assert s["passed"] is True and s["data_source"] == "import"
    assert s["twin_experiments"] is False
    assert s["checks"] == {"frequency_cases": True}
    assert s["checks_run"] == ["frequency_cases"]
    assert set(s["checks_not_run"]) == set(TWIN_CHECKS) and "torque_limits" in TWIN_CHECKS
    assert "psd_peak_reduction_db" not in s and "torque_limit_violations" not in s
    from rrrvib.io.ident_file import read_ident

    unit = read_ident(d / "ident.h5").unit("y")       # the unit the identification declares
    assert s["units"] == {"y": unit} and "m/s^2" in unit and unit.endswith("N")
    # the mode judged is the machine's own (56 Hz), not the twin's 28 Hz
    assert s["mode_hz"]["y"] == pytest.approx(MODE_HZ, abs=0.05)
    measured = [c for c in s["cases"] if c["kind"] == "measured"]
    assert [c["name"] for c in measured] == ["y: config 00", "y: config 01"]
    (extra,) = [c for c in s["cases"] if c["kind"] == "extra"]
    assert extra["name"] == "y: remeasured_ok.h5" and extra["passed"] is True
    assert set(s["provenance"]["inputs"]) == {"synth", "frf1"}
    # every line up to the Nyquist frequency judged: max |S| as the compensator's own
    # frequency response gives it on the measured FRF
    from rrrvib.io.synth_file import read_synth

    K = read_synth(synth).controllers["y"].K_impl
    f = _freq_hz()
    H = _measured((1.0, 0.99))[:, 0, 1]
    H = np.vstack([H, _measured((0.995,))[:, 0, 1]])
    for c, h in zip(measured + [extra], H):
        assert c["s_max_db"] == pytest.approx(_max_s_db(h, K, f), abs=0.01)
        assert abs(c["mode_hz"] - MODE_HZ) < 1.0
    assert s["options"]["judge_band_hz"] == [0.0, FS_HZ / 2]
    # the report: the measured loops with the declared unit, no empty twin section
    rep = d / "report"
    html = (rep / "index.html").read_text()
    assert re.findall(r"<h2>([^<]*)</h2>", html) == [
        "Verdict", "Design", "Frequency domain", "Provenance and configuration"]
    assert "Loops on the measured FRFs" in html and f"[{unit}]" in html
    pngs = {p.stem for p in rep.glob("*.png")}
    assert {"fig09_frf", "fig10_open_loop", "fig11_sensitivity"} <= pngs
    assert not {p for p in pngs if p[:5] in ("fig03", "fig04", "fig05", "fig06", "fig07",
                                             "fig12", "fig13", "fig14", "fig15", "fig16")}
    verdict = html.split("<section id='verdict'>")[1].split("</section>")[0]
    assert "PSD" not in verdict and "torque-limit" not in verdict


def test_remeasured_frf_with_an_unmodelled_resonance_fails_naming_it(machine):
    d, synth = machine
    from rrrvib.io.synth_file import read_synth

    K = read_synth(synth).controllers["y"].K_impl
    h = _measured((1.0,), extra_mode=True)[0, 0, 1]
    oracle = _max_s_db(h, K, _freq_hz())
    assert oracle > 7.0          # the resonance breaks the max |S| <= 7 dB spec
    code, out, modules = _validate(d, "-o", "failed.h5", "--frf", "remeasured.h5", "--force")
    assert code == 1, out
    _never_simulated(modules)
    verdict = next(line for line in out.splitlines() if line.startswith("FAILED"))
    assert "y: remeasured.h5" in verdict
    assert f"max |S| {oracle:.2f} dB > 7 dB" in verdict
    row = next(line for line in out.splitlines() if line.startswith("y: remeasured.h5"))
    assert row.rstrip().endswith("NO")
    assert not (d / "failed.h5").exists()
    # the identification's own FRFs still pass: only the re-measurement fails
    assert "y: config 00" not in verdict and "y: config 01" not in verdict


def test_remeasurement_at_another_rate_is_refused(machine, tmp_path):
    d, _ = machine
    tree = machine_identification(gains=(1.0,))
    tree["fs_hz"] = np.float64(2048.0)
    write_artifact(d / "other_rate.h5", "identify", tree, config_text=CONFIG, seed=3,
                   force=True)
    code, out, _ = _validate(d, "-o", "rate.h5", "--frf", "other_rate.h5", "--force")
    assert code == 1
    assert "other_rate.h5: sampled at 2048 Hz, the compensator runs at 1024 Hz" in out
    assert "Traceback" not in out


def test_core_judges_a_loop_of_any_name_without_the_simulator(monkeypatch):
    """A loop named "tip" (no twin axis), its channel from loop_index: the measured loop is
    judged and the simulator is never called."""
    import importlib

    from rrrvib.validate.core import run_validation

    def forbidden(*a, **k):
        raise AssertionError("the simulator ran")

    # both imported before either is patched: excite.core binds simulate_batch at its import
    sim, excite = (importlib.import_module(m) for m in ("rrrvib.sim.simulate", "rrrvib.excite.core"))
    monkeypatch.setattr(sim, "simulate_batch", forbidden)
    monkeypatch.setattr(excite, "run_excitation", forbidden)
    design, frf, setup = _tip_case("import", loop="tip")
    K, H, f = design["tip"]["K_impl"], frf["H"], frf["freq_hz"]
    s = run_validation(design, frf, setup)["summary"]
    (case,) = s["cases"]
    assert case["name"] == "tip: config 00" and case["kind"] == "measured"
    assert s["checks_run"] == ["frequency_cases"] and s["twin_experiments"] is False
    assert case["mode_hz"] == pytest.approx(MODE_HZ, abs=1.0)
    assert case["s_max_db"] == pytest.approx(_max_s_db(H[0, 0, 0], K, f), abs=0.01)


def _tip_case(source, validate=None, loop="y"):
    """One loop of the other machine (one output, one input) as run_validation takes it,
    and its setup."""
    from rrrvib.validate.options import ValidationSetup

    b, a = sps.butter(2, [30.0, 110.0], btype="bandpass", fs=FS_HZ)
    dt = 1.0 / FS_HZ
    K = ct.ss(30.0 * ct.tf([dt], [1.0, -0.98], dt) * ct.tf(b, a, dt))
    f = _freq_hz()
    H = np.zeros((1, 1, 1, f.size), complex)
    H[0, 0, 0] = np.asarray(tip_plant(MACHINE)(2j * np.pi * f)).reshape(-1)
    frf = {"freq_hz": f, "H": H, "coherence": np.full(H.shape, 0.99), "axes": [loop],
           "q_config_rad": np.zeros((1, 0)), "loop_index": {loop: (0, 0)}, "source": source,
           "units": {loop: "(m/s^2)/N"}}
    design = {"fs_hz": FS_HZ, "axes": [loop], loop: {"K_impl": K, "mode_freq_hz": MODE_HZ}}
    return design, frf, ValidationSetup.from_config({"seed": 1, "validate": validate or {}})


def test_twin_experiments_on_request_need_the_twin_at_the_design_rate():
    from rrrvib.errors import ConfigError
    from rrrvib.validate.core import run_validation

    design, frf, setup = _tip_case("import", {"twin_experiments": True})
    with pytest.raises(ConfigError, match=r"\[controller\] fs_hz = 1000 differs from the "
                                          r"design's fs_hz = 1024"):
        run_validation(design, frf, setup)


def test_twin_data_without_the_experiments_says_so():
    from rrrvib.validate.core import run_validation
    from rrrvib.validate.report import format_table

    design, frf, setup = _tip_case("twin", {"twin_experiments": False})
    s = run_validation(design, frf, setup)["summary"]
    assert s["twin_experiments"] is False and s["checks_run"] == ["frequency_cases"]
    assert set(s["checks_not_run"].values()) == {"no twin experiments: not requested"}
    assert "PSD" not in format_table(s)
    # twin data keep the twin's judged band
    assert s["options"]["judge_band_hz"] == [5.0, 200.0]


def test_source_of_an_older_identification_is_its_excitation_file(tmp_path):
    """An identification without a ``source`` of its own takes the one of the excitation file
    it records as its input."""
    import h5py

    from rrrvib.io.artifact import read_artifact
    from rrrvib.io.ident_file import identification
    from rrrvib.validate.stage import data_source

    for src in ("import", "twin"):
        excite = tmp_path / f"excite_{src}.h5"
        with h5py.File(excite, "w") as fh:
            fh.create_group("excite").attrs["source"] = src
        tree = machine_identification()
        del tree["source"]
        path = write_artifact(tmp_path / f"ident_{src}.h5", "identify", tree,
                              config_text=CONFIG, seed=3, inputs={"excite": excite})
        art = read_artifact(path, "identify", check_provenance=False)
        assert data_source(identification(art), art) == src


@pytest.mark.parametrize("specs", [{}, {"mode_hz": "auto"}])
def test_mode_is_the_designs_unless_the_configuration_sets_a_number(specs):
    """Without a numeric [specs] mode_hz the loop's mode is sought near the design's (56 Hz),
    not near the twin's 28 Hz."""
    from rrrvib.validate.core import run_validation
    from rrrvib.validate.options import ValidationSetup

    design, frf, _ = _tip_case("import")
    setup = ValidationSetup.from_config({"seed": 1, "specs": specs, "validate": {}})
    (case,) = run_validation(design, frf, setup)["summary"]["cases"]
    assert case["mode_hz"] == pytest.approx(MODE_HZ, abs=1.0)
    setup = ValidationSetup.from_config({"seed": 1, "specs": {"mode_hz": 28.0}, "validate": {}})
    (case,) = run_validation(design, frf, setup)["summary"]["cases"]
    assert abs(case["mode_hz"] - MODE_HZ) > 10.0
