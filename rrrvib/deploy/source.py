"""What the exports read of a synth artifact (through :mod:`rrrvib.io.synth_file`)."""

from __future__ import annotations

import control as ct

from ..io.artifact import Artifact, read_artifact
from ..io.synth_file import STAGE, design, read_identification_artifact

__all__ = ["read_synth", "design_dict", "stored_compensator", "identification"]


def read_synth(path) -> Artifact:
    """Read a synth artifact; refuse controllers without a passed verification record."""
    art = read_artifact(path, STAGE)
    design(art)
    return art


def design_dict(art: Artifact) -> dict:
    """``fs_hz``, ``axes`` and per axis ``K_impl``, ``G_nom``, ``W_m``, ``F_ba``, ``gamma``."""
    return design(art).validation_design()


def identification(art: Artifact) -> Artifact:
    """The identification the design was made from (measured FRFs, fits), checked by hash."""
    return read_identification_artifact(art)


def stored_compensator(art: Artifact, axis: str) -> ct.StateSpace:
    """The discrete compensator ``C`` of ``axis`` (filtered acceleration [m/s^2] -> force [N],
    ``u = -C F y``) as the synth stage stored it, on its stored sampling period."""
    return design(art).controllers[axis].C_d
