"""Numbers quoted in README.md and docs/*.md, checked against the results they quote.

A quoted number carries a marker just before it, invisible in the rendered Markdown::

    γ = <!--run:synth.y.gamma-->1.82, first mode <!--golden:identify.y.nominal_pole_hz.0-->28.13 Hz

``golden:KEY`` is a value of ``data/golden.json`` (the golden regression results that
``tools/golden.py`` reproduces from the stored dataset); ``run:KEY`` a value of
``data/default_run.json``, the headline numbers of the default run (``rrrvib run`` on
``configs/default.toml``). ``KEY`` is a dotted path (list indices as numbers). The number after
the marker must equal the value rounded to the decimals printed (``−`` is a minus sign).

    python tools/docs_numbers.py check              # every marked number (what the tests run)
    python tools/docs_numbers.py record runs/default  # rewrite data/default_run.json from a run
    python tools/docs_numbers.py compare runs/default # a run against data/default_run.json

``compare`` uses the tolerances of ``tools/golden.py``: after ``make pipeline`` it says whether
the quoted default-run numbers are still what the code gives; ``record`` after an intended
change, then the docs' numbers that ``check`` reports.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
GOLDEN = ROOT / "data" / "golden.json"
DEFAULT_RUN = ROOT / "data" / "default_run.json"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: a marker and the number after it (optional sign, ASCII or Unicode minus)
MARKER = re.compile(r"<!--(golden|run):([A-Za-z0-9_.:\- ]+?)-->\s*([-−+]?\d+(?:\.\d+)?)")
SOURCES = {"golden": GOLDEN, "run": DEFAULT_RUN}


def lookup(tree, key: str):
    """The value at the dotted ``key`` of ``tree`` (numbers index lists)."""
    node = tree
    for part in key.split("."):
        if isinstance(node, list):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise KeyError(key)
    return node


def markers(paths=DOCS):
    """``(file, line number, source, key, printed text)`` of every marked number."""
    out = []
    for path in paths:
        for n, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
            for m in MARKER.finditer(line):
                out.append((Path(path), n, m.group(1), m.group(2), m.group(3)))
    return out


def mismatch(value, printed: str) -> str | None:
    """Why ``printed`` is not ``value`` at the precision printed (``None``: it is)."""
    text = printed.replace("−", "-").lstrip("+")
    decimals = len(text.split(".")[1]) if "." in text else 0
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"not a number: {value!r}"
    expected = f"{value:.{decimals}f}"
    if expected == "-0" or expected.startswith("-0.") and float(expected) == 0.0:
        expected = expected[1:]
    return None if expected == text else f"is {expected} ({value!r})"


def check(paths=DOCS) -> list[str]:
    """One line per marked number that does not match (or names no value)."""
    trees = {name: json.loads(p.read_text()) for name, p in SOURCES.items()}
    problems = []
    for path, n, source, key, printed in markers(paths):
        where = f"{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}:{n}"
        try:
            value = lookup(trees[source], key)
        except (KeyError, IndexError, ValueError):
            problems.append(f"{where}: {source}:{key}: no such value")
            continue
        why = mismatch(value, printed)
        if why:
            problems.append(f"{where}: {source}:{key} printed {printed}, {why}")
    return problems


# ----------------------------------------------------------------------------------------------
# the headline numbers of a run directory


def _art(run_dir: Path, name: str, stage: str):
    from rrrvib.io.artifact import read_artifact

    return read_artifact(run_dir / name, stage, check_provenance=False, only=())


def run_numbers(run_dir) -> dict:
    """The numbers the docs quote from a run directory (excite -> validate on one config)."""
    import numpy as np

    from rrrvib.headline import gamma_optimum

    run_dir = Path(run_dir)
    out: dict = {"identify": {}, "synth": {}, "validate": {}}
    ident = _art(run_dir, "ident.h5", "identify")
    for axis in (str(a) for a in np.atleast_1d(ident.get("axes"))):
        fit = ident.get(f"fit/{axis}")
        f_hz = np.asarray(fit["modal_freq_hz"], float)
        zeta = np.asarray(fit["modal_zeta"], float)
        rec = {"n_configurations": int(f_hz.shape[0]),
               "fit_error_db_max": float(np.nanmax(fit["fit_error_db"]))}
        for m in range(f_hz.shape[1]):
            rec[f"mode{m + 1}_hz_min"] = float(np.nanmin(f_hz[:, m]))
            rec[f"mode{m + 1}_hz_max"] = float(np.nanmax(f_hz[:, m]))
            rec[f"mode{m + 1}_zeta_min"] = float(np.nanmin(zeta[:, m]))
            rec[f"mode{m + 1}_zeta_max"] = float(np.nanmax(zeta[:, m]))
        out["identify"][axis] = rec
    synth = _art(run_dir, "synth.h5", "synth")
    for axis in (str(a) for a in np.atleast_1d(synth.get("axes"))):
        grp = synth.get(f"controller/{axis}")
        attrs = grp["@attrs"]
        margins = json.loads(attrs["margins_json"])
        info = json.loads(attrs["info_json"])
        opt = gamma_optimum(info)
        out["synth"][axis] = {"gamma": float(grp["gamma"]), "gamma_opt": opt,
                              "order": int(attrs["order"]),
                              "backoff_percent": 100.0 * float(info.get("backoff", 0.0)),
                              "pm_deg": abs(float(margins["pm_deg"])),
                              "s_at_mode_db": float(margins["s_at_db"]),
                              "s_at_mode_hz": float(margins["s_at_freq_hz"]),
                              "s_max_db": float(margins["s_max_db"])}
    summary = json.loads(_art(run_dir, "validate.h5", "validate").get("summary_json"))
    for axis in sorted({c["name"].split(":")[0] for c in summary["cases"]}):
        cases = [c for c in summary["cases"] if c["name"].startswith(f"{axis}:")]
        measured = [c for c in cases if c["kind"] == "measured"]
        rec = {"n_measured": len(measured)}
        for kind in ("nominal", "kd3"):
            for c in (c for c in cases if c["kind"] == kind):
                rec[kind] = {k: float(c[k]) for k in ("pm_deg", "s_at_mode_db", "s_max_db",
                                                      "gm_db")}
        rec["measured"] = {"pm_deg_min": min(c["pm_deg"] for c in measured),
                           "pm_deg_max": max(c["pm_deg"] for c in measured),
                           "s_at_mode_db_min": min(c["s_at_mode_db"] for c in measured),
                           "s_at_mode_db_max": max(c["s_at_mode_db"] for c in measured),
                           "s_max_db_min": min(c["s_max_db"] for c in measured),
                           "s_max_db_max": max(c["s_max_db"] for c in measured)}
        out["validate"][axis] = rec
    for key in ("psd_peak_reduction_db", "psd_peak_reduction_db_kd3", "psd_peak_hz",
                "letters_rms_error_ratio", "torque_limit_violations", "kd3_factor",
                "closed_loop_min_zeta", "letters_same_window_ratio_10_100",
                "letters_same_window_ratio_band", "ringdown_ratio", "ringdown_s_off",
                "ringdown_s_on"):
        if key in summary:
            out["validate"][key] = summary[key]
    for key in ("before", "after", "after_uncompensated"):  # the 10-100 Hz part [um]
        out["validate"][f"letters_vibration_{key}_um"] = \
            1e6 * summary[f"letters_rms_vibration_error_{key}_m"]
    out["validate"]["letters_vibration_removed_percent"] = 100.0 * (
        1.0 - summary["letters_rms_vibration_error_after_m"]
        / summary["letters_rms_vibration_error_after_uncompensated_m"])
    out["validate"]["passed"] = bool(summary["passed"])
    return out


def _flat(tree, prefix=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _flat(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], tree


def compare(run_dir) -> list[str]:
    """Differences of a run's numbers from ``data/default_run.json`` beyond the tolerances of
    ``tools/golden.py`` (matched by the name's last component; exact for counts)."""
    sys.path.insert(0, str(ROOT / "tools"))
    from golden import TOLERANCES

    new = dict(_flat(run_numbers(run_dir)))
    old = dict(_flat(json.loads(DEFAULT_RUN.read_text())))
    out = []
    for key in sorted(set(new) | set(old)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
            if a != b:
                out.append(f"{key}: recorded {a!r}, run gives {b!r}")
            continue
        last = key.rsplit(".", 1)[-1]
        name = next((t for t in TOLERANCES if last.startswith(t)), None)
        atol, rtol = TOLERANCES.get(name, (0.0, 1e-3))
        if abs(b - a) > atol + rtol * abs(a):
            out.append(f"{key}: recorded {a:.6g}, run gives {b:.6g}")
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["check"] and len(argv) == 1:
        problems = check()
        print("\n".join(problems) if problems else
              f"{len(markers())} marked numbers in README.md and docs/ match")
        return 1 if problems else 0
    if argv[:1] == ["record"] and len(argv) == 2:
        DEFAULT_RUN.write_text(json.dumps(run_numbers(argv[1]), indent=1, sort_keys=True) + "\n")
        print(f"wrote {DEFAULT_RUN.relative_to(ROOT)} from {argv[1]}")
        return 0
    if argv[:1] == ["compare"] and len(argv) == 2:
        diffs = compare(argv[1])
        print("\n".join(diffs) if diffs else f"{argv[1]} reproduces {DEFAULT_RUN.name}")
        return 1 if diffs else 0
    print(__doc__.split("\n\n")[3], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
