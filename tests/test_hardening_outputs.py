"""Outputs that must never eat inputs, full disks, resource bombs, provenance that cannot be
bypassed, and the import messages (issue "Hardening II"; docs/errors.md). Each test failed
before the fix it guards."""

from __future__ import annotations

import hashlib
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from rrrvib.cli import main
from rrrvib.errors import ConfigError, DataFormatError, OutputError
from rrrvib.excite.importer import import_manifest, read_columns
from rrrvib.io import atomic, budget
from rrrvib.io.artifact import read_artifact, write_artifact
from rrrvib.io.provenance import recorded_inputs

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

PY = sys.executable
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
N = 2000


def _cli(args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    return r.exit_code, r.stderr.strip().splitlines() if r.stderr else [], r


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _record(d: Path, name="r.npz", seed=0, n=N, **extra):
    rng = np.random.default_rng(seed)
    f = rng.normal(size=n)
    np.savez(d / name, force_y=f, accel_x=rng.normal(size=n), accel_y=f + 0.1 * rng.normal(size=n),
             accel_z=rng.normal(size=n), **extra)
    return d / name


def _manifest(d: Path, files, name="m.toml"):
    lines = ["fs_hz = 1000.0"]
    for i, f in enumerate(files):
        lines += ["[[record]]", f'file = "{f}"', 'axis = "y"', f"q_rad = [0.0, 0.6, {-1.2 + 0.3 * i}]"]
    (d / name).write_text("\n".join(lines) + "\n")
    return d / name


@pytest.fixture
def excite_file(tmp_path):
    _record(tmp_path, "a.npz", 1)
    _record(tmp_path, "b.npz", 2)
    m = _manifest(tmp_path, ["a.npz", "b.npz"])
    out = tmp_path / "excite.h5"
    code, err, _ = _cli(["import", m, "-o", out])
    assert code == 0, err
    return out


# --- outputs that destroy data --------------------------------------------------------------

@pytest.mark.parametrize("form", ["same", "relative", "symlink"])
def test_output_that_is_the_input_is_refused_even_with_force(excite_file, form):
    before = _sha(excite_file)
    d = excite_file.parent
    if form == "same":
        inp, out = excite_file, excite_file
    elif form == "relative":
        inp, out = excite_file, d / ".." / d.name / "excite.h5"
    else:
        (d / "link.h5").symlink_to(excite_file)
        inp, out = d / "link.h5", excite_file
    code, err, _ = _cli(["identify", inp, "-o", out, "--force"])
    assert code == 1
    assert err == [f"rrrvib identify: error: {out}: output is the same file as the input {inp}"]
    assert _sha(excite_file) == before


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_non_regular_output_is_refused(excite_file, kind):
    out = excite_file.parent / "fifo" if kind == "fifo" else Path("/dev/null")
    if kind == "fifo":
        os.mkfifo(out)
    code, err, _ = _cli(["identify", excite_file, "-o", out, "--force"])
    assert code == 1
    assert err == [f"rrrvib identify: error: {out}: output exists and is not a regular file "
                   "(a device, FIFO or socket is never replaced)"]
    assert Path("/dev/null").is_char_device()


def test_empty_output_name(excite_file):
    code, err, _ = _cli(["identify", excite_file, "-o", ""])
    assert (code, err) == (1, ["rrrvib identify: error: -o '': the output file name is empty"])


def test_racing_outputs_without_force_one_loses(tmp_path):
    """The second command to finish sees the first one's output and fails (no silent loss)."""
    out = tmp_path / "o.txt"
    with pytest.raises(OutputError, match="output exists"):
        with atomic.atomic_path(out) as tmp:
            tmp.write_text("second")
            out.write_text("first")  # the other command commits meanwhile
    assert out.read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["o.txt"]


def test_side_files_follow_force(excite_file, monkeypatch):
    """An existing figure is not replaced without --force: refused before identify computes."""
    d = excite_file.parent
    (d / "figures").mkdir()
    (d / "figures" / "fig08_filter.png").write_bytes(b"mine")
    import rrrvib.ident.identify as core

    monkeypatch.setattr(core, "identify", lambda *a: pytest.fail("computed before the check"))
    code, err, _ = _cli(["identify", excite_file, "-o", d / "i.h5"])
    assert code == 1
    assert err == [f"rrrvib identify: error: {d / 'figures' / 'fig08_filter.png'}: output exists "
                   "(use --force to overwrite)"]
    assert (d / "figures" / "fig08_filter.png").read_bytes() == b"mine"
    assert not (d / "i.h5").exists()


def _fake_validation(passed: bool):
    def run_validation(design, frf, cfg, progress=None, **_):
        s = {"passed": passed, "failed_requirements": [] if passed else ["frequency_cases"],
             "missed_targets": [], "cases": [], "checks": {}}
        return {"summary": s, "arrays": {"x": np.zeros(3)}}
    return run_validation


@pytest.fixture
def synth_file(tmp_path, analytic_synth):
    import shutil
    (tmp_path / "s").mkdir()
    for name in ("synth.h5", "ident.h5"):
        shutil.copy(analytic_synth.with_name(name), tmp_path / "s" / name)
    return tmp_path / "s" / "synth.h5"


def test_failing_validate_writes_nothing(synth_file, monkeypatch):
    """Requirements not met: the table is shown, exit 1, and no file is written or replaced."""
    import rrrvib.validate.core as core
    import rrrvib.validate.report as report

    monkeypatch.setattr(core, "run_validation", _fake_validation(False))
    monkeypatch.setattr(report, "format_table", lambda s: "TABLE")
    d = synth_file.parent
    (d / "v.h5").write_bytes(b"old")
    (d / "summary.json").write_text("{}")
    listing = sorted(os.listdir(d))
    code, err, r = _cli(["validate", synth_file, "-o", d / "v.h5", "--force"])
    assert code == 1 and "TABLE" in r.stdout
    assert err == [f"rrrvib validate: error: {synth_file}: requirements not met "
                   "(see the table above); nothing written"]
    assert sorted(os.listdir(d)) == listing
    assert (d / "v.h5").read_bytes() == b"old" and (d / "summary.json").read_text() == "{}"


def test_summary_json_a_directory_fails_before_validate_writes(synth_file, monkeypatch):
    import rrrvib.validate.core as core

    monkeypatch.setattr(core, "run_validation", lambda *a, **k: pytest.fail("ran"))
    d = synth_file.parent
    (d / "summary.json").mkdir()
    (d / "v.h5").write_bytes(b"old")
    code, err, _ = _cli(["validate", synth_file, "-o", d / "v.h5", "--force"])
    assert code == 1 and err == [f"rrrvib validate: error: {d / 'summary.json'}: output is a directory"]
    assert (d / "v.h5").read_bytes() == b"old"


# --- full disk ------------------------------------------------------------------------------

def test_h5py_runtime_error_on_full_disk_is_one_line(tmp_path, monkeypatch):
    """h5py reports ENOSPC from its flush and close as RuntimeError: still "no space left"."""
    import rrrvib.io.artifact as artifact

    def full(group, tree):
        raise RuntimeError("Can't decrement id ref count (unable to extend file properly, "
                           "errno = 28, error message = 'No space left on device')")

    monkeypatch.setattr(artifact, "_write_tree", full)
    out = tmp_path / "o.h5"
    out.write_bytes(b"old")
    with pytest.raises(OutputError, match=r"^.*o\.h5: cannot write: no space left$"):
        write_artifact(out, "validate", {"summary_json": "{}", "arrays": {}}, config_text="",
                       seed=0, force=True)
    assert out.read_bytes() == b"old" and os.listdir(tmp_path) == ["o.h5"]


def test_file_size_limit_is_one_line(tmp_path):
    """A real import into a file the process may not grow (RLIMIT_FSIZE, SIGXFSZ ignored: the
    kernel returns EFBIG as it returns ENOSPC on a full disk): one line, old output kept."""
    files = [_record(tmp_path, f"r{i}.npz", i, n=20_000).name for i in range(2)]
    m = _manifest(tmp_path, files)
    out = tmp_path / "e.h5"
    out.write_bytes(b"old")

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))

    r = subprocess.run([PY, "-m", "rrrvib.cli", "import", str(m), "-o", str(out), "--force"],
                       env=ENV, capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [
        f"rrrvib import: error: {out}: cannot write: file size limit exceeded"]
    assert out.read_bytes() == b"old"
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]


def test_full_tmpfs(tmp_path):
    """A real full file system (a 1 MB tmpfs; skipped where mounting is not permitted)."""
    mnt = tmp_path / "full"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        files = [_record(tmp_path, f"r{i}.npz", i, n=40_000).name for i in range(2)]
        m = _manifest(tmp_path, files)
        out = mnt / "e.h5"
        out.write_bytes(b"old")
        for _ in range(3):
            r = subprocess.run([PY, "-m", "rrrvib.cli", "import", str(m), "-o", str(out),
                                "--force"], env=ENV, capture_output=True, text=True, timeout=120)
            assert r.returncode == 1, r.stderr
            assert r.stderr.strip().splitlines() == [
                f"rrrvib import: error: {out}: cannot write: no space left"]
            assert out.read_bytes() == b"old" and os.listdir(mnt) == ["e.h5"]
    finally:
        subprocess.run(["umount", str(mnt)])


# --- resource bombs -------------------------------------------------------------------------

def _rewrite(path: Path, fn):
    with h5py.File(path, "a") as fh:
        fn(fh)


def test_declared_but_never_written_datasets(excite_file):
    def declare(fh):
        for key in ("force_3_n", "accel_3_m_s2"):
            del fh[f"excite/{key}"]
            fh.create_dataset(f"excite/{key}", shape=(2, 1, 16_000_000, 3), dtype="f8")
    _rewrite(excite_file, declare)
    assert excite_file.stat().st_size < 2_000_000
    with pytest.raises(DataFormatError, match=r"declares \(2, 1, 16000000, 3\) float64 "
                       r"\(768000000 bytes\) but the file stores 0 bytes of it"):
        read_artifact(excite_file, "excite")


@pytest.mark.parametrize("kind, message", [
    ("cycle", "'/excite/back' is linked more than once (a hard-link cycle"),
    ("external", "'/excite/extra' is an external link to elsewhere.h5:/data"),
    ("soft", "'/excite/extra' is a soft link to /excite/fs_hz"),
])
def test_links_are_refused(excite_file, kind, message):
    from attack_matrix import _link

    _link(excite_file.parent / "l.h5", excite_file, kind)
    with pytest.raises(DataFormatError) as exc:
        read_artifact(excite_file.parent / "l.h5", "excite")
    assert message in str(exc.value)


def test_npz_zip_bomb_refused_from_its_directory(tmp_path):
    z = np.zeros(25_000_000)  # 200 MB of zeros in a ~0.2 MB archive
    np.savez_compressed(tmp_path / "b.npz", force_y=z, accel_x=z, accel_y=z, accel_z=z)
    assert (tmp_path / "b.npz").stat().st_size < 2_000_000
    with pytest.raises(DataFormatError, match=r"b\.npz: the archive, decompressed, needs 0\.[0-9]+ GB, "
                       r"limit 0\.1 GB \(memory_limit_gb\)"):
        read_columns(tmp_path / "b.npz", limit_bytes=0.1 * budget.GB)


def test_npz_member_declaring_more_than_it_holds(tmp_path):
    from attack_matrix import _npy_lie

    _npy_lie(tmp_path / "l.npz")
    with pytest.raises(DataFormatError, match=r"force_y\.npy declares a \(10000000000,\) float64"):
        read_columns(tmp_path / "l.npz")


@pytest.mark.parametrize("what", ["dev_zero", "fifo"])
def test_config_and_manifest_must_be_regular_files(tmp_path, what):
    src = Path("/dev/zero")
    if what == "fifo":
        src = tmp_path / "f.toml"
        os.mkfifo(src)
    kind = "a device" if what == "dev_zero" else "a FIFO"
    code, err, _ = _cli(["excite", "-c", src, "-o", tmp_path / "e.h5"])
    assert (code, err) == (1, [f"rrrvib excite: error: {src}: configuration is {kind}, "
                                "expected a regular file"])
    with pytest.raises(DataFormatError, match=f"manifest is {kind}"):
        import_manifest(src)


def test_memory_limit_key():
    assert budget.memory_limit_gb({}) == budget.DEFAULT_LIMIT_GB
    assert budget.memory_limit_gb({"memory_limit_gb": 2}) == 2.0
    for bad in (0, -1, True, "8", float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="memory_limit_gb must be a positive number of GB"):
            budget.memory_limit_gb({"memory_limit_gb": bad})
    with pytest.raises(ConfigError, match=r"^needs 24 GB, limit 8 GB \(memory_limit_gb\): lower x$"):
        budget.check_memory(24e9, {"memory_limit_gb": 8}, "x")


def test_excite_duration_estimated_before_simulating(tmp_path):
    cfg = tmp_path / "c.toml"
    # 16 x 16 configurations x 2 axes of one hour each (the longest record [excite] allows)
    grid = ", ".join(["0.1"] * 16)
    cfg.write_text(f'[excite]\naxes = ["y", "z"]\nq2_grid_rad = [{grid}]\n'
                   f"q3_grid_rad = [{grid}]\nduration_s = 3600.0\n")
    code, err, _ = _cli(["excite", "-c", cfg, "-o", tmp_path / "e.h5"])
    assert code == 1
    n_bytes = 512 * (3600.0 + 2.0) * 1000.0 * 240   # records x samples x bytes per sample
    assert err == [f"rrrvib excite: error: {cfg}: needs {n_bytes / 1e9:.0f} GB, limit 8 GB "
                   "(memory_limit_gb): lower [excite] duration_s, warmup_s or the configuration grid"]
    assert not (tmp_path / "e.h5").exists()


def test_validate_grid_estimated_from_recorded_config(synth_file):
    import re

    def big(fh):
        text = re.sub(r"(?m)^n_freq_points\s*=.*$\n?", "", fh.attrs["config_toml"])
        if "[validate]" not in text:
            text += "\n[validate]\n"
        # the largest grid [validate] allows, under a 1 GB budget
        fh.attrs["config_toml"] = "memory_limit_gb = 1\n" + text.replace(
            "[validate]\n", "[validate]\nn_freq_points = 1000000\n")
    _rewrite(synth_file, big)
    code, err, _ = _cli(["validate", synth_file, "-o", synth_file.parent / "v.h5"])
    assert code == 1
    assert err == [f"rrrvib validate: error: {synth_file}: needs 2.4 GB, limit 1 GB "
                   "(memory_limit_gb): lower [validate] n_freq_points"]


# --- provenance and messages ----------------------------------------------------------------

def test_import_records_every_data_file_hash(tmp_path):
    files = [_record(tmp_path, f"r{i}.npz", i).name for i in range(2)]
    m = _manifest(tmp_path, files)
    code, err, _ = _cli(["import", m, "-o", tmp_path / "e.h5"])
    assert code == 0, err
    with h5py.File(tmp_path / "e.h5") as fh:
        rec = recorded_inputs(dict(fh.attrs))
    assert rec["manifest"]["sha256"] == _sha(m)
    for i, name in enumerate(files, start=1):
        assert rec[f"record_{i}"] == {"path": str((tmp_path / name).resolve()),
                                      "sha256": _sha(tmp_path / name)}


def _csv(path: Path, header: str, n=300, bom=False):
    rng = np.random.default_rng(0)
    rows = [header] + [",".join(f"{v:.6f}" for v in rng.normal(size=header.count(",") + 1))
                       for _ in range(n)]
    path.write_bytes(("\ufeff" if bom else "").encode() + ("\n".join(rows) + "\n").encode())
    return path


def test_csv_with_byte_order_mark(tmp_path):
    cols = read_columns(_csv(tmp_path / "b.csv", "force_y,accel_x,accel_y,accel_z", bom=True))
    assert sorted(cols) == ["accel_x", "accel_y", "accel_z", "force_y"]


def test_csv_duplicated_header_is_refused(tmp_path):
    p = _csv(tmp_path / "d.csv", "force_y,accel_x,accel_y,accel_z,accel_y")
    with pytest.raises(DataFormatError, match=r"d\.csv: column 'accel_y' appears twice in the header"):
        read_columns(p)


def test_import_symlink_loop(tmp_path):
    (tmp_path / "loop.npz").symlink_to(tmp_path / "loop.npz")
    m = _manifest(tmp_path, ["loop.npz"])
    with pytest.raises(DataFormatError, match="record 1: file 'loop.npz' cannot be resolved"):
        import_manifest(m)
