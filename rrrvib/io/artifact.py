"""Read and write stage artifacts (HDF5) with schema validation.

An artifact's content is a nested ``dict``: a key maps to a :class:`numpy.ndarray` (a dataset),
a ``str`` (a scalar string dataset) or a ``dict`` (a group). The key ``"@attrs"`` in any dict
holds that group's attributes. The schema of each stage is in :mod:`rrrvib.io.schema`.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..axes import AXES
from ..errors import DataFormatError
from . import budget
from .atomic import atomic_path, write_failure
from .budget import GB
from .regular import check_regular
from .provenance import (FORMAT_VERSION, check_unchanged, check_upstream, file_snapshot,
                         prefetch_sha256, prefetch_upstream, provenance_attrs)
from .schema import SCHEMAS, Field, Unloaded, schema_of

_COMPRESS_MIN_BYTES = 1 << 20
_ALWAYS_LOAD_BYTES = 1 << 16  # datasets below this size are loaded even by a partial read


class NotLoadedError(DataFormatError, LookupError):
    """A dataset a partial read left on disk was asked for."""


@dataclass
class Artifact:
    """A loaded artifact: root attributes and the nested content dict."""

    path: Path
    attrs: dict
    data: dict = field(repr=False)
    #: the file's identity when it was read (:func:`~rrrvib.io.provenance.file_snapshot`)
    snapshot: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def stage(self) -> str:
        return self.attrs["stage"]

    @property
    def config_text(self) -> str:
        return self.attrs["config_toml"]

    def get(self, key: str):
        """Dataset, group or attribute by ``/``-separated path (``"frf/H"``, ``"filter/@order"``)."""
        node = self.data
        for part in key.strip("/").split("/"):
            if part.startswith("@"):
                return node["@attrs"][part[1:]]
            node = node[part]
        if isinstance(node, Unloaded):
            raise NotLoadedError(f"{self.path}: dataset '{key}' was not loaded "
                                 "(read_artifact only=)")
        return node


@dataclass(frozen=True)
class Copied(Unloaded):
    """A dataset that :func:`write_artifact` copies as stored (chunks, filters) from ``source``."""

    source: str = ""
    name: str = ""


def _worth_compressing(arr: np.ndarray, sample_bytes: int = 1 << 20) -> bool:
    """Whether gzip (level 1, byte shuffle) shrinks a sample of ``arr`` below 80 %.

    Measured signals and FRFs are mostly noise in their low bytes and shrink by 10-20 % at a
    cost of ~30 MB/s; encoder counts and zero-padded channels shrink 2-4x and are compressed.
    """
    raw = np.ascontiguousarray(arr).reshape(-1).view(np.uint8)[:sample_bytes]
    size = arr.dtype.itemsize // 2 if arr.dtype.kind == "c" else arr.dtype.itemsize
    if size <= 1 or raw.size < size:
        return True
    shuffled = raw[:raw.size // size * size].reshape(-1, size).T.tobytes()
    return len(zlib.compress(shuffled, 1)) < 0.8 * len(shuffled)


def _write_tree(group: h5py.Group, tree: dict) -> None:
    for key, value in tree.items():
        if key == "@attrs":
            for name, attr in value.items():
                group.attrs[name] = attr
        elif isinstance(value, dict):
            _write_tree(group.create_group(key), value)
        elif isinstance(value, str):
            group.create_dataset(key, data=value, dtype=h5py.string_dtype())
        elif isinstance(value, Copied):  # HDF5 object copy: no decompression, no re-encoding
            with h5py.File(value.source, "r") as src:
                src.copy(src[value.name], group, name=key)
        else:
            arr = np.asarray(value)
            if arr.dtype.kind == "U":
                group.create_dataset(key, data=arr.astype(object), dtype=h5py.string_dtype())
            elif arr.nbytes >= _COMPRESS_MIN_BYTES and _worth_compressing(arr):
                group.create_dataset(key, data=arr, compression="gzip", compression_opts=1,
                                     shuffle=True, chunks=True)
            else:
                group.create_dataset(key, data=arr)


def write_artifact(path, stage: str, data: dict, *, config_text: str, seed: int,
                   inputs: dict | None = None, force: bool = False) -> Path:
    """Validate ``data`` against the stage schema and write it atomically to ``path``."""
    validate_tree(data, stage, source=f"{path} (being written)")
    inputs = inputs or {}
    paths = {k: Path(v.path if isinstance(v, Artifact) else v) for k, v in inputs.items()}
    snapshots = {k: v.snapshot for k, v in inputs.items() if isinstance(v, Artifact)}
    attrs = provenance_attrs(stage, config_text, seed, paths, snapshots)
    with atomic_path(path, force, inputs=list(paths.values())) as tmp:
        failed = None
        try:
            with h5py.File(tmp, "w", libver="latest") as fh:  # metadata checksums
                for name, val in attrs.items():
                    fh.attrs[name] = val
                _write_tree(fh, data)
        except (OSError, RuntimeError) as exc:  # disk full, quota, I/O error: the old output
            failed = write_failure(path, exc)   # stays (h5py's flush and close raise RuntimeError)
        # copied datasets come from the input as it was read (and an input removed under a
        # file-to-file copy is reported as such, not as a write error)
        for name, p in paths.items():
            check_unchanged(name, p, snapshots.get(name))
        if failed is not None:
            raise failed
    return Path(path)


def _wanted(name: str, only) -> bool:
    return only is None or any(name == k or name.startswith(k + "/") for k in only)


#: largest expansion of a dataset's stored bytes (deflate's limit is about 1032:1)
_MAX_EXPANSION = 1100
#: slack for small datasets whose header and fill value outweigh their data [bytes]
_EXPANSION_SLACK_BYTES = 1 << 20
#: deepest group nesting read (rrrvib writes at most 4 levels)
_MAX_DEPTH = 16


@dataclass
class _Walk:
    """What a read has met so far: object addresses (a hard link back to a group makes a
    cycle), the bytes loaded against ``limit_bytes``."""

    limit_bytes: float
    seen: set = field(default_factory=set)
    loaded_bytes: int = 0


def _check_link(group: h5py.Group, key: str, name: str) -> None:
    link = group.get(key, getlink=True)
    if isinstance(link, h5py.ExternalLink):
        raise DataFormatError(f"'{name}' is an external link to {link.filename}:{link.path}; "
                              "inputs must hold their data (its hash would not cover it)")
    if isinstance(link, h5py.SoftLink):
        raise DataFormatError(f"'{name}' is a soft link to {link.path}; rrrvib files hold "
                              "no links")
    if not isinstance(link, h5py.HardLink):
        raise DataFormatError(f"'{name}' is a {type(link).__name__}; rrrvib files hold no links")


def _check_declared(item: h5py.Dataset, name: str, walk: _Walk, load: bool) -> None:
    """A dataset's declared size is bounded by what the file stores of it and by the budget."""
    stored = item.id.get_storage_size()
    if item.nbytes > _MAX_EXPANSION * stored + _EXPANSION_SLACK_BYTES:
        raise DataFormatError(f"dataset '{name}' declares {item.shape} {item.dtype} "
                              f"({item.nbytes} bytes) but the file stores {stored} bytes of it")
    if load:
        walk.loaded_bytes += item.nbytes
        if walk.loaded_bytes > walk.limit_bytes:
            raise DataFormatError(f"loading '{name}' needs {walk.loaded_bytes / GB:.3g} GB, "
                                  f"limit {walk.limit_bytes / GB:g} GB ({budget.KEY})")


def _read_tree(group: h5py.Group, only=None, walk: _Walk | None = None, depth: int = 0) -> dict:
    walk = walk or _Walk(budget.DEFAULT_LIMIT_GB * GB)
    if depth > _MAX_DEPTH:
        raise DataFormatError(f"group '{group.name}' is nested deeper than {_MAX_DEPTH} levels")
    out: dict = {"@attrs": {k: _attr(v) for k, v in group.attrs.items()}}
    for key in group:
        name = f"{group.name.rstrip('/')}/{key}"
        _check_link(group, key, name)
        item = group.get(key)
        if item is None:  # a damaged or dangling link
            raise DataFormatError(f"object '{name}' cannot be opened")
        addr = h5py.h5o.get_info(item.id).addr
        if addr in walk.seen or addr == h5py.h5o.get_info(group.file["/"].id).addr:
            raise DataFormatError(f"object '{name}' is linked more than once (a hard-link "
                                  "cycle or a shared object); rrrvib files hold each once")
        walk.seen.add(addr)
        if isinstance(item, h5py.Group):
            out[key] = _read_tree(item, only, walk, depth + 1)
        elif not isinstance(item, h5py.Dataset):
            raise DataFormatError(f"object '{name}' is a {type(item).__name__}, not a dataset")
        elif item.dtype.kind == "O" or h5py.check_string_dtype(item.dtype) is not None:
            _check_declared(item, name, walk, True)
            val = item.asstr()[()]
            out[key] = val if isinstance(val, str) else np.asarray(val, dtype=str)
        elif item.nbytes >= _ALWAYS_LOAD_BYTES and not _wanted(name.lstrip("/"), only):
            _check_declared(item, name, walk, False)
            out[key] = Unloaded(tuple(item.shape), item.dtype)
        else:
            _check_declared(item, name, walk, True)
            out[key] = item[()]
    return out


def _attr(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def root_attrs(path) -> dict:
    """The root attributes (provenance) of an artifact this process wrote, without its data."""
    with h5py.File(path, "r") as fh:
        return {k: _attr(v) for k, v in fh.attrs.items()}


def file_stage(path) -> str:
    """The stage of the rrrvib file at ``path`` (its root attribute ``stage``).

    Raises
    ------
    DataFormatError
        No such file, not HDF5, or no ``stage`` attribute naming a known stage.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(f"{path}: " + ("is a directory, expected an HDF5 file"
                                             if path.is_dir() else "file not found"))
    try:
        if not h5py.is_hdf5(path):
            raise DataFormatError(f"{path}: not an HDF5 file")
        with h5py.File(path, "r") as fh:
            stage = _attr(fh.attrs.get("stage"))
    except OSError as exc:
        raise DataFormatError(f"{path}: unreadable HDF5 content: {exc}") from None
    if not isinstance(stage, str) or stage not in SCHEMAS:
        raise DataFormatError(f"{path}: not an rrrvib stage file (root attribute 'stage' is "
                              f"{stage!r}; expected one of {', '.join(SCHEMAS)})")
    return stage


def read_artifact(path, stage: str, *, check_provenance: bool = True, only=None) -> Artifact:
    """Open, load and validate an artifact of ``stage``.

    ``only``, if given, names the datasets (or groups, ``"excite/force_3_n"``, ``"frf"``) to
    load; other large datasets are checked against the schema by shape and dtype and left on
    disk (:class:`~rrrvib.io.schema.Unloaded`). The file's own hash and those of its recorded
    inputs are computed in the background meanwhile. Raises :class:`DataFormatError` naming
    the file and the field on any problem.
    """
    path = Path(path)
    try:
        check_regular(path, "input")
    except FileNotFoundError:
        raise DataFormatError(f"{path}: file not found") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    snapshot = file_snapshot(path)
    try:
        if not h5py.is_hdf5(path):
            raise DataFormatError(f"{path}: not an HDF5 file")
        with h5py.File(path, "r") as fh:
            attrs = {k: _attr(v) for k, v in fh.attrs.items()}
            _check_root(path, attrs, stage)
            prefetch_sha256(path)  # the next stage records it as its input
            if check_provenance:
                prefetch_upstream(attrs)
            data = _read_tree(fh, None if only is None else tuple(k.strip("/") for k in only))
    except DataFormatError as exc:
        text = str(exc)
        raise DataFormatError(text if text.startswith(f"{path}:") else f"{path}: {text}") from None
    except MemoryError:
        raise DataFormatError(f"{path}: unreadable HDF5 content: too large to load") from None
    except Exception as exc:  # noqa: BLE001 - a damaged file fails inside h5py in many ways
        text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: unreadable HDF5 content: {text}") from None
    validate_tree(data, stage, source=str(path))
    if check_provenance:
        check_upstream(path, attrs)
    return Artifact(path, attrs, data, snapshot=snapshot)


#: stage of an artifact -> the commands that write one (named when a command is given the
#: output of another stage)
MADE_BY = {"excite": ("excite", "import"), "identify": ("identify",), "synth": ("synth",),
           "validate": ("validate",)}


def _made_by(stage: str) -> str:
    commands = " or ".join(f"rrrvib {c}" for c in MADE_BY.get(stage, ()))
    return f"{commands} makes one" if commands else f"no rrrvib command makes '{stage}'"


def _check_root(path, attrs: dict, stage: str) -> None:
    found = attrs.get("stage")
    if found is None:
        raise DataFormatError(f"{path}: missing attribute 'stage' (not an rrrvib artifact)")
    if not isinstance(found, str):
        raise DataFormatError(f"{path}: attribute 'stage' must be text, got {type(found).__name__}")
    if found != stage:
        raise DataFormatError(f"{path}: is a '{found}' artifact, expected '{stage}': "
                              f"{_made_by(stage)}")
    version = attrs.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int) or version != FORMAT_VERSION:
        raise DataFormatError(
            f"{path}: attribute 'format_version' is {version!r}, this rrrvib reads {FORMAT_VERSION}")
    for name in ("config_toml", "seed", "rrrvib_version", "created_utc", "inputs_sha256"):
        if name not in attrs:
            raise DataFormatError(f"{path}: missing attribute '{name}'")
    if not isinstance(attrs["config_toml"], str):
        raise DataFormatError(f"{path}: attribute 'config_toml' must be text")


def _lookup(tree: dict, key: str):
    node = tree
    for part in key.split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def validate_tree(tree: dict, stage: str, source: str) -> None:
    """Check ``tree`` against ``SCHEMAS[stage]``; raise :class:`DataFormatError` on the first problem."""
    schema = schema_of(stage, tree)
    axes = _lookup(tree, schema.axes_key) if schema.axes_key else None
    if schema.axes_key:
        if axes is None:
            raise DataFormatError(f"{source}: missing dataset '{schema.axes_key}'")
        axes = [str(a) for a in np.atleast_1d(axes)]
        if schema.loops_key and _lookup(tree, schema.loops_key) is not None:
            if (not axes or len(set(axes)) != len(axes)
                    or any(not a or "/" in a or a.startswith("@") for a in axes)):
                raise DataFormatError(f"{source}: dataset '{schema.axes_key}' must list distinct "
                                      "loop names (non-empty, without '/' or a leading '@')")
        elif not axes or any(a not in AXES for a in axes):
            raise DataFormatError(f"{source}: dataset '{schema.axes_key}' must list axes from x, y, z")
    for fld in schema.fields:
        keys = [fld.path.format(axis=a) for a in axes] if "{axis}" in fld.path else [fld.path]
        for key in keys:
            _check_field(source, key, _lookup(tree, key), fld)
    if schema.check is not None:
        schema.check(tree, source)


def _check_field(source: str, key: str, value, fld: Field) -> None:
    if value is None or isinstance(value, dict):
        raise DataFormatError(f"{source}: missing dataset '{key}'")
    if isinstance(value, Unloaded):  # left on disk: dtype and rank only
        if fld.kind == "str" or value.dtype.kind not in fld.kind:
            raise DataFormatError(
                f"{source}: dataset '{key}' has dtype {value.dtype}, expected kind '{fld.kind}'")
        if fld.ndim is not None and len(value.shape) != fld.ndim:
            raise DataFormatError(f"{source}: dataset '{key}' has shape {value.shape}, "
                                  f"expected {fld.ndim} dimension(s)")
        return
    if fld.kind == "str":
        if not isinstance(value, (str, np.ndarray)) or (
                isinstance(value, np.ndarray) and value.dtype.kind not in "UO"):
            raise DataFormatError(f"{source}: dataset '{key}' must be text")
        return
    arr = np.asarray(value)
    if arr.dtype.kind not in fld.kind:
        raise DataFormatError(
            f"{source}: dataset '{key}' has dtype {arr.dtype}, expected kind '{fld.kind}'")
    if fld.ndim is not None and arr.ndim != fld.ndim:
        raise DataFormatError(
            f"{source}: dataset '{key}' has shape {arr.shape}, expected {fld.ndim} dimension(s)")
    if fld.finite and arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
        raise DataFormatError(f"{source}: dataset '{key}' contains NaN or Inf")
