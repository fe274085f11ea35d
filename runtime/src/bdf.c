/*
 * bdf.c - variable-order (1..5), variable-step BDF for stiff problems.
 *
 * Method. The backward differentiation formula of order k, in backward
 * differences of the solution at a constant step h,
 *     sum_{j=1..k} (1/j) nabla^j y_{n+1} = h f(t_{n+1}, y_{n+1})
 * (Brenan, Campbell & Petzold, "Numerical Solution of Initial-Value Problems
 * in DAEs", ch. 3; Shampine & Reichelt, "The MATLAB ODE Suite", 1997, for the
 * quasi-constant step form used here). The work array holds the differences
 * D_j = nabla^j y_n, j = 0..k+2. With the predictor p = sum_{j<=k} D_j and
 * y_{n+1} = p + d, every difference of y_{n+1} is that of p plus d, so the
 * formula becomes
 *     d + psi - c f(t_{n+1}, p + d) = 0,  c = h/g_k,  psi = sum_{j<=k} g_j D_j / g_k
 * with g_j = 1 + 1/2 + ... + 1/j, and d = nabla^{k+1} y_{n+1}.
 *
 * Newton. Simplified Newton on d with M = I - c J, J = d(dx)/dx from the
 * model (analytic sparse or dense, else finite differences; implicit.c), LU
 * by mdlc_linsys (band LU after RCM renumbering when J is sparse and narrow,
 * else dense). J and its LU are reused across steps: the LU is redone when c
 * moved by more than 30% from the c it was made with, or after 20 steps; J is
 * re-evaluated after 50 steps, or when the Newton iteration failed with a J
 * older than the current step (after a retry with factors for the current c,
 * when they were made for another). While c differs from the factored c the
 * correction is scaled by 2/(1 + c/c_lu) (as CVODE does). Convergence: the
 * rate crate is estimated from successive corrections (crate = max(0.3*crate,
 * |delta_m|/|delta_{m-1}|)); it is carried across steps and new factors (new
 * factors for the same or a fresher J converge at least as fast) and reset to
 * 1 only by a failed iteration. Factors made for c_lu != c contract by at
 * most |g-1|/(g+1), g = c/c_lu (for a linear problem, in every mode, with
 * the scaling above): that is a floor for the rate used in the test. The
 * iteration stops when |delta| * min(1, rate) <= 0.1 in the error norm
 * (CVODE's coefficient), so with a small carried rate one iteration
 * suffices (about 1.05 model evaluations per step on a linear ladder); at
 * most 4 iterations, and a growth of the correction by 2 is divergence. A
 * failure with a fresh J (or a model DISCARD, or a singular M) cuts h by 4.
 *
 * Error control. The local error of order k is about d/(k+1); the step is
 * accepted when ||d/(k+1)|| <= 1 in the weighted RMS norm with weights
 * 1/(tol*|y_i| + tol*nominal_i). Rejection: h *= max(0.1, 0.9*err^(-1/(k+1)))
 * (at most 0.9; at most 0.25 from the second rejection in a row on); from
 * the third on, the order also drops by one, h then from the error estimate
 * of the lower order. Like CVODE, the order is kept for the first failures:
 * a lower order is usually less accurate at the same step.
 *
 * Step and order selection. After k+1 steps of equal size and order, the
 * errors of orders k-1 (||D_k||/k), k and k+1 (||nabla^{k+2} y||/(k+2)) give
 * the step factors (bias*err_q)^(-1/(q+1)), biases 1.3, 1.2 and 3 (as in
 * CVODE, the estimate for k+1 is trusted least); the order with the largest
 * factor wins, h grows by at most 10, and a factor in [0.8, 1.5) on the same
 * order is skipped (it would only cost an LU). When the step right after
 * an order increase is rejected, the order is not raised again for 2(k+2)
 * steps (this breaks the cycle order 1 -> 2 at 10x the step -> rejected ->
 * order 1 that a sharp solution feature otherwise repeats). Changing h by r
 * rewrites the differences for the new spacing: D' = B A(r) D with
 * A_lj = prod_{m<j} (m - l r)/j! (the interpolating polynomial at
 * t_n - l r h) and B_il = (-1)^l binom(i, l) (differences of those values).
 *
 * Layout: the differences are stored order-major (D_j is an array over the
 * states), so the per-step loops run over two states at a time (vec2.h),
 * every lane doing the scalar operations in the scalar order.
 *
 * Output. Steps run past tout and the interpolating polynomial
 *     y(t_n + s h) = sum_j D_j prod_{m<j} (s + m)/j!
 * gives x(tout), unless s->exact_tout or s->one_step is set: then the step
 * that would pass tout is cut to end on it (two equal steps when one step
 * and a sliver would remain), and after landing h goes back to the size
 * the error control had chosen; these forced changes of h do not restart the
 * count of equal steps (see rescale_forced). The first step (order 1) is
 * chosen by the first advance, which knows tout (initial_step: bounded by
 * the way to tout, not by absolute sizes). Time is kept as t0 + tn with tn
 * from 0, so a restart at a large t loses no step size to the rounding of t.
 *
 * Speed. Per step the solver touches D once (accept_differences also makes
 * the next weights, predictor and order-selection norms, and rescale the
 * predictor for the new step); the predictor and difference loops are
 * written out per order, each state's row read into registers and stored
 * once, the rows aligned to cache lines; subnormal numbers are flushed to
 * zero while bdf runs (bdf_advance_flushed).
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "implicit.h"
#include "mdlc_report.h"
#include "mdlc_solver.h"
#include "vec2.h"

#define MAXORD 5
#define MAX_NEWTON 4
#define NLS_COEF 0.1 /* Newton stops at this correction size, in error-norm units */
#define LU_MAX_AGE 20
#define JAC_MAX_AGE 50
#define DGMAX 0.3
/* The local error test runs at this fraction of the tolerance (but not
 * below LOCAL_TOL_FLOOR, where rounding in the differences would dominate),
 * so that the global error, the sum of the local errors that slow modes carry
 * along, stays within a few tol of each signal's range: docs/accuracy.md */
#define LOCAL_TOL_FRACTION 0.002
#define LOCAL_TOL_FLOOR 1e-13
/* error biases of the step factors (the estimate for order k+1 is the least
 * reliable: it rests on the last two corrections only) */
#define BIAS_K 1.2
#define BIAS_LO 1.3
#define BIAS_HI 3.0

#define ND (MAXORD + 3) /* differences kept per state: D_0 .. D_{k+2} */

typedef struct {
    int n;
    size_t np; /* n padded to whole vectors: the length of every array below */
    /* the differences, order-major: D_j of state i is D[j*np + i]; the padding
     * lanes of D, d and f stay 0 (scale 1, so their weights are finite) */
    double *D;
    double *ypred, *psi, *d, *del, *f, *ewt, *scale, *tmp;
    double *mem;
    mdlc_jac jac;
    /* the time of the last accepted point as t0 + tn: steps are summed in tn,
     * which starts at 0, so no step is lost to the rounding of a large t0 (a
     * restart at t = 2e10 resolves a transient of microseconds) */
    double t0, tn, h;
    double tol; /* of the local error test (see LOCAL_TOL_FRACTION) */
    int k, n_equal;
    double c_lu;   /* c of the current factors; 0: none */
    int jac_valid; /* J has been evaluated */
    int jac_fresh; /* J was evaluated during the current step attempt */
    long jac_age, lu_age;
    double crate;
    double nls_tol; /* Newton stops at this correction size (error-norm units) */
    double dnorm;   /* ||d|| when the Newton iteration knows it, else -1 */
    int pred_valid; /* ypred and psi are set for the current D, h and k */
    int raised;     /* the order was raised for the current step */
    int no_raise;   /* steps before the order may be raised again */
    double h_wanted; /* the step before it was cut to land on tout (0: none) */
    int hi_wait;     /* accepted steps until D_{k+2} is one spacing again (after a forced h) */
} bdf_work;

static const double GAMMA[MAXORD + 2] = {0.0,
                                         1.0,
                                         1.5,
                                         1.5 + 1.0 / 3.0,
                                         1.5 + 1.0 / 3.0 + 0.25,
                                         1.5 + 1.0 / 3.0 + 0.25 + 0.2,
                                         1.5 + 1.0 / 3.0 + 0.25 + 0.2 + 1.0 / 6.0};

/* D_j, an array over the states */
static inline double *diff(const bdf_work *w, int j) { return w->D + (size_t)j * w->np; }

/* the error weights for y (init; accept_differences makes them on each step) */
static void set_weights(bdf_work *w, const double *y, double tol)
{
    for (int i = 0; i < w->n; i++)
        w->ewt[i] = 1.0 / (tol * (fabs(y[i]) + w->scale[i]));
    for (size_t i = (size_t)w->n; i < w->np; i++)
        w->ewt[i] = 1.0 / (tol * w->scale[i]);
}

/* The per-state loops of every step, written out for each order K (a
 * constant trip count lets the compiler unroll the short difference loops,
 * which are most of the work per state). */
#define FOR_EACH_ORDER(BODY)                                                                       \
    switch (k) {                                                                                   \
    case 1: BODY(1); break;                                                                        \
    case 2: BODY(2); break;                                                                        \
    case 3: BODY(3); break;                                                                        \
    case 4: BODY(4); break;                                                                        \
    default: BODY(5); break;                                                                       \
    }

/* The predictor of states i, i+1.. from their differences r[0..K]: p =
 * sum_{j<=K} D_j, psi = sum_{j<=K} g_j D_j / g_k (the Newton iteration
 * starts from d = 0). K is a constant where FOR_EACH_ORDER expands the
 * callers, so the loops unroll and r stays in registers. */
static inline void predict_lanes(bdf_work *w, size_t i, const vec2 *r, int K, vec2 ginv)
{
    vec2 pred = r[0], psi = vec2_splat(0.0);
#pragma GCC unroll 8
    for (int j = 1; j <= K; j++) {
        pred += r[j];
        psi += GAMMA[j] * r[j];
    }
    vec2_store(w->ypred + i, pred);
    vec2_store(w->psi + i, psi * ginv);
}

/* Rewrite D_0..D_k for the step h*r (see the header), and make the
 * predictor for the new h in the same pass (the next Newton iteration needs
 * it; a second rescale before that just makes it again). */
static void rescale(bdf_work *w, double r)
{
    int k = w->k;
    size_t np = w->np;
    double A[MAXORD + 1][MAXORD + 1], M[MAXORD + 1][MAXORD + 1];
    vec2 ginv = vec2_splat(1.0 / GAMMA[k]);
    double *Dj[MAXORD + 1];
    for (int j = 0; j <= k; j++)
        Dj[j] = diff(w, j);
    for (int l = 0; l <= k; l++) {
        double prod = 1.0;
        A[l][0] = 1.0;
        for (int j = 1; j <= k; j++) {
            prod *= ((j - 1) - l * r) / j;
            A[l][j] = prod;
        }
    }
    for (int i = 0; i <= k; i++)
        for (int j = 0; j <= k; j++) {
            double sum = 0.0, binom = 1.0;
            for (int l = 0; l <= i; l++) {
                sum += ((l & 1) ? -binom : binom) * A[l][j];
                binom = binom * (i - l) / (l + 1);
            }
            M[i][j] = sum;
        }
    /* M is upper triangular (the i-th difference of a polynomial of degree
     * j < i vanishes; the computed entries there are rounding noise), so D'_i
     * needs D_i..D_k only; D'_0 = D_0. The differences are read into
     * registers and written once. */
#define RESCALE(K)                                                                                 \
    for (size_t q = 0; q < np; q += VEC2_WIDTH) {                                                  \
        vec2 x[MAXORD + 1];                                                                        \
        _Pragma("GCC unroll 8") for (int j = 0; j <= (K); j++) x[j] = vec2_load(Dj[j] + q);        \
        _Pragma("GCC unroll 8") for (int i = 1; i <= (K); i++) {                                   \
            vec2 sum = vec2_splat(0.0);                                                            \
            _Pragma("GCC unroll 8") for (int j = i; j <= (K); j++) sum += M[i][j] * x[j];          \
            x[i] = sum;                                                                            \
        }                                                                                          \
        _Pragma("GCC unroll 8") for (int j = 1; j <= (K); j++) vec2_store(Dj[j] + q, x[j]);        \
        predict_lanes(w, q, x, (K), ginv);                                                         \
    }
    FOR_EACH_ORDER(RESCALE)
#undef RESCALE
    w->h *= r;
    w->n_equal = 0;
    w->pred_valid = 1;
}

/* A change of h that the error control did not ask for (landing on tout, and
 * back): the differences are rewritten as always, but the count of equal
 * steps goes on (as CVODE's does for its stop time): otherwise, with a few
 * steps per output interval, the step could never grow again. Only the
 * estimate for order k+1 needs two steps at one spacing (D_{k+2} = d - D_{k+1},
 * and D_{k+1} is not rescaled). */
static void rescale_forced(bdf_work *w, double r)
{
    int n_equal = w->n_equal;
    rescale(w, r);
    w->n_equal = n_equal;
    w->hi_wait = 1;
}

/* y(t0 + tau) = y(t0 + tn + s*h) from the differences */
static void interpolate(const bdf_work *w, double tau, double *y)
{
    double s = (tau - w->tn) / w->h, coef[MAXORD + 1];
    coef[0] = 1.0;
    for (int j = 1; j <= w->k; j++)
        coef[j] = coef[j - 1] * (s + (j - 1)) / j;
    for (int q = 0; q < w->n; q++) {
        double sum = 0.0;
        for (int j = 0; j <= w->k; j++)
            sum += coef[j] * w->D[(size_t)j * w->np + (size_t)q];
        y[q] = sum;
    }
}

/* the state at tn: D_0 */
static void current_state(const bdf_work *w, double *y)
{
    memcpy(y, w->D, (size_t)w->n * sizeof *y);
}

/* weighted RMS norm of D_j (+ add, when not NULL) */
static double norm_diff(const bdf_work *w, int j, const double *add)
{
    const double *Dj = diff(w, j);
    double sum = 0.0;
    for (int q = 0; q < w->n; q++) {
        double e = (Dj[q] + (add ? add[q] : 0.0)) * w->ewt[q];
        sum += e * e;
    }
    return w->n > 0 ? sqrt(sum / w->n) : 0.0;
}

/* The first step (order 1) from (t0, D_0), f0 in w->f, toward tau_out (time
 * since t0): Euler-sized from a second-derivative estimate (Hairer, Norsett &
 * Wanner I, II.4), at most a tenth of the way to tout, and at least 100 ulps
 * of the time since t0 (not of t: see t0 in bdf_work). Where x and f are too
 * small for an estimate, a millionth of the way. */
static double initial_step(mdlc_solver *s, bdf_work *w, double tau_out)
{
    int n = w->n;
    double *f0 = w->f, *f1 = w->tmp, *y1 = w->del;
    double hub = 0.1 * tau_out, hlb = fmin(100.0 * DBL_EPSILON * tau_out, hub);
    double d0 = mdlc_wrms(n, w->D, w->ewt), d1 = mdlc_wrms(n, f0, w->ewt);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 * tau_out : 0.01 * d0 / d1;
    if (!(h0 > 0) || !isfinite(h0)) /* weights that overflowed (a tiny tolerance) */
        h0 = 1e-6 * tau_out;
    h0 = fmin(hub, fmax(hlb, h0));
    for (int i = 0; i < n; i++)
        y1[i] = w->D[i] + h0 * f0[i];
    if (mdlc_solver_eval(s, w->t0 + h0, y1, f1) != MDLC_OK)
        return fmax(hlb, h0 * 1e-3);
    for (int i = 0; i < n; i++)
        f1[i] -= f0[i];
    double d2 = mdlc_wrms(n, f1, w->ewt) / h0;
    double h1 = d2 <= 1e-15 ? h0 * 1e-3 : sqrt(0.5 / d2);
    double h = fmin(hub, fmax(hlb, fmin(100.0 * h0, h1)));
    /* a tiny tolerance makes the weights huge and d2 overflow: start at the
     * smallest step, which then fails with a readable message, not NaN */
    return h > 0 && isfinite(h) ? h : mdlc_solver_hmin(s->t);
}

static void start_differences(bdf_work *w);

static void bdf_free(mdlc_solver *s)
{
    bdf_work *w = s->work;
    if (!w)
        return;
    mdlc_jac_free(&w->jac);
    free(w->mem);
    free(w);
}

static int bdf_init(mdlc_solver *s)
{
    int n = s->model->n_states;
    size_t np = vec2_padded((size_t)n);
    bdf_work *w = calloc(1, sizeof *w);
    /* + 8: room to align the arrays to 64-byte lines (np is even: all stay aligned) */
    double *mem = calloc((ND + 8) * np + 8, sizeof(double));
    s->work = w;
    if (!w || !mem) {
        free(mem);
        mdlc_report(MDLC_ERROR, "bdf: out of memory");
        return MDLC_ERROR;
    }
    w->mem = mem;
    w->n = n;
    w->np = np;
    w->D = mem + (8 - ((uintptr_t)mem / sizeof(double)) % 8) % 8;
    double *p = w->D + ND * np;
    w->ypred = p;
    w->psi = p + np;
    w->d = p + 2 * np;
    w->del = p + 3 * np;
    w->f = p + 4 * np;
    w->ewt = p + 5 * np;
    w->scale = p + 6 * np;
    w->tmp = p + 7 * np;
    if (!(s->tol > 0)) {
        mdlc_report(MDLC_ERROR, "bdf: the tolerance must be positive (got %g)", s->tol);
        return MDLC_ERROR;
    }
    if (n == 0)
        return MDLC_OK;
    if (mdlc_jac_init(&w->jac, s) != MDLC_OK)
        return MDLC_ERROR;
    for (size_t i = 0; i < np; i++) {
        double nom = s->model->state_nominal && i < (size_t)n ? fabs(s->model->state_nominal[i])
                                                              : 1.0;
        w->scale[i] = nom > 0 && isfinite(nom) ? nom : 1.0;
    }
    if (mdlc_solver_eval(s, s->t, s->x, w->f) != MDLC_OK)
        return mdlc_solver_fail(s->t, "model evaluation failed");
    w->tol = fmax(s->tol * LOCAL_TOL_FRACTION, fmin(s->tol, LOCAL_TOL_FLOOR));
    set_weights(w, s->x, w->tol);
    w->t0 = s->t;
    w->tn = 0.0;
    w->k = 1;
    w->crate = 1.0;
    w->nls_tol = NLS_COEF;
    for (int i = 0; i < n; i++)
        w->D[i] = s->x[i];
    w->h = s->h > 0 ? s->h : 0.0; /* 0: chosen by the first advance, which knows tout */
    if (w->h > 0)
        start_differences(w);
    return MDLC_OK;
}

/* D_1 = h f(t0, x0) for the first step (order 1); w->f holds f there */
static void start_differences(bdf_work *w)
{
    for (int i = 0; i < w->n; i++)
        w->D[w->np + (size_t)i] = w->h * w->f[i];
}

/* predictor p = sum_{j<=k} D_j, psi = sum_{j<=k} g_j D_j / g_k */
static void predict(bdf_work *w)
{
    int k = w->k;
    vec2 ginv = vec2_splat(1.0 / GAMMA[k]);
#define PREDICT(K)                                                                                 \
    for (size_t i = 0; i < w->np; i += VEC2_WIDTH) {                                               \
        vec2 x[MAXORD + 1];                                                                        \
        _Pragma("GCC unroll 8") for (int j = 0; j <= (K); j++) x[j] = vec2_load(diff(w, j) + i);   \
        predict_lanes(w, i, x, (K), ginv);                                                         \
    }
    FOR_EACH_ORDER(PREDICT)
#undef PREDICT
}

/* The accepted step's differences: D_{k+2} = d - D_{k+1}, D_{k+1} = d, then
 * D_j += D_{j+1} downwards. The same pass (D is the largest array, and a big
 * model's evaluation evicts it from the cache between steps) returns the
 * squared weighted sums of the new D_k and D_{k+2} (the order selection's
 * error estimates, in the step's weights), sets the weights for the new y_n,
 * makes the predictor of the next step for the same h and k (predict's
 * work; rescale makes it anew), and stores the new y_n = D_0 in y unless
 * it is NULL (one_step returns it after every step). */
static void accept_differences(bdf_work *w, double tol, double *y, double *sum_k, double *sum_k2)
{
    int k = w->k;
    size_t np = w->np;
    double sk = 0.0, sk2 = 0.0;
    vec2 ginv = vec2_splat(1.0 / GAMMA[k]), vtol = vec2_splat(tol), one = vec2_splat(1.0);
    double *Dj[ND];
    for (int j = 0; j <= k + 2; j++)
        Dj[j] = diff(w, j);
    /* the differences are read into registers and written once: updating them
     * in memory (D_j += D_{j+1} downwards, then the predictor's loads of the
     * new D_j) stalls on store-to-load forwarding */
#define ACCEPT(K)                                                                                  \
    for (size_t i = 0; i < np; i += VEC2_WIDTH) {                                                  \
        vec2 x[ND], di = vec2_load(w->d + i), ew = vec2_load(w->ewt + i);                          \
        _Pragma("GCC unroll 8") for (int j = 0; j <= (K) + 1; j++) x[j] = vec2_load(Dj[j] + i);    \
        vec2 top = di - x[(K) + 1];                                                                \
        x[(K) + 2] = top;                                                                          \
        x[(K) + 1] = di;                                                                           \
        _Pragma("GCC unroll 8") for (int j = (K); j >= 0; j--) x[j] += x[j + 1];                   \
        _Pragma("GCC unroll 8") for (int j = 0; j <= (K) + 2; j++) vec2_store(Dj[j] + i, x[j]);    \
        vec2 ek = x[K] * ew, ek2 = top * ew;                                                       \
        ek *= ek;                                                                                  \
        ek2 *= ek2;                                                                                \
        _Pragma("GCC unroll 2") for (int l = 0; l < VEC2_WIDTH; l++) {                             \
            sk += vec2_lane(ek, l); /* in state order, as a scalar loop adds */                    \
            sk2 += vec2_lane(ek2, l);                                                              \
        }                                                                                          \
        vec2_store(w->ewt + i, one / (vtol * (vec2_abs(x[0]) + vec2_load(w->scale + i))));         \
        predict_lanes(w, i, x, (K), ginv);                                                         \
    }
    FOR_EACH_ORDER(ACCEPT)
#undef ACCEPT
    if (y)
        memcpy(y, Dj[0], (size_t)w->n * sizeof *y);
    *sum_k = sk;
    *sum_k2 = sk2;
    w->pred_valid = 1;
}

/* The Newton iteration for the step tn -> tn + h; fills w->d. MDLC_OK
 * converged, MDLC_DISCARD no convergence (or the model discarded),
 * MDLC_ERROR the model failed. */
static int newton(mdlc_solver *s, bdf_work *w)
{
    int n = w->n, k = w->k;
    double t1 = w->t0 + (w->tn + w->h), c = w->h / GAMMA[k];
    if (!w->pred_valid) /* (only the first step: accept_differences and rescale make it) */
        predict(w);
    w->dnorm = -1.0;
    int have_f = 0, st;
    if (!w->jac_valid || w->jac_age >= JAC_MAX_AGE) {
        st = mdlc_solver_eval(s, t1, w->ypred, w->f);
        if (st != MDLC_OK)
            return st;
        have_f = 1;
        st = mdlc_jac_eval(&w->jac, s, t1, w->ypred, w->f, w->scale);
        if (st != MDLC_OK)
            return st;
        w->jac_valid = w->jac_fresh = 1;
        w->jac_age = 0;
        w->c_lu = 0.0;
        if (w->jac.source >= JAC_FD_COLORED) /* FD sweeps overwrite f's model state */
            have_f = 0;
    }
    if (w->c_lu == 0.0 || fabs(c / w->c_lu - 1.0) > DGMAX || w->lu_age >= LU_MAX_AGE) {
        s->n_lu++;
        w->lu_age = 0;
        /* crate is kept: new factors for the same J (or a fresher one) iterate at
         * least as well; only a failed iteration resets it (below) */
        if (mdlc_linsys_factor(&w->jac.ls, c) != 0) {
            w->c_lu = 0.0;
            mdlc_report(MDLC_DISCARD, "bdf: the iteration matrix is singular at t=%.15g", t1);
            return MDLC_DISCARD;
        }
        w->c_lu = c;
    }
    double g = c / w->c_lu, scale = c == w->c_lu ? 1.0 : 2.0 / (1.0 + g);
    size_t np = w->np;
    vec2 vc = vec2_splat(c);
    /* factors for c_lu != c contract the error of a linear problem by at most
     * |g-1|/(g+1), g = c/c_lu, in every mode (the scale makes the non-stiff and
     * the stiff limit equal): a floor for the carried rate */
    double rate_floor = fabs(g - 1.0) / (g + 1.0);
    double dn_prev = 0.0;
    for (int m = 0; m < MAX_NEWTON; m++) {
        if (!(m == 0 && have_f)) {
            const double *y = w->ypred; /* + d, which is 0 in the first iteration */
            if (m > 0) {
                for (size_t i = 0; i < np; i += VEC2_WIDTH)
                    vec2_store(w->tmp + i, vec2_load(w->ypred + i) + vec2_load(w->d + i));
                y = w->tmp;
            }
            st = mdlc_solver_eval(s, t1, y, w->f);
            if (st != MDLC_OK)
                return st;
        }
        /* d = 0 in the first iteration: not stored by the predictor, not read here */
        if (m == 0)
            for (size_t i = 0; i < np; i += VEC2_WIDTH)
                vec2_store(w->del + i, vc * vec2_load(w->f + i) - vec2_load(w->psi + i));
        else
            for (size_t i = 0; i < np; i += VEC2_WIDTH)
                vec2_store(w->del + i, vc * vec2_load(w->f + i) - vec2_load(w->psi + i) -
                                           vec2_load(w->d + i));
        mdlc_linsys_solve(&w->jac.ls, w->del);
        s->n_newton++;
        /* d += the correction, and the weighted RMS norm of the correction in the same pass
         * (from d = 0 in the first iteration: 0 + di, the same zero) */
        double sum = 0.0;
        vec2 vscale = vec2_splat(scale), zero = vec2_splat(0.0);
        for (size_t i = 0; i < np; i += VEC2_WIDTH) {
            vec2 di = vec2_load(w->del + i) * vscale, e = di * vec2_load(w->ewt + i);
            vec2_store(w->d + i, (m == 0 ? zero : vec2_load(w->d + i)) + di);
            e *= e;
            for (int l = 0; l < VEC2_WIDTH; l++)
                sum += vec2_lane(e, l);
        }
        double dn = sqrt(sum / n);
        if (!isfinite(dn)) {
            w->crate = 1.0;
            mdlc_report(MDLC_DISCARD, "bdf: the Newton iteration produced a non-finite value at "
                                      "t=%.15g", t1);
            return MDLC_DISCARD;
        }
        if (m > 0)
            w->crate = fmax(0.3 * w->crate, dn / dn_prev);
        if (dn * fmin(1.0, fmax(w->crate, rate_floor)) <= w->nls_tol || dn == 0.0) {
            if (m == 0)
                w->dnorm = dn; /* the norm of d */
            return MDLC_OK;
        }
        if (m > 0 && dn > 2.0 * dn_prev)
            break;
        dn_prev = dn;
    }
    w->crate = 1.0; /* no rate to trust for the retry */
    mdlc_report(MDLC_DISCARD, "bdf: the Newton iteration did not converge at t=%.15g (h=%g)", t1,
                w->h);
    return MDLC_DISCARD;
}

/* Order and step for the next step after an accepted one (see the header);
 * sum_k, sum_k2: the squared weighted sums of D_k and D_{k+2}. */
static void select_step(bdf_work *w, double err, double sum_k, double sum_k2)
{
    int k = w->k;
    if (w->n_equal < k + 1)
        return;
    double fac_k = pow(BIAS_K * err + 1e-300, -1.0 / (k + 1));
    double fac_lo = 0.0, fac_hi = 0.0;
    if (k > 1) {
        double e = BIAS_LO * sqrt(sum_k / w->n) / k;
        fac_lo = pow(e + 1e-300, -1.0 / k);
    }
    if (k < MAXORD && w->no_raise == 0 && w->hi_wait == 0) {
        double e = BIAS_HI * sqrt(sum_k2 / w->n) / (k + 2);
        fac_hi = pow(e + 1e-300, -1.0 / (k + 2));
    }
    int new_k = k;
    double r = fac_k;
    if (fac_lo > r) {
        r = fac_lo;
        new_k = k - 1;
    }
    if (fac_hi > r) {
        r = fac_hi;
        new_k = k + 1;
    }
    if (new_k == k && r >= 0.8 && r < 1.5)
        return; /* not worth an LU */
    r = fmin(10.0, fmax(r, 0.2));
    w->raised = new_k > k;
    w->k = new_k;
    rescale(w, r);
}

static int bdf_advance(mdlc_solver *s, double tout)
{
    bdf_work *w = s->work;
    int n = w->n, fails = 0, conv_fails = 0;
    long steps = 0;
    double t_out = tout;
    tout -= w->t0; /* from here on: in the time since t0, as w->tn */
    if (w->h == 0.0 && w->tn < tout) { /* the first step (w->f is f(t0, x0) from init) */
        w->h = initial_step(s, w, tout);
        start_differences(w);
        w->pred_valid = 0;
    }
    while (w->tn < tout) {
        double hmin = mdlc_solver_hmin(w->tn);
        int landing = 0, exact = s->exact_tout || s->one_step;
        if (exact && w->tn + w->h >= tout - 1e-12 * fabs(tout)) {
            double r = (tout - w->tn) / w->h;
            if (w->h_wanted == 0.0)
                w->h_wanted = w->h;
            if (fabs(r - 1.0) > 1e-9)
                rescale_forced(w, r);
            else /* already there up to rounding: keep the differences as they are */
                w->h = tout - w->tn;
            landing = 1;
        } else if (exact && w->tn + 2.0 * w->h > tout) {
            /* two equal steps to tout instead of this one and a sliver after it */
            w->h_wanted = w->h;
            rescale_forced(w, 0.5 * (tout - w->tn) / w->h);
        }
        if (++steps > s->max_steps) {
            current_state(w, s->x);
            s->t = w->t0 + w->tn;
            return mdlc_solver_fail(w->t0 + w->tn, "bdf: more than %ld steps in one output interval",
                                    s->max_steps);
        }
        w->jac_fresh = 0;
        int st, refactored = 0, rejac = 0;
        for (;;) {
            st = newton(s, w);
            if (st != MDLC_DISCARD || w->jac_fresh)
                break;
            /* before cutting the step: factors for the current c, then a fresh J */
            if (!refactored && w->c_lu != 0.0 && w->c_lu != w->h / GAMMA[w->k]) {
                refactored = 1;
                w->c_lu = 0.0;
            } else if (!rejac) {
                rejac = 1;
                w->jac_valid = 0;
            } else {
                break;
            }
            s->n_newton_fails++;
        }
        if (st == MDLC_ERROR) {
            current_state(w, s->x);
            s->t = w->t0 + w->tn;
            return mdlc_solver_fail(w->t0 + w->tn, "model evaluation failed in the step starting");
        }
        if (st == MDLC_DISCARD) {
            s->n_newton_fails++;
            if (++conv_fails > 20 || !(w->h * 0.25 >= hmin)) { /* also NaN */
                current_state(w, s->x);
                s->t = w->t0 + w->tn;
                return mdlc_solver_fail(w->t0 + w->tn, "bdf: step size too small (h=%g) after repeated "
                                        "Newton failures", w->h * 0.25);
            }
            w->h_wanted = 0.0; /* the error control wants a smaller step */
            rescale(w, 0.25);
            continue;
        }
        conv_fails = 0;
        double err = (w->dnorm >= 0.0 ? w->dnorm : mdlc_wrms(n, w->d, w->ewt)) / (w->k + 1);
        if (!(err <= 1.0)) {
            s->n_rejected++;
            fails++;
            double r = isfinite(err) ? 0.9 * pow(err, -1.0 / (w->k + 1)) : 0.1;
            if (fails >= 3 && w->k > 1) {
                /* drop the order; the step from the error of order k-1 here */
                int k = w->k;
                double e = norm_diff(w, k, w->d) / k;
                r = isfinite(e) ? (e > 0 ? 0.9 * pow(e, -1.0 / k) : 0.9) : 0.1;
                w->k--;
            }
            r = fmin(0.9, fmax(0.1, r));
            if (fails >= 2)
                r = fmin(r, 0.25);
            if (w->raised) /* raising the order did not pay: not again for a while */
                w->no_raise = 2 * (w->k + 2);
            w->raised = 0;
            if (!(w->h * r >= hmin)) { /* also NaN */
                current_state(w, s->x);
                s->t = w->t0 + w->tn;
                return mdlc_solver_fail(w->t0 + w->tn, "bdf: step size too small (h=%g)", w->h * r);
            }
            w->h_wanted = 0.0;
            rescale(w, r);
            continue;
        }
        /* accept: update the differences */
        double sum_k, sum_k2;
        accept_differences(w, w->tol, s->one_step ? s->x : NULL, &sum_k, &sum_k2);
        w->tn = landing ? tout : w->tn + w->h;
        w->n_equal++;
        w->jac_age++;
        w->lu_age++;
        s->n_steps++;
        w->raised = 0;
        if (w->no_raise > 0)
            w->no_raise--;
        double h_used = w->h;
        if (fails == 0)
            select_step(w, err, sum_k, sum_k2);
        if (w->hi_wait > 0)
            w->hi_wait--;
        if (landing && w->h_wanted > 0.0) {
            /* on tout: back to the step the error control had chosen (as if the
             * output time had not been there), unless it has just chosen anew */
            if (fails == 0 && w->h == h_used && w->h_wanted > w->h)
                rescale_forced(w, fmin(w->h_wanted / w->h, 10.0));
            w->h_wanted = 0.0;
        }
        fails = 0;
        if (s->one_step) { /* return after each accepted step, never past tout (x is set) */
            s->t = landing ? t_out : w->t0 + w->tn;
            s->h = w->h;
            return MDLC_OK;
        }
    }
    if (w->tn == tout)
        current_state(w, s->x);
    else
        interpolate(w, tout, s->x);
    s->t = t_out;
    s->h = w->h;
    return MDLC_OK;
}

/* subnormal numbers flushed to zero while bdf runs (solver.c) */
static int bdf_advance_flushed(mdlc_solver *s, double tout)
{
    return mdlc_solver_advance_flushed(bdf_advance, s, tout);
}

const mdlc_solver_ops mdlc_bdf_ops = {"bdf", 0, bdf_init, bdf_advance_flushed, bdf_free};
