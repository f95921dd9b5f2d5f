"""HDF5 adapter of the excite stage: run the experiments and write the excitation dataset."""

from __future__ import annotations

from ..errors import ConfigError
from ..io import budget
from ..io.artifact import write_artifact
from ..io.atomic import check_output
from ..io.excite_file import STAGE, excite_tree


#: memory of one sample of one record while it is simulated and stored: 3 force, 3
#: acceleration, 3 encoder, 3 + 3 estimated rates, twice (result and the file being written)
EXCITE_BYTES_PER_SAMPLE = 15 * 8 * 2


def excite_setup(cfg: dict):
    """``(TwinParams, ExciteOptions)`` of a parsed configuration, refused before any simulation.

    Raises :class:`ConfigError` for invalid values (naming the key), for records shorter than
    the importer's minimum and for records that would not fit the memory budget
    (:mod:`rrrvib.io.budget`).
    """
    from ..robot.params import TwinParams
    from .importer import MIN_SAMPLES
    from .options import ExciteOptions

    params = TwinParams.from_config(cfg)
    opts = ExciteOptions.from_config(cfg)
    fs = params.controller.fs_hz
    n = int(round(opts.duration_s * fs))
    if n < MIN_SAMPLES:
        raise ConfigError(f"[excite] duration_s = {opts.duration_s:g} s gives records of {n} "
                          f"samples at {fs:g} Hz, too short (need >= {MIN_SAMPLES})")
    n_records = len(opts.q2_grid_rad) * len(opts.q3_grid_rad) * len(opts.axes)
    budget.check_memory(n_records * (opts.duration_s + opts.warmup_s) * fs
                        * EXCITE_BYTES_PER_SAMPLE, cfg,
                        "[excite] duration_s, warmup_s or the configuration grid")
    return params, opts


def run_excite(cfg: dict, config_text: str, output, *, force: bool = False, progress=None):
    """Run every excitation experiment of ``cfg`` on the twin and write ``output``."""
    params, opts = excite_setup(cfg)
    check_output(output, force)  # fail before minutes of simulation, not after
    from .core import run_excitation

    result = run_excitation(params, opts, cfg["seed"], progress=progress)
    return write_artifact(output, STAGE, excite_tree(result, "twin"), config_text=config_text,
                          seed=cfg["seed"], force=force)


def run_import(manifest, config_text: str, seed: int, output, *, force: bool = False):
    """Convert a manifest of recorded time series into an excitation dataset at ``output``."""
    from pathlib import Path

    from ..config import parse_config
    from ..io.excite_file import excite_channels_tree
    from .importer import import_manifest

    cfg = parse_config(config_text, "--config")
    check_output(output, force, [manifest])
    result = import_manifest(manifest, limit_bytes=budget.memory_limit_gb(cfg) * budget.GB)
    inputs = {"manifest": Path(manifest)}
    inputs.update({f"record_{i}": p for i, p in enumerate(result.pop("files"), start=1)})
    tree = excite_channels_tree if result.pop("layout") == "channels" else excite_tree
    return write_artifact(output, STAGE, tree(result, "import"), config_text=config_text,
                          seed=seed, inputs=inputs, force=force)
