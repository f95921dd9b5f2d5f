"""The identify stage's error."""

from __future__ import annotations

from ..errors import RrrvibError


class IdentificationError(RrrvibError):
    """The data cannot be identified (no excitation, too short, too noisy, unstable fit)."""


class FitMisfitError(IdentificationError):
    """A fit misses its FRF by more than ``fit_error_max_db`` beyond the FRF's noise;
    ``estimator`` is the FRF's ("lpm", "lrm", "h1", "periodic", "h1_mimo")."""

    def __init__(self, message: str, estimator: str = ""):
        super().__init__(message)
        self.estimator = estimator
