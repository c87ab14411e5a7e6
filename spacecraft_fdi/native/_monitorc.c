/* Native streaming channel monitor (spacecraft_fdi.detection.monitors.ChannelMonitor).
 *
 * The same checks as monitors.py's Python update, in the same order and with the same
 * floating-point operations (no contraction: setup.py builds it with -ffp-contract=off), so
 * the verdicts equal the Python ones sample for sample; test_monitors_native.py checks it.
 * The window extremes are monotonic deques in ring buffers (capacity window + 1), the
 * second-difference window a ring of noise_window doubles; every noise_window-th second
 * difference the running sum is re-synchronised with Python's own math.fsum (exactly
 * rounded), as the Python monitor does.
 *
 * Monitor(verdicts, frozen_samples, flat_samples, lsb, rail_at, flat_at, has_range, lo, hi,
 *         noise_window, s_lo, s_hi, clip, repeat, rtol)
 *   verdicts: the tuple of verdict strings (monitors.VERDICTS), returned by update();
 *   flat_samples 0: no rail check; noise_window 0: no noise test.
 * update(x) -> verdict string after the sample (a non-finite x is counted and ignored)
 * reset() -> None; attributes: code (verdict index), nonfinite, n, m, sum (read-only).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stddef.h>
#include <structmember.h>

enum { OK, WARMUP, FROZEN, NOISE_HIGH, NOISE_LOW, RAIL, OUT_OF_RANGE, NVERDICTS };

typedef struct {
    long long i;
    double v;
} Entry;

typedef struct {           /* monotonic deque of (index, value) over a ring of cap entries */
    Entry *e;
    Py_ssize_t cap, head, len;
} Deque;

typedef struct {
    Deque hi, lo;
    long long size;
} Extremes;

typedef struct {
    PyObject_HEAD
    PyObject *verdicts;    /* tuple of NVERDICTS str */
    long long frozen_samples, flat_samples, noise_window, repeat;
    double lsb, rail_at, flat_at, lo, hi, s_lo, s_hi, clip, rtol;
    int has_range;
    /* state */
    long long n, m, run, nonfinite;
    double x1, x2, sum;
    int raw, code;
    Extremes frozen, flat;
    double *q;
    Py_ssize_t qhead, qlen;
} Monitor;

static PyObject *fsum_fn;  /* math.fsum */

static inline Entry *back(Deque *d) { return &d->e[(d->head + d->len - 1) % d->cap]; }
static inline Entry *front(Deque *d) { return &d->e[d->head]; }

static inline void push_back(Deque *d, long long i, double v)
{
    Entry *x = &d->e[(d->head + d->len) % d->cap];
    x->i = i;
    x->v = v;
    d->len++;
}

static inline void pop_front(Deque *d)
{
    d->head = (d->head + 1) % d->cap;
    d->len--;
}

static void ext_push(Extremes *x, long long i, double v)
{
    while (x->hi.len && back(&x->hi)->v <= v)
        x->hi.len--;
    push_back(&x->hi, i, v);
    while (x->lo.len && back(&x->lo)->v >= v)
        x->lo.len--;
    push_back(&x->lo, i, v);
    long long first = i - x->size;
    if (front(&x->hi)->i <= first)
        pop_front(&x->hi);
    if (front(&x->lo)->i <= first)
        pop_front(&x->lo);
}

static int ext_flat(const Extremes *x, long long n, double lsb, double rtol)
{
    if (n < x->size)
        return 0;
    double h = x->hi.e[x->hi.head].v, l = x->lo.e[x->lo.head].v;
    double ah = fabs(h), al = fabs(l);
    double tol = rtol * (ah >= al ? ah : al);
    if (lsb >= tol)
        tol = lsb;
    return h - l <= tol;
}

static int ext_alloc(Extremes *x, long long size)
{
    x->size = size;
    x->hi.cap = x->lo.cap = (Py_ssize_t)size + 1;
    x->hi.e = PyMem_Calloc((size_t)size + 1, sizeof(Entry));
    x->lo.e = PyMem_Calloc((size_t)size + 1, sizeof(Entry));
    return x->hi.e && x->lo.e;
}

static void ext_free(Extremes *x)
{
    PyMem_Free(x->hi.e);
    PyMem_Free(x->lo.e);
    x->hi.e = x->lo.e = NULL;
}

static void clear_state(Monitor *s)
{
    s->n = s->m = s->run = 0;
    s->x1 = s->x2 = s->sum = 0.0;
    s->raw = s->code = WARMUP;
    s->frozen.hi.head = s->frozen.hi.len = s->frozen.lo.head = s->frozen.lo.len = 0;
    s->flat.hi.head = s->flat.hi.len = s->flat.lo.head = s->flat.lo.len = 0;
    s->qhead = s->qlen = 0;
}

static void Monitor_dealloc(Monitor *s)
{
    PyMem_Free(s->frozen.hi.e);
    PyMem_Free(s->frozen.lo.e);
    PyMem_Free(s->flat.hi.e);
    PyMem_Free(s->flat.lo.e);
    PyMem_Free(s->q);
    Py_XDECREF(s->verdicts);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static int Monitor_init(Monitor *s, PyObject *args, PyObject *kw)
{
    PyObject *verdicts;
    if (kw && PyDict_Size(kw)) {
        PyErr_SetString(PyExc_TypeError, "Monitor() takes positional arguments only");
        return -1;
    }
    if (s->verdicts) {     /* before parsing: the arguments are written into s */
        PyErr_SetString(PyExc_TypeError, "Monitor: already initialised");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "O!LLdddpddLdddLd", &PyTuple_Type, &verdicts,
                          &s->frozen_samples, &s->flat_samples, &s->lsb, &s->rail_at,
                          &s->flat_at, &s->has_range, &s->lo, &s->hi, &s->noise_window,
                          &s->s_lo, &s->s_hi, &s->clip, &s->repeat, &s->rtol))
        return -1;
    if (PyTuple_GET_SIZE(verdicts) != NVERDICTS) {
        PyErr_Format(PyExc_ValueError, "Monitor: expected %d verdicts, got %zd", NVERDICTS,
                     PyTuple_GET_SIZE(verdicts));
        return -1;
    }
    if (s->frozen_samples < 2 || s->frozen_samples > (1LL << 40) || s->flat_samples < 0 ||
        s->flat_samples == 1 || s->flat_samples > (1LL << 40) || s->noise_window < 0 ||
        (s->noise_window > 0 && s->noise_window < 10) || s->noise_window > (1LL << 40) ||
        s->repeat < 1) {
        PyErr_SetString(PyExc_ValueError, "Monitor: window sizes out of range");
        return -1;
    }
    if (!ext_alloc(&s->frozen, s->frozen_samples) ||
        (s->flat_samples && !ext_alloc(&s->flat, s->flat_samples)) ||
        (s->noise_window &&
         !(s->q = PyMem_Calloc((size_t)s->noise_window, sizeof(double))))) {
        ext_free(&s->frozen);    /* stay uninitialised: update() refuses */
        ext_free(&s->flat);
        PyMem_Free(s->q);
        s->q = NULL;
        PyErr_NoMemory();
        return -1;
    }
    Py_INCREF(verdicts);
    s->verdicts = verdicts;
    clear_state(s);
    return 0;
}

static PyObject *verdict_str(Monitor *s)
{
    PyObject *v = PyTuple_GET_ITEM(s->verdicts, s->code);
    Py_INCREF(v);
    return v;
}

/* the window of second differences, oldest first, summed exactly by math.fsum */
static int resync(Monitor *s)
{
    PyObject *lst = PyList_New(s->qlen);
    if (!lst)
        return -1;
    for (Py_ssize_t k = 0; k < s->qlen; k++) {
        PyObject *f = PyFloat_FromDouble(s->q[(s->qhead + k) % s->noise_window]);
        if (!f) {
            Py_DECREF(lst);
            return -1;
        }
        PyList_SET_ITEM(lst, k, f);
    }
    PyObject *r = PyObject_CallOneArg(fsum_fn, lst);
    Py_DECREF(lst);
    if (!r)
        return -1;
    s->sum = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return PyErr_Occurred() ? -1 : 0;
}

static PyObject *Monitor_update(Monitor *s, PyObject *arg)
{
    if (!s->verdicts) {
        PyErr_SetString(PyExc_TypeError, "Monitor: not initialised");
        return NULL;
    }
    double x;
    if (PyFloat_CheckExact(arg)) {
        x = PyFloat_AS_DOUBLE(arg);
    } else {            /* float(value), as update_python converts it */
        PyObject *f = PyNumber_Float(arg);
        if (f == NULL)
            return NULL;
        x = PyFloat_AS_DOUBLE(f);
        Py_DECREF(f);
    }
    if (!isfinite(x)) {
        s->nonfinite++;
        return verdict_str(s);
    }
    s->n++;
    long long n = s->n, i = n - 1;
    ext_push(&s->frozen, i, x);
    if (s->flat_samples)
        ext_push(&s->flat, i, x);
    int raw = OK;
    if (s->has_range && (x < s->lo || x > s->hi)) {
        raw = OUT_OF_RANGE;
    } else if (s->flat_samples) {
        double ax = fabs(x);
        if (ax >= s->rail_at || (ax >= s->flat_at && ext_flat(&s->flat, n, s->lsb, s->rtol)))
            raw = RAIL;
    }
    int ready = n >= s->frozen_samples;
    if (raw == OK && ready && ext_flat(&s->frozen, n, s->lsb, s->rtol))
        raw = FROZEN;
    if (s->noise_window) {
        if (n >= 3) {
            double d = (x - 2.0 * s->x1) + s->x2;
            double q = d * d;
            if (q > s->clip)
                q = s->clip;
            if (s->qlen == s->noise_window) {      /* full: the oldest leaves */
                double old = s->q[s->qhead];
                s->q[s->qhead] = q;
                s->qhead = (s->qhead + 1) % s->noise_window;
                s->sum = s->sum + (q - old);
            } else {
                s->q[(s->qhead + s->qlen) % s->noise_window] = q;
                s->qlen++;
                s->sum = s->sum + (q - 0.0);
            }
            s->m++;
            if (s->m % s->noise_window == 0 && resync(s) < 0)
                return NULL;
        }
        s->x2 = s->x1;
        s->x1 = x;
        if (s->m >= s->noise_window) {
            if (raw == OK) {
                if (s->sum > s->s_hi)
                    raw = NOISE_HIGH;
                else if (s->sum < s->s_lo)
                    raw = NOISE_LOW;
            }
        } else {
            ready = 0;
        }
    }
    if (raw == OK && !ready)
        raw = WARMUP;
    if (raw == s->raw) {
        s->run++;
    } else {
        s->raw = raw;
        s->run = 1;
    }
    if (s->run >= s->repeat)
        s->code = raw;
    return verdict_str(s);
}

static PyObject *Monitor_reset(Monitor *s, PyObject *Py_UNUSED(ignored))
{
    clear_state(s);
    Py_RETURN_NONE;
}

static PyMethodDef Monitor_methods[] = {
    {"update", (PyCFunction)Monitor_update, METH_O,
     "update(x) -> verdict after the sample (non-finite: counted, ignored)"},
    {"reset", (PyCFunction)Monitor_reset, METH_NOARGS, "forget the history: WARMUP again"},
    {NULL, NULL, 0, NULL}};

static PyMemberDef Monitor_members[] = {
    {"code", T_INT, offsetof(Monitor, code), READONLY, "current verdict index"},
    {"nonfinite", T_LONGLONG, offsetof(Monitor, nonfinite), READONLY,
     "non-finite samples ignored"},
    {"n", T_LONGLONG, offsetof(Monitor, n), READONLY, "finite samples since the reset"},
    {"m", T_LONGLONG, offsetof(Monitor, m), READONLY, "second differences since the reset"},
    {"sum", T_DOUBLE, offsetof(Monitor, sum), READONLY, "window sum of the clipped d^2"},
    {NULL, 0, 0, 0, NULL}};

static PyTypeObject MonitorType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "spacecraft_fdi.native._monitorc.Monitor",
    .tp_basicsize = sizeof(Monitor),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Native streaming channel monitor (see monitors.py).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Monitor_init,
    .tp_dealloc = (destructor)Monitor_dealloc,
    .tp_methods = Monitor_methods,
    .tp_members = Monitor_members,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_monitorc", "Native streaming channel monitor (see monitors.py).",
    -1, NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__monitorc(void)
{
    if (PyType_Ready(&MonitorType) < 0)
        return NULL;
    PyObject *math = PyImport_ImportModule("math");
    if (!math)
        return NULL;
    fsum_fn = PyObject_GetAttrString(math, "fsum");
    Py_DECREF(math);
    if (!fsum_fn)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m)
        return NULL;
    Py_INCREF(&MonitorType);
    if (PyModule_AddObject(m, "Monitor", (PyObject *)&MonitorType) < 0) {
        Py_DECREF(&MonitorType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
