"""HDF5 adapter of the validate stage: run the checks, write validate.h5, summary.json, report."""

from __future__ import annotations

import click

from ..io.artifact import Artifact, root_attrs, write_artifact
from ..io.atomic import check_output
from ..io.inputs import read_stage_input
from ..io.byproducts import by_product, prepare_dir, write_json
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


def run_validate(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
                 report: bool = True, progress=None, echo=click.echo) -> bool:
    """Validate the compensator of ``art``; write ``output``, ``summary.json`` and the report.

    Returns whether every requirement passed (the CLI exits 1 otherwise).
    """
    from .core import run_validation
    from .options import ValidationSetup
    from .report import format_table, write_report

    setup = ValidationSetup.from_config(cfg)
    out = check_output(output, force)
    if report:  # a report path that cannot be a directory fails now, not after the run
        prepare_dir(out.parent / "report", "report")
    frf = read_identification(art).frf_arrays()
    result = run_validation(design(art).validation_design(), frf, setup, progress=progress)
    summary = result["summary"]
    write_artifact(out, STAGE, validate_tree(summary, result["arrays"]), config_text=config_text,
                   seed=cfg["seed"], inputs={"synth": art}, force=force)
    recorded = root_attrs(out)
    synth_sha = recorded_inputs(recorded)["synth"]["sha256"]
    provenance = {"inputs": {"synth": f"{art.path} sha256 {synth_sha}"},
                  "output": f"{out} sha256 {file_sha256(out)}",
                  "config_toml": config_text, "seed": cfg["seed"], "versions": _versions(),
                  "created_utc": recorded["created_utc"]}
    write_json(out.parent / "summary.json", dict(summary, provenance=provenance), indent=2,
               sort_keys=True)
    if report:
        with by_product(out.parent / "report"):  # validate.h5 and summary.json are complete
            write_report(result, out.parent, provenance)
    echo(format_table(summary))
    return bool(summary["passed"])
