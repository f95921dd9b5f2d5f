"""Synth with every default on corpus structures: the design passes on the measured FRF, through
a variant of :data:`rrrvib.synth.auto.AUTO_VARIANTS` where the first ``"auto"`` design fails
(the verdict says which)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rrrvib.analysis.loop import closed_loop_poles
from rrrvib.analysis.lti import discretize_plant
from rrrvib.specs import Specs
from rrrvib.synth.auto import AUTO_VARIANTS, dominant_mode
from rrrvib.synth.design import design_compensator
from rrrvib.synth.options import SynthOptions
from rrrvib.synth.stage import design_axes, measured_frfs, measured_verdict
from rrrvib.testing.corpus import CASES, make_case
from machines import modal_identification, modal_tf

#: corpus cases (their modal structure and sampling rate); the first design of the 6-digit one
#: fails on its FRF (PM below 30 deg)
NAMES = ("siso_random_csv", "siso_random_csv_6digits")
FIRST_FAILS = "siso_random_csv_6digits"
OPTS = SynthOptions()  # the LMI solver, as `rrrvib synth` runs


def corpus_identification(name):
    """The corpus case's structure, its rate and its in-memory identification."""
    case = make_case(**dict(CASES[name][0], n_samples=1024))
    G = modal_tf(case.model)
    mode = dominant_mode(G, (1.0, 0.45 * case.fs_hz))
    return G, case.fs_hz, modal_identification(G, case.fs_hz, mode_hz=mode)


@pytest.fixture(scope="module", params=NAMES)
def corpus_machine(request):
    G, fs, ident = corpus_identification(request.param)
    return request.param, G, fs, ident, design_axes(ident, OPTS, Specs())["tip"]


def test_every_default_passes_on_the_measured_frf(corpus_machine):
    name, G, fs, ident, d = corpus_machine
    row, = d.verification["measured"]
    assert row["passed"] and row["pm_deg"] >= 30.0 and row["s_max_db"] <= 7.0
    assert row["s_at_mode_db"] <= -14.0
    # the Nyquist verdict on the lines against the poles of the sampled true plant's loop
    assert row["stable"] and np.max(np.abs(closed_loop_poles(
        discretize_plant(G, 1.0 / fs), d.K_impl))) < 1.0
    ok, lines = measured_verdict({"tip": d}, Specs(), accept=False)
    assert ok and lines[-1] == "verdict: specs met on every measured FRF"
    variant = d.info["design_basis"]["variant"]
    assert (variant in [v.name for v in AUTO_VARIANTS]) == (name == FIRST_FAILS)
    assert lines[0].endswith(f" (auto weights: {variant})" if variant else " dB")


def test_the_first_design_fails_where_a_variant_is_kept():
    G, fs, ident = corpus_identification(FIRST_FAILS)
    m = ident.models["tip"]
    kw = dict(G_set=m.fits, source="import", band_hz=(1.0, 0.45 * fs),
              measured=measured_frfs(ident, "tip"))
    first = design_compensator(m.G_nom, ident.F_ba, m.W_m, fs, OPTS, Specs(), **kw)
    assert not first.specs["measured_frf"]["ok"]
    row, = first.verification["measured"]
    assert not row["passed"] and row["stable"] and row["pm_deg"] < 30.0
    # weights the user set are left alone: no variant, the failing design is reported
    mine = design_axes(ident, replace(OPTS, wp_s_peak_db=-18.0), Specs())["tip"]
    assert mine.info["design_basis"]["variant"] == ""
