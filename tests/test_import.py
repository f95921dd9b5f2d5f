"""`rrrvib import`: recorded time series -> excitation dataset, with clear errors."""

import numpy as np
import pytest
import scipy.io
from click.testing import CliRunner

from rrrvib.cli import main
from rrrvib.errors import DataFormatError
from rrrvib.excite.importer import import_manifest
from rrrvib.io.excite_file import read_excite

FS = 500.0


def make_record(n=400, axis="y", seed=0):
    rng = np.random.default_rng(seed)
    cols = {"t": np.arange(n) / FS, f"force_{axis}": rng.normal(size=n)}
    for c in ("accel_x", "accel_y", "accel_z"):
        cols[c] = rng.normal(size=n)
    return cols


def write_csv(path, cols):
    names = list(cols)
    data = np.column_stack([cols[c] for c in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="")


def manifest(tmp_path, entries, fs=None):
    lines = [] if fs is None else [f"fs_hz = {fs}"]
    for e in entries:
        lines += ["[[record]]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in e.items()]
    p = tmp_path / "manifest.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_mixed_formats_round_trip(tmp_path):
    recs = {}
    entries = []
    for i, (q, axis, fmt) in enumerate([([0.0, 0.5, 1.0], "y", "csv"), ([0.0, 0.5, 1.0], "z", "mat"),
                                        ([0.1, 0.2, 0.3], "y", "npy"), ([0.1, 0.2, 0.3], "z", "npz")]):
        cols = make_record(axis=axis, seed=i)
        recs[(tuple(q), axis)] = cols
        name = f"r{i}.{fmt}"
        entry = {"file": name, "axis": axis, "q_rad": q}
        if fmt == "csv":
            write_csv(tmp_path / name, cols)
        elif fmt == "mat":
            scipy.io.savemat(tmp_path / name, cols)
        elif fmt == "npy":
            np.save(tmp_path / name, np.column_stack(list(cols.values())))
            entry["columns"] = list(cols)
        else:
            np.savez(tmp_path / name, **cols)
        entries.append(entry)
    res = import_manifest(manifest(tmp_path, entries))
    assert res["axes"] == ["y", "z"] and res["force_3_n"].shape == (2, 2, 400, 3)
    assert res["fs_hz"] == pytest.approx(FS)
    ref = recs[((0.1, 0.2, 0.3), "z")]
    np.testing.assert_allclose(res["accel_3_m_s2"][1, 1, :, 2], ref["accel_z"], rtol=1e-12)
    np.testing.assert_allclose(res["force_3_n"][1, 1, :, 2], ref["force_z"], rtol=1e-12)
    assert not res["force_3_n"][1, 1, :, :2].any()
    out = tmp_path / "e.h5"
    r = CliRunner().invoke(main, ["import", str(tmp_path / "manifest.toml"), "-o", str(out)])
    assert r.exit_code == 0, r.output
    art = read_excite(out)
    np.testing.assert_allclose(art.get("excite/q_config_rad"), [[0, .5, 1], [.1, .2, .3]])


@pytest.mark.parametrize("mutate, message", [
    (lambda c: c.pop("accel_z"), "missing column(s) accel_z"),
    (lambda c: c.__setitem__("accel_y", c["accel_y"][:-3]), "mismatched lengths"),
    (lambda c: c["accel_x"].__setitem__(17, np.nan), "column accel_x has NaN/Inf at sample 17"),
    (lambda c: c["t"].__setitem__(slice(200, None), c["t"][200:] + 0.5 / FS), "non-uniform sampling"),
])
def test_bad_records(tmp_path, mutate, message):
    cols = make_record()
    mutate(cols)
    scipy.io.savemat(tmp_path / "r.mat", cols)
    m = manifest(tmp_path, [{"file": "r.mat", "axis": "y", "q_rad": [0, 0, 0]}])
    with pytest.raises(DataFormatError, match=message.replace("(", r"\(").replace(")", r"\)")):
        import_manifest(m)
    out = tmp_path / "e.h5"
    r = CliRunner().invoke(main, ["import", str(m), "-o", str(out)])
    assert r.exit_code == 1 and not out.exists()
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_incomplete_grid_and_lengths(tmp_path):
    write_csv(tmp_path / "a.csv", make_record(axis="y"))
    write_csv(tmp_path / "b.csv", make_record(axis="y", n=300))
    m = manifest(tmp_path, [{"file": "a.csv", "axis": "y", "q_rad": [0, 0, 0]},
                            {"file": "b.csv", "axis": "y", "q_rad": [0, 0, 1]}])
    with pytest.raises(DataFormatError, match="differ in length"):
        import_manifest(m)
    write_csv(tmp_path / "c.csv", make_record(axis="z"))
    m = manifest(tmp_path, [{"file": "a.csv", "axis": "y", "q_rad": [0, 0, 0]},
                            {"file": "c.csv", "axis": "z", "q_rad": [0, 0, 1]}])
    with pytest.raises(DataFormatError, match="has axes"):
        import_manifest(m)
