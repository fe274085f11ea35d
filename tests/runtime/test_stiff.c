/*
 * test_stiff.c - the implicit solvers: band/dense LU and RCM (mdlc_linsys),
 * bdf against the analytic solution of a stiff linear system with every
 * Jacobian source, Robertson against reference values, auto's switch, the
 * counters, exact_tout and interpolation. Models: models/stiff.c.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mdlc_linsys.h"
#include "mdlc_report.h"
#include "mdlc_sim.h"

extern const mdlc_model heat_model, heat_fd_model, heat_dense_model, heat_none_model, rober_model;
extern const mdlc_model decay_model, oscillator_model;
double heat_exact(double k, int g, double t);

#define N 50
#define SCRAMBLE(k) (((k) * 7) % N)

static unsigned long rng = 12345;
static double rnd(void)
{
    rng = rng * 6364136223846793005UL + 1442695040888963407UL;
    return (double)((rng >> 11) & 0xFFFFF) / 1048576.0 - 0.5;
}

/* a random sparse n x n matrix with a scrambled band structure; solve with
 * mdlc_linsys and compare with the dense LU of the same M = I - c*J */
static void test_linsys(int n, int half, int scramble, int want_band)
{
    int *colptr = malloc((n + 1) * sizeof(int)), *rowind = malloc(n * (2 * half + 1) * sizeof(int));
    int *perm = malloc(n * sizeof(int)), *iperm = malloc(n * sizeof(int));
    for (int i = 0; i < n; i++)
        perm[i] = scramble ? (int)(((long)i * 37) % n) : i; /* 37 coprime with the sizes used */
    for (int i = 0; i < n; i++)
        iperm[perm[i]] = i;
    double *vals = malloc(n * (2 * half + 1) * sizeof(double)), *dense = calloc(n * n, sizeof(double));
    int q = 0;
    for (int j = 0; j < n; j++) { /* column j = grid point perm[j]; rows = grid neighbours */
        colptr[j] = q;
        for (int i = 0; i < n; i++) {
            int d = perm[i] - perm[j];
            if (d >= -half && d <= half && (d == 0 || rnd() > -0.3)) {
                rowind[q] = i;
                vals[q] = rnd() * 4;
                dense[i * n + j] = vals[q];
                q++;
            }
        }
    }
    colptr[n] = q;
    mdlc_linsys L;
    CHECK(mdlc_linsys_init(&L, n, q, colptr, rowind) == 0);
    CHECK(L.kind == (want_band ? MDLC_LINSYS_BAND : MDLC_LINSYS_DENSE));
    if (L.kind == MDLC_LINSYS_BAND)
        CHECK(L.kl <= 2 * half && L.ku <= 2 * half);
    memcpy(L.J, vals, q * sizeof(double));
    double c = 0.7, *b = malloc(n * sizeof(double)), *b2 = malloc(n * sizeof(double));
    CHECK(mdlc_linsys_factor(&L, c) == 0);
    for (int i = 0; i < n; i++)
        b[i] = b2[i] = rnd();
    mdlc_linsys_solve(&L, b);
    mdlc_linsys D;
    CHECK(mdlc_linsys_init(&D, n, 0, NULL, NULL) == 0);
    CHECK(D.kind == MDLC_LINSYS_DENSE);
    memcpy(D.J, dense, n * n * sizeof(double));
    CHECK(mdlc_linsys_factor(&D, c) == 0);
    mdlc_linsys_solve(&D, b2);
    double err = 0;
    for (int i = 0; i < n; i++)
        err = fmax(err, fabs(b[i] - b2[i]) / (1 + fabs(b2[i])));
    CHECK(err < 1e-10);
    /* a singular M is reported */
    for (int k = 0; k < q; k++)
        L.J[k] = 0.0;
    CHECK(mdlc_linsys_factor(&L, 0.5) == 0); /* M = I */
    mdlc_linsys_free(&L);
    mdlc_linsys_free(&D);
    free(colptr);
    free(rowind);
    free(perm);
    free(iperm);
    free(vals);
    free(dense);
    free(b);
    free(b2);
}

/* Tridiagonal J (a chain): with M = I - c*J diagonally dominant the band LU
 * needs no row swaps (the solve's fast path, fill == 1); with a weak diagonal
 * it swaps (fill 2). Either way the residual |M x - b| must vanish. */
static void test_tridiagonal(int n, double diag, double off, int want_fill)
{
    int *colptr = malloc((n + 1) * sizeof(int)), *rowind = malloc(3 * n * sizeof(int));
    int q = 0;
    for (int j = 0; j < n; j++) {
        colptr[j] = q;
        for (int i = j - 1; i <= j + 1; i++)
            if (i >= 0 && i < n)
                rowind[q++] = i;
    }
    colptr[n] = q;
    mdlc_linsys L;
    CHECK(mdlc_linsys_init(&L, n, q, colptr, rowind) == 0);
    CHECK(L.kind == MDLC_LINSYS_BAND && L.kl == 1 && L.ku == 1 && L.perm == NULL);
    for (int j = 0; j < n; j++)
        for (int k = colptr[j]; k < colptr[j + 1]; k++)
            L.J[k] = rowind[k] == j ? diag * (1 + 0.3 * rnd()) : off * (1 + 0.3 * rnd());
    double c = 0.7, *b = malloc(n * sizeof(double)), *x = malloc(n * sizeof(double));
    CHECK(mdlc_linsys_factor(&L, c) == 0);
    CHECK(L.fill == want_fill);
    for (int i = 0; i < n; i++)
        b[i] = x[i] = rnd();
    mdlc_linsys_solve(&L, x);
    double worst = 0;
    for (int i = 0; i < n; i++) { /* (M x)_i = x_i - c * sum_j J_ij x_j */
        double mx = x[i];
        for (int j = i - 1; j <= i + 1; j++) {
            if (j < 0 || j >= n)
                continue;
            for (int k = colptr[j]; k < colptr[j + 1]; k++)
                if (rowind[k] == i)
                    mx -= c * L.J[k] * x[j];
        }
        worst = fmax(worst, fabs(mx - b[i]));
    }
    CHECK(worst < 1e-12);
    mdlc_linsys_free(&L);
    free(colptr);
    free(rowind);
    free(b);
    free(x);
}

static void test_singular(void)
{
    /* J = I/c makes M = I - c J = 0 */
    int colptr[11], rowind[10];
    for (int j = 0; j <= 10; j++)
        colptr[j] = j;
    for (int j = 0; j < 10; j++)
        rowind[j] = j;
    mdlc_linsys L;
    CHECK(mdlc_linsys_init(&L, 10, 10, colptr, rowind) == 0);
    CHECK(L.kind == MDLC_LINSYS_BAND && L.kl == 0 && L.ku == 0);
    for (int j = 0; j < 10; j++)
        L.J[j] = 2.0;
    CHECK(mdlc_linsys_factor(&L, 0.5) == -1);
    mdlc_linsys_free(&L);
}

/* RCM on a scrambled path graph gives bandwidth 1 */
static void test_rcm(void)
{
    heat_model.bind_parameters(NULL);
    int perm[N], iperm[N];
    CHECK(mdlc_rcm_order(N, heat_model.jac_colptr, heat_model.jac_rowind, perm) == 0);
    int seen[N] = {0};
    for (int i = 0; i < N; i++) {
        CHECK(perm[i] >= 0 && perm[i] < N);
        seen[perm[i]]++;
        iperm[perm[i]] = i;
    }
    for (int i = 0; i < N; i++)
        CHECK(seen[i] == 1);
    int bw = 0;
    for (int j = 0; j < N; j++)
        for (int q = heat_model.jac_colptr[j]; q < heat_model.jac_colptr[j + 1]; q++)
            bw = (int)fmax(bw, abs(iperm[heat_model.jac_rowind[q]] - iperm[j]));
    CHECK(bw == 1);
}

/* max error of the heat model at t = 0.005 .. 0.05 */
static double heat_error(const mdlc_model *m, const mdlc_solver_ops *ops, double tol,
                         mdlc_solver_stats *stats)
{
    double p[1] = {1e4}, x[N], v[2 * N], err = 0;
    m->bind_parameters(p);
    m->initialize(0.0, p, x, v);
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, ops, m, p, x, v, 0.0, 0.0, tol) == MDLC_OK);
    for (int k = 1; k <= 10; k++) {
        double t = 0.005 * k;
        s.exact_tout = k == 10;
        CHECK(mdlc_solver_advance(&s, t) == MDLC_OK);
        CHECK(s.t == t);
        for (int i = 0; i < N; i++)
            err = fmax(err, fabs(x[i] - heat_exact(p[0], SCRAMBLE(i), t)));
    }
    mdlc_solver_get_stats(&s, stats);
    mdlc_solver_free(&s);
    return err;
}

/* Landing on every output time (exact_tout, as the event loop and time events
 * ask) must cost at most one step per output time more than interpolating:
 * the step cut to land is restored afterwards, and the forced changes do not
 * restart the count of equal steps (else h cannot grow when outputs are closer
 * than k+1 steps). */
static void test_landing(void)
{
    long steps[2];
    for (int exact = 0; exact < 2; exact++) {
        double p[1] = {1e4}, x[N], v[2 * N], err = 0;
        heat_model.bind_parameters(p);
        heat_model.initialize(0.0, p, x, v);
        mdlc_solver s;
        CHECK(mdlc_solver_init(&s, &mdlc_bdf_ops, &heat_model, p, x, v, 0.0, 0.0, 1e-6) == MDLC_OK);
        for (int k = 1; k <= 100; k++) {
            double t = 0.001 * k;
            s.exact_tout = exact || k == 100;
            CHECK(mdlc_solver_advance(&s, t) == MDLC_OK);
            CHECK(s.t == t);
            for (int i = 0; i < N; i++)
                err = fmax(err, fabs(x[i] - heat_exact(p[0], SCRAMBLE(i), t)));
        }
        steps[exact] = s.n_steps;
        printf("bdf heat, 100 outputs, %s: err %.2e, %ld steps, %ld LU\n",
               exact ? "landing on each" : "interpolated", err, s.n_steps, s.n_lu);
        CHECK(err < 2e-5);
        mdlc_solver_free(&s);
    }
    CHECK(steps[1] <= steps[0] + 100); /* at most one extra step per output time */
}

static void test_heat(void)
{
    const mdlc_model *models[] = {&heat_model, &heat_fd_model, &heat_dense_model, &heat_none_model};
    for (int k = 0; k < 4; k++) {
        mdlc_solver_stats st;
        double e6 = heat_error(models[k], &mdlc_bdf_ops, 1e-6, &st);
        printf("bdf %-9s tol 1e-6: err %.2e, %ld steps, %ld rejected, %ld f, %ld J, %ld Newton, "
               "%ld LU\n", models[k]->name, e6, st.steps, st.rejected, st.fevals, st.jevals,
               st.newton, st.lu);
        CHECK(e6 < 2e-5);
        /* (the local error test runs at tol/500: bdf.c, LOCAL_TOL_FRACTION) */
        CHECK(st.steps < 300);
        CHECK(st.jevals >= 1 && st.jevals < st.steps);
        CHECK(st.lu >= 1 && st.lu < st.steps);
        CHECK(st.newton >= st.steps);
        if (k == 0)
            CHECK(st.fevals < 3 * st.steps + 10);
        if (k == 1) /* three colors for a tridiagonal pattern */
            CHECK(st.fevals < 3 * st.steps + 4 * st.jevals + 10);
        double e9 = heat_error(models[k], &mdlc_bdf_ops, 1e-9, &st);
        printf("   tol 1e-9: err %.2e, %ld steps, %ld rejected, %ld Newton fails\n", e9, st.steps, st.rejected, st.newton_fails);
        CHECK(e9 < 2e-8);
        CHECK(e9 < e6);
    }
    /* dopri5 needs many more steps (stability-bound), auto switches to bdf */
    mdlc_solver_stats sd, sa;
    double ed = heat_error(&heat_model, &mdlc_dopri5_ops, 1e-6, &sd);
    double ea = heat_error(&heat_model, &mdlc_auto_ops, 1e-6, &sa);
    printf("dopri5 heat: err %.2e, %ld steps; auto: err %.2e, %ld steps, bdf from t=%g\n", ed,
           sd.steps, ea, sa.steps, sa.switch_time);
    CHECK(sd.steps > 300);
    CHECK(ea < 2e-5);
    CHECK(!isnan(sa.switch_time) && sa.switch_time < 0.01);
    CHECK(strcmp(sa.method, "bdf") == 0);
    CHECK(sa.steps < sd.steps / 2);
}

static void test_robertson(void)
{
    /* scipy Radau, rtol 1e-12, tiny atol */
    static const double ts[3] = {40.0, 4e5, 4e10};
    static const double ref[3][3] = {
        {7.1582706871942758e-01, 9.1855347645582962e-06, 2.8416374574580910e-01},
        {4.9382745209798186e-03, 1.9849940879543759e-08, 9.9506170562907958e-01},
        {5.2083451767980810e-08, 2.0833381779250135e-13, 9.9999994791634594e-01}};
    double p[3] = {0.04, 3e7, 1e4}, x[3], v[6];
    rober_model.initialize(0.0, p, x, v);
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, &mdlc_bdf_ops, &rober_model, p, x, v, 0.0, 0.0, 1e-8) == MDLC_OK);
    double worst = 0;
    for (int k = 0; k < 3; k++) {
        CHECK(mdlc_solver_advance(&s, ts[k]) == MDLC_OK);
        for (int i = 0; i < 3; i++)
            worst = fmax(worst, fabs(x[i] / ref[k][i] - 1));
    }
    printf("bdf Robertson tol 1e-8: worst relative error %.2e, %ld steps, %ld f, %ld J, %ld LU\n",
           worst, s.n_steps, s.n_fevals, s.n_jevals, s.n_lu);
    CHECK(worst < 1e-4);
    CHECK(fabs(x[0] + x[1] + x[2] - 1) < 1e-8);
    mdlc_solver_free(&s);
}

/* non-stiff problems: auto stays explicit and matches dopri5's steps exactly */
static void test_auto_nonstiff(void)
{
    double p[2] = {2.0, 0.0}, x[2] = {1, 0}, x2[2] = {1, 0}, v[4];
    mdlc_solver a, d;
    CHECK(mdlc_solver_init(&a, &mdlc_auto_ops, &oscillator_model, p, x, v, 0.0, 0, 1e-8) == MDLC_OK);
    CHECK(mdlc_solver_init(&d, &mdlc_dopri5_ops, &oscillator_model, p, x2, v, 0.0, 0, 1e-8) == MDLC_OK);
    CHECK(mdlc_solver_advance(&a, 10.0) == MDLC_OK);
    CHECK(mdlc_solver_advance(&d, 10.0) == MDLC_OK);
    CHECK(x[0] == x2[0] && x[1] == x2[1]);
    CHECK(isnan(a.switch_time));
    CHECK(strcmp(a.current_method, "dopri5") == 0);
    /* the same steps; auto's spectral-radius checks cost at most 12
     * evaluations each, at 20, 40, 80 and then every 160 steps (at 5 too
     * when the stage estimate has h*|lambda| > 0.25) */
    CHECK(a.n_steps == d.n_steps && a.n_fevals >= d.n_fevals);
    CHECK(a.n_fevals - d.n_fevals <= 12 * (4 + a.n_steps / 160));
    printf("auto oscillator: %ld steps, %ld evaluations (dopri5 %ld)\n", a.n_steps, a.n_fevals,
           d.n_fevals);
    mdlc_solver_free(&a);
    mdlc_solver_free(&d);
}

/* heat from 0 to 0.05 s (outputs every 5 ms) by ops, told the run ends at t_end;
 * the states at the end into x_end */
static void heat_run(const mdlc_solver_ops *ops, double t_end, double *x_end,
                     mdlc_solver_stats *stats)
{
    double p[1] = {1e4}, v[2 * N];
    heat_model.initialize(0.0, p, x_end, v);
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, ops, &heat_model, p, x_end, v, 0.0, 0.0, 1e-6) == MDLC_OK);
    s.t_end = t_end;
    for (int k = 1; k <= 10; k++)
        CHECK(mdlc_solver_advance(&s, 0.005 * k) == MDLC_OK);
    mdlc_solver_get_stats(&s, stats);
    mdlc_solver_free(&s);
}

/* auto's check at the start: bdf at once for a model whose dominant mode is
 * real and decaying when rho*(t_end - t0) > 1e4 (heat: rho ~ 4e4/s), dopri5
 * below that, and for an oscillator (its modes rotate) however long the run */
static void test_auto_start(void)
{
    double xa[N], xb[N];
    mdlc_solver_stats sa, sb;
    heat_run(&mdlc_auto_ops, 1.0, xa, &sa); /* rho*T ~ 4e4 */
    heat_run(&mdlc_bdf_ops, 1.0, xb, &sb);
    printf("auto heat to 1 s: %s from t=%g%s, %ld steps (bdf %ld), %ld evaluations (bdf %ld)\n",
           sa.method, sa.switch_time, sa.switch_at_start ? " (the start)" : "", sa.steps,
           sb.steps, sa.fevals, sb.fevals);
    CHECK(sa.switch_at_start && sa.switch_time == 0.0 && strcmp(sa.method, "bdf") == 0);
    CHECK(sa.steps == sb.steps && memcmp(xa, xb, sizeof xa) == 0); /* bdf's run, bit for bit */
    CHECK(sa.fevals > sb.fevals && sa.fevals <= sb.fevals + 12);
    heat_run(&mdlc_auto_ops, 0.2, xa, &sa); /* rho*T ~ 8e3: dopri5 first, switching later */
    CHECK(!sa.switch_at_start && sa.switch_time > 0.0);
    heat_run(&mdlc_auto_ops, 0.0, xa, &sa); /* the end unknown: no check */
    CHECK(!sa.switch_at_start && sa.switch_time > 0.0);

    double p[2] = {1000.0, 0.0}, x[2] = {1, 0}, v[4];
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, &mdlc_auto_ops, &oscillator_model, p, x, v, 0.0, 0, 1e-8) == MDLC_OK);
    s.t_end = 100.0; /* rho*T = 1e5, but the dominant modes are +-1000i */
    CHECK(mdlc_solver_advance(&s, 0.01) == MDLC_OK);
    CHECK(s.start_checked == 1 && strcmp(s.current_method, "dopri5") == 0);
    CHECK(fabs(x[0] - cos(10.0)) < 1e-6);
    mdlc_solver_free(&s);
    /* damped, w = 5, c = 1 (eigenvalues -0.5 +- 4.97i): the power iteration at the
     * start values ends on an iterate whose image points nearly the opposite way
     * (cosine -0.976) while the one before does not (+0.97), so one cosine alone
     * would take the rotating pair for a real decaying mode; the two last must */
    double pd[2] = {5.0, 1.0}, xd[2] = {1, 0}, vd[4];
    CHECK(mdlc_solver_init(&s, &mdlc_auto_ops, &oscillator_model, pd, xd, vd, 0.0, 0, 1e-8) ==
          MDLC_OK);
    s.t_end = 1e4; /* rho*T ~ 5e4 */
    CHECK(mdlc_solver_advance(&s, 0.01) == MDLC_OK);
    CHECK(s.start_checked == 1 && strcmp(s.current_method, "dopri5") == 0);
    mdlc_solver_free(&s);
}

/* bdf on the oscillator: interpolated output points, exact last point */
static void test_bdf_oscillator(void)
{
    double p[2] = {2.0, 0.0}, x[2] = {1, 0}, v[4], err = 0;
    mdlc_solver s;
    CHECK(mdlc_solver_init(&s, &mdlc_bdf_ops, &oscillator_model, p, x, v, 0.0, 0, 1e-9) == MDLC_OK);
    for (int k = 1; k <= 100; k++) {
        double t = 0.1 * k;
        CHECK(mdlc_solver_advance(&s, t) == MDLC_OK);
        CHECK(s.t == t);
        err = fmax(err, fabs(x[0] - cos(2 * t)));
    }
    printf("bdf oscillator tol 1e-9: err %.2e, %ld steps\n", err, s.n_steps);
    CHECK(err < 1e-6);
    mdlc_solver_free(&s);
    /* decay with one long interval: orders go up, few steps */
    double pd[5] = {1, 1, 2, 3, 0.5}, xd[1] = {1}, vd[3];
    CHECK(mdlc_solver_init(&s, &mdlc_bdf_ops, &decay_model, pd, xd, vd, 0.0, 0, 1e-8) == MDLC_OK);
    s.exact_tout = 1;
    CHECK(mdlc_solver_advance(&s, 5.0) == MDLC_OK);
    CHECK(s.t == 5.0);
    CHECK(fabs(xd[0] - exp(-5.0)) < 1e-7);
    printf("bdf decay tol 1e-8: err %.2e, %ld steps\n", fabs(xd[0] - exp(-5.0)), s.n_steps);
    CHECK(s.n_steps < 400);
    mdlc_solver_free(&s);
}

int main(void)
{
    CHECK(mdlc_solver_find("bdf") == &mdlc_bdf_ops);
    CHECK(mdlc_solver_find("auto") == &mdlc_auto_ops);
    test_linsys(60, 2, 1, 1);
    test_linsys(200, 3, 1, 1);
    test_linsys(7, 1, 0, 0);   /* small: dense */
    test_linsys(100, 40, 1, 0); /* too wide: dense */
    test_tridiagonal(300, -2.0, 1.0, 1); /* a diffusion chain: no swaps */
    test_tridiagonal(300, 0.01, 3.0, 2);  /* weak diagonal: row swaps */
    test_singular();
    test_rcm();
    test_heat();
    test_landing();
    test_robertson();
    test_auto_nonstiff();
    test_auto_start();
    test_bdf_oscillator();
    return CHECK_DONE("test_stiff");
}
