"""The kinds of signal a machine's data declares, with the unit each is stored in.

An *input* is a force [N] or a torque [N*m]; an *output* an acceleration [m/s^2], a velocity
[m/s], a displacement [m], or a ``sensor`` (strain gauge, optical encoder, any other signal)
with the unit string its user gives. The twin's channels are forces and accelerations of
frame 3.
"""

from __future__ import annotations

__all__ = ["INPUT_KINDS", "OUTPUT_KINDS", "SENSOR", "canonical_unit"]

#: input kind -> unit its samples are stored in
INPUT_KINDS = {"force": "N", "torque": "N*m"}
#: output kind -> unit its samples are stored in (``sensor``: the user's unit, default "1")
OUTPUT_KINDS = {"acceleration": "m/s^2", "velocity": "m/s", "displacement": "m", "sensor": "1"}
#: the output kind whose unit is the user's
SENSOR = "sensor"

#: spellings of the physical units accepted for the stored one
_ALIASES = {
    "N": ("N", "newton"),
    "N*m": ("N*m", "N.m", "N m", "Nm", "N·m", "N-m", "newton meter", "newton metre"),
    "m/s^2": ("m/s^2", "m/s²", "m/s/s", "m s^-2", "m*s^-2", "m s-2", "ms^-2"),
    "m/s": ("m/s", "m s^-1", "m*s^-1", "m s-1", "ms^-1"),
    "m": ("m", "metre", "meter"),
}


def canonical_unit(kind: str, unit: str | None) -> str | None:
    """The stored unit of ``kind`` if ``unit`` (``None``: not given) is a spelling of it, else
    ``None``; a ``sensor`` keeps its own unit (``"1"`` when not given)."""
    table = INPUT_KINDS | OUTPUT_KINDS
    if kind == SENSOR:
        return "1" if unit is None else unit
    stored = table[kind]
    if unit is None:
        return stored
    spellings = {s.lower().replace(" ", "") for s in _ALIASES[stored]}
    return stored if unit.strip().lower().replace(" ", "") in spellings else None
