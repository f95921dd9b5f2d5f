"""The design's ``"auto"`` values from the identified plant: the mode to attenuate and the
weights' corners and levels.

The twin's design (``configs/default.toml``) is the reference: its weights were tuned on the
twin's first mode (:data:`~rrrvib.specs.TWIN_MODE_HZ`, 28 Hz) and on the twin's plant gain
(:data:`TWIN_GAIN`). For the twin's data ``"auto"`` is that design, value for value. For
imported data the same design is carried over to the measured structure:

- the mode: the dominant resonance in the identification's band (:func:`dominant_mode`);
- frequencies (``wu_low_hz``, ``wu_high_hz``, the closed-loop damping band) scale with
  ``mode / 28 Hz``;
- levels (``wu_band_db``, ``wu_low_db``, ``wu_high_db``) rise by ``20 log10(g / g_twin)`` and
  ``force_gain`` is divided by ``g / g_twin``, ``g`` the plant's gain around the mode
  (:func:`plant_gain`): a plant ``c`` times stronger needs a ``c`` times weaker compensator for
  the same loop, so every weighted output keeps its size;
- ``wu_shape``: the twin's ``"band"``; for imported data ``"notch"`` when another resonance
  of the nominal model lies between ``wu_low_hz`` and ``wu_high_hz`` (where the band would let
  the compensator act on it, :func:`wu_shape_for`), else ``"band"``; the notch keeps ``W_u``
  low only within ``wu_notch_rel`` of the mode, a third of the relative gap to the nearest
  other resonance (0.005 .. 0.3), so that the compensator leaves the neighbouring modes alone;
- relative quantities (``wp_*``, the perturbations, ``[specs]`` limits) stay as they are;
- the sampling rate is the identification's.

A design of imported data that fails ``[specs]`` on a measured FRF is tried again with the
variants of :data:`AUTO_VARIANTS` (:func:`rrrvib.synth.stage.design_axes`), in order, the first
that passes on every measured FRF kept: each relaxes the attenuation asked at the mode (the
``[specs]`` limit, not the twin's margin beyond it), then narrows the attenuation band.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import control as ct

from ..analysis.closed_loop_modes import CL_BAND_HZ
from ..analysis.modes import dominant_mode, mode_of, neighbour_distance, other_resonances_hz
from ..options import AUTO
from ..specs import TWIN_MODE_HZ, Specs
from .options import SynthOptions

__all__ = ["TWIN_DESIGN", "TWIN_GAIN", "AUTO_KEYS", "AutoVariant", "AUTO_VARIANTS",
           "DesignBasis", "dominant_mode", "plant_gain", "wu_shape_for", "resolve_defaults",
           "design_loops"]

#: the twin's values of the keys that follow the plant (configs/default.toml)
TWIN_DESIGN = {"wu_band_db": -5.0, "wu_low_hz": 20.0, "wu_low_db": 40.0, "wu_high_hz": 45.0,
               "wu_high_db": 30.0, "force_gain": 0.15, "wu_shape": "band", "wu_notch_rel": 0.3}
#: the keys of :data:`TWIN_DESIGN`: frequencies [Hz], levels [dB] and the force weight
AUTO_KEYS = tuple(TWIN_DESIGN)
_FREQ_KEYS = ("wu_low_hz", "wu_high_hz")
_LEVEL_KEYS = ("wu_band_db", "wu_low_db", "wu_high_db")
#: the shape of W_u for imported data with another resonance in the twin's band (the twin's
#: modes, 28 and 180 Hz, leave it free)
IMPORT_WU_SHAPE = "notch"
#: the notch's half-width is this fraction of the gap to the nearest other resonance
NOTCH_REL_OF_GAP = 1.0 / 3.0
#: and within these bounds (the twin's value is the upper one)
NOTCH_REL_BOUNDS = (0.005, 0.3)
#: :func:`plant_gain` of the twin's nominal model for the y axis (2.36 (m/s^2)/N on the
#: default run's identification)
TWIN_GAIN = 2.36
#: :func:`plant_gain` is the median of ``|G|`` over ``mode * (1/2 ... 2)``
GAIN_BAND_REL = (0.5, 2.0)


@dataclass(frozen=True)
class AutoVariant:
    """A variant of the ``"auto"`` design of imported data.

    Attributes
    ----------
    name : str
        How the verdict and the design basis name it.
    options : dict
        ``[synth]`` keys set over the resolved ``"auto"`` design (e.g. ``wp_s_peak_db``,
        ``wu_order_high``).
    """

    name: str
    options: dict


#: tried in order when the ``"auto"`` design of imported data fails on a measured FRF
AUTO_VARIANTS = (
    AutoVariant("W_p -16 dB at the mode", {"wp_s_peak_db": -16.0}),
    AutoVariant("W_p -16 dB over +-0.5 %", {"wp_s_peak_db": -16.0, "wp_rel_width": 0.005}),
)


@dataclass(frozen=True)
class DesignBasis:
    """What the ``"auto"`` values were derived from, recorded with the design.

    Attributes
    ----------
    source : str
        ``"twin"`` or ``"import"``.
    mode_hz : float
        The mode to attenuate (the hint of :func:`rrrvib.analysis.modes.mode_of`) [Hz].
    gain : float
        :func:`plant_gain` of the nominal model at ``mode_hz``.
    freq_ratio, gain_ratio : float
        ``mode_hz / 28 Hz`` and ``gain / TWIN_GAIN`` (both 1 for the twin's data).
    cl_band_hz : tuple of float
        Band of the closed-loop damping check (the twin's 15-60 Hz, scaled).
    auto : tuple of str
        The keys that were ``"auto"``.
    variant : str
        The :class:`AutoVariant` applied (``""``: none).
    """

    source: str
    mode_hz: float
    gain: float
    freq_ratio: float
    gain_ratio: float
    cl_band_hz: tuple
    auto: tuple
    variant: str = ""

    def as_dict(self) -> dict:
        return {"source": self.source, "mode_hz": self.mode_hz, "gain": self.gain,
                "freq_ratio": self.freq_ratio, "gain_ratio": self.gain_ratio,
                "cl_band_hz": list(self.cl_band_hz), "auto": list(self.auto),
                "variant": self.variant}


def plant_gain(G, mode_hz: float) -> float:
    """Median of ``|G(j 2 pi f)|`` on 201 log-spaced ``f`` over ``mode_hz * GAIN_BAND_REL``:
    the plant's level around the mode, insensitive to the height of the resonance peak."""
    f = mode_hz * np.geomspace(*GAIN_BAND_REL, 201)
    return float(np.median(np.abs(np.asarray(G(2j * np.pi * f)).reshape(-1))))


def wu_shape_for(G_nom, mode_hz: float, low_hz: float, high_hz: float) -> str:
    """``"notch"`` when another resonance of ``G_nom`` lies in the band ``low_hz`` ..
    ``high_hz`` where a ``"band"`` W_u lets the compensator act, else ``"band"``."""
    others = other_resonances_hz(G_nom, mode_hz)
    return IMPORT_WU_SHAPE if np.any((others > low_hz) & (others < high_hz)) else "band"


def resolve_defaults(opts: SynthOptions, specs: Specs, G_nom, *, source: str = "twin",
                     band_hz=None, variant: AutoVariant | None = None
                     ) -> tuple[SynthOptions, Specs, DesignBasis]:
    """``opts`` and ``specs`` with every ``"auto"`` replaced (see the module docstring).

    Parameters
    ----------
    opts, specs : SynthOptions, Specs
    G_nom : control LTI
        The loop's nominal model.
    source : {"twin", "import"}
        Where the identification's data came from.
    band_hz : (float, float), optional
        The identification's lines (where the dominant resonance is sought); default
        0 to infinity.
    variant : AutoVariant, optional
        Applied on top of the resolved values (imported data only).

    Returns
    -------
    (SynthOptions, Specs, DesignBasis)
        ``axes`` is left as it is (:func:`design_loops` resolves it).
    """
    auto = tuple(k for k in AUTO_KEYS if getattr(opts, k) == AUTO)
    auto += ("[specs] mode_hz",) if specs.mode_auto else ()
    twin = source != "import"
    if twin:
        mode = specs.mode_hz
    elif specs.mode_auto:
        try:
            mode = dominant_mode(G_nom, band_hz or (0.0, np.inf))
        except ValueError as exc:
            raise ValueError(f"the nominal model has {exc}: set [specs] mode_hz to the mode "
                             "to attenuate") from None
    else:  # the pole pair the hint picks
        mode = mode_of(G_nom, specs.mode_hz)[0]
    gain = plant_gain(ct.ss(G_nom), mode)
    fr, gr = (1.0, 1.0) if twin else (mode / TWIN_MODE_HZ, gain / TWIN_GAIN)
    values = {}
    for k in AUTO_KEYS:
        if getattr(opts, k) != AUTO:
            continue
        v = TWIN_DESIGN[k]
        if k == "wu_shape":
            continue  # below: it depends on the band's corners
        elif k == "wu_notch_rel":
            v = v if twin else float(np.clip(NOTCH_REL_OF_GAP * neighbour_distance(G_nom, mode),
                                             *NOTCH_REL_BOUNDS))
        elif k in _FREQ_KEYS:
            v = v * fr
        elif k in _LEVEL_KEYS:
            v = v + 20.0 * np.log10(gr)
        else:
            v = v / gr
        values[k] = v if isinstance(v, str) else float(v)
    if opts.wu_shape == AUTO:
        corners = [values.get(k, getattr(opts, k)) for k in _FREQ_KEYS]
        values["wu_shape"] = "band" if twin else wu_shape_for(G_nom, mode, *corners)
    if variant is not None and not twin:
        values.update(variant.options)
    cl_band = CL_BAND_HZ if twin else tuple(fr * b for b in CL_BAND_HZ)
    basis = DesignBasis(source="twin" if twin else "import", mode_hz=float(mode),
                        gain=gain, freq_ratio=float(fr), gain_ratio=float(gr),
                        cl_band_hz=tuple(float(b) for b in cl_band), auto=auto,
                        variant=variant.name if variant is not None and not twin else "")
    return replace(opts, **values), specs.at_mode(mode), basis


def design_loops(opts: SynthOptions, loops, source: str = "twin") -> tuple:
    """The loops to design: ``[synth] axes``, or for ``"auto"`` the twin's ``y`` (twin data)
    or every loop of the identification (imported data)."""
    from ..errors import ConfigError

    loops = tuple(loops)
    if opts.axes == AUTO:
        return ("y",) if source != "import" and "y" in loops else loops
    unknown = [a for a in opts.axes if a not in loops]
    if unknown:
        raise ConfigError(f"[synth] axes: {', '.join(map(repr, unknown))} "
                          f"{'is not a loop' if len(unknown) == 1 else 'are not loops'} of the "
                          f"identification (its loops: {', '.join(loops)})")
    return tuple(opts.axes)
