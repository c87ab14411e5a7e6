/* Native SVF tick of a residual bank (spacecraft_fdi.residuals.compile.ResidualStream).
 *
 * The same arithmetic as compile.py's generated Python update (_svf_update), operation for
 * operation and in the same order, without multiply-add contraction (setup.py builds it with
 * -ffp-contract=off), so both give the same bits (NaN sign and payload aside: a NaN is a
 * NaN in both); test_residuals_compile.py checks it.
 *
 * Svf(order, ad, bd, half, dt): ad the order x order matrix (tuple of tuples of float), bd
 *   (tuple of order floats), half (tuple of bool, one per signal: a held input), dt (s).
 * start(j, value): signal j starts at rest at value (its offset; state, running sum and
 *   previous input zero).
 * update(x) -> list: one tick; x the signal values (a sequence of S floats). Per signal the
 *   input is u = x[j] - off[j]; a held input first becomes its running sum (run += dt * prev,
 *   prev = u, u = run); the state becomes Ad s + Bd u summed left to right; the returned
 *   evaluator arguments are (s0 + off, s1, ...) or, held, (s1 + off, s2, ..., 0).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define MAX_ORDER 16

typedef struct {
    PyObject_HEAD
    int n;                  /* order */
    Py_ssize_t ns;          /* signals */
    double dt;
    double ad[MAX_ORDER * MAX_ORDER], bd[MAX_ORDER];
    double *x, *off, *run, *prev, *tmp;
    unsigned char *half;
} Svf;

static void Svf_free(Svf *s)
{
    PyMem_Free(s->x);
    PyMem_Free(s->off);
    PyMem_Free(s->run);
    PyMem_Free(s->prev);
    PyMem_Free(s->tmp);
    PyMem_Free(s->half);
    s->x = s->off = s->run = s->prev = s->tmp = NULL;
    s->half = NULL;
}

static void Svf_dealloc(Svf *s)
{
    Svf_free(s);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* the n floats of seq into out, read from a private tuple (a __float__ cannot resize what
 * is being read) */
static int floats(PyObject *seq, double *out, Py_ssize_t n, const char *what)
{
    PyObject *f = PySequence_Tuple(seq);
    if (!f)
        return -1;
    if (PyTuple_GET_SIZE(f) != n) {
        PyErr_Format(PyExc_ValueError, "Svf: %s must have %zd entries, got %zd", what, n,
                     PyTuple_GET_SIZE(f));
        Py_DECREF(f);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *v = PyTuple_GET_ITEM(f, i);
        if (PyFloat_CheckExact(v)) {
            out[i] = PyFloat_AS_DOUBLE(v);
            continue;
        }
        PyObject *g = PyNumber_Float(v);    /* float(v), as PySvf converts it */
        if (g == NULL) {
            Py_DECREF(f);
            return -1;
        }
        out[i] = PyFloat_AS_DOUBLE(g);
        Py_DECREF(g);
    }
    Py_DECREF(f);
    return 0;
}

static int Svf_init(Svf *s, PyObject *args, PyObject *kw)
{
    int n;
    double dt;
    PyObject *ad, *bd, *half;
    if (kw && PyDict_Size(kw)) {
        PyErr_SetString(PyExc_TypeError, "Svf() takes positional arguments only");
        return -1;
    }
    if (s->x) {
        PyErr_SetString(PyExc_TypeError, "Svf: already initialised");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "iOOOd", &n, &ad, &bd, &half, &dt))
        return -1;
    s->dt = dt;
    if (n < 2 || n > MAX_ORDER) {
        PyErr_Format(PyExc_ValueError, "Svf: order must be in 2..%d, got %d", MAX_ORDER, n);
        return -1;
    }
    s->n = n;
    PyObject *rows = PySequence_Tuple(ad);
    if (!rows)
        return -1;
    if (PyTuple_GET_SIZE(rows) != n) {
        PyErr_Format(PyExc_ValueError, "Svf: ad must have %d rows, got %zd", n,
                     PyTuple_GET_SIZE(rows));
        Py_DECREF(rows);
        return -1;
    }
    for (int k = 0; k < n; k++) {
        if (floats(PyTuple_GET_ITEM(rows, k), s->ad + k * n, n, "an ad row") < 0) {
            Py_DECREF(rows);
            return -1;
        }
    }
    Py_DECREF(rows);
    if (floats(bd, s->bd, n, "bd") < 0)
        return -1;
    PyObject *h = PySequence_Tuple(half);
    if (!h)
        return -1;
    Py_ssize_t ns = PyTuple_GET_SIZE(h);
    s->ns = ns;
    size_t cells = (size_t)(ns ? ns : 1);
    s->x = PyMem_Calloc(cells * (size_t)n, sizeof(double));
    s->off = PyMem_Calloc(cells, sizeof(double));
    s->run = PyMem_Calloc(cells, sizeof(double));
    s->prev = PyMem_Calloc(cells, sizeof(double));
    s->tmp = PyMem_Calloc(cells, sizeof(double));
    s->half = PyMem_Calloc(cells, 1);
    if (!s->x || !s->off || !s->run || !s->prev || !s->tmp || !s->half) {
        Py_DECREF(h);
        Svf_free(s);
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t j = 0; j < ns; j++) {
        int t = PyObject_IsTrue(PyTuple_GET_ITEM(h, j));
        if (t < 0) {
            Py_DECREF(h);
            Svf_free(s);     /* stay uninitialised */
            return -1;
        }
        s->half[j] = (unsigned char)t;
    }
    Py_DECREF(h);
    return 0;
}

static PyObject *Svf_start(Svf *s, PyObject *args)
{
    Py_ssize_t j;
    double v;
    if (!s->x) {
        PyErr_SetString(PyExc_TypeError, "Svf: not initialised");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "nd", &j, &v))
        return NULL;
    if (j < 0)               /* list indexing, as PySvf.start */
        j += s->ns;
    if (j < 0 || j >= s->ns) {
        PyErr_Format(PyExc_IndexError, "Svf: signal %zd out of range (%zd signals)", j, s->ns);
        return NULL;
    }
    s->off[j] = v;
    for (int k = 0; k < s->n; k++)
        s->x[j * s->n + k] = 0.0;
    s->run[j] = s->prev[j] = 0.0;
    Py_RETURN_NONE;
}

static PyObject *Svf_update(Svf *s, PyObject *xs)
{
    if (!s->x) {
        PyErr_SetString(PyExc_TypeError, "Svf: not initialised");
        return NULL;
    }
    /* read every input before changing any state: a refused x changes nothing */
    if (PyObject_Length(xs) < 0 || floats(xs, s->tmp, s->ns, "x") < 0)   /* len(x), as PySvf */
        return NULL;
    const int n = s->n;
    PyObject *out = PyList_New(s->ns * n);
    if (!out)
        return NULL;
    double nx[MAX_ORDER];
    for (Py_ssize_t j = 0; j < s->ns; j++) {
        double u = s->tmp[j] - s->off[j];
        if (s->half[j]) {
            double r = s->run[j] + s->dt * s->prev[j];
            s->run[j] = r;
            s->prev[j] = u;
            u = r;
        }
        double *st = s->x + j * n;
        for (int k = 0; k < n; k++) {
            const double *a = s->ad + k * n;
            double acc = a[0] * st[0];
            for (int m = 1; m < n; m++)
                acc = acc + a[m] * st[m];
            nx[k] = acc + s->bd[k] * u;
        }
        for (int k = 0; k < n; k++)
            st[k] = nx[k];
        double vals[MAX_ORDER];
        if (s->half[j]) {
            vals[0] = nx[1] + s->off[j];
            for (int k = 1; k < n - 1; k++)
                vals[k] = nx[k + 1];
            vals[n - 1] = 0.0;
        } else {
            vals[0] = nx[0] + s->off[j];
            for (int k = 1; k < n; k++)
                vals[k] = nx[k];
        }
        for (int k = 0; k < n; k++) {
            PyObject *f = PyFloat_FromDouble(vals[k]);
            if (!f) {
                Py_DECREF(out);
                return NULL;
            }
            PyList_SET_ITEM(out, j * n + k, f);
        }
    }
    return out;
}

static PyMethodDef Svf_methods[] = {
    {"start", (PyCFunction)Svf_start, METH_VARARGS,
     "start(j, value): signal j starts at rest at value"},
    {"update", (PyCFunction)Svf_update, METH_O,
     "update(x) -> list: one tick, the evaluator arguments"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject SvfType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "spacecraft_fdi.native._svfc.Svf",
    .tp_basicsize = sizeof(Svf),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Native SVF tick of a residual bank (see compile.py).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Svf_init,
    .tp_dealloc = (destructor)Svf_dealloc,
    .tp_methods = Svf_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_svfc", "Native SVF tick of a residual bank (see compile.py).", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__svfc(void)
{
    if (PyType_Ready(&SvfType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m)
        return NULL;
    Py_INCREF(&SvfType);
    if (PyModule_AddObject(m, "Svf", (PyObject *)&SvfType) < 0) {
        Py_DECREF(&SvfType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
