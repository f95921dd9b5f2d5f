"""The design (``synth.h5``): its tree, its reader returning a :class:`SynthDesign`, and the
identification it was designed on.

Written by the synth stage; read by validate. The design holds the compensators, the weights,
the accelerometer filter and the models it was designed on, not the measured FRFs: those stay
in the identification, which synth records as its input ``identify`` (absolute path and
sha256, :mod:`rrrvib.io.provenance`) and :func:`read_identification` reads back. Layout:
``docs/data-format.md``; schema: :data:`SCHEMAS["synth"] <rrrvib.io.schema.SCHEMAS>`.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataFormatError
from .artifact import Artifact, read_artifact
from .ident_file import IdentResult, identification, tf_arrays, tf_from_arrays
from .jsonsafe import json_safe
from .provenance import file_sha256, recorded_inputs

__all__ = ["STAGE", "SynthAxis", "SynthDesign", "synth_tree", "is_verified", "check_verification",
           "design", "read_synth", "identification_path", "read_identification_artifact",
           "read_identification"]

STAGE = "synth"

#: what validate reads of the identification: the measured FRFs and their configurations
#: (the small datasets, models included, are always loaded)
IDENT_FOR_VALIDATE = ("frf/freq_hz", "frf/H", "frf/coherence", "q_config_rad")

#: the synthesis weights a design file stores beside its models (``plant/<axis>/<name>``)
SYNTH_WEIGHTS = ("W_p", "W_u", "W_t")


def _ss_group(sys) -> dict:
    import control as ct

    sys = ct.ss(sys)
    return {"@attrs": {"dt": float(sys.dt) if sys.dt else 0.0},
            "A": np.atleast_2d(sys.A), "B": np.atleast_2d(sys.B),
            "C": np.atleast_2d(sys.C), "D": np.atleast_2d(sys.D)}


def _tf_group(tf) -> dict:
    num, den = tf_arrays(tf)
    return {"num": num, "den": den}


def is_verified(verification: dict) -> bool:
    """Whether a design's verification record is a pass: a stable nominal loop and, where the
    generalized-plant check ran, a stable closed loop there too."""
    check = verification.get("genplant_check")
    return bool(verification.get("loop_stable")) and (check is None or bool(check["stable"]))


def synth_tree(ident: IdentResult, designs: dict) -> dict:
    """The design file's content: per axis the controllers, the weights, the models, the
    margins and the verification record of each design in ``designs`` (axis ->
    :class:`rrrvib.synth.design.CompensatorDesign`, each verified, :func:`is_verified`)."""
    import control as ct

    tree: dict = {
        "fs_hz": np.float64(ident.fs_hz),
        "axes": np.asarray(list(designs), dtype=str),
        "loop_units": np.asarray([ident.unit(loop) for loop in designs], dtype=str),
        "filter": {"b": np.asarray(ident.F_ba[0], float), "a": np.asarray(ident.F_ba[1], float)},
        "controller": {}, "plant": {},
    }
    for axis, d in designs.items():
        if not is_verified(d.verification):
            raise ValueError(f"axis {axis}: the design failed verification")
        tree["controller"][axis] = {
            "@attrs": {"order": d.order, "solver": d.solver, "passed_specs": bool(d.passed),
                       "verified": True,
                       "verification_json": json.dumps(json_safe(d.verification), sort_keys=True),
                       "specs_json": json.dumps(json_safe(d.specs), sort_keys=True),
                       "margins_json": json.dumps(json_safe(d.margins), sort_keys=True),
                       "robust_stability_json": json.dumps(json_safe(d.robust_stability)),
                       "perturbed_json": json.dumps(json_safe(d.perturbed)),
                       "info_json": json.dumps(json_safe(d.info)),
                       "mode_freq_hz": d.mode_freq_hz, "wall_time_s": d.wall_time_s},
            "continuous": _ss_group(d.C_c),
            "discrete": _ss_group(d.C_d),
            "implemented": _ss_group(d.K_impl),
            "gamma": np.float64(d.gamma),
        }
        models = ident.models[axis]
        plant = {"nominal": _tf_group(models.G_nom), "uncertainty": _tf_group(models.W_m)}
        for name, W in d.weights.items():
            plant[name] = _tf_group(ct.tf(W))
        tree["plant"][axis] = plant
    return tree


def check_verification(art: Artifact, axis: str) -> dict:
    """The verification record of ``controller/<axis>``; raise unless it records a pass."""
    attrs = art.get(f"controller/{axis}").get("@attrs", {})
    where = f"{art.path}: controller/{axis}"
    verified = attrs.get("verified")
    if not isinstance(verified, (bool, np.bool_)) or not verified:
        raise DataFormatError(f"{where} has no passed verification record "
                              "(attribute 'verified' is not true); re-run rrrvib synth")
    try:
        record = json.loads(attrs["verification_json"])
    except (KeyError, TypeError, ValueError):
        raise DataFormatError(f"{where} has no readable verification record "
                              "(attribute 'verification_json'); re-run rrrvib synth") from None
    if not isinstance(record, dict) or record.get("loop_stable") is not True:
        raise DataFormatError(f"{where}: its verification record does not show a stable loop")
    return record


@dataclass(frozen=True)
class SynthAxis:
    """The compensator of one axis and the models it was designed on.

    Attributes
    ----------
    K_impl : control.StateSpace
        The implemented discrete compensator from the accelerometer channel [m/s^2] to the
        force on the axis [N], ``u = K_impl y``, on its stored sampling period.
    G_nom, W_m : control.TransferFunction
        The continuous nominal model and uncertainty weight of the identification.
    gamma : float
        The achieved H-infinity norm of the weighted closed loop.
    verification : dict
        The verification record (a pass: :func:`check_verification`).
    C_d : control.StateSpace or None
        The discrete compensator ``C`` before the filter (``K_impl = -C F``).
    weights : dict
        The continuous weights of the synthesis (``W_p``, ``W_u``, ``W_t``, as
        ``control.TransferFunction``) that the file holds.
    mode_freq_hz : float or None
        The first mode of the nominal model [Hz], where ``|S|`` is judged.
    """

    K_impl: object
    G_nom: object
    W_m: object
    gamma: float
    verification: dict = field(repr=False)
    C_d: object = field(default=None, repr=False)
    weights: dict = field(default_factory=dict, repr=False)
    mode_freq_hz: float | None = None

    @property
    def K(self):
        """:attr:`K_impl`, the name python-control's ``hinfsyn`` gives a controller."""
        return self.K_impl


@dataclass(frozen=True)
class SynthDesign:
    """A design file as read back: ``fs_hz``, the filter and one :class:`SynthAxis` per axis."""

    path: object
    fs_hz: float
    axes: tuple
    F_ba: tuple = field(repr=False)
    controllers: dict = field(repr=False)

    def validation_design(self) -> dict:
        """The ``design`` dict :func:`rrrvib.validate.core.run_validation` takes."""
        out: dict = {"fs_hz": self.fs_hz, "axes": list(self.axes)}
        for axis, c in self.controllers.items():
            out[axis] = {"K_impl": c.K_impl, "G_nom": c.G_nom, "W_m": c.W_m, "F_ba": self.F_ba,
                         "gamma": c.gamma, "mode_freq_hz": c.mode_freq_hz}
        return out


def _controller(grp: dict, form: str, fs_hz: float):
    import control as ct

    g = grp[form]
    dt = float(g.get("@attrs", {}).get("dt") or 1.0 / fs_hz)
    return ct.ss(g["A"], g["B"], g["C"], g["D"], dt)


def design(art: Artifact) -> SynthDesign:
    """The :class:`SynthDesign` of a synth artifact (already read and checked).

    Raises
    ------
    DataFormatError
        A controller whose file does not record a passed verification, or content that does
        not make a model.
    """
    try:
        return _design(art)
    except (KeyError, IndexError, ValueError, TypeError, np.linalg.LinAlgError) as exc:
        text = str(exc).splitlines()[0] if str(exc) else ""
        raise DataFormatError(f"{art.path}: not a usable synth result: "
                              f"{type(exc).__name__}: {text}") from None


def _design(art: Artifact) -> SynthDesign:
    fs = float(art.get("fs_hz"))
    axes = tuple(str(a) for a in np.atleast_1d(art.get("axes")))
    controllers = {}
    for axis in axes:
        record = check_verification(art, axis)
        grp = art.get(f"controller/{axis}")
        plant = f"plant/{axis}"
        controllers[axis] = SynthAxis(
            K_impl=_controller(grp, "implemented", fs),
            G_nom=tf_from_arrays(art.get(f"{plant}/nominal/num"), art.get(f"{plant}/nominal/den")),
            W_m=tf_from_arrays(art.get(f"{plant}/uncertainty/num"),
                               art.get(f"{plant}/uncertainty/den")),
            gamma=float(grp["gamma"]), verification=record,
            C_d=_controller(grp, "discrete", fs) if "discrete" in grp else None,
            weights={name: tf_from_arrays(art.get(f"{plant}/{name}/num"),
                                          art.get(f"{plant}/{name}/den"))
                     for name in SYNTH_WEIGHTS if name in art.get(plant)},
            mode_freq_hz=grp.get("@attrs", {}).get("mode_freq_hz"))
    F_ba = (np.asarray(art.get("filter/b"), float), np.asarray(art.get("filter/a"), float))
    return SynthDesign(path=art.path, fs_hz=fs, axes=axes, F_ba=F_ba, controllers=controllers)


def read_synth(path) -> SynthDesign:
    """Read, check and return the design at ``path``."""
    return design(read_artifact(path, STAGE))


def identification_path(art: Artifact) -> Path:
    """The identification a design was made from, as its provenance records it.

    The recorded absolute path is used if it exists; else ``<name>`` beside the design (a run
    directory moved as a whole). Either must hold the recorded sha256.

    Raises
    ------
    DataFormatError
        No record, no file, or a file whose content is not the one the design was made from.
    """
    path, sha256 = _locate_identification(art)
    _check_identification(art, path, sha256)
    return path


def _locate_identification(art: Artifact) -> tuple[Path, str]:
    rec = recorded_inputs(art.attrs).get("identify")
    if not rec or not rec.get("path") or not rec.get("sha256"):
        raise DataFormatError(f"{art.path}: records no input 'identify' (path and sha256); "
                              "re-run rrrvib synth")
    recorded = Path(str(rec["path"]))
    found = next((p for p in (recorded, Path(art.path).parent / recorded.name) if p.is_file()),
                 None)
    if found is None:
        raise DataFormatError(f"{art.path}: its identification {recorded} is missing (validate "
                              "reads the measured FRFs there); restore it or re-run rrrvib "
                              "identify and synth")
    return found, str(rec["sha256"])


def _check_identification(art: Artifact, path: Path, sha256: str) -> None:
    if file_sha256(path) != sha256:
        raise DataFormatError(f"{art.path}: its identification {path} changed after the design "
                              "was made (sha256 differs from the recorded one); re-run rrrvib "
                              "synth")


_READ: dict[tuple, Artifact] = {}
_READ_LOCK = threading.Lock()


def read_identification_artifact(art: Artifact) -> Artifact:
    """The identify artifact of the design ``art`` (:func:`identification_path`), with the
    measured FRFs loaded (:data:`IDENT_FOR_VALIDATE`).

    Read once per design file as read (``art.snapshot``): a background read of the design
    (:mod:`rrrvib.io.inputs`) reads it too, and the stage then collects it.
    """
    key = art.snapshot
    with _READ_LOCK:
        done = _READ.get(key) if key is not None else None
    if done is not None:
        return done
    path, sha256 = _locate_identification(art)
    # read while its hash is computed (prefetched); its own upstream (the excitation) is not the
    # design's concern: the hash ties the identification to the design
    ident = read_artifact(path, "identify", only=IDENT_FOR_VALIDATE, check_provenance=False)
    _check_identification(art, path, sha256)
    if key is not None:
        with _READ_LOCK:
            _READ.clear()
            _READ[key] = ident
    return ident


def read_identification(art: Artifact) -> IdentResult:
    """The :class:`IdentResult` of the identification of the design ``art``
    (:func:`read_identification_artifact`)."""
    return identification(read_identification_artifact(art))
