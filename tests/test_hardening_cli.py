"""Every CLI command on bad input: exactly one line on stderr naming the file and the problem,
exit status 1 (2 for usage errors), nothing written and existing outputs byte-for-byte unchanged.

The inputs are made by the pipeline itself on a tiny configuration (one configuration, the y
axis, 4 s records, Riccati synthesis) and then corrupted with h5py. The cases and the messages
they give are listed in docs/errors.md.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil

import control as ct
import h5py
import numpy as np
import pytest
import scipy.io
import scipy.signal as sps
from click.testing import CliRunner
from conftest import excite_toml, read_only

from rrrvib.cli import main
from rrrvib.io.excite_file import read_excite
from rrrvib.pipeline import write_stamps

TINY = excite_toml(7, 4.0, [-1.2]) + '\n[synth]\nsolver = "riccati"\n'

OLD = b"an earlier output that must survive\n"


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """excite.h5, ident.h5 and synth.h5 of the tiny configuration (made once per module)."""
    d = tmp_path_factory.mktemp("chain")
    cfg = d / "tiny.toml"
    cfg.write_text(TINY)
    paths = {"config": cfg, "excite": d / "excite.h5", "identify": d / "ident.h5",
             "synth": d / "synth.h5"}
    for args in (("excite", "-c", cfg, "-o", paths["excite"]),
                 ("identify", paths["excite"], "-o", paths["identify"]),
                 ("synth", paths["identify"], "-o", paths["synth"])):
        r = invoke(*args)
        assert r.exit_code == 0, r.output
    return paths


def tree_hashes(root):
    """sha256 of every file under ``root`` (hidden and temporary files included), and every
    directory (a failed command must not leave an empty figures/ or report/ behind)."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        for name in dirs:
            out[os.path.relpath(os.path.join(dirpath, name), root) + "/"] = "dir"
        for name in files:
            p = os.path.join(dirpath, name)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = hashlib.sha256(fh.read()).hexdigest()
    return out


def expect_failure(args, watch, *fragments, code=1, command=None):
    """Run the CLI; check one stderr line with ``fragments``, ``code``, and no change in ``watch``
    (``code`` 2 with no fragments: a usage error in click's words, not checked)."""
    before = {str(w): tree_hashes(w) for w in watch}
    r = invoke(*args)
    assert r.exit_code == code, r.output
    assert "Traceback" not in r.output
    if args[0] != "run":   # run reports each stage it starts on stdout
        assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    if code == 1 or fragments:
        assert len(lines) == 1, r.stderr
        assert lines[0].startswith(f"rrrvib {command or args[0]}: error: "), lines[0]
        for frag in fragments:
            assert str(frag) in lines[0], (frag, lines[0])
    for w in watch:
        assert tree_hashes(w) == before[str(w)], f"{w} changed"
    return lines[0] if lines else ""


@pytest.fixture
def out_dir(tmp_path):
    """An output directory holding an earlier ``out.h5`` that every failure must leave alone."""
    d = tmp_path / "out"
    d.mkdir()
    (d / "out.h5").write_bytes(OLD)
    return d


def corrupted(chain, stage, tmp_path, mutate, name="bad.h5"):
    """A copy of the chain's ``stage`` artifact changed in place by ``mutate(h5py.File)``."""
    dst = tmp_path / name
    shutil.copyfile(chain[stage], dst)
    with h5py.File(dst, "a") as fh:
        mutate(fh)
    return dst


def replace(fh, key, value):
    del fh[key]
    fh[key] = value


def scale(fh, key, fn):
    replace(fh, key, fn(fh[key][()]))


# --- the input of each file-reading command and the datasets corrupted in it -------------------

INPUT_OF = {"identify": "excite", "synth": "identify", "validate": "synth"}
WRONG_STAGE = {"identify": "identify", "synth": "synth", "validate": "excite"}

CORRUPT = {
    "identify": {
        "missing_dataset": (lambda f: f["excite"].__delitem__("accel_3_m_s2"),
                            "missing dataset 'excite/accel_3_m_s2'"),
        "wrong_shape": (lambda f: scale(f, "excite/accel_3_m_s2", lambda a: a[0, 0]),
                        "has shape"),
        "wrong_dtype": (lambda f: scale(f, "excite/force_3_n", lambda a: a.astype(np.int32)),
                        "has dtype int32, expected kind 'f'"),
        "nan": (lambda f: f["excite/accel_3_m_s2"].__setitem__((0, 0, 100, 1), np.nan),
                "dataset 'excite/accel_3_m_s2' contains NaN or Inf"),
        "inf": (lambda f: f["excite/force_3_n"].__setitem__((0, 0, 7, 1), np.inf),
                "dataset 'excite/force_3_n' contains NaN or Inf"),
        "shape_mismatch": (lambda f: scale(f, "excite/accel_3_m_s2", lambda a: a[:, :, :-5]),
                           "differ in shape"),
    },
    "synth": {
        "missing_dataset": (lambda f: f.__delitem__("nominal/y/den"),
                            "missing dataset 'nominal/y/den'"),
        "wrong_shape": (lambda f: scale(f, "frf/H", lambda a: a[0]), "has shape"),
        "wrong_dtype": (lambda f: scale(f, "frf/H", lambda a: a.real),
                        "dataset 'frf/H' has dtype float64, expected kind 'c'"),
        "nan": (lambda f: f["fit/y/den"].__setitem__((0, 1), np.nan),
                "dataset 'fit/y/den' contains NaN or Inf"),
        "inf": (lambda f: f["nominal/y/num"].__setitem__(0, np.inf),
                "dataset 'nominal/y/num' contains NaN or Inf"),
        "improper_model": (lambda f: replace(f, "nominal/y/den", np.array([1.0, 5.0])),
                           "'nominal/y' is not proper"),
    },
    "validate": {
        "missing_dataset": (lambda f: f.__delitem__("controller/y/implemented/A"),
                            "missing dataset 'controller/y/implemented/A'"),
        "missing_group": (lambda f: f.__delitem__("plant"),
                          "missing dataset 'plant/y/nominal/num'"),
        "wrong_shape": (lambda f: scale(f, "controller/y/implemented/B",
                                        lambda a: np.hstack([a, a])),
                        "expected a single-input single-output state-space model"),
        "wrong_dtype": (lambda f: replace(f, "controller/y/gamma", "1.5"),
                        "dataset 'controller/y/gamma' has dtype"),
        "nan": (lambda f: f["controller/y/implemented/A"].__setitem__((0, 0), np.nan),
                "dataset 'controller/y/implemented/A' contains NaN or Inf"),
        "inf": (lambda f: f["plant/y/uncertainty/num"].__setitem__(0, np.inf),
                "dataset 'plant/y/uncertainty/num' contains NaN or Inf"),
    },
}

GENERIC = {
    "old_format_version": (lambda f: f.attrs.__setitem__("format_version", 0),
                           "attribute 'format_version' is 0, this rrrvib reads 1"),
    "missing_attribute": (lambda f: f.attrs.__delitem__("config_toml"),
                          "missing attribute 'config_toml'"),
    "not_an_artifact": (lambda f: f.attrs.__delitem__("stage"),
                        "missing attribute 'stage' (not an rrrvib artifact)"),
}

CASES = [(cmd, case, mut, msg) for cmd, table in CORRUPT.items()
         for case, (mut, msg) in {**table, **GENERIC}.items()]


@pytest.mark.parametrize("cmd, case, mutate, message", CASES,
                         ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_corrupted_input(chain, tmp_path, out_dir, cmd, case, mutate, message):
    bad = corrupted(chain, INPUT_OF[cmd], tmp_path, mutate)
    expect_failure((cmd, bad, "-o", out_dir / "out.h5", "--force"), [out_dir, chain["config"].parent],
                   bad, message)


def _design_on_copy(chain, d, recorded):
    """A copy of the chain's design in ``d`` whose provenance records its identification at
    ``recorded`` (the chain's identification copied there)."""
    d.mkdir(exist_ok=True)
    synth = d / "synth.h5"
    shutil.copyfile(chain["synth"], synth)
    record = json.loads(h5py.File(chain["synth"], "r").attrs["inputs_sha256"])
    record["identify"]["path"] = str(recorded)
    with h5py.File(synth, "a") as fh:
        fh.attrs["inputs_sha256"] = json.dumps(record)
    return synth


def test_validate_refuses_a_missing_or_changed_identification(chain, tmp_path, out_dir):
    from rrrvib.validate.stage import read_input

    ident = tmp_path / "run" / "ident.h5"
    synth = _design_on_copy(chain, tmp_path / "run", ident)
    watch = [out_dir, tmp_path / "run"]
    expect_failure(("validate", synth, "-o", out_dir / "out.h5", "--force"), watch, synth,
                   f"its identification {ident} is missing")
    shutil.copyfile(chain["identify"], ident)
    assert read_input(synth).path == synth            # the recorded file: accepted
    with h5py.File(ident, "a") as fh:
        fh["fit/y/modal_zeta"][0, 0] *= 1.5
    expect_failure(("validate", synth, "-o", out_dir / "out.h5", "--force"), watch, synth,
                   "changed after")


def test_validate_finds_the_identification_of_a_moved_run_directory(chain, tmp_path):
    from rrrvib.io.synth_file import identification_path, read_identification
    from rrrvib.validate.stage import read_input

    synth = _design_on_copy(chain, tmp_path / "moved", tmp_path / "gone" / "ident.h5")
    shutil.copyfile(chain["identify"], tmp_path / "moved" / "ident.h5")
    art = read_input(synth)
    assert identification_path(art) == tmp_path / "moved" / "ident.h5"
    with h5py.File(chain["identify"], "r") as fh:
        np.testing.assert_array_equal(read_identification(art).H, fh["frf/H"][()])


@pytest.mark.parametrize("cmd", ["identify", "synth", "validate"])
def test_missing_junk_truncated_wrong_stage(chain, tmp_path, out_dir, cmd):
    watch = [out_dir, chain["config"].parent]
    out = out_dir / "out.h5"
    missing = tmp_path / "missing.h5"
    expect_failure((cmd, missing, "-o", out, "--force"), watch, missing, "file not found", code=2)
    junk = tmp_path / "junk.h5"
    junk.write_text("time,force_y\n0.0,1.0\n")
    expect_failure((cmd, junk, "-o", out, "--force"), watch, junk, "not an HDF5 file")
    trunc = tmp_path / "truncated.h5"
    data = chain[INPUT_OF[cmd]].read_bytes()
    trunc.write_bytes(data[: len(data) // 2])
    expect_failure((cmd, trunc, "-o", out, "--force"), watch, trunc, "unreadable HDF5 content",
                   "truncated file")
    other = chain[WRONG_STAGE[cmd]]
    expect_failure((cmd, other, "-o", out, "--force"), watch, other,
                   f"is a '{WRONG_STAGE[cmd]}' artifact, expected '{INPUT_OF[cmd]}'")


@pytest.mark.parametrize("cmd", ["identify", "synth", "validate"])
def test_existing_output_without_force(chain, out_dir, cmd):
    out = out_dir / "out.h5"
    expect_failure((cmd, chain[INPUT_OF[cmd]], "-o", out), [out_dir], out,
                   "output exists (use --force to overwrite)")
    assert out.read_bytes() == OLD


def test_import_existing_output_without_force(tmp_path, out_dir):
    m = write_manifest(tmp_path, [record(tmp_path, "r.npz")])
    out = out_dir / "out.h5"
    expect_failure(("import", m, "-o", out), [out_dir], out, "output exists")


UNWRITABLE = "/sys/rrrvib-out.h5"   # sysfs: no regular files can be created there, even by root


@pytest.mark.parametrize("cmd", ["excite", "import", "identify", "synth", "validate"])
def test_unwritable_output(chain, tmp_path, cmd):
    if not os.path.isdir("/sys") or os.path.exists(UNWRITABLE):
        pytest.skip("no sysfs")
    first = {"excite": ("-c", chain["config"]), "import": (write_manifest(tmp_path, [record(tmp_path, "r.npz")]),)}
    args = (cmd, *first.get(cmd, (chain.get(INPUT_OF.get(cmd)),)), "-o", UNWRITABLE)
    expect_failure(args, [chain["config"].parent], UNWRITABLE, "cannot create files in /sys")
    assert not os.path.exists(UNWRITABLE)


def test_read_only_directory(chain, tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    with read_only(d):  # (privileged users: see test_unwritable_output)
        expect_failure(("identify", chain["excite"], "-o", d / "i.h5"), [d], d / "i.h5",
                       f"output directory {d} is not writable")
    assert os.listdir(d) == []


def test_missing_output_directory(chain, tmp_path):
    out = tmp_path / "nowhere" / "i.h5"
    expect_failure(("identify", chain["excite"], "-o", out), [chain["config"].parent], out,
                   "does not exist")


def test_usage_errors_exit_2(chain, tmp_path):
    for args in (("import",), ("synth", chain["identify"]), ("validate",),
                 ("identify", chain["excite"], "-o", tmp_path / "i.h5", "--seed", "many"),
                 ("run", "--bogus"), ("identify", tmp_path, "-o", tmp_path / "i.h5")):
        r = invoke(*args)
        assert r.exit_code == 2, (args, r.output)
        assert "Traceback" not in r.output and r.stdout == ""
    assert os.listdir(tmp_path) == []


# --- identify: data that cannot be identified ---------------------------------------------------

def _short(f, n=300):
    for key in list(f["excite"]):
        if f["excite"][key].ndim == 4:
            scale(f, f"excite/{key}", lambda a: a[:, :, :n])


def _noise(f):
    a = f["excite/accel_3_m_s2"]
    a[...] = np.random.default_rng(0).normal(size=a.shape)


IDENT_CASES = {
    "zero_excitation": (lambda f: f["excite/force_3_n"].__setitem__(Ellipsis, 0.0),
                        "configuration 1 axis y: no excitation (the injected force is zero or constant)"),
    "records_too_short": (_short, "configuration 1 axis y: record of 300 samples (0.3 s) is too short"),
    "coherence_too_low": (_noise, "configuration 1 axis y: coherence too low to fit: 0 %"),
    "sampling_rate_below_band": (lambda f: f["excite/fs_hz"].__setitem__((), 500.0),
                                 "[identify] f_max_hz = 400.0 must be below Nyquist (250.0 Hz)"),
    "nonpositive_sampling_rate": (lambda f: f["excite/fs_hz"].__setitem__((), -1000.0),
                                  "dataset 'excite/fs_hz' must be a positive sample rate"),
}


@pytest.mark.parametrize("case", list(IDENT_CASES))
def test_identify_unidentifiable(chain, tmp_path, out_dir, case):
    mutate, message = IDENT_CASES[case]
    bad = corrupted(chain, "excite", tmp_path, mutate)
    expect_failure(("identify", bad, "-o", out_dir / "out.h5", "--force"), [out_dir], bad, message)


def test_identify_unstable_fit(chain, out_dir, monkeypatch):
    """The fit's pole parametrisation is stable by construction, so no file can make it
    unstable: the fit is replaced by one with its poles mirrored into the right half-plane."""
    import rrrvib.ident.fitting as ident

    real_fit = ident.fit_tf

    def unstable_fit(*args, **kwargs):
        G, info = real_fit(*args, **kwargs)
        num, den = G.num[0][0], G.den[0][0]
        return ct.tf(num, np.real(np.poly(-np.roots(den))) * den[0]), info

    monkeypatch.setattr(ident, "fit_tf", unstable_fit)
    line = expect_failure(("identify", chain["excite"], "-o", out_dir / "out.h5", "--force"),
                          [out_dir, chain["config"].parent], chain["excite"],
                          "configuration 1 axis y: fitted model is unstable")
    assert "poles" in line


# --- synth: no controller -----------------------------------------------------------------------

def test_synth_infeasible_lmi(chain, out_dir, monkeypatch):
    """[synth] has no fixed-gamma key and the gamma-minimising LMI is feasible for every
    stabilisable plant, so the level is fixed at 1e-3 by wrapping the solver entry point of the
    design: the LMI itself is built and solved, and Clarabel certifies it infeasible."""
    import rrrvib.synth.design as design
    from rrrvib.synth.lmi import hinfsyn_lmi

    calls = []

    def fixed_gamma(P, nmeas, ncon, *, solver="lmi", backoff=0.02, **kw):
        calls.append(P.nstates)
        return hinfsyn_lmi(P, nmeas, ncon, gamma=1e-3)

    monkeypatch.setattr(design, "hinfsyn", fixed_gamma)
    expect_failure(("synth", chain["identify"], "-o", out_dir / "out.h5", "--force"),
                   [out_dir, chain["config"].parent], chain["identify"],
                   "axis y: no controller achieves gamma = 0.001 (LMI status 'infeasible')")
    assert calls and calls[0] > 4


def test_synth_no_resonance(chain, tmp_path, out_dir):
    def first_order(f):
        # a nominal model with real poles only: nothing to attenuate
        replace(f, "nominal/y/num", np.array([0.0, 0.0, 1.0, 0.0, 0.0]))
        replace(f, "nominal/y/den", np.real(np.poly([-10.0, -20.0, -30.0, -40.0])))

    bad = corrupted(chain, "identify", tmp_path, first_order)
    expect_failure(("synth", bad, "-o", out_dir / "out.h5", "--force"), [out_dir], bad,
                   "G_nom has no lightly damped (complex) pole pair")


def test_synth_refuses_unverified_controller(chain, out_dir, monkeypatch):
    """A controller whose nominal discrete loop is unstable is never written."""
    import rrrvib.synth.design as design

    real = design.loop_checks

    def unstable_nominal(K_impl, P_d, mode_hz, freq_hz=None):
        res = real(K_impl, P_d, mode_hz, freq_hz)
        if freq_hz is None:   # the nominal check of _verify
            res = dict(res, stable=False, max_pole_abs=1.0004)
        return res

    monkeypatch.setattr(design, "loop_checks", unstable_nominal)
    expect_failure(("synth", chain["identify"], "-o", out_dir / "out.h5", "--force"),
                   [out_dir, chain["config"].parent], chain["identify"],
                   "discrete loop with the nominal plant is unstable (max |z| = 1.000400)")


# --- the verification record --------------------------------------------------------------------

def test_written_controller_records_its_verification(chain):
    """The written controller records a passed verification, and the record is right: closed-loop
    poles recomputed here (scipy ZOH, loop assembled by hand) lie inside the unit circle."""
    with h5py.File(chain["synth"], "r") as fh:
        g = fh["controller/y"]
        assert g.attrs["verified"] is True or g.attrs["verified"] == np.True_
        rec = json.loads(g.attrs["verification_json"])
        A, B, C, D = (g[f"implemented/{m}"][()] for m in "ABCD")
        num, den = fh["plant/y/nominal/num"][()], fh["plant/y/nominal/den"][()]
        fs = float(fh["fs_hz"][()])
    assert rec["loop_stable"] is True
    Ap, Bp, Cp, Dp, _ = sps.cont2discrete(sps.tf2ss(num, den), 1.0 / fs, method="zoh")
    # u = K y, y = P u (positive feedback); the direct feedthroughs close an algebraic loop:
    # y = E (Cp x_p + Dp C x_k), u = C x_k + D y with E = (1 - Dp D)^-1
    E = np.linalg.inv(np.eye(1) - Dp @ D)
    Y = E @ np.hstack([Cp, Dp @ C])
    U = np.hstack([np.zeros((1, Ap.shape[0])), C]) + D @ Y
    Acl = np.block([[Ap, np.zeros((Ap.shape[0], A.shape[0]))],
                    [np.zeros((A.shape[0], Ap.shape[0])), A]])
    Acl = Acl + np.vstack([Bp @ U, B @ Y])
    rho = np.max(np.abs(np.linalg.eigvals(Acl)))
    assert rho < 1.0
    assert rho == pytest.approx(rec["loop_max_pole_abs"], abs=1e-6)


VERIFY_CASES = {
    "attribute_deleted": (lambda g: g.attrs.__delitem__("verified"), "has no passed verification record"),
    "attribute_false": (lambda g: g.attrs.__setitem__("verified", False), "has no passed verification record"),
    "attribute_text": (lambda g: g.attrs.__setitem__("verified", "yes"), "has no passed verification record"),
    "record_deleted": (lambda g: g.attrs.__delitem__("verification_json"), "no readable verification record"),
    "record_garbage": (lambda g: g.attrs.__setitem__("verification_json", "{not json"),
                       "no readable verification record"),
    "record_unstable": (lambda g: g.attrs.__setitem__("verification_json", json.dumps({"loop_stable": False})),
                        "its verification record does not show a stable loop"),
}


@pytest.mark.parametrize("case", list(VERIFY_CASES))
def test_validate_refuses_unverified(chain, tmp_path, out_dir, case):
    mutate, message = VERIFY_CASES[case]
    bad = corrupted(chain, "synth", tmp_path, lambda f: mutate(f["controller/y"]))
    expect_failure(("validate", bad, "-o", out_dir / "out.h5", "--force"), [out_dir], bad,
                   "controller/y", message)


# --- excite: invalid experiments ----------------------------------------------------------------

EXCITE_CASES = {
    "zero_excitation": ("force_rms_n = 0.0",
                        "[excite] force_rms_n must be a finite number in (0, 10000], got 0.0"),
    "nan_duration": ("duration_s = nan",
                     "[excite] duration_s must be a finite number in (0, 3600], got nan"),
    "records_too_short": ("duration_s = 0.1", "gives records of 100 samples at 1000 Hz, too short"),
    "wrong_type": ('q2_grid_rad = ["up"]',
                   "[excite] q2_grid_rad must be a non-empty list of finite numbers"),
    "wrong_shape": ("band_hz = [2.0]", "[excite] band_hz must be a list of 2 finite numbers"),
    "unknown_key": ("duration = 4.0", "[excite] duration: unknown key (did you mean duration_s?)"),
}


@pytest.mark.parametrize("case", list(EXCITE_CASES))
def test_excite_invalid_config(tmp_path, out_dir, case):
    line, message = EXCITE_CASES[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"seed = 1\n[excite]\n{line}\n")
    expect_failure(("excite", "-c", cfg, "-o", out_dir / "out.h5", "--force"), [out_dir], cfg, message)


def test_excite_config_not_toml(tmp_path, out_dir, chain):
    expect_failure(("excite", "-c", chain["excite"], "-o", out_dir / "out.h5", "--force"), [out_dir],
                   chain["excite"], "cannot read configuration")


# --- import: recorded time series ---------------------------------------------------------------

FS = 1000.0


def record(tmp_path, name, n=2000, axis="y", fs=FS, seed=0, mutate=None):
    rng = np.random.default_rng(seed)
    cols = {"t": np.arange(n) / fs, f"force_{axis}": rng.normal(size=n)}
    for c in ("accel_x", "accel_y", "accel_z"):
        cols[c] = rng.normal(size=n)
    if mutate:
        mutate(cols)
    path = tmp_path / name
    if name.endswith(".npz"):
        np.savez(path, **cols)
    elif name.endswith(".mat"):
        scipy.io.savemat(path, cols)
    else:
        np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",",
                   header=",".join(cols), comments="")
    return {"file": name, "axis": axis, "q_rad": [0.0, 0.6, -1.2 + 0.1 * seed]}


def write_manifest(tmp_path, entries, head=""):
    lines = [head]
    for e in entries:
        lines += ["[[record]]"] + [f"{k} = {json.dumps(v)}" for k, v in e.items()]
    p = tmp_path / "manifest.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


def _garbage(tmp_path, name, data):
    (tmp_path / name).write_bytes(data)
    return {"file": name, "axis": "y", "q_rad": [0.0, 0.0, 0.0]}


IMPORT_CASES = {
    "record_missing": (lambda d: [{"file": "gone.npz", "axis": "y", "q_rad": [0, 0, 0]}],
                       "gone.npz: file not found"),
    "npz_not_zip": (lambda d: [_garbage(d, "g.npz", b"PK\x03\x04 not really a zip archive")],
                    "g.npz: cannot read"),
    "mat_garbage": (lambda d: [_garbage(d, "g.mat", os.urandom(300))], "g.mat: cannot read"),
    "csv_binary": (lambda d: [_garbage(d, "g.csv", b"t,force_y\n\x00\xff\xfe\n")], "g.csv"),
    "npy_wrong_shape": (lambda d: (np.save(d / "v.npy", np.zeros(500)),
                                   [{"file": "v.npy", "axis": "y", "q_rad": [0, 0, 0], "columns": ["t"]}])[1],
                        "v.npy: .npy record must be 2-D (samples x columns), got (500,)"),
    "complex_column": (lambda d: [record(d, "c.npz", mutate=lambda c: c.__setitem__("accel_y", c["accel_y"] * 1j))],
                       "c.npz: column accel_y is complex"),
    "text_column": (lambda d: [record(d, "s.npz", mutate=lambda c: c.__setitem__("accel_x", np.array(["a"] * 2000)))],
                    "s.npz: column accel_x is not numeric"),
    "inf_in_signal": (lambda d: [record(d, "i.npz", mutate=lambda c: c["force_y"].__setitem__(33, -np.inf))],
                      "i.npz: column force_y has NaN/Inf at sample 33"),
    "record_too_short": (lambda d: [record(d, "s.csv", n=100)], "record of 100 samples is too short (need >= 256)"),
    "zero_excitation": (lambda d: [record(d, "z.mat", mutate=lambda c: c["force_y"].__setitem__(Ellipsis, 0.0))],
                        "z.mat: column force_y is constant: no excitation on axis y"),
    "sampling_rate_mismatch": (lambda d: [record(d, "a.npz"), record(d, "b.npz", fs=2000.0, seed=1)],
                               "records have different sampling rates [1000.0, 2000.0] Hz"),
}


@pytest.mark.parametrize("case", list(IMPORT_CASES))
def test_import_bad_records(tmp_path, out_dir, case):
    build, message = IMPORT_CASES[case]
    m = write_manifest(tmp_path, build(tmp_path))
    expect_failure(("import", m, "-o", out_dir / "out.h5", "--force"), [out_dir, tmp_path], message)


def test_import_manifest_problems(tmp_path, out_dir, chain):
    out = out_dir / "out.h5"
    watch = [out_dir]
    gone = tmp_path / "gone.toml"
    expect_failure(("import", gone, "-o", out, "--force"), watch, gone, "manifest not found",
                   code=2)
    expect_failure(("import", chain["excite"], "-o", out, "--force"), watch, chain["excite"],
                   "cannot read manifest")
    entry = record(tmp_path, "r.csv")
    m = write_manifest(tmp_path, [entry], head="fs_hz = 999.0")
    expect_failure(("import", m, "-o", out, "--force"), watch,
                   "r.csv: time column gives 1000 Hz, manifest says fs_hz = 999")
    m = write_manifest(tmp_path, [dict(entry, q_rad=[0.0, 1.0])])
    expect_failure(("import", m, "-o", out, "--force"), watch, m, "record 1: q_rad must be a list of 3")
    m = write_manifest(tmp_path, [dict(entry, axis="w")])
    expect_failure(("import", m, "-o", out, "--force"), watch, m, "record 1: axis must be one of x, y, z")
    m.write_text("record = [1, 2]\n")
    expect_failure(("import", m, "-o", out, "--force"), watch, m, "record 1: must be a table")


# --- run ----------------------------------------------------------------------------------------

def test_run_bad_config_and_directory(tmp_path, chain):
    gone = tmp_path / "gone.toml"
    expect_failure(("run", "-c", gone, "-d", tmp_path / "r"), [tmp_path], gone,
                   "configuration file not found", code=2)
    expect_failure(("run", "-c", chain["excite"], "-d", tmp_path / "r"), [tmp_path],
                   chain["excite"], "cannot read configuration")
    if os.path.isdir("/sys"):
        expect_failure(("run", "-c", chain["config"], "-d", "/sys/rrrvib-run"), [chain["config"].parent],
                       "/sys/rrrvib-run: cannot create the run directory")
    short = tmp_path / "short.toml"
    short.write_text(TINY.replace("duration_s = 4.0", "duration_s = 0.2"))
    run_dir = tmp_path / "r"
    # every stage's configuration is checked before the first stage runs
    expect_failure(("run", "-c", short, "-d", run_dir), [], f"{short}: [excite] duration_s",
                   "too short")
    assert not run_dir.exists() or not os.listdir(run_dir)


def test_run_stage_failure_keeps_earlier_outputs(tmp_path, chain):
    """identify fails inside `run`: the message names the stage and its input, excite.h5 is
    untouched and no ident.h5 appears."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(TINY.replace("[synth]", "[identify]\nf_max_hz = 600.0\n\n[synth]"))
    run_dir = tmp_path / "run"
    write_stamps(cfg, run_dir)
    shutil.copyfile(chain["excite"], run_dir / "excite.h5")   # newer than its stamp: up to date
    r = invoke("run", "-c", cfg, "-d", run_dir)
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == 1 and len(lines) == 1, r.output
    assert lines[0] == (f"rrrvib run: error: identify ({run_dir / 'excite.h5'}): [identify] "
                        "f_max_hz = 600.0 must be below Nyquist (500.0 Hz)")
    assert "excite: up to date" in r.stdout
    assert (run_dir / "excite.h5").read_bytes() == chain["excite"].read_bytes()
    assert not [p for p in os.listdir(run_dir) if p.startswith(("ident", ".ident"))]
    read_excite(run_dir / "excite.h5")


def test_identify_figures_directory_blocked(chain, out_dir):
    """A file named ``figures`` where the figures go: refused before the identification runs."""
    (out_dir / "figures").write_bytes(b"not a directory")
    expect_failure(("identify", chain["excite"], "-o", out_dir / "ident.h5"), [out_dir],
                   out_dir / "figures", "cannot create the figures directory")
