"""The identify stage's error."""

from __future__ import annotations

from ..errors import RrrvibError


class IdentificationError(RrrvibError):
    """The data cannot be identified (no excitation, too short, too noisy, unstable fit)."""
