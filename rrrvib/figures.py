"""The stages' figures drawn from results read back from their files (:func:`rrrvib.api.plot`).

The drawing is the stages' own (:mod:`rrrvib.ident.plots`, :mod:`rrrvib.synth.plots`,
:mod:`rrrvib.validate.report`); this module only rebuilds what they take from a loaded
:class:`~rrrvib.io.ident_file.IdentResult`, :class:`~rrrvib.io.synth_file.SynthDesign` or
:class:`~rrrvib.io.validate_file.ValidationResult`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["write_figures", "DesignLoop"]


def _identify_figures(ident, out_dir: Path) -> list[Path]:
    from scipy.signal import tf2sos

    from .ident.plots import write_identify_figures
    from .io.ident_file import CHANNEL_DATASETS

    res = {"filter": {"fs_hz": ident.fs_hz, "sos": tf2sos(*ident.F_ba)},
           "freq_hz": ident.freq_hz, "axes": list(ident.axes), "H": ident.H,
           "coherence": ident.coherence,
           "channels": {k: getattr(ident, k) for k in CHANNEL_DATASETS}}
    for axis, m in ident.models.items():
        res[axis] = {"models": m.fits, "G_nom": m.G_nom}
    return write_identify_figures(res, out_dir)


@dataclass(frozen=True)
class DesignLoop:
    """What the design figures read of a design: the sample time, the loop ``L = -P_d K``
    on the discretised nominal plant and its margins (``|S|`` judged at the mode)."""

    dt: float
    P_d: object
    K_impl: object
    margins: object

    def loop(self):
        import control as ct

        return ct.ss(-1.0 * (self.P_d * self.K_impl))


def design_loop(axis_design, delay_samples: int) -> DesignLoop:
    """The :class:`DesignLoop` of a :class:`~rrrvib.io.synth_file.SynthAxis`."""
    from .analysis.lti import discretize_plant
    from .synth.design import loop_checks

    K = axis_design.K_impl
    P_d = discretize_plant(axis_design.G_nom, float(K.dt), delay_samples)
    margins = loop_checks(K, P_d, axis_design.mode_freq_hz)["margins"]
    return DesignLoop(dt=float(K.dt), P_d=P_d, K_impl=K, margins=margins)


def _synth_figures(design, out_dir: Path) -> list[Path]:
    from .config import parse_config
    from .io.artifact import root_attrs
    from .synth.options import SynthOptions
    from .synth.plots import loop_on_grid, plot_open_loop, plot_sensitivity

    text = root_attrs(design.path)["config_toml"]
    delay = SynthOptions.from_config(parse_config(text)).delay_samples
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for axis, c in design.controllers.items():
        d = design_loop(c, delay)
        grid = loop_on_grid(d)
        paths.append(plot_open_loop(d, out_dir / f"fig10_open_loop_{axis}.png", loop=grid))
        paths.append(plot_sensitivity(d, out_dir / f"fig11_sensitivity_{axis}.png", loop=grid))
    return paths


def _validate_figures(res, out_dir: Path) -> list[Path]:
    from .plotting import save_png
    from .validate.report import validation_figures

    out_dir.mkdir(parents=True, exist_ok=True)
    return [save_png(fig, out_dir / f"{stem}.png", dpi=90)
            for stem, fig in validation_figures(res.summary, res.arrays).items()]


def write_figures(result, out_dir: Path) -> list[Path]:
    """Write the figures of ``result`` into ``out_dir``; return their paths."""
    from .io.ident_file import IdentResult
    from .io.synth_file import SynthDesign
    from .io.validate_file import ValidationResult

    for kind, draw in ((IdentResult, _identify_figures), (SynthDesign, _synth_figures),
                       (ValidationResult, _validate_figures)):
        if isinstance(result, kind):
            return draw(result, Path(out_dir))
    raise TypeError(f"no figures for {type(result).__name__}; expected an identification, "
                    "a design or a validation")
