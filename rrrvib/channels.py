"""A machine's named channels: inputs (force, torque), outputs (any sensor), and loops.

The twin's data are the frame-3 axes (``force_x/y/z -> accel_x/y/z``); a user's machine has its
own named inputs and outputs with declared kinds and units, and one or more *loops* (an input ->
output pair, one compensator each). :class:`Channels` is the one view of both that the identify
stage works on; :func:`twin_channels` builds it from the twin's arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .axes import AXES, AXIS_INDEX

__all__ = ["Channels", "TWIN_INPUTS", "TWIN_OUTPUTS", "twin_channels", "unit_ratio"]

#: the twin's input and output names, in :data:`rrrvib.axes.AXES` order
TWIN_INPUTS = tuple(f"force_{a}" for a in AXES)
TWIN_OUTPUTS = tuple(f"accel_{a}" for a in AXES)


def unit_ratio(output_unit: str, input_unit: str) -> str:
    """The unit of an FRF ``output / input``: ``"m/s^2/N"``, ``"m/s/(N*m)"``, ``"1/N"``."""
    den = f"({input_unit})" if any(c in input_unit for c in "*/") else input_unit
    return f"{output_unit}/{den}"


@dataclass(frozen=True)
class Channels:
    """The records of an excitation dataset by named channel.

    Attributes
    ----------
    fs_hz : float
        Sampling frequency [Hz].
    q_config_rad : numpy.ndarray
        (n_cfg, n_q) configuration of each set of experiments (``n_q`` may be 0).
    u, y : numpy.ndarray
        (n_cfg, n_exp, n_samples, n_in) inputs and (n_cfg, n_exp, n_samples, n_out) outputs.
    input_names, input_kinds, input_units, output_names, output_kinds, output_units : tuple of str
        Per channel: its name, kind (force, torque; acceleration, velocity, displacement,
        sensor) and unit.
    loop_names : tuple of str
        The loops to compensate (the twin's: its axes).
    loop_input, loop_output : tuple of int
        Per loop, the index of its input and of its output.
    period_samples : int
        Declared period of a periodic excitation [samples]; 0 when not declared.
    drives : tuple of int or None
        Per experiment, the one input it drives (the twin: experiment ``a`` drives
        ``force_<axes[a]>``); ``None`` when experiments may drive several inputs at once.
    source : str
        ``"twin"`` or ``"import"``.
    layout : str
        ``"twin"`` (frame-3 axes) or ``"channels"`` (named channels).
    """

    fs_hz: float
    q_config_rad: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    input_names: tuple
    input_kinds: tuple
    input_units: tuple
    output_names: tuple
    output_kinds: tuple
    output_units: tuple
    loop_names: tuple
    loop_input: tuple
    loop_output: tuple
    period_samples: int = 0
    drives: tuple | None = None
    source: str = "import"
    layout: str = "channels"

    @property
    def n_cfg(self) -> int:
        return int(np.shape(self.u)[0])

    @property
    def n_exp(self) -> int:
        return int(np.shape(self.u)[1])

    @property
    def driven_inputs(self) -> tuple:
        """Indices of the inputs an FRF is estimated for (``H``'s second axis), in order."""
        if self.drives is not None:
            return tuple(self.drives)
        return tuple(range(np.shape(self.u)[3]))


def twin_channels(fs_hz, axes, q_config_rad, force_3_n, accel_3_m_s2, *,
                  source: str = "twin") -> Channels:
    """The :class:`Channels` of the twin's layout: inputs ``force_x/y/z`` [N], outputs
    ``accel_x/y/z`` [m/s^2], experiment ``a`` driving ``force_<axes[a]>``, loops named by the
    axes (loop ``"y"`` is ``force_y -> accel_y``)."""
    axes = tuple(str(a) for a in axes)
    return Channels(
        fs_hz=float(fs_hz), q_config_rad=np.asarray(q_config_rad, float),
        u=force_3_n, y=accel_3_m_s2,
        input_names=TWIN_INPUTS, input_kinds=("force",) * 3, input_units=("N",) * 3,
        output_names=TWIN_OUTPUTS, output_kinds=("acceleration",) * 3,
        output_units=("m/s^2",) * 3,
        loop_names=axes, loop_input=tuple(AXIS_INDEX[a] for a in axes),
        loop_output=tuple(AXIS_INDEX[a] for a in axes),
        drives=tuple(AXIS_INDEX[a] for a in axes), source=source, layout="twin")
