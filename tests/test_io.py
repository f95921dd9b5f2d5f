"""HDF5 artifact layer: schema validation, provenance, atomic writes."""

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import read_only

from rrrvib.errors import DataFormatError, OutputError, ProvenanceError
from rrrvib.io.excite_file import excite_tree, read_excite
from rrrvib.io.artifact import read_artifact, write_artifact
from rrrvib.io.provenance import FORMAT_VERSION, file_sha256


def small_result(n=256, n_cfg=2, axes=("y", "z"), seed=0):
    rng = np.random.default_rng(seed)
    shape = (n_cfg, len(axes), n, 3)
    return {"fs_hz": 1000.0, "axes": list(axes), "q_config_rad": rng.normal(size=(n_cfg, 3)),
            "force_3_n": rng.normal(size=shape), "accel_3_m_s2": rng.normal(size=shape),
            "encoder_rad": rng.normal(size=shape), "counts_per_rev": 2**19}


def write_small(path, **kw):
    return write_artifact(path, "excite", excite_tree(small_result(**kw), "test"),
                          config_text="seed = 1\n", seed=1, force=True)


def test_round_trip_and_provenance(tmp_path):
    src = tmp_path / "in.bin"
    src.write_bytes(b"abc")
    out = tmp_path / "e.h5"
    res = small_result()
    write_artifact(out, "excite", excite_tree(res, "test"), config_text="seed = 1\n", seed=1,
                   inputs={"raw": src})
    art = read_excite(out)
    np.testing.assert_array_equal(art.get("excite/accel_3_m_s2"), res["accel_3_m_s2"])
    assert list(art.get("excite/axes")) == ["y", "z"]
    assert art.attrs["format_version"] == FORMAT_VERSION and art.attrs["stage"] == "excite"
    rec = json.loads(art.attrs["inputs_sha256"])
    assert rec["raw"]["sha256"] == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert art.get("excite/@counts_per_rev") == 2**19
    # Changing the recorded input afterwards makes the artifact stale.
    src.write_bytes(b"abd")
    with pytest.raises(ProvenanceError, match="stale"):
        read_excite(out)


def test_existing_output_untouched_without_force(tmp_path):
    out = tmp_path / "e.h5"
    write_small(out)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists"):
        write_artifact(out, "excite", excite_tree(small_result(seed=3), "t"), config_text="",
                       seed=0)
    assert out.read_bytes() == before


def test_failed_write_leaves_old_file_and_no_temp(tmp_path):
    out = tmp_path / "e.h5"
    write_small(out)
    before = out.read_bytes()
    bad = excite_tree(small_result(), "t")
    bad["excite"]["accel_3_m_s2"][0, 0, 5, 1] = np.nan
    with pytest.raises(DataFormatError, match="NaN"):
        write_artifact(out, "excite", bad, config_text="", seed=0, force=True)
    assert out.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["e.h5"]


def test_unwritable_directory(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    with read_only(d), pytest.raises(OutputError, match="not writable"):
        write_small(d / "e.h5")


@pytest.mark.parametrize("mutate, message", [
    (lambda f: f.attrs.__setitem__("stage", "synth"), "is a 'synth' artifact, expected 'excite'"),
    (lambda f: f.attrs.__setitem__("format_version", 0), "format_version"),
    (lambda f: f.attrs.__delitem__("config_toml"), "missing attribute 'config_toml'"),
    (lambda f: f["excite"].__delitem__("force_3_n"), "missing dataset 'excite/force_3_n'"),
    (lambda f: (f["excite"].__delitem__("fs_hz"), f["excite"].create_dataset("fs_hz", data=[1.0, 2.0])),
     "excite/fs_hz"),
    (lambda f: (f["excite"].__delitem__("accel_3_m_s2"),
                f["excite"].create_dataset("accel_3_m_s2", data=np.zeros((2, 2, 10, 3)))),
     "differ in shape"),
])
def test_reader_names_file_and_field(tmp_path, mutate, message):
    out = tmp_path / "e.h5"
    write_small(out)
    with h5py.File(out, "a") as fh:
        mutate(fh)
    with pytest.raises(DataFormatError) as err:
        read_excite(out)
    assert str(out) in str(err.value) and message in str(err.value)
    assert "\n" not in str(err.value)


def test_not_hdf5_and_missing(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not an hdf5 file at all")
    with pytest.raises(DataFormatError, match="not an HDF5 file"):
        read_artifact(junk, "excite")
    with pytest.raises(DataFormatError, match="file not found"):
        read_artifact(tmp_path / "nope.h5", "excite")


def test_sha256_matches_hashlib(tmp_path):
    import hashlib

    p = tmp_path / "x"
    p.write_bytes(os.urandom(3 << 20))
    assert file_sha256(p) == hashlib.sha256(p.read_bytes()).hexdigest()


def test_missing_output_directory(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_small(tmp_path / "no" / "e.h5")


def test_partial_read_loads_only_named_datasets(tmp_path):
    out = tmp_path / "e.h5"
    res = small_result(n=4096)  # 2 x 2 x 4096 x 3 doubles: 393 kB per record array
    write_small(out, n=4096)
    art = read_artifact(out, "excite", only=("excite/force_3_n",))
    np.testing.assert_array_equal(art.get("excite/force_3_n"), res["force_3_n"])
    np.testing.assert_array_equal(art.get("excite/q_config_rad"), res["q_config_rad"])  # small
    with pytest.raises(LookupError, match="accel_3_m_s2.*not loaded"):
        art.get("excite/accel_3_m_s2")
    # an unloaded dataset is still checked against the schema by rank
    with h5py.File(out, "r+") as fh:
        del fh["excite/accel_3_m_s2"]
        fh["excite/accel_3_m_s2"] = np.zeros((2, 2, 4096 * 3))
    with pytest.raises(DataFormatError, match="accel_3_m_s2.*expected 4 dimension"):
        read_artifact(out, "excite", only=("excite/force_3_n",))


def test_prefetched_hash_is_the_file_hash_and_follows_changes(tmp_path):
    import hashlib

    from rrrvib.io.provenance import prefetch_sha256

    p = tmp_path / "blob.bin"
    data = np.random.default_rng(1).bytes(3 << 20)
    p.write_bytes(data)
    prefetch_sha256(p)
    assert file_sha256(p) == hashlib.sha256(data).hexdigest()
    p.write_bytes(data[:-1])  # changed after the prefetch: hashed again
    assert file_sha256(p) == hashlib.sha256(data[:-1]).hexdigest()


def test_background_read_returns_the_artifact_or_raises_the_read_error(tmp_path):
    from rrrvib.io.inputs import read_stage_input, start_reading

    out = tmp_path / "e.h5"
    write_small(out, n=4096)
    art = start_reading("identify", out).result()
    ref = read_stage_input("identify", out)
    np.testing.assert_array_equal(art.get("excite/accel_3_m_s2"), ref.get("excite/accel_3_m_s2"))
    with pytest.raises(LookupError):  # identify does not load the encoder records
        art.get("excite/encoder_rad")
    with pytest.raises(DataFormatError, match="is a 'excite' artifact, expected 'identify'"):
        start_reading("synth", out).result()


def test_input_changed_while_the_stage_ran_is_refused_and_nothing_written(tmp_path):
    src = tmp_path / "in.h5"
    write_small(src, n=64)
    art = read_artifact(src, "excite")
    out = tmp_path / "out.h5"
    write_small(src, n=64, seed=5)  # replaced after the read
    with pytest.raises(ProvenanceError, match="changed or was removed while the stage ran"):
        write_artifact(out, "excite", excite_tree(small_result(n=64), "t"), config_text="",
                       seed=0, inputs={"excite": art})
    assert not out.exists() and not list(tmp_path.glob(".out.h5.*"))
    src.unlink()
    with pytest.raises(ProvenanceError, match="changed or was removed"):
        write_artifact(out, "excite", excite_tree(small_result(n=64), "t"), config_text="",
                       seed=0, inputs={"excite": art})
    # unchanged input: recorded with the hash of the bytes that were read
    write_small(src, n=64)
    art = read_artifact(src, "excite")
    write_artifact(out, "excite", excite_tree(small_result(n=64), "t"), config_text="",
                   seed=0, inputs={"excite": art})
    rec = json.loads(read_artifact(out, "excite").attrs["inputs_sha256"])
    assert rec["excite"]["sha256"] == file_sha256(src)


def test_in_place_rewrite_with_restored_mtime_is_hashed_again(tmp_path):
    import hashlib

    from rrrvib.io.provenance import prefetch_sha256

    p = tmp_path / "blob.bin"
    data = bytearray(np.random.default_rng(2).bytes(1 << 20))
    p.write_bytes(bytes(data))
    st = os.stat(p)
    prefetch_sha256(p)
    assert file_sha256(p) == hashlib.sha256(bytes(data)).hexdigest()
    with open(p, "r+b") as fh:  # same size, then the old mtime put back (as cp -p would)
        fh.write(b"0123456789")
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    data[:10] = b"0123456789"
    assert file_sha256(p) == hashlib.sha256(bytes(data)).hexdigest()


def test_not_loaded_dataset_is_a_data_format_error(tmp_path):
    from rrrvib.io.artifact import NotLoadedError

    out = tmp_path / "e.h5"
    write_small(out, n=4096)
    art = read_artifact(out, "excite", only=("excite/force_3_n",))
    with pytest.raises(DataFormatError, match="not loaded") as info:
        art.get("excite/encoder_rad")
    assert isinstance(info.value, NotLoadedError)


def test_json_safe_writes_non_finite_numbers_as_null_and_numpy_as_python():
    from rrrvib.io.jsonsafe import json_safe

    class Opts:
        def as_dict(self):
            return {"band_hz": (np.float32(2.5), 400)}

    value = {1: np.array([1.5, np.nan, np.inf, -np.inf]), "ok": np.bool_(True),
             "n": np.int64(3), "opts": Opts(), "none": None, "path": Path("a/b")}
    text = json.dumps(json_safe(value), allow_nan=False, sort_keys=True)
    assert json.loads(text) == {"1": [1.5, None, None, None], "ok": True, "n": 3,
                                "opts": {"band_hz": [2.5, 400]}, "none": None, "path": "a/b"}


def test_validation_result_round_trip(tmp_path):
    from rrrvib.io.validate_file import read_validation, validate_tree

    out = tmp_path / "v.h5"
    arrays = {"freq": {"y": {"L": np.array([1 + 2j, 3 - 1j])}}}
    write_artifact(out, "validate", validate_tree({"passed": True, "gm_db": np.inf}, arrays),
                   config_text="", seed=0)
    res = read_validation(out)
    assert res.summary == {"passed": True, "gm_db": None}
    np.testing.assert_array_equal(res.arrays["freq"]["y"]["L"], [1 + 2j, 3 - 1j])
    with h5py.File(out, "a") as fh:
        del fh["summary_json"]
        fh["summary_json"] = "[1, 2"
    with pytest.raises(DataFormatError, match="'summary_json' is not JSON text"):
        read_validation(out)
