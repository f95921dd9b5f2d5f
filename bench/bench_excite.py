"""Wall time and peak memory of the default excitation (16 configurations x 2 axes x 64 s).

Peak memory is the process's max RSS (resource.getrusage); tracemalloc is not used because it
slows the compiled loop's allocations and would distort the timing.

Prints one JSON object on stdout. The numba compile (or cache load) is timed separately with a
0.1 s run before the measured one.

    .venv/bin/python bench/bench_excite.py [--config configs/default.toml]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import sys
import time

import numba

from rrrvib.config import load_config
from rrrvib.excite.core import run_excitation
from rrrvib.excite.stage import excite_setup


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=os.path.join(os.path.dirname(__file__), "..", "configs",
                                                       "default.toml"))
    args = ap.parse_args(argv)
    cfg, _ = load_config(args.config)
    params, opt = excite_setup(cfg)
    tiny = dataclasses.replace(opt, duration_s=0.1, warmup_s=0.0, q2_grid_rad=(0.5,),
                               q3_grid_rad=(-1.0,), axes=("y",))
    t0 = time.perf_counter()
    run_excitation(params, tiny, cfg["seed"])
    compile_s = time.perf_counter() - t0
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    res = run_excitation(params, opt, cfg["seed"])
    wall_s = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu_s = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    n_cfg, n_ax, n_samples, _ = res["accel_3_m_s2"].shape
    robot_s = n_cfg * n_ax * (n_samples / res["fs_hz"] + opt.warmup_s)
    out = {
        "configs": n_cfg, "axes": n_ax, "duration_s": n_samples / res["fs_hz"],
        "warmup_s": opt.warmup_s, "threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(), "compile_or_cache_load_s": round(compile_s, 3),
        "wall_s": round(wall_s, 3), "robot_time_s": robot_s,
        "robot_time_per_wall_time": round(robot_s / wall_s, 1),
        "cpu_s": round(cpu_s, 3),
        # wall time if every numba thread had a core to itself
        "wall_if_unshared_s": round(cpu_s / numba.get_num_threads(), 3),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "target_wall_s": 30.0, "meets_target": wall_s <= 30.0,
        "meets_target_unshared": cpu_s / numba.get_num_threads() <= 30.0,
    }
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
