/* Native decision search of the exact ARR-selection count (spacecraft_fdi.selection.exact).
 *
 * The same algorithm as exact.py's _Search, node for node and in the same order: depth-first
 * set-cover search "a cover of at most k columns?" branching on the uncovered row with the
 * fewest candidate columns (tried by rows covered, most first; earlier siblings excluded),
 * the faults partitioned by their code over the chosen columns, a greedy clique of enforced pairs per class bounding the columns
 * still needed (Sperner's antichain bound, directional; distinct codes, pairwise), and the
 * candidate filter (a column whose split of a tight clique leaves a part the remaining
 * columns cannot resolve is dropped). Faults are uint64_t bitmasks (at most 64); rows are
 * bitsets over the m columns in W = ceil(m / 64) words.
 *
 * decide(rows, R, W, colf, adj, n, detf, directional, k, node_limit, time_limit_s)
 *   -> (status, selected, nodes): status 1 = a cover of at most k columns (selected: its
 *   column indices), 0 = proven none, -1 = node or time limit reached (unknown).
 * lightest(rows, R, W, colf, adj, n, detf, directional, k, node_limit, time_limit_s, w, x0)
 *   -> (status, selected, nodes, weight): the tie-break, branch and bound over the same nodes
 *   for the cover of k columns of least weight (w: bytes of m int64 >= 1; x0: W uint64, a
 *   cover of k columns, the first incumbent), ties to the one holding the lightest column of
 *   the two's symmetric difference (lexicographic on the columns sorted lightest first). k is
 *   the minimum count: no cover has fewer columns, so every completion of a node with r
 *   columns to go takes exactly r more, and a node is also pruned when its weight plus its r
 *   lightest candidates exceeds the best weight so far; children are tried lightest first.
 *   status 1 = search complete (selected: the best cover, or None when x0 is), -1 = limit
 *   reached (selected: the best found, or None when none beat x0).
 *   rows: bytes of R*W uint64 (row i, word b: columns 64b..64b+63), colf: bytes of m uint64
 *   (the faults of each column), adj: bytes of >= n uint64 (enforced-pair neighbours).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef uint64_t u64;

typedef struct {
    int R, W, m, n, dir, RW;
    const u64 *rows, *colf, *adj;
    u64 *colrows, *uncm;
    int *order, *cov;
    u64 detf;
    long long nodes, node_limit;
    double deadline;
    int stop;
    u64 *chosen, *cand, *useful, *branch, *found;
    int *unc;
    u64 *cls;
    int need_dir[65], need_nz[65], need_z[65];
    int weighted;           /* lightest(): branch and bound on the weight */
    const long long *w;     /* column weights (lightest) */
    int *byw;               /* columns by weight, lightest first (ties: index) */
    long long best_w;       /* weight of s->found (the caller's x0 at first) */
    int have;               /* s->found holds a cover lighter than x0 (or x0's equal, first
                             * in the order below) */
} Search;

static inline int pc(u64 x) { return __builtin_popcountll(x); }

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* lightest(): of two covers of equal size and weight, the first in lexicographic order of
 * their columns sorted lightest first, that is the one holding the lightest column of their
 * symmetric difference */
static int lex_first(const Search *s, const u64 *a, const u64 *b)
{
    for (int o = 0; o < s->m; o++) {
        int j = s->byw[o];
        u64 bit = (u64)1 << (j % 64);
        u64 x = a[j / 64] & bit, y = b[j / 64] & bit;
        if (x != y)
            return x != 0;
    }
    return 0;
}

static inline int need(const Search *s, int t, int zero)
{
    if (s->dir)
        return s->need_dir[t];
    return zero ? s->need_z[t] : s->need_nz[t];
}

static int node(Search *s, int lv, int r, u64 zero, int nc, long long cw)
{
    const int W = s->W, RW = s->RW;
    u64 *chosen = s->chosen + (size_t)lv * W;
    u64 *cand = s->cand + (size_t)lv * W;
    u64 *useful = s->useful + (size_t)lv * W;
    u64 *branch = s->branch + (size_t)lv * W;
    u64 *uncm = s->uncm + (size_t)lv * RW;
    int *order = s->order + (size_t)lv * s->m, *cov = s->cov + (size_t)lv * s->m;
    u64 *cls = s->cls + (size_t)lv * 64;
    u64 tq[64];
    int tz[64], nt = 0;

    s->nodes++;
    if (s->nodes > s->node_limit) {
        s->stop = 1;
        return 0;
    }
    if ((s->nodes & 1023) == 0 && now_s() > s->deadline) {
        s->stop = 1;
        return 0;
    }
    int nu = 0;
    for (int b = 0; b < RW; b++)
        nu |= uncm[b] != 0;
    if (nu == 0) {
        if (s->weighted) {  /* pruned above best_w before the node */
            if (cw < s->best_w || lex_first(s, chosen, s->found)) {
                memcpy(s->found, chosen, sizeof(u64) * W);
                s->best_w = cw;
                s->have = 1;
            }
            return 0;
        }
        memcpy(s->found, chosen, sizeof(u64) * W);
        return 1;
    }
    if (r == 0)
        return 0;
    for (int c = 0; c < nc; c++) {
        u64 q = cls[c];
        int isz = (q & ~zero) == 0;
        u64 rest = (isz && !s->dir) ? (q & s->detf) : q, clique = 0;
        while (rest) {
            u64 low = rest & (~rest + 1);
            clique |= low;
            rest &= s->adj[__builtin_ctzll(low)];
        }
        int nd = need(s, pc(clique), isz);
        if (nd > r)
            return 0;
        if (nd == r) {
            tq[nt] = clique;
            tz[nt++] = isz;
        }
    }
    if (r == 1) {
        /* one column left: it must lie in every uncovered row (lowest index first) */
        for (int b = 0; b < W; b++)
            useful[b] = cand[b];
        for (int ub = 0; ub < RW; ub++)
            for (u64 um = uncm[ub]; um; um &= um - 1) {
                const u64 *row = s->rows + (size_t)(64 * ub + __builtin_ctzll(um)) * W;
                for (int b = 0; b < W; b++)
                    useful[b] &= row[b];
            }
        if (s->weighted) {  /* the lightest such column (first in the weight order) */
            int bj = -1;
            for (int o = 0; o < s->m && bj < 0; o++)
                if (useful[s->byw[o] / 64] >> (s->byw[o] % 64) & 1)
                    bj = s->byw[o];
            if (bj >= 0 && cw + s->w[bj] <= s->best_w) {
                u64 *leaf = useful;  /* reused: the candidate cover */
                memcpy(leaf, chosen, sizeof(u64) * W);
                leaf[bj / 64] |= (u64)1 << (bj % 64);
                if (cw + s->w[bj] < s->best_w || lex_first(s, leaf, s->found)) {
                    memcpy(s->found, leaf, sizeof(u64) * W);
                    s->best_w = cw + s->w[bj];
                    s->have = 1;
                }
            }
            return 0;
        }
        for (int b = 0; b < W; b++)
            if (useful[b]) {
                memcpy(s->found, chosen, sizeof(u64) * W);
                s->found[b] |= useful[b] & (~useful[b] + 1);
                return 1;
            }
        return 0;
    }
    memset(useful, 0, sizeof(u64) * W);
    for (int ub = 0; ub < RW; ub++)
        for (u64 um = uncm[ub]; um; um &= um - 1) {
            const u64 *row = s->rows + (size_t)(64 * ub + __builtin_ctzll(um)) * W;
            for (int b = 0; b < W; b++)
                useful[b] |= row[b];
        }
    for (int b = 0; b < W; b++)
        cand[b] &= useful[b];
    if (nt) {
        for (int b = 0; b < W; b++) {
            u64 keep = 0;
            for (u64 c = cand[b]; c; c &= c - 1) {
                int j = 64 * b + __builtin_ctzll(c);
                u64 f = s->colf[j];
                int ok = 1;
                for (int t = 0; t < nt; t++) {
                    int inside = pc(tq[t] & f), outside = pc(tq[t]) - inside;
                    if (need(s, inside, 0) > r - 1 || need(s, outside, tz[t]) > r - 1) {
                        ok = 0;
                        break;
                    }
                }
                if (ok)
                    keep |= c & (~c + 1);
            }
            cand[b] = keep;
        }
    }
    if (s->weighted) {
        /* weight bound: k being the minimum count, every completion takes exactly r more
         * columns: the r lightest candidates at least */
        long long lb = cw;
        int got = 0;
        for (int o = 0; o < s->m && got < r; o++) {
            int j = s->byw[o];
            if (cand[j / 64] >> (j % 64) & 1) {
                lb += s->w[j];
                got++;
            }
        }
        if (got < r || lb > s->best_w)  /* equal: ties go to the order of lex_first */
            return 0;
    }
    int best = -1, best_n = -1;
    for (int ub = 0; ub < RW; ub++)
        for (u64 um = uncm[ub]; um; um &= um - 1) {
            int i = 64 * ub + __builtin_ctzll(um);
            const u64 *row = s->rows + (size_t)i * W;
            int cnt = 0;
            for (int b = 0; b < W; b++)
                cnt += pc(row[b] & cand[b]);
            if (cnt == 0)
                return 0;
            if (best < 0 || cnt < best_n) {
                best = i;
                best_n = cnt;
            }
        }
    const u64 *brow = s->rows + (size_t)best * W;
    for (int b = 0; b < W; b++)
        branch[b] = brow[b] & cand[b];
    u64 *cchosen = chosen + W, *ccand = cand + W, *cuncm = uncm + RW;
    u64 *ccls = cls + 64;
    int nb = 0;
    if (s->weighted) {  /* lightest first */
        for (int o = 0; o < s->m; o++) {
            int j = s->byw[o];
            if (branch[j / 64] >> (j % 64) & 1)
                order[nb++] = j;
        }
    } else
    /* candidates by rows covered (most first), then by index */
    for (int b = 0; b < W; b++)
        for (u64 br = branch[b]; br; br &= br - 1) {
            int j = 64 * b + __builtin_ctzll(br), cv = 0;
            const u64 *cr = s->colrows + (size_t)j * RW;
            for (int ub = 0; ub < RW; ub++)
                cv += pc(cr[ub] & uncm[ub]);
            int p = nb++;
            while (p > 0 && cov[p - 1] < cv) {
                cov[p] = cov[p - 1];
                order[p] = order[p - 1];
                p--;
            }
            cov[p] = cv;
            order[p] = j;
        }
    for (int o = 0; o < nb; o++) {
        int j = order[o], b = j / 64;
        if (s->weighted && cw + s->w[j] > s->best_w)
            break;  /* lightest first: the rest are heavier still */
        u64 low = (u64)1 << (j % 64);
        u64 f = s->colf[j];
        const u64 *cr = s->colrows + (size_t)j * RW;
        cand[b] &= ~low;
        memcpy(cchosen, chosen, sizeof(u64) * W);
        cchosen[b] |= low;
        memcpy(ccand, cand, sizeof(u64) * W);
        for (int ub = 0; ub < RW; ub++)
            cuncm[ub] = uncm[ub] & ~cr[ub];
        int cnc = 0;
        for (int c = 0; c < nc; c++) {
            u64 in = cls[c] & f, out = cls[c] & ~f;
            if (in & (in - 1))
                ccls[cnc++] = in;
            if (out & (out - 1))
                ccls[cnc++] = out;
        }
        if (node(s, lv + 1, r - 1, zero & ~f, cnc, s->weighted ? cw + s->w[j] : 0))
            return 1;
        if (s->stop)
            return 0;
    }
    return 0;
}

static long long binom(int n, int k)
{
    long long v = 1;
    for (int i = 1; i <= k; i++)
        v = v * (n - k + i) / i;
    return v;
}

static PyObject *run(PyObject *args, int weighted)
{
    Py_buffer rows, colf, adj, wb, xb;
    int R, W, n, dir, k;
    unsigned long long detf;
    long long node_limit;
    double time_limit;
    memset(&wb, 0, sizeof(wb));
    memset(&xb, 0, sizeof(xb));
    if (weighted) {
        if (!PyArg_ParseTuple(args, "y*iiy*y*iKiiLdy*y*", &rows, &R, &W, &colf, &adj, &n, &detf,
                              &dir, &k, &node_limit, &time_limit, &wb, &xb))
            return NULL;
    } else if (!PyArg_ParseTuple(args, "y*iiy*y*iKiiLd", &rows, &R, &W, &colf, &adj, &n, &detf,
                                 &dir, &k, &node_limit, &time_limit))
        return NULL;
    PyObject *result = NULL;
    Search s;
    memset(&s, 0, sizeof(s));
    int m = (int)(colf.len / (Py_ssize_t)sizeof(u64));
    if (weighted && (wb.len != (Py_ssize_t)m * (Py_ssize_t)sizeof(long long) ||
                     xb.len != (Py_ssize_t)W * (Py_ssize_t)sizeof(u64))) {
        PyErr_SetString(PyExc_ValueError,
                        "_coverc.lightest: weights or x0 do not match the columns");
        goto done;
    }
    if (n < 0 || n > 64) {
        PyErr_Format(PyExc_ValueError, "_coverc.decide: %d faults, at most 64 (uint64 masks)",
                     n);
        goto done;
    }
    {  /* fault bits index adj: none at n or above */
        const u64 *cf = (const u64 *)colf.buf;
        u64 over = n >= 64 ? 0 : ~(((u64)1 << n) - 1);
        int bad = (detf & over) != 0;
        for (int j = 0; j < m && !bad; j++)
            bad = (cf[j] & over) != 0;
        if (bad) {
            PyErr_SetString(PyExc_ValueError,
                            "_coverc: a column or detf holds a fault index >= n");
            goto done;
        }
    }
    if (R < 0 || W < 1 || rows.len != (Py_ssize_t)R * W * (Py_ssize_t)sizeof(u64) ||
        colf.len % (Py_ssize_t)sizeof(u64) || m > 64 * W ||
        adj.len < (Py_ssize_t)n * (Py_ssize_t)sizeof(u64) || k < 0) {
        PyErr_SetString(PyExc_ValueError, "_coverc.decide: buffer sizes do not match R, W, n");
        goto done;
    }
    s.R = R;
    s.W = W;
    s.m = m;
    s.n = n;
    s.dir = dir;
    s.rows = (const u64 *)rows.buf;
    s.colf = (const u64 *)colf.buf;
    s.adj = (const u64 *)adj.buf;
    s.detf = (u64)detf;
    s.node_limit = node_limit;
    s.deadline = now_s() + time_limit;
    for (int t = 0; t <= 64; t++) {
        int kk = 0;
        while (t > 1 && binom(kk, kk / 2) < t)
            kk++;
        s.need_dir[t] = t <= 1 ? 0 : kk;
        int bl = 0;
        while ((1 << bl) <= t)
            bl++;
        s.need_z[t] = t <= 1 ? 0 : bl;       /* bit_length(t) */
        int cl = 0;
        while ((1 << cl) < t)
            cl++;
        s.need_nz[t] = t <= 1 ? 0 : cl;      /* ceil(log2 t) */
    }
    size_t levels = (size_t)k + 2;
    s.chosen = (u64 *)calloc(levels * W, sizeof(u64));
    s.cand = (u64 *)calloc(levels * W, sizeof(u64));
    s.useful = (u64 *)calloc(levels * W, sizeof(u64));
    s.branch = (u64 *)calloc(levels * W, sizeof(u64));
    s.found = (u64 *)calloc(W, sizeof(u64));
    s.RW = (R + 63) / 64 > 0 ? (R + 63) / 64 : 1;
    s.uncm = (u64 *)calloc(levels * s.RW, sizeof(u64));
    s.colrows = (u64 *)calloc((size_t)(m ? m : 1) * s.RW, sizeof(u64));
    s.order = (int *)calloc(levels * (m ? m : 1), sizeof(int));
    s.cov = (int *)calloc(levels * (m ? m : 1), sizeof(int));
    s.cls = (u64 *)calloc(levels * 64, sizeof(u64));
    s.byw = (int *)calloc((size_t)(m ? m : 1), sizeof(int));
    if (!s.chosen || !s.cand || !s.useful || !s.branch || !s.found || !s.uncm || !s.colrows ||
        !s.order || !s.cov || !s.cls || !s.byw) {
        PyErr_NoMemory();
        goto done;
    }
    if (weighted) {
        s.weighted = 1;
        s.w = (const long long *)wb.buf;
        memcpy(s.found, xb.buf, sizeof(u64) * W);
        s.best_w = 0;
        for (int j = 0; j < m; j++)
            if (s.found[j / 64] >> (j % 64) & 1)
                s.best_w += s.w[j];
        for (int j = 0; j < m; j++) {  /* insertion sort: by weight, then index */
            int p = j;
            while (p > 0 && s.w[s.byw[p - 1]] > s.w[j]) {
                s.byw[p] = s.byw[p - 1];
                p--;
            }
            s.byw[p] = j;
        }
    }
    u64 universe = 0;
    for (int j = 0; j < m; j++)
        universe |= s.colf[j];
    for (int j = 0; j < m; j++)
        s.cand[j / 64] |= (u64)1 << (j % 64);
    for (int i = 0; i < R; i++) {
        s.uncm[i / 64] |= (u64)1 << (i % 64);
        for (int j = 0; j < m; j++)
            if (s.rows[(size_t)i * W + j / 64] >> (j % 64) & 1)
                s.colrows[(size_t)j * s.RW + i / 64] |= (u64)1 << (i % 64);
    }
    int nc = 0;
    if (universe & (universe - 1))
        s.cls[nc++] = universe;
    int ok;
    Py_BEGIN_ALLOW_THREADS
    ok = node(&s, 0, k, universe, nc, 0);
    Py_END_ALLOW_THREADS
    if (weighted && !s.have) {  /* nothing beat x0: selected None */
        result = Py_BuildValue("iOLL", s.stop ? -1 : 1, Py_None, s.nodes, s.best_w);
        goto done;
    }
    PyObject *sel = PyList_New(0);
    if (!sel)
        goto done;
    if (weighted)
        ok = s.have;
    if (ok) {
        for (int j = 0; j < m; j++)
            if (s.found[j / 64] >> (j % 64) & 1) {
                PyObject *v = PyLong_FromLong(j);
                if (!v || PyList_Append(sel, v) < 0) {
                    Py_XDECREF(v);
                    Py_DECREF(sel);
                    goto done;
                }
                Py_DECREF(v);
            }
    }
    if (weighted)
        result = Py_BuildValue("iNLL", s.stop ? -1 : 1, sel, s.nodes, s.best_w);
    else
        result = Py_BuildValue("iNL", ok ? 1 : (s.stop ? -1 : 0), sel, s.nodes);
done:
    free(s.chosen);
    free(s.cand);
    free(s.useful);
    free(s.branch);
    free(s.found);
    free(s.uncm);
    free(s.colrows);
    free(s.order);
    free(s.cov);
    free(s.cls);
    free(s.byw);
    if (weighted) {
        PyBuffer_Release(&wb);
        PyBuffer_Release(&xb);
    }
    PyBuffer_Release(&rows);
    PyBuffer_Release(&colf);
    PyBuffer_Release(&adj);
    return result;
}

static PyObject *decide(PyObject *self, PyObject *args)
{
    (void)self;
    return run(args, 0);
}

static PyObject *lightest(PyObject *self, PyObject *args)
{
    (void)self;
    return run(args, 1);
}

static PyMethodDef methods[] = {
    {"decide", decide, METH_VARARGS,
     "decide(rows, R, W, colf, adj, n, detf, directional, k, node_limit, time_limit_s) -> "
     "(status, selected, nodes)"},
    {"lightest", lightest, METH_VARARGS,
     "lightest(rows, R, W, colf, adj, n, detf, directional, k, node_limit, time_limit_s, w, "
     "x0) -> (status, selected, nodes, weight)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_coverc", "Native exact ARR-selection search (see exact.py).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__coverc(void) { return PyModule_Create(&module); }
