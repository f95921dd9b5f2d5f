"""Command-line interface: parse options, call a stage, report. No numerics here."""

from __future__ import annotations

import os
import sys


def _program() -> bool:
    """Whether this process is the ``rrrvib`` program (not a caller importing the CLI)."""
    return __name__ == "__main__" or os.path.basename(sys.argv[0]) == "rrrvib"


def _interrupted_line() -> str:
    command = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else ""
    return f"rrrvib{' ' + command if command else ''}: error: interrupted; no output written"


# First act of the program, before any other import: Ctrl-C or SIGTERM from here on ends it
# with status 1 and one line (rrrvib.io.interrupt imports only os, signal, sys, threading).
if _program():
    try:
        from .io import interrupt as _interrupt
    except KeyboardInterrupt:  # Python's own handler, before the signals could be blocked
        os.write(2, (_interrupted_line() + "\n").encode())
        os._exit(1)
    _interrupt.install_first(_interrupted_line)

import contextlib  # noqa: E402
import functools  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

# The numerical libraries run single-threaded: rrrvib's matrices are small, and one BLAS thread
# makes every result bitwise independent of the machine's core count (SVD, eig and LU of a
# multi-threaded BLAS reduce in a thread-dependent order). Set before numpy is imported.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import click  # noqa: E402

from . import __version__  # noqa: E402
from .errors import ConfigError, RrrvibError  # noqa: E402

DEFAULT_CONFIG = "configs/default.toml"

#: Parameters naming a command's input file, in the order they are preferred as its subject.
_INPUTS = ("excite_file", "ident_file", "synth_file", "manifest")
_FILE_SUFFIXES = (".h5", ".hdf5", ".toml", ".csv", ".mat", ".npy", ".npz", ".json")


class MissingInput(click.UsageError):
    """A usage error (exit 2) shown as the one line ``rrrvib <command>: error: <file>: ...``."""

    def show(self, file=None) -> None:
        command = self.ctx.info_name if self.ctx is not None else ""
        click.echo(f"rrrvib {command}: error: {self.message}", err=True)


class InputFile(click.Path):
    """An input file that must exist: a missing one is a usage error (exit 2), one line naming
    it; what it holds is checked by the stage (exit 1)."""

    def __init__(self, what: str = "file"):
        super().__init__(dir_okay=False)
        self.what = what

    def convert(self, value, param, ctx):
        value = super().convert(value, param, ctx)
        if not os.path.exists(value):
            raise MissingInput(f"{value}: {self.what} not found", ctx)
        return value


def _fail(stage: str, message: str) -> None:
    from .io.background import settle
    from .io.byproducts import remove_created_dirs

    remove_created_dirs()  # a failed command leaves no empty figures/ or report/ behind
    click.echo(f"rrrvib {stage}: error: {message}", err=True)
    settle()  # a read still running holds h5py's lock, which h5py's exit handler needs
    sys.exit(1)


def _names_a_file(message: str, kwargs: dict) -> bool:
    given = [str(v) for k, v in kwargs.items()
             if k in _INPUTS + ("config_path", "output", "run_dir") and v]
    if any(g in message for g in given):
        return True
    head = message.split(": ", 1)[0]
    return head.lower().endswith(_FILE_SUFFIXES) or ("/" in head and os.path.exists(head))


def _message(exc: RrrvibError, kwargs: dict) -> str:
    """The one line shown for ``exc``: its first line, prefixed with the file it is about when
    the message does not name one (e.g. ``configuration 2 axis y: no excitation``)."""
    text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
    if _names_a_file(text, kwargs) or text.startswith("-o "):
        return text
    inputs = [kwargs[k] for k in _INPUTS if kwargs.get(k)]
    if isinstance(exc, ConfigError) and kwargs.get("config_path"):
        subject = kwargs["config_path"]
    elif inputs:
        subject = inputs[0]
    else:
        subject = kwargs.get("config_path")
    return f"{subject}: {text}" if subject else text


@contextlib.contextmanager
def _interrupt_guard(stage: str):
    """SIGINT and SIGTERM while a stage runs: temporaries and created empty directories removed,
    one line, exit 1 at once, whatever thread is running (:mod:`rrrvib.io.interrupt`)."""
    from .io import atomic, byproducts, interrupt

    atomic.reset_interrupt()
    byproducts.created_dirs.clear()
    byproducts.forget_checks()

    def message() -> str:
        done = ", ".join(str(p) for p in atomic.committed)
        return f"rrrvib {stage}: error: " + (f"interrupted after writing {done}" if done
                                             else "interrupted; no output written")

    with interrupt.interrupts_end_process(message):
        yield


def _check_outputs(kwargs: dict) -> None:
    """The main output of a command: not empty, not a device, FIFO or directory, and not one of
    the command's inputs (even with --force), before the stage starts."""
    from .io.atomic import check_output

    if "output" in kwargs:
        inputs = [kwargs[k] for k in _INPUTS + ("config_path",) if kwargs.get(k)]
        check_output(kwargs["output"], kwargs.get("force", False), inputs)


def stage_command(stage: str):
    """Wrap a stage body: one-line errors (tracebacks only with --debug), exit 1 on failure.

    Python warnings raised by the stage are shown one line each after a success and dropped
    after a failure, so that a failure is exactly one line on stderr.
    """

    def decorate(fn):
        @functools.wraps(fn)
        def wrapper(*args, quiet: bool = False, verbose: bool = False, **kwargs):
            with _stage_summary(kwargs.get("output"), quiet, verbose):
                return run_body(*args, **kwargs)

        @functools.wraps(fn)
        def run_body(*args, debug: bool = False, **kwargs):
            if debug:
                return fn(*args, **kwargs)
            try:
                with warnings.catch_warnings(record=True) as caught, _interrupt_guard(stage):
                    _check_outputs(kwargs)
                    result = fn(*args, **kwargs)
                shown = set()
                for w in caught:
                    text = str(w.message).splitlines()[0] if str(w.message) else w.category.__name__
                    if text not in shown and not _QUIET:
                        shown.add(text)
                        click.echo(f"rrrvib {stage}: warning: {text}", err=True)
                return result
            except RrrvibError as exc:
                _fail(stage, _message(exc, kwargs))
            except KeyboardInterrupt:
                from .io import atomic

                done = ", ".join(str(p) for p in atomic.committed)
                _fail(stage, f"interrupted after writing {done}" if done
                      else "interrupted; no output written")
            except MemoryError:
                _fail(stage, "out of memory")
            except Exception as exc:  # noqa: BLE001 - the CLI must not print tracebacks
                text = str(exc).splitlines()[0] if str(exc) else ""
                _fail(stage, f"internal error: {type(exc).__name__}: {text} (rerun with --debug)")

        return wrapper

    return decorate


_QUIET = False  # -q: nothing but errors (no summary, warnings or progress bars)
_VERBOSE = False  # -v: the summaries add the outputs' provenance


@contextlib.contextmanager
def _stage_summary(output, quiet: bool, verbose: bool):
    """Print what the stage found when it ends (:func:`rrrvib.contents.stage_summary_lines`):
    the headline numbers of ``output``, the files written, the elapsed time; ``quiet`` drops
    everything but errors."""
    import time

    global _QUIET, _VERBOSE
    from .io import atomic

    _QUIET, _VERBOSE, start = quiet, verbose, time.perf_counter()
    with open(os.devnull, "w") as devnull, \
            contextlib.redirect_stdout(devnull) if quiet else contextlib.nullcontext():
        yield
    if output:
        _echo_summary(output, atomic.committed, time.perf_counter() - start)


def _echo_summary(output, files, elapsed_s: float) -> None:
    """Print the summary of the stage that wrote ``output`` (unless -q)."""
    if _QUIET or not Path(output).is_file():
        return
    from .contents import stage_summary_lines

    try:
        lines = stage_summary_lines(output, files, elapsed_s, verbose=_VERBOSE)
    except RrrvibError as exc:
        lines = [f"wrote {output} (no summary: {exc})"]
    click.echo("\n".join(lines))


def verbosity_options(fn):
    fn = click.option("-v", "--verbose", is_flag=True,
                      help="Also print the provenance of the output.")(fn)
    return click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors.")(fn)


def common_options(fn):
    fn = verbosity_options(fn)
    fn = click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")(fn)
    fn = click.option("--force", is_flag=True, help="Overwrite an existing output file.")(fn)
    fn = click.option("--seed", type=int, default=None,
                      help="Random seed.  [default: the configuration's seed]")(fn)
    fn = click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
                      help="Output HDF5 file (written atomically).")(fn)
    return fn


def _progress(label: str):
    """A progress callback ``(done, total)`` drawing a bar on stderr when it is a terminal, with
    the time left as measured (:class:`rrrvib.progress.RemainingTime`): none until enough work
    is done to measure it."""
    from .progress import RemainingTime, format_remaining

    state: dict = {}

    def update(done: int, total: int) -> None:
        if _QUIET or not sys.stderr.isatty():
            return
        if "bar" not in state:
            state["eta"] = RemainingTime()
            state["bar"] = click.progressbar(length=total, label=label, file=sys.stderr,
                                             show_eta=False, item_show_func=lambda text: text)
            state["bar"].__enter__()
            state["n"] = 0
        text = format_remaining(state["eta"].update(done, total))
        state["bar"].update(done - state["n"], current_item=text)
        state["n"] = done
        if done >= total:
            state.pop("bar").__exit__(None, None, None)

    return update


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rrrvib")
def main():
    """Identify the flexible dynamics of a direct-drive RRR robot from accelerometer data and
    synthesize a robust H-infinity compensator that attenuates the vibrations at its tip.

    \b
    Stages (each reads and writes HDF5):
      excite    run the force-injection experiments on the digital twin (eq. 10)
      import    turn time series recorded on a real machine into an excitation dataset
      identify  yulewalk filter, FRFs per axis and configuration, fitted models, uncertainty
      synth     H-infinity compensator by LMI synthesis (interior-point SDP), verified
      validate  closed-loop checks on the measured FRFs (and, for twin data, on the twin)
      run       all stages in a run directory (what `make pipeline` does)
      export    the compensator as C99 for a real-time target, the data as CSV

    Exit status: 0 success, 1 failure, 2 usage error (also a missing input file).

    \b
    Example (the whole pipeline of the default configuration into runs/default/):
      rrrvib run
    """


_default_config_option = click.option(
    "-c", "--config", "config_path", default=DEFAULT_CONFIG, show_default=True,
    type=InputFile("configuration file"), help="Configuration file (TOML).")


@main.command()
@_default_config_option
@common_options
@stage_command("excite")
def excite(config_path, output, seed, force):
    """Inject random force at the tip in each static configuration and record the twin's
    accelerometer, encoders and force (one record per configuration and axis).

    \b
    Example:
      rrrvib excite -c configs/default.toml -o runs/mine/excite.h5
    """
    from .config import load_config, with_seed
    from .excite.stage import run_excite

    cfg, text = with_seed(*load_config(config_path), seed)
    run_excite(cfg, text, output, force=force, progress=_progress("excite"))


@main.command("import")
@click.argument("manifest", type=InputFile("manifest"))
@click.option("-c", "--config", "config_path", default=None,
              type=InputFile("configuration file"),
              help="Configuration to record for the later stages.  [default: the built-in "
                   "defaults]")
@common_options
@stage_command("import")
def import_(manifest, config_path, output, seed, force):
    """Turn recorded time series (text with or without a header, .mat v5/v7.3, .npy, .npz)
    listed in a TOML MANIFEST into an excitation dataset: declared inputs, outputs and loops of
    any machine, or the RRR robot's axes; see docs/real-data.md for the manifest format.

    \b
    Example:
      rrrvib import lab/manifest.toml -c lab/robot.toml -o runs/lab/excite.h5
    """
    from .config import load_config, parse_config, with_seed
    from .excite.stage import run_import

    if config_path is None:
        cfg, text = parse_config("", "<defaults>"), ""
    else:
        cfg, text = load_config(config_path)
    cfg, text = with_seed(cfg, text, seed)
    run_import(manifest, text, cfg["seed"], output, force=force)


def _start_reading(stage: str, path):
    """Start loading a stage's input while the stage's numerical modules import."""
    from .io.inputs import start_reading

    return start_reading(stage, path)


def _stage_config(config_path, seed, artifact_path, stage_reader):
    """Config for a later stage: --config if given, else the one recorded in the input."""
    from .config import load_config, parse_config, with_seed

    art = stage_reader(artifact_path)
    if config_path is not None:
        cfg, text = load_config(config_path)
    else:
        text = art.config_text
        cfg = parse_config(text, f"{artifact_path} (recorded config)")
    cfg, text = with_seed(cfg, text, seed)
    return art, cfg, text


def _run_on_file(stage, input_file, config_path, seed, output, force, module, function,
                 core=None):
    """Run ``module.function(art, cfg, text, output, force=force)`` on a stage's input file,
    read in the background while the stage's module (and its numerical ``core`` module, when
    the stage module imports that only when it runs) imports."""
    import importlib

    pending = _start_reading(stage, input_file)
    if core is not None:
        importlib.import_module(core, __package__)
    run = getattr(importlib.import_module(module, __package__), function)
    art, cfg, text = _stage_config(config_path, seed, input_file, lambda _p: pending.result())
    run(art, cfg, text, output, force=force)


_config_option = click.option(
    "-c", "--config", "config_path", default=None, type=InputFile("configuration file"),
    help="Configuration file.  [default: the configuration recorded in the input]")


def _file_command(argument: str, stage: str):
    """A command of the stage ``stage`` reading the input file ``argument``: ``--config`` and
    the common options."""
    def decorate(fn):
        fn = common_options(stage_command(stage)(fn))
        return main.command()(click.argument(argument, type=InputFile())(
            _config_option(fn)))
    return decorate


@_file_command("excite_file", "identify")
def identify(excite_file, config_path, output, seed, force):
    """Design the yulewalk bandpass, estimate FRFs, fit models and the uncertainty weight.

    \b
    Example:
      rrrvib identify runs/default/excite.h5 -o runs/default/ident.h5
    """
    _run_on_file("identify", excite_file, config_path, seed, output, force, ".ident.stage",
                 "run_identify", core=".ident.identify")


@_file_command("ident_file", "synth")
def synth(ident_file, config_path, output, seed, force):
    """Synthesize and verify the discrete H-infinity compensator for each configured axis.

    \b
    Example:
      rrrvib synth runs/default/ident.h5 -o runs/default/synth.h5
    """
    _run_on_file("synth", ident_file, config_path, seed, output, force, ".synth.stage",
                 "run_synth")


@main.command()
@click.argument("synth_file", type=InputFile())
@_config_option
@click.option("--report/--no-report", default=True, show_default=True,
              help="Write PNG figures and report/index.html next to the output.")
@click.option("--frf", "frf_files", multiple=True, type=click.Path(dir_okay=False),
              help="Another identification (ident.h5 of a re-measurement) whose measured FRFs "
                   "the compensator is judged on too; repeatable.")
@common_options
@stage_command("validate")
def validate(synth_file, config_path, report, frf_files, output, seed, force):
    """Check the compensator against every measured FRF (and those of --frf); for twin data,
    run the paper's experiments on the twin; exits 1 if a requirement fails.

    \b
    Example:
      rrrvib validate runs/default/synth.h5 -o runs/default/validate.h5
      rrrvib validate synth.h5 -o validate.h5 --frf remeasure_ident.h5
    """
    pending = _start_reading("validate", synth_file)
    from .validate.stage import check_input, run_validate

    art, cfg, text = _stage_config(config_path, seed, synth_file,
                                   lambda _p: check_input(pending.result()))
    passed = run_validate(art, cfg, text, output, force=force, report=report,
                          progress=_progress("validate"), frf_files=frf_files)
    if not passed:
        raise_failed()


@main.command()
@_default_config_option
@click.option("-d", "--dir", "run_dir", default=None, type=click.Path(file_okay=False),
              help="Run directory.  [default: runs/<config name>]")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@verbosity_options
@stage_command("run")
def run(config_path, run_dir):
    """Run the stale stages of excite -> identify -> synth -> validate in a run directory;
    each stage that runs ends with its summary.

    \b
    Example:
      rrrvib run -c configs/default.toml -d runs/default
    """
    from .config import load_config
    from .pipeline import check_config, run_pipeline

    from .errors import OutputError
    from .io.atomic import check_output

    check_config(load_config(config_path)[0])  # one clear error before anything runs
    run_dir = run_dir or str(Path("runs") / Path(config_path).stem)
    try:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{run_dir}: cannot create the run directory: "
                          f"{exc.strerror or exc}") from None
    check_output(Path(run_dir) / "excite.h5", force=True)
    from .io import atomic

    seen = [0]

    def stage_done(output, elapsed_s):
        _echo_summary(output, atomic.committed[seen[0]:], elapsed_s)
        seen[0] = len(atomic.committed)

    if not run_pipeline(config_path, run_dir, echo=click.echo, progress=_progress("simulate"),
                        stage_done=stage_done):
        raise_failed()


@main.command()
@click.argument("synth_file", type=InputFile())
@click.option("--c", "c_dir", default=None, type=click.Path(file_okay=False),
              help="Write C99 source, header, test harness and test vectors into this directory.")
@click.option("--csv", "csv_dir", default=None, type=click.Path(file_okay=False),
              help="Write the measured FRFs and the models' frequency responses as CSV here.")
@click.option("--force", is_flag=True, help="Overwrite existing files of the export.")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
def export(synth_file, c_dir, csv_dir, force, debug):
    """Export the compensator of a synth result as C code for a real-time target (--c DIR)
    and its data as CSV tables for spreadsheets (--csv DIR); see docs/deployment.md.

    \b
    Example:
      rrrvib export runs/default/synth.h5 --c deploy/ --csv tables/
    """
    if c_dir is None and csv_dir is None:
        raise click.UsageError("give --c DIR, --csv DIR or both")
    for out_dir, kind in ((c_dir, "c"), (csv_dir, "csv")):
        if out_dir is not None:
            _export(synth_file=synth_file, out_dir=out_dir, kind=kind, force=force, debug=debug)


@stage_command("export")
def _export(synth_file, out_dir, kind, force):
    # a directory of files, checked by rrrvib.io.atomic.atomic_files (not a single -o output)
    from .deploy.stage import export_c, export_csv

    if kind == "c":
        paths, notes = export_c(synth_file, out_dir, force=force)
        for note in notes:
            click.echo(note)
    else:
        paths = export_csv(synth_file, out_dir, force=force)
    click.echo(f"wrote {len(paths)} files into {out_dir}")


@main.command()
@click.argument("file", type=InputFile())
@click.option("--no-arrays", is_flag=True, help="Leave out the list of datasets.")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@stage_command("show")
def show(file, no_arrays):
    """What a stage file holds: stage, provenance, headline numbers, datasets with shapes and
    units.

    \b
    Example:
      rrrvib show runs/default/synth.h5
    """
    from .contents import show_lines

    click.echo("\n".join(show_lines(file, arrays=not no_arrays)))


def raise_failed():
    from .errors import RrrvibError

    raise RrrvibError("requirements not met (see the table above); nothing written")


if __name__ == "__main__":  # pragma: no cover
    main(prog_name="rrrvib")
