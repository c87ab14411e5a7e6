/* Native twin of scipy.signal.lfilter for the batch residual filters
 * (spacecraft_fdi.residuals.compile.ResidualBank.batch): one 1-D float64 signal through one
 * IIR filter (b, a), zero initial state.
 *
 * The same arithmetic as scipy's direct form II transposed (_linear_filter, its double
 * loop), operation for operation and in the same order, without multiply-add contraction
 * (setup.py builds it with -ffp-contract=off), so both give the same bits (a NaN is a NaN in
 * both): b and a are zero-padded to one length and divided by a[0] first; per sample
 *     y    = z[0] + b[0] * x
 *     z[i] = z[i + 1] + x * b[i + 1] - y * a[i + 1]     (i < n - 2)
 *     z[n - 2] = x * b[n - 1] - y * a[n - 1]
 * (n the padded length). A filter with a single denominator coefficient (FIR), which scipy
 * computes by convolution instead, is refused here: the caller keeps scipy for it.
 *
 * lfilter(b, a, x, y) -> None: b and a tuples of floats (a[0] != 0), x a C-contiguous buffer
 * of doubles, y a writable C-contiguous buffer of doubles of x's length.
 * test/native/test_native_parity.py checks it against scipy.signal.lfilter.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define MAX_TAPS 64

static int coefficients(PyObject *seq, double *out, Py_ssize_t *n, const char *what)
{
    PyObject *t = PySequence_Tuple(seq);
    if (!t)
        return -1;
    Py_ssize_t k = PyTuple_GET_SIZE(t);
    if (k < 1 || k > MAX_TAPS) {
        PyErr_Format(PyExc_ValueError, "lfilter: %s must have 1 to %d coefficients, got %zd",
                     what, MAX_TAPS, k);
        Py_DECREF(t);
        return -1;
    }
    for (Py_ssize_t i = 0; i < k; i++) {
        double v = PyFloat_AsDouble(PyTuple_GET_ITEM(t, i));
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(t);
            return -1;
        }
        out[i] = v;
    }
    *n = k;
    Py_DECREF(t);
    return 0;
}

static PyObject *lfilter(PyObject *self, PyObject *args)
{
    PyObject *bo, *ao;
    Py_buffer x, y;
    double b[MAX_TAPS] = {0}, a[MAX_TAPS] = {0}, z[MAX_TAPS] = {0};
    Py_ssize_t nb = 0, na = 0;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOy*w*", &bo, &ao, &x, &y))
        return NULL;
    PyObject *result = NULL;
    if (coefficients(bo, b, &nb, "b") < 0 || coefficients(ao, a, &na, "a") < 0)
        goto done;
    if (na < 2) {
        PyErr_SetString(PyExc_ValueError, "lfilter: a FIR filter (one denominator "
                        "coefficient) is scipy's convolution, not this recursion");
        goto done;
    }
    if (a[0] == 0.0) {
        PyErr_SetString(PyExc_ValueError, "lfilter: a[0] must not be zero");
        goto done;
    }
    if (x.len % (Py_ssize_t)sizeof(double) || y.len != x.len) {
        PyErr_SetString(PyExc_ValueError, "lfilter: x and y must be float64 buffers of one "
                        "length");
        goto done;
    }
    Py_ssize_t n = nb > na ? nb : na;      /* the shorter one zero-padded, as scipy does */
    double a0 = a[0];
    for (Py_ssize_t i = 0; i < n; i++) {
        b[i] = b[i] / a0;
        a[i] = a[i] / a0;
    }
    const double *xs = (const double *)x.buf;
    double *ys = (double *)y.buf;
    Py_ssize_t len = x.len / (Py_ssize_t)sizeof(double);
    for (Py_ssize_t k = 0; k < len; k++) {
        double xn = xs[k];
        double yn = z[0] + b[0] * xn;
        Py_ssize_t i = 0;
        for (; i < n - 2; i++)
            z[i] = z[i + 1] + xn * b[i + 1] - yn * a[i + 1];
        z[i] = xn * b[i + 1] - yn * a[i + 1];
        ys[k] = yn;
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    PyBuffer_Release(&x);
    PyBuffer_Release(&y);
    return result;
}

static PyMethodDef methods[] = {
    {"lfilter", lfilter, METH_VARARGS,
     "lfilter(b, a, x, y) -> None: y = scipy.signal.lfilter(b, a, x), zero initial state "
     "(x, y float64 buffers)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_lfilterc",
    "Native twin of scipy.signal.lfilter for the batch residual filters (see compile.py).",
    -1, methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__lfilterc(void) { return PyModule_Create(&module); }
