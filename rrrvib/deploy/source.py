"""What the exports read of a synth artifact (through the synth and validate stages' readers)."""

from __future__ import annotations

import control as ct

from ..io.artifact import Artifact, read_artifact

__all__ = ["read_synth", "stored_compensator"]

#: the synth artifact's datasets the C export needs (the FRFs stay on disk)
C_DATASETS = ("controller", "plant", "filter")


def read_synth(path, *, frf: bool = True) -> Artifact:
    """Read a synth artifact (the measured FRFs only with ``frf``); refuse controllers without
    a passed verification record (as validate does)."""
    from ..validate.stage import check_input

    return check_input(read_artifact(path, "synth", only=None if frf else C_DATASETS))


def stored_compensator(art: Artifact, axis: str) -> ct.StateSpace:
    """The discrete compensator ``C`` of ``axis`` (filtered acceleration [m/s^2] -> force [N],
    ``u = -C F y``) as the synth stage stored it."""
    grp = art.get(f"controller/{axis}/discrete")
    return ct.ss(grp["A"], grp["B"], grp["C"], grp["D"], 1.0 / float(art.get("fs_hz")))
