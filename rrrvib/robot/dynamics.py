"""Rigid-body dynamics of eq. (1), ``tau = H(q) qdd + h(q, qd)``, in closed form.

The tube is taken as rigid (its undeformed mass distribution and the tip mass); this is the
model the computed-torque controller of eq. (5) uses. The coupled flexible model is in
:mod:`rrrvib.robot.flexible`.
"""

from __future__ import annotations

import numpy as np

from .flexible import mass_bias_nb, rigid_model_nb


def _vec(x, name):
    x = np.asarray(x, dtype=float)
    if x.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {x.shape}")
    return x


def inertia_matrix(q, params, model: bool = False) -> np.ndarray:
    """Joint-space inertia matrix ``H(q)`` (3, 3) [kg m^2] of eq. (1).

    Parameters
    ----------
    q : array_like (3,)
        Joint angles [rad].
    params : TwinParams
    model : bool
        If true, the controller's model (inertial parameters scaled by ``1 + model_mismatch``).
    """
    H = np.empty((3, 3))
    h = np.empty(3)
    rigid_model_nb(_vec(q, "q"), np.zeros(3), params.pack(mismatch=model), H, h)
    return H


def bias_forces(q, qd, params, model: bool = False) -> np.ndarray:
    """``h(q, qd)`` (3,) [N m] of eq. (1): Coriolis/centripetal + gravity + friction."""
    H = np.empty((3, 3))
    h = np.empty(3)
    rigid_model_nb(_vec(q, "q"), _vec(qd, "qd"), params.pack(mismatch=model), H, h)
    return h


def flexible_mass_matrix(zeta, params) -> np.ndarray:
    """Mass matrix (7, 7) of the coupled model in ``zeta = (q, dy1, dy2, dz1, dz2)``."""
    zeta = np.asarray(zeta, dtype=float)
    M = np.empty((7, 7))
    b = np.empty(7)
    mass_bias_nb(zeta, np.zeros(7), params.pack(), M, b)
    return M
