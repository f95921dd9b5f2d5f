"""HDF5 adapter of the synth stage."""

from __future__ import annotations

import json
from pathlib import Path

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
from .options import SynthOptions

STAGE = "synth"


class SynthStageError(RrrvibError):
    """Synthesis failed or its result did not pass verification."""


def read_input(path) -> Artifact:
    """The synth stage's input: an identification result."""
    return read_stage_input(STAGE, path)


def design_axes(ident: IdentResult, opts: SynthOptions, specs: Specs) -> dict:
    """Design one compensator per configured axis from an identification."""
    from .design import design_compensator

    axes = opts.axes
    designs = {}
    for axis in axes:
        if axis not in ident.axes:
            raise DataFormatError(f"{ident.path}: [synth] asks for axis {axis}, the "
                                  f"identification has {list(ident.axes)}")
        m = ident.models[axis]
        try:
            designs[axis] = design_compensator(m.G_nom, ident.F_ba, m.W_m, ident.fs_hz, opts,
                                               specs, G_set=m.fits)
        except ConfigError:
            raise
        except ValueError as exc:  # SynthesisError and numerical failures
            raise SynthStageError(f"axis {axis}: {str(exc).splitlines()[0]}") from None
        if not is_verified(designs[axis].verification):
            raise SynthStageError(f"axis {axis}: controller failed verification")
    return designs


def run_synth(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
              exports: bool = True, plots: bool = True) -> Path:
    """Design, verify and write the compensators; export .mat / SOS JSON next to ``output``."""
    opts, specs = SynthOptions.from_config(cfg), Specs.from_config(cfg)
    check_output(output, force, [art.path])
    out = Path(output)
    fig_dir = out.parent / "figures"
    axes = list(opts.axes)
    check_by_products(_export_paths(out, axes) * exports + _plot_paths(fig_dir, axes) * plots,
                      force, [art.path])
    if plots:  # a figures path that cannot be a directory fails now, not after the design
        prepare_dir(fig_dir, "figures")
    ident = identification(art)
    designs = design_axes(ident, opts, specs)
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
