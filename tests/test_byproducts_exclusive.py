"""By-products (summary.json, report/, figures/*.png, .mat/SOS exports) are created like the
main output: checked before the stage computes, and renamed into place exclusively, so a file
that another command created meanwhile is never replaced without --force."""

from __future__ import annotations

import numpy as np
import pytest

from rrrvib.errors import OutputError
from rrrvib.io import byproducts


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    return fig


def _write_json(path):
    byproducts.write_json(path, {"a": 1})


def _write_png(path):
    byproducts.save_figure(_figure(), path)


def _write_pngs(path):
    from rrrvib.plotting import write_pngs

    write_pngs([(path.name, b"\x89PNG new")], path.parent)


def _write_mat(path):
    from rrrvib.synth import export

    orig = export.mat_dict
    export.mat_dict = lambda result: {"x": np.arange(3.0)}
    try:
        export.export_mat(None, path)
    finally:
        export.mat_dict = orig


WRITERS = {"summary.json": _write_json, "fig.png": _write_png, "figs.png": _write_pngs,
           "synth_y.mat": _write_mat}


@pytest.mark.parametrize("name", sorted(WRITERS))
def test_by_product_appearing_meanwhile_is_not_replaced(tmp_path, name):
    path = tmp_path / name
    byproducts.forget_checks()
    byproducts.check_by_products([path], force=False)      # nothing there yet: allowed
    path.write_bytes(b"written by another command")        # ... which another command makes
    with pytest.raises(OutputError, match="output exists"):
        WRITERS[name](path)
    assert path.read_bytes() == b"written by another command"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]   # no temporary left


@pytest.mark.parametrize("name", sorted(WRITERS))
def test_by_product_replaced_with_force_and_outside_a_stage(tmp_path, name):
    path = tmp_path / name
    byproducts.forget_checks()
    path.write_bytes(b"old")
    byproducts.check_by_products([path], force=True)
    WRITERS[name](path)
    assert path.read_bytes() != b"old"
    path.write_bytes(b"old")
    WRITERS[name](path)          # a file no stage checked (a figure saved from Python)
    assert path.read_bytes() != b"old"


def test_existing_by_product_refused_before_the_stage(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("{}")
    with pytest.raises(OutputError, match="output exists"):
        byproducts.check_by_products([path], force=False)
