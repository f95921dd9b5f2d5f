"""The ``[excite]`` table: static configurations and the injected random force, eq. (10)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import ClassVar

from ..axes import AXES
from ..errors import ConfigError
from ..options import Options, describe_range, option
from ..robot.params import ANGLE_MAX_RAD

#: bounds of a force level [N] and of a record [s]
FORCE_MAX_N = 1e4
DURATION_MAX_S = 3600.0


def _force_level(value, where: str) -> float:
    ok = (isinstance(value, numbers.Real) and not isinstance(value, bool)
          and math.isfinite(value) and 0 < value <= FORCE_MAX_N)
    if not ok:
        raise ConfigError(f"{where} must be a finite number "
                          f"{describe_range(0.0, FORCE_MAX_N, lo_open=True)}, got {value!r}")
    return float(value)


def _force_levels(value, where: str):
    """``force_rms_n``: one level for every axis, or a table ``{y = 2.0, z = 8.0}`` per axis."""
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(AXES))
        if unknown:
            raise ConfigError(f"{where}: unknown axis {', '.join(map(str, unknown))} "
                              "(allowed: x, y, z)")
        return {a: _force_level(v, f"{where}.{a}") for a, v in value.items()}
    return _force_level(value, where)


@dataclass(frozen=True)
class ExciteOptions(Options):
    """Options of the excitation experiments (``[excite]``); see docs/twin.md."""

    TABLE: ClassVar[str] = "excite"

    axes: tuple = option(("y", "z"), choices=AXES, unique=True, any_length=True)
    duration_s: float = option(64.0, lo=0.0, lo_open=True, hi=DURATION_MAX_S)
    warmup_s: float = option(2.0, lo=0.0, hi=600.0)
    force_rms_n: float | dict = option(2.0, kind="custom", parse=_force_levels)
    band_hz: tuple = option((2.0, 400.0), lo=0.0, lo_open=True, hi=1e5)
    q1_rad: float = option(0.0, lo=-ANGLE_MAX_RAD, hi=ANGLE_MAX_RAD)
    q2_grid_rad: tuple = option((0.2, 0.55, 0.9, 1.25), lo=-ANGLE_MAX_RAD, hi=ANGLE_MAX_RAD,
                                any_length=True)
    q3_grid_rad: tuple = option((-2.0, -1.5, -1.0, -0.5), lo=-ANGLE_MAX_RAD, hi=ANGLE_MAX_RAD,
                                any_length=True)
    record_observer: bool = option(True)
    runs_per_batch: int = option(4, lo=1, hi=1024)

    def check(self) -> None:
        lo, hi = self.band_hz
        if not lo < hi:
            raise ConfigError(f"[excite] band_hz must be [low, high] with low < high, "
                              f"got {list(self.band_hz)}")
        if isinstance(self.force_rms_n, dict):
            missing = [a for a in self.axes if a not in self.force_rms_n]
            if missing:
                raise ConfigError(f"[excite] force_rms_n has no level for axis "
                                  f"{', '.join(missing)}")

    def force_level_n(self, axis: str) -> float:
        """The rms force [N] injected along ``axis``."""
        f = self.force_rms_n
        return f[axis] if isinstance(f, dict) else f
