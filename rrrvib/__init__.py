"""rrrvib: robust attenuation of direct-drive robot-tip vibrations.

From Python (see docs/api.md)::

    import rrrvib
    ident = rrrvib.run_identify("data/excite_golden.h5")      # -> IdentResult
    design = rrrvib.run_synth(ident)                           # -> SynthDesign
    design.controllers["y"].K                              # control.StateSpace
    rrrvib.load("runs/default/validate.h5").summary["passed"]

``load``, ``run_excite``, ``run_identify``, ``run_synth``, ``run_validate``, ``run_stage`` and
``plot`` are imported on first use, so that ``import rrrvib`` (and the CLI's start-up) stays
cheap. (The stages' own packages are ``rrrvib.excite``, ``rrrvib.ident``, ``rrrvib.synth`` and
``rrrvib.validate``; the functions that run them are ``run_<stage>``.)
"""

__version__ = "0.1.0"

__all__ = ["load", "run_excite", "run_identify", "run_synth", "run_validate", "run_stage", "plot", "show"]

_API = {"load", "run_excite", "run_identify", "run_synth", "run_validate", "run_stage", "plot"}


def show(path) -> str:
    """What the stage file at ``path`` holds: stage, provenance, headline numbers and the
    datasets with their shapes and units (as ``rrrvib show FILE.h5`` prints it).

    Examples
    --------
    >>> import rrrvib
    >>> print(rrrvib.show("data/excite_golden.h5").splitlines()[1])
      stage: excite (format 1), rrrvib 0.1.0, created 2026-12-14T22:33:51+00:00
    """
    from .contents import show_lines

    return "\n".join(show_lines(path))


def __getattr__(name):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _API)
