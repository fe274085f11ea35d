/*
 * mdlc_linsys.h - the linear algebra of the implicit integrators: the
 * iteration matrix M = I - c*J of a state Jacobian J, its LU factors and
 * solves with them, dense or banded.
 *
 * With a sparsity pattern (CSC, as in mdlc_model.jac_*), the states are
 * renumbered by reverse Cuthill-McKee (on the pattern of J + J^T; the natural
 * order is kept when it is as narrow) and, when
 * the band that results is narrow (2*kl + ku + 1 <= n/2), M is stored and
 * factored as a band matrix with partial pivoting: O(n*kl*(kl+ku)) work per
 * factorization instead of O(n^3). Otherwise M is dense. Without a pattern,
 * J is a dense row-major matrix.
 *
 * J values live in `J`: dense row-major n*n (kind DENSE without a pattern),
 * else the nnz values in pattern order (whatever the storage of the factors).
 *
 * Return codes: mdlc_linsys_init 0, or -1 out of memory / bad pattern;
 * mdlc_linsys_factor 0, or -1 when M is singular (a zero pivot).
 */
#ifndef MDLC_LINSYS_H
#define MDLC_LINSYS_H

enum { MDLC_LINSYS_DENSE = 0, MDLC_LINSYS_BAND = 1 };

typedef struct {
    int n;
    int kind;           /* MDLC_LINSYS_DENSE or MDLC_LINSYS_BAND */
    int nnz;            /* 0: no pattern (J is dense row-major) */
    const int *colptr;  /* the pattern (borrowed), n + 1 */
    const int *rowind;  /* nnz */
    double *J;          /* the Jacobian values (see above) */
    /* band storage: element (i, j) of the permuted M at lu[i*w + j - i + kl],
     * w = 2*kl + ku + 1 (the upper band grows by kl through row swaps); after
     * the factorization, U's off-diagonal entries are divided by their row's pivot */
    int kl, ku, w;
    int *perm;          /* new index -> old index (band), NULL when dense or the identity */
    double *lmul;       /* band: the multipliers of elimination step k at lmul[k*max(kl,1)..] */
    double *dinv;       /* band: 1/pivot of each row */
    int fill;           /* band: U's upper bandwidth after the row swaps (ku .. kl + ku) */
    int twist;          /* band: > 0 when the factors are tridiagonal_factor's (linsys.c),
                           the row where its downward and upward eliminations meet */
    int *pos;           /* band: storage position of each pattern entry */
    double *lu;         /* the factors */
    int *piv;           /* pivot rows */
    double *tmp;        /* n: permuted right-hand side */
} mdlc_linsys;

/* Choose the storage for an n x n Jacobian with the given CSC pattern (nnz 0
 * or NULL pointers: dense, no pattern) and allocate. */
int mdlc_linsys_init(mdlc_linsys *L, int n, int nnz, const int *colptr, const int *rowind);
/* M = I - c*J from L->J, then LU. */
int mdlc_linsys_factor(mdlc_linsys *L, double c);
/* Solve M x = b in place with the factors. */
void mdlc_linsys_solve(mdlc_linsys *L, double *b);
void mdlc_linsys_free(mdlc_linsys *L);

/* Reverse Cuthill-McKee order of the symmetric pattern of the CSC matrix
 * (J + J^T): perm[new] = old. Returns 0, or -1 out of memory. */
int mdlc_rcm_order(int n, const int *colptr, const int *rowind, int *perm);

#endif
