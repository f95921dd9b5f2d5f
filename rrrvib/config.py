"""Configuration: a TOML file, kept verbatim in every output it produces.

The parsed configuration is a plain ``dict`` whose top-level keys are ``seed``,
``memory_limit_gb`` (the memory budget, :mod:`rrrvib.io.budget`) and one table per part of the
pipeline (``robot``, ``controller``, ``sensor``, ``excite``, ``identify``, ``synth``,
``validate``). Each part reads its own table and rejects unknown keys.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from .errors import ConfigError
from .io import budget
from .io.regular import read_small_text

SECTIONS = ("robot", "controller", "sensor", "excite", "identify", "synth", "validate")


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
    seed = cfg.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{source}: seed must be a non-negative integer, got {seed!r}")
    cfg["seed"] = seed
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
    if seed < 0:
        raise ConfigError(f"--seed must be non-negative, got {seed}")
    cfg = dict(cfg, seed=seed)
    lines, in_table = [], False
    for line in text.splitlines():
        in_table = in_table or line.lstrip().startswith("[")
        if not in_table and re.match(r"\s*seed\s*=", line):
            continue
        lines.append(line)
    # The recorded text must reproduce the run: the override goes first, before any table.
    return cfg, f"seed = {seed}\n" + "\n".join(lines) + "\n"


def coerce_like(section: str, key: str, value, default, *, any_length: bool = False):
    """``value`` of ``[section] key`` checked against the type of its ``default``.

    bool stays bool; an int default takes integers only; a float default takes any real number
    (returned as float); a str default takes text; a list/tuple default takes a list of
    numbers of the same length (of any non-empty length with ``any_length``; returned as the
    default's sequence type, of floats, or of ints for int defaults).
    Raises :class:`ConfigError` naming the key and what was expected.
    """
    where = f"[{section}] {key}"
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be text, got {value!r}")
        return value
    if isinstance(default, (list, tuple)):
        n = len(default)
        if (not isinstance(value, (list, tuple)) or not value
                or (len(value) != n and not any_length)
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            what = "a non-empty list of numbers" if any_length else f"a list of {n} numbers"
            raise ConfigError(f"{where} must be {what}, got {value!r}")
        items = [v if all(isinstance(d, int) for d in default) else float(v) for v in value]
        return type(default)(items)
    return value
