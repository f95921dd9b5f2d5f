"""The record files ``rrrvib import`` reads, each into one :class:`Table`.

=================================  ========================================================
file                               what it holds
=================================  ========================================================
``.csv`` ``.txt`` ``.dat`` ``.asc``  plain text: comma, semicolon, tab or whitespace separated;
                                   ``#`` / ``%`` comment lines and blank lines skipped; CRLF
                                   or LF; an optional UTF-8 byte-order mark; an optional
                                   header line (a first line that is not all numbers)
``.mat`` (v5)                      MATLAB variables (``scipy.io.loadmat``)
``.mat`` (v7.3)                    MATLAB variables in HDF5 (column-major: transposed back)
``.npy``                           one 2-D array, samples x columns
``.npz``                           named arrays
=================================  ========================================================

A :class:`Table` has named ``variables`` (every array of a ``.mat`` / ``.npz`` as stored, the
columns of a text file with a header) and, where the file has one, a ``matrix`` (samples x
columns) with its column ``names`` when the file gives them (a header line, a ``columns``
variable of strings).

Every reader first checks that the file is a regular file and that what it declares fits the
memory budget (:mod:`rrrvib.io.budget`): the arrays a ``.npy`` / ``.npz`` / v7.3 ``.mat``
declares (from their headers, before anything is decompressed), the parsed text of a text
file, at most deflate's expansion of a v5 ``.mat``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataFormatError
from ..io import budget
from ..io.budget import GB
from ..io.regular import check_regular

__all__ = ["TEXT_SUFFIXES", "SUFFIXES", "Table", "read_table", "read_columns", "named_columns",
           "float_column"]

TEXT_SUFFIXES = (".csv", ".txt", ".dat", ".asc")
SUFFIXES = TEXT_SUFFIXES + (".mat", ".npy", ".npz")

#: memory a text file takes once parsed, per byte of file (Python strings in lists)
_TEXT_BYTES_PER_BYTE = 40
#: largest expansion of zlib-compressed data (deflate's limit is about 1032:1)
_ZLIB_MAX_RATIO = 1100
#: slack for small HDF5 datasets whose header outweighs their data [bytes]
_HDF5_SLACK_BYTES = 1 << 20
_COMMENT = ("#", "%")
#: largest name in a v7.3 cell array of names [bytes]
_MAX_NAME_BYTES = 1 << 16
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^[+-]?(nan|inf|infinity)$",
                     re.IGNORECASE)


@dataclass
class Table:
    """What one record file holds.

    Attributes
    ----------
    path : pathlib.Path
    variables : dict of str to numpy.ndarray
        Named arrays as stored (text with a header: its columns).
    matrix : numpy.ndarray or None
        (n_samples, n_columns) when the file is one table of numbers.
    names : list of str or None
        The matrix's column names, when the file gives them.
    lines : numpy.ndarray or None
        Text files: the 1-based line number of each matrix row.

    Text files also keep their numbers as printed (``_tokens``: the flat list and the row
    width) for :meth:`precision`.
    """

    path: Path
    variables: dict = field(default_factory=dict)
    matrix: np.ndarray | None = None
    names: list | None = None
    lines: np.ndarray | None = None
    _tokens: tuple | None = field(default=None, repr=False)

    def precision(self, column: int) -> tuple[int, int, bool] | None:
        """Text files: how matrix column ``column`` is printed: ``(significant digits,
        decimal places, fixed)`` -- the most digits and places any of its numbers shows, and
        whether it is fixed-point (``%.4f``: some number ends in a zero after the point);
        ``None`` for binary files."""
        if self._tokens is None:
            return None
        flat, width = self._tokens
        digits = places = 0
        fixed = False
        for tok in flat[column::width]:
            d, p, z = _printed_precision(tok)
            if d > digits:
                digits = d
            if p > places:
                places = p
            fixed = fixed or z
        return digits, places, fixed


def _printed_precision(token: str) -> tuple[int, int, bool]:
    """Significant digits, decimal places (after the exponent) and a trailing zero after the
    point, of a number as printed."""
    s = token.lstrip("+-")
    exp = 0
    if "e" in s or "E" in s:
        s, _, e = s.lower().partition("e")
        try:
            exp = int(e)
        except ValueError:
            exp = 0
    whole, _, frac = s.partition(".")
    return len((whole + frac).lstrip("0")), len(frac) - exp, not exp and frac[-1:] == "0"


def _check_size(path: Path, need_bytes: float, limit_bytes: float, what: str) -> None:
    if need_bytes > limit_bytes:
        raise DataFormatError(f"{path}: {what} needs {need_bytes / GB:.3g} GB, limit "
                              f"{limit_bytes / GB:g} GB ({budget.KEY})")


def _npy_header(fh, path: Path, name: str) -> tuple[tuple, np.dtype]:
    """Shape and dtype a ``.npy`` stream declares (read before anything is allocated)."""
    from numpy.lib import format as npy

    try:
        version = npy.read_magic(fh)
        shape, _, dtype = (npy.read_array_header_1_0(fh) if version == (1, 0)
                           else npy.read_array_header_2_0(fh))
    except ValueError as exc:
        raise DataFormatError(f"{path}: {name}: not a .npy array: {exc}") from None
    return shape, dtype


def _check_npy(path: Path, limit_bytes: float) -> None:
    """A ``.npy`` file declares no more data than it holds, and that fits the budget."""
    with open(path, "rb") as fh:
        shape, dtype = _npy_header(fh, path, path.name)
        stored = os.fstat(fh.fileno()).st_size - fh.tell()
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if declared > stored:
        raise DataFormatError(f"{path}: declares a {shape} {dtype} array ({declared} bytes) "
                              f"but holds {stored} bytes")
    _check_size(path, declared, limit_bytes, "the record")


def _check_npz(path: Path, limit_bytes: float) -> None:
    """The arrays of a ``.npz`` archive, from its zip directory and each member's ``.npy``
    header, before any is decompressed: each declares no more than its member holds, and
    together they fit the budget (a zip bomb is refused here)."""
    import zipfile

    total = 0
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            total += info.file_size
            _check_size(path, total, limit_bytes, "the archive, decompressed,")
            if not info.filename.endswith(".npy"):
                continue
            with zf.open(info) as fh:
                shape, dtype = _npy_header(fh, path, info.filename)
            declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
            if declared > info.file_size:
                raise DataFormatError(f"{path}: {info.filename} declares a {shape} {dtype} "
                                      f"array ({declared} bytes) but holds {info.file_size}")


# --- text -------------------------------------------------------------------------------------

def _split(line: str, sep: str | None) -> list[str]:
    return [c.strip() for c in line.split(sep)] if sep else line.split()


def _separator(line: str) -> str | None:
    for sep in (",", ";", "\t"):
        if sep in line:
            return sep
    return None  # runs of spaces


def _read_text(path: Path) -> Table:
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark (spreadsheet exports) is dropped
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{path}: not UTF-8 text (byte {exc.start}); save it as UTF-8 "
                              "or plain ASCII") from None
    if "\x00" in text:
        raise DataFormatError(f"{path}: holds NUL bytes: not a text table")
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):  # LF, CRLF or CR
        s = line.strip().lstrip("\ufeff")
        if s and not s.startswith(_COMMENT):
            rows.append((lineno, s))
    if not rows:
        raise DataFormatError(f"{path}: no data lines (only blank or #/% comment lines)")
    sep = _separator(rows[0][1] if len(rows) == 1 else rows[1][1])
    first = _split(rows[0][1], sep)
    header = None
    if not all(_NUMBER.match(c) for c in first):
        header = first
        seen = set()
        for name in header:
            if name in seen:
                raise DataFormatError(f"{path}: column {name!r} appears twice in the header")
            seen.add(name)
        rows = rows[1:]
    width = len(header) if header is not None else len(first)
    if not rows:
        raise DataFormatError(f"{path}: a header line and no data")
    body = "\n".join(line for _, line in rows)
    flat = (body.replace(sep, " ") if sep else body).split()
    data = None
    if len(flat) == width * len(rows) and (sep is None or body.count(sep) ==
                                           (width - 1) * len(rows)):
        try:
            data = np.array(flat, dtype=float).reshape(len(rows), width)
        except ValueError:
            data = None
    if data is None:  # find the line to name
        _text_problem(path, rows, sep, width, header)
    lines = np.array([lineno for lineno, _ in rows])
    table = Table(path, matrix=data, names=header, lines=lines, _tokens=(flat, width))
    if header is not None:
        table.variables = {name: data[:, i] for i, name in enumerate(header)}
    return table


def _text_problem(path: Path, rows: list, sep: str | None, width: int, header) -> None:
    """Raise the message naming the first line of a text table that does not parse."""
    for lineno, line in rows:
        row = _split(line, sep)
        if len(row) != width:
            what = f"header has {width}" if header is not None else \
                f"line {rows[0][0]} has {width}"
            raise DataFormatError(f"{path}: line {lineno} has {len(row)} fields, {what}")
        for j, tok in enumerate(row):
            if not _NUMBER.match(tok):
                col = repr(header[j]) if header is not None else f"column {j + 1}"
                raise DataFormatError(f"{path}: non-numeric value {tok[:40]!r} at line "
                                      f"{lineno}, {col}")
    raise DataFormatError(f"{path}: non-numeric value")


# --- MATLAB -----------------------------------------------------------------------------------

def _strings(value) -> list[str] | None:
    """A cell array / string array / char matrix of names as a list of str, else None."""
    arr = np.asarray(value)
    if arr.dtype.kind == "U":
        return [str(s).strip() for s in arr.ravel()] if arr.ndim <= 1 else \
            ["".join(r).strip() for r in arr.reshape(arr.shape[0], -1)]
    if arr.dtype.kind == "O" and all(isinstance(v, str) or (isinstance(v, np.ndarray)
                                                            and v.dtype.kind == "U")
                                     for v in arr.ravel()):
        return [str(np.asarray(v).item() if np.ndim(v) == 0 else "".join(np.ravel(v))).strip()
                for v in arr.ravel()]
    return None


def _read_mat5(path: Path) -> dict:
    from scipy.io import loadmat

    raw = loadmat(path, squeeze_me=True)
    return {k: v for k, v in raw.items() if not k.startswith("__")}


def _read_mat73(path: Path, limit_bytes: float) -> dict:
    """The root variables of a MATLAB v7.3 file (HDF5), transposed back to MATLAB's shape.

    Links other than hard links are refused, and every dataset declares no more than the file
    stores of it (times deflate's expansion) and all together fit ``limit_bytes``.
    """
    import h5py

    out: dict = {}
    total = 0
    with h5py.File(path, "r") as fh:
        for key in fh:
            link = fh.get(key, getlink=True)
            if not isinstance(link, h5py.HardLink):
                kind = {"ExternalLink": "an external link", "SoftLink": "a soft link"}.get(
                    type(link).__name__, "a link")
                raise DataFormatError(f"{path}: variable '{key}' is {kind}; a record must hold "
                                      "its data")
            item = fh.get(key)
            if not isinstance(item, h5py.Dataset) or key.startswith("#"):
                continue  # structs, cell contents (#refs#), subsystem data
            stored = item.id.get_storage_size()
            if item.nbytes > _ZLIB_MAX_RATIO * stored + _HDF5_SLACK_BYTES:
                raise DataFormatError(f"{path}: variable '{key}' declares {item.shape} "
                                      f"{item.dtype} but the file stores {stored} bytes of it")
            total += item.nbytes
            _check_size(path, total, limit_bytes, "the variables")
            cls = item.attrs.get("MATLAB_class", b"double")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if item.dtype.kind == "O" or cls == "cell":
                names = []
                for ref in np.asarray(item[()]).T.ravel():
                    cell = fh[ref]
                    if not isinstance(cell, h5py.Dataset) or cell.nbytes > _MAX_NAME_BYTES:
                        raise DataFormatError(f"{path}: variable '{key}' is not a cell array "
                                              "of names")
                    names.append("".join(chr(c) for c in np.asarray(cell[()]).ravel()))
                out[key] = np.array(names)
                continue
            value = np.asarray(item[()]).T  # MATLAB is column-major
            if cls == "char":
                out[key] = np.array(["".join(chr(c) for c in row).strip()
                                     for row in np.atleast_2d(value)])
            elif item.dtype.names and {"real", "imag"} <= set(item.dtype.names):
                out[key] = np.squeeze(value["real"] + 1j * value["imag"])
            else:
                out[key] = np.squeeze(value)
    return out


def _is_hdf5(path: Path) -> bool:
    import h5py

    return bool(h5py.is_hdf5(path))


# --- all formats ------------------------------------------------------------------------------

def _matrix_of(table: Table, matrix: str | None) -> None:
    """Find the matrix among a ``.mat`` / ``.npz`` file's variables: the one named ``matrix``,
    else the only 2-D numeric array with at least two columns; its names from a ``columns``
    variable of strings."""
    names = _strings(table.variables["columns"]) if "columns" in table.variables else None
    if matrix is not None:
        if matrix not in table.variables:
            raise DataFormatError(f"{table.path}: no variable '{matrix}' (matrix = {matrix!r}; "
                                  f"have {', '.join(sorted(table.variables)) or 'none'})")
        candidates = [matrix]
    else:
        candidates = [k for k, v in table.variables.items()
                      if np.ndim(v) == 2 and min(np.shape(v)) > 1
                      and np.asarray(v).dtype.kind in "fiub"]
    if len(candidates) != 1:
        return
    arr = np.asarray(table.variables[candidates[0]])
    if arr.ndim != 2 or arr.dtype.kind not in "fiub":
        raise DataFormatError(f"{table.path}: variable '{candidates[0]}' is not a 2-D numeric "
                              f"matrix (shape {arr.shape}, dtype {arr.dtype})")
    k = len(names) if names else None
    if (k == arr.shape[0] and k != arr.shape[1]) or (k is None and arr.shape[0] < arr.shape[1]):
        arr = arr.T  # channels stored as rows
    table.matrix = arr
    table.names = names if names and len(names) == arr.shape[1] else None


def read_table(path, *, matrix: str | None = None,
               limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> Table:
    """Read the record file ``path`` (any of :data:`SUFFIXES`) into a :class:`Table`.

    Parameters
    ----------
    path : path-like
    matrix : str, optional
        ``.mat`` / ``.npz``: the variable that holds the samples x columns matrix (default:
        the only 2-D array with two columns or more, if there is one).
    limit_bytes : float
        Memory budget of the read [bytes].

    Raises
    ------
    DataFormatError
        One line naming the file: not found, not a regular file, a type not in
        :data:`SUFFIXES`, over the budget, unreadable.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        size = check_regular(path, "record file").st_size
    except FileNotFoundError:
        raise DataFormatError(f"{path}: file not found") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if suffix not in SUFFIXES:
        raise DataFormatError(f"{path}: unsupported file type '{suffix}' (use "
                              f"{', '.join(SUFFIXES[:-1])} or {SUFFIXES[-1]})")
    try:
        if suffix in TEXT_SUFFIXES:
            _check_size(path, size * _TEXT_BYTES_PER_BYTE, limit_bytes, "the text, parsed,")
            return _read_text(path)
        if suffix == ".npy":
            _check_npy(path, limit_bytes)
            arr = np.load(path, allow_pickle=False)
            if not isinstance(arr, np.ndarray) or arr.ndim != 2:
                raise DataFormatError(f"{path}: .npy record must be 2-D (samples x columns), "
                                      f"got {getattr(arr, 'shape', type(arr).__name__)}")
            return Table(path, matrix=arr)
        if suffix == ".npz":
            _check_npz(path, limit_bytes)
            with np.load(path, allow_pickle=False) as raw:
                table = Table(path, variables={k: np.asarray(raw[k]) for k in raw.files})
        elif _is_hdf5(path):
            table = Table(path, variables=_read_mat73(path, limit_bytes))
        else:
            _check_size(path, size * _ZLIB_MAX_RATIO, limit_bytes, "the .mat file, at most,")
            table = Table(path, variables=_read_mat5(path))
        _matrix_of(table, matrix)
        return table
    except DataFormatError:
        raise
    except MemoryError:
        raise DataFormatError(f"{path}: too large to read") from None
    except Exception as exc:  # noqa: BLE001 - a foreign file may fail in any reader's way
        text = str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: cannot read: {text}") from None


def named_columns(table: Table, columns: list[str] | None = None) -> dict[str, np.ndarray]:
    """A table's named columns, arrays as stored (the robot form of the manifest).

    Names come from a text file's header, a ``.mat`` / ``.npz`` file's variables (and the
    columns of its matrix when a ``columns`` variable names them), or ``columns`` (the names of
    a ``.npy`` array's or a headerless text file's columns, in file order).
    """
    path = table.path
    if table.names is None and table.matrix is not None and not table.variables:
        width = table.matrix.shape[1]
        if (not isinstance(columns, list) or len(columns) != width
                or not all(isinstance(c, str) for c in columns)):
            n_given = len(columns) if isinstance(columns, list) else 0
            raise DataFormatError(
                f"{path}: {path.suffix.lower()} record has {width} columns; the manifest must "
                f"name them with 'columns' ({n_given} given)")
        return {name: table.matrix[:, i] for i, name in enumerate(columns)}
    cols = dict(table.variables)
    if table.names is not None and path.suffix.lower() not in TEXT_SUFFIXES:
        cols.update({n: table.matrix[:, i] for i, n in enumerate(table.names) if n not in cols})
    return cols


def read_columns(path, columns: list[str] | None = None, *,
                 limit_bytes: float = budget.DEFAULT_LIMIT_GB * GB) -> dict[str, np.ndarray]:
    """:func:`named_columns` of the record file ``path`` (:func:`read_table`)."""
    return named_columns(read_table(path, limit_bytes=limit_bytes), columns)


def float_column(where, label: str, value) -> np.ndarray:
    """``value`` as float samples; ``label`` names it in the message (``"column accel_y"``).

    A column stored as an (n, 1) or (1, n) array becomes (n,); complex and non-numeric data
    are refused."""
    arr = np.asarray(value)
    if arr.dtype.kind == "c":
        raise DataFormatError(f"{where}: {label} is complex, expected real samples")
    if arr.dtype.kind not in "fiub":
        raise DataFormatError(f"{where}: {label} is not numeric (dtype {arr.dtype})")
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    return arr.astype(float)
