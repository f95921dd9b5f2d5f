"""HDF5 adapter of the synth stage."""

from __future__ import annotations

import json
from pathlib import Path

import control as ct
import numpy as np

from .. import __version__
from ..errors import ConfigError, DataFormatError, RrrvibError
from ..io.artifact import Artifact, Copied, root_attrs, write_artifact
from ..io.atomic import check_output
from ..io.inputs import read_stage_input
from ..io.byproducts import by_product, prepare_dir
from ..io.provenance import file_sha256, recorded_inputs

STAGE = "synth"


class SynthStageError(RrrvibError):
    """Synthesis failed or its result did not pass verification."""


#: Datasets of the identification that the synth artifact carries for validate. They are read
#: (and so checked, finite values included) but written by a file-to-file copy of the stored
#: chunks (:class:`~rrrvib.io.artifact.Copied`), without compressing them again.
_FRF_KEYS = ("freq_hz", "H", "coherence")


def read_input(path) -> Artifact:
    """The synth stage's input: an identification result."""
    return read_stage_input(STAGE, path)


def _frf_copy(art: Artifact, key: str):
    """``frf/<key>`` of ``art`` for the output tree: a copy from the file ``art`` was read from."""
    node = art.data["frf"][key]
    if art.path is None or not Path(art.path).is_file():
        return node
    return Copied(tuple(np.shape(node)), np.asarray(node).dtype, source=str(art.path),
                  name=f"frf/{key}")


def _tf(art: Artifact, key: str) -> ct.TransferFunction:
    return ct.tf(np.asarray(art.get(f"{key}/num"), float), np.asarray(art.get(f"{key}/den"), float))


def _ss_group(sys: ct.StateSpace) -> dict:
    sys = ct.ss(sys)
    return {"@attrs": {"dt": float(sys.dt) if sys.dt else 0.0},
            "A": np.atleast_2d(sys.A), "B": np.atleast_2d(sys.B),
            "C": np.atleast_2d(sys.C), "D": np.atleast_2d(sys.D)}


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else str(float(x))
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    if hasattr(x, "as_dict"):
        return _jsonable(x.as_dict())
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return str(x)


def synth_axes(cfg: dict) -> tuple[list[str], dict]:
    """The axes to compensate (``[synth] axes``, default ``["y"]``) and the rest of the table."""
    table = dict(cfg.get("synth", {}))
    axes = table.pop("axes", ["y"])
    if not isinstance(axes, list) or not axes or any(a not in ("x", "y", "z") for a in axes):
        raise ConfigError(f"[synth] axes must be a non-empty list of 'x', 'y', 'z', got {axes!r}")
    return axes, table


def design_axes(art: Artifact, cfg: dict) -> dict:
    """Design one compensator per configured axis from an identify artifact."""
    from .design import design_compensator

    axes, table = synth_axes(cfg)
    have = [str(a) for a in np.atleast_1d(art.get("axes"))]
    fs = float(art.get("fs_hz"))
    F_ba = (np.asarray(art.get("filter/b"), float), np.asarray(art.get("filter/a"), float))
    designs = {}
    for axis in axes:
        if axis not in have:
            raise DataFormatError(f"{art.path}: [synth] asks for axis {axis}, the identification has {have}")
        G_nom = _tf(art, f"nominal/{axis}")
        W_m = _tf(art, f"uncertainty/{axis}")
        fits = [ct.tf(n, d) for n, d in zip(art.get(f"fit/{axis}/num"), art.get(f"fit/{axis}/den"))]
        try:
            designs[axis] = design_compensator(G_nom, F_ba, W_m, fs, table, G_set=fits)
        except ConfigError:
            raise
        except ValueError as exc:  # SynthesisError and numerical failures
            raise SynthStageError(f"axis {axis}: {str(exc).splitlines()[0]}") from None
        if not designs[axis].verification.get("loop_stable"):
            raise SynthStageError(f"axis {axis}: controller failed verification")
    return designs


def result_tree(art: Artifact, designs: dict) -> dict:
    """The synth artifact's content: controllers, weights, margins, verification, FRF copy."""
    tree: dict = {
        "fs_hz": np.float64(art.get("fs_hz")),
        "axes": np.asarray(list(designs), dtype=str),
        "q_config_rad": np.asarray(art.get("q_config_rad"), float),
        "filter": {"b": np.asarray(art.get("filter/b"), float), "a": np.asarray(art.get("filter/a"), float)},
        "frf": {k: _frf_copy(art, k) for k in _FRF_KEYS},
        "frf_axes": np.asarray([str(a) for a in np.atleast_1d(art.get("axes"))], dtype=str),
        "controller": {}, "plant": {},
    }
    tree["frf"]["@attrs"] = {"source": "identify", "index_order": "config, force axis, channel, line"}
    for axis, d in designs.items():
        ver = _jsonable(d.verification)
        check = d.verification.get("genplant_check")
        verified = (bool(d.verification.get("loop_stable"))
                    and (check is None or bool(check["stable"])))
        if not verified:
            raise SynthStageError(f"axis {axis}: controller failed verification")
        tree["controller"][axis] = {
            "@attrs": {"order": d.order, "solver": d.solver, "passed_specs": bool(d.passed),
                       "verified": verified, "verification_json": json.dumps(ver, sort_keys=True),
                       "specs_json": json.dumps(_jsonable(d.specs), sort_keys=True),
                       "margins_json": json.dumps(_jsonable(d.margins), sort_keys=True),
                       "robust_stability_json": json.dumps(_jsonable(d.robust_stability)),
                       "perturbed_json": json.dumps(_jsonable(d.perturbed)),
                       "info_json": json.dumps(_jsonable(d.info)),
                       "mode_freq_hz": d.mode_freq_hz, "wall_time_s": d.wall_time_s},
            "continuous": _ss_group(d.C_c),
            "discrete": _ss_group(d.C_d),
            "implemented": _ss_group(d.K_impl),
            "gamma": np.float64(d.gamma),
        }
        plant = {"nominal": {"num": art.get(f"nominal/{axis}/num"), "den": art.get(f"nominal/{axis}/den")},
                 "uncertainty": {"num": art.get(f"uncertainty/{axis}/num"),
                                 "den": art.get(f"uncertainty/{axis}/den")}}
        for name, W in d.weights.items():
            W = ct.tf(W)
            plant[name] = {"num": np.asarray(W.num[0][0], float), "den": np.asarray(W.den[0][0], float)}
        tree["plant"][axis] = plant
    return tree


def run_synth(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
              exports: bool = True, plots: bool = True) -> Path:
    """Design, verify and write the compensators; export .mat / SOS JSON next to ``output``."""
    check_output(output, force)
    out = Path(output)
    fig_dir = out.parent / "figures"
    if plots:  # a figures path that cannot be a directory fails now, not after the design
        prepare_dir(fig_dir, "figures")
    designs = design_axes(art, cfg)
    path = write_artifact(output, STAGE, result_tree(art, designs), config_text=config_text,
                          seed=cfg["seed"], inputs={"identify": art}, force=force)
    # the verified design is written and complete; exports and figures are by-products
    if exports:
        with by_product(f"{out.stem}_*.mat / _sos.json"):
            _exports(designs, out, {"synth_file": f"{out.name} sha256 {file_sha256(out)}",
                                    "identify_file": f"{art.path} sha256 {_recorded_sha(out, 'identify')}",
                                    "rrrvib_version": __version__, "config_toml": config_text})
    if plots:
        with by_product(fig_dir):
            _plots(designs, fig_dir)
    return path


def _recorded_sha(path, name: str) -> str:
    """sha256 of input ``name`` as recorded in the artifact ``path`` when it was written."""
    return recorded_inputs(root_attrs(path))[name]["sha256"]


def _exports(designs: dict, out: Path, provenance: dict) -> None:
    from .export import export_mat, export_sos_json

    for axis, d in designs.items():
        prov = dict(provenance, verified=True,
                    verification_json=json.dumps(_jsonable(d.verification), sort_keys=True))
        export_mat(d, out.with_name(f"{out.stem}_{axis}.mat"), prov)
        export_sos_json(d, out.with_name(f"{out.stem}_{axis}_sos.json"), prov)


def _plots(designs: dict, fig_dir: Path) -> None:
    from .plots import loop_on_grid, plot_open_loop, plot_sensitivity

    for axis, d in designs.items():
        loop = loop_on_grid(d)
        plot_open_loop(d, fig_dir / f"fig10_open_loop_{axis}.png", loop=loop)
        plot_sensitivity(d, fig_dir / f"fig11_sensitivity_{axis}.png", loop=loop)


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


def read_design(art: Artifact) -> dict:
    """The validate stage's view of a synth artifact: per-axis compensator and models.

    Refuses a controller whose file does not record a passed verification.
    """
    fs = float(art.get("fs_hz"))
    design = {"fs_hz": fs, "axes": [str(a) for a in np.atleast_1d(art.get("axes"))]}
    F_ba = (np.asarray(art.get("filter/b"), float), np.asarray(art.get("filter/a"), float))
    for axis in design["axes"]:
        check_verification(art, axis)
        grp = art.get(f"controller/{axis}")
        imp = grp["implemented"]
        K = ct.ss(imp["A"], imp["B"], imp["C"], imp["D"], 1.0 / fs)
        design[axis] = {"K_impl": K, "G_nom": _tf(art, f"plant/{axis}/nominal"),
                        "W_m": _tf(art, f"plant/{axis}/uncertainty"), "F_ba": F_ba,
                        "gamma": float(grp["gamma"])}
    return design


def frf_arrays(art: Artifact) -> dict:
    """The measured FRFs carried in a synth artifact (from identify)."""
    return {"freq_hz": art.get("frf/freq_hz"), "H": art.get("frf/H"),
            "coherence": art.get("frf/coherence"),
            "axes": [str(a) for a in np.atleast_1d(art.get("frf_axes"))],
            "q_config_rad": art.get("q_config_rad")}
