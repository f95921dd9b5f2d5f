"""run_validation end to end on the twin (tiny experiments), the summary, and the report."""

import json

import numpy as np
import control as ct
import pytest
from scipy import signal

from rrrvib.validate import format_table, run_validation, write_report
from rrrvib.analysis import freqresp_points
from rrrvib.validate.options import ValidateOptions, ValidationSetup

FS = 1000.0
DT = 1.0 / FS

TINY = {"task_duration_s": 1.5, "task_hold_s": 0.2, "task_move_s": 0.5, "letters_text": "l",
        "letters_lead_s": 0.2, "letters_tail_s": 0.2, "kd3_excite_duration_s": 4.0,
        "n_freq_points": 1000, "psd_nperseg": 512}


def _plant():
    w1, w2 = 2 * np.pi * 28.0, 2 * np.pi * 180.0
    m = (ct.tf([0.2, 0, 0], [1, 2 * 0.02 * w1, w1 ** 2])
         + ct.tf([0.05, 0, 0], [1, 2 * 0.02 * w2, w2 ** 2]))
    return ct.ss(m * ct.tf([1, 0], [1, 2 * np.pi * 3.0]))


def _design(c):
    b, a = signal.butter(2, [15.0, 60.0], btype="bandpass", fs=FS)
    K = ct.ss(c * ct.tf([DT], [1.0, -0.98], DT) * ct.tf(b, a, DT))
    return {"fs_hz": FS, "axes": ["y"], "y": {"K_impl": K, "G_nom": _plant(), "F_ba": (b, a)}}


def _frf():
    f = np.linspace(0.0, 500.0, 2049)
    Pd = ct.c2d(_plant(), DT, "zoh")
    H = np.zeros((2, 1, 3, f.size), complex)
    H[0, 0, 1] = freqresp_points(Pd, f)
    H[1, 0, 1] = 1.05 * freqresp_points(Pd, f)
    coh = np.zeros(H.shape)
    coh[:, 0, 1] = 0.99
    return {"freq_hz": f, "H": H, "coherence": coh, "axes": ["y"],
            "q_config_rad": np.array([[0.0, 0.6, -1.2], [0.3, 0.7, -1.0]])}


@pytest.fixture(scope="module")
def destabilising():
    calls = []
    res = run_validation(_design(600.0), _frf(),
                         ValidationSetup.from_config({"seed": 3, "validate": dict(TINY)}),
                         progress=lambda d, t: calls.append((d, t)))
    return res, calls


def test_destabilising_compensator_is_reported_failing(destabilising):
    res, calls = destabilising
    s = res["summary"]
    assert s["passed"] is False
    by_kind = {c["kind"]: c for c in s["cases"]}
    assert by_kind["nominal"]["stable"] is False and by_kind["nominal"]["passed"] is False
    assert by_kind["nominal"]["stable_by_poles"] is False
    measured = [c for c in s["cases"] if c["kind"] == "measured"]
    assert len(measured) == 2 and not any(c["stable"] for c in measured)
    assert s["checks"]["frequency_cases"] is False
    assert calls and calls[-1][0] == calls[-1][1]


def test_summary_is_json_and_complete(destabilising):
    s = destabilising[0]["summary"]
    text = json.dumps(s, allow_nan=False)
    assert json.loads(text)["passed"] is False
    for key in ("psd_peak_reduction_db", "psd_peak_reduction_db_kd3",
                "letters_rms_error_before_m", "letters_rms_error_after_m",
                "torque_limit_violations", "letters_same_window_ratio_band",
                "letters_same_window_ratio_10_100", "letters_before_after_ratio",
                "ringdown_s_off", "ringdown_s_on", "closed_loop_min_zeta"):
        assert key in s
    assert len(s["kd3_peak_gain_db"]) == 2          # one per measured configuration
    for c in s["cases"]:
        for key in ("name", "stable", "pm_deg", "gm_db", "s_at_mode_db", "s_max_db",
                    "s_max_hz", "passed", "zeta_cl_min"):
            assert key in c
    assert s["letters_before_after_ratio"] == s["letters_rms_error_ratio"]
    assert s["closed_loop_min_zeta"] == min(c["zeta_cl_min"] for c in s["cases"]
                                            if c["zeta_cl_min"] is not None)
    assert [c["kind"] for c in s["cases"]] == ["nominal", "measured", "measured", "kd3"]
    a = destabilising[0]["arrays"]
    assert a["task"]["on"]["accel_3_m_s2"].shape == a["task"]["off"]["accel_3_m_s2"].shape
    assert a["letters"]["p_ref_0_m"].shape[1] == 3


def test_a_stabilising_loop_passes_its_stability_rows():
    from rrrvib.analysis import judge_loop, loop_points
    from rrrvib.specs import Specs

    fr = _frf()
    K = _design(-20.0)["y"]["K_impl"]
    L = loop_points(fr["H"][0, 0, 1], fr["freq_hz"], K)
    row = judge_loop("m", fr["freq_hz"], L, Specs(),
                     reliable=np.ones(fr["freq_hz"].size, bool))
    assert row["stable"] is True


def test_report_writes_its_files(destabilising, tmp_path):
    res = destabilising[0]
    index = write_report(res, tmp_path, {"inputs": {"synth.h5": "0" * 64},
                                         "config_toml": "seed = 3\n[validate]\n"})
    assert index == tmp_path / "report" / "index.html"
    text = index.read_text()
    pngs = sorted(p.name for p in (tmp_path / "report").glob("*.png"))
    assert "fig03_reference_joints.png" in pngs and "fig16_letters_errors.png" in pngs
    assert len(pngs) >= 14
    for name in pngs:
        assert f"src='{name}'" in text
    assert "http" not in text.lower().replace("http-equiv", "")
    assert "FAILED" in text and "seed = 3" in text
    table = format_table(res["summary"])
    assert "y: nominal" in table and "FAILED" in table


def test_requirements_decide_the_verdict_and_unknown_ones_are_refused():
    from rrrvib.errors import ConfigError
    from rrrvib.validate.report import verdict_line

    assert "letters_error_ratio" not in ValidateOptions().requirements
    with pytest.raises(ConfigError, match=r"\[validate\] requirements must be a list of "
                                          r"distinct entries of 'frequency_cases'"):
        ValidateOptions.from_table({"requirements": ["frequency_cases", "letters"]})
    summary = {"passed": True, "requirements": ["frequency_cases"], "failed_requirements": [],
               "missed_targets": ["letters_error_ratio"],
               "checks": {"frequency_cases": True, "letters_error_ratio": False},
               "letters_same_window_ratio_10_100": 1.146,
               "options": {"letters_error_ratio_min": 2.0, "letters_error_band_hz": [10.0, 100.0]}}
    assert verdict_line(summary) == ("PASSED: letters error never on / switched on, same window, "
                                     "10-100 Hz 1.15 < 2 (target, not required)")
    summary = {"passed": False, "requirements": ["frequency_cases"],
               "failed_requirements": ["frequency_cases"], "missed_targets": [],
               "checks": {"frequency_cases": False},
               "options": {"pm_min_deg": 30.0},
               "cases": [{"name": "y: nominal", "passed": True},
                         {"name": "y: config 3", "passed": False, "pm_deg": 27.46,
                          "checks": {"pm_deg": False, "s_max_db": True}}]}
    assert verdict_line(summary) == ("FAILED: 1 of 2 frequency-domain cases fail: y: config 3 "
                                     "(PM 27.5 deg < 30 deg) (required)")
