"""The full pipeline: excite -> identify -> synth -> validate in a run directory.

Each stage depends on the configuration sections it reads. ``stamps`` writes one small file per
stage holding those sections in canonical form, rewriting it only when they change, so Make (and
:func:`run_pipeline`) re-run exactly the stale stages: changing the synth weights does not
re-run excite. This module uses only the standard library at import time so that
``python3 -m rrrvib.pipeline stamps CONFIG DIR`` works before anything is installed.
"""

from __future__ import annotations

import json
import os
import sys
import tomllib
from pathlib import Path

#: stage -> (output file, input file or None, config sections it depends on); a stage also
#: re-runs when its input does (validate's twin and [excite] reach it through synth.h5)
STAGES = {
    "excite": ("excite.h5", None, ("seed", "robot", "controller", "sensor", "excite")),
    "identify": ("ident.h5", "excite.h5", ("identify",)),
    "synth": ("synth.h5", "ident.h5", ("synth", "specs")),
    "validate": ("validate.h5", "synth.h5", ("validate", "specs")),
}


def stamp_path(run_dir: Path, stage: str) -> Path:
    return Path(run_dir) / f".config-{stage}.json"


def write_stamps(config_path, run_dir) -> list[str]:
    """Write the per-stage config stamps; return the stages whose stamp changed."""
    cfg = tomllib.loads(Path(config_path).read_text(encoding="utf-8"))
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    changed = []
    for stage, (_, _, sections) in STAGES.items():
        text = json.dumps({s: cfg.get(s) for s in sections}, sort_keys=True, indent=1) + "\n"
        path = stamp_path(run_dir, stage)
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            tmp = path.with_name(f".{path.name}.tmp")
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
            changed.append(stage)
    return changed


def stale_stages(run_dir) -> list[str]:
    """Stages whose output is missing or older than its stamp or its input (Make's rule)."""
    run_dir = Path(run_dir)
    stale: list[str] = []
    for stage, (out, inp, _) in STAGES.items():
        out_p = run_dir / out
        deps = [stamp_path(run_dir, stage)] + ([run_dir / inp] if inp else [])
        if (not out_p.exists() or stale and inp is not None
                or any(d.exists() and d.stat().st_mtime > out_p.stat().st_mtime for d in deps)):
            stale.append(stage)
    return stale


def check_config(cfg: dict) -> None:
    """Parse the tables of every stage, so that a bad key fails before the first stage runs.

    Raises :class:`~rrrvib.errors.ConfigError` naming the key.
    """
    from .excite.stage import excite_setup
    from .ident.options import IdentifyOptions
    from .synth.options import SynthOptions
    from .validate.options import ValidationSetup

    excite_setup(cfg)
    IdentifyOptions.from_config(cfg)
    SynthOptions.from_config(cfg)
    ValidationSetup.from_config(cfg)   # [validate], [specs], the twin, [excite]


def run_pipeline(config_path, run_dir, *, echo=print, progress=None, stage_done=None) -> bool:
    """Run the stale stages of the pipeline on ``config_path`` in ``run_dir``; return passed.

    Every stage's configuration is checked (:func:`check_config`) before the first one runs.
    ``stage_done(output, elapsed_s)``, if given, is called when a stage has written its output.
    """
    import time

    from .config import load_config
    from .errors import RrrvibError
    from .excite.stage import run_excite
    from .ident.stage import read_input as read_excite, run_identify
    from .synth.stage import read_input as read_ident, run_synth
    from .validate.stage import read_input as read_synth, run_validate

    run_dir = Path(run_dir)
    cfg, text = load_config(config_path)
    check_config(cfg)
    write_stamps(config_path, run_dir)
    todo = stale_stages(run_dir)
    passed = True
    for stage in STAGES:
        out = run_dir / STAGES[stage][0]
        if stage not in todo:
            echo(f"{stage}: up to date ({out})")
            continue
        echo(f"{stage}: running -> {out}")
        start = time.perf_counter()
        try:
            if stage == "excite":
                run_excite(cfg, text, out, force=True, progress=progress)
            elif stage == "identify":
                run_identify(read_excite(run_dir / "excite.h5"), cfg, text, out, force=True)
            elif stage == "synth":
                run_synth(read_ident(run_dir / "ident.h5"), cfg, text, out, force=True)
            else:
                passed = run_validate(read_synth(run_dir / "synth.h5"), cfg, text, out,
                                      force=True, report=True, progress=progress)
        except RrrvibError as exc:  # name the stage and its input in the one-line message
            src = run_dir / STAGES[stage][1] if STAGES[stage][1] else Path(config_path)
            if exc.args and str(src) not in str(exc.args[0]):
                exc.args = (f"{stage} ({src}): {exc.args[0]}",)
            raise
        if stage_done is not None:
            stage_done(out, time.perf_counter() - start)
    return passed


def _main(argv: list[str]) -> int:
    if len(argv) != 3 or argv[0] != "stamps":
        print("usage: python -m rrrvib.pipeline stamps CONFIG RUN_DIR", file=sys.stderr)
        return 2
    try:
        write_stamps(argv[1], argv[2])
    except (OSError, ValueError) as exc:  # TOMLDecodeError and UnicodeDecodeError are ValueErrors
        text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"rrrvib pipeline: error: {argv[1]}: {text}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
