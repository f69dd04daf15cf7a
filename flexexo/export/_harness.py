"""The replay harness (``main.c``): a recorded run's measurements and references in, torques out.
"""
from __future__ import annotations

from flexexo.export._cfiles import _Spec
from flexexo.export.interface import _ascii, _column_name, _HARNESS_MARK, STRICT_CFLAGS

def _c_strings(names) -> str:
    return ", ".join(f'"{x}"' for x in names)


def _harness(s: _Spec) -> str:
    n, U = s.name, s.up
    y_cols = [_column_name(x) for x in s.signals.y]
    r_cols = [_column_name(x) for x in s.signals.r]
    tau_head = ",".join(_ascii(x) for x in s.signals.tau)
    if s.params == "compiled":
        setup = f"    status = {n}_init(&ctrl);"
    else:
        setup = (f"    {n}_params params;\n    {n}_default_params(&params);\n"
                 f"    status = {n}_init(&ctrl, &params);")
    setup += f"\n    if (status != {U}_OK) return fail(EXIT_IO, init_refusal(status), 0);"
    return f"""/*
 * {_HARNESS_MARK} "{n}" (flexexo {s.version}).
 *
 * Replays a recorded run: reads its measurements and references from a CSV,
 * calls {n}_step once per row, and writes the torques as CSV.
 *
 * Build: cc {" ".join(STRICT_CFLAGS)} main.c {n}.c -o {n}_replay -lm
 * Run:   ./{n}_replay run.csv torques.csv
 *
 * Input: a header line of comma-separated column names, then one row per
 * sample. The columns named {y_cols[0]} ... {y_cols[-1]} (y, in the order of {n}.h) and
 * {r_cols[0]} ... {r_cols[-1]} (r) are read, wherever they are and whatever follows the
 * name (a unit in brackets, as flexexo's SimulationResult.to_csv writes them);
 * a column t, if present, is copied to the output; other columns are ignored.
 * Output: t [s], then the {U}_N_TAU torques, one row per input row, printed
 * with 17 significant digits.
 * Exit status: 0 success; 1 usage or I/O error; 2 malformed CSV; 3 the
 * controller refused a sample (a non-finite input or output).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "{n}.h"

#define MAX_LINE 65536
#define MAX_COLS 1024
#define EXIT_IO 1
#define EXIT_CSV 2
#define EXIT_STEP 3

static const char *const y_columns[{U}_N_Y] = {{{_c_strings(y_cols)}}};
static const char *const r_columns[{U}_N_R] = {{{_c_strings(r_cols)}}};

static int fail(int code, const char *what, long line)
{{
    if (line > 0)
        fprintf(stderr, "{n}_replay: line %ld: %s\\n", line, what);
    else
        fprintf(stderr, "{n}_replay: %s\\n", what);
    return code;
}}

/* What init's code says (see {n}.h). */
static const char *init_refusal(int code)
{{
    switch (code) {{
    case {U}_ERR_TS: return "init refused the constants: {U}_ERR_TS, the sample time is not {U}_TS";
    case {U}_ERR_INPUT: return "init refused the constants: {U}_ERR_INPUT, a non-finite constant";
    case {U}_ERR_RANGE: return "init refused the constants: {U}_ERR_RANGE, one out of its range";
    default: return "init refused the constants";
    }}
}}

/* Strip the line end; 0 if the line did not fit in the buffer. */
static int chomp(char *line)
{{
    size_t len = strlen(line);
    if (len == 0 || line[len - 1] != '\\n') return 0;
    while (len > 0 && (line[len - 1] == '\\n' || line[len - 1] == '\\r')) line[--len] = '\\0';
    return 1;
}}

/* The column whose name (up to a space or '[') is `name`, or -1. */
static int find_column(char *const *names, int n, const char *name)
{{
    int i;
    size_t len = strlen(name);
    for (i = 0; i < n; ++i) {{
        const char *c = names[i];
        while (*c == ' ') ++c;
        if (strncmp(c, name, len) == 0 && (c[len] == '\\0' || c[len] == ' ' || c[len] == '['))
            return i;
    }}
    return -1;
}}

int main(int argc, char **argv)
{{
    static char line[MAX_LINE];
    static char *names[MAX_COLS];
    static double row[MAX_COLS];
    int y_at[{U}_N_Y], r_at[{U}_N_R];
    int ncols = 0, t_at, i, status;
    long lineno = 1, sample = 0;
    char *p;
    double y[{U}_N_Y], r[{U}_N_R], tau[{U}_N_TAU];
    {n}_state ctrl;
    FILE *in, *out;

    if (argc != 3) {{
        fprintf(stderr, "usage: %s run.csv torques.csv\\n", argv[0]);
        return EXIT_IO;
    }}
    in = fopen(argv[1], "r");
    if (in == 0) return fail(EXIT_IO, "cannot open the input CSV", 0);
    if (fgets(line, sizeof line, in) == 0 || !chomp(line))
        return fail(EXIT_CSV, "no header line (or one too long)", lineno);
    for (p = strtok(line, ","); p != 0 && ncols < MAX_COLS; p = strtok(0, ","))
        names[ncols++] = p;
    for (i = 0; i < {U}_N_Y; ++i)
        if ((y_at[i] = find_column(names, ncols, y_columns[i])) < 0)
            return fail(EXIT_CSV, y_columns[i], lineno);
    for (i = 0; i < {U}_N_R; ++i)
        if ((r_at[i] = find_column(names, ncols, r_columns[i])) < 0)
            return fail(EXIT_CSV, r_columns[i], lineno);
    t_at = find_column(names, ncols, "t");
    out = fopen(argv[2], "w");
    if (out == 0) return fail(EXIT_IO, "cannot open the output CSV", 0);
{setup}
    fprintf(out, "t [s],{tau_head}\\n");
    while (fgets(line, sizeof line, in) != 0) {{
        int c = 0;
        ++lineno;
        if (!chomp(line) && !feof(in)) return fail(EXIT_CSV, "line too long", lineno);
        if (line[0] == '\\0') continue;
        p = line;
        for (;;) {{
            char *end;
            if (c == MAX_COLS) return fail(EXIT_CSV, "too many columns", lineno);
            row[c++] = strtod(p, &end);
            if (end == p) return fail(EXIT_CSV, "a field that is not a number", lineno);
            while (*end == ' ') ++end;
            if (*end == '\\0') break;
            if (*end != ',') return fail(EXIT_CSV, "a field that is not a number", lineno);
            p = end + 1;
        }}
        if (c != ncols) return fail(EXIT_CSV, "a row whose length differs from the header's", lineno);
        for (i = 0; i < {U}_N_Y; ++i) y[i] = row[y_at[i]];
        for (i = 0; i < {U}_N_R; ++i) r[i] = row[r_at[i]];
        status = {n}_step(&ctrl, y, r, tau);
        if (status != {U}_OK) return fail(EXIT_STEP, "the controller refused the sample", lineno);
        fprintf(out, "%.17g", t_at >= 0 ? row[t_at] : (double)sample * {U}_TS);
        for (i = 0; i < {U}_N_TAU; ++i) fprintf(out, ",%.17g", tau[i]);
        fprintf(out, "\\n");
        ++sample;
    }}
    if (ferror(in)) return fail(EXIT_IO, "cannot read the input CSV", 0);
    fclose(in);
    if (fclose(out) != 0) return fail(EXIT_IO, "cannot write the output CSV", 0);
    return 0;
}}
"""
