"""Test vectors of an exported compensator: input sequences, expected outputs, error measure.

The input is three segments of ``n_segment`` samples each: unit-variance white noise, a unit
step and a unit-amplitude sine at the first mode [m/s^2]; the compensator starts from zero
state. The expected output is the float64 state-space recursion of the implemented compensator
as the synth stage stored it (the matrices the twin's loop runs), not of the exported
realisation, so the vectors also check that the export is the same system.
"""

from __future__ import annotations

import io

import numpy as np

from .realization import ss_recursion

__all__ = ["N_SEGMENT", "vector_input", "relative_error", "expected_output", "vectors_csv",
           "read_vectors_csv"]

#: samples per segment (noise, step, sine): 5 s each at 1 kHz
N_SEGMENT = 5000


def vector_input(fs_hz: float, mode_hz: float, n_segment: int = N_SEGMENT,
               seed: int = 15) -> np.ndarray:
    """Noise, step and sine segments [m/s^2] (see the module docstring)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_segment) / float(fs_hz)
    return np.concatenate([rng.standard_normal(n_segment), np.ones(n_segment),
                           np.sin(2.0 * np.pi * float(mode_hz) * t)])



def relative_error(u, u_ref) -> float:
    """``max |u - u_ref| / rms(u_ref)``: the worst error relative to the output's rms."""
    u, u_ref = np.asarray(u, float), np.asarray(u_ref, float)
    return float(np.max(np.abs(u - u_ref)) / np.sqrt(np.mean(u_ref ** 2)))


def expected_output(K_abcd, y) -> np.ndarray:
    """The float64 recursion of ``K_abcd = (A, B, C, D)`` on ``y``."""
    return ss_recursion(*K_abcd, y, np.float64)


def vectors_csv(y, u, input_name: str, output_name: str) -> str:
    """CSV text with the header ``k,<input_name>,<output_name>`` and 17 significant digits."""
    buf = io.StringIO()
    buf.write(f"k,{input_name},{output_name}\n")
    for k, (a, b) in enumerate(zip(np.asarray(y, float), np.asarray(u, float))):
        buf.write(f"{k},{a:.17g},{b:.17g}\n")
    return buf.getvalue()


def read_vectors_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """``(y, u)`` of a test-vector CSV written by :func:`vectors_csv`."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 1], data[:, 2]
