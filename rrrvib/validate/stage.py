"""HDF5 adapter of the validate stage: run the checks, write validate.h5, summary.json, report."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from ..errors import DataFormatError
from ..io import budget
from ..io.artifact import Artifact, read_artifact, root_attrs, write_artifact
from ..io.atomic import check_output
from ..io.excite_file import excite_source
from ..io.ident_file import identification
from ..io.inputs import read_stage_input
from ..io.byproducts import by_product, check_by_products, prepare_dir, write_json
from ..io.provenance import file_sha256, recorded_inputs
from ..io.synth_file import (IDENT_FOR_VALIDATE, design, read_identification_artifact)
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


def _dataset(art: Artifact, key: str):
    """A small dataset (or root attribute) of ``art`` the identification may hold, or None."""
    if key in art.data and not isinstance(art.data[key], dict):
        return art.data[key]
    return art.attrs.get(key)


def data_source(ident, art: Artifact) -> str:
    """Where the identified data come from: ``"twin"`` or ``"import"``.

    The identification's ``source`` (dataset or root attribute), else the ``source`` of the
    excitation file it records as its input, else ``"twin"`` (files written before either).
    """
    src = _dataset(art, "source")   # a file without it reads as the twin's
    if src is None:
        rec = recorded_inputs(art.attrs).get("excite") or {}
        src = excite_source(rec["path"]) if rec.get("path") else None
    if src is None:
        src = getattr(ident, "source", None)
    src = np.asarray(src).reshape(-1)[0] if src is not None else "twin"
    return src.decode() if isinstance(src, bytes) else str(src)


def _ratio(num: str, den: str) -> str:
    """``num/den`` with a compound numerator in parentheses: ``(m/s^2)/N``, ``N/(m/s^2)``."""
    return f"({num})/{den}" if "/" in num else f"{num}/({den})" if "/" in den else f"{num}/{den}"


def _loop_units(ident, art: Artifact) -> tuple[dict, dict]:
    """Loop -> unit of its FRF and loop -> unit of its compensator (input per output), from
    the declared input and output units (``IdentResult.unit`` for the FRF when it has one);
    empty for an identification that declares none (the twin's)."""
    outs = getattr(ident, "output_units", None)
    ins = getattr(ident, "input_units", None)
    if outs is None or ins is None:
        outs, ins = _dataset(art, "output_units"), _dataset(art, "input_units")
    index = _loop_index(ident, art)
    frf, comp = {}, {}
    if outs is not None and ins is not None and index is not None:
        outs, ins = np.atleast_1d(outs), np.atleast_1d(ins)
        for loop, (i, j) in index.items():
            if i < ins.size and j < outs.size:
                frf[loop] = _ratio(str(outs[j]), str(ins[i]))
                comp[loop] = _ratio(str(ins[i]), str(outs[j]))
    unit = getattr(ident, "unit", None)
    if callable(unit):
        frf = {loop: str(unit(loop)) for loop in ident.axes}
    return frf, comp


def _loop_index(ident, art: Artifact):
    """Loop -> (input index, output index) in ``frf/H``, or None (the twin's convention)."""
    li = getattr(ident, "loop_input", None)
    lo = getattr(ident, "loop_output", None)
    if li is None or lo is None:
        li, lo = _dataset(art, "loop_input"), _dataset(art, "loop_output")
    if li is None or lo is None:
        return None
    li, lo = np.atleast_1d(li), np.atleast_1d(lo)
    return {loop: (int(li[k]), int(lo[k])) for k, loop in enumerate(ident.axes)}


def measured_frfs(ident, art: Artifact) -> dict:
    """The measured FRFs of an identification as :func:`rrrvib.validate.core.run_validation`
    takes them, with the data's ``source``, the loops' channels and units."""
    units, compensator_units = _loop_units(ident, art)
    out = dict(ident.frf_arrays(), source=data_source(ident, art), units=units,
               compensator_units=compensator_units)
    index = _loop_index(ident, art)
    if index is not None:
        out["loop_index"] = index
    return out


def read_extra_frfs(paths, synth, units: dict) -> tuple[list, list]:
    """The identifications named by ``--frf``: their measured FRFs (labelled by file name)
    and their artifacts (recorded as inputs).

    Raises
    ------
    DataFormatError
        A file that is not an identification, holds no FRF of a compensated loop, was sampled
        at another rate than the compensator runs, or declares another unit for a loop.
    """
    frfs, arts = [], []
    for path in paths:
        try:
            art = read_artifact(path, "identify", only=IDENT_FOR_VALIDATE,
                                check_provenance=False)
        except DataFormatError as exc:
            raise DataFormatError(f"{exc} (--frf takes an identification, e.g. ident.h5 of a "
                                  "re-measurement)") from None
        ident = identification(art)
        frf = dict(measured_frfs(ident, art), label=Path(path).name)
        missing = [a for a in synth.axes if a not in ident.axes]
        if missing:
            raise DataFormatError(f"{path}: no measured FRF of loop {missing[0]!r} (it holds "
                                  f"{list(ident.axes)}); --frf takes an identification of the "
                                  "compensated loops")
        if abs(ident.fs_hz - synth.fs_hz) > 1e-9 * synth.fs_hz:
            raise DataFormatError(f"{path}: sampled at {ident.fs_hz:g} Hz, the compensator runs "
                                  f"at {synth.fs_hz:g} Hz; measure again at {synth.fs_hz:g} Hz")
        for loop in synth.axes:
            mine, theirs = units.get(loop), frf["units"].get(loop)
            if mine and theirs and mine != theirs:
                raise DataFormatError(f"{path}: loop {loop!r} is in {theirs}, the design's in "
                                      f"{mine}")
        frfs.append(frf)
        arts.append(art)
    return frfs, arts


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


def check_budget(setup, fs_hz: float, cfg: dict, twin: bool = True) -> None:
    """Refuse a validation whose frequency grid or experiments (``twin``: they run) exceed the
    memory budget of ``cfg`` (:mod:`rrrvib.io.budget`), before anything is computed."""
    opts = setup.options
    budget.check_memory(opts.n_freq_points * LOOP_BYTES_PER_POINT, cfg,
                        "[validate] n_freq_points")
    if not twin:
        return
    budget.check_memory((opts.task_duration_s + opts.kd3_excite_duration_s) * fs_hz
                        * SIM_BYTES_PER_SAMPLE, cfg,
                        "[validate] task_duration_s or kd3_excite_duration_s")


def run_validate(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
                 report: bool = True, progress=None, echo=click.echo, frf_files=()) -> bool:
    """Validate the compensator of ``art``; write ``output``, ``summary.json`` and the report.

    The loops are judged on the identification's measured FRFs and on those of every
    identification in ``frf_files`` (``--frf``); the experiments on the twin run for twin data
    (``[validate] twin_experiments``). Returns whether every requirement passed (the CLI exits
    1 otherwise). When one fails, only the table is printed: nothing is written and existing
    files stay as they were.
    """
    from .core import run_validation
    from .options import ValidationSetup
    from .report import format_table, write_report

    setup = ValidationSetup.from_config(cfg)
    synth = design(art)
    ident_art = read_identification_artifact(art)
    ident = identification(ident_art)
    frf = measured_frfs(ident, ident_art)
    twin = setup.twin_experiments(frf["source"])
    check_budget(setup, float(art.get("fs_hz")), cfg, twin)
    extra, extra_arts = read_extra_frfs(frf_files, synth, frf["units"])
    out = check_output(output, force, [art.path, *(a.path for a in extra_arts)])
    side = [out.parent / "summary.json"]
    if report:
        from .report import report_paths

        side += report_paths(out.parent, synth.axes)
    check_by_products(side, force, [art.path])
    if report:  # a report path that cannot be a directory fails now, not after the run
        prepare_dir(out.parent / "report", "report")
    result = run_validation(synth.validation_design(), frf, setup, progress=progress,
                            time_domain=twin, extra_frfs=extra)
    summary = result["summary"]
    if not summary["passed"]:  # a failing command writes nothing (docs/errors.md)
        echo(format_table(summary))
        return False
    inputs = {"synth": art, **{f"frf{k + 1}": a for k, a in enumerate(extra_arts)}}
    write_artifact(out, STAGE, validate_tree(summary, result["arrays"]), config_text=config_text,
                   seed=cfg["seed"], inputs=inputs, force=force)
    recorded = root_attrs(out)
    shas = recorded_inputs(recorded)
    provenance = {"inputs": {name: f"{a.path} sha256 {shas[name]['sha256']}"
                             for name, a in inputs.items()},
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
