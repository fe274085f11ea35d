/*
 * newton.c - dense LU factorization and a damped Newton solver.
 *
 * LU: Doolittle elimination with partial pivoting, in place, row-major;
 * pivots[k] is the row swapped with row k at step k.
 *
 * Newton: z <- z + lambda*dz with J dz = -r. lambda starts at 1 and is halved
 * (at most 10 times) until |r|^2 decreases by the Armijo factor
 * (1 - 1e-4*lambda); a full step within tol is taken even without decrease
 * (near the root, rounding hides it). The solve is converged when
 *   - the residual is at rounding level: |r_i| <= 64*eps*max_k sum_j |J_kj z_j|
 *     for all i (tested before and after each step), or
 *   - after a step, the next simplified Newton correction (J^-1 r_new with
 *     the factors at hand, no new Jacobian) is below tol*(|z_i| + 1e-10)
 *     for every i, or
 *   - no step length decreases |r| (it is at its noise level) and the full
 *     step is below tol*(|z_i| + 1) for every i.
 * A linear block therefore converges after one Jacobian and one step.
 * The residual is always last evaluated at the returned z (the model's
 * residual callback usually leaves its variables in place).
 *
 * Work layout (MDLC_NEWTON_WORK(n) doubles): J[n*n], r[n], dz[n], z0[n], rt[n].
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "mdlc_newton.h"
#include "mdlc_status.h"

int mdlc_lu_factor(int n, double *A, int *pivots)
{
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k]))
                p = i;
        pivots[k] = p;
        if (!(fabs(A[p * n + k]) >= 1e-300))
            return -1;
        if (p != k)
            for (int j = 0; j < n; j++) {
                double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        for (int i = k + 1; i < n; i++) {
            double l = A[i * n + k] /= A[k * n + k];
            if (l != 0.0)
                for (int j = k + 1; j < n; j++)
                    A[i * n + j] -= l * A[k * n + j];
        }
    }
    return 0;
}

void mdlc_lu_solve(int n, const double *LU, const int *pivots, double *b)
{
    for (int k = 0; k < n; k++) {
        double t = b[k];
        b[k] = b[pivots[k]];
        b[pivots[k]] = t;
    }
    for (int i = 1; i < n; i++)
        for (int j = 0; j < i; j++)
            b[i] -= LU[i * n + j] * b[j];
    for (int i = n - 1; i >= 0; i--) {
        for (int j = i + 1; j < n; j++)
            b[i] -= LU[i * n + j] * b[j];
        b[i] /= LU[i * n + i];
    }
}

/* |r|^2, or -1 when r is not finite. */
static double sumsq(int n, const double *r)
{
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += r[i] * r[i];
    return isfinite(s) ? s : -1.0;
}

/* max|r| within rounding of terms of size rscale */
static int at_rounding_level(int n, const double *r, double rscale)
{
    for (int i = 0; i < n; i++)
        if (fabs(r[i]) > 64.0 * DBL_EPSILON * rscale)
            return 0;
    return 1;
}

/* |dz_i| <= tol*(|z_i| + abs_floor) for all i */
static int small_step(int n, const double *dz, const double *z, double tol, double abs_floor)
{
    for (int i = 0; i < n; i++)
        if (!(fabs(dz[i]) <= tol * (fabs(z[i]) + abs_floor)))
            return 0;
    return 1;
}

static int fail(int n, const char *why)
{
    mdlc_report(MDLC_DISCARD, "nonlinear solver (block of %d): %s", n, why);
    return MDLC_DISCARD;
}

int mdlc_newton_solve(int n, double *z, mdlc_residual_fn residual, mdlc_jacobian_fn jacobian,
                      void *ctx, double tol, int max_iter, double *work, int *iwork)
{
    double *J = work, *r = J + n * n, *dz = r + n, *z0 = dz + n, *rt = z0 + n;
    if (residual(ctx, z, r) != MDLC_OK)
        return fail(n, "residual evaluation failed");
    double f = sumsq(n, r);
    if (f < 0)
        return fail(n, "residual is not finite at the start value");
    for (int iter = 0; iter < max_iter; iter++) {
        if (f == 0.0)
            return MDLC_OK;
        if (jacobian(ctx, z, J) != MDLC_OK)
            return fail(n, "Jacobian evaluation failed");
        double rscale = 0.0; /* size of the terms making up r, for the rounding test */
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++)
                s += fabs(J[i * n + j] * z[j]);
            rscale = fmax(rscale, s);
        }
        if (at_rounding_level(n, r, rscale))
            return MDLC_OK;
        if (mdlc_lu_factor(n, J, iwork) != 0)
            return fail(n, "singular Jacobian");
        for (int i = 0; i < n; i++)
            dz[i] = -r[i];
        mdlc_lu_solve(n, J, iwork, dz);
        memcpy(z0, z, (size_t)n * sizeof *z);

        double lambda = 1.0, ft = -1.0;
        for (int ls = 0; ls <= 10; ls++, lambda *= 0.5) {
            for (int i = 0; i < n; i++)
                z[i] = z0[i] + lambda * dz[i];
            if (residual(ctx, z, rt) == MDLC_OK && (ft = sumsq(n, rt)) >= 0 &&
                ft <= (1.0 - 1e-4 * lambda) * f)
                break;
            ft = -1.0;
        }
        if (ft < 0) {
            /* no decrease: the residual is at its noise level. Fine when the full
             * step is within tol, absolutely for unknowns near zero (the
             * integrators' absolute tolerance is tol too): a torn block's unknown
             * that passes through zero (an acceleration at rest) has no relative
             * scale, and its residual's terms may be far larger than J*z. */
            for (int i = 0; i < n; i++)
                z[i] = z0[i] + dz[i];
            if (small_step(n, dz, z, tol, 1.0) && residual(ctx, z, r) == MDLC_OK &&
                sumsq(n, r) >= 0)
                return MDLC_OK;
            memcpy(z, z0, (size_t)n * sizeof *z);
            residual(ctx, z, r); /* leave the caller's variables at z */
            return fail(n, "no decrease of the residual along the Newton direction");
        }
        memcpy(r, rt, (size_t)n * sizeof *r);
        f = ft;

        if (at_rounding_level(n, r, rscale))
            return MDLC_OK;
        for (int i = 0; i < n; i++) /* simplified Newton correction */
            rt[i] = -r[i];
        mdlc_lu_solve(n, J, iwork, rt);
        if (small_step(n, rt, z, tol, 1e-10))
            return MDLC_OK;
    }
    return fail(n, "no convergence");
}
