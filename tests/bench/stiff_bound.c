/*
 * stiff_bound.c - the least a BDF step can cost on the stiff RC ladder, as a
 * yardstick for bench_stiff.py.
 *
 * The n-section ladder (1 ohm, 1 mF, a 1 V step at the input) integrated by
 * BDF of order 4 at a constant step, with what any BDF code must do per step
 * and nothing else: one Newton iteration (the problem is linear and M = I - cJ
 * exact), the right-hand side written out for this ladder (no model
 * evaluation, no Jacobian), the tridiagonal solve, the correction's norm, and
 * the update of the differences fused with the next predictor, weights and
 * order-selection norm; plus the given number of factorizations of M. Every
 * loop is plain C over arrays in state order, so `-O3 -march=native` may
 * vectorize each with the machine's widest vectors. No output, no error
 * control, no start-up: a lower bound on the time of a general BDF code that
 * takes the same steps.
 *
 * usage: stiff_bound N STEPS FACTORIZATIONS  ->  "seconds <CPU s> v1 <V at the end>"
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#if defined(__x86_64__) && defined(__SSE2__)
#include <xmmintrin.h>
#endif

#define K 4     /* the order */
#define RC 1e-3 /* one section's time constant */

static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* M = I - cJ of the ladder (tridiagonal, diagonally dominant: no pivoting):
 * row i's multiplier lower[i], 1/pivot inv[i], upper/pivot upper[i] */
static void factor(int n, double c, double *lower, double *inv, double *upper)
{
    double off = -c / RC, p = 0.0;
    for (int i = 0; i < n; i++) {
        double diag = 1.0 + (i + 1 < n ? 2.0 : 1.0) * c / RC;
        lower[i] = i > 0 ? off * inv[i - 1] : 0.0;
        p = diag - lower[i] * (i > 0 ? off : 0.0);
        inv[i] = 1.0 / p;
        upper[i] = off * inv[i];
    }
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: stiff_bound N STEPS FACTORIZATIONS\n");
        return 1;
    }
    int n = atoi(argv[1]), steps = atoi(argv[2]), factorizations = atoi(argv[3]);
    if (n < 2 || steps < 1 || factorizations < 1)
        return 1;
    double *D[K + 3], *work = calloc((size_t)(K + 11) * (size_t)n, sizeof(double));
    if (!work)
        return 1;
    for (int j = 0; j < K + 3; j++)
        D[j] = work + (size_t)j * n;
    double *ypred = work + (size_t)(K + 3) * n, *psi = ypred + n, *del = psi + n, *d = del + n;
    double *ewt = d + n, *lower = ewt + n, *inv = lower + n, *upper = inv + n;
    const double gamma[K + 1] = {0.0, 1.0, 1.5, 1.5 + 1.0 / 3, 1.5 + 1.0 / 3 + 0.25};
    const double h = 1e-3, c = h / gamma[K], c_rc = c / RC, tol = 1e-6;
    for (int i = 0; i < n; i++)
        ewt[i] = 1.0 / tol;
    double checksum = 0.0;
#if defined(__x86_64__) && defined(__SSE2__)
    /* the far sections' voltages fall below 1e-308: subnormal numbers flushed to
     * zero, as the simulator's bdf does (each would cost a hundred cycles) */
    _mm_setcsr(_mm_getcsr() | 0x8040);
#endif
    double t0 = cpu_seconds();
    for (int s = 0; s < steps; s++) {
        if (s % ((steps + factorizations - 1) / factorizations) == 0)
            factor(n, c, lower, inv, upper);
        /* the residual of the first Newton iteration (d = 0): c f(ypred) - psi */
        for (int i = 0; i < n; i++) {
            double left = i > 0 ? ypred[i - 1] : 1.0, right = i + 1 < n ? ypred[i + 1] : ypred[i];
            del[i] = c_rc * (left - 2.0 * ypred[i] + right) - psi[i];
        }
        /* M d = del: forward elimination, back substitution (the chains in registers) */
        double z = del[0];
        for (int i = 1; i < n; i++) {
            z = del[i] - lower[i] * z;
            del[i] = z;
        }
        z = del[n - 1] * inv[n - 1];
        del[n - 1] = z;
        for (int i = n - 2; i >= 0; i--) {
            z = del[i] * inv[i] - upper[i] * z;
            del[i] = z;
        }
        /* d and its weighted norm (the error test) */
        double norm = 0.0;
        for (int i = 0; i < n; i++) {
            d[i] = del[i];
            double e = del[i] * ewt[i];
            norm += e * e;
        }
        checksum += sqrt(norm / n);
        /* accept: the new differences, the next predictor, weights and the norm of D_{k+2} */
        double top_norm = 0.0;
        for (int i = 0; i < n; i++) {
            double x[K + 3];
            for (int j = 0; j <= K + 1; j++)
                x[j] = D[j][i];
            x[K + 2] = d[i] - x[K + 1];
            x[K + 1] = d[i];
            for (int j = K; j >= 0; j--)
                x[j] += x[j + 1];
            for (int j = 0; j <= K + 2; j++)
                D[j][i] = x[j];
            double p = x[0], q = 0.0, e = x[K + 2] * ewt[i];
            for (int j = 1; j <= K; j++) {
                p += x[j];
                q += gamma[j] * x[j];
            }
            ypred[i] = p;
            psi[i] = q / gamma[K];
            ewt[i] = 1.0 / (tol * (fabs(x[0]) + 1.0));
            top_norm += e * e;
        }
        checksum += top_norm;
    }
    double seconds = cpu_seconds() - t0;
    /* the solution must be the ladder's: the first capacitor charges towards 1 V */
    if (!(D[0][0] > 0.0 && D[0][0] < 1.0 + 1e-9) || !isfinite(checksum)) {
        fprintf(stderr, "stiff_bound: wrong solution (v1 = %g)\n", D[0][0]);
        return 2;
    }
    printf("seconds %.6g v1 %.9g\n", seconds, D[0][0]);
    free(work);
    return 0;
}
