/*
 * dopri5.c - adaptive Dormand-Prince 5(4) with FSAL (Hairer, Norsett and
 * Wanner, "Solving ODEs I", II.4-II.5).
 *
 * Error test: err = max_i |e_i| / (tol + tol*max(|x_i|, |xnew_i|)) where e is
 * the difference of the embedded 4th- and 5th-order solutions; the step is
 * accepted when err <= 1. New step: h * min(5, max(0.2, 0.9*err^(-1/5)))
 * (no growth right after a rejection). A discarded or non-finite trial stage
 * rejects the step and halves h. Steps are clipped to land on tout exactly;
 * a step shortened only for that keeps the previously proposed size for
 * the next step. The first step size comes from Hairer's heuristic. With
 * s->one_step, advance returns after each accepted step; s->f_end then
 * tells the event search that the last stage was evaluated at the point
 * reached (FSAL). Subnormal numbers are flushed to zero while it runs
 * (mdlc_solver_advance_flushed).
 * Return codes: see mdlc_solver.h.
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "implicit.h"
#include "mdlc_report.h"
#include "mdlc_solver.h"

static const double C[7] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0, 1.0};
static const double A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84}};
/* 5th-order weights (row 6 of A) minus the embedded 4th-order weights */
static const double E[7] = {71.0 / 57600,  0.0,         -71.0 / 16695, 71.0 / 1920,
                            -17253.0 / 339200, 22.0 / 525, -1.0 / 40};

typedef struct {
    double *k[7]; /* stage derivatives; k[0] = f(t, x) (FSAL) */
    double *xt;   /* stage state */
    double *xn;   /* the 5th-order solution at t + h */
    double *mem;  /* the block all of the above live in */
    int detect;   /* stiffness detection on (for auto) */
    int n_stiff, n_nonstiff;
    int stage_near; /* the last step's stage estimate has h*|lambda| > EARLY_HINT */
    /* the spectral-radius checks (radius_says_stiff), counting accepted
     * steps not cut short to land on tout */
    long n_accepted, next_check, last_check; /* next on the schedule; the latest */
    long gap;                                /* steps from the latest check to a triggered one */
    double rho;                              /* the latest estimate (0: none yet) */
    int n_radius_stiff;                      /* checks in a row that found h*rho large */
} dp_work;

/* max_i |y_i| / (tol + tol*|x_i|) */
static double wnorm(int n, const double *y, const double *x, double tol)
{
    double m = 0.0;
    for (int i = 0; i < n; i++)
        m = fmax(m, fabs(y[i]) / (tol + tol * fabs(x[i])));
    return m;
}

/* Initial step (Hairer's HINIT, max norm); w->k[0] holds f(t, x). */
static double initial_step(mdlc_solver *s, dp_work *w)
{
    int n = s->model->n_states;
    double *f0 = w->k[0], *f1 = w->k[1];
    double d0 = wnorm(n, s->x, s->x, s->tol), d1 = wnorm(n, f0, s->x, s->tol);
    /* no step below 100 ulps of t (at t = 2e10 a step of 1e-6 would not move t) */
    double hlb = fmax(100.0 * DBL_EPSILON * fabs(s->t), mdlc_solver_hmin(s->t));
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? fmax(1e-6, hlb) : fmax(0.01 * d0 / d1, hlb);
    if (!(h0 > 0) || !isfinite(h0)) /* norms that overflowed (a tiny tolerance) */
        h0 = fmax(1e-6, hlb);
    for (int i = 0; i < n; i++)
        w->xt[i] = s->x[i] + h0 * f0[i];
    if (mdlc_solver_eval(s, s->t + h0, w->xt, f1) != MDLC_OK)
        return h0;
    for (int i = 0; i < n; i++)
        f1[i] -= f0[i];
    double d2 = wnorm(n, f1, s->x, s->tol) / h0, d = fmax(d1, d2);
    double h1 = d <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / d, 0.2);
    double h = fmax(hlb, fmin(100.0 * h0, h1));
    /* never 0 or NaN: the smallest step then fails with a readable message */
    return h > 0 && isfinite(h) ? h : mdlc_solver_hmin(s->t);
}

static int dp_init(mdlc_solver *s)
{
    int n = s->model->n_states;
    dp_work *w = calloc(1, sizeof *w);
    double *mem = calloc((size_t)(9 * n + 1), sizeof(double));
    if (!w || !mem) {
        free(w);
        free(mem);
        mdlc_report(MDLC_ERROR, "dopri5: out of memory");
        return MDLC_ERROR;
    }
    for (int j = 0; j < 7; j++)
        w->k[j] = mem + j * n;
    w->xt = mem + 7 * n;
    w->xn = mem + 8 * n;
    w->mem = mem;
    s->work = w;
    if (!(s->tol > 0)) {
        mdlc_report(MDLC_ERROR, "dopri5: the tolerance must be positive (got %g)", s->tol);
        return MDLC_ERROR;
    }
    if (n > 0 && mdlc_solver_eval(s, s->t, s->x, w->k[0]) != MDLC_OK)
        return mdlc_solver_fail(s->t, "model evaluation failed");
    if (n > 0 && !(s->h > 0))
        s->h = initial_step(s, w);
    return MDLC_OK;
}

/* The stage loops, written out per stage J (a constant trip count: the sum
 * over the earlier stages unrolls, and the loop over the states is a plain
 * stream the compiler vectorizes; through w->k[l][i] in a loop over l it
 * reloaded every pointer for every term). The terms are added in the same
 * order as the straightforward loop, so the results are the same. */
static void stage_state(int n, int J, double h, const double *x, double *const *k, double *y)
{
    const double *k0 = k[0], *k1 = k[1], *k2 = k[2], *k3 = k[3], *k4 = k[4], *k5 = k[5];
    const double *a = A[J];
    switch (J) {
    case 1:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i]);
        break;
    case 2:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i] + a[1] * k1[i]);
        break;
    case 3:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i]);
        break;
    case 4:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i] + a[3] * k3[i]);
        break;
    case 5:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i] + a[3] * k3[i] +
                               a[4] * k4[i]);
        break;
    default:
        for (int i = 0; i < n; i++)
            y[i] = x[i] + h * (0.0 + a[0] * k0[i] + a[1] * k1[i] + a[2] * k2[i] + a[3] * k3[i] +
                               a[4] * k4[i] + a[5] * k5[i]);
        break;
    }
}

/* Stages 2..7 of a step of size h; returns the first failing status. */
static int dp_stages(mdlc_solver *s, dp_work *w, double h)
{
    int n = s->model->n_states;
    for (int j = 1; j < 7; j++) {
        double *y = j == 6 ? w->xn : w->xt;
        stage_state(n, j, h, s->x, w->k, y);
        int st = mdlc_solver_eval(s, s->t + C[j] * h, y, w->k[j]);
        if (st != MDLC_OK)
            return st;
    }
    return MDLC_OK;
}

/* The scaled error estimate of the step just computed (E[1] = 0: k[1] is
 * not read). */
static double dp_error(const mdlc_solver *s, const dp_work *w, double h)
{
    int n = s->model->n_states;
    const double *k0 = w->k[0], *k2 = w->k[2], *k3 = w->k[3], *k4 = w->k[4], *k5 = w->k[5],
                 *k6 = w->k[6], *x = s->x, *xn = w->xn;
    double err = 0.0, tol = s->tol;
    for (int i = 0; i < n; i++) {
        double e = E[0] * k0[i] + E[2] * k2[i] + E[3] * k3[i] + E[4] * k4[i] + E[5] * k5[i] +
                   E[6] * k6[i];
        if (!isfinite(xn[i]))
            return INFINITY;
        /* comparisons, not fmax (a libm call per use at -O2): no NaN can occur
         * here (the stages are finite, mdlc_solver_eval checks) */
        double ax = fabs(x[i]), axn = fabs(xn[i]), sc = tol + tol * (axn > ax ? axn : ax);
        double ei = fabs(h * e) / sc;
        if (ei > err)
            err = ei;
    }
    return err;
}

/* Stiffness detection (Hairer & Wanner, Solving ODEs II, sec. IV.2, as in
 * their DOPRI5 code's description): stages 6 and 7 are both at t + h, so
 * |k7 - k6| / |y7 - y6| estimates the dominant eigenvalue |lambda|;
 * h*|lambda| > 3.0 is near the stability boundary (3.3 on the real axis;
 * a little earlier switches stiff runs sooner). STIFF_STEPS such accepted
 * steps (not interrupted by NONSTIFF_STEPS others in a row) mean the step
 * size is limited by stability, not accuracy. Their code waits for 15; auto
 * switches after 8, since a false alarm only costs bdf's larger per-step
 * work, while every explicit step on a stiff model is wasted. */
#define STIFF_STEPS 8
#define NONSTIFF_STEPS 4
#define EARLY_HINT 0.25 /* for radius_says_stiff: a mode within a factor 13 of the boundary */
static int looks_stiff(dp_work *w, int n, double h)
{
    double num = 0.0, den = 0.0;
    for (int i = 0; i < n; i++) {
        double a = w->k[6][i] - w->k[5][i], b = w->xn[i] - w->xt[i];
        num += a * a;
        den += b * b;
    }
    w->stage_near = den > 0.0 && h * h * num > EARLY_HINT * EARLY_HINT * den;
    if (den > 0.0 && h * h * num > 3.0 * 3.0 * den) {
        w->n_nonstiff = 0;
        if (++w->n_stiff >= STIFF_STEPS)
            return 1;
    } else if (++w->n_nonstiff >= NONSTIFF_STEPS) {
        w->n_stiff = 0;
    }
    return 0;
}

/* The second test, for stiff models whose fast modes stay weakly excited:
 * there the stage estimate above sees a mixture of modes, well below the
 * dominant |lambda|, and the step settles at h*rho ~ 2 (the error estimate
 * grows near the stability boundary) without ever crossing 3. rho, the
 * spectral radius of df/dx at the accepted point, is estimated by power
 * iteration on finite-difference products J*u (one model evaluation each).
 * Two checks RECHECK steps apart that find h*rho > RADIUS_STIFF, with h*rho
 * above it by the first one's rho on the steps between, mean the step is
 * held by stability. An accuracy-bound step that resolves its fastest mode
 * keeps h*rho well below 1 at the usual tolerances (dopri5's local error
 * grows as (h*lambda)^5), so the margin to 1.5 separates the two cases.
 *
 * When (counting accepted steps not cut short to land on an output time;
 * the count starts anew at each restart after an event): after 20, 40, 80,
 * then every 160 steps; after 5 too if the stage estimate of that step has
 * h*|lambda| > EARLY_HINT (not always: each short stretch between events
 * would pay for it); and on a step with h*rho > RADIUS_STIFF by the latest
 * estimate (a product, no evaluation), RECHECK steps after a check that
 * found it so, else at least gap steps after the latest check (TRIGGER_GAP,
 * doubled by each such check that does not find it so: a step hovering near
 * 1.5/rho cannot make checks frequent). On a stiff model the accuracy-bound
 * step grows while the fast transient decays and reaches the stability
 * boundary (h*rho ~ 3.3) a few steps after h*rho = 1.5: the latest estimate
 * puts a check at that crossing, not at the schedule's next point (up to 160
 * steps later). Each check costs up to POWER_ITERATIONS evaluations; where
 * h*rho stays below 1.5 and the stage estimate below EARLY_HINT, only the
 * schedule's (about 1% of a long non-stiff run). */
#define RADIUS_STIFF 1.5
#define POWER_ITERATIONS 12
#define FIRST_CHECK 20
#define CHECK_EVERY 160
#define EARLY_CHECK 5
#define RECHECK 2
#define TRIGGER_GAP 4

/* A lower estimate of rho at (s->t, s->x), f0 = f(t, x); 0 when a model
 * evaluation fails. Works in the scaled norm |u_i| / (1 + |x_i|), with the
 * reciprocal scales made once: no division per state in the iterations.
 * *cosine (when not NULL) gets the larger of <u, J u> / (|u| |J u|) for the
 * last two iterates u: both near -1 when the dominant mode is a real
 * decaying one (u then about its eigenvector, J u pointing the other way);
 * for a rotating (complex) pair they swing between signs, one of them now
 * and then near -1 (a mass-spring-damper's do); 1 when unknown. */
static double spectral_radius(mdlc_solver *s, dp_work *w, const double *f0, double *cosine)
{
    int n = s->model->n_states;
    double *u = w->k[1], *xp = w->k[2], *fp = w->k[3], *sc = w->k[4];
    const double *x = s->x;
    unsigned seed = 12345u; /* a fixed start: runs are reproducible */
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        seed = seed * 1103515245u + 12345u;
        sc[i] = 1.0 / (1.0 + fabs(x[i]));
        double q = (double)(seed >> 8 & 0xffff) / 65536.0 + 0.5;
        u[i] = q / sc[i];
        norm += q * q;
    }
    norm = sqrt(norm);
    const double eta = 1e-7; /* the perturbation's scaled size */
    double rho = 0.0, cos_prev = 1.0;
    if (cosine)
        *cosine = 1.0;
    for (int it = 0; it < POWER_ITERATIONS; it++) {
        if (!(norm > 0.0) || !isfinite(norm))
            return rho;
        double a = eta / norm;
        for (int i = 0; i < n; i++)
            xp[i] = x[i] + a * u[i];
        if (mdlc_solver_eval(s, s->t, xp, fp) != MDLC_OK)
            return 0.0;
        /* u <- J*u/|u|; |J*u/|u|| is the new estimate and the next |u| */
        double est = 0.0, dot = 0.0, b = 1.0 / eta;
        for (int i = 0; i < n; i++) {
            double q_old = u[i] * sc[i];
            u[i] = (fp[i] - f0[i]) * b;
            double q = u[i] * sc[i];
            est += q * q;
            dot += q_old * q;
        }
        est = sqrt(est);
        double cos_last = est > 0.0 ? dot / (norm * est) : 1.0;
        if (cosine)
            *cosine = fmax(cos_prev, cos_last);
        cos_prev = cos_last;
        if (fabs(est - rho) <= 1e-2 * est)
            return est;
        rho = norm = est;
    }
    return rho;
}

/* After an accepted step of size h to (s->t, s->x) with f = w->k[0]. */
static int radius_says_stiff(mdlc_solver *s, dp_work *w, double h)
{
    long k = ++w->n_accepted;
    int due = k >= w->next_check, triggered = 0;
    if (h * w->rho > RADIUS_STIFF) /* by the latest estimate */
        triggered = k >= w->last_check + (w->n_radius_stiff ? RECHECK : w->gap);
    else /* fell back below: the check that found it large is not confirmed */
        w->n_radius_stiff = 0;
    if (!due && !triggered && !(k == EARLY_CHECK && w->stage_near))
        return 0;
    if (due)
        w->next_check = k < CHECK_EVERY ? 2 * k : k + CHECK_EVERY;
    w->last_check = k;
    w->rho = spectral_radius(s, w, w->k[0], NULL);
    if (h * w->rho > RADIUS_STIFF)
        return ++w->n_radius_stiff >= 2;
    if (triggered && !due)
        w->gap *= 2;
    w->n_radius_stiff = 0;
    return 0;
}

/* Stiff from the start: at (s->t, s->x) the dominant mode is a real decaying
 * one (the power iteration's last two iterates have cosine < -REAL_COSINE
 * with their images) whose rate rho makes rho*(t_end - t) > STIFF_HORIZON.
 * Explicit steps are then held below 3.3/rho for the whole run,
 * STIFF_HORIZON/3.3 = 3000 of them at least (6 evaluations each), where bdf
 * typically needs a few hundred: the margin keeps runs that dopri5 does
 * better on explicit (fast modes that are oscillatory, or rates below the
 * threshold). A model that only turns stiff later is caught by the checks
 * while dopri5 runs. */
#define REAL_COSINE 0.9
#define STIFF_HORIZON 1e4
int mdlc_dopri5_stiff_at_start(mdlc_solver *s, double t_end)
{
    dp_work *w = s->work;
    if (!w || s->model->n_states == 0 || !(t_end > s->t) || !isfinite(t_end))
        return 0;
    double cosine;
    double rho = spectral_radius(s, w, w->k[0], &cosine);
    return cosine < -REAL_COSINE && rho * (t_end - s->t) > STIFF_HORIZON;
}

void mdlc_dopri5_detect_stiffness(mdlc_solver *s)
{
    dp_work *w = s->work;
    if (w) {
        w->detect = 1;
        w->n_stiff = w->n_nonstiff = 0;
        w->stage_near = 0;
        w->n_accepted = w->last_check = 0;
        w->next_check = FIRST_CHECK;
        w->gap = TRIGGER_GAP;
        w->rho = 0.0;
        w->n_radius_stiff = 0;
    }
}

static int dp_advance(mdlc_solver *s, double tout)
{
    dp_work *w = s->work;
    int n = s->model->n_states, rejected = 0;
    long steps = 0;
    s->f_end = NULL;
    while (s->t < tout) {
        /* the step t moves by (t + h rounds: far from t = 0 the state would
         * otherwise advance by more or less than the time) */
        double h = (s->t + s->h) - s->t;
        int clipped = 0;
        if (h >= 0.999 * (tout - s->t)) {
            h = tout - s->t;
            clipped = 1;
        }
        if (++steps > s->max_steps)
            return mdlc_solver_fail(s->t, "dopri5: more than %ld steps in one output interval"
                                    " (is the model stiff?)", s->max_steps);
        double t_last = s->t + C[6] * h; /* where stage 7 evaluates (C[6] = 1) */
        int st = dp_stages(s, w, h);
        long fevals = s->n_fevals;
        if (st != MDLC_OK && st != MDLC_DISCARD)
            return mdlc_solver_fail(s->t, "model evaluation failed in the step starting");
        double err = st == MDLC_DISCARD ? INFINITY : dp_error(s, w, h);
        double fac = err == 0.0 ? 5.0 : isfinite(err) ? 0.9 * pow(err, -0.2) : 0.5;
        fac = fmin(5.0, fmax(0.2, fac));
        if (!(err <= 1.0)) {
            s->h = h * fac;
            s->n_rejected++;
            rejected = 1;
            if (!(s->h >= mdlc_solver_hmin(s->t))) /* also NaN */
                return mdlc_solver_fail(s->t, "dopri5: step size too small (h=%g)", s->h);
            continue;
        }
        if (rejected)
            fac = fmin(fac, 1.0);
        rejected = 0;
        int stiff = w->detect && looks_stiff(w, n, h);
        memcpy(s->x, w->xn, (size_t)n * sizeof *s->x);
        double *t7 = w->k[0]; /* FSAL: f(t+h, xn) is the next step's k1 */
        w->k[0] = w->k[6];
        w->k[6] = t7;
        s->t = clipped ? tout : s->t + h;
        s->h = clipped ? fmax(h * fac, s->h) : h * fac;
        s->n_steps++;
        /* a step cut to land on tout says nothing about stability */
        if (w->detect && !stiff && !clipped)
            stiff = radius_says_stiff(s, w, h);
        /* stage 7 was at (t, x) unless a landing on tout moved t by rounding
         * or the radius check evaluated since */
        s->f_end = s->t == t_last && s->n_fevals == fevals ? w->k[0] : NULL;
        if (stiff)
            return MDLC_WARNING;
        if (s->one_step)
            return MDLC_OK;
    }
    return MDLC_OK;
}

/* subnormal numbers flushed to zero while dopri5 runs (solver.c), as in bdf */
static int dp_advance_flushed(mdlc_solver *s, double tout)
{
    return mdlc_solver_advance_flushed(dp_advance, s, tout);
}

static void dp_free(mdlc_solver *s)
{
    dp_work *w = s->work;
    if (w)
        free(w->mem);
    free(w);
}

const mdlc_solver_ops mdlc_dopri5_ops = {"dopri5", 0, dp_init, dp_advance_flushed, dp_free};


