"""HDF5 adapter of the validate stage: run the checks, write validate.h5, summary.json, report."""

from __future__ import annotations

import click

from ..io import budget
from ..io.artifact import Artifact, root_attrs, write_artifact
from ..io.atomic import check_output
from ..io.inputs import read_stage_input
from ..io.byproducts import by_product, check_by_products, prepare_dir, write_json
from ..io.provenance import file_sha256, recorded_inputs
from ..io.synth_file import design, read_identification, read_identification_artifact
from ..io.validate_file import STAGE, validate_tree


def read_input(path) -> Artifact:
    """The validate stage's input: a synthesis result (refused without a verification record)."""
    return check_input(read_stage_input(STAGE, path))


def check_input(art: Artifact) -> Artifact:
    """Refuse a synth artifact whose controllers lack a passed verification record, or whose
    identification (the measured FRFs) is missing or changed.

    Every controller must carry ``verified = True`` and a ``verification_json`` record of a
    stable nominal loop, as written by the synth stage after its independent checks.
    """
    design(art)  # refuses a controller without a passed verification record
    read_identification_artifact(art)
    return art


def _versions() -> dict:
    import importlib.metadata as md

    out = {}
    for pkg in ("rrrvib", "numpy", "scipy", "control", "cvxpy", "clarabel", "h5py", "numba"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


#: memory per point of a parametric loop's frequency grid (measured: 1.15 kB with 39 states),
#: doubled for the refinement rounds
LOOP_BYTES_PER_POINT = 2 * 1200
#: memory per sample of a time-domain experiment (signals of the twin, the references and
#: the compensator, two runs kept) [bytes]
SIM_BYTES_PER_SAMPLE = 4096


def check_budget(setup, fs_hz: float, cfg: dict) -> None:
    """Refuse a validation whose frequency grid or experiments exceed the memory budget of
    ``cfg`` (:mod:`rrrvib.io.budget`), before anything is computed."""
    opts = setup.options
    budget.check_memory(opts.n_freq_points * LOOP_BYTES_PER_POINT, cfg,
                        "[validate] n_freq_points")
    budget.check_memory((opts.task_duration_s + opts.kd3_excite_duration_s) * fs_hz
                        * SIM_BYTES_PER_SAMPLE, cfg,
                        "[validate] task_duration_s or kd3_excite_duration_s")


def run_validate(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
                 report: bool = True, progress=None, echo=click.echo) -> bool:
    """Validate the compensator of ``art``; write ``output``, ``summary.json`` and the report.

    Returns whether every requirement passed (the CLI exits 1 otherwise). When one fails,
    only the table is printed: nothing is written and existing files stay as they were.
    """
    from .core import run_validation
    from .options import ValidationSetup
    from .report import format_table, write_report

    setup = ValidationSetup.from_config(cfg)
    check_budget(setup, float(art.get("fs_hz")), cfg)
    out = check_output(output, force, [art.path])
    side = [out.parent / "summary.json"]
    synth = design(art)
    if report:
        from .report import report_paths

        side += report_paths(out.parent, synth.axes)
    check_by_products(side, force, [art.path])
    if report:  # a report path that cannot be a directory fails now, not after the run
        prepare_dir(out.parent / "report", "report")
    ident = read_identification(art)
    result = run_validation(synth.validation_design(), ident.frf_arrays(), setup,
                            progress=progress)
    summary = result["summary"]
    if not summary["passed"]:  # a failing command writes nothing (docs/errors.md)
        echo(format_table(summary))
        return False
    write_artifact(out, STAGE, validate_tree(summary, result["arrays"]), config_text=config_text,
                   seed=cfg["seed"], inputs={"synth": art}, force=force)
    recorded = root_attrs(out)
    synth_sha = recorded_inputs(recorded)["synth"]["sha256"]
    provenance = {"inputs": {"synth": f"{art.path} sha256 {synth_sha}"},
                  "output": f"{out} sha256 {file_sha256(out)}",
                  "config_toml": config_text, "seed": cfg["seed"], "versions": _versions(),
                  "created_utc": recorded["created_utc"]}
    with by_product(out.parent / "summary.json"):  # validate.h5 is complete
        write_json(out.parent / "summary.json", dict(summary, provenance=provenance), indent=2,
                   sort_keys=True)
    if report:
        with by_product(out.parent / "report"):  # validate.h5 and summary.json are complete
            write_report(result, out.parent, provenance, design=synth, ident=ident)
    echo(format_table(summary))
    return bool(summary["passed"])
