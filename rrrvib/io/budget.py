"""The memory budget: the one bound every size read from a file or a configuration meets
before anything of that size is allocated.

The limit is the top-level configuration key ``memory_limit_gb`` (a positive number of GB,
default :data:`DEFAULT_LIMIT_GB`); a stage estimates what a configuration or an input asks
for and refuses it with one line, e.g. ``needs 24 GB, limit 8 GB: lower [validate]
n_freq_points``, before it computes.
"""

from __future__ import annotations

import math

from ..errors import ConfigError

#: the top-level configuration key holding the limit [GB]
KEY = "memory_limit_gb"

#: limit when the configuration sets none [GB]
DEFAULT_LIMIT_GB = 8.0

GB = 1e9


def memory_limit_gb(cfg: dict | None, source: str = "<config>") -> float:
    """``memory_limit_gb`` of a parsed configuration (``DEFAULT_LIMIT_GB`` if absent)."""
    value = (cfg or {}).get(KEY, DEFAULT_LIMIT_GB)
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value <= 0):
        raise ConfigError(f"{source}: {KEY} must be a positive number of GB, got {value!r}")
    return float(value)


def _gb(n_bytes: float) -> str:
    if not math.isfinite(n_bytes):
        return "unbounded memory"
    return f"{n_bytes / GB:.0f} GB" if n_bytes >= 100 * GB else f"{n_bytes / GB:.3g} GB"


def check_memory(need_bytes: float, cfg: dict | None, lower: str) -> None:
    """Refuse (:class:`ConfigError`) a computation estimated to need ``need_bytes``, more than
    the configuration's limit; ``lower`` names what to change (``"[validate] n_freq_points"``)."""
    limit = memory_limit_gb(cfg)
    if not need_bytes <= limit * GB:
        raise ConfigError(f"needs {_gb(need_bytes)}, limit {limit:g} GB ({KEY}): lower {lower}")
