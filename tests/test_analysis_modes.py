"""Modes, grid and time base of rrrvib.analysis against closed forms; the package's layering."""

import ast
from pathlib import Path

import control as ct
import numpy as np
import pytest

from rrrvib.analysis import frequency_grid_hz, is_discrete, mode_of

WN = 2 * np.pi * 28.0
ZETA = 0.02


def resonance():
    return ct.tf([WN ** 2], [1.0, 2 * ZETA * WN, WN ** 2])


def test_mode_of_a_second_order_system():
    f, z = mode_of(ct.tf([1.0], [1.0, 30.0]) * resonance(), 25.0)
    assert f == pytest.approx(28.0, rel=1e-12)
    assert z == pytest.approx(ZETA, rel=1e-10)


def test_mode_of_a_discrete_model_maps_z_back_to_s():
    # ZOH maps the poles by z = exp(s dt) exactly: log(z) / dt recovers wn and zeta
    f, z = mode_of(ct.c2d(resonance(), 1e-3, "zoh"), 28.0)
    assert f == pytest.approx(28.0, rel=1e-9)
    assert z == pytest.approx(ZETA, rel=1e-7)


def test_mode_of_picks_the_pair_nearest_the_hint():
    G = resonance() * ct.tf([(2 * np.pi * 180.0) ** 2], [1.0, 0.1 * 2 * np.pi * 180.0,
                                                        (2 * np.pi * 180.0) ** 2])
    assert mode_of(G, 150.0)[0] == pytest.approx(180.0, rel=1e-9)
    assert mode_of(G, 40.0)[0] == pytest.approx(28.0, rel=1e-9)


def test_mode_of_without_a_complex_pair_raises():
    with pytest.raises(ValueError, match="no lightly damped"):
        mode_of(ct.tf([1.0], [1.0, 3.0, 2.0]), 28.0)


@pytest.mark.parametrize("dt, expected", [(0, False), (None, False), (True, True),
                                          (1e-3, True)])
def test_is_discrete(dt, expected):
    assert is_discrete(ct.tf([1.0], [1.0, 0.5], dt)) is expected


def test_grid_below_nyquist_and_a_decade_above_the_fastest_pole():
    Gd = ct.ss(ct.c2d(resonance(), 1e-3, "zoh"))
    f = frequency_grid_hz(Gd, 0.05)
    assert f[0] == 0.05 and f[-1] == pytest.approx(499.9) and f.size == 4000
    assert frequency_grid_hz(ct.ss(resonance()))[-1] == pytest.approx(280.0)


def test_grid_resolves_the_half_power_band_of_a_mode():
    f = frequency_grid_hz(ct.ss(resonance()), 0.05, 500.0, 200, resolve_modes=True)
    assert f[0] == 0.0 and f[-1] == 500.0 and np.all(np.diff(f) > 0)
    sigma_hz = ZETA * 28.0                     # half-power band: 28 +- zeta wn / (2 pi)
    wd_hz = 28.0 * np.sqrt(1 - ZETA ** 2)
    band = f[np.abs(f - wd_hz) <= sigma_hz]
    assert band.size >= 13
    assert np.sum(np.abs(frequency_grid_hz(None, 0.05, 500.0, 200) - wd_hz) <= sigma_hz) <= 1


LEAVES = ("errors", "nyquist_fractions")


def test_analysis_imports_nothing_above_it():
    for leaf in LEAVES:
        src = (Path(__file__).resolve().parents[1] / "rrrvib" / f"{leaf}.py").read_text()
        assert not any(isinstance(n, ast.ImportFrom) and n.level for n in ast.walk(ast.parse(src)))
    root = Path(__file__).resolve().parents[1] / "rrrvib" / "analysis"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                # inside the package, or a leaf module of rrrvib (it imports nothing of rrrvib)
                assert node.level == 1 or (node.level == 2 and node.module in LEAVES), \
                    (path.name, node.module)
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module])
                assert not any(n.startswith("rrrvib") and n.split(".")[-1] not in LEAVES
                               for n in names), (path.name, names)
