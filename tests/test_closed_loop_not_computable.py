"""A closed loop whose modes cannot be computed (dependent eigenvectors): synth's damping check
fails instead of passing or stopping the stage, validate reports no damping."""

from __future__ import annotations

import importlib

import numpy as np
import control as ct
import pytest

import rrrvib.synth.design as design
import rrrvib.validate.closed_loop as vcl

#: the module (the package exports a function of the same name)
clm = importlib.import_module("rrrvib.analysis.closed_loop_modes")


def _defective(*a, **kw):
    raise ValueError("closed_loop_modes: the closed-loop state matrix is (nearly) defective")


def _loop():
    G = ct.tf([1.0, 0.0, 0.0], [1.0, 2 * 0.01 * 200.0, 200.0 ** 2])
    K = ct.ss(ct.tf([-0.1], [1.0], 1e-3))
    return G, K


def test_synth_check_fails_when_the_damping_is_not_computable(monkeypatch):
    G, K = _loop()
    P_d = design.discretize_plant(G, 1e-3)
    assert design._cl_min_zeta(P_d, K, (10.0, 100.0)) > 0.0   # computable: a damping
    monkeypatch.setattr(clm, "closed_loop_modes", _defective)
    assert design._cl_min_zeta(P_d, K, (10.0, 100.0)) == -np.inf
    rec = design._closed_loop_record(P_d, K, [], (10.0, 100.0))
    assert rec["min_zeta"] == -np.inf and rec["nominal"] == []
    assert not bool(rec["min_zeta"] >= 0.08)


def test_validate_reports_no_damping_when_not_computable(monkeypatch):
    G, K = _loop()
    rows = [{"kind": "nominal"}, {"kind": "measured"}]
    vcl.annotate_zeta_cl_min(rows, K, G, [G])
    assert rows[0]["zeta_cl_min"] == pytest.approx(rows[1]["zeta_cl_min"])
    monkeypatch.setattr(clm, "closed_loop_modes", _defective)
    vcl.annotate_zeta_cl_min(rows, K, G, [G])
    assert rows[0]["zeta_cl_min"] is None and rows[1]["zeta_cl_min"] is None
    assert vcl.closed_loop_min_zeta(rows) is None
