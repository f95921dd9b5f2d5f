"""Synth with every default on corpus structures: the design passes on the measured FRF (with the
notch-shaped W_u of imported data), and a variant of :data:`rrrvib.synth.auto.AUTO_VARIANTS`
is tried only where the first ``"auto"`` design fails on the data for a reason weights can
change (the verdict says which was kept)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rrrvib.analysis.loop import closed_loop_poles
from rrrvib.analysis.lti import discretize_plant
from rrrvib.analysis.modes import neighbour_distance
from rrrvib.specs import Specs
from rrrvib.synth.auto import AUTO_VARIANTS, dominant_mode
from rrrvib.synth.design import design_compensator
from rrrvib.synth.options import SynthOptions
from rrrvib.synth.stage import design_axes, measured_frfs, measured_verdict
from rrrvib.testing.corpus import CASES, make_case
from machines import modal_identification, modal_tf

#: corpus cases (their modal structure and sampling rate): 4 modes at 1 kHz, 6 modes at 1024 Hz
#: two of them 8 % apart, 5 modes at 1 kHz with the dominant one 1.37 times below the next
NAMES = ("siso_random_csv", "siso_random_csv_6digits", "siso_multisine_mat5_matrix")
OPTS = SynthOptions()  # the LMI solver, as `rrrvib synth` runs


def corpus_identification(name):
    """The corpus case's structure, its rate and its in-memory identification."""
    kw = CASES[name][0]
    case = make_case(**dict(kw, n_samples=kw.get("period") or 1024))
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
    assert variant in ["", *[v.name for v in AUTO_VARIANTS]]
    filled = sum(r["nyquist_filled_gaps"] for r in d.verification["measured"])
    tail = (f", Nyquist with {filled} gap{'s' * (filled > 1)} between lines filled by the fit"
            if filled else "") + (f" (auto weights: {variant})" if variant else "")
    assert lines[0].endswith(" dB" + tail)
    # imported data: W_u is the notch, narrower than the gap to the nearest other mode
    assert d.info["weights_resolved"]["wu_shape"] == "notch"
    gap = neighbour_distance(ident.models["tip"].G_nom, d.mode_freq_hz)
    assert d.info["weights_resolved"]["wu_notch_rel"] == pytest.approx(
        float(np.clip(gap / 3.0, 0.005, 0.3)))


class _Design:
    """What :func:`rrrvib.synth.stage._first_passing` reads of a design."""

    def __init__(self, name, rows):
        self.name = name
        self.verification = {"measured": rows, "ok": True, "stable": True}
        self.specs = {"measured_frf": {"ok": all(r["passed"] for r in rows)}}


def _row(passed, resolved=True, pm_ok=True):
    return {"passed": passed, "nyquist_resolved": resolved,
            "checks": {"stable": passed if resolved else False, "pm_deg": pm_ok}}


def test_variants_are_tried_in_order_until_one_passes(monkeypatch):
    import rrrvib.synth.stage as stage

    monkeypatch.setattr(stage, "is_verified", lambda v: True)
    tried = []

    def design(variant=None):
        tried.append(variant.name)
        return _Design(variant.name, [_row(variant is AUTO_VARIANTS[-1])])

    first = _Design("first", [_row(False, pm_ok=False)])
    kept = stage._first_passing(first, design)
    assert tried == [v.name for v in AUTO_VARIANTS] and kept.name == AUTO_VARIANTS[-1].name
    # none passes: the first design is reported
    tried.clear()
    assert stage._first_passing(first, lambda variant=None: (
        tried.append(variant.name), _Design("v", [_row(False, pm_ok=False)]))[1]) is first
    assert len(tried) == len(AUTO_VARIANTS)


def test_no_variant_when_only_the_lines_are_too_coarse():
    import rrrvib.synth.stage as stage

    def design(variant=None):
        raise AssertionError("no variant may be tried")

    coarse = _Design("first", [_row(False, resolved=False), _row(True)])
    assert stage._first_passing(coarse, design) is coarse
    # too coarse and a failed margin: weights may help, so the variants run
    both = _Design("first", [_row(False, resolved=False, pm_ok=False)])
    with pytest.raises(AssertionError, match="no variant"):
        stage._first_passing(both, design)


def test_weights_the_user_set_get_no_variant():
    G, fs, ident = corpus_identification("siso_random_csv")
    mine = design_axes(ident, replace(OPTS, wp_s_peak_db=-18.0), Specs())["tip"]
    assert mine.info["design_basis"]["variant"] == ""
    assert mine.info["weights_resolved"]["wu_shape"] == "notch"


def test_variants_are_solved_by_the_ipm_alone(monkeypatch):
    import rrrvib.synth.design as design_mod

    G, fs, ident = corpus_identification("siso_random_csv")
    mode = dominant_mode(G, (1.0, 0.45 * fs))
    engines = []

    def fake(*args, variant=None, **kw):
        engines.append((variant.name if variant else "", args[4].lmi_engine))
        d = _Design("v", [_row(variant is AUTO_VARIANTS[-1], pm_ok=False)])
        d.mode_freq_hz = mode
        return d

    import rrrvib.synth.stage as stage

    monkeypatch.setattr(design_mod, "design_compensator", fake)
    monkeypatch.setattr(stage, "is_verified", lambda v: True)
    kept = design_axes(ident, OPTS, Specs())["tip"]
    assert engines == [("", "auto")] + [(v.name, "ipm") for v in AUTO_VARIANTS]
    assert kept.specs["measured_frf"]["ok"]
