/*
 * linsys.c - iteration matrices M = I - c*J for the implicit integrators:
 * reverse Cuthill-McKee renumbering, band LU with partial pivoting, or the
 * dense LU of newton.c (see mdlc_linsys.h).
 *
 * RCM (Cuthill & McKee 1969, reversed as George 1971): per connected
 * component, a breadth-first search from a pseudo-peripheral node (George &
 * Liu's iteration: restart from a lowest-degree node of the last level while
 * the number of levels grows), visiting the neighbours of each node by
 * increasing degree; the whole order is then reversed.
 *
 * Band LU: Gaussian elimination with row interchanges restricted to the kl
 * rows below the diagonal; interchanges widen the upper band to kl + ku, which
 * the storage reserves. Multipliers stay where they were computed, so the
 * forward solve applies interchange k and elimination k in turn (as LAPACK's
 * dgbtrf/dgbtrs do; this code is written from that description). U's rows
 * are stored divided by their pivots. A tridiagonal M that needs no
 * interchange (diagonally dominant: chains, ladders, 1-D diffusion) is
 * factored from both ends towards the middle instead (a twisted
 * factorization, see tridiagonal_factor: half the latency of the LU's
 * chains). RCM is skipped when a lower bound of the band says the natural
 * order cannot be beaten (band_cost_bound).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mdlc_linsys.h"
#include "mdlc_newton.h"

#define PIVOT_MIN 1e-300

/* ---------------------------------------------------------------- RCM */

typedef struct {
    int *ptr, *adj, *deg;
} graph;

/* The symmetric graph of the pattern without the diagonal, duplicates removed. */
static int build_graph(int n, const int *colptr, const int *rowind, graph *g)
{
    int nnz = colptr[n];
    g->ptr = calloc((size_t)n + 1, sizeof(int));
    g->adj = malloc(((size_t)2 * nnz + 1) * sizeof(int));
    g->deg = calloc((size_t)n + 1, sizeof(int));
    int *fill = calloc((size_t)n + 1, sizeof(int)), *mark = malloc(((size_t)n + 1) * sizeof(int));
    if (!g->ptr || !g->adj || !g->deg || !fill || !mark) {
        free(fill);
        free(mark);
        return -1;
    }
    for (int j = 0; j < n; j++)
        for (int q = colptr[j]; q < colptr[j + 1]; q++) {
            int i = rowind[q];
            if (i != j) {
                g->ptr[i + 1]++;
                g->ptr[j + 1]++;
            }
        }
    for (int i = 0; i < n; i++)
        g->ptr[i + 1] += g->ptr[i];
    for (int j = 0; j < n; j++)
        for (int q = colptr[j]; q < colptr[j + 1]; q++) {
            int i = rowind[q];
            if (i != j) {
                g->adj[g->ptr[i] + fill[i]++] = j;
                g->adj[g->ptr[j] + fill[j]++] = i;
            }
        }
    /* remove duplicates, compacting in place */
    for (int i = 0; i < n; i++)
        mark[i] = -1;
    int out = 0;
    for (int i = 0; i < n; i++) {
        int start = out;
        for (int q = g->ptr[i]; q < g->ptr[i + 1]; q++) {
            int j = g->adj[q];
            if (mark[j] != i) {
                mark[j] = i;
                g->adj[out++] = j;
            }
        }
        g->ptr[i] = start;
        g->deg[i] = out - start;
    }
    g->ptr[n] = out;
    free(fill);
    free(mark);
    return 0;
}

static void free_graph(graph *g)
{
    free(g->ptr);
    free(g->adj);
    free(g->deg);
}

/* Breadth-first search from root over unvisited nodes (visited[] untouched):
 * fills order[0..count) and level[]; returns the number of levels. `seen` is
 * a stamp array, stamped with `stamp`. If by_degree, the neighbours of each
 * node are queued by increasing degree. */
static int bfs(const graph *g, int root, const char *visited, int *seen, int stamp, int *order,
               int *count, int *level, int by_degree)
{
    int head = 0, tail = 0, levels = 0;
    order[tail++] = root;
    seen[root] = stamp;
    level[root] = 0;
    while (head < tail) {
        int u = order[head++], first = tail;
        if (level[u] + 1 > levels)
            levels = level[u] + 1;
        for (int q = g->ptr[u]; q < g->ptr[u] + g->deg[u]; q++) {
            int w = g->adj[q];
            if (visited[w] || seen[w] == stamp)
                continue;
            seen[w] = stamp;
            level[w] = level[u] + 1;
            order[tail++] = w;
        }
        if (by_degree) /* insertion sort of the new nodes by degree */
            for (int a = first + 1; a < tail; a++) {
                int w = order[a], b = a;
                while (b > first && g->deg[order[b - 1]] > g->deg[w]) {
                    order[b] = order[b - 1];
                    b--;
                }
                order[b] = w;
            }
    }
    *count = tail;
    return levels;
}

int mdlc_rcm_order(int n, const int *colptr, const int *rowind, int *perm)
{
    graph g = {0};
    char *visited = calloc((size_t)n + 1, 1);
    int *seen = malloc(((size_t)n + 1) * sizeof(int)), *level = malloc(((size_t)n + 1) * sizeof(int));
    int *order = malloc(((size_t)n + 1) * sizeof(int));
    int rc = -1;
    if (!visited || !seen || !level || !order || build_graph(n, colptr, rowind, &g) != 0)
        goto done;
    for (int i = 0; i < n; i++)
        seen[i] = -1;
    int placed = 0, stamp = 0;
    while (placed < n) {
        int root = -1;
        for (int i = 0; i < n; i++)
            if (!visited[i] && (root < 0 || g.deg[i] < g.deg[root]))
                root = i;
        /* pseudo-peripheral node */
        int count, levels = bfs(&g, root, visited, seen, stamp++, order, &count, level, 0);
        for (int iter = 0; iter < 8; iter++) {
            int best = -1;
            for (int a = 0; a < count; a++) {
                int u = order[a];
                if (level[u] == levels - 1 && (best < 0 || g.deg[u] < g.deg[best]))
                    best = u;
            }
            int c2, l2 = bfs(&g, best, visited, seen, stamp++, order, &c2, level, 0);
            if (l2 <= levels) {
                if (l2 == levels)
                    root = best;
                break;
            }
            root = best;
            levels = l2;
        }
        bfs(&g, root, visited, seen, stamp++, order, &count, level, 1);
        for (int a = 0; a < count; a++) {
            visited[order[a]] = 1;
            perm[placed++] = order[a];
        }
    }
    for (int a = 0, b = n - 1; a < b; a++, b--) { /* reverse */
        int t = perm[a];
        perm[a] = perm[b];
        perm[b] = t;
    }
    rc = 0;
done:
    free_graph(&g);
    free(visited);
    free(seen);
    free(level);
    free(order);
    return rc;
}

/* ---------------------------------------------------------------- set-up */

/* whether column j of the CSC pattern holds row i (rows ascending; should they
 * not be, an entry may be missed, which only lowers the bound below) */
static int has_entry(const int *colptr, const int *rowind, int i, int j)
{
    int lo = colptr[j], hi = colptr[j + 1] - 1;
    while (lo <= hi) {
        int mid = lo + (hi - lo) / 2;
        if (rowind[mid] == i)
            return 1;
        if (rowind[mid] < i)
            lo = mid + 1;
        else
            hi = mid - 1;
    }
    return 0;
}

/* A lower bound of the band cost 2*kl + ku over all renumberings of the
 * states: of two entries (i, j) and (j, i) one lies below and one above the
 * diagonal, so a state with s such partners (at distinct positions) needs
 * min(kl, ku) >= ceil(s/2); any off-diagonal entry needs a cost of 1. */
static int band_cost_bound(int n, const int *colptr, const int *rowind)
{
    int smax = 0, off = 0;
    for (int j = 0; j < n; j++) {
        int s = 0;
        for (int q = colptr[j]; q < colptr[j + 1]; q++) {
            int i = rowind[q];
            if (i != j) {
                off = 1;
                s += has_entry(colptr, rowind, j, i);
            }
        }
        smax = s > smax ? s : smax;
    }
    int b = 3 * ((smax + 1) / 2);
    return b > off ? b : off;
}

int mdlc_linsys_init(mdlc_linsys *L, int n, int nnz, const int *colptr, const int *rowind)
{
    memset(L, 0, sizeof *L);
    L->n = n;
    L->kind = MDLC_LINSYS_DENSE;
    if (nnz > 0 && colptr && rowind) {
        if (colptr[0] != 0 || colptr[n] != nnz)
            return -1;
        L->nnz = nnz;
        L->colptr = colptr;
        L->rowind = rowind;
    }
    L->J = calloc(L->nnz ? (size_t)L->nnz : (size_t)n * n + 1, sizeof(double));
    L->piv = calloc((size_t)n + 1, sizeof(int));
    L->tmp = calloc((size_t)n + 1, sizeof(double));
    if (!L->J || !L->piv || !L->tmp)
        return -1;
    if (L->nnz && n >= 8) {
        int *perm = malloc((size_t)n * sizeof(int)), *iperm = malloc((size_t)n * sizeof(int));
        if (!perm || !iperm) {
            free(perm);
            free(iperm);
            return -1;
        }
        int nkl = 0, nku = 0; /* the bandwidths of the natural order */
        for (int j = 0; j < n; j++)
            for (int q = colptr[j]; q < colptr[j + 1]; q++) {
                int d = rowind[q] - j;
                nkl = d > nkl ? d : nkl;
                nku = -d > nku ? -d : nku;
            }
        /* RCM only when it might give a narrower band (a tridiagonal pattern
         * cannot get one: RCM took most of the set-up time of a long chain) */
        int kl = nkl, ku = nku, natural = 2 * nkl + nku <= band_cost_bound(n, colptr, rowind);
        if (!natural) {
            if (mdlc_rcm_order(n, colptr, rowind, perm) != 0) {
                free(perm);
                free(iperm);
                return -1;
            }
            for (int i = 0; i < n; i++)
                iperm[perm[i]] = i;
            kl = ku = 0;
            for (int j = 0; j < n; j++)
                for (int q = colptr[j]; q < colptr[j + 1]; q++) {
                    int d = iperm[rowind[q]] - iperm[j];
                    if (d > kl)
                        kl = d;
                    if (-d > ku)
                        ku = -d;
                }
            natural = 2 * nkl + nku <= 2 * kl + ku;
        }
        if (natural) { /* already as narrow: keep it, no permutation */
            kl = nkl;
            ku = nku;
            for (int i = 0; i < n; i++)
                perm[i] = iperm[i] = i;
        }
        int w = 2 * kl + ku + 1;
        if (w <= n / 2) {
            L->kind = MDLC_LINSYS_BAND;
            L->kl = kl;
            L->ku = ku;
            L->w = w;
            L->perm = perm;
            L->pos = malloc((size_t)nnz * sizeof(int));
            L->lu = calloc((size_t)n * w, sizeof(double));
            L->lmul = calloc((size_t)n * (kl > 0 ? kl : 1), sizeof(double));
            L->dinv = calloc((size_t)n, sizeof(double));
            if (!L->pos || !L->lu || !L->lmul || !L->dinv) {
                free(iperm);
                return -1;
            }
            if (natural) {
                free(L->perm);
                L->perm = NULL;
            }
            for (int j = 0; j < n; j++)
                for (int q = colptr[j]; q < colptr[j + 1]; q++) {
                    int ni = iperm[rowind[q]], nj = iperm[j];
                    L->pos[q] = ni * w + nj - ni + kl;
                }
            free(iperm);
            return 0;
        }
        free(perm);
        free(iperm);
    }
    L->lu = calloc((size_t)n * n + 1, sizeof(double));
    return L->lu ? 0 : -1;
}

void mdlc_linsys_free(mdlc_linsys *L)
{
    free(L->J);
    free(L->perm);
    free(L->lmul);
    free(L->dinv);
    free(L->pos);
    free(L->lu);
    free(L->piv);
    free(L->tmp);
    memset(L, 0, sizeof *L);
}

/* ---------------------------------------------------------------- band LU */

#define AB(i, j) lu[(size_t)(i) * w + (j) - (i) + kl]

/* Tridiagonal M (kl = ku = 1) when no elimination step below needs a row
 * swap (|pivot| >= the entry it eliminates, e.g. M diagonally dominant): a
 * twisted factorization. Rows 0..m-1 are eliminated downwards (as the LU
 * does), rows n-1..m+1 upwards, and both meet in row m = n/2. Factor and
 * solve are chains of dependent operations (each row waits for its
 * neighbour's result), so they are latency-bound: the two halves' chains
 * are independent and run interleaved, in about half the time of one chain
 * over all n rows. With a: sub-, d: main, c: superdiagonal and the pivots p
 * (downwards), q (upwards), the storage is: row i < m (., ., c_i/p_i),
 * lmul[i] = a_{i+1}/p_i; row j > m (a_j/q_j, ., .), lmul[j] = c_{j-1}/q_j;
 * dinv: 1/p_i, 1/q_j and for row m 1/(d_m minus what both sides eliminate).
 * Returns 0, -1 singular, or 1 when a swap would be needed (nothing of M is
 * changed then but c_i, a_j: the caller re-assembles M for band_factor). */
#define TD(i, e) lu[(size_t)4 * (i) + (e)] /* e: 0 sub, 1 main, 2 superdiagonal */
static int tridiagonal_factor(mdlc_linsys *L)
{
    int n = L->n, m = n / 2, mb = n - 1 - m; /* mb = m or m - 1 upward steps */
    double *lu = L->lu, *lmul = L->lmul, *dinv = L->dinv;
    double p = TD(0, 1), q = TD(n - 1, 1);
    for (int s = 0; s < m; s++) {
        int i = s, j = n - 1 - s;
        double a = TD(i + 1, 0), c = TD(i, 2);
        if (fabs(a) > fabs(p))
            return 1;
        if (!(fabs(p) >= PIVOT_MIN))
            return -1;
        double pinv = 1.0 / p;
        dinv[i] = pinv;
        lmul[i] = a * pinv;
        TD(i, 2) = c * pinv;
        p = TD(i + 1, 1) - (a * c) * pinv; /* one multiply less on the chain than (a/p)*c */
        if (s < mb) {
            double cu = TD(j - 1, 2), au = TD(j, 0);
            if (fabs(cu) > fabs(q))
                return 1;
            if (!(fabs(q) >= PIVOT_MIN))
                return -1;
            double qinv = 1.0 / q;
            dinv[j] = qinv;
            lmul[j] = cu * qinv;
            TD(j, 0) = au * qinv;
            q = TD(j - 1, 1) - (cu * au) * qinv;
        }
    }
    /* row m: d_m minus the downward (a_m c_{m-1}/p_{m-1}) and upward (c_m a_{m+1}/q_{m+1}) parts */
    double g = TD(m, 1) - TD(m, 0) * TD(m - 1, 2) - (m + 1 < n ? TD(m, 2) * TD(m + 1, 0) : 0.0);
    if (!(fabs(g) >= PIVOT_MIN))
        return -1;
    dinv[m] = 1.0 / g;
    L->fill = 1; /* (piv is not used with these factors) */
    L->twist = m;
    return 0;
}

/* Solve with tridiagonal_factor's factors, both halves interleaved. */
static void tridiagonal_solve(const mdlc_linsys *L, double *y)
{
    int n = L->n, m = L->twist, mb = n - 1 - m;
    const double *lu = L->lu, *lmul = L->lmul, *dinv = L->dinv;
    double z = y[0], u = y[n - 1];
    for (int s = 1; s < m; s++) { /* eliminate: rows 1..m-1 downwards, n-2..m+1 upwards */
        z = y[s] - lmul[s - 1] * z;
        y[s] = z;
        if (s < mb) {
            int j = n - 1 - s;
            u = y[j] - lmul[j + 1] * u;
            y[j] = u;
        }
    }
    double xm = y[m] - lmul[m - 1] * y[m - 1];
    if (m + 1 < n)
        xm -= lmul[m + 1] * y[m + 1];
    xm *= dinv[m];
    y[m] = xm;
    z = u = xm;
    for (int s = 1; s <= m; s++) { /* back substitution outwards: rows m-1..0 and m+1..n-1 */
        int i = m - s;
        z = y[i] * dinv[i] - TD(i, 2) * z;
        y[i] = z;
        if (s <= mb) {
            int j = m + s;
            u = y[j] * dinv[j] - TD(j, 0) * u;
            y[j] = u;
        }
    }
}
#undef TD

static int band_factor(mdlc_linsys *L)
{
    int n = L->n, kl = L->kl, ku = L->ku, w = L->w, *piv = L->piv, fill = ku;
    double *lu = L->lu;
    for (int k = 0; k < n; k++) {
        int imax = k + kl < n - 1 ? k + kl : n - 1, jmax = k + kl + ku < n - 1 ? k + kl + ku : n - 1;
        int p = k;
        double big = fabs(AB(k, k));
        for (int i = k + 1; i <= imax; i++)
            if (fabs(AB(i, k)) > big) {
                big = fabs(AB(i, k));
                p = i;
            }
        piv[k] = p;
        if (!(big >= PIVOT_MIN))
            return -1;
        if (p != k) {
            for (int j = k; j <= jmax; j++) {
                double t = AB(k, j);
                AB(k, j) = AB(p, j);
                AB(p, j) = t;
            }
            fill = kl + ku; /* a swap may fill row k up to column k + kl + ku */
        }
        double inv = 1.0 / AB(k, k), *lk = L->lmul + (size_t)k * (kl > 0 ? kl : 1);
        L->dinv[k] = inv; /* the solve multiplies: no division on its critical path */
        for (int i = k + 1; i <= imax; i++) {
            double l = AB(i, k) * inv;
            AB(i, k) = 0.0;
            lk[i - k - 1] = l;
            if (l != 0.0)
                for (int j = k + 1; j <= jmax; j++)
                    AB(i, j) -= l * AB(k, j);
        }
    }
    /* U's rows divided by their pivots (after the elimination, which needs them
     * unscaled): back substitution is then one multiply-subtract per entry */
    for (int i = 0; i < n; i++)
        for (int d = 1; d <= kl + ku && i + d < n; d++)
            AB(i, i + d) *= L->dinv[i];
    L->fill = fill;
    L->twist = 0;
    return 0;
}

/* The solve is a chain of dependent operations (row k+1 waits for row k), so
 * it is latency-bound: the tridiagonal case without row swaps (every ladder or
 * chain whose M is diagonally dominant) has its own loops with one
 * multiply-subtract on the chain per row and sweep. */
static void band_solve(const mdlc_linsys *L, double *b)
{
    int n = L->n, kl = L->kl, w = L->w, ls = kl > 0 ? kl : 1, fill = L->fill;
    const int *piv = L->piv, *perm = L->perm;
    const double *lu = L->lu, *lmul = L->lmul, *dinv = L->dinv;
    double *y = perm ? L->tmp : b;
    if (perm)
        for (int i = 0; i < n; i++)
            y[i] = b[perm[i]];
    if (L->twist > 0) {
        tridiagonal_solve(L, y);
    } else if (kl == 1 && fill == 1) { /* tridiagonal, no swaps: lu row i = (., a_ii, u_i/p_i, .) */
        double prev = y[0];
        for (int k = 1; k < n; k++) {
            prev = y[k] - lmul[k - 1] * prev;
            y[k] = prev;
        }
        double next = y[n - 1] * dinv[n - 1];
        y[n - 1] = next;
        for (int i = n - 2; i >= 0; i--) {
            next = y[i] * dinv[i] - lu[(size_t)i * w + kl + 1] * next;
            y[i] = next;
        }
    } else {
        for (int k = 0; k < n; k++) {
            int p = piv[k], m = n - 1 - k < kl ? n - 1 - k : kl;
            if (p != k) {
                double t = y[k];
                y[k] = y[p];
                y[p] = t;
            }
            double yk = y[k];
            const double *lk = lmul + (size_t)k * ls;
            double *yi = y + k + 1;
            for (int i = 0; i < m; i++)
                yi[i] -= lk[i] * yk;
        }
        for (int i = n - 1; i >= 0; i--) {
            int m = n - 1 - i < fill ? n - 1 - i : fill;
            const double *row = lu + (size_t)i * w + kl; /* row[d] = (i, i + d) / pivot */
            const double *yi = y + i;
            double sum = yi[0] * dinv[i];
            for (int d = m; d >= 1; d--) /* y[i+1] last: it was computed last */
                sum -= row[d] * yi[d];
            y[i] = sum;
        }
    }
    if (perm)
        for (int i = 0; i < n; i++)
            b[perm[i]] = y[i];
}

#undef AB

/* ---------------------------------------------------------------- dispatch */

int mdlc_linsys_factor(mdlc_linsys *L, double c)
{
    int n = L->n;
    double *lu = L->lu;
    if (L->kind == MDLC_LINSYS_BAND) {
        for (int attempt = 0;; attempt++) {
            memset(lu, 0, (size_t)n * L->w * sizeof *lu);
            for (int q = 0; q < L->nnz; q++)
                lu[L->pos[q]] = -c * L->J[q];
            for (int i = 0; i < n; i++)
                lu[(size_t)i * L->w + L->kl] += 1.0;
            if (attempt > 0 || L->kl != 1 || L->ku != 1)
                return band_factor(L);
            int st = tridiagonal_factor(L);
            if (st <= 0)
                return st;
        }
    }
    if (L->nnz) {
        memset(lu, 0, (size_t)n * n * sizeof *lu);
        for (int j = 0; j < n; j++)
            for (int q = L->colptr[j]; q < L->colptr[j + 1]; q++)
                lu[(size_t)L->rowind[q] * n + j] = -c * L->J[q];
    } else {
        for (size_t k = 0; k < (size_t)n * n; k++)
            lu[k] = -c * L->J[k];
    }
    for (int i = 0; i < n; i++)
        lu[(size_t)i * n + i] += 1.0;
    return mdlc_lu_factor(n, lu, L->piv);
}

void mdlc_linsys_solve(mdlc_linsys *L, double *b)
{
    if (L->kind == MDLC_LINSYS_BAND)
        band_solve(L, b);
    else
        mdlc_lu_solve(L->n, L->lu, L->piv, b);
}
