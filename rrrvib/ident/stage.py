"""HDF5 adapter of the identify stage."""

from __future__ import annotations

from concurrent.futures import wait
from pathlib import Path

from ..io.artifact import Artifact, write_artifact
from ..io.atomic import check_output
from ..io.background import in_background
from ..io.byproducts import by_product, check_by_products, prepare_dir
from ..io.excite_file import excitation
from ..io.ident_file import ident_tree
from ..io.inputs import read_stage_input
from .options import IdentifyOptions

STAGE = "identify"


def read_input(path) -> Artifact:
    """The identify stage's input: an excitation dataset (the force and accelerometer records)."""
    return read_stage_input(STAGE, path)


def run_identify(art: Artifact, cfg: dict, config_text: str, output, *, force: bool = False,
                 plots: bool = True) -> Path:
    """Identify the excitation dataset ``art`` and write the identify artifact ``output``."""
    from .identify import identify  # python-control, scipy: imported when the stage runs

    opts = IdentifyOptions.from_config(cfg, source=str(art.get("excite/@source")))
    check_output(output, force, [art.path])
    fig_dir = Path(output).parent / "figures"
    if plots:  # a figures path that cannot be a directory fails now, not after the write
        from .plots import figure_names

        check_by_products([fig_dir / n for n in figure_names(excitation(art).axes)], force,
                          [art.path])
        prepare_dir(fig_dir, "figures")
    data = excitation(art).channels()
    res = identify(data, opts)
    if plots:  # drawn in memory meanwhile (the HDF5 write releases the interpreter)
        from .plots import render_identify_figures, save_figures

        figures = in_background(render_identify_figures, res, name="identify-figures")
    try:
        path = write_artifact(output, STAGE, ident_tree(res, data.q_config_rad),
                              config_text=config_text, seed=cfg["seed"], inputs={"excite": art},
                              force=force)
    except BaseException:
        if plots:  # what the drawing thread warns belongs to this failed command, not after it
            wait([figures])
        raise
    if plots:
        with by_product(fig_dir):  # the identification itself is written and complete
            save_figures(figures.result(), fig_dir)
    return path
