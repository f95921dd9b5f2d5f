"""HDF5 adapter of the excite stage: run the experiments and write the excitation dataset."""

from __future__ import annotations

from ..errors import ConfigError
from ..io.artifact import write_artifact
from ..io.atomic import check_output
from ..io.excite_file import STAGE, excite_tree


def check_excite_config(cfg: dict) -> None:
    """Refuse an ``[excite]`` / twin configuration before any simulation runs.

    Raises :class:`ConfigError` for invalid values (also ones of the wrong type, e.g. a string
    where an angle is expected) and for records shorter than the importer's minimum.
    """
    from ..robot.params import TwinParams
    from .core import excite_options
    from .importer import MIN_SAMPLES

    try:
        opt = excite_options(cfg)
        fs = float(TwinParams.from_config(cfg).controller.fs_hz)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"[excite]: invalid value: {str(exc).splitlines()[0]}") from None
    n = int(round(opt["duration_s"] * fs))
    if n < MIN_SAMPLES:
        raise ConfigError(f"[excite] duration_s = {opt['duration_s']:g} s gives records of {n} "
                          f"samples at {fs:g} Hz, too short (need >= {MIN_SAMPLES})")


def run_excite(cfg: dict, config_text: str, output, *, force: bool = False, progress=None):
    """Run every excitation experiment of ``cfg`` on the twin and write ``output``."""
    check_excite_config(cfg)
    check_output(output, force)  # fail before minutes of simulation, not after
    from .core import run_excitation

    result = run_excitation(cfg, progress=progress)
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
