"""Print the twin's k_d,3 tables of docs/twin.md (linearised loop, rrrvib.validate.twin_kd3).

    python tools/kd3_curve.py [CONFIG] [--q 0,0.55,-0.5] [--factor 3]

Table 1: first y3 mode, damping ratio, FRF peak and joint-3 loop margins against the k_d,3
scale at one configuration. Table 2: at every configuration of the grid, the same nominal and
with k_d,3 x factor.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from rrrvib.config import load_config
from rrrvib.errors import ConfigError
from rrrvib.excite.core import design_configurations
from rrrvib.excite.options import ExciteOptions
from rrrvib.robot.params import TwinParams
from rrrvib.validate.twin_kd3 import KD3_SCALES, kd3_curve, kd3_point


def _curve_table(rows) -> str:
    head = "| k_d3 scale | " + " | ".join(f"{r['scale']:g}" for r in rows) + " |"
    lines = [head, "|---" * (len(rows) + 1) + "|"]
    for label, key, fmt in (("y3 mode [Hz]", "freq_hz", "{:.2f}"), ("ζ", "zeta", "{:.4f}"),
                            ("peak [dB]", "peak_db", "{:.2f}"), ("PM [°]", "pm_deg", "{:.1f}"),
                            ("GM [dB]", "gm_db", "{:.1f}")):
        vals = [fmt.format(r[key]) if r["stable"] else "unstable" for r in rows]
        lines.append(f"| {label} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def _grid_table(params, q_all, factor) -> str:
    lines = [f"| q2, q3 [rad] | f1 [Hz] | ζ | ζ ×{factor:g} | peak [dB] | peak ×{factor:g} [dB] | "
             "Δ peak [dB] | PM / GM | PM / GM ×" f"{factor:g} |",
             "|---|---|---|---|---|---|---|---|---|"]
    for q in q_all:
        a, b = kd3_point(params, q, 1.0), kd3_point(params, q, factor)
        lines.append(f"| {q[1]:.2f}, {q[2]:.2f} | {a['freq_hz']:.2f} | {a['zeta']:.4f} | "
                     f"{b['zeta']:.4f} | {a['peak_db']:.2f} | {b['peak_db']:.2f} | "
                     f"{b['peak_db'] - a['peak_db']:+.2f} | {a['pm_deg']:.0f}° / {a['gm_db']:.1f} dB | "
                     f"{b['pm_deg']:.0f}° / {b['gm_db']:.1f} dB |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default="configs/default.toml")
    ap.add_argument("--q", default="0,0.55,-0.5", help="configuration of table 1 [rad]")
    ap.add_argument("--factor", type=float, default=3.0, help="k_d,3 raise of table 2")
    args = ap.parse_args(argv)
    try:
        cfg, _ = load_config(args.config)
        params = TwinParams.from_config(cfg)
        q = np.array([float(x) for x in args.q.split(",")])
        if q.shape != (3,):
            raise ConfigError("--q needs three comma-separated angles")
    except (ConfigError, ValueError) as exc:
        print(f"kd3_curve: {exc}", file=sys.stderr)
        return 2
    print(f"k_d,3 scale at q = ({', '.join(f'{x:g}' for x in q)}), {args.config}:\n")
    print(_curve_table(kd3_curve(params, q, KD3_SCALES)))
    print(f"\nEvery configuration, nominal and k_d,3 x {args.factor:g}:\n")
    print(_grid_table(params, design_configurations(ExciteOptions.from_config(cfg)), args.factor))
    return 0


if __name__ == "__main__":
    sys.exit(main())
