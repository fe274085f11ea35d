/*
 * csv.c - the result file writer (see mdlc_csv.h). Names are written in
 * double quotes with an embedded '"' doubled (RFC 4180).
 *
 * Numbers are formatted by mdlc_format_g15, which gives exactly the bytes
 * of printf's "%.15g" but about ten times faster: a large model writes
 * millions of numbers, and printf's exact decimal conversion dominated the
 * simulator's run time.
 *
 * Whole rows only: each row is built in one buffer and written with write(2)
 * (no stdio buffer that could hold part of it) while SIGINT, SIGTERM, SIGHUP
 * and SIGPIPE are blocked, so a signal takes effect between rows. A write
 * that fails part-way (a full disk, a file-size limit) is undone with
 * ftruncate back to the end of the last whole row when the output is a
 * regular file; the error message says what the file then holds.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mdlc_csv.h"

/* longest "%.15g" text: "-1.23456789012345e-308" (22) plus the comma */
#define CELL_MAX 24

/* name in double quotes, an embedded '"' doubled, at s; returns the end */
static char *put_quoted(char *s, const char *name)
{
    *s++ = '"';
    for (; *name; name++) {
        if (*name == '"')
            *s++ = '"';
        *s++ = *name;
    }
    *s++ = '"';
    return s;
}

/* What the file holds, for messages: "the header and 12 whole rows (up to t=0.5)". */
static void describe_contents(const mdlc_csv *c, char *buf, size_t size)
{
    if (c->rows == 0)
        snprintf(buf, size, "the header and no rows");
    else
        snprintf(buf, size, "the header and %ld whole row%s (up to t=%.15g)", c->rows,
                 c->rows == 1 ? "" : "s", c->last_time);
}

static int write_failed(mdlc_csv *c, int err, int partial_left)
{
    char holds[160];
    describe_contents(c, holds, sizeof holds);
    const char *why = err == ENOSPC ? "the disk is full"
                      : err == EFBIG ? "the file size limit is reached"
                      : err == EPIPE ? "the reader closed the pipe"
                                     : strerror(err);
    c->failed = 1;
    if (c->header_done)
        mdlc_report(MDLC_ERROR, "cannot write '%s': %s; it holds %s%s; the run stops", c->path,
                    why, holds, partial_left ? ", then a partial row that could not be removed" : "");
    else
        mdlc_report(MDLC_ERROR, "cannot write the header of '%s': %s", c->path, why);
    return MDLC_ERROR;
}

/* Write len bytes whole, with the stopping signals blocked; on a failure remove
 * what was written of them (regular files) and report. A data row (row: 1, at
 * time t) is counted before the signals are let through again, so that a
 * handler sees the count that matches the file. */
static int write_whole(mdlc_csv *c, const char *buf, size_t len, int row, double t)
{
    sigset_t block, old;
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    sigaddset(&block, SIGHUP);
    sigaddset(&block, SIGPIPE);
    sigprocmask(SIG_BLOCK, &block, &old);
    size_t done = 0;
    int err = 0;
    while (done < len) {
        ssize_t n = write(c->fd, buf + done, len - done);
        if (n > 0) {
            done += (size_t)n;
        } else if (n < 0 && errno == EINTR) {
            continue;
        } else {
            err = n < 0 ? errno : EIO;
            break;
        }
    }
    int partial_left = 0;
    if (err && done > 0) /* undo the part written: only whole rows stay */
        partial_left = !c->regular || ftruncate(c->fd, (off_t)c->bytes) != 0;
    if (!err) {
        c->bytes += (long long)len;
        if (row) {
            c->rows++;
            c->last_time = t;
        }
    }
    /* a pending signal acts here, between rows: a SIGPIPE for EPIPE ends the
     * process quietly (unless it is ignored: then the error is reported) */
    sigprocmask(SIG_SETMASK, &old, NULL);
    return err ? write_failed(c, err, partial_left) : MDLC_OK;
}

/*
 * The fast path needs a long double with at least 64 mantissa bits (x86's
 * 80-bit format, or quad precision); elsewhere every number goes through
 * snprintf.
 *
 * A column the model marks as a copy or the negative of an earlier one
 * (mdlc_model.csv_same_as) takes that column's text when its value agrees
 * bit for bit (with the sign flipped for a negative: "%.15g" of -y is "-"
 * and that of y), so the many connected pins of a large model are formatted
 * once.
 *
 * Method: with e the decimal exponent of |x|, p = |x| * 10^(14-e) is
 * computed in long double; its relative error (10^k to within an ulp, one
 * rounding of the product) is below 2e-19, so below 2e-4 in units of the
 * 15th digit, since p < 1e15. The 15 digits are round(p) unless p's
 * fraction lies within 1/256 of one half, where the computed p cannot
 * decide the rounding (or the value is an exact tie): those rare numbers,
 * zero excepted, and non-finite ones go to snprintf.
 */
#if LDBL_MANT_DIG >= 64
#define FAST_G15 1
enum { POW_MIN = -360, POW_MAX = 360 };
static long double pow10_table[POW_MAX - POW_MIN + 1];
static int pow10_ready;

static void pow10_init(void)
{
    if (pow10_ready)
        return;
    for (int k = POW_MIN; k <= POW_MAX; k++)
        pow10_table[k - POW_MIN] = powl(10.0L, (long double)k);
    pow10_ready = 1;
}

static const char digit_pairs[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* the 15 decimal digits of m (10^14 <= m < 10^15) into d[0..14] */
static void fifteen_digits(char *d, uint64_t m)
{
    d[14] = (char)('0' + m % 10);
    m /= 10;
    for (int i = 12; i >= 0; i -= 2) {
        unsigned r = (unsigned)(m % 100);
        m /= 100;
        d[i] = digit_pairs[2 * r];
        d[i + 1] = digit_pairs[2 * r + 1];
    }
}

/* 15 significant digits of |x| (nonzero, finite): *m and decimal exponent
 * *e with |x| ~ m * 10^(e-14); 0 when the rounding is ambiguous */
static int round15(double ax, uint64_t *m, int *e)
{
    uint64_t bits;
    memcpy(&bits, &ax, sizeof bits);
    int b = (int)(bits >> 52) - 1022; /* 2^(b-1) <= ax < 2^b, normal numbers */
    if (b == -1022)                   /* subnormal: below 2^-1022 */
        frexp(ax, &b);
    /* floor((b - 1) log10(2)) = floor(t / 2^18), exact for |b| < 1650 */
    long t = (long)(b - 1) * 78913;
    int e10 = (int)(t >= 0 ? t >> 18 : -((-t + (1L << 18) - 1) >> 18)); /* e or e - 1 */
    for (int pass = 0; pass < 2; pass++, e10++) {
        long double p = (long double)ax * pow10_table[14 - e10 - POW_MIN];
        if (p >= 1e15L)
            continue; /* the exponent is e10 + 1 */
        /* round to an integer by the addition of 2^63 (no change of the
         * x87 rounding mode, which a cast to an integer costs) */
        long double q = (p + 0x1p63L) - 0x1p63L;
        long double frac = p - q; /* exact, in [-1/2, 1/2] */
        if (fabsl(frac) > 0.5L - 1.0L / 256)
            return 0;
        uint64_t r = (uint64_t)(int64_t)(double)q; /* q < 2^53: exact */
        if (r < UINT64_C(100000000000000))
            return 0; /* cannot happen for an exponent that is right or one low */
        if (r == UINT64_C(1000000000000000)) { /* rounded up to the next power */
            r = UINT64_C(100000000000000);
            e10++;
        }
        *m = r;
        *e = e10;
        return 1;
    }
    return 0;
}
#endif

int mdlc_format_g15(char *buf, double x)
{
    if (x == 0) {
        if (signbit(x)) {
            memcpy(buf, "-0", 3);
            return 2;
        }
        memcpy(buf, "0", 2);
        return 1;
    }
#ifdef FAST_G15
    uint64_t m;
    int e;
    if (isfinite(x) && round15(fabs(x), &m, &e)) {
        char d[15];
        fifteen_digits(d, m);
        int nd = 15; /* significant digits after dropping trailing zeros */
        while (d[nd - 1] == '0')
            nd--;
        char *s = buf;
        if (x < 0)
            *s++ = '-';
        if (e >= -4 && e < 15) { /* %f style with 14 - e decimals */
            if (e < 0) {
                *s++ = '0';
                *s++ = '.';
                for (int i = -1; i > e; i--)
                    *s++ = '0';
                memcpy(s, d, (size_t)nd);
                s += nd;
            } else {
                memcpy(s, d, (size_t)e + 1);
                s += e + 1;
                if (nd > e + 1) {
                    *s++ = '.';
                    memcpy(s, d + e + 1, (size_t)(nd - e - 1));
                    s += nd - e - 1;
                }
            }
        } else { /* %e style */
            *s++ = d[0];
            if (nd > 1) {
                *s++ = '.';
                memcpy(s, d + 1, (size_t)nd - 1);
                s += nd - 1;
            }
            *s++ = 'e';
            *s++ = e < 0 ? '-' : '+';
            int ae = e < 0 ? -e : e;
            if (ae >= 100) {
                *s++ = (char)('0' + ae / 100);
                ae %= 100;
            }
            *s++ = digit_pairs[2 * ae];
            *s++ = digit_pairs[2 * ae + 1];
        }
        *s = '\0';
        return (int)(s - buf);
    }
#endif
    return snprintf(buf, CELL_MAX, "%.15g", x);
}

static void free_rows(mdlc_csv *c)
{
    free(c->buf);
    free(c->cell);
    free(c->columns);
    free(c->position);
    c->buf = NULL;
    c->cell = NULL;
    c->columns = NULL;
    c->position = NULL;
}

/* the text of v[i], the value at row position k, at s when the model says it
 * repeats an earlier column (written in this row) and the value agrees;
 * returns its length, or -1 to format it */
static int copy_same(const mdlc_csv *c, const char *row, char *s, const double *v, int i, int k)
{
    int j = c->same_as[i];
    if (j == -1)
        return -1;
    int negative = j < -1;
    if (negative)
        j = -j - 2;
    if (j < 0 || j >= i)
        return -1;
    int pj = c->position ? c->position[j] : j; /* where v[j] is in this row */
    if (pj < 0 || pj >= k)
        return -1;
    uint64_t a, b;
    memcpy(&a, &v[i], sizeof a);
    memcpy(&b, &v[j], sizeof b);
    if (negative)
        b ^= UINT64_C(1) << 63;
    if (a != b)
        return -1;
    const char *t = row + c->cell[pj];
    int len = c->cell[pj + 1] - c->cell[pj] - 1; /* without the comma after it */
    if (!negative) {
        memcpy(s, t, (size_t)len);
        return len;
    }
    if (t[0] == '-') {
        memcpy(s, t + 1, (size_t)len - 1);
        return len - 1;
    }
    s[0] = '-';
    memcpy(s + 1, t, (size_t)len);
    return len + 1;
}

int mdlc_csv_open(mdlc_csv *c, const char *path, const mdlc_model *model)
{
    return mdlc_csv_open_columns(c, path, model, NULL, -1);
}

int mdlc_csv_open_columns(mdlc_csv *c, const char *path, const mdlc_model *model,
                          const int *columns, int n_columns)
{
    memset(c, 0, sizeof *c);
    c->fd = -1;
    c->path = path;
    c->n_cols = columns ? n_columns : model->n_vars;
#ifdef FAST_G15
    pow10_init();
#endif
    c->buf = malloc((size_t)(c->n_cols + 1) * CELL_MAX + 2);
    c->same_as = model->csv_same_as;
    c->cell = c->same_as ? malloc(sizeof(int) * (size_t)(c->n_cols + 1)) : NULL;
    int out_of_memory = !c->buf || (c->same_as && !c->cell);
    if (columns && !out_of_memory) {
        c->columns = malloc(sizeof(int) * (size_t)(n_columns > 0 ? n_columns : 1));
        c->position = malloc(sizeof(int) * (size_t)(model->n_vars > 0 ? model->n_vars : 1));
        out_of_memory = !c->columns || !c->position;
        if (!out_of_memory) {
            for (int i = 0; i < model->n_vars; i++)
                c->position[i] = -1;
            for (int k = 0; k < n_columns; k++) {
                c->columns[k] = columns[k];
                c->position[columns[k]] = k;
            }
        }
    }
    if (out_of_memory) {
        mdlc_report(MDLC_ERROR, "out of memory for the rows of '%s'", path);
        free_rows(c);
        return MDLC_ERROR;
    }
    size_t header_len = 8;
    for (int k = 0; k < c->n_cols; k++)
        header_len += 2 * strlen(model->vars[c->columns ? c->columns[k] : k].name) + 3;
    char *header = malloc(header_len);
    if (!header) {
        mdlc_report(MDLC_ERROR, "out of memory for the header of '%s'", path);
        free_rows(c);
        return MDLC_ERROR;
    }
    if (strcmp(path, "-") == 0) {
        fflush(stdout); /* the rows go to its descriptor directly */
        c->fd = STDOUT_FILENO;
    } else {
        c->fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0666);
        if (c->fd < 0) {
            mdlc_report(MDLC_ERROR, "cannot create '%s': %s", path, strerror(errno));
            free(header);
            free_rows(c);
            return MDLC_ERROR;
        }
    }
    struct stat info;
    c->regular = fstat(c->fd, &info) == 0 && S_ISREG(info.st_mode);
    char *s = put_quoted(header, "time");
    for (int k = 0; k < c->n_cols; k++) {
        *s++ = ',';
        s = put_quoted(s, model->vars[c->columns ? c->columns[k] : k].name);
    }
    *s++ = '\n';
    int st = write_whole(c, header, (size_t)(s - header), 0, 0.0);
    free(header);
    c->header_done = 1;
    return st;
}

int mdlc_csv_write_row(mdlc_csv *c, double t, const double *v)
{
    char *s = c->buf;
    s += mdlc_format_g15(s, t);
    if (c->same_as) {
        for (int k = 0; k < c->n_cols; k++) {
            int i = c->columns ? c->columns[k] : k;
            *s++ = ',';
            c->cell[k] = (int)(s - c->buf);
            int len = copy_same(c, c->buf, s, v, i, k);
            s += len >= 0 ? len : mdlc_format_g15(s, v[i]);
        }
        c->cell[c->n_cols] = (int)(s - c->buf) + 1;
    } else {
        for (int k = 0; k < c->n_cols; k++) {
            *s++ = ',';
            s += mdlc_format_g15(s, v[c->columns ? c->columns[k] : k]);
        }
    }
    *s++ = '\n';
    if (c->failed)
        return MDLC_ERROR; /* reported when it failed */
    return write_whole(c, c->buf, (size_t)(s - c->buf), 1, t);
}

int mdlc_csv_close(mdlc_csv *c)
{
    int st = MDLC_OK;
    free_rows(c);
    if (c->fd < 0)
        return st;
    if (c->fd != STDOUT_FILENO && close(c->fd) != 0 && !c->failed)
        st = write_failed(c, errno, 0);
    c->fd = -1;
    return st;
}
