/* Sparse LDL^T of IPOPT's KKT systems, loaded by IPOPT in place of MUMPS.
 *
 * The casadi-jerk NLP's KKT matrices are small (about 23 rows per interval of the
 * grid) and very sparse: on the seed ``waypoints`` arc path at N = 896 the matrix has
 * 20 658 rows and 91 820 entries, and under a minimum-degree order its factor L has
 * ~73 000 nonzeros (~0.5 Mflop), yet MUMPS took ~9 ms per factorization and ~2.5 ms per
 * back-solve: its multifrontal machinery, not the arithmetic, was the cost.  Here:
 *
 *   - the pivot order is chosen on the values of the first matrix IPOPT factorizes:
 *     a right-looking elimination that takes, among the acceptable pivots, one of
 *     least degree; a pivot is acceptable while its diagonal exceeds PIVOT_RATIO (1e-8)
 *     times the largest entry of its row, so a constraint's zero diagonal waits until
 *     the elimination of a neighbour has filled it in.  No pivoting is needed for the
 *     KKT matrices of an interior-point method: their inertia is known, (n, m, 0),
 *     and is read off D (Sylvester's law of inertia);
 *   - every factorization in that order is an up-looking sparse LDL^T (the algorithm
 *     of T. A. Davis, "Algorithm 849: a concise sparse Cholesky factorization package",
 *     ACM TOMS 31(4), 2005, written anew here), ~1.3 ms for the matrix above;
 *   - where a pivot of the kept order is zero, or cancels to below 1e-16 of the terms
 *     it is the sum of (nothing but round-off), the order is chosen again from the
 *     current values; where that order meets such a pivot too, the matrix is reported
 *     singular (the order is kept for the perturbed matrix IPOPT sends next), and
 *     IPOPT perturbs it as it does for any solver.  Where IPOPT raises ``ma27_pivtol``
 *     (its answer to an inaccurate solve), a new order is chosen from the current
 *     values, with the same PIVOT_RATIO: taking the raised pivtol (up to 1e-4) as the
 *     ratio left thousands of nodes unacceptable and the orders full of fill (measured
 *     on a random 30-point path, grid 384: 587 such orders of 70 ms, the plan 32 s
 *     against 13 s with MUMPS; 5.4 s with the fixed ratio).  A
 *     small pivot above that is kept, as MUMPS keeps it: IPOPT's iterative refinement
 *     and inertia check see to the rest.  (Measured on the eight benchmark paths and
 *     six 10-30-point scaling paths: with 1e-12 IPOPT perturbed the first matrix of
 *     some solves on 8 of the 14, which then took 1-10 more iterations; with 1e-16
 *     every plan takes the iterations it takes with MUMPS.)
 *
 * The entry points have the calling convention of HSL's MA27 (ma27id, ma27ad, ma27bd,
 * ma27cd; Fortran names), which IPOPT loads from the library named by its ``hsllib``
 * option with ``linear_solver=ma27``.  It is not MA27 and contains none of its code;
 * the factor is kept in MA27's arrays, in a layout of its own, so IPOPT's memory
 * handling works unchanged:
 *
 *   IKEEP (3n): [0, n) the pivot order perm, [n, 2n) its inverse, IKEEP[2n] = MAGIC
 *               once an order is chosen, IKEEP[2n + 1] the pivtol it was chosen at.
 *   IW:  [0] n, [1] nnz(L), [2, 2+n) perm, [2+n, 3+2n) column pointers of L,
 *        then L's row indices.
 *   A:   [0, n) D, then L's values.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAGIC 271828
/* a pivot below this fraction of the terms it is the sum of is round-off: zero */
#define TINY 1e-16
/* a pivot is acceptable in the order while its diagonal exceeds this times its row */
#define PIVOT_RATIO 1e-8
/* waiting nodes compared where no pivot is acceptable */
#define FALLBACK_CANDIDATES 32

typedef int ipindex;
typedef double ipnumber;

void ma27id_(ipindex *ICNTL, ipnumber *CNTL) {
    memset(ICNTL, 0, 30 * sizeof(ipindex));
    memset(CNTL, 0, 5 * sizeof(ipnumber));
    CNTL[0] = 1e-8;
}

/* --------------------------------------------------------------- structure helpers */
typedef struct {
    int n, nnz;
    int *p, *i;       /* CSR of the symmetric off-diagonal pattern (both triangles) */
} graph;

static int build_graph(int n, int nz, const ipindex *IRN, const ipindex *ICN, graph *g) {
    int *cnt = calloc((size_t)n + 1, sizeof(int));
    int *mark, e, k, q;
    if (!cnt) return -1;
    for (e = 0; e < nz; e++) {
        int r = IRN[e] - 1, c = ICN[e] - 1;
        if (r < 0 || r >= n || c < 0 || c >= n) { free(cnt); return 1; }
        if (r != c) { cnt[r]++; cnt[c]++; }
    }
    g->n = n;
    g->p = malloc(((size_t)n + 1) * sizeof(int));
    g->i = malloc(((size_t)(2 * nz) + 1) * sizeof(int));
    mark = malloc(((size_t)n + 1) * sizeof(int));
    if (!g->p || !g->i || !mark) { free(cnt); free(mark); return -1; }
    g->p[0] = 0;
    for (k = 0; k < n; k++) g->p[k + 1] = g->p[k] + cnt[k];
    for (k = 0; k < n; k++) cnt[k] = g->p[k];
    for (e = 0; e < nz; e++) {
        int r = IRN[e] - 1, c = ICN[e] - 1;
        if (r != c) { g->i[cnt[r]++] = c; g->i[cnt[c]++] = r; }
    }
    /* remove duplicates, in place */
    for (k = 0; k < n; k++) mark[k] = -1;
    q = 0;
    for (k = 0; k < n; k++) {
        int start = q, t;
        for (t = g->p[k]; t < g->p[k + 1]; t++) {
            int j = g->i[t];
            if (mark[j] != k) { mark[j] = k; g->i[q++] = j; }
        }
        g->p[k] = start;
    }
    g->p[n] = q;
    g->nnz = q;
    free(cnt);
    free(mark);
    return 0;
}

/* nodes by degree: doubly linked lists, one per degree.  Two of them share ``next``,
 * ``prev`` and ``state``: the acceptable pivots (state 1) and the waiting ones (0);
 * ``mind`` is a lower bound of the least degree present (raised lazily). */
typedef struct {
    int *head, *next, *prev, mind, n;
    char *state, tag;
} buckets;

static void push(buckets *b, int v, int d) {
    b->next[v] = b->head[d];
    b->prev[v] = -1;
    if (b->head[d] >= 0) b->prev[b->head[d]] = v;
    b->head[d] = v;
    b->state[v] = b->tag;
    if (d < b->mind) b->mind = d;
}

static void pop(buckets *b, int v, int d) {
    if (b->prev[v] >= 0) b->next[b->prev[v]] = b->next[v];
    else b->head[d] = b->next[v];
    if (b->next[v] >= 0) b->prev[b->next[v]] = b->prev[v];
}

/* a node of least degree, or -1 */
static int least(buckets *b) {
    while (b->mind <= b->n && b->head[b->mind] < 0) b->mind++;
    return b->mind <= b->n ? b->head[b->mind] : -1;
}

static double ratio(double d, const double *v, int len) {
    double m = 0.0;
    int t;
    for (t = 0; t < len; t++) if (fabs(v[t]) > m) m = fabs(v[t]);
    return m > 0.0 ? fabs(d) / m : (d != 0.0 ? 1e300 : 0.0);
}

static int acceptable(double d, const double *v, int len, double tol) {
    return ratio(d, v, len) > tol;
}

/* The pivot order: minimum degree among the acceptable pivots, by a right-looking
 * elimination on the values of this matrix.  A node is acceptable while its current
 * diagonal is larger than PIVOT_RATIO times the largest entry of its current row (so a
 * constraint's zero diagonal waits until the elimination of a neighbour has filled it
 * in); where no node is acceptable, the one with the largest such ratio among the
 * waiting nodes of least degree (up to FALLBACK_CANDIDATES of them) goes next.
 * ``tol`` is that ratio (PIVOT_RATIO).
 * perm[k] = node eliminated k-th.  Returns 0, or -1 on allocation failure. */
static int pivot_order(int n, int nz, const ipindex *IRN, const ipindex *ICN,
                       const double *A, double tol, int *perm) {
    graph g = {0, 0, NULL, NULL};
    int k, e, t, stamp = 0, rc = 0, d;
    int **adj = NULL, *deg = NULL, *cap = NULL, *head = NULL, *whead = NULL;
    int *next = NULL, *prev = NULL;
    int *mark = NULL, *pos = NULL, *nb = NULL;
    double **av = NULL, *diag = NULL, *nbv = NULL;
    char *state = NULL;
    buckets b, wb;
    if (build_graph(n, nz, IRN, ICN, &g) != 0) { rc = -1; goto out; }
    adj = calloc((size_t)n, sizeof(int *));
    av = calloc((size_t)n, sizeof(double *));
    deg = malloc((size_t)n * sizeof(int));
    cap = malloc((size_t)n * sizeof(int));
    head = malloc(((size_t)n + 1) * sizeof(int));
    whead = malloc(((size_t)n + 1) * sizeof(int));
    next = malloc((size_t)n * sizeof(int));
    prev = malloc((size_t)n * sizeof(int));
    mark = malloc((size_t)n * sizeof(int));
    pos = malloc((size_t)n * sizeof(int));
    nb = malloc(((size_t)n + 1) * sizeof(int));
    nbv = malloc(((size_t)n + 1) * sizeof(double));
    diag = calloc((size_t)n, sizeof(double));
    state = malloc((size_t)n);
    if (!adj || !av || !deg || !cap || !head || !whead || !next || !prev || !mark || !pos || !nb ||
        !nbv || !diag || !state) { rc = -1; goto out; }
    for (k = 0; k < n; k++) {
        int len = g.p[k + 1] - g.p[k];
        cap[k] = len + 4;
        adj[k] = malloc((size_t)cap[k] * sizeof(int));
        av[k] = calloc((size_t)cap[k], sizeof(double));
        if (!adj[k] || !av[k]) { rc = -1; goto out; }
        memcpy(adj[k], g.i + g.p[k], (size_t)len * sizeof(int));
        deg[k] = len;
        mark[k] = -1;
    }
    /* the values, each at its neighbour's place in the row (rows are short) */
    for (e = 0; e < nz; e++) {
        int r = IRN[e] - 1, c = ICN[e] - 1;
        if (r == c) { diag[r] += A[e]; continue; }
        for (t = 0; t < deg[r]; t++) if (adj[r][t] == c) { av[r][t] += A[e]; break; }
        for (t = 0; t < deg[c]; t++) if (adj[c][t] == r) { av[c][t] += A[e]; break; }
    }
    for (d = 0; d <= n; d++) head[d] = whead[d] = -1;
    b.head = head; b.next = next; b.prev = prev; b.state = state; b.mind = 0; b.n = n; b.tag = 1;
    wb = b; wb.head = whead; wb.tag = 0;
    for (k = n - 1; k >= 0; k--)
        push(acceptable(diag[k], av[k], deg[k], tol) ? &b : &wb, k, deg[k]);
    for (k = 0; k < n; k++) {
        int p = least(&b), len = 0, a;
        double dp;
        if (p < 0) {                /* nothing acceptable: the best of the least degree */
            double best = -1.0;
            int seen = 0, dd, v;
            least(&wb);
            for (dd = wb.mind; dd <= n && seen < FALLBACK_CANDIDATES; dd++)
                for (v = whead[dd]; v >= 0 && seen < FALLBACK_CANDIDATES; v = next[v], seen++) {
                    double r = ratio(diag[v], av[v], deg[v]);
                    if (r > best) { best = r; p = v; }
                }
            pop(&wb, p, deg[p]);
        }
        else pop(&b, p, deg[p]);
        state[p] = 2;
        perm[k] = p;
        dp = diag[p];
        for (t = 0; t < deg[p]; t++) {              /* live neighbours of p, a_pj */
            int j = adj[p][t];
            if (state[j] != 2) { nb[len] = j; nbv[len++] = av[p][t]; }
        }
        for (a = 0; a < len; a++) {
            int i = nb[a], m = 0, need;
            double li = dp != 0.0 ? nbv[a] / dp : 0.0;
            pop(state[i] == 1 ? &b : &wb, i, deg[i]);
            stamp++;
            mark[i] = stamp;
            for (t = 0; t < deg[i]; t++) {          /* drop p (eliminated) from row i */
                int j = adj[i][t];
                if (state[j] != 2 && mark[j] != stamp) {
                    mark[j] = stamp; pos[j] = m;
                    adj[i][m] = j; av[i][m++] = av[i][t];
                }
            }
            need = m + len;
            if (need > cap[i]) {
                int *ga = realloc(adj[i], (size_t)(2 * need) * sizeof(int));
                double *gv;
                if (!ga) { rc = -1; goto out; }
                adj[i] = ga;
                gv = realloc(av[i], (size_t)(2 * need) * sizeof(double));
                if (!gv) { rc = -1; goto out; }
                av[i] = gv;
                cap[i] = 2 * need;
            }
            diag[i] -= li * nbv[a];
            for (t = 0; t < len; t++) {             /* a_ij -= l_i a_pj */
                int j = nb[t];
                if (j == i) continue;
                if (mark[j] != stamp) { mark[j] = stamp; pos[j] = m; adj[i][m] = j; av[i][m++] = 0.0; }
                av[i][pos[j]] -= li * nbv[t];
            }
            deg[i] = m;
            push(acceptable(diag[i], av[i], m, tol) ? &b : &wb, i, m);
        }
        free(adj[p]); adj[p] = NULL;
        free(av[p]); av[p] = NULL;
    }
out:
    if (adj) for (k = 0; k < n; k++) free(adj[k]);
    if (av) for (k = 0; k < n; k++) free(av[k]);
    free(adj); free(av); free(deg); free(cap); free(head); free(whead); free(next); free(prev);
    free(mark); free(pos); free(nb); free(nbv); free(diag); free(state);
    free(g.p); free(g.i);
    return rc;
}

void ma27ad_(ipindex *N, ipindex *NZ, const ipindex *IRN, const ipindex *ICN, ipindex *IW,
             ipindex *LIW, ipindex *IKEEP, ipindex *IW1, ipindex *NSTEPS, ipindex *IFLAG,
             ipindex *ICNTL, ipnumber *CNTL, ipindex *INFO, ipnumber *OPS) {
    int n = *N, nz = *NZ, e, bad = 0;
    (void)IW; (void)LIW; (void)IW1; (void)ICNTL; (void)CNTL;
    memset(INFO, 0, 20 * sizeof(ipindex));
    for (e = 0; e < nz; e++)
        if (IRN[e] < 1 || IRN[e] > n || ICN[e] < 1 || ICN[e] > n) bad++;
    if (bad) { INFO[0] = 1; INFO[1] = bad; *IFLAG = 1; return; }
    IKEEP[2 * n] = 0;                /* the order is chosen from the first values */
    /* storage: an upper bound of nnz(L) is not known before the order; ask for the
     * entries of the matrix, and let ma27bd ask for more (IPOPT then reallocates) */
    INFO[4] = n + 2 * nz + 1;        /* doubles: D and L */
    INFO[5] = 3 + 2 * n + 2 * nz;    /* integers: header, perm, Lp and Li */
    *NSTEPS = 1;
    *IFLAG = 0;
    *OPS = 0.0;
}

/* elimination tree and column counts of L for the permuted upper triangle (CSC Ap, Ai) */
static void ldl_symbolic(int n, const int *Ap, const int *Ai, int *Lp, int *Parent,
                         int *Lnz, int *Flag) {
    int k, p;
    for (k = 0; k < n; k++) {
        Parent[k] = -1; Flag[k] = k; Lnz[k] = 0;
        for (p = Ap[k]; p < Ap[k + 1]; p++) {
            int i = Ai[p];
            for (; Flag[i] != k; i = Parent[i]) {
                if (Parent[i] == -1) Parent[i] = k;
                Lnz[i]++;
                Flag[i] = k;
            }
        }
    }
    Lp[0] = 0;
    for (k = 0; k < n; k++) Lp[k + 1] = Lp[k] + Lnz[k];
}

/* up-looking numeric LDL^T; returns -1 on success, else the column of a bad pivot */
static int ldl_numeric(int n, const int *Ap, const int *Ai, const double *Ax, const int *Lp,
                       const int *Parent, int *Lnz, int *Li, double *Lx, double *D,
                       double *Y, int *Pattern, int *Flag) {
    int k, p, i, len, top;
    for (k = 0; k < n; k++) {
        double yi, lki, size = 0.0;
        Y[k] = 0.0; top = n; Flag[k] = k; Lnz[k] = 0;
        for (p = Ap[k]; p < Ap[k + 1]; p++) {
            i = Ai[p];
            Y[i] += Ax[p];
            for (len = 0; Flag[i] != k; i = Parent[i]) { Pattern[len++] = i; Flag[i] = k; }
            while (len > 0) Pattern[--top] = Pattern[--len];
        }
        D[k] = Y[k]; Y[k] = 0.0;
        size = fabs(D[k]);
        for (; top < n; top++) {
            int p2;
            i = Pattern[top]; yi = Y[i]; Y[i] = 0.0;
            p2 = Lp[i] + Lnz[i];
            for (p = Lp[i]; p < p2; p++) Y[Li[p]] -= Lx[p] * yi;
            lki = yi / D[i];
            if (fabs(lki * yi) > size) size = fabs(lki * yi);
            D[k] -= lki * yi;
            Li[p] = k; Lx[p] = lki; Lnz[i]++;
        }
        if (!(fabs(D[k]) > TINY * size)) return k;   /* zero, cancelled or NaN */
    }
    return -1;
}

/* the permuted upper triangle of the matrix in CSC (duplicates kept: they are summed) */
static int permuted_upper(int n, int nz, const ipindex *IRN, const ipindex *ICN,
                          const double *A, const int *pinv, int **Ap, int **Ai, double **Ax) {
    int e, k;
    int *cnt = calloc((size_t)n + 1, sizeof(int));
    *Ap = malloc(((size_t)n + 1) * sizeof(int));
    *Ai = malloc(((size_t)nz + 1) * sizeof(int));
    *Ax = malloc(((size_t)nz + 1) * sizeof(double));
    if (!cnt || !*Ap || !*Ai || !*Ax) { free(cnt); return -1; }
    for (e = 0; e < nz; e++) {
        int r = pinv[IRN[e] - 1], c = pinv[ICN[e] - 1];
        cnt[r > c ? r : c]++;
    }
    (*Ap)[0] = 0;
    for (k = 0; k < n; k++) (*Ap)[k + 1] = (*Ap)[k] + cnt[k];
    for (k = 0; k < n; k++) cnt[k] = (*Ap)[k];
    for (e = 0; e < nz; e++) {
        int r = pinv[IRN[e] - 1], c = pinv[ICN[e] - 1], col = r > c ? r : c;
        (*Ai)[cnt[col]] = r < c ? r : c;
        (*Ax)[cnt[col]++] = A[e];
    }
    free(cnt);
    return 0;
}

/* the pivot tolerance as an integer, to be kept with the order */
static int tolerance_code(double pivtol) {
    return pivtol > 0.0 ? (int)lround(-1000.0 * log10(pivtol)) : -1;
}

static int choose_order(int n, int nz, const ipindex *IRN, const ipindex *ICN,
                        const double *A, double pivtol, ipindex *IKEEP) {
    int k;
    if (pivot_order(n, nz, IRN, ICN, A, PIVOT_RATIO, IKEEP) != 0) return -1;
    for (k = 0; k < n; k++) IKEEP[n + IKEEP[k]] = k;
    IKEEP[2 * n] = MAGIC;
    IKEEP[2 * n + 1] = tolerance_code(pivtol);
    return 0;
}

void ma27bd_(ipindex *N, ipindex *NZ, const ipindex *IRN, const ipindex *ICN, ipnumber *A,
             ipindex *LA, ipindex *IW, ipindex *LIW, ipindex *IKEEP, ipindex *NSTEPS,
             ipindex *MAXFRT, ipindex *IW1, ipindex *ICNTL, ipnumber *CNTL, ipindex *INFO) {
    int n = *N, nz = *NZ, attempt, k, bad = -1, neg = 0;
    int *Ap = NULL, *Ai = NULL, *Lp = NULL, *Parent = NULL, *Lnz = NULL, *Flag = NULL;
    int *Pattern = NULL;
    double *Ax = NULL, *Y = NULL, *vals = NULL;
    (void)NSTEPS; (void)IW1; (void)ICNTL;
    memset(INFO, 0, 20 * sizeof(ipindex));
    *MAXFRT = 1;
    vals = malloc(((size_t)nz + 1) * sizeof(double));
    Lp = malloc(((size_t)n + 1) * sizeof(int));
    Parent = malloc((size_t)n * sizeof(int));
    Lnz = malloc((size_t)n * sizeof(int));
    Flag = malloc((size_t)n * sizeof(int));
    Pattern = malloc((size_t)n * sizeof(int));
    Y = calloc((size_t)n, sizeof(double));
    if (!vals || !Lp || !Parent || !Lnz || !Flag || !Pattern || !Y) { INFO[0] = -1; goto done; }
    memcpy(vals, A, (size_t)nz * sizeof(double));
    /* the order of an earlier factorization, else (or where it meets a bad pivot on
     * these values) one chosen from these values */
    for (attempt = 0; attempt < 2; attempt++) {
        long need_a, need_iw;
        int fresh = IKEEP[2 * n] != MAGIC || IKEEP[2 * n + 1] != tolerance_code(CNTL[0]);
        if (fresh && choose_order(n, nz, IRN, ICN, vals, CNTL[0], IKEEP) != 0) { INFO[0] = -1; goto done; }
        free(Ap); free(Ai); free(Ax);
        if (permuted_upper(n, nz, IRN, ICN, vals, IKEEP + n, &Ap, &Ai, &Ax) != 0) {
            INFO[0] = -1; goto done;
        }
        ldl_symbolic(n, Ap, Ai, Lp, Parent, Lnz, Flag);
        need_a = (long)n + Lp[n];
        need_iw = 3 + 2L * n + Lp[n];
        if (need_iw > *LIW) { INFO[0] = -3; INFO[1] = (ipindex)need_iw; goto done; }
        if (need_a > *LA) { INFO[0] = -4; INFO[1] = (ipindex)need_a; goto done; }
        IW[0] = n;
        IW[1] = Lp[n];
        memcpy(IW + 2, IKEEP, (size_t)n * sizeof(int));
        memcpy(IW + 2 + n, Lp, ((size_t)n + 1) * sizeof(int));
        bad = ldl_numeric(n, Ap, Ai, Ax, Lp, Parent, Lnz, IW + 3 + 2 * n, A + n, A, Y,
                          Pattern, Flag);
        if (bad < 0 || fresh) break;
        IKEEP[2 * n] = 0;
        memset(Y, 0, (size_t)n * sizeof(double));
    }
    if (bad >= 0) {                     /* singular to working accuracy: IPOPT perturbs */
        /* the order is kept: the perturbed matrix IPOPT sends next tries it first */
        INFO[0] = -5;
        INFO[1] = bad;
        goto done;
    }
    for (k = 0; k < n; k++) if (A[k] < 0.0) neg++;
    INFO[14] = neg;
    INFO[8] = n + Lp[n];
    INFO[9] = 3 + 2 * n + Lp[n];
done:
    free(Ap); free(Ai); free(Ax); free(Lp); free(Parent); free(Lnz); free(Flag);
    free(Pattern); free(Y); free(vals);
}

void ma27cd_(ipindex *N, ipnumber *A, ipindex *LA, ipindex *IW, ipindex *LIW, ipnumber *W,
             ipindex *MAXFRT, ipnumber *RHS, ipindex *IW1, ipindex *NSTEPS, ipindex *ICNTL,
             ipindex *INFO) {
    int n = *N, j, p;
    const int *perm = IW + 2, *Lp = IW + 2 + n, *Li = IW + 3 + 2 * n;
    const double *D = A, *Lx = A + n;
    double *x = malloc((size_t)n * sizeof(double));
    (void)LA; (void)LIW; (void)W; (void)MAXFRT; (void)IW1; (void)NSTEPS; (void)ICNTL;
    memset(INFO, 0, 20 * sizeof(ipindex));
    if (!x) { INFO[0] = -1; return; }
    for (j = 0; j < n; j++) x[j] = RHS[perm[j]];
    for (j = 0; j < n; j++) {
        double xj = x[j];
        for (p = Lp[j]; p < Lp[j + 1]; p++) x[Li[p]] -= Lx[p] * xj;
    }
    for (j = 0; j < n; j++) x[j] /= D[j];
    for (j = n - 1; j >= 0; j--) {
        double xj = x[j];
        for (p = Lp[j]; p < Lp[j + 1]; p++) xj -= Lx[p] * x[Li[p]];
        x[j] = xj;
    }
    for (j = 0; j < n; j++) RHS[perm[j]] = x[j];
    free(x);
}
