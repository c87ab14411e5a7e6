/* Native inner search of the MSO enumeration (spacecraft_fdi.analysis.structure.mso).
 *
 * The same algorithm as mso.py's _Search.node, step for step, on uint64_t bitmasks (at most
 * 64 equations per search block; the unknowns of a PSO block are fewer than its equations):
 * Krysander-Aslund-Nyberg with equivalence-class lumping, fundamental circuits from one
 * maximum matching, matroid-component decomposition, and the dead-branch test (the required
 * set must be independent, or be the MSO itself). Built on install as an optional extension;
 * mso.py falls back to the pure-Python search when it is missing or the block is too large.
 *
 * search(incidence, limit[, ids]) -> (masks, nodes): incidence = per equation the bitmask of
 * its unknowns (<= 64 unknowns; the search runs on the overdetermined part M+); masks = MSO sets as equation bitmasks,
 * at most limit + 1 (the caller raises past limit), with local equation i as bit ids[i] when
 * ids (each 0..63) is given; nodes = search nodes visited.
 *
 * causality(incidence, diffs, masks) -> bytes: the derivative/integral causality verdict of
 * every MSO set in one call (the twin of causality.py's derivative_ok / integral_ok; see the
 * comment above py_causality).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t u64;
#define BIT(i) ((u64)1 << (i))
#define MAXN 64

typedef struct {
    int n;
    u64 inc[MAXN];
    u64 *out;
    size_t n_out, cap, limit;
    long long nodes;
    int err; /* 1: more than limit MSO sets, 2: out of memory */
} Search;

static inline int low(u64 m) { return __builtin_ctzll(m); }

static int emit(Search *S, u64 m)
{
    if (S->n_out == S->cap) {
        size_t cap = S->cap ? 2 * S->cap : 1024;
        u64 *p = (u64 *)realloc(S->out, cap * sizeof(u64));
        if (!p) {
            S->err = 2;
            return -1;
        }
        S->out = p;
        S->cap = cap;
    }
    S->out[S->n_out++] = m;
    if (S->n_out > S->limit) {
        S->err = 1;
        return -1;
    }
    return 0;
}

/* Equations reachable from `start` by alternating paths; mx: unknown -> equation or -1. */
static u64 reach(const Search *S, u64 start, const signed char *mx)
{
    u64 r = start, frontier = start, seen_x = 0;
    while (frontier) {
        u64 xs = 0;
        for (u64 f = frontier; f; f &= f - 1)
            xs |= S->inc[low(f)];
        xs &= ~seen_x;
        seen_x |= xs;
        u64 nw = 0;
        for (; xs; xs &= xs - 1) {
            int e = mx[low(xs)];
            if (e >= 0)
                nw |= BIT(e);
        }
        frontier = nw & ~r;
        r |= nw;
    }
    return r;
}

/* Kuhn augmenting path from equation e; vis masks the unknowns visited. */
static int augment(const Search *S, int e, signed char *me, signed char *mx, u64 *vis)
{
    u64 c = S->inc[e] & ~*vis;
    for (u64 t = c; t; t &= t - 1) {
        int x = low(t);
        if (mx[x] < 0) {
            mx[x] = (signed char)e;
            me[e] = (signed char)x;
            return 1;
        }
    }
    for (u64 t = c; t; t &= t - 1) {
        int x = low(t);
        if (*vis >> x & 1)
            continue;
        *vis |= BIT(x);
        if (augment(S, mx[x], me, mx, vis)) {
            mx[x] = (signed char)e;
            me[e] = (signed char)x;
            return 1;
        }
    }
    return 0;
}

/* Matching of the equations without w: flip an alternating path from an unmatched equation
 * whose fundamental circuit holds w. Writes it to me2; returns the equation used. */
static int flip_to(const Search *S, const int *U, const u64 *circ, int nu, int w,
                   const signed char *me, const signed char *mx, signed char *me2)
{
    int u = -1;
    for (int i = 0; i < nu; i++) {
        if (circ[i] >> w & 1) {
            u = U[i];
            break;
        }
    }
    signed char par_e[MAXN], par_x[MAXN];
    u64 frontier = BIT(u), seen = BIT(u);
    while (frontier && !(seen >> w & 1)) {
        u64 nxt = 0;
        for (u64 f = frontier; f; f &= f - 1) {
            int e = low(f);
            for (u64 xs = S->inc[e]; xs; xs &= xs - 1) {
                int x = low(xs);
                int q = mx[x];
                if (q < 0 || (seen >> q & 1))
                    continue;
                seen |= BIT(q);
                par_e[q] = (signed char)e;
                par_x[q] = (signed char)x;
                nxt |= BIT(q);
            }
        }
        frontier = nxt;
    }
    memcpy(me2, me, MAXN);
    int cur = w;
    while (cur != u) {
        int prev = par_e[cur];
        me2[prev] = par_x[cur];
        cur = prev;
    }
    me2[w] = -1;
    return u;
}

/* Required set s: 0 independent, 1 an MSO itself, 2 neither (no MSO contains it). me is a
 * matching of a superset of s; restricted to s, its unmatched equations are augmented inside s. */
static int deficiency(const Search *S, u64 s, const signed char *me_in)
{
    signed char me[MAXN], mx[MAXN], via[MAXN];
    memset(mx, -1, sizeof mx);
    u64 lo = 0;
    for (u64 t = s; t; t &= t - 1) {
        int e = low(t);
        me[e] = me_in[e];
        if (me[e] >= 0)
            mx[(int)me[e]] = (signed char)e;
        else
            lo |= BIT(e);
    }
    if (!lo)
        return 0;
    int failed = -1;
    for (; lo; lo &= lo - 1) {
        int u = low(lo);
        u64 frontier = BIT(u), seen_e = BIT(u), seen_x = 0;
        int found = -1;
        while (frontier && found < 0) {
            u64 nxt = 0;
            for (u64 f = frontier; f && found < 0; f &= f - 1) {
                int e = low(f);
                u64 xs = S->inc[e] & ~seen_x;
                seen_x |= xs;
                for (; xs; xs &= xs - 1) {
                    int x = low(xs);
                    via[x] = (signed char)e;
                    int q = mx[x];
                    if (q < 0) {
                        found = x;
                        break;
                    }
                    if (!(seen_e >> q & 1)) {
                        seen_e |= BIT(q);
                        nxt |= BIT(q);
                    }
                }
            }
            frontier = nxt;
        }
        if (found < 0) {
            if (failed >= 0)
                return 2;
            failed = u;
            continue;
        }
        int x = found;
        for (;;) {
            int e = via[x];
            int prev = me[e];
            me[e] = (signed char)x;
            mx[x] = (signed char)e;
            if (e == u)
                break;
            x = prev;
        }
    }
    if (failed < 0)
        return 0;
    return reach(S, BIT(failed), mx) == s ? 1 : 2;
}

/* The MSO sets of PSO set m that contain m & ~r (which is independent). */
static void node(Search *S, u64 m, u64 r, const signed char *me)
{
    S->nodes++;
    signed char mx[MAXN];
    memset(mx, -1, sizeof mx);
    int U[MAXN];
    int nu = 0;
    for (u64 t = m; t; t &= t - 1) {
        int e = low(t);
        if (me[e] >= 0)
            mx[(int)me[e]] = (signed char)e;
        else
            U[nu++] = e;
    }
    if (nu == 1) {
        emit(S, m);
        return;
    }
    u64 circ[MAXN];
    for (int i = 0; i < nu; i++)
        circ[i] = reach(S, BIT(U[i]), mx);
    u64 required = m & ~r;
    /* Matroid components: merge overlapping fundamental circuits. */
    u64 comps[MAXN];
    int nc = 0;
    for (int i = 0; i < nu; i++) {
        u64 merged = circ[i];
        int k = 0;
        for (int j = 0; j < nc; j++) {
            if (comps[j] & merged)
                merged |= comps[j];
            else
                comps[k++] = comps[j];
        }
        comps[k++] = merged;
        nc = k;
    }
    if (nc > 1) {
        for (int j = 0; j < nc; j++) {
            if (required & ~comps[j])
                continue;
            node(S, comps[j], r & comps[j], me);
            if (S->err)
                return;
        }
        return;
    }
    /* Equivalence classes of the connected PSO set m. */
    u64 once = 0, twice = 0;
    for (int i = 0; i < nu; i++) {
        u64 c = circ[i] & ~BIT(U[i]);
        twice |= once & c;
        once |= c;
    }
    u64 cls[MAXN];
    int kind[MAXN];
    int ncls = 0;
    for (int i = 0; i < nu; i++) {
        cls[ncls] = BIT(U[i]) | (circ[i] & once & ~twice);
        kind[ncls++] = -1;
    }
    u64 shared = twice & r;
    int nmt = 0;
    signed char(*mt)[MAXN] = NULL;
    if (shared) {
        mt = (signed char(*)[MAXN])malloc((size_t)__builtin_popcountll(shared) * MAXN);
        if (!mt) {
            S->err = 2;
            return;
        }
    }
    while (shared) {
        int w = low(shared);
        signed char *me2 = mt[nmt];
        int used = flip_to(S, U, circ, nu, w, me, mx, me2);
        signed char mx2[MAXN];
        memset(mx2, -1, sizeof mx2);
        for (u64 t = m; t; t &= t - 1) {
            int e = low(t);
            if (me2[e] >= 0)
                mx2[(int)me2[e]] = (signed char)e;
        }
        u64 fr = 0;
        for (int i = 0; i < nu; i++)
            if (U[i] != used)
                fr |= BIT(U[i]);
        u64 c = m & ~reach(S, fr, mx2);
        cls[ncls] = c;
        kind[ncls++] = nmt++;
        shared &= ~c;
    }
    u64 rest = 0;
    for (int j = 0; j < ncls; j++)
        if (!(cls[j] & ~r))
            rest |= cls[j];
    int last = nu == 2;
    for (int j = 0; j < ncls && !S->err; j++) {
        if (cls[j] & ~r)
            continue;
        rest &= ~cls[j];
        u64 child = m & ~cls[j];
        if (last) {
            emit(S, child);
            continue;
        }
        const signed char *cm = kind[j] < 0 ? me : mt[kind[j]];
        int d = deficiency(S, child & ~rest, cm);
        if (d == 1)
            emit(S, child & ~rest);
        else if (d == 0)
            node(S, child, rest, cm);
    }
    free(mt);
}

static PyObject *py_search(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *seq, *ids_seq = Py_None;
    Py_ssize_t limit;
    if (!PyArg_ParseTuple(args, "On|O", &seq, &limit, &ids_seq))
        return NULL;
    PyObject *fast = PySequence_Fast(seq, "_msoc.search: incidence must be a sequence of ints");
    if (!fast)
        return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    if (n < 1 || n > MAXN) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "_msoc.search: need 1..%d equations, got %zd", MAXN, n);
        return NULL;
    }
    Search S;
    memset(&S, 0, sizeof S);
    S.n = (int)n;
    S.limit = limit < 0 ? 0 : (size_t)limit;
    for (Py_ssize_t i = 0; i < n; i++) {
        S.inc[i] = PyLong_AsUnsignedLongLong(PySequence_Fast_GET_ITEM(fast, i));
        if (PyErr_Occurred()) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    Py_DECREF(fast);
    /* Optional relabelling: local equation i -> bit ids[i] (each 0..63) of the output masks. */
    int ids[MAXN];
    int relabel = ids_seq != Py_None;
    if (relabel) {
        PyObject *f2 = PySequence_Fast(ids_seq, "_msoc.search: ids must be a sequence of ints");
        if (!f2)
            return NULL;
        if (PySequence_Fast_GET_SIZE(f2) != n) {
            Py_DECREF(f2);
            PyErr_SetString(PyExc_ValueError, "_msoc.search: ids and incidence differ in length");
            return NULL;
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            long v = PyLong_AsLong(PySequence_Fast_GET_ITEM(f2, i));
            if (v == -1 && PyErr_Occurred()) {
                Py_DECREF(f2);
                return NULL;
            }
            if (v < 0 || v >= MAXN) {
                Py_DECREF(f2);
                PyErr_Format(PyExc_ValueError, "_msoc.search: id %ld outside 0..%d", v, MAXN - 1);
                return NULL;
            }
            ids[i] = (int)v;
        }
        Py_DECREF(f2);
    }
    Py_BEGIN_ALLOW_THREADS
    signed char me[MAXN], mx[MAXN];
    memset(me, -1, sizeof me);
    memset(mx, -1, sizeof mx);
    for (int e = 0; e < S.n; e++) {
        u64 vis = 0;
        augment(&S, e, me, mx, &vis);
    }
    /* Any structure: search its overdetermined part M+ (reach of the unmatched equations). */
    u64 unmatched = 0;
    for (int e = 0; e < S.n; e++)
        if (me[e] < 0)
            unmatched |= BIT(e);
    u64 plus = reach(&S, unmatched, mx);
    if (plus)
        node(&S, plus, plus, me);
    if (relabel && S.err != 2) {
        u64 tab[MAXN / 8][256];
        int nchunk = (S.n + 7) / 8;
        for (int c = 0; c < nchunk; c++) {
            tab[c][0] = 0;
            for (int q = 1; q < 256; q++) {
                int j = c * 8 + low((u64)q);
                tab[c][q] = tab[c][q & (q - 1)] | (j < S.n ? BIT(ids[j]) : 0);
            }
        }
        for (size_t i = 0; i < S.n_out; i++) {
            u64 m = S.out[i], g = 0;
            for (int c = 0; c < nchunk; c++, m >>= 8)
                g |= tab[c][m & 0xFF];
            S.out[i] = g;
        }
    }
    Py_END_ALLOW_THREADS
    if (S.err == 2) {
        free(S.out);
        return PyErr_NoMemory();
    }
    PyObject *list = PyList_New((Py_ssize_t)S.n_out);
    if (!list) {
        free(S.out);
        return NULL;
    }
    for (size_t i = 0; i < S.n_out; i++) {
        PyObject *v = PyLong_FromUnsignedLongLong(S.out[i]);
        if (!v) {
            Py_DECREF(list);
            free(S.out);
            return NULL;
        }
        PyList_SET_ITEM(list, (Py_ssize_t)i, v);
    }
    free(S.out);
    return Py_BuildValue("(NL)", list, S.nodes);
}

/* ---- Causality of MSO sets (the twin of causality.py's derivative_ok / integral_ok) ----
 *
 * causality(incidence, diffs, masks) -> bytes: per MSO mask one byte, bit 0 = a residual
 * generator exists in derivative causality, bit 1 = in integral causality (mixed: always).
 * incidence: per equation (<= 64) the bitmask of its unknowns (< 64); diffs: (d, x, der(x))
 * per differential constraint d. The same tests as causality.py, on uint64 masks:
 * integral <=> the graph with every D_x -- der(x) edge cut still matches all unknowns of M;
 * derivative <=> with every D_x -- x edge cut, M matches all its unknowns and for some
 * residual equation e (the overdetermined part of that restricted graph) the perfect matching
 * of M \ {e} puts no D_x in the Hall component (dependency loop) of the equation computing x.
 * Which maximum matching is used does not change either answer (M+ and the Hall components
 * with their order are unique), so the C and Python twins agree (test_analysis_structural_bulk.py). */

static int match_into(const Search *S, u64 eqs, signed char *me, signed char *mx)
{
    memset(me, -1, MAXN);
    memset(mx, -1, MAXN);
    int n = 0;
    for (u64 t = eqs; t; t &= t - 1) {
        u64 vis = 0;
        n += augment(S, low(t), me, mx, &vis);
    }
    return n;
}

static int derivative_ok_c(const Search *full, const Search *res, const int *dd, const int *dlo,
                           int nd, u64 m, int nx)
{
    signed char me[MAXN], mx[MAXN];
    if (match_into(res, m, me, mx) != nx)
        return 0;
    u64 freeq = 0;
    for (u64 t = m; t; t &= t - 1)
        if (me[low(t)] < 0)
            freeq |= BIT(low(t));
    u64 cand = reach(res, freeq, mx);
    for (u64 c = cand; c; c &= c - 1) {
        int e = low(c);
        signed char me2[MAXN], mx2[MAXN];
        memcpy(me2, me, MAXN);
        memcpy(mx2, mx, MAXN);
        if (me2[e] >= 0) {
            mx2[(int)me2[e]] = -1;
            me2[e] = -1;
        }
        int ok = 1;
        for (u64 f = freeq & ~BIT(e); f; f &= f - 1) {
            u64 vis = 0;
            if (!augment(res, low(f), me2, mx2, &vis))
                ok = 0;
        }
        if (!ok)
            continue;
        for (int j = 0; j < nd && ok; j++) {
            int d = dd[j];
            if (d == e || !(m >> d & 1))
                continue;
            int q = mx2[dlo[j]];
            if (q < 0 || (reach(full, BIT(q), mx2) >> d & 1))
                ok = 0;
        }
        if (ok)
            return 1;
    }
    return 0;
}

static PyObject *py_causality(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *inc_seq, *diff_seq, *mask_seq;
    if (!PyArg_ParseTuple(args, "OOO", &inc_seq, &diff_seq, &mask_seq))
        return NULL;
    Search full, res, cut;
    memset(&full, 0, sizeof full);
    PyObject *fast = PySequence_Fast(inc_seq, "_msoc.causality: incidence must be a sequence");
    if (!fast)
        return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    if (n < 1 || n > MAXN) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "_msoc.causality: need 1..%d equations, got %zd", MAXN, n);
        return NULL;
    }
    full.n = (int)n;
    for (Py_ssize_t i = 0; i < n; i++) {
        full.inc[i] = PyLong_AsUnsignedLongLong(PySequence_Fast_GET_ITEM(fast, i));
        if (PyErr_Occurred()) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    Py_DECREF(fast);
    res = full;
    cut = full;
    int dd[MAXN], dlo[MAXN], nd = 0;
    u64 dmask = 0;
    fast = PySequence_Fast(diff_seq, "_msoc.causality: diffs must be a sequence");
    if (!fast)
        return NULL;
    Py_ssize_t ndiff = PySequence_Fast_GET_SIZE(fast);
    for (Py_ssize_t i = 0; i < ndiff; i++) {
        int d, lo, hi;
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(fast, i), "iii", &d, &lo, &hi)) {
            Py_DECREF(fast);
            return NULL;
        }
        if (d < 0 || d >= n || lo < 0 || lo >= 64 || hi < 0 || hi >= 64 || nd >= MAXN
            || (dmask >> d & 1)) {
            Py_DECREF(fast);
            PyErr_SetString(PyExc_ValueError, "_msoc.causality: bad differential constraint");
            return NULL;
        }
        dd[nd] = d;
        dlo[nd++] = lo;
        dmask |= BIT(d);
        res.inc[d] = BIT(hi);
        cut.inc[d] = BIT(lo);
    }
    Py_DECREF(fast);
    fast = PySequence_Fast(mask_seq, "_msoc.causality: masks must be a sequence of ints");
    if (!fast)
        return NULL;
    Py_ssize_t nm = PySequence_Fast_GET_SIZE(fast);
    u64 *masks = (u64 *)malloc((size_t)(nm ? nm : 1) * sizeof(u64));
    if (!masks) {
        Py_DECREF(fast);
        return PyErr_NoMemory();
    }
    u64 all = n == 64 ? ~(u64)0 : BIT(n) - 1;
    for (Py_ssize_t i = 0; i < nm; i++) {
        masks[i] = PyLong_AsUnsignedLongLong(PySequence_Fast_GET_ITEM(fast, i));
        if (PyErr_Occurred() || (masks[i] & ~all)) {
            if (!PyErr_Occurred())
                PyErr_SetString(PyExc_ValueError, "_msoc.causality: mask outside the equations");
            Py_DECREF(fast);
            free(masks);
            return NULL;
        }
    }
    Py_DECREF(fast);
    PyObject *outb = PyBytes_FromStringAndSize(NULL, nm);
    if (!outb) {
        free(masks);
        return NULL;
    }
    char *out = PyBytes_AS_STRING(outb);
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < nm; i++) {
        u64 m = masks[i];
        if (!(m & dmask)) {
            out[i] = 3;
            continue;
        }
        u64 xs = 0;
        for (u64 t = m; t; t &= t - 1)
            xs |= full.inc[low(t)];
        int nx = __builtin_popcountll(xs);
        signed char me[MAXN], mx[MAXN];
        int in = match_into(&cut, m, me, mx) == nx;
        int de = derivative_ok_c(&full, &res, dd, dlo, nd, m, nx);
        out[i] = (char)(de | in << 1);
    }
    Py_END_ALLOW_THREADS
    free(masks);
    return outb;
}

static PyMethodDef methods[] = {
    {"search", py_search, METH_VARARGS,
     "search(incidence, limit[, ids]) -> (MSO masks, search nodes) of a structure of <= 64 "
     "equations and unknowns; ids relabels equation i as bit ids[i] (< 64)."},
    {"causality", py_causality, METH_VARARGS,
     "causality(incidence, diffs, masks) -> bytes: per MSO bit 0 derivative, bit 1 integral "
     "causality usable (<= 64 equations and unknowns; diffs = (d, x, der(x)) triples)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_msoc", "Native inner MSO search (see mso.py).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__msoc(void) { return PyModule_Create(&module); }
