"""HDF5 adapter of the synth stage."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import click
import numpy as np

from .. import __version__
from ..errors import ConfigError, DataFormatError, RrrvibError
from ..io.artifact import Artifact, root_attrs, write_artifact
from ..io.atomic import check_output
from ..io.inputs import read_stage_input
from ..io.byproducts import by_product, check_by_products, prepare_dir
from ..io.ident_file import IdentResult, identification
from ..io.jsonsafe import json_safe
from ..io.provenance import file_sha256, recorded_inputs
from ..io.synth_file import is_verified, synth_tree
from ..specs import Specs
from ..options import AUTO
from .auto import AUTO_KEYS, AUTO_VARIANTS, design_loops
from .options import SynthOptions

STAGE = "synth"


class SynthStageError(RrrvibError):
    """Synthesis failed or its result did not pass verification."""


def read_input(path) -> Artifact:
    """The synth stage's input: an identification result."""
    return read_stage_input(STAGE, path)


def source_of(ident) -> str:
    """``"import"`` for an identification of imported data, else ``"twin"``."""
    return "import" if str(getattr(ident, "source", "twin")) == "import" else "twin"


def design_axes(ident: IdentResult, opts: SynthOptions, specs: Specs) -> dict:
    """Design one compensator per configured loop from an identification, each judged on the
    loop's measured FRF of every configuration (``specs["measured_frf"]``)."""
    from .design import design_compensator

    source = source_of(ident)
    designs = {}
    for axis in design_loops(opts, ident.axes, source):
        m = ident.models[axis]
        measured = measured_frfs(ident, axis)
        band = (float(np.min(ident.freq_hz)), float(np.max(ident.freq_hz))) \
            if ident.freq_hz is not None and np.size(ident.freq_hz) else None
        def design(variant=None):
            # a variant is an optional alternative: one the IPM cannot solve is skipped rather
            # than handed to Clarabel (tens of seconds at these orders)
            o = replace(opts, lmi_engine="ipm") if variant is not None and \
                opts.lmi_engine == "auto" else opts
            return design_compensator(m.G_nom, ident.F_ba, m.W_m, ident.fs_hz, o, specs,
                                      G_set=m.fits, source=source, band_hz=band,
                                      measured=measured, variant=variant)

        try:
            designs[axis] = design()
        except ConfigError:
            raise
        except ValueError as exc:  # SynthesisError and numerical failures
            hint = (f"; set [synth] solver = \"riccati\" (needs slycot: pip install slycot)"
                    if getattr(exc, "kind", "") == "solver" and opts.solver == "lmi" else "")
            raise SynthStageError(f"axis {axis}: {str(exc).splitlines()[0]}{hint}") from None
        if source == "import" and measured and _variants_apply(opts):
            designs[axis] = _first_passing(designs[axis], design)
        if not is_verified(designs[axis].verification):
            raise SynthStageError(f"axis {axis}: controller failed verification")
        check_filter_passes_mode(ident.F_ba, ident.fs_hz, designs[axis].mode_freq_hz, axis)
    return designs


def _variants_apply(opts: SynthOptions) -> bool:
    """The ``"auto"`` variants are tried when the user left the weights they change alone:
    every key of :data:`~rrrvib.synth.auto.AUTO_KEYS` ``"auto"`` and ``wp_s_peak_db`` at its
    default."""
    return (all(getattr(opts, k) == AUTO for k in AUTO_KEYS)
            and opts.wp_s_peak_db == SynthOptions().wp_s_peak_db)


def _first_passing(first, design):
    """``first`` when it passes on every measured FRF (or fails only where the lines are too
    coarse for the Nyquist count), else the first variant of
    :data:`~rrrvib.synth.auto.AUTO_VARIANTS` whose design does (``first`` when none does)."""
    if first.specs["measured_frf"]["ok"] or _lines_too_coarse(first):
        return first
    for variant in AUTO_VARIANTS:
        try:
            d = design(variant)
        except (ConfigError, ValueError):
            continue
        if is_verified(d.verification) and d.specs["measured_frf"]["ok"]:
            return d
    return first


def _lines_too_coarse(design) -> bool:
    """Whether every measured FRF the design fails on fails only because its lines cannot
    count the Nyquist encirclements (no other weights can change that)."""
    failed = [r for r in design.verification.get("measured") or [] if not r["passed"]]
    return bool(failed) and all(not r.get("nyquist_resolved", True) and
                                all(v is not False for k, v in r["checks"].items()
                                    if k != "stable") for r in failed)


#: the band-pass must pass the mode within this of its own peak [dB]
FILTER_MODE_MIN_DB = -3.0


def check_filter_passes_mode(F_ba, fs_hz: float, mode_hz: float, loop: str) -> None:
    """Refuse a band-pass that attenuates the mode to attenuate by more than 3 dB below its
    peak: the compensator would not see the vibration it is designed for."""
    from scipy.signal import freqz

    f = np.concatenate([[mode_hz], np.linspace(0.0, 0.5 * fs_hz, 2049)[1:-1]])
    h = np.abs(freqz(*F_ba, worN=f, fs=fs_hz)[1])
    rel_db = 20 * np.log10(max(h[0], 1e-300) / np.max(h))
    if rel_db < FILTER_MODE_MIN_DB:
        lo, hi = mode_hz * 10.0 / 28.0, mode_hz * 60.0 / 28.0
        raise ConfigError(f"loop {loop}: the identification's band-pass is {rel_db:.0f} dB "
                          f"below its peak at the {mode_hz:.1f} Hz mode; identify again with "
                          f"[identify] bandpass_band_hz around it (e.g. [{lo:.0f}, {hi:.0f}])")


def measured_frfs(ident, loop: str) -> list | None:
    """``(name, freq_hz, P, reliable, model)`` of the loop's measured FRF in every
    configuration; reliable lines have coherence >= :data:`COHERENCE_MIN` (all lines without
    coherence); ``model`` is the configuration's fit (the nominal model when the fits are not
    one per configuration); ``None`` when the identification holds no FRF."""
    from ..analysis.measured import configuration_models

    if ident.freq_hz is None or ident.H is None or not np.size(ident.freq_hz):
        return None
    f = np.asarray(ident.freq_hz, float)
    n_cfg = int(np.shape(ident.H)[0])
    coh = _loop_coherence(ident, loop)
    m = ident.models[loop]
    models = configuration_models(m.fits, n_cfg, m.G_nom)
    out = []
    for c in range(n_cfg):
        P = np.asarray(ident.frf(c, loop), complex)
        rel = np.isfinite(P) & (np.abs(P) > 0)
        if coh is not None:
            rel &= coh[c] >= COHERENCE_MIN
        out.append((f"{loop}: config {c:02d}", f, P, rel, models[c]))
    return out


#: measured lines with a lower coherence are not judged (the [validate] default)
COHERENCE_MIN = 0.8


def _loop_coherence(ident, loop: str):
    """(n_cfg, n_lines) coherence of the loop's FRF, or ``None`` when not stored."""
    coh = getattr(ident, "coherence", None)
    if coh is None:
        return None
    i = list(ident.axes).index(loop)
    if hasattr(ident, "loop_output"):
        i_in, i_out = int(ident.loop_input[i]), int(ident.loop_output[i])
    else:
        from ..axes import AXIS_INDEX

        i_in, i_out = i, AXIS_INDEX[loop]
    return np.asarray(coh, float)[:, i_in, i_out]


def measured_verdict(designs: dict, specs: Specs, accept: bool) -> tuple[bool, list[str]]:
    """Whether every loop passes ``specs`` on every measured FRF, and the lines that say so:
    per loop the worst figures over its FRFs, one line per failed FRF, then the verdict
    (naming each failed check and configuration)."""
    from ..analysis.measured import failed_checks

    lines, failed = [], []
    for axis, d in designs.items():
        rows = d.verification.get("measured") or []
        if not rows:
            continue
        sp = _design_specs(specs, d)
        n_stable = sum(bool(r["stable"]) for r in rows)
        lines.append(f"{axis}: {len(rows)} measured FRF{'s' * (len(rows) > 1)}: "
                     f"{n_stable} stable, PM >= {min(r['pm_deg'] for r in rows):.1f} deg, "
                     f"|S| at the mode <= {max(r['s_at_mode_db'] for r in rows):.1f} dB, "
                     f"max |S| <= {max(r['s_max_db'] for r in rows):.1f} dB"
                     + _filled_note(rows) + _variant_note(d))
        for r in rows:
            if not r["passed"]:
                what = f"{r['name']}: {', '.join(failed_checks(r, sp))}"
                lines.append(f"  FAILED {what}")
                failed.append(what)
    if not failed:
        lines.append("verdict: specs met on every measured FRF" if lines else
                     "verdict: no measured FRF to judge the design on")
        return True, lines
    what = "; ".join(failed)
    if accept:
        lines.append(f"verdict: specs NOT met on the measured FRFs ({what}); accepted by "
                     "[synth] accept_failed_specs = true")
        return True, lines
    lines.append(f"verdict: specs not met on the measured FRFs ({what})")
    return False, lines


def _filled_note(rows) -> str:
    """``, Nyquist with N gaps between lines filled by the fit`` when the count needed the
    model between lines (:func:`rrrvib.analysis.measured.refined_loop`), else ``""``."""
    n = sum(int(r.get("nyquist_filled_gaps", 0)) for r in rows)
    return f", Nyquist with {n} gap{'s' * (n > 1)} between lines filled by the fit" if n else ""


def _variant_note(design) -> str:
    """`` (auto weights: <variant>)`` when an :data:`~rrrvib.synth.auto.AUTO_VARIANTS` design
    was kept, else ``""``."""
    v = design.info.get("design_basis", {}).get("variant", "")
    return f" (auto weights: {v})" if v else ""


def _design_specs(specs: Specs, design) -> Specs:
    """``specs`` at the design's mode (an "auto" mode resolved)."""
    return specs.at_mode(design.mode_freq_hz) if specs.mode_auto else specs


def run_synth(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
              exports: bool = True, plots: bool = True, echo=click.echo) -> Path:
    """Design, verify and write the compensators; export .mat / SOS JSON next to ``output``."""
    opts, specs = SynthOptions.from_config(cfg), Specs.from_config(cfg)
    check_output(output, force, [art.path])
    out = Path(output)
    fig_dir = out.parent / "figures"
    ident = identification(art)
    axes = list(design_loops(opts, ident.axes, source_of(ident)))
    check_by_products(_export_paths(out, axes) * exports + _plot_paths(fig_dir, axes) * plots,
                      force, [art.path])
    if plots:  # a figures path that cannot be a directory fails now, not after the design
        prepare_dir(fig_dir, "figures")
    designs = design_axes(ident, opts, specs)
    ok, lines = measured_verdict(designs, specs, opts.accept_failed_specs)
    echo("\n".join(lines))
    if not ok:  # a failing command writes nothing (docs/errors.md)
        raise SynthStageError(lines[-1].removeprefix("verdict: ") + "; nothing written (set "
                              "[synth] accept_failed_specs = true to keep the design)")
    path = write_artifact(output, STAGE, synth_tree(ident, designs), config_text=config_text,
                          seed=cfg["seed"], inputs={"identify": art}, force=force)
    # the verified design is written and complete; exports and figures are by-products
    if exports:
        with by_product(f"{out.stem}_*.mat / _sos.json"):
            _exports(designs, out, {"synth_file": f"{out.name} sha256 {file_sha256(out)}",
                                    "identify_file": f"{art.path} sha256 {_recorded_sha(out, 'identify')}",
                                    "rrrvib_version": __version__, "config_toml": config_text})
    if plots:
        with by_product(fig_dir):
            _plots(designs, fig_dir)
    return path


def _recorded_sha(path, name: str) -> str:
    """sha256 of input ``name`` as recorded in the artifact ``path`` when it was written."""
    return recorded_inputs(root_attrs(path))[name]["sha256"]


def _exports(designs: dict, out: Path, provenance: dict) -> None:
    from .export import export_mat, export_sos_json

    for axis, d in designs.items():
        prov = dict(provenance, verified=True,
                    verification_json=json.dumps(json_safe(d.verification), sort_keys=True))
        mat, sos = _export_paths(out, [axis])
        export_mat(d, mat, prov)
        export_sos_json(d, sos, prov)


def _export_paths(out: Path, axes) -> list[Path]:
    """The MATLAB and SOS JSON exports of ``axes`` beside the synth output ``out``."""
    return [p for axis in axes for p in (out.with_name(f"{out.stem}_{axis}.mat"),
                                         out.with_name(f"{out.stem}_{axis}_sos.json"))]


def _plot_paths(fig_dir: Path, axes) -> list[Path]:
    """The open-loop and sensitivity figures of ``axes`` in ``fig_dir``."""
    return [p for axis in axes for p in (fig_dir / f"fig10_open_loop_{axis}.png",
                                         fig_dir / f"fig11_sensitivity_{axis}.png")]


def _plots(designs: dict, fig_dir: Path) -> None:
    from .plots import loop_on_grid, plot_open_loop, plot_sensitivity

    for axis, d in designs.items():
        loop = loop_on_grid(d)
        open_loop, sensitivity = _plot_paths(fig_dir, [axis])
        plot_open_loop(d, open_loop, loop=loop)
        plot_sensitivity(d, sensitivity, loop=loop)
