"""The vibration compensator: mixed-sensitivity H-infinity design, discrete, verified.

``design_compensator`` turns the nominal force-to-tip-acceleration model ``G_nom``, the
accelerometer bandpass ``F`` and the multiplicative uncertainty bound ``W_m`` into a discrete
compensator for the controller rate, checks it on the discrete loop (nominal margins, robust
stability, perturbed plants) and returns everything in a :class:`DesignResult`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import control as ct
import scipy.signal as sps

from ..errors import ConfigError
from ..options import AUTO
from ..analysis.closed_loop_modes import (CL_BAND_HZ, CL_DOMINANCE_MIN,
                                          closed_loop_modes_if_computable, dominant_modes,
                                          min_dominant_zeta)
from ..analysis.freqresp import freqresp_points
from ..analysis.grid import frequency_grid_hz
from ..analysis.loop import closed_loop_poles
from ..analysis.lti import count_unstable_poles, discretize_plant
from ..analysis.margins import LoopMargins, loop_margins
from ..analysis.measured import judge_measured
from ..analysis.modes import mode_of
from ..analysis.nyquist import nyquist_stable
from ..nyquist_fractions import PLOT_TOP, TUSTIN_BOUND_TOP
from ..specs import Specs
from .genplant import mixed_sensitivity_plant
from .auto import AUTO_KEYS, resolve_defaults
from .hinf import hinfsyn
from .options import SynthOptions
from .plant_checks import SynthesisError
from .verify import bilinear_c2d, bilinear_d2c, verify_controller
from .weights import (control_weight, notch_control_weight, performance_weight,
                      robustness_weight)

__all__ = ["DesignResult", "design_compensator",
           "filter_ss", "perturb_mode", "loop_checks",
           "implemented_compensator"]

@dataclass
class DesignResult:
    """A designed and verified vibration compensator.

    Attributes
    ----------
    C_d : control.StateSpace
        Discrete compensator ``C`` (filtered acceleration [m/s^2] -> force [N]) at ``dt``,
        loop ``L = P C F``, ``u = -C F y``.
    C_c : control.StateSpace
        Its continuous Tustin equivalent (prewarped at the first mode).
    K_impl : control.StateSpace
        Implemented compensator, accelerometer [m/s^2] -> force [N], ``K_impl = -C F``,
        ``u = K_impl y``: what the simulator and the real-time target run.
    F_d : control.StateSpace
        The accelerometer bandpass as a discrete state-space system.
    F_ba : tuple of ndarray
        The same filter as ``(b, a)``.
    P_d : control.StateSpace
        ZOH-discretised nominal plant (with the computational delay, if any).
    gamma : float
        Verified closed-loop H-infinity level of the weighted problem.
    weights : dict
        ``W_p``, ``W_u``, ``W_t`` (continuous ``TransferFunction``) and ``W_m``.
    genplant : control.StateSpace
        Generalized plant used in synthesis (discrete, or continuous for ``method =
        "continuous"``).
    margins : LoopMargins
        Nominal discrete-loop margins, ``|S|`` reported at the first mode.
    robust_stability : dict
        ``wm_t_peak`` (``max |W_m T|`` on the grid), ``wm_t_peak_freq_hz``, ``satisfied``
        and, when ``rs_exclude_rel > 0``, the same outside the modal band.
    perturbed : list of dict
        Per perturbed plant: the perturbation, ``stable``, ``pm_deg``, ``s_mode_db`` (at the
        perturbed mode), ``s_max_db``.
    specs : dict
        Acceptance checks: name -> ``{"value", "limit", "ok"}``.
    verification : dict
        Independent check of the controller on the generalized plant and of the discrete loop
        (closed-loop poles, Nyquist); ``measured``: one row per measured FRF given to
        :func:`design_compensator` (:func:`rrrvib.analysis.measured.judge_measured`).
    mode_freq_hz : float
        First modal frequency of ``G_nom`` [Hz].
    solver : str
    wall_time_s : float
    info : dict
        Solver information (``gamma_opt``, ...), the full order before reduction,
        ``design_basis`` and ``weights_resolved`` (what the ``"auto"`` options became,
        :func:`rrrvib.synth.auto.resolve_defaults`).
    """

    C_d: ct.StateSpace
    C_c: ct.StateSpace
    K_impl: ct.StateSpace
    F_d: ct.StateSpace
    F_ba: tuple
    P_d: ct.StateSpace
    gamma: float
    weights: dict
    genplant: ct.StateSpace
    margins: LoopMargins
    robust_stability: dict
    perturbed: list
    specs: dict
    verification: dict
    mode_freq_hz: float
    solver: str
    wall_time_s: float
    info: dict = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return float(self.C_d.dt)

    @property
    def order(self) -> int:
        """Order of the compensator ``C`` (``K_impl`` adds the filter's order)."""
        return int(self.C_d.nstates)

    @property
    def passed(self) -> bool:
        """All acceptance checks passed."""
        return all(v["ok"] for v in self.specs.values())

    def loop(self, P_d=None) -> ct.StateSpace:
        """Discrete loop ``L = -P K_impl`` on ``P_d`` (default: the nominal plant)."""
        P_d = self.P_d if P_d is None else P_d
        return ct.ss(-1.0 * (P_d * self.K_impl))


def filter_ss(F_ba, dt: float) -> ct.StateSpace:
    """Discrete state-space form of ``(b, a)`` at ``dt``, built as a cascade of sections.

    The companion realisation of an 8th-order bandpass with poles near ``z = 1`` is so badly
    conditioned that products with the plant lose percent-level accuracy in their frequency
    response; a cascade of second-order sections (``scipy.signal.tf2sos``) keeps it at
    rounding level.
    """
    b, a = (np.atleast_1d(np.asarray(x, float)) for x in F_ba)
    if a.size <= 3:
        return ct.ss(ct.tf(b, a, dt))
    sos = sps.tf2sos(b, a)
    out = None
    for row in sos:
        sec = ct.ss(ct.tf(row[:3], row[3:], dt))
        out = sec if out is None else sec * out
    return ct.ss(out)


def perturb_mode(G, mode_hz: float, freq_scale: float = 1.0, zeta_scale: float = 1.0,
                 gain_scale: float = 1.0) -> ct.StateSpace:
    """``G`` with its mode near ``mode_hz`` moved: ``wn -> freq_scale wn``,
    ``zeta -> zeta_scale zeta``, and the gain scaled by ``gain_scale``.

    The pole pair is replaced in the zero-pole-gain form; zeros and the high-frequency
    asymptote are kept: ``G' = gain_scale G (s^2 + 2 zeta wn s + wn^2) /
    (s^2 + 2 zeta' wn' s + wn'^2)`` without the cancelled factor.
    """
    G = ct.ss(G)
    f, z = mode_of(G, mode_hz)
    p = np.asarray(G.poles())
    zer = np.asarray(ct.zeros(G))
    k = int(np.argmin(np.abs(p - 2 * np.pi * f * (-z + 1j * np.sqrt(1 - z * z)))))
    kc = int(np.argmin(np.abs(p - np.conj(p[k]))))
    keep = np.delete(p, [k, kc])
    w2, z2 = freq_scale * 2 * np.pi * f, min(zeta_scale * z, 0.999)
    new = w2 * (-z2 + np.array([1j, -1j]) * np.sqrt(1 - z2 * z2))
    poles = np.concatenate([keep, new])
    # gain: match the original at a frequency far above the mode
    num = np.real(np.poly(zer))
    den = np.real(np.poly(poles))
    s0 = 2j * np.pi * f * 50.0
    g = complex(G(s0)) / (np.polyval(num, s0) / np.polyval(den, s0))
    return ct.ss(ct.tf(gain_scale * g.real * num, den))


def implemented_compensator(C_d, F_d) -> ct.StateSpace:
    """``K_impl = -C F`` (accelerometer -> force), ``u = K_impl y``."""
    return ct.ss(-1.0 * (C_d * F_d), inputs=["accel_3y"], outputs=["f3_y"])


def loop_checks(K_impl, P_d, mode_hz: float, freq_hz=None) -> dict:
    """Stability (poles and Nyquist) and margins of ``L = -P_d K_impl``.

    Returns ``stable`` (closed-loop poles of ``1/(1 - P K)`` inside the unit circle),
    ``max_pole_abs``, ``nyquist_stable`` and ``margins`` (:class:`LoopMargins` with ``|S|`` at
    ``mode_hz``).
    """
    L = ct.ss(-1.0 * (P_d * K_impl))
    f = frequency_grid_hz(L, 0.05) if freq_hz is None else freq_hz
    poles = closed_loop_poles(P_d, K_impl)
    max_abs = float(np.max(np.abs(poles))) if poles.size else 0.0
    n_ol = count_unstable_poles(L)
    fgrid = np.concatenate([np.geomspace(1e-3, f[0], 50, endpoint=False), f])
    h = freqresp_points(L, fgrid)
    try:
        nyq = nyquist_stable(h, n_ol)
    except ValueError:
        nyq = None
    return {"stable": max_abs < 1.0, "max_pole_abs": max_abs, "nyquist_stable": nyq,
            "n_unstable_open_loop": n_ol,
            "margins": loop_margins(L, f, s_at_hz=mode_hz)}


def weight_center_hz(opts: SynthOptions, mode_hz, G_set=None) -> float:
    """Centre of ``W_p``: the nominal first mode (``wp_center = "nominal"``), or the middle
    of the first modes of ``G_set`` (``"set"``), each the pole pair nearest to ``mode_hz``."""
    if opts.wp_center != "set" or not G_set:
        return float(mode_hz)
    modes = [mode_of(ct.ss(G), mode_hz)[0] for G in G_set]
    return float(0.5 * (min(modes) + max(modes)))


def _weights(opts: SynthOptions, mode_hz, W_m, fs_hz, tustin=None):
    W_p = performance_weight(mode_hz, opts.wp_s_peak_db, opts.wp_s_max_db, opts.wp_rel_width)
    if opts.wu_shape == "notch":
        W_u = notch_control_weight(mode_hz, opts.wu_band_db, opts.wu_high_db, opts.wu_notch_rel)
    else:
        W_u = control_weight(opts.wu_band_db, opts.wu_low_hz, opts.wu_low_db,
                             opts.wu_high_hz, opts.wu_high_db,
                             order_low=opts.wu_order_low, order_high=opts.wu_order_high)
    # the RS check judges |W_m T| up to Nyquist: bound W_m where the discrete W_t acts
    hi = TUSTIN_BOUND_TOP if tustin is not None else PLOT_TOP
    W_t = robustness_weight(W_m, opts.wt_scale, opts.wt_order,
                            band_hz=(1.0, hi * float(fs_hz)), tustin=tustin)
    return W_p, W_u, W_t


def generalized_plant(G_nom, F_ba, W_m, fs_hz: float, opts: SynthOptions | None = None,
                      G_set=None, *, mode_hint_hz: float | None = None,
                      plant_scale: float = 1.0) -> tuple[ct.StateSpace, dict]:
    """The weighted mixed-sensitivity plant the H-infinity synthesis solves.

    ``opts`` is the ``[synth]`` table (default: every default); the first mode is the pole
    pair of ``G_nom`` nearest to ``mode_hint_hz`` (default ``[specs] mode_hz``'s default).
    ``plant_scale = c`` poses the same problem in the control ``u_n = c u``: the plant ``P / c``,
    ``W_u / c`` and ``force_gain c`` (every closed-loop channel, and so gamma, unchanged); the
    synthesis then returns ``c K``. A plant far from unit gain (a displacement in m per N, say
    1e-6) is so brought to the twin's numbers, which the LMI solvers need.

    Returns ``(gp, parts)``: ``gp`` discrete (``method = "discrete"``) or continuous, inputs
    ``[w..., u]``, outputs ``[z..., y]`` with one measurement and one control; ``parts`` holds
    ``G_nom`` (state space), ``mode_hz``, ``mode_zeta``, ``W_p``, ``W_u``, ``W_t``
    (continuous), ``F_d`` and ``P_d`` (discrete filter and ZOH plant).
    """
    opts = SynthOptions() if opts is None else opts
    mode_hint_hz = Specs().mode_hz if mode_hint_hz is None else mode_hint_hz
    dt = 1.0 / float(fs_hz)
    G_nom = ct.ss(G_nom)
    if any(getattr(opts, k) == AUTO for k in AUTO_KEYS):  # the twin's values
        opts = resolve_defaults(opts, Specs().at_mode(mode_hint_hz), G_nom)[0]
    if not G_nom.isctime(strict=True):
        raise SynthesisError("ill_posed", "G_nom must be a continuous-time model")
    try:
        mode_hz, mode_zeta = mode_of(G_nom, mode_hint_hz)
    except ValueError:
        raise SynthesisError("ill_posed",
                             "G_nom has no lightly damped (complex) pole pair") from None
    alpha = _prewarp_alpha(mode_hz, dt)
    W_p, W_u, W_t = _weights(opts, weight_center_hz(opts, mode_hz, G_set), W_m, fs_hz,
                             (alpha, dt) if opts.method == "discrete" else None)
    F_d = filter_ss(F_ba, dt)
    P_d = discretize_plant(G_nom, dt, opts.delay_samples)
    if opts.method == "discrete":
        wd = [bilinear_c2d(ct.ss(W), alpha, dt) for W in (W_p, W_u, W_t)]
        c = float(plant_scale)
        gp = mixed_sensitivity_plant(_times(P_d, 1.0 / c), F_d, wd[0], _times(wd[1], 1.0 / c),
                                     wd[2], force_gain=opts.force_gain * c,
                                     noise_gain=opts.noise_gain)
    else:
        if opts.delay_samples:
            raise ConfigError("[synth] delay_samples needs method = 'discrete'")
        F_c = bilinear_d2c(F_d, 2.0 / dt)
        c = float(plant_scale)
        gp = mixed_sensitivity_plant(_times(G_nom, 1.0 / c), F_c, ct.ss(W_p),
                                     _times(ct.ss(W_u), 1.0 / c), ct.ss(W_t),
                                     force_gain=opts.force_gain * c, noise_gain=opts.noise_gain)
    return gp, {"G_nom": G_nom, "mode_hz": mode_hz, "mode_zeta": mode_zeta, "W_p": W_p,
                "W_u": W_u, "W_t": W_t, "F_d": F_d, "P_d": P_d, "plant_scale": float(plant_scale)}


def _times(sys, k: float):
    """``k sys``; ``sys`` itself for ``k = 1`` (the twin's problem, bit for bit)."""
    return sys if k == 1.0 else sys * k


def design_compensator(G_nom, F_ba, W_m, fs_hz: float, opts: SynthOptions | None = None,
                       specs: Specs | None = None, *, solver: str | None = None, G_set=None,
                       progress=None, source: str = "twin", band_hz=None,
                       measured=None, variant=None) -> DesignResult:
    """Design, discretise and verify the vibration compensator.

    Parameters
    ----------
    G_nom : control LTI
        Continuous nominal model, force [N] -> tip acceleration [m/s^2].
    F_ba : tuple (b, a)
        Discrete accelerometer bandpass at ``fs_hz``.
    W_m : control LTI
        Continuous multiplicative uncertainty bound, ``|G_i / G_nom - 1| <= |W_m|``.
    fs_hz : float
        Controller rate [Hz].
    opts : SynthOptions, optional
        The ``[synth]`` table (default: every default).
    specs : Specs, optional
        The ``[specs]`` table: where the first mode is sought and the acceptance limits the
        design is verified against (default: every default).
    solver : {"lmi", "riccati"}, optional
        Overrides ``opts.solver``.
    G_set : sequence of control LTI, optional
        Further plants (e.g. the per-configuration fits) checked like the perturbed plants.
    progress : callable, optional
        Called with a short message at each step.
    source : {"twin", "import"}
        Where the identification's data came from: how the ``"auto"`` options and
        ``[specs] mode_hz = "auto"`` resolve (:func:`rrrvib.synth.auto.resolve_defaults`).
    band_hz : (float, float), optional
        The identification's lines [Hz] (where an ``"auto"`` mode of imported data is sought).
    measured : sequence of (name, freq_hz, P, reliable[, model]), optional
        Measured FRFs of the loop's plant (and the identified model of each, which fills the
        gaps of the Nyquist count); the loop on each is judged against ``specs``
        (:func:`rrrvib.analysis.measured.judge_measured`): ``verification["measured"]`` holds
        the rows and ``specs["measured_frf"]`` how many passed.
    variant : rrrvib.synth.auto.AutoVariant, optional
        A variant of the ``"auto"`` design of imported data.

    Returns
    -------
    DesignResult

    Raises
    ------
    SynthesisError
        When synthesis fails or the discrete loop with the nominal plant is unstable.

    Notes
    -----
    Kostic, de Jager and Steinbuch, section 4: the compensator ``C`` regulates the filtered
    tip acceleration, ``L = P C F``, designed by H-infinity mixed sensitivity
    (:func:`rrrvib.synth.genplant.mixed_sensitivity_plant`). With ``method = "discrete"`` the
    plant is ZOH-discretised, the weights Tustin-discretised (prewarped at the mode) and the
    discrete problem is solved exactly through the w-plane; the controller's continuous
    equivalent is reported for reference.
    """
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    opts = SynthOptions() if opts is None else opts
    specs = Specs() if specs is None else specs
    opts, specs, basis = resolve_defaults(opts, specs, G_nom, source=source, band_hz=band_hz,
                                          variant=variant)
    solver = solver or opts.solver
    dt = 1.0 / float(fs_hz)
    say("building generalized plant")
    # the synthesis in the twin's numbers: the plant divided by its gain relative to the twin's
    gp, parts = generalized_plant(G_nom, F_ba, W_m, fs_hz, opts, G_set, mode_hint_hz=specs.mode_hz,
                                  plant_scale=basis.gain_ratio)
    scale = parts["plant_scale"]
    G_nom, mode_hz, mode_zeta = parts["G_nom"], parts["mode_hz"], parts["mode_zeta"]
    W_p, W_u, W_t, F_d, P_d = (parts[k] for k in ("W_p", "W_u", "W_t", "F_d", "P_d"))
    say(f"synthesis ({solver}, {gp.nstates} states)")
    engine = {"engine": opts.lmi_engine} if solver == "lmi" else {}
    K, _, gam, info = hinfsyn(gp, 1, 1, solver=solver, backoff=opts.backoff, **engine)
    K = _times(ct.ss(K), 1.0 / scale)
    info = dict(info, full_order=int(K.nstates), plant_scale=scale)

    alpha_mode = _prewarp_alpha(mode_hz, dt)
    if opts.method == "discrete":
        C_d = ct.ss(-1.0 * K)
    else:
        C_d = bilinear_c2d(ct.ss(-1.0 * K), alpha_mode, dt)
    if opts.reduce_order and opts.reduce_order < C_d.nstates:
        from .reduce import balanced_truncation
        say(f"reducing compensator {C_d.nstates} -> {opts.reduce_order}")
        C_d, hsv = balanced_truncation(C_d, opts.reduce_order)
        info["hankel_singular_values"] = hsv
    C_d = ct.ss(C_d.A, C_d.B, C_d.C, C_d.D, dt, inputs=["accel_f"], outputs=["f3_y"])
    C_c = bilinear_d2c(C_d, alpha_mode)
    K_impl = implemented_compensator(C_d, F_d)

    say("verifying")
    result = _verify(C_d, K_impl, F_d, P_d, G_nom, W_m, gp, gam, opts, specs, mode_hz, G_set, dt,
                     basis.cl_band_hz, scale)
    checks = result.pop("specs")
    if measured is not None:
        rows = _judge_measured(K_impl, measured, specs, mode_hz)
        result["measured"] = rows
        checks["measured_frf"] = {"value": sum(r["passed"] for r in rows), "limit": len(rows),
                                  "ok": all(r["passed"] for r in rows)}
    specs = checks
    info = dict(info, design_basis=basis.as_dict(),
                weights_resolved={k: getattr(opts, k) for k in AUTO_KEYS})
    out = DesignResult(C_d=C_d, C_c=C_c, K_impl=K_impl, F_d=F_d,
                       F_ba=tuple(np.atleast_1d(np.asarray(x, float)) for x in F_ba),
                       P_d=P_d, gamma=float(result.pop("gamma")),
                       weights={"W_p": W_p, "W_u": W_u, "W_t": W_t, "W_m": ct.tf(W_m)},
                       genplant=gp, margins=result.pop("margins"),
                       robust_stability=result.pop("robust_stability"),
                       perturbed=result.pop("perturbed"), specs=specs,
                       verification=result, mode_freq_hz=mode_hz, solver=solver,
                       wall_time_s=0.0, info=dict(info, mode_zeta=mode_zeta))
    out.wall_time_s = time.perf_counter() - t0
    return out


def _prewarp_alpha(f_hz: float, dt: float) -> float:
    w = 2 * np.pi * f_hz
    return w / np.tan(w * dt / 2.0)


def _judge_measured(K_impl, measured, specs: Specs, mode_hz: float) -> list[dict]:
    """One row per measured FRF (:func:`rrrvib.analysis.measured.judge_measured`)."""
    n_ol = count_unstable_poles(K_impl)
    rows = []
    for name, freq_hz, P, reliable, *model in measured:
        row, _ = judge_measured(name, freq_hz, P, K_impl, specs, mode_ref_hz=mode_hz,
                                reliable=reliable, n_open_loop_unstable=n_ol,
                                model=model[0] if model else None)
        rows.append(row)
    return rows


def _verify(C_d, K_impl, F_d, P_d, G_nom, W_m, gp, gam, opts: SynthOptions, specs: Specs,
            mode_hz, G_set, dt, cl_band_hz=CL_BAND_HZ, plant_scale: float = 1.0) -> dict:
    nominal = loop_checks(K_impl, P_d, mode_hz)
    if not nominal["stable"]:
        raise SynthesisError("verification", "discrete loop with the nominal plant is unstable "
                             f"(max |z| = {nominal['max_pole_abs']:.6f})")
    rec = {"loop_stable": True, "loop_max_pole_abs": nominal["max_pole_abs"],
           "loop_nyquist_stable": nominal["nyquist_stable"]}
    # the delivered controller on the synthesis problem, independently of the solver
    if gp.isdtime(strict=True):
        K_syn = ct.ss((-plant_scale) * C_d)
        v = verify_controller(gp, K_syn, 1, 1, gam, rtol=1e-3)
        rec["genplant_check"] = v
        reduced = 0 < opts.reduce_order < int(gp.nstates)
        if not v["stable"] or not (v["ok"] or reduced):
            # a reduced compensator is judged by its own recomputed level, not the full one's
            raise SynthesisError("verification", "the delivered compensator fails the "
                                 f"generalized-plant check: {v['reason'] or 'norm above gamma'}")
        gamma = v["norm"]
    else:
        gamma = gam
        rec["genplant_check"] = None
    m = nominal["margins"]

    # robust stability ||W_m T|| on the discrete loop
    f = frequency_grid_hz(P_d, 0.05)
    L = freqresp_points(ct.ss(-1.0 * (P_d * K_impl)), f)
    T = L / (1.0 + L)
    wm = freqresp_points(ct.tf(W_m), f)
    wt = np.abs(wm * T)
    k = int(np.argmax(wt))
    rs = {"wm_t_peak": float(wt[k]), "wm_t_peak_freq_hz": float(f[k]),
          "satisfied": bool(wt[k] < 1.0)}
    if opts.rs_exclude_rel > 0:
        band = np.abs(f / mode_hz - 1.0) <= opts.rs_exclude_rel
        k2 = int(np.argmax(np.where(band, -np.inf, wt)))
        rs.update(outside_mode_peak=float(wt[k2]), outside_mode_peak_freq_hz=float(f[k2]),
                  exclude_band_hz=(mode_hz * (1 - opts.rs_exclude_rel),
                                   mode_hz * (1 + opts.rs_exclude_rel)),
                  outside_mode_satisfied=bool(wt[k2] < 1.0))

    perturbed = []
    cases = [({"freq_scale": fs, "zeta_scale": zs, "gain_scale": gs},
              perturb_mode(G_nom, mode_hz, fs, zs, gs))
             for fs in opts.perturb_freq_scale for zs in opts.perturb_zeta_scale
             for gs in opts.perturb_gain_scale]
    cases += [({"set_index": i}, G) for i, G in enumerate(G_set or [])]
    for desc, G in cases:
        Pd = discretize_plant(G, dt, opts.delay_samples)
        try:
            fi, _ = mode_of(G, mode_hz)
        except ValueError:
            fi = mode_hz
        chk = loop_checks(K_impl, Pd, fi, f)
        mi = chk["margins"]
        perturbed.append(dict(desc, stable=chk["stable"], mode_freq_hz=fi, pm_deg=mi.pm_deg,
                              gm_db=mi.gm_db, s_mode_db=mi.s_at_db, s_max_db=mi.s_max_db,
                              zeta_cl_min=_cl_min_zeta(Pd, K_impl, cl_band_hz)))
    rec["closed_loop_modes"] = cl = _closed_loop_record(P_d, K_impl, perturbed, cl_band_hz)

    specs = {
        # |PM|: with several crossovers a negative PM is a margin against phase lead
        "phase_margin_deg": {"value": abs(m.pm_deg), "limit": specs.pm_min_deg,
                             "ok": bool(abs(m.pm_deg) >= specs.pm_min_deg)},
        "s_mode_db": {"value": m.s_at_db, "limit": specs.s_at_mode_max_db,
                      "ok": bool(m.s_at_db <= specs.s_at_mode_max_db)},
        "s_max_db": {"value": m.s_max_db, "limit": specs.s_max_db,
                     "ok": bool(m.s_max_db <= specs.s_max_db)},
        "perturbed_stable": {"value": sum(p["stable"] for p in perturbed),
                             "limit": len(perturbed),
                             "ok": all(p["stable"] for p in perturbed)},
        "closed_loop_zeta": {"value": cl["min_zeta"], "limit": specs.cl_zeta_min,
                             "ok": bool(cl["min_zeta"] >= specs.cl_zeta_min)},
    }
    return dict(rec, gamma=gamma, margins=m, robust_stability=rs, perturbed=perturbed,
                specs=specs)


def _cl_min_zeta(P_d, K_impl, band_hz) -> float:
    """Smallest damping of the dominant closed-loop modes; ``-inf`` when not computable (the
    check then fails rather than passes)."""
    modes = closed_loop_modes_if_computable(P_d, K_impl, band_hz=band_hz)
    return -np.inf if modes is None else min_dominant_zeta(modes)


def _closed_loop_record(P_d, K_impl, perturbed, band_hz=CL_BAND_HZ) -> dict:
    """The dominant closed-loop modes (force -> tip) of the nominal loop and the smallest
    damping ratio over the nominal and the set's models
    (:func:`rrrvib.analysis.closed_loop_modes.closed_loop_modes`)."""
    modes = closed_loop_modes_if_computable(P_d, K_impl, band_hz=band_hz)
    nominal = dominant_modes(modes or [])
    nom_zeta = -np.inf if modes is None else min_dominant_zeta(nominal)
    set_zeta = [p["zeta_cl_min"] for p in perturbed if "set_index" in p]
    zetas = np.array([nom_zeta, *set_zeta], float)
    # a loop without a dominant mode in the band has nothing to ring: NaN does not count;
    # -inf (damping not computable) does, and fails the check
    counted = zetas[~np.isnan(zetas)]
    min_zeta = float(np.min(counted)) if counted.size else float("inf")
    return {"band_hz": list(band_hz), "dominance_min": CL_DOMINANCE_MIN,
            "nominal": [m.as_dict() for m in nominal], "nominal_min_zeta": nom_zeta,
            "set_min_zeta": set_zeta, "min_zeta": min_zeta}
