"""The excitation dataset (``excite.h5``): its tree, its reader, and the arrays it holds.

Written by ``rrrvib excite`` (from the twin) and ``rrrvib import`` (from recorded time series);
read by the identify stage. Layout: ``docs/data-format.md``; schema: :data:`SCHEMAS["excite"]
<rrrvib.io.schema.SCHEMAS>`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..channels import Channels, twin_channels
from .artifact import Artifact, read_artifact

__all__ = ["STAGE", "UNITS", "CHANNELS", "ExciteData", "excite_tree", "excite_channels_tree",
           "read_excite", "excitation_arrays", "excitation", "channels_from_group",
           "excite_source"]

STAGE = "excite"

UNITS = {
    "force_3_n": "N, frame 3",
    "accel_3_m_s2": "m/s^2, frame 3, accelerometer output",
    "encoder_rad": "rad, quantised encoder angle",
    "q_config_rad": "rad",
    "fs_hz": "Hz",
}


def excite_tree(result: dict, source: str) -> dict:
    """The content of an excitation dataset from a result dict of arrays.

    Parameters
    ----------
    result : dict
        ``fs_hz``, ``axes``, ``q_config_rad`` (n_configs, 3), ``force_3_n`` and
        ``accel_3_m_s2`` (n_configs, n_axes, n_samples, 3); optionally ``encoder_rad``,
        ``qd_hat_rad_s``, ``qdd_hat_rad_s2`` (same shape) and ``counts_per_rev``.
    source : str
        ``"twin"`` or ``"import"`` (the ``excite`` group's ``source`` attribute).
    """
    group: dict = {
        "@attrs": {"source": source, "units_json": json.dumps(UNITS, sort_keys=True)},
        "fs_hz": np.float64(result["fs_hz"]),
        "axes": np.asarray(list(result["axes"]), dtype=str),
        "q_config_rad": np.asarray(result["q_config_rad"], dtype=float),
        "force_3_n": np.asarray(result["force_3_n"], dtype=float),
        "accel_3_m_s2": np.asarray(result["accel_3_m_s2"], dtype=float),
    }
    for key in ("encoder_rad", "qd_hat_rad_s", "qdd_hat_rad_s2"):
        if result.get(key) is not None:
            group[key] = np.asarray(result[key], dtype=float)
    if result.get("counts_per_rev") is not None:
        group["@attrs"]["counts_per_rev"] = int(result["counts_per_rev"])
    return {"excite": group}


#: the ``layout`` attribute of the channels layout (any machine's inputs and outputs)
CHANNELS = "channels"

#: units of the channels layout's datasets (each channel's own in ``input_units`` /
#: ``output_units``)
CHANNEL_UNITS = {
    "input": "per channel: input_units",
    "output": "per channel: output_units",
    "q_config_rad": "rad",
    "fs_hz": "Hz",
    "period_samples": "samples",
}


def excite_channels_tree(result: dict, source: str = "import") -> dict:
    """The content of an excitation dataset in the channels layout (any machine).

    Parameters
    ----------
    result : dict
        ``fs_hz``; ``q_config_rad`` (n_cfg, n_q), n_q may be 0; ``input`` (n_cfg, n_exp, N,
        n_in) and ``output`` (n_cfg, n_exp, N, n_out) samples in their declared units;
        ``input_names``, ``input_kinds``, ``input_units`` (n_in,), ``output_names``,
        ``output_kinds``, ``output_units`` (n_out,); ``loop_names``, ``loop_input``,
        ``loop_output`` (n_loop,), the loops' indices into the inputs and outputs;
        ``period_samples`` (0 = not declared).
    source : str
        The ``excite`` group's ``source`` attribute.

    Notes
    -----
    Layout and kinds: ``docs/data-format.md``; schema: :data:`rrrvib.io.schema.EXCITE_CHANNELS`.
    """
    text = lambda key: np.asarray([str(v) for v in result[key]], dtype=str)  # noqa: E731
    index = lambda key: np.asarray(result[key], dtype=np.int64).reshape(-1)  # noqa: E731
    group: dict = {
        "@attrs": {"source": source, "layout": CHANNELS,
                   "units_json": json.dumps(CHANNEL_UNITS, sort_keys=True)},
        "fs_hz": np.float64(result["fs_hz"]),
        "q_config_rad": np.asarray(result["q_config_rad"], dtype=float).reshape(
            np.shape(result["input"])[0], -1),
        "input": np.asarray(result["input"], dtype=float),
        "output": np.asarray(result["output"], dtype=float),
        "period_samples": np.int64(result.get("period_samples") or 0),
    }
    for key in ("input_names", "input_kinds", "input_units", "output_names", "output_kinds",
                "output_units", "loop_names"):
        group[key] = text(key)
    for key in ("loop_input", "loop_output"):
        group[key] = index(key)
    return {"excite": group}


def read_excite(path) -> Artifact:
    """Load and validate a whole excitation dataset (from the twin or from ``rrrvib import``)."""
    return read_artifact(path, STAGE)


def excitation_arrays(art: Artifact) -> dict:
    """The ``excite`` group of an excitation artifact as the dict
    :func:`rrrvib.ident.identify.identify` takes: ``fs_hz`` (float), ``axes`` (list of str),
    ``q_config_rad``, ``force_3_n``, ``accel_3_m_s2``."""
    ex = art.get("excite")
    return {"fs_hz": float(ex["fs_hz"]), "axes": [str(a) for a in np.atleast_1d(ex["axes"])],
            "q_config_rad": ex["q_config_rad"], "force_3_n": ex["force_3_n"],
            "accel_3_m_s2": ex["accel_3_m_s2"]}


def _strings(values) -> tuple:
    return tuple(v.decode() if isinstance(v, bytes) else str(v) for v in np.atleast_1d(values))


def channels_from_group(ex: dict) -> Channels:
    """The :class:`~rrrvib.channels.Channels` of an ``/excite`` group of the generic layout
    (``layout = "channels"``; docs/data-format.md): ``input``, ``output`` (n_cfg, n_exp, N,
    n_in / n_out), the channels' names, kinds and units, the loops and ``period_samples``
    (absent: 0)."""
    attrs = ex.get("@attrs", {})
    u = np.asarray(ex["input"])
    q = np.asarray(ex["q_config_rad"], float)
    return Channels(
        fs_hz=float(ex["fs_hz"]), q_config_rad=q if q.ndim == 2 else np.zeros((u.shape[0], 0)),
        u=u, y=np.asarray(ex["output"]),
        input_names=_strings(ex["input_names"]), input_kinds=_strings(ex["input_kinds"]),
        input_units=_strings(ex["input_units"]), output_names=_strings(ex["output_names"]),
        output_kinds=_strings(ex["output_kinds"]), output_units=_strings(ex["output_units"]),
        loop_names=_strings(ex["loop_names"]),
        loop_input=tuple(int(i) for i in np.atleast_1d(ex["loop_input"])),
        loop_output=tuple(int(i) for i in np.atleast_1d(ex["loop_output"])),
        period_samples=int(ex.get("period_samples", 0)),
        # one input and one experiment: that experiment drives it; otherwise the experiments
        # are estimated together (several inputs at once, or repeats of one)
        drives=(0,) if u.shape[1] == 1 and u.shape[3] == 1 else None,
        source=str(attrs.get("source", "import")), layout="channels")


@dataclass(frozen=True)
class ExciteData:
    """An excitation dataset as read back.

    Attributes
    ----------
    path : pathlib.Path
        The file it was read from.
    source : str
        ``"twin"`` (``rrrvib excite``) or ``"import"`` (``rrrvib import``).
    fs_hz : float
        Sampling frequency [Hz].
    axes : tuple of str
        The twin layout: the excited force axes, in the order of the arrays' second index; the
        generic layout: the loop names.
    q_config_rad : numpy.ndarray
        (n_configs, n_q) joint angles of each configuration [rad] (the twin: n_q = 3).
    force_3_n, accel_3_m_s2 : numpy.ndarray or None
        The twin layout: (n_configs, n_axes, n_samples, 3) tip force [N] and accelerometer
        output [m/s^2], frame 3; ``None`` for the generic layout.
    layout : str
        ``"twin"`` or ``"channels"`` (named inputs and outputs: :meth:`channels`).
    """

    path: object
    source: str
    fs_hz: float
    axes: tuple
    q_config_rad: np.ndarray = field(repr=False)
    force_3_n: np.ndarray | None = field(default=None, repr=False)
    accel_3_m_s2: np.ndarray | None = field(default=None, repr=False)
    layout: str = "twin"
    generic: Channels | None = field(default=None, repr=False)

    def channels(self) -> Channels:
        """The records by named channel (:class:`~rrrvib.channels.Channels`), for either
        layout: the twin's are ``force_x/y/z -> accel_x/y/z`` with loops named by its axes."""
        if self.generic is not None:
            return self.generic
        return twin_channels(self.fs_hz, self.axes, self.q_config_rad, self.force_3_n,
                             self.accel_3_m_s2, source=self.source)


def _layout(art: Artifact) -> str:
    attrs = art.get("excite").get("@attrs", {})
    return str(attrs.get("layout", "twin"))


def excitation(art: Artifact) -> ExciteData:
    """The :class:`ExciteData` of an excitation artifact (already read and checked)."""
    if _layout(art) == CHANNELS:
        ch = channels_from_group(art.get("excite"))
        return ExciteData(path=art.path, source=ch.source, fs_hz=ch.fs_hz, axes=ch.loop_names,
                          q_config_rad=ch.q_config_rad, layout="channels", generic=ch)
    arrays = excitation_arrays(art)
    return ExciteData(path=art.path, source=str(art.get("excite/@source")),
                      fs_hz=arrays["fs_hz"], axes=tuple(arrays["axes"]),
                      q_config_rad=np.asarray(arrays["q_config_rad"], float),
                      force_3_n=arrays["force_3_n"], accel_3_m_s2=arrays["accel_3_m_s2"])


def excite_source(path) -> str | None:
    """The ``source`` attribute of the ``excite`` group of the file at ``path`` (``"twin"``,
    ``"import"``), or ``None`` when the file is missing or holds none: one attribute read,
    the records stay on disk."""
    import h5py

    try:
        with h5py.File(path, "r") as fh:
            value = fh["excite"].attrs.get("source")
    except (OSError, KeyError, TypeError, ValueError):
        return None
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    return str(value) if value is not None else None
