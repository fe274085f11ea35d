/*
 * implicit.c - state Jacobians for the implicit integrators (see implicit.h).
 *
 * Column coloring for finite differences (Curtis, Powell & Reid 1974): two
 * columns may share a perturbation when no row has a nonzero in both; a
 * greedy pass in column order gives each column the lowest color no
 * row-neighbour has. A tridiagonal Jacobian needs 3 evaluations, whatever n.
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "implicit.h"
#include "mdlc_report.h"

double mdlc_wrms(int n, const double *y, const double *w)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) {
        double e = y[i] * w[i];
        s += e * e;
    }
    return n > 0 ? sqrt(s / n) : 0.0;
}

static int has_pattern(const mdlc_model *m)
{
    return m->jac_nnz > 0 && m->jac_colptr && m->jac_rowind;
}

/* Greedy distance-2 coloring of the columns of the CSC pattern. */
static int color_columns(int n, const int *colptr, const int *rowind, int *color, int *n_colors)
{
    int nnz = colptr[n];
    int *rowptr = calloc((size_t)n + 1, sizeof(int)), *cols = malloc(((size_t)nnz + 1) * sizeof(int));
    int *fill = calloc((size_t)n + 1, sizeof(int)), *forbidden = malloc(((size_t)n + 1) * sizeof(int));
    if (!rowptr || !cols || !fill || !forbidden) {
        free(rowptr);
        free(cols);
        free(fill);
        free(forbidden);
        return -1;
    }
    for (int q = 0; q < nnz; q++)
        rowptr[rowind[q] + 1]++;
    for (int i = 0; i < n; i++)
        rowptr[i + 1] += rowptr[i];
    for (int j = 0; j < n; j++)
        for (int q = colptr[j]; q < colptr[j + 1]; q++) {
            int i = rowind[q];
            cols[rowptr[i] + fill[i]++] = j;
        }
    for (int j = 0; j < n; j++) {
        color[j] = -1;
        forbidden[j] = -1;
    }
    int used = 0;
    for (int j = 0; j < n; j++) {
        for (int q = colptr[j]; q < colptr[j + 1]; q++) {
            int i = rowind[q];
            for (int r = rowptr[i]; r < rowptr[i + 1]; r++)
                if (color[cols[r]] >= 0)
                    forbidden[color[cols[r]]] = j;
        }
        int c = 0;
        while (forbidden[c] == j)
            c++;
        color[j] = c;
        if (c + 1 > used)
            used = c + 1;
    }
    *n_colors = used;
    free(rowptr);
    free(cols);
    free(fill);
    free(forbidden);
    return 0;
}

int mdlc_jac_init(mdlc_jac *J, mdlc_solver *s)
{
    const mdlc_model *m = s->model;
    int n = m->n_states, pat = has_pattern(m);
    memset(J, 0, sizeof *J);
    if (mdlc_linsys_init(&J->ls, n, pat ? m->jac_nnz : 0, pat ? m->jac_colptr : NULL,
                         pat ? m->jac_rowind : NULL) != 0)
        goto oom;
    if (pat && m->jacobian_sparse)
        J->source = JAC_SPARSE;
    else if (m->jacobian)
        J->source = JAC_DENSE;
    else if (pat)
        J->source = JAC_FD_COLORED;
    else
        J->source = JAC_FD_DENSE;
    if (J->source == JAC_DENSE && pat) {
        J->dense = malloc(((size_t)n * n + 1) * sizeof(double));
        if (!J->dense)
            goto oom;
    }
    if (J->source >= JAC_FD_COLORED) {
        J->xp = malloc(((size_t)n + 1) * sizeof(double));
        J->fp = malloc(((size_t)n + 1) * sizeof(double));
        J->inc = malloc(((size_t)n + 1) * sizeof(double));
        if (!J->xp || !J->fp || !J->inc)
            goto oom;
    }
    if (J->source == JAC_FD_COLORED) {
        J->color = malloc(((size_t)n + 1) * sizeof(int));
        if (!J->color || color_columns(n, m->jac_colptr, m->jac_rowind, J->color, &J->n_colors))
            goto oom;
    }
    return MDLC_OK;
oom:
    mdlc_report(MDLC_ERROR, "out of memory for the Jacobian of %d states", n);
    return MDLC_ERROR;
}

void mdlc_jac_free(mdlc_jac *J)
{
    mdlc_linsys_free(&J->ls);
    free(J->color);
    free(J->dense);
    free(J->xp);
    free(J->fp);
    free(J->inc);
    memset(J, 0, sizeof *J);
}

const char *mdlc_jac_source_name(const mdlc_jac *J)
{
    static const char *const names[] = {"analytic, sparse", "analytic, dense",
                                        "finite differences, colored", "finite differences"};
    return names[J->source];
}

static int model_status(int st)
{
    if (st == MDLC_DISCARD)
        return MDLC_DISCARD;
    return st == MDLC_OK || st == MDLC_WARNING ? MDLC_OK : MDLC_ERROR;
}

static int check_finite(const double *a, size_t n, double t)
{
    if (mdlc_all_finite(a, n))
        return MDLC_OK;
    mdlc_report(MDLC_DISCARD, "the state Jacobian is not finite at t=%.15g", t);
    return MDLC_DISCARD;
}

int mdlc_jac_eval(mdlc_jac *J, mdlc_solver *s, double t, const double *x, const double *f,
                  const double *scale)
{
    const mdlc_model *m = s->model;
    int n = m->n_states, st;
    mdlc_linsys *L = &J->ls;
    s->n_jevals++;
    mdlc_report_clear();
    switch (J->source) {
    case JAC_SPARSE:
        st = model_status(m->jacobian_sparse(t, x, s->p, s->v, L->J));
        return st != MDLC_OK ? st : check_finite(L->J, (size_t)L->nnz, t);
    case JAC_DENSE: {
        double *Jd = L->nnz ? J->dense : L->J;
        memset(Jd, 0, (size_t)n * n * sizeof *Jd);
        st = model_status(m->jacobian(t, x, s->p, s->v, Jd));
        if (st != MDLC_OK)
            return st;
        if (L->nnz)
            for (int j = 0; j < n; j++)
                for (int q = L->colptr[j]; q < L->colptr[j + 1]; q++)
                    L->J[q] = Jd[(size_t)L->rowind[q] * n + j];
        return check_finite(L->J, L->nnz ? (size_t)L->nnz : (size_t)n * n, t);
    }
    default:
        break;
    }
    /* finite differences */
    const double sq = sqrt(DBL_EPSILON);
    for (int j = 0; j < n; j++) {
        double h = sq * fmax(fabs(x[j]), scale ? scale[j] : 1.0);
        volatile double xh = x[j] + h; /* an exactly representable increment */
        J->inc[j] = xh - x[j];
    }
    memcpy(J->xp, x, (size_t)n * sizeof *x);
    int groups = J->source == JAC_FD_COLORED ? J->n_colors : n;
    for (int g = 0; g < groups; g++) {
        for (int j = 0; j < n; j++)
            if (J->source == JAC_FD_COLORED ? J->color[j] == g : j == g)
                J->xp[j] = x[j] + J->inc[j];
        st = mdlc_solver_eval(s, t, J->xp, J->fp);
        if (st != MDLC_OK)
            return st;
        for (int j = 0; j < n; j++) {
            if (J->source == JAC_FD_COLORED ? J->color[j] != g : j != g)
                continue;
            J->xp[j] = x[j];
            double inv = 1.0 / J->inc[j];
            if (L->nnz)
                for (int q = L->colptr[j]; q < L->colptr[j + 1]; q++)
                    L->J[q] = (J->fp[L->rowind[q]] - f[L->rowind[q]]) * inv;
            else
                for (int i = 0; i < n; i++)
                    L->J[(size_t)i * n + j] = (J->fp[i] - f[i]) * inv;
        }
    }
    return MDLC_OK;
}
