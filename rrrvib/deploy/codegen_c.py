"""C99 source, header and test harness of the implemented compensators (no dependencies).

For each axis the generated code runs ``K_impl = -C F`` as two balanced state-space stages in
series, the bandpass ``F`` and the compensator ``-C`` (:mod:`.realization`), in a float64 and a
float32 variant::

    rrrvib_comp_<axis>_init_<f64|f32>(&state);          /* once, before the first step */
    rrrvib_comp_<axis>_reset_<f64|f32>(&state);         /* when the compensator is enabled */
    force_n = rrrvib_comp_<axis>_step_<f64|f32>(&state, accel_m_s2);   /* every sample */

The functions are pure C99 (no libc call, no allocation, no global mutable state): one state
struct per compensator instance, coefficients as ``static const`` arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["F64_REL_BOUND", "F32_REL_BOUND", "BASENAME", "CompensatorCode", "header_source",
           "c_source", "harness_source", "vectors_name", "file_names"]

#: Bound checked by the harness and the tests on ``max |u - u_ref| / rms(u_ref)``, ``u_ref``
#: the float64 recursion of the stored ``K_impl``: float64 (only the realisation's rounding)...
F64_REL_BOUND = 1e-10
#: ... and float32 (coefficients, state and arithmetic in single precision).
F32_REL_BOUND = 1e-4

BASENAME = "rrrvib_compensator"


@dataclass(frozen=True)
class CompensatorCode:
    """What the generated code of one axis holds and declares.

    Attributes
    ----------
    axis : str
        ``"x"``, ``"y"`` or ``"z"``: the accelerometer channel read and the force axis driven.
    fs_hz : float
        Sample rate the compensator was designed for [Hz].
    stages : tuple
        ``(F, -C)``, each ``(A, B, C, D)`` of its balanced realisation (``out_k = C x_k +
        D in_k``, ``x_{k+1} = A x_k + B in_k``).
    mode_hz : float
        The first mode the compensator attenuates [Hz].
    f32_error, f64_error : float
        Worst error on the test vectors relative to the output rms, measured by the numpy
        recursions in float32 and float64 (:mod:`.realization`).
    """

    axis: str
    fs_hz: float
    stages: tuple
    mode_hz: float
    f32_error: float
    f64_error: float

    @property
    def n_states(self) -> tuple[int, int]:
        """States of ``F`` and of ``C``."""
        return tuple(int(np.asarray(st[0]).shape[0]) for st in self.stages)

    @property
    def input_name(self) -> str:
        return f"accel_3{self.axis}_m_s2"

    @property
    def output_name(self) -> str:
        return f"f3_{self.axis}_n"


def vectors_name(axis: str) -> str:
    """File name of the test vectors of ``axis``."""
    return f"{BASENAME}_vectors_{axis}.csv"


def file_names(axes) -> list[str]:
    """Every file the C export writes for ``axes``."""
    return [f"{BASENAME}.h", f"{BASENAME}.c", f"{BASENAME}_test.c"] + \
        [vectors_name(a) for a in axes]


_TYPES = {"f64": ("double", ""), "f32": ("float", "f")}


def _literal(v: float, variant: str) -> str:
    if variant == "f32":
        return np.format_float_scientific(np.float32(v), unique=True, trim="0") + "f"
    return np.format_float_scientific(float(v), unique=True, trim="0")


def _vector(values, variant: str, indent: str = "    ") -> str:
    items = [_literal(v, variant) for v in np.asarray(values, float).reshape(-1)]
    lines, line = [], indent
    for it in items:
        if len(line) + len(it) + 2 > 99:
            lines.append(line.rstrip())
            line = indent
        line += it + ", "
    lines.append(line.rstrip().rstrip(","))
    return "\n".join(lines)


def _prefix(code: CompensatorCode) -> str:
    return f"rrrvib_comp_{code.axis}"


def header_source(codes: list[CompensatorCode], provenance: str) -> str:
    """Text of ``rrrvib_compensator.h``: the API, the conventions, the measured errors."""
    fs = {c.fs_hz for c in codes}
    lines = [
        f"/* {BASENAME}.h - vibration compensator(s) K_impl = -C F for a real-time target.",
        " *",
        f" * {provenance}",
        " *",
        " * Convention (the loop of the synth stage, docs/synthesis.md): every sample period k",
        " *   y_k  = the accelerometer output of the axis in frame 3 [m/s^2], sampled this period",
        " *          (with the reference motion's expected acceleration subtracted, if any);",
        " *   u_k  = K_impl y = -C(F(y))_k: the force [N] to add on the same axis of frame 3,",
        " *          applied through J^T R like the injected force (paper eqs. 7-8), this period.",
        " * F is the accelerometer bandpass, C the H-infinity compensator; the loop L = P C F is",
        " * closed with negative feedback, so the minus sign is inside K_impl: add u_k as it is.",
        " * The output depends on y_k (direct feedthrough D): call step between sampling the",
        " * accelerometer and writing the force command, once per period at the sample rate.",
        " *",
        " * Realisation: F, then -C, each a balanced state space (equal gramians):",
        " * out_k = C x_k + D in_k, x_{k+1} = A x_k + B in_k, x_0 = 0;",
        " * n_F^2 + n_C^2 + 2 (n_F + n_C) + 2 multiply-adds per step. The state struct also",
        " * holds the bandpass output F y of the last step [m/s^2] (filtered_m_s2).",
        " * init zeroes the state (call once); reset zeroes it too (call when the compensator",
        " * is switched on: the twin resets the state and ramps the output in over 5 samples).",
        " *",
        " * Accuracy on the test vectors (noise, step, sine at the mode; {0}_vectors_<axis>.csv):"
        .format(BASENAME),
        " * max |u - u_ref| / rms(u_ref), u_ref the float64 recursion of the stored K_impl,",
        f" * measured at export (numpy recursion); the harness checks F64 <= {F64_REL_BOUND:g},",
        f" * F32 <= {F32_REL_BOUND:g}:",
    ]
    for c in codes:
        lines.append(f" *   axis {c.axis}: F {c.n_states[0]} + C {c.n_states[1]} states, mode {c.mode_hz:.2f} Hz, "
                     f"float64 {c.f64_error:.2e}, float32 {c.f32_error:.2e}")
    lines += [
        " *",
        f" * Test: cc -std=c99 -O2 -o {BASENAME}_test {BASENAME}_test.c {BASENAME}.c -lm",
        f" *       ./{BASENAME}_test {codes[0].axis} {vectors_name(codes[0].axis)}",
        " */",
        f"#ifndef {BASENAME.upper()}_H",
        f"#define {BASENAME.upper()}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
    ]
    if len(fs) == 1:
        lines += ["/* sample rate the compensators were designed for [Hz] */",
                  f"#define RRRVIB_FS_HZ {_literal(codes[0].fs_hz, 'f64')}", ""]
    lines += [f"#define RRRVIB_F64_REL_BOUND {F64_REL_BOUND:g}",
              f"#define RRRVIB_F32_REL_BOUND {F32_REL_BOUND:g}", ""]
    for c in codes:
        p, (nf, nc) = _prefix(c), _sizes(c)
        lines += [f"/* axis {c.axis}: input {c.input_name} (accelerometer, frame 3) [m/s^2], "
                  f"output {c.output_name} (force, frame 3) [N], {c.fs_hz:g} Hz */",
                  f"#define {nf} {c.n_states[0]}", f"#define {nc} {c.n_states[1]}", ""]
        for v, (t, _) in _TYPES.items():
            lines += [f"typedef struct {{ {t} x_f[{nf}]; {t} x_c[{nc}]; {t} filtered_m_s2; }} "
                      f"{p}_{v}_t;",
                      f"void {p}_init_{v}({p}_{v}_t *state);",
                      f"void {p}_reset_{v}({p}_{v}_t *state);",
                      f"{t} {p}_step_{v}({p}_{v}_t *state, {t} accel_m_s2);", ""]
    lines += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {BASENAME.upper()}_H */", ""]
    return "\n".join(lines)


def _sizes(c: CompensatorCode) -> tuple[str, str]:
    return f"{_prefix(c).upper()}_F_NSTATES", f"{_prefix(c).upper()}_C_NSTATES"


def _stage_arrays(name: str, n: str, abcd, v: str) -> str:
    t, _ = _TYPES[v]
    rows = ",\n".join("    {\n" + _vector(row, v, "        ") + "\n    }"
                      for row in np.asarray(abcd[0], float))
    return f"""static const {t} {name}_a[{n}][{n}] = {{
{rows}
}};
static const {t} {name}_b[{n}] = {{
{_vector(abcd[1], v)}
}};
static const {t} {name}_c[{n}] = {{
{_vector(abcd[2], v)}
}};
static const {t} {name}_d = {_literal(np.asarray(abcd[3]).reshape(-1)[0], v)};
"""


def _stage_step(name: str, n: str, x: str, inp: str, out: str, t: str) -> str:
    """C statements: ``out = c x + d inp; x = a x + b inp`` for one stage."""
    return f"""    {out} = {name}_d * {inp};
    for (i = 0; i < {n}; ++i) {out} += {name}_c[i] * state->{x}[i];
    for (i = 0; i < {n}; ++i) {{
        {t} acc = {name}_b[i] * {inp};
        for (j = 0; j < {n}; ++j) acc += {name}_a[i][j] * state->{x}[j];
        next_{x}[i] = acc;
    }}
    for (i = 0; i < {n}; ++i) state->{x}[i] = next_{x}[i];
"""


def _variant_source(c: CompensatorCode, v: str) -> str:
    t, _ = _TYPES[v]
    p, (nf, nc) = _prefix(c), _sizes(c)
    f_name, c_name = f"{p}_f_{v}", f"{p}_c_{v}"
    return f"""
/* axis {c.axis}, {t}: the bandpass F (accelerometer [m/s^2] -> filtered [m/s^2]) */
{_stage_arrays(f_name, nf, c.stages[0], v)}
/* axis {c.axis}, {t}: the compensator -C (filtered [m/s^2] -> force [N]) */
{_stage_arrays(c_name, nc, c.stages[1], v)}
void {p}_reset_{v}({p}_{v}_t *state)
{{
    int i;
    for (i = 0; i < {nf}; ++i) state->x_f[i] = 0;
    for (i = 0; i < {nc}; ++i) state->x_c[i] = 0;
    state->filtered_m_s2 = 0;
}}

void {p}_init_{v}({p}_{v}_t *state)
{{
    {p}_reset_{v}(state);
}}

{t} {p}_step_{v}({p}_{v}_t *state, {t} accel_m_s2)
{{
    {t} next_x_f[{nf}], next_x_c[{nc}], filtered, force;
    int i, j;
{_stage_step(f_name, nf, "x_f", "accel_m_s2", "filtered", t)}{_stage_step(c_name, nc, "x_c", "filtered", "force", t)}    state->filtered_m_s2 = filtered;
    return force;
}}
"""


def c_source(codes: list[CompensatorCode], provenance: str) -> str:
    """Text of ``rrrvib_compensator.c``."""
    head = (f"/* {BASENAME}.c - see {BASENAME}.h for the conventions.\n"
            f" * {provenance}\n */\n#include \"{BASENAME}.h\"\n")
    return head + "".join(_variant_source(c, v) for c in codes for v in _TYPES)


def harness_source(codes: list[CompensatorCode]) -> str:
    """Text of ``rrrvib_compensator_test.c``: runs both variants on a test-vector CSV.

    ``rrrvib_compensator_test AXIS VECTORS.csv [--dump]`` prints the worst errors relative to
    the expected output's rms and exits 0 when both are within ``RRRVIB_F64_REL_BOUND`` and
    ``RRRVIB_F32_REL_BOUND``, 1 when not, 2 on a usage or file error; ``--dump`` also prints
    ``u_f64,u_f32`` per sample (17 significant digits).
    """
    cases = "\n".join(
        f"""    if (strcmp(axis, "{c.axis}") == 0) {{
        {_prefix(c)}_f64_t s64;
        {_prefix(c)}_f32_t s32;
        {_prefix(c)}_init_f64(&s64);
        {_prefix(c)}_init_f32(&s32);
        for (k = 0; k < n; ++k) {{
            u64[k] = {_prefix(c)}_step_f64(&s64, y[k]);
            u32[k] = (double){_prefix(c)}_step_f32(&s32, (float)y[k]);
        }}
        return 1;
    }}""" for c in codes)
    return f"""/* {BASENAME}_test.c - run the compensator on its test vectors and compare.
 * usage: {BASENAME}_test AXIS VECTORS.csv [--dump]
 * exit 0: both variants within their bounds; 1: a bound exceeded; 2: usage or file error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "{BASENAME}.h"

static int run(const char *axis, const double *y, long n, double *u64, double *u32)
{{
    long k;
{cases}
    return 0;
}}

int main(int argc, char **argv)
{{
    FILE *fh;
    char line[256];
    long n = 0, cap = 1024, k;
    double *y, *u, *u64, *u32, err64 = 0, err32 = 0, ss = 0, rms;
    int dump = argc > 3 && strcmp(argv[3], "--dump") == 0;
    if (argc < 3) {{
        fprintf(stderr, "usage: %s AXIS VECTORS.csv [--dump]\\n", argv[0]);
        return 2;
    }}
    fh = fopen(argv[2], "r");
    if (!fh) {{
        fprintf(stderr, "%s: cannot open\\n", argv[2]);
        return 2;
    }}
    y = malloc(cap * sizeof *y);
    u = malloc(cap * sizeof *u);
    if (!y || !u || !fgets(line, sizeof line, fh)) {{
        fprintf(stderr, "%s: empty or unreadable\\n", argv[2]);
        return 2;
    }}
    while (fgets(line, sizeof line, fh)) {{
        long idx;
        if (n == cap) {{
            cap *= 2;
            y = realloc(y, cap * sizeof *y);
            u = realloc(u, cap * sizeof *u);
            if (!y || !u) {{
                fprintf(stderr, "out of memory\\n");
                return 2;
            }}
        }}
        if (sscanf(line, "%ld,%lf,%lf", &idx, &y[n], &u[n]) != 3) {{
            fprintf(stderr, "%s: line %ld: expected k,input,output\\n", argv[2], n + 2);
            return 2;
        }}
        ++n;
    }}
    fclose(fh);
    u64 = malloc((n + 1) * sizeof *u64);
    u32 = malloc((n + 1) * sizeof *u32);
    if (!u64 || !u32 || n == 0) {{
        fprintf(stderr, "%s: no samples\\n", argv[2]);
        return 2;
    }}
    if (!run(argv[1], y, n, u64, u32)) {{
        fprintf(stderr, "no compensator for axis '%s'\\n", argv[1]);
        return 2;
    }}
    for (k = 0; k < n; ++k) {{
        double e64 = fabs(u64[k] - u[k]), e32 = fabs(u32[k] - u[k]);
        if (e64 > err64) err64 = e64;
        if (e32 > err32) err32 = e32;
        ss += u[k] * u[k];
        if (dump) printf("%.17g,%.17g\\n", u64[k], u32[k]);
    }}
    rms = sqrt(ss / n);
    fprintf(stderr, "axis %s, %ld samples: max error / rms: float64 %.3e (bound %g), "
            "float32 %.3e (bound %g)\\n", argv[1], n, err64 / rms, RRRVIB_F64_REL_BOUND,
            err32 / rms, RRRVIB_F32_REL_BOUND);
    return (err64 <= RRRVIB_F64_REL_BOUND * rms && err32 <= RRRVIB_F32_REL_BOUND * rms) ? 0 : 1;
}}
"""
