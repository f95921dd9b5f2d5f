"""The validation result (``validate.h5``): its tree and its reader.

Written by the validate stage; the summary is also written as ``summary.json`` beside it.
Layout: ``docs/data-format.md``; schema: :data:`SCHEMAS["validate"] <rrrvib.io.schema.SCHEMAS>`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from ..errors import DataFormatError
from .artifact import read_artifact
from .jsonsafe import json_safe

__all__ = ["STAGE", "ValidationResult", "validate_tree", "read_validation"]

STAGE = "validate"


def validate_tree(summary: dict, arrays: dict) -> dict:
    """The validation file's content: ``summary_json`` (the summary as JSON text,
    :func:`~rrrvib.io.jsonsafe.json_safe`) and the ``arrays`` behind every figure."""
    return {"summary_json": json.dumps(json_safe(summary), sort_keys=True), "arrays": arrays}


@dataclass(frozen=True)
class ValidationResult:
    """A validation file as read back: the summary and the nested dict of arrays."""

    path: object
    summary: dict
    arrays: dict = field(repr=False)


def read_validation(path) -> ValidationResult:
    """Read, check and return the validation result at ``path``."""
    art = read_artifact(path, STAGE)
    try:
        summary = json.loads(art.get("summary_json"))
    except (TypeError, ValueError):
        raise DataFormatError(f"{path}: dataset 'summary_json' is not JSON text") from None
    if not isinstance(summary, dict):
        raise DataFormatError(f"{path}: dataset 'summary_json' is not a JSON object")
    return ValidationResult(path=art.path, summary=summary, arrays=art.data.get("arrays", {}))
