"""The validation report as a folder: sections and contents, the design section's figures, the
time-domain table, images that are PNG files in the folder, nothing outside it; and, where a
Chromium is installed, the same seen in the browser (tools/check_report.py)."""

import re
import struct
from html.parser import HTMLParser
from pathlib import Path

import control as ct
import numpy as np
import pytest

import check_report
from rrrvib.io.ident_file import IdentAxis, IdentResult
from rrrvib.io.synth_file import SynthAxis, SynthDesign
from rrrvib.validate import run_validation, write_report
from rrrvib.validate.options import ValidationSetup
from rrrvib.validate.report import time_domain_rows
from test_validate_run import DT, FS, TINY, _design, _frf, _plant

SECTIONS = ["verdict", "design", "frequency", "time", "letters", "provenance"]
DESIGN_STEMS = ["design_modes", "design_uncertainty_y", "design_S_y", "design_T_y",
                "design_KS_y", "design_C_y", "design_nyquist_y", "design_poles_y"]


def _typed(gain=-20.0):
    """A SynthDesign and IdentResult of the test loop (``K_impl = -C F``)."""
    d = _design(gain)["y"]
    b, a = d["F_ba"]
    C_d = ct.ss(-gain * ct.tf([DT], [1.0, -0.98], DT))
    W_m = ct.tf([0.5, 2.0], [1.0, 200.0])
    weights = {"W_p": ct.tf([1.0, 2.0, 3e4], [2.0, 400.0, 3e4]), "W_u": ct.tf([0.1], [1.0]),
               "W_t": ct.tf([0.5, 2.0], [1.0, 100.0])}
    design = SynthDesign(path=None, fs_hz=FS, axes=("y",), F_ba=(b, a), controllers={
        "y": SynthAxis(K_impl=d["K_impl"], G_nom=_plant(), W_m=W_m, gamma=1.7, verification={},
                       C_d=C_d, weights=weights)})
    fr = _frf()
    fits = [ct.tf(_plant()), ct.tf(1.05 * _plant())]
    ident = IdentResult(path=None, fs_hz=FS, axes=("y",), q_config_rad=fr["q_config_rad"],
                        F_ba=(b, a), freq_hz=fr["freq_hz"], H=fr["H"],
                        coherence=fr["coherence"],
                        models={"y": IdentAxis(G_nom=fits[0], W_m=W_m, fits=fits,
                                               modal_freq_hz=np.array([[28.0, 180.0]] * 2),
                                               modal_zeta=np.array([[0.02, 0.02]] * 2),
                                               fit_error_db=None)})
    return design, ident


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    gain = -20.0
    res = run_validation(_design(gain), _frf(),
                         ValidationSetup.from_config({"seed": 3, "validate": dict(TINY)}))
    design, ident = _typed(gain)
    out = tmp_path_factory.mktemp("run")
    index = write_report(res, out, {"inputs": {"synth.h5": "0" * 64},
                                    "config_toml": "seed = 3\n[validate]\n"},
                         design=design, ident=ident)
    return index, res


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _tags(index):
    p = _Tags()
    p.feed(index.read_text(encoding="utf-8"))
    return p.tags


def test_sections_and_contents_resolve(report):
    tags = _tags(report[0])
    ids = {a["id"] for _, a in tags if "id" in a}
    assert [a["id"] for t, a in tags if t == "section"] == SECTIONS
    toc = [a["href"] for t, a in tags if t == "a" and a.get("href", "").startswith("#")]
    assert toc == [f"#{s}" for s in SECTIONS]
    assert all(h[1:] in ids for h in toc)


def test_every_image_is_a_png_in_the_folder_and_nothing_points_outside(report):
    index = report[0]
    tags = _tags(index)
    srcs = [a["src"] for t, a in tags if t == "img"]
    assert [s[:-4] for s in srcs if s.startswith("design_")] == DESIGN_STEMS
    assert {"fig09_frf.png", "fig10_open_loop.png", "fig16_letters_errors.png"} <= set(srcs)
    for src in srcs:
        data = (index.parent / src).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
        w, h = struct.unpack(">II", data[16:24])
        assert 600 <= w <= 1400 and 300 <= h <= 1000, (src, w, h)  # readable at 120 dpi
    text = index.read_text(encoding="utf-8")
    assert not re.search(r"https?://", text)
    for _, a in tags:
        for key in ("src", "href"):
            v = a.get(key)
            assert v is None or v.startswith("#") or re.fullmatch(r"[\w.-]+\.png", v), v
    assert check_report.static_problems(index.parent)[0] == []


def test_captions_keep_the_papers_figure_numbers_and_json_is_folded(report):
    text = report[0].read_text(encoding="utf-8")
    for n in (3, 8, 9, 10, 11, 12, 16):
        assert f"Fig. {n}:" in text
    details = re.findall(r"<details><summary>([^<]+)</summary><pre>", text)
    assert details == ["Provenance (JSON)", "Configuration (TOML)", "Summary (JSON)"]
    assert "<pre>" not in text.split("<section id='provenance'>")[0]
    assert "<th>γ (H∞ norm)</th>" in text and "<td>1.700</td>" in text


def test_time_domain_table_matches_the_summary(report):
    summary = report[1]["summary"]
    rows = {r[0]: r for r in time_domain_rows(summary)}
    assert set(rows) == {"frequency_cases", "psd_peak_reduction", "psd_peak_reduction_kd3",
                         "letters_error_ratio", "letters_error_ratio_band",
                         "letters_before_after", "ringdown_ratio", "kd3_peak_gain",
                         "closed_loop_zeta", "torque_limits"}
    for key, value in (("letters_error_ratio", "letters_same_window_ratio_10_100"),
                       ("letters_error_ratio_band", "letters_same_window_ratio_band"),
                       ("letters_before_after", "letters_before_after_ratio"),
                       ("ringdown_ratio", "ringdown_ratio")):
        v = summary[value]
        assert rows[key][3].startswith("-" if v is None else f"{v:.2f}"), (key, rows[key])
    assert rows["letters_before_after"][4] is None          # reported, not judged
    red = rows["psd_peak_reduction"]
    assert red[3].startswith(f"{summary['psd_peak_reduction_db']:.1f} dB")
    assert red[4] is summary["checks"]["psd_peak_reduction"] and red[5] is True
    assert rows["letters_error_ratio"][5] is False  # a target, not a requirement
    assert rows["torque_limits"][3] == str(summary["torque_limit_violations"])


def test_the_checker_finds_broken_images_and_external_urls(report, tmp_path):
    import shutil

    bad = tmp_path / "report"
    shutil.copytree(report[0].parent, bad)
    (bad / "design_S_y.png").write_bytes(b"not a png")
    (bad / "fig10_open_loop.png").unlink()
    text = (bad / "index.html").read_text(encoding="utf-8")
    text = text.replace("</body>", "<img src='https://example.org/x.png'>"
                        "<a href='#nowhere'>x</a></body>")
    (bad / "index.html").write_text(text.replace("href='#design'", "href='#desing'"),
                                    encoding="utf-8")
    found = "\n".join(check_report.static_problems(bad)[0])
    for needle in ("design_S_y.png'>: not a PNG", "fig10_open_loop.png'>: no such file",
                   "https://example.org/x.png'> points outside", "#nowhere", "#desing",
                   "section 'design' is not in the contents"):
        assert needle in found, needle


@pytest.mark.skipif(not Path(check_report.CHROMIUM).is_file(), reason="no /usr/bin/chromium")
def test_report_in_headless_chromium(report, tmp_path, capsys):
    shots = tmp_path / "shots"
    assert check_report.main([str(report[0].parent), "--shots", str(shots)]) == 0
    out = capsys.readouterr().out
    n_img = len([t for t, _ in _tags(report[0]) if t == "img"])
    assert f"{n_img} of {n_img} images loaded" in out
    for sec in SECTIONS:
        w, h = check_report.png_size(shots / f"{sec}.png")
        assert w == check_report.WIDTH_PX and h >= 150
    assert check_report.png_size(shots / "design.png")[1] > 8 * 300  # eight figures
