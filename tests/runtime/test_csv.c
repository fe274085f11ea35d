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
    CHECK(mismatches == 0);
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    return CHECK_DONE("test_csv");
}
