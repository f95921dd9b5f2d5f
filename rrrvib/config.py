"""Configuration: a TOML file, kept verbatim in every output it produces.

The parsed configuration is a plain ``dict`` whose top-level keys are ``seed``,
``memory_limit_gb`` (the memory budget, :mod:`rrrvib.io.budget`) and one table per part of the
pipeline (``robot``, ``controller``, ``sensor``, ``excite``, ``identify``, ``synth``,
``validate``) plus ``specs``, the acceptance limits synth and validate both judge a loop by.
Each table is read by its options class (:mod:`rrrvib.options`), which rejects unknown keys.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from .errors import ConfigError
from .io import budget
from .io.regular import read_small_text

SECTIONS = ("robot", "controller", "sensor", "excite", "identify", "synth", "specs", "validate")

#: seeds are stored as HDF5 int64 attributes
SEED_MAX = 2**63 - 1

_SEED_LINE = re.compile(r"""\s*(seed|"seed"|'seed')\s*=""")


def check_seed(seed, where: str = "seed"):
    """``seed`` if it is an integer in [0, 2**63 - 1]; else :class:`ConfigError` naming ``where``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ConfigError(f"{where} must be an integer in [0, 2**63 - 1], got {seed!r}")
    return seed


def parse_config(text: str, source: str = "<config>") -> dict:
    """Parse configuration text; raise :class:`ConfigError` naming ``source`` on any problem."""
    try:
        cfg = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    unknown = sorted(set(cfg) - set(SECTIONS) - {"seed", budget.KEY})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key(s): {', '.join(unknown)}")
    for name in SECTIONS:
        cfg.setdefault(name, {})
        if not isinstance(cfg[name], dict):
            raise ConfigError(f"{source}: [{name}] must be a table")
    cfg["seed"] = check_seed(cfg.get("seed", 0), f"{source}: seed")
    budget.memory_limit_gb(cfg, source)
    return cfg


def load_config(path: str | Path) -> tuple[dict, str]:
    """Read and parse a configuration file; return ``(cfg, text)``."""
    path = Path(path)
    try:
        text = read_small_text(path, "configuration", ConfigError)
    except FileNotFoundError:
        raise ConfigError(f"{path}: configuration file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read configuration: {exc}") from None
    return parse_config(text, str(path)), text


def with_seed(cfg: dict, text: str, seed: int | None) -> tuple[dict, str]:
    """Override the seed (``--seed``) in both the parsed config and its recorded text."""
    if seed is None:
        return cfg, text
    check_seed(seed, "--seed")
    cfg = dict(cfg, seed=seed)
    lines, in_table = [], False
    for line in text.splitlines():
        in_table = in_table or line.lstrip().startswith("[")
        if not in_table and _SEED_LINE.match(line):
            continue
        lines.append(line)
    # The recorded text must reproduce the run: the override goes first, before any table.
    new = f"seed = {seed}\n" + "\n".join(lines) + "\n"
    try:
        ok = parse_config(new, "--seed")["seed"] == seed
    except ConfigError:
        ok = False
    if not ok:
        raise ConfigError("--seed: cannot override the seed of this configuration text; "
                          "write it as a plain top-level 'seed = N' line")
    return cfg, new
