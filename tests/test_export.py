"""Export round trips: .mat variables and second-order sections against lsim of K_impl."""

import json

import numpy as np
import control as ct
import pytest
import scipy.io
import scipy.signal as sps

from rrrvib.synth.design import design_compensator
from rrrvib.synth.export import export_mat, export_sos_json, sos_filter, ss_to_zpk
from rrrvib.synth.options import SynthOptions
from rrrvib.synth.plots import plot_open_loop, plot_sensitivity
from plants import bandpass_ba, representative_uncertainty_weight, tip_plant

FS = 1000.0


@pytest.fixture(scope="module")
def design():
    return design_compensator(tip_plant(), bandpass_ba(FS), representative_uncertainty_weight(),
                              FS, SynthOptions(reduce_order=14), solver="riccati")


def test_mat_round_trip(design, tmp_path):
    path = export_mat(design, tmp_path / "k.mat")
    m = scipy.io.loadmat(path)
    K = ct.ss(m["Ak"], m["Bk"], m["Ck"], m["Dk"], m["Ts"].item())
    z = np.exp(2j * np.pi * np.array([3.0, 28.0, 150.0]) / FS)
    np.testing.assert_allclose(K(z), design.K_impl(z), rtol=1e-12)
    # K_impl = -C F from the exported parts
    C = ct.ss(m["Ac"], m["Bc"], m["Cc"], m["Dc"], m["Ts"].item())
    Fz = np.polyval(m["b"].ravel()[::-1], 1 / z) / np.polyval(m["a"].ravel()[::-1], 1 / z)
    np.testing.assert_allclose(-C(z) * Fz, design.K_impl(z), rtol=1e-8)
    assert m["Ts"].item() == pytest.approx(1e-3)


def test_sos_reproduces_lsim_of_k_impl(design, tmp_path):
    path = export_sos_json(design, tmp_path / "k.json")
    sec = json.loads(path.read_text())
    sos = np.asarray(sec["sos"])
    assert sos.shape[1] == 6 and np.all(sos[:, 3] == 1.0) and sec["fs_hz"] == FS
    rng = np.random.default_rng(7)
    y = rng.standard_normal(4000)
    t = np.arange(y.size) / FS
    u_sos = sos_filter(sec, y)
    u_ref = ct.forced_response(design.K_impl, T=t, U=y).outputs
    assert np.max(np.abs(u_sos - u_ref)) <= 1e-9 * np.max(np.abs(u_ref))


def test_ss_to_zpk_on_known_system():
    z0, p0, k0 = np.array([0.5, -0.3]), np.array([0.9, 0.2 + 0.4j, 0.2 - 0.4j]), 2.5
    b, a = sps.zpk2tf(z0, p0, k0)
    sys = ct.ss(ct.tf(b, a, 0.01))
    z, p, k = ss_to_zpk(sys)
    np.testing.assert_allclose(np.sort_complex(z), np.sort_complex(z0), atol=1e-10)
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(p0), atol=1e-10)
    assert k == pytest.approx(k0, rel=1e-10)
    # strictly proper: sections must carry the delay, not drop it
    sec = {"sos": sps.zpk2sos(z0, p0, 1.0).tolist(), "gain": k0}
    from rrrvib.synth.export import _sections
    x = np.zeros(50)
    x[0] = 1.0
    h = k0 * sps.sosfilt(_sections(z0, p0), x)
    np.testing.assert_allclose(h, sps.lfilter(np.r_[0.0, b], a, x), atol=1e-12)  # z^-1 (...)/(...)


def test_plots_written(design, tmp_path):
    p10 = plot_open_loop(design, tmp_path / "fig10.png")
    p11 = plot_sensitivity(design, tmp_path / "fig11.png")
    for p in (p10, p11):
        assert p.stat().st_size > 10_000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_exports_carry_their_provenance(design, tmp_path):
    import json

    import scipy.io

    prov = {"identify_file": "ident.h5 sha256 00ff", "verified": True, "config_toml": "seed = 1"}
    export_mat(design, tmp_path / "c.mat", prov)
    export_sos_json(design, tmp_path / "c.json", prov)
    m = scipy.io.loadmat(tmp_path / "c.mat")
    assert str(m["prov_identify_file"][0]) == "ident.h5 sha256 00ff"
    assert str(m["prov_verified"][0]) == "True"
    j = json.loads((tmp_path / "c.json").read_text())
    assert j["provenance"] == prov and len(j["sos"]) == j["n_sections"]
