"""Parameters of the digital twin: the robot, its motion controller and its accelerometer.

``TwinParams.from_config(cfg)`` reads the ``[robot]``, ``[controller]`` and ``[sensor]`` tables of
the parsed configuration; a missing key takes the default of its field (documented in
``docs/twin.md``), an unknown key or an invalid value raises :class:`TwinConfigError` (a
``ValueError``) naming it.

The compiled simulator does not take these objects: :meth:`TwinParams.pack` flattens them into
float arrays whose layout is given by the ``P_*`` indices below.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ConfigError
from ..options import Options, option
from . import beam


class TwinConfigError(ConfigError, ValueError):
    """A ``[robot]``, ``[controller]`` or ``[sensor]`` key is unknown or has an invalid value."""


# --- layout of the packed plant/model parameter vector (see TwinParams.pack) -----------------
P_D1, P_L2, P_L3, P_G = 0, 1, 2, 3
P_I1 = 4                                   # link 1 inertia about z0 [kg m^2]
P_M2, P_LC2, P_I2XX, P_I2YY, P_I2ZZ = 5, 6, 7, 8, 9
P_M3, P_C3X, P_P3XX = 10, 11, 12           # link 3 mass, first and second moment along x3
P_J3X, P_J3Y, P_J3Z = 13, 14, 15           # rigid (hub) inertia of link 3 about the elbow
P_E = 16                                   # e_1, e_2
P_H = 18                                   # h_1, h_2
P_MM = 20                                  # modal mass M11, M12, M22
P_KY = 23                                  # y3 stiffness K11, K12, K22
P_KZ = 26                                  # z3 stiffness
P_DY = 29                                  # y3 damping D11, D12, D22
P_DZ = 32                                  # z3 damping
P_FV = 35                                  # viscous friction (3)
P_FC = 38                                  # Coulomb friction (3)
P_EPS = 41                                 # Coulomb smoothing velocity [rad/s]
P_PHIL = 42                                # phi_k(L) (2)
P_TLIM = 44                                # torque limits (3)
N_PARAMS = 47




#: joint angles of configurations and references are bounded to one turn either way [rad]
ANGLE_MAX_RAD = 2 * math.pi


@dataclass(frozen=True)
class RobotParams(Options):
    """Geometry, inertia, friction and the flexible tube of the RRR robot (``[robot]``).

    Joint 1 is vertical, joints 2 and 3 horizontal and parallel (standard DH: a = (0, l2, l3),
    alpha = (pi/2, 0, 0), d = (d1, 0, 0)). Link 3 is a plastic tube clamped at joint 3; the
    origin of frame 3 is the end of the undeformed tube.
    """

    TABLE: ClassVar[str] = "robot"

    d1_m: float = option(0.5, lo=0.0, hi=100.0)
    l2_m: float = option(0.5, lo=1e-3, hi=100.0)
    l3_m: float = option(0.63, lo=1e-3, hi=100.0)
    gravity_m_s2: float = option(9.81, lo=0.0, hi=100.0)
    joint1_inertia_kg_m2: float = option(0.8, lo=0.0, lo_open=True, hi=1e4)
    link2_mass_kg: float = option(6.5, lo=0.0, lo_open=True, hi=1e4)
    link2_com_m: float = option(0.25, lo=-100.0, hi=100.0)
    link2_inertia_kg_m2: tuple = option((0.02, 0.15, 0.15), lo=0.0, hi=1e4)
    link3_hub_mass_kg: float = option(2.5, lo=0.0, hi=1e4)
    link3_hub_inertia_kg_m2: tuple = option((0.01, 0.3, 0.3), lo=0.0, hi=1e4)
    tube_mass_per_length_kg_m: float = option(0.31, lo=0.0, lo_open=True, hi=1e3)
    tube_ei_y_nm2: float = option(181.86, lo=0.0, lo_open=True, hi=1e9)
    tube_ei_z_nm2: float = option(181.86, lo=0.0, lo_open=True, hi=1e9)
    tip_mass_kg: float = option(0.0332, lo=0.0, hi=1e3)
    modal_damping: tuple = option((0.006, 0.006), lo=0.0, hi=1.0)
    friction_viscous_nm_s_rad: tuple = option((0.5, 0.3, 0.02), lo=0.0, hi=1e4)
    friction_coulomb_nm: tuple = option((0.8, 0.5, 0.05), lo=0.0, hi=1e4)
    friction_smoothing_rad_s: float = option(0.05, lo=0.0, hi=1e3)
    torque_limit_nm: tuple = option((120.0, 60.0, 15.0), lo=0.0, lo_open=True, hi=1e6)
    model_mismatch: float = option(0.02, lo=-0.5, hi=0.5, lo_open=True, hi_open=True)

    def check(self) -> None:
        if min(self.friction_coulomb_nm) > 0 and self.friction_smoothing_rad_s <= 0:
            raise TwinConfigError("[robot] friction_smoothing_rad_s must be > 0 with Coulomb "
                                  "friction")

    def beam(self, axis: str = "y") -> dict:
        """Modal integrals of the tube for bending along ``axis`` (``"y"`` or ``"z"``)."""
        ei = self.tube_ei_y_nm2 if axis == "y" else self.tube_ei_z_nm2
        return beam.modal_integrals(self.l3_m, self.tube_mass_per_length_kg_m, self.tip_mass_kg,
                                    ei, n_modes=2)


@dataclass(frozen=True)
class ControllerParams(Options):
    """Computed-torque motion controller, eq. (5)-(6), encoders and velocity observer
    (``[controller]``).

    ``Kp = wn^2``, ``Kd = 2 zeta wn * kd_scale`` with ``wn = 2 pi bandwidth_hz`` per joint.
    """

    TABLE: ClassVar[str] = "controller"

    fs_hz: float = option(1000.0, lo=1.0, hi=1e5)
    substeps: int = option(4, lo=1, hi=100)
    bandwidth_hz: tuple = option((5.0, 5.0, 5.0), lo=0.0, lo_open=True, hi=1e4)
    damping_ratio: tuple = option((0.6, 0.6, 0.6), lo=0.0, lo_open=True, hi=10.0)
    kd_scale: tuple = option((1.0, 1.0, 1.0), lo=0.0, lo_open=True, hi=1e3)
    counts_per_rev: int = option(1048576, lo=4, hi=2**40)
    observer_bandwidth_hz: float = option(100.0, lo=0.0, lo_open=True, hi=1e5)

    def check(self) -> None:
        if max(self.bandwidth_hz) >= self.fs_hz / 10:
            raise TwinConfigError("[controller] bandwidth_hz must be well below fs_hz / 10")
        if self.observer_bandwidth_hz >= self.fs_hz / 4:
            raise TwinConfigError("[controller] observer_bandwidth_hz must be below fs_hz / 4")

    @property
    def kp(self) -> np.ndarray:
        """Proportional gains [1/s^2] (eq. 6)."""
        wn = 2 * np.pi * np.asarray(self.bandwidth_hz)
        return wn**2

    @property
    def kd(self) -> np.ndarray:
        """Derivative gains [1/s] (eq. 6), including ``kd_scale``."""
        wn = 2 * np.pi * np.asarray(self.bandwidth_hz)
        return 2 * np.asarray(self.damping_ratio) * wn * np.asarray(self.kd_scale)


_DEFAULT_CROSSTALK = ((1.0, 0.02, -0.015), (0.012, 1.0, 0.025), (-0.018, 0.03, 1.0))


@dataclass(frozen=True)
class SensorParams(Options):
    """Triaxial accelerometer at the origin of frame 3, axes along frame 3 (``[sensor]``).

    Output = high-pass(C · specific force in frame 3) + white noise, with ``C`` the cross-talk
    matrix (unit diagonal, off-diagonal transverse sensitivity).
    """

    TABLE: ClassVar[str] = "sensor"

    highpass_hz: float = option(3.0, lo=0.0, lo_open=True, hi=1e4)
    noise_rms_m_s2: float = option(0.003, lo=0.0, hi=1e3)
    crosstalk: tuple = option(_DEFAULT_CROSSTALK, lo=-10.0, hi=10.0)

    def check(self) -> None:
        if abs(np.linalg.det(np.asarray(self.crosstalk, dtype=float))) < 1e-3:
            raise TwinConfigError("[sensor] crosstalk must be an invertible 3x3 matrix "
                                  "(|det| >= 1e-3)")


@dataclass(frozen=True)
class TwinParams:
    """All parameters of the digital twin; the checks between its tables run on construction."""

    robot: RobotParams = field(default_factory=RobotParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    sensor: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self):
        if self.sensor.highpass_hz >= self.controller.fs_hz / 4:
            raise TwinConfigError("[sensor] highpass_hz must be below [controller] fs_hz / 4")

    @classmethod
    def from_config(cls, cfg: dict) -> "TwinParams":
        """Build the parameters from the whole parsed configuration dict.

        Raises
        ------
        TwinConfigError
            On an unknown key in ``[robot]``, ``[controller]`` or ``[sensor]`` or an invalid value.
        """
        try:
            return cls(robot=RobotParams.from_config(cfg),
                       controller=ControllerParams.from_config(cfg),
                       sensor=SensorParams.from_config(cfg))
        except TwinConfigError:
            raise
        except ConfigError as exc:
            raise TwinConfigError(str(exc)) from None

    def replace(self, **sections) -> "TwinParams":
        """Copy with fields of its tables replaced (:func:`dataclasses.replace` on each), e.g.
        ``p.replace(controller={"kd_scale": (1, 1, 3)})``."""
        unknown = sorted(set(sections) - {"robot", "controller", "sensor"})
        if unknown:
            raise TwinConfigError(f"unknown parameter section(s): {unknown}")
        return dataclasses.replace(self, **{name: dataclasses.replace(getattr(self, name), **kw)
                                            for name, kw in sections.items()})

    # --- derived quantities ------------------------------------------------------------------
    @property
    def encoder_step_rad(self) -> float:
        """Angle of one encoder count [rad]."""
        return 2 * math.pi / self.controller.counts_per_rev

    def pack(self, mismatch: bool = False) -> np.ndarray:
        """Flat parameter vector for the compiled kernels (layout ``P_*``).

        Parameters
        ----------
        mismatch : bool
            If true, every inertial parameter is scaled by ``1 + robot.model_mismatch``: the
            rigid model the computed-torque controller uses.
        """
        return _pack(self.robot, bool(mismatch)).copy()


@functools.lru_cache(maxsize=64)
def _pack(r: RobotParams, mismatch: bool) -> np.ndarray:
    by, bz = r.beam("y"), r.beam("z")
    s = 1.0 + (r.model_mismatch if mismatch else 0.0)
    p = np.zeros(N_PARAMS)
    p[P_D1], p[P_L2], p[P_L3], p[P_G] = r.d1_m, r.l2_m, r.l3_m, r.gravity_m_s2
    p[P_I1] = s * r.joint1_inertia_kg_m2
    p[P_M2], p[P_LC2] = s * r.link2_mass_kg, r.link2_com_m
    p[P_I2XX:P_I2ZZ + 1] = s * np.asarray(r.link2_inertia_kg_m2)
    L, rho_a, mt = r.l3_m, r.tube_mass_per_length_kg_m, r.tip_mass_kg
    p[P_M3] = s * (rho_a * L + mt + r.link3_hub_mass_kg)
    p[P_C3X] = s * (rho_a * L**2 / 2 + mt * L)
    p[P_P3XX] = s * (rho_a * L**3 / 3 + mt * L**2)
    p[P_J3X:P_J3Z + 1] = s * np.asarray(r.link3_hub_inertia_kg_m2)
    p[P_E:P_E + 2] = s * by["e"]
    p[P_H:P_H + 2] = s * by["h"]
    mm = s * by["mass"]
    p[P_MM:P_MM + 3] = mm[0, 0], mm[0, 1], mm[1, 1]
    for off, b in ((P_KY, by), (P_KZ, bz)):
        k = b["stiffness"]
        p[off:off + 3] = k[0, 0], k[0, 1], k[1, 1]
    for off, b in ((P_DY, by), (P_DZ, bz)):
        d = damping_matrix(b, r.modal_damping)
        p[off:off + 3] = d[0, 0], d[0, 1], d[1, 1]
    p[P_FV:P_FV + 3] = r.friction_viscous_nm_s_rad
    p[P_FC:P_FC + 3] = r.friction_coulomb_nm
    p[P_EPS] = max(r.friction_smoothing_rad_s, 1e-12)
    p[P_PHIL:P_PHIL + 2] = by["phi_tip"]
    p[P_TLIM:P_TLIM + 3] = r.torque_limit_nm
    p.setflags(write=False)
    return p


def damping_matrix(b: dict, zeta) -> np.ndarray:
    """Modal damping matrix ``M Phi diag(2 zeta w) Phi^T M`` of the clamped beam (mass-normalised
    eigenvectors Phi of ``(K, M)``)."""
    from scipy.linalg import eigh

    w2, phi = eigh(b["stiffness"], b["mass"])
    w = np.sqrt(np.maximum(w2, 0.0))
    mp = b["mass"] @ phi
    return mp @ np.diag(2 * np.asarray(zeta) * w) @ mp.T
