/* test_newton.c - dense LU and the damped Newton solver on known systems. */
#include <string.h>

#include "check.h"
#include "mdlc_newton.h"
#include "mdlc_report.h"

typedef struct {
    int kind, n_res, n_jac;
    double A[9], b[3];
} problem;

/* kind 0: linear A z = b (n=3); 1: z - cos(z) = 0; 2: circle x^2+y^2=4 and
 * x*y = 1; 3: z^2 + 1 = 0 (no real root); 4: singular 2x2; 5: residual error;
 * 6: atan(z) = 0 (plain Newton diverges from |z| > 1.39); 7: a root at z = 0
 * whose residual has a rounding floor of 2.4e-14 (large terms that cancel: the
 * residual never gets smaller, and J*z there is no measure of its terms) */
static int residual(void *ctx, const double *z, double *r)
{
    problem *pb = ctx;
    pb->n_res++;
    switch (pb->kind) {
    case 0:
        for (int i = 0; i < 3; i++)
            r[i] = pb->A[3 * i] * z[0] + pb->A[3 * i + 1] * z[1] + pb->A[3 * i + 2] * z[2] - pb->b[i];
        return MDLC_OK;
    case 1: r[0] = z[0] - cos(z[0]); return MDLC_OK;
    case 2:
        r[0] = z[0] * z[0] + z[1] * z[1] - 4.0;
        r[1] = z[0] * z[1] - 1.0;
        return MDLC_OK;
    case 3: r[0] = z[0] * z[0] + 1.0; return MDLC_OK;
    case 4:
        r[0] = z[0] + z[1] - 1.0;
        r[1] = 2.0 * z[0] + 2.0 * z[1] - 3.0;
        return MDLC_OK;
    case 6: r[0] = atan(z[0]); return MDLC_OK;
    case 7: r[0] = 0.3 * z[0] + (z[0] >= 0 ? 2.4e-14 : -2.4e-14); return MDLC_OK;
    default: return MDLC_ERROR;
    }
}

static int jacobian(void *ctx, const double *z, double *J)
{
    problem *pb = ctx;
    pb->n_jac++;
    switch (pb->kind) {
    case 0: memcpy(J, pb->A, sizeof pb->A); return MDLC_OK;
    case 1: J[0] = 1.0 + sin(z[0]); return MDLC_OK;
    case 2: J[0] = 2 * z[0]; J[1] = 2 * z[1]; J[2] = z[1]; J[3] = z[0]; return MDLC_OK;
    case 3: J[0] = 2 * z[0]; return MDLC_OK;
    case 4: J[0] = 1; J[1] = 1; J[2] = 2; J[3] = 2; return MDLC_OK;
    case 6: J[0] = 1.0 / (1.0 + z[0] * z[0]); return MDLC_OK;
    case 7: J[0] = 0.3; return MDLC_OK;
    default: J[0] = 1; return MDLC_OK;
    }
}

static int solve(problem *pb, int n, double *z)
{
    double work[MDLC_NEWTON_WORK(3)];
    int iwork[MDLC_NEWTON_IWORK(3)];
    pb->n_res = pb->n_jac = 0;
    return mdlc_newton_solve(n, z, residual, jacobian, pb, 1e-10, 50, work, iwork);
}

static void test_lu(void)
{
    /* a zero leading pivot forces a row exchange; solution (1, 2, 3) */
    double A[9] = {0, 2, 1, 1, 1, 1, 4, -1, 2}, b[3] = {7, 6, 8};
    int piv[3];
    CHECK(mdlc_lu_factor(3, A, piv) == 0);
    mdlc_lu_solve(3, A, piv, b);
    CHECK_NEAR(b[0], 1.0, 1e-14);
    CHECK_NEAR(b[1], 2.0, 1e-14);
    CHECK_NEAR(b[2], 3.0, 1e-14);

    double S[4] = {1, 2, 2, 4};
    CHECK(mdlc_lu_factor(2, S, piv) == -1);
    double Z[9] = {1, 2, 3, 0, 0, 0, 4, 5, 6};
    CHECK(mdlc_lu_factor(3, Z, piv) == -1);
    double one[1] = {5}, r[1] = {10};
    CHECK(mdlc_lu_factor(1, one, piv) == 0);
    mdlc_lu_solve(1, one, piv, r);
    CHECK_NEAR(r[0], 2.0, 0);
}

static void test_newton(void)
{
    problem pb = {0, 0, 0, {0, 2, 1, 1, 1, 1, 4, -1, 2}, {7, 6, 8}};
    double z[3] = {100, -50, 3};
    CHECK(solve(&pb, 3, z) == MDLC_OK);
    CHECK(pb.n_jac == 1); /* a linear block converges in one iteration */
    CHECK_NEAR(z[0], 1.0, 1e-12);
    CHECK_NEAR(z[1], 2.0, 1e-12);
    CHECK_NEAR(z[2], 3.0, 1e-12);
    CHECK(solve(&pb, 3, z) == MDLC_OK); /* from the solution: at most one more */
    CHECK(pb.n_jac <= 1);

    pb.kind = 1;
    z[0] = 0.0;
    CHECK(solve(&pb, 1, z) == MDLC_OK);
    CHECK_NEAR(z[0], 0.73908513321516064, 1e-12);

    pb.kind = 2;
    z[0] = 2.0;
    z[1] = 0.3;
    CHECK(solve(&pb, 2, z) == MDLC_OK); /* root x = sqrt(2+sqrt(3)) */
    CHECK_NEAR(z[0], sqrt(2.0 + sqrt(3.0)), 1e-10);
    CHECK_NEAR(z[0] * z[1], 1.0, 1e-10);
    z[0] = 50.0; /* far away: the line search keeps it converging */
    z[1] = 0.01;
    CHECK(solve(&pb, 2, z) == MDLC_OK);
    CHECK_NEAR(z[0] * z[0] + z[1] * z[1], 4.0, 1e-9);

    pb.kind = 6; /* needs the line search */
    z[0] = 10.0;
    CHECK(solve(&pb, 1, z) == MDLC_OK);
    CHECK_NEAR(z[0], 0.0, 1e-12);

    pb.kind = 7; /* accepted at the noise floor, not reported as a failure */
    z[0] = 0.0;
    CHECK(solve(&pb, 1, z) == MDLC_OK);
    CHECK_NEAR(z[0], 0.0, 1e-12);

    pb.kind = 3;
    z[0] = 1.0;
    CHECK(solve(&pb, 1, z) == MDLC_DISCARD);
    CHECK(mdlc_last_status() == MDLC_DISCARD);

    pb.kind = 4;
    z[0] = z[1] = 0.0;
    CHECK(solve(&pb, 2, z) == MDLC_DISCARD);
    CHECK(strstr(mdlc_last_message(), "singular") != NULL);

    pb.kind = 5;
    CHECK(solve(&pb, 1, z) == MDLC_DISCARD);
    CHECK(strstr(mdlc_last_message(), "residual") != NULL);
}

int main(void)
{
    test_lu();
    test_newton();
    return CHECK_DONE("test_newton");
}
