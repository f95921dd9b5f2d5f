"""Files a stage writes beside its HDF5 output: figures, exports, reports, summaries.

Each is written atomically (a temporary file in the same directory, then a rename), so a
reader never sees a truncated figure or export. They follow the main output's rule: checked
(:func:`check_by_products`) and their directory prepared before the stage computes anything,
replaced only with ``--force``, and created exclusively: a by-product checked without
``force`` is renamed into place only if no file of its name appeared meanwhile (another command
racing on the same directory keeps its file; this one reports "output exists"). A by-product
that fails after the stage's main file is complete is reported as a warning, not as a failure
of the stage. A file written here that no stage checked (a figure saved from Python) is
replaced, as ``savefig`` would.
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from pathlib import Path

from ..errors import OutputError, RrrvibError
from .atomic import atomic_path, check_output, commit_lock

__all__ = ["prepare_dir", "remove_created_dirs", "check_by_products", "by_product",
           "may_replace", "write_text", "write_json", "write_bytes", "save_figure"]


#: directories :func:`prepare_dir` created in this command (removed again, if still empty,
#: when the command fails: see :func:`remove_created_dirs`)
created_dirs: list[Path] = []

#: by-products checked by :func:`check_by_products` and not written yet -> whether they may
#: replace an existing file (the command's ``--force``)
_checked: dict[str, bool] = {}


def _key(path) -> str:
    return os.path.abspath(path)


def may_replace(path) -> bool:
    """Whether writing the by-product ``path`` now may replace a file of that name: the
    ``force`` it was checked with (:func:`check_by_products`; the check holds for one write),
    ``True`` if no stage checked it."""
    return _checked.pop(_key(path), True)


def prepare_dir(path, what: str = "output") -> Path:
    """Create the directory ``path`` (parents must exist); a clear error if it cannot be one."""
    path = Path(path)
    with commit_lock:  # as atomic's temporaries: none created after an interrupt's clean-up
        existed = path.is_dir()
        try:
            path.mkdir(exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{path}: cannot create the {what} directory: "
                              f"{exc.strerror or exc}") from None
        if not existed:
            created_dirs.append(path)
    return path


def remove_created_dirs() -> None:
    """Remove the directories this command created that are still empty (after a failure)."""
    while created_dirs:
        with contextlib.suppress(OSError):
            created_dirs.pop().rmdir()


def forget_checks() -> None:
    """Forget the by-products checked so far (start of a command)."""
    _checked.clear()


def check_by_products(paths, force: bool, inputs=()) -> None:
    """Refuse, before the stage computes, by-products it could not write or must not replace:
    the same rule as for the main output (:func:`~rrrvib.io.atomic.check_output`): an
    existing one only with ``force``, never a directory, device or FIFO, never an input."""
    for path in paths:
        if Path(path).parent.is_dir():  # a directory still to be made holds nothing to replace
            check_output(path, force, inputs)
        _checked[_key(path)] = bool(force)


@contextlib.contextmanager
def by_product(what):
    """Turn a failure while writing ``what`` into a one-line warning."""
    try:
        yield
    except (OSError, ValueError, RuntimeError, RrrvibError) as exc:
        text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
        warnings.warn(f"{what}: not written: {text}", RuntimeWarning, stacklevel=3)


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to the by-product ``path`` atomically, under its rule (:func:`may_replace`)."""
    with atomic_path(path, force=may_replace(path)) as tmp:
        Path(tmp).write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(path, obj, **kwargs) -> Path:
    return write_text(path, json.dumps(obj, **kwargs) + "\n")


def save_figure(fig, path, dpi: int = 110) -> Path:
    """``fig.savefig`` to ``path`` (PNG) through a temporary file; closes nothing."""
    with atomic_path(path, force=may_replace(path)) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    return Path(path)
