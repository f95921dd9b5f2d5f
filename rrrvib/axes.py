"""The three Cartesian axes of frame 3 (the accelerometer's frame) and their channel index.

Force axes, accelerometer channels and compensated axes are all named ``"x"``, ``"y"``,
``"z"``; the index of an axis is its column in every ``(..., 3)`` array (``force_3_n``,
``accel_3_m_s2``, the channel axis of ``frf/H``).
"""

from __future__ import annotations

__all__ = ["AXES", "AXIS_INDEX"]

#: the axes in channel order
AXES: tuple[str, ...] = ("x", "y", "z")

#: axis name -> channel index in a ``(..., 3)`` array
AXIS_INDEX: dict[str, int] = {a: i for i, a in enumerate(AXES)}
