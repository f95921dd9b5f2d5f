"""Options of a configuration table: one frozen dataclass per table, parsed strictly.

A table's options derive from :class:`Options`, name their table in ``TABLE`` and declare
every key as a field made by :func:`option`: its default (the only place a default is written),
its type and what it allows. ``Cls.from_config(cfg)`` reads ``cfg[Cls.TABLE]``; an unknown key
is refused with the nearest known one, a value of the wrong type or outside its range with one
line naming ``[table] key`` and what is allowed. Types are strict: a bool is not a number, an
integer key takes no fraction, a string is not a list, numbers are finite. The checks run on
every construction, so ``dataclasses.replace`` cannot build an invalid object either.
"""

from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any, Callable, ClassVar

from .errors import ConfigError

__all__ = ["Options", "option", "auto_option", "AUTO", "KeySpec", "describe_range"]

#: the value of a key whose value follows from the data
AUTO = "auto"

_KINDS = ("bool", "int", "float", "str", "floats", "ints", "strs", "matrix", "custom")


def _fmt(x) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def describe_range(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    """``"in (0, 3600]"``, ``">= 0"``, ... for the bounds of a number ('' when unbounded)."""
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"{'>' if lo_open else '>='} {_fmt(lo)}"
    if lo is None:
        return f"{'<' if hi_open else '<='} {_fmt(hi)}"
    return f"in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"


@dataclass(frozen=True)
class KeySpec:
    """What one key of a table allows (built by :func:`option`)."""

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    length: int | None = None       # exact length of a list (None: any length >= min_length)
    min_length: int = 1
    unique: bool = False
    parse: Callable[[Any, str], Any] | None = None   # kind "custom": (value, where) -> value

    def allowed(self) -> str:
        """What the key allows, as the end of "must be ..."."""
        rng = describe_range(self.lo, self.hi, self.lo_open, self.hi_open)
        if self.kind == "bool":
            return "true or false"
        if self.kind in ("int", "float"):
            noun = "an integer" if self.kind == "int" else "a finite number"
            return f"{noun} {rng}".rstrip()
        if self.kind == "str":
            return ("one of " + ", ".join(repr(c) for c in self.choices) if self.choices
                    else "text")
        if self.kind == "matrix":
            return f"a {self.length}x{self.length} list of lists of finite numbers {rng}".rstrip()
        count = (f"{self.length}" if self.length is not None
                 else "a non-empty" if self.min_length else "a")
        if self.kind == "strs":
            what = ("entries of " + ", ".join(repr(c) for c in self.choices)) if self.choices \
                else "strings"
            return f"a list of {'distinct ' if self.unique else ''}{what}" + (
                f" ({count} of them)" if self.length is not None else
                "" if not self.min_length else " (at least one)")
        noun = "integers" if self.kind == "ints" else "finite numbers"
        head = f"a list of {self.length} {noun}" if self.length is not None else \
            f"{count} list of {noun}"
        return f"{head} {'each ' + rng if rng else ''}".rstrip()

    def _fail(self, where: str, value) -> None:
        raise ConfigError(f"{where} must be {self.allowed()}, got {value!r}")

    def _in_range(self, x) -> bool:
        if self.lo is not None and not (x > self.lo if self.lo_open else x >= self.lo):
            return False
        if self.hi is not None and not (x < self.hi if self.hi_open else x <= self.hi):
            return False
        return True

    def _number(self, v, integer: bool):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return None
        if integer:
            if not isinstance(v, numbers.Integral):
                return None
            v = int(v)
        else:
            v = float(v)
            if not math.isfinite(v):
                return None
        return v if self._in_range(v) else None

    def coerce(self, value, where: str):
        """``value`` in its canonical type (float, int, tuple, ...); raise :class:`ConfigError`."""
        kind = self.kind
        if kind == "custom":
            return self.parse(value, where)
        if kind == "bool":
            if not isinstance(value, bool):
                self._fail(where, value)
            return value
        if kind in ("int", "float"):
            v = self._number(value, kind == "int")
            if v is None:
                self._fail(where, value)
            return v
        if kind == "str":
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                self._fail(where, value)
            return value
        if not isinstance(value, (list, tuple)):
            self._fail(where, value)
        if kind == "matrix":
            n = self.length
            if len(value) != n or any(not isinstance(r, (list, tuple)) or len(r) != n
                                      for r in value):
                self._fail(where, value)
            rows = tuple(tuple(self._number(x, False) for x in r) for r in value)
            if any(x is None for r in rows for x in r):
                self._fail(where, value)
            return rows
        if (self.length is not None and len(value) != self.length) or len(value) < self.min_length:
            self._fail(where, value)
        if self.unique and len(set(value)) != len(value):
            self._fail(where, value)
        if kind == "strs":
            if any(not isinstance(v, str) or (self.choices and v not in self.choices)
                   for v in value):
                self._fail(where, value)
            return tuple(value)
        items = tuple(self._number(v, kind == "ints") for v in value)
        if any(v is None for v in items):
            self._fail(where, value)
        return items


def _kind_of(default) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, tuple) and default and all(isinstance(r, tuple) for r in default):
        return "matrix"
    if isinstance(default, tuple) and default and all(isinstance(v, str) for v in default):
        return "strs"
    if isinstance(default, tuple):
        return "floats"
    raise TypeError(f"no option kind for a default of type {type(default).__name__}")


def option(default, *, kind: str | None = None, lo=None, hi=None, lo_open: bool = False,
           hi_open: bool = False, choices=None, length: int | None = None,
           min_length: int = 1, unique: bool = False, parse=None, any_length: bool = False):
    """A dataclass field for one key: its default and what it allows.

    The kind follows the default (bool, int, float, str, a tuple of numbers, of strings, or of
    tuples: a square matrix) unless ``kind`` names one. ``lo``/``hi`` bound a number or every
    entry of a list (closed unless ``lo_open``/``hi_open``); ``choices`` lists the allowed
    strings; a list has the default's length unless ``any_length`` (then at least
    ``min_length`` entries) or ``length`` is given.
    """
    kind = kind or _kind_of(default)
    if kind not in _KINDS:
        raise ValueError(f"unknown option kind {kind!r}")
    if kind in ("floats", "ints", "strs", "matrix") and length is None and not any_length:
        length = len(default)
    spec = KeySpec(kind=kind, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                   choices=tuple(choices) if choices is not None else None, length=length,
                   min_length=min_length, unique=unique, parse=parse)
    if isinstance(default, dict):
        return field(default_factory=lambda: dict(default), metadata={"spec": spec})
    return field(default=default, metadata={"spec": spec})


def auto_option(default=AUTO, *, kind: str, **allows):
    """A field for a key that takes ``"auto"`` (its value follows from the data; see the
    consumer of the key) or a value of ``kind`` with what :func:`option` ``allows``."""
    if kind in ("floats", "ints", "strs", "matrix") and "length" not in allows:
        allows["any_length"] = True
    inner = option(None, kind=kind, **allows).metadata["spec"]

    def parse(value, where):
        if value == AUTO:
            return AUTO
        try:
            return inner.coerce(value, where)
        except ConfigError:
            raise ConfigError(f"{where} must be \"auto\" or {inner.allowed()}, "
                              f"got {value!r}") from None

    return option(default, kind="custom", parse=parse)


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Options:
    """Base of the options of one configuration table (see the module docstring)."""

    #: the table's name in the configuration file
    TABLE: ClassVar[str] = ""
    #: keys that moved (old key -> where it is now), named when an old key is refused
    MOVED: ClassVar[dict] = {}

    def __post_init__(self):
        for f in fields(self):
            spec = f.metadata.get("spec")
            if spec is not None:
                object.__setattr__(self, f.name,
                                   spec.coerce(getattr(self, f.name), self.where(f.name)))
        self.check()

    @classmethod
    def where(cls, key: str) -> str:
        """``"[table] key"``, how messages name a key."""
        return f"[{cls.TABLE}] {key}"

    def check(self) -> None:
        """Checks between keys; raise :class:`ConfigError` (tables that need them override)."""

    @classmethod
    def keys(cls) -> list[str]:
        """The table's keys, in declaration order."""
        return [f.name for f in fields(cls) if f.init]

    @classmethod
    def from_table(cls, table):
        """The options of one parsed table (``None``: every default)."""
        if table is None:
            table = {}
        if not isinstance(table, dict):
            raise ConfigError(f"[{cls.TABLE}] must be a table, got {table!r}")
        known = cls.keys()
        for key in table:
            if key in known:
                continue
            if key in cls.MOVED:
                raise ConfigError(f"[{cls.TABLE}] {key}: unknown key; it is now "
                                  f"{cls.MOVED[key]}")
            near = difflib.get_close_matches(str(key), known + list(cls.MOVED), n=1)
            hint = (f"did you mean {cls.MOVED.get(near[0], near[0])}?" if near
                    else f"known keys: {', '.join(known)}")
            raise ConfigError(f"[{cls.TABLE}] {key}: unknown key ({hint})")
        return cls(**table)

    @classmethod
    def from_config(cls, cfg: dict):
        """The options of the table ``TABLE`` of a whole parsed configuration."""
        return cls.from_table(cfg.get(cls.TABLE))

    def as_dict(self) -> dict:
        """Key -> value with lists for tuples (what TOML and JSON hold)."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.init}
