"""What each stage reads of its input artifact, and reading it in the background.

h5py releases the GIL while it reads and decompresses, so a stage's input can be loaded in a
thread while the stage imports its numerical libraries (python-control and scipy.signal take
longer to import than the read takes).
"""

from __future__ import annotations

from concurrent.futures import Future

from .artifact import Artifact, read_artifact
from .background import in_background
from .provenance import check_upstream, prefetch_upstream

#: stage -> (stage of its input artifact, large datasets it loads; ``None``: all). Datasets
#: below 64 KiB (models, filters, axes) are always loaded.
STAGE_INPUTS: dict[str, tuple[str, tuple[str, ...] | None]] = {
    "identify": ("excite", ("excite/force_3_n", "excite/accel_3_m_s2", "excite/input",
                            "excite/output")),
    "synth": ("identify", ("frf/freq_hz", "frf/H", "frf/coherence")),  # judged on the FRFs
    "validate": ("synth", None),
}


def _read_identification(art: Artifact) -> None:
    from .synth_file import read_identification_artifact

    read_identification_artifact(art)


#: stage -> what else its input leads it to read, done right after the input (validate: the
#: identification the design records, for its measured FRFs)
_THEN = {"validate": _read_identification}


def read_stage_input(stage: str, path) -> Artifact:
    """Read and check the input artifact of ``stage`` (only the datasets it uses) and what it
    refers to that the stage reads too."""
    kind, only = STAGE_INPUTS[stage]
    then = _THEN.get(stage)
    art = read_artifact(path, kind, only=only, check_provenance=then is None)
    if then is not None:  # read what it refers to while the hashes of its inputs are computed
        prefetch_upstream(art.attrs)
        then(art)
        check_upstream(art.path, art.attrs)
    return art


def start_reading(stage: str, path) -> Future:
    """:func:`read_stage_input` in a background thread; ``.result()`` returns the artifact or
    raises what the read raised."""
    return in_background(read_stage_input, stage, path, name=f"read-{stage}-input")
