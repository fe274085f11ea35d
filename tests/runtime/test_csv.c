/*
 * test_csv.c - mdlc_format_g15 must give exactly printf's "%.15g" bytes:
 * the result files are compared byte for byte between builds.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "mdlc_csv.h"

static long mismatches;

static void same(double x)
{
    char want[64], got[64];
    snprintf(want, sizeof want, "%.15g", x);
    int len = mdlc_format_g15(got, x);
    if (strcmp(want, got) != 0 || len != (int)strlen(want)) {
        if (mismatches++ < 10)
            fprintf(stderr, "%a: printf '%s', mdlc_format_g15 '%s' (%d)\n", x, want, got, len);
    }
}

static void around(double x)
{
    double lo = x, hi = x;
    for (int i = 0; i < 4; i++) {
        same(lo);
        same(-lo);
        same(hi);
        same(-hi);
        lo = nextafter(lo, 0);
        hi = nextafter(hi, INFINITY);
    }
}

static uint64_t state = 0x9e3779b97f4a7c15u;
static uint64_t next(void)
{
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
}

/* whole rows through the writer (repeated values, negatives of earlier ones,
 * zeros of both signs, NaNs), without and with the model's csv_same_as hints
 * (which name the earlier column a value repeats, and are sometimes wrong
 * here), all columns or a selection (which leaves out some of the columns
 * the hints name): exactly the bytes of printf's rows */
static void rows_with_repeats(int hinted, int selected)
{
    enum { N = 300, ROWS = 40 };
    static mdlc_var_info vars[N];
    static char names[N][16];
    for (int i = 0; i < N; i++) {
        snprintf(names[i], sizeof names[i], "x%d", i);
        vars[i].name = names[i];
        vars[i].unit = "";
        vars[i].description = "";
    }
    static int hint[N];
    mdlc_model m;
    memset(&m, 0, sizeof m);
    m.n_vars = N;
    m.vars = vars;
    m.csv_same_as = hinted ? hint : NULL;
    for (int i = 0; i < N; i++)
        hint[i] = -1;
    const char *path = "test_csv_rows.csv";
    mdlc_csv csv;
    static int columns[N];
    int n_columns = 0;
    for (int i = 0; i < N; i++)
        if (i % 3 != 1)
            columns[n_columns++] = i;
    if (selected)
        CHECK(mdlc_csv_open_columns(&csv, path, &m, columns, n_columns) == MDLC_OK);
    else
        CHECK(mdlc_csv_open(&csv, path, &m) == MDLC_OK);
    static char want[ROWS][N * 32];
    double v[N];
    for (int r = 0; r < ROWS; r++) {
        double t = 0.125 * r;
        char *w = want[r];
        w += sprintf(w, "%.15g", t);
        for (int i = 0; i < N; i++) {
            uint64_t k = next() % 8;
            int j = i > 0 ? (int)(next() % (uint64_t)i) : 0;
            if (r == 0 && i > 0)
                hint[i] = k < 3 ? j : k < 5 ? -j - 2 : -1; /* a column's hint is fixed */
            if (hint[i] != -1 && next() % 4 != 0) /* mostly as the hint says */
                v[i] = hint[i] >= 0 ? v[hint[i]] : -v[-hint[i] - 2];
            else if (i > 0 && k < 3)
                v[i] = v[j]; /* a repeat */
            else if (i > 0 && k < 5)
                v[i] = -v[j]; /* a negative */
            else if (k == 5)
                v[i] = (next() % 2) ? 0.0 : -0.0;
            else if (k == 6 && r % 5 == 0)
                v[i] = (next() % 2) ? NAN : -NAN;
            else
                v[i] = (double)(int64_t)(next() % 2001 - 1000) / 7.0 + t; /* shared across rows */
            if (!selected || i % 3 != 1)
                w += sprintf(w, ",%.15g", v[i]);
        }
        strcat(w, "\n");
        CHECK(mdlc_csv_write_row(&csv, t, v) == MDLC_OK);
    }
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    FILE *f = fopen(path, "r");
    CHECK(f != NULL);
    static char line[N * 32];
    CHECK(fgets(line, sizeof line, f) != NULL); /* the header */
    const char *head = selected ? "\"time\",\"x0\",\"x2\",\"x3\",\"x5\","
                                : "\"time\",\"x0\",\"x1\",\"x2\",";
    CHECK(strncmp(line, head, strlen(head)) == 0);
    for (int r = 0; r < ROWS; r++) {
        CHECK(fgets(line, sizeof line, f) != NULL);
        if (strcmp(line, want[r]) != 0 && mismatches++ < 10)
            fprintf(stderr, "row %d differs:\n%s%s", r, want[r], line);
    }
    fclose(f);
    remove(path);
}

int main(void)
{
    mdlc_model m;
    mdlc_csv csv;
    memset(&m, 0, sizeof m);
    CHECK(mdlc_csv_open(&csv, "/dev/null", &m) == MDLC_OK); /* also prepares the tables */
    same(0.0);
    same(-0.0);
    same(INFINITY);
    same(-INFINITY);
    same(NAN);
    around(DBL_MAX);
    around(DBL_MIN);
    around(0x1p-1074); /* the smallest subnormal */
    around(1e-310);
    /* every power of ten, the %f / %e switches (1e-5, 1e15), rounding carries */
    for (int k = -323; k <= 308; k++) {
        around(pow(10, k));
        around(9.999999999999995 * pow(10, k));
        around(1.000000000000005 * pow(10, k));
    }
    /* exact ties at the 15th digit and integers near 10^15 */
    for (int i = 0; i < 1000; i++) {
        same(100000000000000.5 + 2 * i);
        same(999999999999999.0 - i);
        same(0.5 + i);
        same(i / 8.0);
        same(i * 0.001);
    }
    for (long i = 0; i < 600000; i++) {
        uint64_t r = next();
        double x;
        memcpy(&x, &r, sizeof x); /* any bit pattern */
        same(x);
        same((double)(r >> 11) * 0x1p-53 * pow(10, (int)(next() % 41) - 20));
        same((double)(int64_t)(r % 2000001) / 1000 - 1000); /* short decimals */
        same(sin((double)i) * 1e-3);
    }
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    rows_with_repeats(0, 0);
    rows_with_repeats(1, 0);
    rows_with_repeats(0, 1);
    rows_with_repeats(1, 1);
    CHECK(mismatches == 0);
    return CHECK_DONE("test_csv");
}
