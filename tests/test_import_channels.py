"""`rrrvib import`, channels form: every file of the corpus of other machines, imported as it
was written, and the messages a user meets naming the key or column to change."""

import hashlib
import json
import re

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from rrrvib.cli import main
from rrrvib.errors import DataFormatError
from rrrvib.excite.importer import import_manifest
from rrrvib.excite.stage import run_import
from rrrvib.io.excite_file import read_excite
from rrrvib.io.provenance import recorded_inputs
from rrrvib.testing.corpus import CASES, make_case, write_case
from rrrvib.testing.manifests import user_manifest

TEXT = ("txt", "csv", "tsv", "asc")
#: %.9g keeps every value to half a unit of its 9th significant digit
NINE_DIGITS = 5.000001e-9


def corpus_case(tmp_path, name):
    case_kw, write_kw = CASES[name]
    case = make_case(name=name, **case_kw)
    paths = write_case(case, tmp_path, **write_kw)
    truth = json.loads((tmp_path / f"{name}.truth.json").read_text())
    return case, paths, truth, write_kw


@pytest.mark.parametrize("name", list(CASES))
def test_corpus_case_imported_as_written(tmp_path, name):
    case, paths, truth, write_kw = corpus_case(tmp_path, name)
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    out = tmp_path / "excite.h5"
    run_import(m, "", 0, out)
    art = read_excite(out)
    ex = art.get("excite")
    assert ex["@attrs"]["layout"] == "channels" and ex["@attrs"]["source"] == "import"
    n_exp = case.u.shape[0]
    assert ex["input"].shape == (1, n_exp) + case.u.shape[1:]
    assert ex["output"].shape == (1, n_exp) + case.y.shape[1:]
    assert ex["q_config_rad"].shape == (1, 0)
    if write_kw["fmt"] in TEXT:
        np.testing.assert_allclose(ex["input"][0], case.u, rtol=NINE_DIGITS, atol=0)
        np.testing.assert_allclose(ex["output"][0], case.y, rtol=NINE_DIGITS, atol=0)
        assert not np.array_equal(ex["output"][0], case.y)  # the text really was rounded
    else:
        np.testing.assert_array_equal(ex["input"][0], case.u)
        np.testing.assert_array_equal(ex["output"][0], case.y)
    assert float(ex["fs_hz"]) == case.fs_hz
    assert int(ex["period_samples"]) == (case.period or 0)
    for side in ("input", "output"):
        assert list(ex[f"{side}_names"]) == [c["name"] for c in truth[side + "s"]]
        assert list(ex[f"{side}_kinds"]) == [c["kind"] for c in truth[side + "s"]]
        assert list(ex[f"{side}_units"]) == [c["unit"] for c in truth[side + "s"]]
    n_in = case.model.n_in
    assert list(ex["loop_input"]) == list(range(n_in))
    if n_in == 1 and case.model.n_out == 1:
        assert list(ex["loop_names"]) == case.output_names  # the one loop, named by its output
    rec = recorded_inputs(art.attrs)
    for i, p in enumerate(paths, start=1):
        assert rec[f"record_{i}"]["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()


def test_six_digit_time_column_is_uniform_to_its_rounding(tmp_path):
    case, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv_6digits")
    t = np.loadtxt(paths[0], delimiter=",", skiprows=1, usecols=0)
    step = np.diff(t)
    # printed with 6 digits, the steps vary by 5 % (1e-4 s at 19 s against 0.98 ms)
    assert np.ptp(step) > 0.05 * np.mean(step)
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    res = import_manifest(m)
    assert res["fs_hz"] == 1024.0


def _drop_line(path, lineno):
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:lineno - 1] + lines[lineno:]))


def test_non_uniform_time_column_names_the_sample(tmp_path):
    _, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv_6digits")
    _drop_line(paths[0], 7002)  # header on line 1: sample 7000 is line 7002
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    with pytest.raises(DataFormatError) as exc:
        import_manifest(m)
    msg = str(exc.value)
    assert re.search(r"non-uniform sampling: column 't' \(time\) steps 0\.00195\d* s at "
                     r"sample 7000, elsewhere 0\.00098 s", msg), msg
    assert 'set fs_hz = 1024 and time_column = ""' in msg
    # what the message says to do works
    m.write_text('fs_hz = 1024\ntime_column = ""\n' + user_manifest(truth))
    assert import_manifest(m)["fs_hz"] == 1024.0


def test_jitter_beyond_nine_digits_is_refused(tmp_path):
    case, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv_6digits")
    data = np.loadtxt(paths[0], delimiter=",", skiprows=1)
    data[:, 0] = np.arange(data.shape[0]) / 1024.0
    data[5000:, 0] += 1e-6          # a 1 µs slip, 1/1000 of a step, far above 9 digits
    np.savetxt(paths[0], data, delimiter=",", fmt="%.9g", header="t,force,accel", comments="")
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    with pytest.raises(DataFormatError, match=r"steps 0\.0009775\d+ s at sample 5000, elsewhere "
                       r"0\.0009765\d+ s \(uniform to its 9 significant digits"):
        import_manifest(m)


def test_dropped_sample_in_an_exact_time_column(tmp_path):
    """At 1000 Hz %.9g prints the times exactly (``32.767``: 5 digits); a %g column is held to
    6 significant digits at least, so a dropped sample is seen."""
    _, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv")
    _drop_line(paths[0], 16002)
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    with pytest.raises(DataFormatError, match=r"column 't' \(time\) steps 0\.002 s at sample "
                       r"16000, elsewhere 0\.001 s \(uniform to its 6 significant digits: "
                       r'±0\.0002 s\); set fs_hz = 1000 and time_column = ""'):
        import_manifest(m)


def test_configurations_and_experiments(tmp_path):
    """Records with the same q_rad are one configuration's experiments, in manifest order."""
    case, paths, truth, _ = corpus_case(tmp_path, "mimo2x8_hadamard_mat73")
    body = user_manifest(truth, q_rad=[0.1])
    records = body[body.index("[[record]]"):]
    m = tmp_path / "manifest.toml"
    m.write_text(body + records.replace("q_rad = [0.1]", "q_rad = [0.2]")
                 .replace("_exp1", "_expA").replace("_exp2", "_exp1").replace("_expA", "_exp2"))
    res = import_manifest(m)
    assert res["input"].shape == (2, 2, 16384, 2) and res["output"].shape == (2, 2, 16384, 8)
    np.testing.assert_array_equal(res["q_config_rad"], [[0.1], [0.2]])
    np.testing.assert_array_equal(res["input"][0], case.u)
    np.testing.assert_array_equal(res["input"][1], case.u[::-1])  # exp2 listed first there


def test_columns_by_index_and_by_header_name(tmp_path):
    """A header the user did not choose: map the channels by name or by 1-based index."""
    case, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv")
    text = paths[0].read_text().replace("t,force,accel", "time [s],Fy [N],ay [m/s2]", 1)
    paths[0].write_text(text)
    base = user_manifest(truth).replace('unit = "m/s^2"', 'unit = "m/s²"')
    m = tmp_path / "manifest.toml"
    m.write_text('time_column = "time [s]"\n' + base
                 + 'columns = {force = "Fy [N]", accel = 3}\n')
    res = import_manifest(m)
    assert res["fs_hz"] == 1000.0 and res["output_units"] == ["m/s^2"]
    np.testing.assert_allclose(res["output"][0, 0, :, 0], case.y[0, :, 0], rtol=NINE_DIGITS)


MANIFEST = """fs_hz = 1000.0
[[input]]
name = "force"
kind = "force"
unit = "N"
[[output]]
name = "{out}"
kind = "{kind}"
unit = "m/s^2"
{loop}[[record]]
file = "siso_random_csv.csv"
{columns}
"""


@pytest.mark.parametrize("out, kind, loop, columns, message", [
    ("acc", "acceleration", "", "",
     r"record 1 \(siso_random_csv\.csv\): no column 'acc' \(have t, force, accel\); map it "
     r"with columns = \{acc = \"<name>\"\} or columns = \{acc = <index>\}"),
    ("accel", "acceleration", "", "columns = {accel = 9}",
     r"record 1 \(siso_random_csv\.csv\): columns\.accel = 9 is outside the file's 3 columns"),
    ("accel", "accelerometer", "", "",
     r"output 'accel': kind must be one of acceleration, velocity, displacement, sensor, got "
     r"'accelerometer'"),
    ("accel", "acceleration", '[[loop]]\nname = "tip"\ninput = "shaker"\noutput = "accel"\n', "",
     r"loop 'tip': input 'shaker' is not a declared input \(have force\)"),
    ("accel", "acceleration", "", "columns = {acel = 3}",
     r"record 1: columns\.acel: 'acel' is not a declared input or output"),
    ("accel", "acceleration", "", 'columns = {accel = "ay"}',
     r"columns\.accel = 'ay': no such column \(have t, force, accel\)"),
])
def test_messages_name_the_key_or_column(tmp_path, out, kind, loop, columns, message):
    corpus_case(tmp_path, "siso_random_csv")
    m = tmp_path / "manifest.toml"
    m.write_text(MANIFEST.format(out=out, kind=kind, loop=loop, columns=columns))
    with pytest.raises(DataFormatError, match=message):
        import_manifest(m)
    target = tmp_path / "e.h5"
    r = CliRunner().invoke(main, ["import", str(m), "-o", str(target)])
    assert r.exit_code == 1 and not target.exists(), r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.output and re.search(message, lines[0])


def test_headerless_columns_must_be_named(tmp_path):
    _, _, truth, _ = corpus_case(tmp_path, "siso_multisine_txt")
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth).replace('columns = ["force", "accel"]\n', ""))
    with pytest.raises(DataFormatError, match=r"the file's 2 columns have no names; name them "
                       r"in file order with columns = \[\.\.\.\] or map 'force'"):
        import_manifest(m)
    m.write_text(user_manifest(truth).replace('columns = ["force", "accel"]',
                                              "columns = {force = 1, accel = 2}"))
    assert import_manifest(m)["input"].shape == (1, 1, 8192, 1)


def test_rrr_form_still_writes_the_twin_layout(tmp_path):
    rng = np.random.default_rng(0)
    n = 400
    cols = {"t": np.arange(n) / 500.0, "force_y": rng.normal(size=n),
            **{c: rng.normal(size=n) for c in ("accel_x", "accel_y", "accel_z")}}
    np.savez(tmp_path / "r.npz", **cols)
    m = tmp_path / "m.toml"
    m.write_text('[[record]]\nfile = "r.npz"\naxis = "y"\nq_rad = [0.0, 0.5, 1.0]\n')
    run_import(m, "", 0, tmp_path / "e.h5")
    with h5py.File(tmp_path / "e.h5") as fh:
        assert "layout" not in fh["excite"].attrs and list(fh["excite"]) == [
            "accel_3_m_s2", "axes", "force_3_n", "fs_hz", "q_config_rad"]
        np.testing.assert_array_equal(fh["excite/accel_3_m_s2"][0, 0, :, 1], cols["accel_y"])


SISO = """[[input]]
name = "force"
kind = "force"
unit = "N"
[[output]]
name = "accel"
kind = "acceleration"
unit = "m/s^2"
"""


def _record(file="siso_random_csv.csv", extra=""):
    return f'[[record]]\nfile = "{file}"\n{extra}'


@pytest.mark.parametrize("text, message", [
    (SISO + _record(extra='columns = ["t", "force"]\n'),
     r"record 1 \(siso_random_csv\.csv\): columns lists 2 names, the file has 3 columns"),
    (SISO + _record(extra="q_rad = [0.1]\n") + _record(),
     r"record 2: q_rad must be given in every record or in none"),
    (SISO + _record(extra="q_rad = [0.1]\n") + _record(extra="q_rad = [0.1]\n")
     + _record(extra="q_rad = [0.2]\n"),
     r"configuration q_rad = \[0\.2\] has 1 record\(s\), another has 2; every configuration "
     r"needs the same number of experiments"),
    ("period_samples = 1000\n" + SISO + _record(),
     r"period_samples = 1000 does not divide the records' 32768 samples"),
    (SISO + _record(extra='colums = ["t"]\n'),
     r"record 1: unknown key 'colums' \(allowed: columns, file, matrix, q_rad\)"),
    ('time_column = ""\n' + SISO + _record(),
     r"siso_random_csv\.csv: time_column = \"\" and no fs_hz in the manifest: add fs_hz = "
     r"<rate in Hz>"),
    (SISO.replace('name = "force"', 'name = "f1"') + SISO.split("[[output]]")[0] + _record(),
     r"2 inputs and 1 outputs: declare the loops to compensate with \[\[loop\]\]"),
    (SISO.split("[[output]]")[0] + _record(),
     r"no \[\[output\]\] entries: declare each output with name, kind \(acceleration \| "
     r"velocity \| displacement \| sensor\) and unit"),
])
def test_more_messages(tmp_path, text, message):
    corpus_case(tmp_path, "siso_random_csv")
    m = tmp_path / "manifest.toml"
    m.write_text(text)
    with pytest.raises(DataFormatError, match=message):
        import_manifest(m)


def test_constant_and_nonfinite_channels(tmp_path):
    _, paths, truth, _ = corpus_case(tmp_path, "siso_random_disp_npy")
    data = np.load(paths[0])
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    for col, value, message in [
            (2, 0.0, r"column 3 \(disp\) is constant: no response recorded; map the output"),
            (1, 1.0, r"column 2 \(force\) constant: no excitation in this record"),
            (2, np.nan, r"column 3 \(disp\) has NaN/Inf at sample 0")]:
        bad = data.copy()
        bad[:, col] = value
        np.save(paths[0], bad)
        with pytest.raises(DataFormatError, match=message):
            import_manifest(m)


def test_fixed_point_time_column(tmp_path):
    """``%.4f`` times at 1024 Hz are off the grid by up to 5e-5 s (5 % of a step) and are
    uniform to their 4 decimal places."""
    case, paths, truth, _ = corpus_case(tmp_path, "siso_random_csv_6digits")
    data = np.loadtxt(paths[0], delimiter=",", skiprows=1)
    t = np.arange(data.shape[0]) / 1024.0
    rows = "\n".join(f"{a:.4f},{b:.9g},{c:.9g}" for a, b, c in zip(t, data[:, 1], data[:, 2]))
    paths[0].write_text("t,force,accel\n" + rows + "\n")
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    assert import_manifest(m)["fs_hz"] == 1024.0


def _mat73_cell(path, data, names, link=None):
    """A MATLAB v7.3 file: matrix ``data`` and a cell array ``columns`` of its names (object
    references into ``#refs#``, as MATLAB writes them)."""
    with h5py.File(path, "w", userblock_size=512) as f:
        ds = f.create_dataset("data", data=data.T)
        ds.attrs["MATLAB_class"] = np.bytes_("double")
        refs = f.create_group("#refs#")
        cells = []
        for i, nm in enumerate(names):
            c = refs.create_dataset(f"c{i}", data=np.array([[ord(ch)] for ch in nm], np.uint16))
            c.attrs["MATLAB_class"] = np.bytes_("char")
            cells.append(c.ref)
        col = f.create_dataset("columns", data=np.array([cells], dtype=h5py.ref_dtype).T)
        col.attrs["MATLAB_class"] = np.bytes_("cell")
        if link is not None:
            f["extra"] = h5py.ExternalLink(link, "/data")
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file".ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM")


def test_mat73_cell_array_of_names_and_external_link(tmp_path):
    rng = np.random.default_rng(1)
    data = np.column_stack([np.arange(1000) / 1000.0, rng.normal(size=(1000, 2))])
    _mat73_cell(tmp_path / "r.mat", data, ["time", "Fy", "ay"])
    m = tmp_path / "manifest.toml"
    m.write_text('time_column = "time"\n' + SISO
                 + '[[record]]\nfile = "r.mat"\ncolumns = {force = "Fy", accel = "ay"}\n')
    res = import_manifest(m)
    assert res["fs_hz"] == 1000.0
    np.testing.assert_array_equal(res["output"][0, 0, :, 0], data[:, 2])
    _mat73_cell(tmp_path / "r.mat", data, ["time", "Fy", "ay"], link="other.h5")
    with pytest.raises(DataFormatError, match=r"r\.mat: variable 'extra' is an external link; a "
                       "record must hold its data"):
        import_manifest(m)


#: manifest lines a user may get wrong, appended to a valid manifest
_MISTAKES = [
    'fs_hz = 0', 'fs_hz = "x"', 'period_samples = 3', 'period_samples = 1.5',
    'period_samples = -1', 'time_column = 3', 'time_column = ""',
    '[[input]]\nname = "force"\nkind = "torque"', '[[input]]\nname = 3',
    '[[output]]\nname = "x"\nkind = "sensor"\nunit = ""', 'input = 3', 'loop = []',
    '[[loop]]\nname = "a"\ninput = "force"\noutput = "nope"', '[[record]]', '[[record]]\nfile = 3',
    '[[record]]\nfile = "nothere.csv"', 'columns = {force = 0}', 'columns = {force = 1.5}',
    'columns = {force = true}', 'columns = ["a", "a"]', 'columns = []', 'columns = 3',
    'q_rad = [nan]', 'q_rad = "x"', 'q_rad = [1]', 'matrix = 3', 'matrix = "nope"',
    'columns = {t = 99}', 'columns = {t = "force"}', 'columns = {force = "t"}', 'axis = "y"',
    'bogus = 1', '[[output]]\nname = "t"\nkind = "velocity"']


@pytest.fixture(scope="module")
def small_corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("corpus")
    truths = {}
    for name in ("siso_random_csv", "siso_multisine_txt", "mimo2x2_zippered_npz",
                 "siso_random_disp_npy", "siso_multisine_mat5_matrix", "mimo2x8_hadamard_mat73"):
        case_kw, write_kw = CASES[name]
        if case_kw["excitation"] == "random":
            case_kw = dict(case_kw, n_samples=4096)
        write_case(make_case(name=name, **case_kw), d, **write_kw)
        truths[name] = json.loads((d / f"{name}.truth.json").read_text())
    return d, truths


def test_manifest_mistakes_give_one_line_and_no_output(small_corpus):
    """Valid manifests with lines appended, characters deleted or the text cut: each import
    succeeds or fails with one line naming the problem, never an internal error."""
    import random

    d, truths = small_corpus
    rng = random.Random(20261217)
    refused = 0
    for i in range(80):
        text = user_manifest(truths[rng.choice(sorted(truths))])
        for _ in range(rng.randint(1, 3)):
            op = rng.random()
            if op < 0.6:
                text += rng.choice(_MISTAKES) + "\n"
            elif op < 0.8:
                k = rng.randrange(len(text))
                text = text[:k] + text[k + 1:]
            else:
                text = text[:rng.randrange(len(text))]
        m = d / "m.toml"
        m.write_text(text)
        out = d / f"o{i}.h5"
        try:
            run_import(m, "", 0, out)
        except DataFormatError as exc:
            refused += 1
            assert str(exc).strip() and "\n" not in str(exc).strip(), str(exc)
            assert not out.exists()
    assert refused >= 40


def test_records_together_within_the_budget(tmp_path):
    _, _, truth, _ = corpus_case(tmp_path, "mimo2x8_hadamard_mat73")
    m = tmp_path / "manifest.toml"
    m.write_text(user_manifest(truth))
    # each record: 16384 samples x 10 channels x 8 bytes, held twice: 2.6 MB
    with pytest.raises(DataFormatError, match=r"the records up to record 2 need 0\.00524 GB, "
                       r"limit 0\.004 GB \(memory_limit_gb\)"):
        import_manifest(m, limit_bytes=0.004e9)
