/*
 * test_solvers.c - RK4 and DoPri5 against analytic solutions, output times,
 * the CSV writer and the simulation loop (incl. failures keeping rows).
 * The models are tests/runtime/models/NAME.c compiled with
 * -Dmdlc_generated_model=NAME_model. argv[1]: a directory for files.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"
#include "mdlc_solver.h"

extern const mdlc_model decay_model, oscillator_model, loop_model, fail_model;
static const char *dir = ".";

/* |x(t1) - exp(-t1)| after integrating the decay model (k = 1) from 0. */
static double decay_error(const mdlc_solver_ops *ops, double h, double tol, double t1, long *steps)
{
    double p[5] = {1, 1, 2, 3, 0.5}, x[1] = {1}, v[3];
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, ops, &decay_model, p, x, v, 0.0, h, tol) == MDLC_OK);
    CHECK(mdlc_solver_advance(&s, t1) == MDLC_OK);
    CHECK(s.t == t1);
    *steps = s.n_steps;
    mdlc_solver_free(&s);
    return fabs(x[0] - exp(-t1));
}

static void test_rk4(void)
{
    long steps;
    double e1 = decay_error(&mdlc_rk4_ops, 0.1, 0, 1.0, &steps);
    CHECK(steps == 10);
    double e2 = decay_error(&mdlc_rk4_ops, 0.05, 0, 1.0, &steps);
    double e3 = decay_error(&mdlc_rk4_ops, 0.025, 0, 1.0, &steps);
    double order1 = log2(e1 / e2), order2 = log2(e2 / e3);
    CHECK(order1 > 3.8 && order1 < 4.2);
    CHECK(order2 > 3.8 && order2 < 4.2);
    CHECK(e1 < 1e-6);
    decay_error(&mdlc_rk4_ops, 0.3, 0, 1.0, &steps); /* 0.3 0.3 0.3 0.1 */
    CHECK(steps == 4);

    /* oscillator, several output times */
    double p[2] = {2.0, 0.0}, x[2] = {1, 0}, v[4];
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, &mdlc_rk4_ops, &oscillator_model, p, x, v, 0.0, 0.01, 0) == MDLC_OK);
    for (int k = 1; k <= 100; k++) {
        double t = 0.1 * k;
        CHECK(mdlc_solver_advance(&s, t) == MDLC_OK);
        CHECK(s.t == t);
        CHECK_NEAR(x[0], cos(2 * t), 1e-6);
        CHECK_NEAR(x[1], -2 * sin(2 * t), 2e-6);
    }
    mdlc_solver_free(&s);
}

static void quiet_handler(void *ctx, int status, const char *msg)
{
    (void)ctx;
    (void)status;
    (void)msg;
}

/* max error of the oscillator at t = 1..10 with DoPri5 at tolerance tol */
static double osc_dopri5(double tol, long *steps)
{
    double p[2] = {2.0, 0.0}, x[2] = {1, 0}, v[4], err = 0;
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, &mdlc_dopri5_ops, &oscillator_model, p, x, v, 0.0, 0, tol) == MDLC_OK);
    for (int k = 1; k <= 10; k++) {
        double t = k;
        CHECK(mdlc_solver_advance(&s, t) == MDLC_OK);
        CHECK(s.t == t);
        err = fmax(err, fabs(x[0] - cos(2 * t)));
        err = fmax(err, fabs(x[1] + 2 * sin(2 * t)) / 2);
    }
    *steps = s.n_steps;
    mdlc_solver_free(&s);
    return err;
}

static void test_dopri5(void)
{
    long st4, st6, st8, steps;
    double e4 = osc_dopri5(1e-4, &st4), e6 = osc_dopri5(1e-6, &st6), e8 = osc_dopri5(1e-8, &st8);
    printf("dopri5 oscillator: tol 1e-4 err %.2e (%ld steps), 1e-6 err %.2e (%ld), 1e-8 err %.2e (%ld)\n",
           e4, st4, e6, st6, e8, st8);
    CHECK(e4 < 1e-4 * 10);
    CHECK(e6 < 1e-6 * 10);
    CHECK(e8 < 1e-8 * 10);
    CHECK(e8 < e6 && e6 < e4);
    CHECK(st4 < st6 && st6 < st8);
    CHECK(st6 < 1000);
    /* the step limit per advance() */
    double p[2] = {2.0, 0.0}, x[2] = {1, 0}, v[4];
    mdlc_solver s;
    mdlc_report_set_handler(quiet_handler, NULL);
    CHECK(mdlc_solver_init(&s, &mdlc_dopri5_ops, &oscillator_model, p, x, v, 0.0, 0, 1e-10) == MDLC_OK);
    s.max_steps = 20;
    CHECK(mdlc_solver_advance(&s, 10.0) == MDLC_ERROR);
    CHECK(strstr(mdlc_last_message(), "more than 20 steps") != NULL);
    CHECK(s.t > 0 && s.t < 10.0);
    mdlc_solver_free(&s);
    mdlc_report_set_handler(NULL, NULL);

    double e = decay_error(&mdlc_dopri5_ops, 0, 1e-8, 5.0, &steps);
    CHECK(e < 1e-8);
    CHECK(steps < 200); /* one long interval: the step size grows */
}

static void test_output_times(void)
{
    mdlc_sim_options o;
    mdlc_sim_default_options(&decay_model, &o);
    CHECK(mdlc_sim_output_count(&o) == 11);
    CHECK(mdlc_sim_output_time(&o, 10) == 1.0);
    CHECK_NEAR(mdlc_sim_output_time(&o, 3), 0.3, 1e-15);
    o.interval = 0.3;
    CHECK(mdlc_sim_output_count(&o) == 5);
    CHECK(mdlc_sim_output_time(&o, 4) == 1.0);
    o.interval = 0.1;
    o.stop_time = 0.7;
    CHECK(mdlc_sim_output_count(&o) == 8);
    o.stop_time = 0.14; /* 0.14/0.01 = 14.000000000000002 */
    o.interval = 0.01;
    CHECK(mdlc_sim_output_count(&o) == 15);
    CHECK(mdlc_sim_output_time(&o, 14) == 0.14);
    CHECK(mdlc_sim_output_time(&o, 13) < 0.14);
    o.stop_time = 0.0;
    CHECK(mdlc_sim_output_count(&o) == 1);
}

/* Read a whole file; NULL when missing. */
static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = calloc((size_t)n + 1, 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n)
        buf[0] = '\0';
    fclose(f);
    return buf;
}

static long count_lines(const char *s)
{
    long n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* Run model with options o and params p into dir/name; returns the status
 * and the file contents in *text (caller frees). */
static int run(const mdlc_model *m, mdlc_sim_options *o, double *p, const char *name, char **text)
{
    char path[512];
    mdlc_csv csv;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    o->quiet = 1;
    CHECK(mdlc_csv_open(&csv, path, m) == MDLC_OK);
    int st = mdlc_sim_run(m, o, p, &csv);
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    *text = slurp(path);
    CHECK(*text != NULL);
    return st;
}

static void test_sim_csv(void)
{
    mdlc_sim_options o;
    char *text;
    double p[5] = {3.0, 2.0, 0, 3, 0.5}; /* k = 3, x0 = 2; k2 is recomputed */
    mdlc_sim_default_options(&decay_model, &o);
    CHECK(run(&decay_model, &o, p, "decay.csv", &text) == MDLC_OK);
    CHECK(p[2] == 6.0);
    CHECK(strncmp(text, "\"time\",\"x\",\"der(x)\",\"y\"\n", 24) == 0);
    CHECK(count_lines(text) == 12);
    CHECK(strncmp(text + 24, "0,2,-6,12\n", 10) == 0);
    const char *last = strrchr(text, '\n');
    while (last > text && last[-1] != '\n')
        last--;
    double t, x, dx, y;
    CHECK(sscanf(last, "%lf,%lf,%lf,%lf", &t, &x, &dx, &y) == 4);
    CHECK(t == 1.0);
    CHECK_NEAR(x, 2 * exp(-3.0), 1e-6);
    CHECK_NEAR(dx, -3 * x, 1e-12);
    CHECK_NEAR(y, 6 * x, 1e-12);
    free(text);

    /* the algebraic loop model: y1 = x = exp(-t), y2 = x^2 at every row */
    double pl[1] = {1.0};
    mdlc_sim_default_options(&loop_model, &o);
    for (int solver = 0; solver < 2; solver++) {
        o.solver = solver ? &mdlc_rk4_ops : &mdlc_dopri5_ops;
        o.step = 0.01;
        CHECK(run(&loop_model, &o, pl, "loop.csv", &text) == MDLC_OK);
        CHECK(count_lines(text) == 22);
        char *line = strchr(text, '\n') + 1;
        for (int k = 0; k <= 20 && line != (char *)1; k++, line = strchr(line, '\n') + 1) {
            double y1, y2;
            CHECK(sscanf(line, "%lf,%lf,%lf,%lf,%lf", &t, &x, &dx, &y1, &y2) == 5);
            CHECK_NEAR(t, 0.1 * k, 1e-12);
            CHECK_NEAR(x, exp(-t), 1e-6);
            CHECK_NEAR(y1, x, 1e-9);
            CHECK_NEAR(y2, x * x, 1e-9);
            CHECK_NEAR(dx, -x, 1e-9);
        }
        free(text);
    }
}

static void test_failures(void)
{
    /* every failure mode and solver: rows t = 0 .. 0.5 survive */
    for (int mode = 0; mode < 3; mode++)
        for (int solver = 0; solver < 2; solver++) {
            mdlc_sim_options o;
            double p[2] = {0.5, mode};
            char *text;
            mdlc_sim_default_options(&fail_model, &o);
            o.solver = solver ? &mdlc_rk4_ops : &mdlc_dopri5_ops;
            CHECK(run(&fail_model, &o, p, "fail.csv", &text) == MDLC_ERROR);
            CHECK(count_lines(text) == 7);
            CHECK(strstr(text, "\n0.5,0.5,1\n") != NULL);
            free(text);
        }
}

static const mdlc_var_info quote_vars[] = {{"a\"b", "", ""}, {"der(x)", "", ""}};

static void test_csv_quoting(void)
{
    mdlc_model m = decay_model;
    mdlc_csv csv;
    char path[512];
    double v[2] = {0.1, -1e-20};
    m.n_vars = 2;
    m.vars = quote_vars;
    snprintf(path, sizeof path, "%s/quote.csv", dir);
    CHECK(mdlc_csv_open(&csv, path, &m) == MDLC_OK);
    CHECK(mdlc_csv_write_row(&csv, 0.25, v) == MDLC_OK);
    CHECK(csv.rows == 1 && csv.last_time == 0.25);
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    char *text = slurp(path);
    CHECK(text && strcmp(text, "\"time\",\"a\"\"b\",\"der(x)\"\n0.25,0.1,-1e-20\n") == 0);
    free(text);
    CHECK(mdlc_csv_open(&csv, "/nonexistent-dir/x.csv", &m) == MDLC_ERROR);
}

static int seen_status = -1;
static void handler(void *ctx, int status, const char *msg)
{
    (void)ctx;
    (void)msg;
    seen_status = status;
}

static void test_report(void)
{
    mdlc_report_set_handler(handler, NULL);
    mdlc_report(MDLC_DISCARD, "retry %d", 7);
    CHECK(seen_status == MDLC_DISCARD);
    CHECK(strcmp(mdlc_last_message(), "retry 7") == 0);
    CHECK(mdlc_last_status() == MDLC_DISCARD);
    mdlc_report_clear();
    CHECK(mdlc_last_message()[0] == '\0');
    mdlc_report_set_handler(NULL, NULL);
    mdlc_report(MDLC_DISCARD, "silent");
    CHECK(strcmp(mdlc_last_message(), "silent") == 0);
}

/* mdlc_all_finite against isfinite: every length up to 40 (the vector blocks
 * and the scalar tail), one non-finite value at each position, and finite
 * extremes (largest, subnormal, -0) that must pass */
static void test_all_finite(void)
{
    const double bad[] = {INFINITY, -INFINITY, NAN};
    const double good[] = {1.7976931348623157e308, -1.7976931348623157e308, 4.9e-324, -0.0};
    double a[41] = {0};
    for (size_t n = 0; n <= 40; n++) {
        for (size_t i = 0; i < n; i++)
            a[i] = good[i % 4] * (i % 3 ? 1.0 : -1.0);
        CHECK(mdlc_all_finite(a, n));
        for (size_t at = 0; at < n; at++)
            for (size_t b = 0; b < 3; b++) {
                double keep = a[at];
                a[at] = bad[b];
                CHECK(!mdlc_all_finite(a, n));
                CHECK(mdlc_all_finite(a, at)); /* the values before it */
                a[at] = keep;
            }
    }
}

int main(int argc, char **argv)
{
    if (argc > 1)
        dir = argv[1];
    CHECK(mdlc_solver_find("rk4") == &mdlc_rk4_ops);
    CHECK(mdlc_solver_find("dopri5") == &mdlc_dopri5_ops);
    CHECK(mdlc_solver_find("euler") == NULL);
    test_rk4();
    test_dopri5();
    test_output_times();
    test_sim_csv();
    test_failures();
    test_csv_quoting();
    test_report();
    test_all_finite();
    return CHECK_DONE("test_solvers");
}
