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


def _toml_value(value, where: str) -> str:
    import json
    import math

    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")) \
            if not math.isfinite(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, where) for v in value) + "]"
    raise ConfigError(f"{where}: cannot be written as TOML: {type(value).__name__} {value!r}")


def _toml_table(name: str, table: dict) -> list[str]:
    lines = [f"[{name}]"]
    subtables = []
    for key, value in table.items():
        if isinstance(value, dict):
            subtables.append((f"{name}.{key}", value))
        else:
            lines.append(f"{key} = {_toml_value(value, f'[{name}] {key}')}")
    for sub, value in subtables:
        lines += ["", *_toml_table(sub, value)]
    return lines


def dump_config(cfg: dict) -> str:
    """TOML text of a configuration dict (``seed`` and the tables of :data:`SECTIONS`), such
    that ``parse_config(dump_config(cfg))`` gives ``cfg`` back; empty tables are left out.

    Examples
    --------
    >>> print(dump_config({"seed": 3, "synth": {"axes": ["y"], "backoff": 1.1}}))
    seed = 3
    <BLANKLINE>
    [synth]
    axes = ["y"]
    backoff = 1.1
    <BLANKLINE>
    """
    lines = [f"seed = {_toml_value(cfg['seed'], 'seed')}"] if "seed" in cfg else []
    for name, table in cfg.items():
        if name == "seed" or not table:
            continue
        if not isinstance(table, dict):
            raise ConfigError(f"[{name}] must be a table (a dict), got {type(table).__name__}")
        lines += ["", *_toml_table(name, table)]
    return "\n".join(lines) + "\n"


def merged_config(base_text: str, overrides: dict | None, source: str) -> tuple[dict, str]:
    """``(cfg, text)`` of the configuration ``base_text`` with the tables of ``overrides``
    (a dict shaped like a parsed configuration) merged in key by key."""
    base = parse_config(base_text, source)
    if not overrides:
        return base, base_text
    if not isinstance(overrides, dict):
        raise ConfigError(f"config must be a dict of tables, got {type(overrides).__name__}")
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for name, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(name), dict):
            merged[name].update(value)
        else:
            merged[name] = value
    text = dump_config(merged)
    return parse_config(text, f"{source} with the given config"), text
