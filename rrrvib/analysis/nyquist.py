"""The Nyquist test: encirclements of ``-1`` by the loop ``L`` on frequency points.

The loop is ``L = P C F`` in negative feedback, ``S = 1 / (1 + L)``; the points span (nearly)
0 to the Nyquist frequency (discrete) or infinity (continuous).
"""

from __future__ import annotations

import numpy as np

__all__ = ["encirclements", "nyquist_resolved", "nyquist_winding", "nyquist_stable",
           "nyquist_check", "worst_step"]


def _to_axis(z) -> float:
    """Angle of the real half-axis an end point of ``1 + L`` is closed to."""
    return 0.0 if z.real >= 0 else np.pi


def encirclements(one_plus_L) -> tuple[int, float, float]:
    """Counter-clockwise encirclements of the origin by ``1 + L`` on the full Nyquist contour.

    Parameters
    ----------
    one_plus_L : array_like, complex, shape (nf,)
        ``1 + L`` on increasing frequencies from (near) 0 to (near) the Nyquist frequency.

    Returns
    -------
    n_ccw : int
        Encirclements over ``theta in [-pi, pi]``, twice the winding over ``[0, pi]`` by
        conjugate symmetry.
    max_step_rad : float
        Largest phase increment of ``1 + L`` between neighbouring points, or of the closure
        at either end (from the real axis to the end point and back on the mirrored half,
        twice the angle to the axis); above ``pi / 2`` the grid does not resolve the curve and
        the count may be wrong.
    residual : float
        Distance of the winding over ``[0, pi]`` (in units of ``pi``) from an integer.

    Notes
    -----
    The curve of a real system is real at ``theta = 0`` and ``theta = pi``. When a grid does not
    reach these points, each end is closed to the real axis on the side where it lies (to the
    positive real axis whenever ``Re(1 + L) > 0`` there, the usual case with ``|L| < 1`` at the
    ends). The half-contour winding ``Delta arg / pi`` is then an integer ``N`` and the argument
    principle gives ``Z = P - N`` closed-loop poles outside the unit circle for ``P`` unstable
    open-loop poles (e.g. Skogestad & Postlethwaite, *Multivariable Feedback Control*, 2005,
    Thm. 4.9, for the discrete contour).
    """
    v = np.asarray(one_plus_L, complex)
    if v.size < 2 or np.any(v == 0):
        return 0, np.inf, np.inf
    steps = np.angle(v[1:] / v[:-1])

    start = np.angle(v[0] * np.exp(-1j * _to_axis(v[0])))     # from the axis to v[0]
    end = np.angle(np.exp(1j * _to_axis(v[-1])) / v[-1])      # from v[-1] back to the axis
    total = start + steps.sum() + end
    half = total / np.pi
    n = int(np.round(half))
    max_step = max(float(np.max(np.abs(steps))), 2.0 * abs(start), 2.0 * abs(end))
    return n, max_step, float(abs(half - n))


def worst_step(one_plus_L) -> tuple[int, float]:
    """Where :func:`encirclements` takes its largest phase step.

    Returns
    -------
    (k, step_rad)
        ``k = -1``: the closure from the real axis to the first point; ``k = nf - 1``: the
        closure from the last point; else the step between points ``k`` and ``k + 1``.
    """
    v = np.asarray(one_plus_L, complex)
    if v.size < 2 or np.any(v == 0):
        return 0, np.inf
    steps = np.abs(np.angle(v[1:] / v[:-1]))
    ends = [2.0 * abs(np.angle(z * np.exp(-1j * _to_axis(z)))) for z in (v[0], v[-1])]
    cand = [(ends[0], -1), (ends[1], v.size - 1), (float(np.max(steps)), int(np.argmax(steps)))]
    step, k = max(cand)
    return k, float(step)


def nyquist_resolved(max_step_rad: float, residual: float) -> bool:
    """Whether :func:`encirclements` can be trusted: ``1 + L`` turns by less than 90 degrees
    between points and the half-contour winding is within 0.1 of an integer."""
    return bool(max_step_rad < np.pi / 2 and residual < 0.1)


def nyquist_winding(L_points) -> int:
    """Counter-clockwise encirclements of ``-1`` by ``L`` over the whole frequency axis.

    Parameters
    ----------
    L_points : array_like of complex
        ``L`` on an increasing frequency grid covering ``[0, Nyquist]`` (discrete) or
        ``[0, infinity)`` (continuous, ``L`` proper) closely enough that ``1 + L`` turns by
        less than 90 degrees between neighbours (:func:`nyquist_resolved`). Negative
        frequencies are the complex conjugates (real systems); the ends are joined through the
        real values at DC and at Nyquist / infinity, so a grid starting slightly above DC or
        ending slightly below Nyquist is fine when ``L`` is nearly real there.

    Returns
    -------
    int
        Winding number of ``1 + L`` around the origin.

    Raises
    ------
    ValueError
        When the grid is too coarse (not :func:`nyquist_resolved`) or ``1 + L``
        vanishes on the grid.

    Notes
    -----
    Argument principle: ``1 + L = (closed-loop characteristic) / (open-loop characteristic)``,
    so the counter-clockwise winding equals ``P - Z``, with ``P`` open-loop and ``Z``
    closed-loop poles in the unstable region (right half plane / outside the unit circle).
    """
    v = 1.0 + np.asarray(L_points, complex).reshape(-1)
    if np.any(np.abs(v) == 0):
        raise ValueError("nyquist_winding: 1 + L vanishes on the grid (closed-loop pole on the "
                         "stability boundary)")
    n, step, resid = encirclements(v)
    if not nyquist_resolved(step, resid):
        raise ValueError("nyquist_winding: frequency grid too coarse for 1 + L "
                         f"(a step of {np.degrees(step):.0f} deg)")
    return n


def nyquist_stable(L_points, n_unstable_open_loop: int = 0) -> bool:
    """Closed-loop stability of ``1 / (1 + L)`` by the Nyquist criterion.

    Parameters
    ----------
    L_points : array_like of complex
        See :func:`nyquist_winding`.
    n_unstable_open_loop : int
        Number of open-loop poles of ``L`` in the unstable region.

    Returns
    -------
    bool
        ``True`` when the winding number equals ``n_unstable_open_loop`` (no closed-loop pole
        in the unstable region).
    """
    return nyquist_winding(L_points) == int(n_unstable_open_loop)


def nyquist_check(L, n_open_loop_unstable: int = 0) -> dict:
    """Closed-loop stability from the Nyquist curve of ``L`` on frequency points.

    Parameters
    ----------
    L : array_like, complex, shape (nf,)
        Loop gain on increasing frequencies spanning (nearly) 0 to the Nyquist frequency.
    n_open_loop_unstable : int
        Open-loop poles outside the unit circle (0 for the PD-held robot and a stable ``K``).

    Returns
    -------
    dict
        ``stable`` (bool), ``encirclements`` (counter-clockwise, full contour),
        ``n_closed_loop_unstable`` (``P - N``), ``resolved`` (the grid resolves the curve),
        ``max_step_deg``.
    """
    n, step, resid = encirclements(1.0 + np.asarray(L, complex))
    z = int(n_open_loop_unstable) - n
    resolved = nyquist_resolved(step, resid)
    return {"stable": bool(z == 0 and resolved), "encirclements": n,
            "n_closed_loop_unstable": z, "resolved": resolved,
            "max_step_deg": float(np.degrees(step))}
