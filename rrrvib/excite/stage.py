"""HDF5 adapter of the excite stage: run the experiments and write the excitation dataset."""

from __future__ import annotations

from ..errors import ConfigError
from ..io.artifact import write_artifact
from ..io.atomic import check_output
from ..io.excite_file import STAGE, excite_tree


def excite_setup(cfg: dict):
    """``(TwinParams, ExciteOptions)`` of a parsed configuration, refused before any simulation.

    Raises :class:`ConfigError` for invalid values (naming the key) and for records shorter
    than the importer's minimum.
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

    from .importer import import_manifest
    from ..config import parse_config

    parse_config(config_text, "--config")
    check_output(output, force)
    result = import_manifest(manifest)
    inputs = {"manifest": Path(manifest)}
    return write_artifact(output, STAGE, excite_tree(result, "import"), config_text=config_text,
                          seed=seed, inputs=inputs, force=force)
