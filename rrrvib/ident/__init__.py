"""Identification core: parametric FRF fit, nominal model, uncertainty weight.

Pure numerics (arrays and python-control models in and out); the HDF5/CLI
adapter lives in :mod:`rrrvib.ident.stage`. The names below are loaded on first use, so that
the stage's options and adapter import without python-control.
"""

__all__ = [
    "fit_tf", "frf_weight", "modal_parameters", "DEFAULT_NB", "DEFAULT_NA",
    "frequency_response", "nominal_model", "multiplicative_uncertainty", "relative_error",
]

_HOME = {"fit_tf": "tf_fit", "frf_weight": "tf_fit", "modal_parameters": "tf_fit",
         "DEFAULT_NB": "tf_fit", "DEFAULT_NA": "tf_fit", "frequency_response": "uncertainty",
         "nominal_model": "uncertainty", "multiplicative_uncertainty": "uncertainty",
         "relative_error": "uncertainty"}


def __getattr__(name):
    if name in _HOME:
        import importlib

        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
