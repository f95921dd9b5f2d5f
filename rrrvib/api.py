"""rrrvib from Python: load a stage file, run a stage with a config dict, draw its figures.

Each ``run_<stage>`` function takes its input as a path or as the result of :func:`load` (or of the
previous stage function), a ``config`` dict shaped like the TOML file (``{"synth": {"axes":
["y"]}}``) merged key by key into the configuration recorded in the input, and an ``output``
path; with ``output=None`` the file is written into a new temporary directory (the stages
write HDF5 files, and the next stage records the file and its hash as its input). Each
returns the typed result :func:`load` gives for the file written. Errors are
:class:`rrrvib.errors.RrrvibError` with the one-line message the CLI prints.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

__all__ = ["load", "run_excite", "run_identify", "run_synth", "run_validate", "run_stage", "plot"]

#: stage -> default file name of its output
_OUTPUT_NAMES = {"excite": "excite.h5", "identify": "ident.h5", "synth": "synth.h5",
                 "validate": "validate.h5"}


def load(path):
    """Load any rrrvib stage file into a typed result with python-control objects.

    The stage is read from the file's root attribute ``stage``.

    Parameters
    ----------
    path : str or pathlib.Path
        An excitation dataset (``rrrvib excite`` / ``import``), an identification, a design
        or a validation file.

    Returns
    -------
    ExciteData or IdentResult or SynthDesign or ValidationResult
        excite: :class:`rrrvib.io.excite_file.ExciteData` (records as arrays);
        identify: :class:`rrrvib.io.ident_file.IdentResult` (``models[axis].G_nom``,
        ``.W_m``, ``.fits`` as ``control.TransferFunction``; measured FRFs as
        ``control.FrequencyResponseData`` by ``.frd(config, axis)``);
        synth: :class:`rrrvib.io.synth_file.SynthDesign` (``controllers[axis].K`` as a
        discrete ``control.StateSpace``, ``.G_nom``, ``.W_m``, ``.gamma``);
        validate: :class:`rrrvib.io.validate_file.ValidationResult` (``summary``, ``arrays``).

    Raises
    ------
    rrrvib.errors.DataFormatError
        Not an rrrvib stage file, or content that does not match its schema.

    Examples
    --------
    >>> import rrrvib
    >>> ex = rrrvib.load("data/excite_golden.h5")
    >>> ex.source, ex.fs_hz, ex.axes, ex.force_3_n.shape
    ('twin', 1000.0, ('y', 'z'), (4, 2, 16000, 3))
    """
    from .io.artifact import file_stage, read_artifact

    stage = file_stage(path)
    if stage == "excite":
        from .io.excite_file import excitation

        return excitation(read_artifact(path, stage))
    if stage == "identify":
        from .io.ident_file import read_ident

        return read_ident(path)
    if stage == "synth":
        from .io.synth_file import read_synth

        return read_synth(path)
    from .io.validate_file import read_validation

    return read_validation(path)


def _path_of(source) -> Path:
    path = getattr(source, "path", source)
    if path is None:
        raise TypeError("expected a stage file's path or a result of rrrvib.load")
    return Path(path)


def _output(stage: str, output) -> Path:
    if output is not None:
        return Path(output)
    return Path(tempfile.mkdtemp(prefix=f"rrrvib-{stage}-")) / _OUTPUT_NAMES[stage]


def _config(base_text: str, config, source: str):
    from .config import load_config, merged_config

    if isinstance(config, (str, Path)):  # a TOML file replaces the recorded configuration
        return load_config(config)
    return merged_config(base_text, config, source)


def _run(stage: str, source, config, output, run):
    """Read the input of ``stage``, merge ``config`` into its recorded configuration and call
    ``run(art, cfg, text, out)``; return :func:`load` of the output."""
    from .io.inputs import read_stage_input

    path = _path_of(source)
    art = read_stage_input(stage, path)
    cfg, text = _config(art.config_text, config, f"{path} (recorded config)")
    out = _output(stage, output)
    run(art, cfg, text, out)
    return load(out)


def run_excite(config=None, output=None, *, force: bool = False, progress=None):
    """Run the force-injection experiments on the digital twin (``rrrvib excite``).

    Parameters
    ----------
    config : dict or str or pathlib.Path, optional
        Tables merged into the built-in defaults (``{"excite": {"duration_s": 16.0}}``), or a
        TOML file. Every configuration and axis is simulated: expect tens of seconds.
    output : str or pathlib.Path, optional
        The excitation dataset to write (default: ``excite.h5`` in a new temporary directory).
    force : bool
        Overwrite an existing ``output``.
    progress : callable, optional
        ``progress(done, total)`` after each simulated record.

    Returns
    -------
    rrrvib.io.excite_file.ExciteData

    Examples
    --------
    >>> import rrrvib
    >>> ex = rrrvib.run_excite(config={"excite": {"axes": ["y"], "duration_s": 2.0,
    ...     "warmup_s": 0.5, "q2_grid_rad": [0.6], "q3_grid_rad": [-1.0]}})  # doctest: +SKIP
    >>> ex.force_3_n.shape  # doctest: +SKIP
    (1, 1, 2000, 3)
    """
    from .excite.stage import run_excite

    cfg, text = _config("", config, "<defaults>")
    out = _output("excite", output)
    run_excite(cfg, text, out, force=force, progress=progress)
    return load(out)


def run_identify(excitation, config=None, output=None, *, force: bool = False,
             figures: bool = False):
    """Identify the flexible dynamics from an excitation dataset (``rrrvib identify``).

    Parameters
    ----------
    excitation : str or pathlib.Path or ExciteData
        The excitation dataset (its path or :func:`load`'s result).
    config : dict or str or pathlib.Path, optional
        Tables merged into the configuration recorded in ``excitation``
        (``{"identify": {...}}``), or a TOML file replacing it.
    output : str or pathlib.Path, optional
        The identification to write (default: ``ident.h5`` in a new temporary directory).
    force : bool
        Overwrite an existing ``output``.
    figures : bool
        Also write the stage's figures into ``figures/`` beside ``output``.

    Returns
    -------
    rrrvib.io.ident_file.IdentResult

    Examples
    --------
    >>> import rrrvib
    >>> ident = rrrvib.run_identify("data/excite_golden.h5")       # doctest: +SKIP
    >>> ident.models["y"].G_nom                                # doctest: +SKIP
    TransferFunction(...)
    """
    from .ident.stage import run_identify

    return _run("identify", excitation, config, output,
                lambda art, cfg, text, out: run_identify(art, cfg, text, out, force=force,
                                                         plots=figures))


def run_synth(identification, config=None, output=None, *, force: bool = False,
          exports: bool = False, figures: bool = False):
    """Synthesize and verify the H-infinity compensator of each axis (``rrrvib synth``).

    Parameters
    ----------
    identification : str or pathlib.Path or IdentResult
        The identification (its path or :func:`run_identify`'s / :func:`load`'s result).
    config : dict or str or pathlib.Path, optional
        Tables merged into the recorded configuration (``{"synth": {"axes": ["y"]}}``), or a
        TOML file replacing it.
    output : str or pathlib.Path, optional
        The design file (default: ``synth.h5`` in a new temporary directory).
    force : bool
        Overwrite an existing ``output``.
    exports, figures : bool
        Also write the ``.mat`` / SOS JSON exports and the figures beside ``output``.

    Returns
    -------
    rrrvib.io.synth_file.SynthDesign

    Examples
    --------
    >>> import rrrvib
    >>> design = rrrvib.run_synth("runs/default/ident.h5")         # doctest: +SKIP
    >>> design.controllers["y"].K.dt                           # doctest: +SKIP
    0.001
    """
    from .synth.stage import run_synth

    return _run("synth", identification, config, output,
                lambda art, cfg, text, out: run_synth(art, cfg, text, out, force=force,
                                                      exports=exports, plots=figures,
                                                      echo=lambda _text: None))


def run_validate(design, config=None, output=None, *, force: bool = False, report: bool = False,
             progress=None, frf=()):
    """Check the compensator on every measured FRF and, for twin data, run the paper's
    experiments on the twin (``rrrvib validate``).

    A validation whose requirements (``[validate] requirements``) are not all met writes
    nothing, as on the command line, and raises; a check listed there is required, the others
    are reported as targets.

    Parameters
    ----------
    design : str or pathlib.Path or SynthDesign
        The design file (its path or :func:`run_synth`'s / :func:`load`'s result); the
        identification it records must be where it was.
    config : dict or str or pathlib.Path, optional
        Tables merged into the recorded configuration (``{"validate": {...}}``), or a TOML
        file replacing it.
    output : str or pathlib.Path, optional
        The validation file (default: ``validate.h5`` in a new temporary directory);
        ``summary.json`` is written beside it.
    force : bool
        Overwrite an existing ``output``.
    report : bool
        Also write the HTML report into ``report/`` beside ``output``.
    progress : callable, optional
        ``progress(done, total)`` during the time-domain experiments.
    frf : sequence of str or pathlib.Path
        Further identifications (re-measurements) whose measured FRFs the compensator is
        judged on too (``--frf``).

    Returns
    -------
    rrrvib.io.validate_file.ValidationResult

    Raises
    ------
    rrrvib.errors.RrrvibError
        A requirement is not met (the message is the verdict in words).

    Examples
    --------
    >>> import rrrvib
    >>> res = rrrvib.run_validate("runs/default/synth.h5")         # doctest: +SKIP
    >>> res.summary["passed"]                                  # doctest: +SKIP
    True
    """
    from .validate.stage import check_input, run_validate

    def run(art, cfg, text, out):
        check_input(art)
        table: list[str] = []
        if not run_validate(art, cfg, text, out, force=force, report=report,
                            progress=progress, echo=table.append,
                            frf_files=[str(p) for p in frf]):
            from .errors import RrrvibError

            raise RrrvibError(f"{art.path}: requirements not met: "
                              f"{table[-1].splitlines()[-1] if table else 'FAILED'}")

    return _run("validate", design, config, output, run)


_STAGES = {"excite": run_excite, "identify": run_identify, "synth": run_synth,
           "validate": run_validate}


def run_stage(stage: str, source=None, config=None, output=None, **options):
    """Run the stage named ``stage`` (``"excite"``, ``"identify"``, ``"synth"``,
    ``"validate"``) on ``source`` (none for excite); see the stage's function for
    ``options``.

    Examples
    --------
    >>> import rrrvib
    >>> rrrvib.run_stage("import", "x.h5")
    Traceback (most recent call last):
    ...
    ValueError: unknown stage 'import'; expected one of excite, identify, synth, validate
    """
    if stage not in _STAGES:
        raise ValueError(f"unknown stage {stage!r}; expected one of {', '.join(_STAGES)}")
    if stage == "excite":
        return run_excite(config, output, **options)
    return _STAGES[stage](source, config, output, **options)


def plot(result, out_dir) -> list[Path]:
    """Write the report's figures of a loaded result as PNG files into ``out_dir``.

    Parameters
    ----------
    result : IdentResult or SynthDesign or ValidationResult or str or pathlib.Path
        A result of :func:`load` (or a stage function), or a stage file's path.
    out_dir : str or pathlib.Path
        Directory for the PNG files (created if needed).

    Returns
    -------
    list of pathlib.Path
        identify: ``fig08_filter.png``, ``fig09_frf_<axis>.png``, ``coherence_<axis>.png``;
        synth: ``fig10_open_loop_<axis>.png``, ``fig11_sensitivity_<axis>.png``;
        validate: the report's figures (``fig03...`` to ``fig16...``).

    Examples
    --------
    >>> import rrrvib
    >>> rrrvib.plot(rrrvib.load("data/excite_golden.h5"), "figs")
    Traceback (most recent call last):
    ...
    TypeError: no figures for ExciteData; expected an identification, a design or a validation
    """
    from .figures import write_figures

    if isinstance(result, (str, Path)):
        result = load(result)
    return write_figures(result, Path(out_dir))
