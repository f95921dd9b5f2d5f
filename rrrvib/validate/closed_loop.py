"""Damping of the closed vibration loop's modes in the validation table (per case).

The nominal case's loop is closed on the nominal model, a measured configuration's on the
model fitted to that configuration's FRF (the set synthesis designed against); a re-measured
FRF has no model and gets ``None``. The modes, their residue-based dominance in force -> tip
and the 15-60 Hz band are those of :mod:`rrrvib.analysis.closed_loop_modes`.
"""

from __future__ import annotations

import numpy as np

from ..analysis.closed_loop_modes import closed_loop_modes_if_computable, min_dominant_zeta

__all__ = ["annotate_zeta_cl_min", "closed_loop_min_zeta"]


def _zeta(G, K_impl, delay_samples):
    """The smallest dominant damping, ``None`` without a dominant mode or when the closed
    loop's eigenvectors are (nearly) dependent (its modes then not computable)."""
    modes = closed_loop_modes_if_computable(G, K_impl, delay_samples=delay_samples)
    z = np.nan if modes is None else min_dominant_zeta(modes)
    return None if not np.isfinite(z) else float(z)


def annotate_zeta_cl_min(rows, K_impl, G_nom=None, fits=None, delay_samples: int = 0) -> None:
    """Set ``zeta_cl_min`` of each case row of one axis.

    Parameters
    ----------
    rows : list of dict
        Case rows (``kind`` ``"nominal"``, ``"measured"`` in configuration order, or another
        kind, which gets ``None``).
    K_impl : control LTI
        The implemented discrete compensator (``u = K_impl y``).
    G_nom : control LTI, optional
        The continuous nominal model (ZOH-discretised with ``delay_samples``, as synthesis).
    fits : sequence of control LTI, optional
        The fitted model of each measured configuration, in the rows' order.
    delay_samples : int
    """
    j = 0
    for row in rows:
        G = None
        if row.get("kind") == "nominal":
            G = G_nom
        elif row.get("kind") == "measured":
            G = fits[j] if fits is not None and j < len(fits) else None
            j += 1
        row["zeta_cl_min"] = None if G is None else _zeta(G, K_impl, delay_samples)


def closed_loop_min_zeta(cases) -> float | None:
    """Smallest ``zeta_cl_min`` over the cases (nominal and fitted models); None if none."""
    z = [c["zeta_cl_min"] for c in cases if c.get("zeta_cl_min") is not None]
    return float(min(z)) if z else None
