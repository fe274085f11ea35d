/*
 * test_events.c - events through the simulation loop (mdlc_sim_run, CSV
 * read back): bouncing-ball impact times against the analytic ones for
 * every method, the Zeno storm, terminate, failing asserts, sampled
 * (time-event) rows against the exact zero-order-hold integral, events at
 * the start and at output points, a 1 kHz sampler, simultaneous events.
 * Models: tests/runtime/models/{ball,sampled,twocross}.c compiled with
 * -Dmdlc_generated_model=NAME_model. argv[1]: a directory for files.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"

extern const mdlc_model ball_model, sampled_model, twocross_model;
static const char *dir = ".";
static double tolerance = 0; /* 0: the model's */

/* ---- messages: collected instead of printed */
static char messages[8192];
static void collect(void *ctx, int status, const char *msg)
{
    (void)ctx;
    (void)status;
    size_t len = strlen(messages);
    snprintf(messages + len, sizeof messages - len, "%s\n", msg);
}

/* ---- a CSV result read back */
#define MAX_ROWS 30000
#define MAX_COLS 8
typedef struct {
    long rows;
    int cols; /* time + variables */
    double (*v)[MAX_COLS];
} table;

static void read_table(const char *path, table *tb)
{
    FILE *f = fopen(path, "r");
    char line[1024];
    tb->rows = 0;
    CHECK(f != NULL);
    if (!f)
        return;
    if (fgets(line, sizeof line, f)) { /* header */
        tb->cols = 1;
        for (char *c = line; *c; c++)
            tb->cols += *c == ',';
    }
    while (tb->rows < MAX_ROWS && fgets(line, sizeof line, f)) {
        char *p = line;
        for (int j = 0; j < tb->cols && j < MAX_COLS; j++) {
            tb->v[tb->rows][j] = strtod(p, &p);
            if (*p == ',')
                p++;
        }
        tb->rows++;
    }
    fclose(f);
}

/* Simulate m with solver `method` (step for rk4), parameter overrides
 * "name=value" (NULL-terminated), stop time and interval; the result into tb. */
static int run(const mdlc_model *m, const char *method, double step, double stop, double interval,
               const char *const *overrides, table *tb, mdlc_solver_stats *stats)
{
    double p[16];
    char path[512];
    mdlc_sim_options o;
    mdlc_csv csv;
    for (int i = 0; i < m->n_params; i++)
        p[i] = m->params[i].default_value;
    for (; overrides && *overrides; overrides++)
        for (int i = 0; i < m->n_params; i++) {
            size_t len = strlen(m->params[i].name);
            if (strncmp(*overrides, m->params[i].name, len) == 0 && (*overrides)[len] == '=')
                p[i] = atof(*overrides + len + 1);
        }
    mdlc_sim_default_options(m, &o);
    o.solver = mdlc_solver_find(method);
    o.step = step;
    o.stop_time = stop;
    o.interval = interval;
    o.quiet = 1;
    o.stats = stats;
    if (tolerance > 0)
        o.tolerance = tolerance;
    snprintf(path, sizeof path, "%s/events_%s_%s.csv", dir, m->name, method);
    messages[0] = '\0';
    CHECK(mdlc_csv_open(&csv, path, m) == MDLC_OK);
    int st = mdlc_sim_run(m, &o, p, &csv);
    CHECK(mdlc_csv_close(&csv) == MDLC_OK);
    read_table(path, tb);
    CHECK(tb->rows == csv.rows);
    return st;
}

/* analytic impact times of the ball: t1 = sqrt(2 h0/g), t_{k+1} = t_k + 2 e^k v1/g */
static double impact_time(int k)
{
    double h0 = 1.0, e = 0.8, g = 9.81, t = sqrt(2 * h0 / g), v1 = g * t, ek = 1.0;
    for (int j = 1; j < k; j++) {
        ek *= e;
        t += 2 * ek * v1 / g;
    }
    return t;
}

/* ball columns: 0 time, 1 h, 2 vel, 3 der(h), 4 der(vel), 5 bounces */
static void test_ball_impacts(table *tb)
{
    const char *methods[] = {"auto", "dopri5", "bdf", "rk4"};
    for (int mi = 0; mi < 4; mi++) {
        mdlc_solver_stats stats;
        /* bdf's own global error at the default 1e-6 is about 1e-6 s in these times */
        tolerance = strcmp(methods[mi], "bdf") == 0 ? 1e-8 : 0;
        int st = run(&ball_model, methods[mi], 0.01, 3.0, 0.1, NULL, tb, &stats);
        tolerance = 0;
        CHECK(st == MDLC_OK);
        int found = 0;
        for (long r = 0; r + 1 < tb->rows && found < 5; r++) {
            double *a = tb->v[r], *b = tb->v[r + 1];
            if (b[5] != a[5] + 1)
                continue;
            found++;
            CHECK(a[0] == b[0]); /* the rows before and after the impact */
            CHECK_NEAR(a[0], impact_time(found), 1e-6);
            CHECK(a[2] < 0 && b[2] > 0);
            CHECK_NEAR(b[2], -0.8 * a[2], 1e-12);
            CHECK(fabs(a[1]) < 1e-9);
            if (fabs(a[0] - impact_time(found)) > 1e-6)
                fprintf(stderr, "  method %s, impact %d\n", methods[mi], found);
        }
        CHECK(found == 5);
        CHECK(stats.state_events >= 5 && stats.time_events == 0);
        /* the output grid is kept between the events */
        for (int k = 1; k <= 30; k++) {
            int on_grid = 0;
            for (long r = 0; r < tb->rows; r++)
                on_grid |= fabs(tb->v[r][0] - 0.1 * k) < 1e-12;
            CHECK(on_grid);
        }
    }
}

static void test_ball_storm_and_stops(table *tb)
{
    mdlc_solver_stats stats;
    /* Zeno: the impacts accumulate at t = t1 + 2 e v1/(g (1-e)) */
    double t_zeno = impact_time(1) + 2 * 0.8 * 9.81 * impact_time(1) / (9.81 * 0.2);
    CHECK(run(&ball_model, "auto", 0, 10.0, 0.1, NULL, tb, &stats) == MDLC_ERROR);
    CHECK(strstr(messages, "event storm at t=") != NULL);
    CHECK(strstr(messages, "the zero crossing involved: h < 0 at ball.mdl:3:10") != NULL);
    CHECK(tb->rows > 100);
    CHECK(tb->v[tb->rows - 1][0] > t_zeno - 1e-3 && tb->v[tb->rows - 1][0] < t_zeno + 1e-6);

    /* terminate() at the third impact: success, the last rows at that time */
    const char *stop3[] = {"n_stop=3", NULL};
    CHECK(run(&ball_model, "auto", 0, 3.0, 0.1, stop3, tb, &stats) == MDLC_OK);
    CHECK(strstr(messages, "terminate") != NULL);
    CHECK_NEAR(tb->v[tb->rows - 1][0], impact_time(3), 1e-6);
    CHECK(tb->v[tb->rows - 1][5] == 3);
    CHECK(tb->v[tb->rows - 2][5] == 2); /* the row before the event */

    /* assert in the when-clause fails at the second impact: the rows up to it stay */
    const char *assert2[] = {"n_assert=2", NULL};
    CHECK(run(&ball_model, "auto", 0, 3.0, 0.1, assert2, tb, &stats) == MDLC_ERROR);
    CHECK(strstr(messages, "assertion bounces < n_assert failed") != NULL);
    CHECK_NEAR(tb->v[tb->rows - 1][0], impact_time(2), 1e-6);

    /* a continuous assert: h > 0.5 fails at t = sqrt(2*0.5/g), after the row at 0.3 */
    const char *low[] = {"h_min=0.5", NULL};
    CHECK(run(&ball_model, "dopri5", 0, 3.0, 0.1, low, tb, &stats) == MDLC_ERROR);
    CHECK(strstr(messages, "assertion h > h_min failed") != NULL);
    CHECK_NEAR(tb->v[tb->rows - 1][0], 0.3, 1e-12);
    CHECK(tb->rows == 4);
}

/* the exact x of the hold: x(t) = sum over samples t_n <= t of cos(t_n)*(min(t, t_{n+1}) - t_n) */
static double hold_integral(double t, double start, double period)
{
    double x = 0.0;
    for (long n = 0;; n++) {
        double tn = start + n * period, tn1 = start + (n + 1) * period;
        if (tn > t + 1e-12)
            break;
        x += cos(tn) * (fmin(t, tn1) - tn);
    }
    return x;
}

/* sampled columns: 0 time, 1 x, 2 der(x), 3 u, 4 n */
static void test_sampled(table *tb)
{
    mdlc_solver_stats stats;
    /* samples on the output grid: each time has the row before and after, no third */
    CHECK(run(&sampled_model, "auto", 0, 1.0, 0.1, NULL, tb, &stats) == MDLC_OK);
    CHECK(tb->rows == 21);
    CHECK(stats.time_events == 10 && stats.state_events == 0);
    CHECK(tb->v[0][0] == 0.0 && tb->v[0][3] == 1.0 && tb->v[0][4] == 1); /* sample at the start */
    for (int n = 1; n <= 10 && tb->rows == 21; n++) {
        double *a = tb->v[2 * n - 1], *b = tb->v[2 * n];
        CHECK_NEAR(a[0], 0.1 * n, 1e-12);
        CHECK(a[0] == b[0]);
        CHECK_NEAR(a[3], cos(0.1 * (n - 1)), 1e-15);
        CHECK_NEAR(b[3], cos(a[0]), 1e-15);
        CHECK(b[4] == n + 1);
        CHECK_NEAR(a[1], hold_integral(0.1 * n, 0.0, 0.1), 1e-9);
        CHECK(a[1] == b[1]);
    }
    /* off the grid: samples at 0.05 + 0.1 n, rows at 0, 0.05, 0.1, ...; no event at 0 */
    const char *off[] = {"start=0.05", NULL};
    CHECK(run(&sampled_model, "bdf", 0, 1.0, 0.1, off, tb, &stats) == MDLC_OK);
    CHECK(tb->rows == 11 + 2 * 10);
    CHECK(tb->v[0][3] == 0.0 && tb->v[0][4] == 0);
    CHECK(stats.time_events == 10);
    for (long r = 0; r < tb->rows; r++)
        CHECK_NEAR(tb->v[r][1], hold_integral(tb->v[r][0], 0.05, 0.1), 1e-7);

    /* a 1 kHz sampler over 10 s is no storm */
    const char *fast[] = {"period=0.001", NULL};
    CHECK(run(&sampled_model, "auto", 0, 10.0, 1.0, fast, tb, &stats) == MDLC_OK);
    CHECK(stats.time_events >= 9999 && stats.time_events <= 10000);
    CHECK_NEAR(tb->v[tb->rows - 1][1], hold_integral(10.0, 0.0, 0.001), 1e-8);
}

/* twocross columns: 0 time, 1 x, 2 der(x), 3 y, 4 n */
static void test_simultaneous(table *tb)
{
    mdlc_solver_stats stats;
    for (int with_sample = 1; with_sample >= 0; with_sample--) {
        const char *no_sample[] = {"ts=-1", NULL};
        CHECK(run(&twocross_model, "auto", 0, 1.0, 0.3, with_sample ? NULL : no_sample, tb,
                  &stats) == MDLC_OK);
        double *last = tb->v[tb->rows - 1];
        CHECK(last[3] == 1); /* the when saw both relations (and the sample) at once */
        CHECK(last[4] == 1); /* in one event iteration */
        int near = 0;
        for (long r = 0; r < tb->rows; r++)
            near += fabs(tb->v[r][0] - 0.5) < 1e-9;
        CHECK(near == 2);
        CHECK(stats.state_events == 1 && stats.time_events == with_sample);
    }
}

int main(int argc, char **argv)
{
    static double rows[MAX_ROWS][MAX_COLS];
    table tb = {0, 0, rows};
    if (argc > 1)
        dir = argv[1];
    mdlc_report_set_handler(collect, NULL);
    test_ball_impacts(&tb);
    test_ball_storm_and_stops(&tb);
    test_sampled(&tb);
    test_simultaneous(&tb);
    mdlc_report_set_handler(NULL, NULL);
    return CHECK_DONE("test_events");
}
