"""The corpus cases as ``rrrvib import`` manifests (rrrvib.testing.manifests)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from rrrvib.testing.corpus import make_case
from rrrvib.testing.manifests import write_channels_import, write_robot_import


def test_robot_form_imports_the_case_samples(tmp_path):
    """The import of the robot form holds the case's force and output samples (to the 9
    digits written) on the declared axis, at the case's rate (1024 Hz: no time column to
    round)."""
    from rrrvib.excite.stage import run_import
    from rrrvib.io.artifact import read_artifact
    from rrrvib.io.excite_file import excitation_arrays

    case = make_case(3, excitation="random", fs_hz=1024.0, n_samples=2048, noise_rel=0.01)
    out = run_import(write_robot_import(case, tmp_path, axis="z"), "", 1, tmp_path / "e.h5")
    res = excitation_arrays(read_artifact(out, "excite"))
    assert res["fs_hz"] == 1024.0 and list(res["axes"]) == ["z"]
    f, a = res["force_3_n"][0, 0], res["accel_3_m_s2"][0, 0]
    np.testing.assert_allclose(f[:, 2], case.u[0, :, 0], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(a[:, 2], case.y[0, :, 0], rtol=1e-8, atol=1e-12)
    # the two other channels: cross-talk, a few per cent of the axis' RMS
    rms = np.sqrt(np.mean(a ** 2, axis=0))
    assert 0.01 < rms[0] / rms[2] < 0.04 and 0.01 < rms[1] / rms[2] < 0.04


def test_robot_form_refuses_two_inputs(tmp_path):
    case = make_case(4, excitation="random", n_in=2, n_samples=1024)
    with pytest.raises(ValueError, match="2 inputs"):
        write_robot_import(case, tmp_path)


def test_channels_form_declares_every_channel_loop_and_file(tmp_path):
    case = make_case(5, excitation="multisine", period=1024, n_samples=4096, n_in=2, n_out=3,
                     input_kind="torque", output_kind="velocity")
    spec = tomllib.loads(write_channels_import(case, tmp_path, "asc", time_column=False)
                         .read_text())
    assert spec["fs_hz"] == 1000.0 and spec["period_samples"] == 1024
    assert [(c["name"], c["kind"], c["unit"]) for c in spec["input"]] == \
        [("torque1", "torque", "N*m"), ("torque2", "torque", "N*m")]
    assert [c["kind"] for c in spec["output"]] == ["velocity"] * 3
    assert [(lp["input"], lp["output"]) for lp in spec["loop"]] == \
        [("torque1", "vel1"), ("torque2", "vel2")]
    # Hadamard design: two experiments, two headerless files with their columns named
    assert [r["file"] for r in spec["record"]] == ["case5_exp1.asc", "case5_exp2.asc"]
    assert all(r["columns"] == ["torque1", "torque2", "vel1", "vel2", "vel3"]
               for r in spec["record"])
    assert all((tmp_path / r["file"]).is_file() for r in spec["record"])


def test_channels_form_imports(tmp_path):
    """The import accepts the channels-form manifest of a short case."""
    from rrrvib.excite.stage import run_import
    from rrrvib.io.excite_file import read_excite

    case = make_case(6, excitation="random", n_samples=1024, noise_rel=0.01)
    out = run_import(write_channels_import(case, tmp_path, "asc", time_column=False), "", 1,
                     tmp_path / "e.h5")
    np.testing.assert_allclose(read_excite(out).get("excite")["input"][0], case.u, rtol=1e-8)
