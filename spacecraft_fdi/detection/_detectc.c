/* Native per-tick steps of the residual tests (spacecraft_fdi.detection.persistence and
 * .sequential), over the same Python state.
 *
 * Both functions read and write the Python lists that hold the state (the Python objects
 * keep them as attributes; nothing moves into C), with the same tests in the same order as
 * the Python methods they stand in for, so the states, counters and sums are the same
 * (test_detection_persistence.py compares them tick by tick). The one floating-point
 * operation, the block sum, is a plain addition of the same doubles.
 *
 * persistence(values, thresholds, stale, invalid, on_count, off_count, active, on, off, latch,
 *             states) -> list: Persistence.step_python; stale/invalid None or sequences of
 *   bools; on_count/off_count lists of ints and active a list of bools, updated in place;
 *   states the 5-tuple (OK, PENDING, FAULT, STALE, INVALID) of the objects returned.
 * sequential(tick, values, valid, block_ticks, block, total, count, bad, close) -> None: the
 *   accumulation loop of SequentialTest.step; block_ticks a list of ints (0: no test for
 *   that residual), block/total/count/bad lists updated in place, close(i) called (Python)
 *   before a residual's block changes when it had one.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

static int truth(PyObject *seq, Py_ssize_t i)
{
    PyObject *v = PySequence_GetItem(seq, i);
    if (!v)
        return -1;
    int t = PyObject_IsTrue(v);
    Py_DECREF(v);
    return t;
}

static int item_double(PyObject *seq, Py_ssize_t i, double *out)
{
    PyObject *v = PySequence_GetItem(seq, i);
    if (!v)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int item_ll(PyObject *list, Py_ssize_t i, long long *out)
{
    *out = PyLong_AsLongLong(PyList_GET_ITEM(list, i));
    return (*out == -1 && PyErr_Occurred()) ? -1 : 0;
}

static int set_ll(PyObject *list, Py_ssize_t i, long long v)
{
    PyObject *o = PyLong_FromLongLong(v);
    if (!o)
        return -1;
    return PyList_SetItem(list, i, o);      /* steals o */
}

static int set_bool(PyObject *list, Py_ssize_t i, int v)
{
    PyObject *o = v ? Py_True : Py_False;
    Py_INCREF(o);
    return PyList_SetItem(list, i, o);
}

static int check_lists(Py_ssize_t n, PyObject **lists, int k)
{
    for (int j = 0; j < k; j++) {
        if (!PyList_Check(lists[j]) || PyList_GET_SIZE(lists[j]) != n) {
            PyErr_Format(PyExc_ValueError, "state lists must be lists of %zd entries", n);
            return -1;
        }
    }
    return 0;
}

static PyObject *persistence(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *values, *thresholds, *stale, *invalid, *on_count, *off_count, *active, *states;
    long long on, off;
    int latch;
    if (!PyArg_ParseTuple(args, "OOOOOOOLLpO!", &values, &thresholds, &stale, &invalid,
                          &on_count, &off_count, &active, &on, &off, &latch, &PyTuple_Type,
                          &states))
        return NULL;
    if (PyTuple_GET_SIZE(states) != 5) {
        PyErr_SetString(PyExc_ValueError, "persistence: states must be a 5-tuple");
        return NULL;
    }
    Py_ssize_t n = PySequence_Length(values);
    if (n < 0)
        return NULL;
    PyObject *lists[3] = {on_count, off_count, active};
    if (check_lists(n, lists, 3) < 0 || PySequence_Length(thresholds) < n)
        return PyErr_Occurred() ? NULL
                                : (PyErr_SetString(PyExc_ValueError,
                                                   "persistence: too few thresholds"), NULL);
    if ((stale != Py_None && PySequence_Length(stale) < n) ||
        (invalid != Py_None && PySequence_Length(invalid) < n)) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "persistence: too few stale/invalid flags");
        return NULL;
    }
    PyObject *out = PyList_New(n);
    if (!out)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        int st = 0;
        if (stale != Py_None && (st = truth(stale, i)) < 0)
            goto fail;
        if (st) {
            PyObject *s = PyTuple_GET_ITEM(states, 3);
            Py_INCREF(s);
            PyList_SET_ITEM(out, i, s);
            continue;
        }
        if (invalid != Py_None && (st = truth(invalid, i)) < 0)
            goto fail;
        if (st) {
            PyObject *s = PyTuple_GET_ITEM(states, 4);
            Py_INCREF(s);
            PyList_SET_ITEM(out, i, s);
            continue;
        }
        double v, thr;
        long long c_on, c_off;
        if (item_double(values, i, &v) < 0 || item_double(thresholds, i, &thr) < 0 ||
            item_ll(on_count, i, &c_on) < 0 || item_ll(off_count, i, &c_off) < 0)
            goto fail;
        int act = PyObject_IsTrue(PyList_GET_ITEM(active, i));
        if (act < 0)
            goto fail;
        if (fabs(v) > thr) {
            c_on += 1;
            if (set_ll(on_count, i, c_on) < 0 || set_ll(off_count, i, 0) < 0)
                goto fail;
            if (c_on >= on && !act) {
                act = 1;
                if (set_bool(active, i, 1) < 0)
                    goto fail;
            }
        } else {
            if (c_on) {
                c_on = 0;
                if (set_ll(on_count, i, 0) < 0)
                    goto fail;
            }
            c_off += 1;
            if (set_ll(off_count, i, c_off) < 0)
                goto fail;
            if (act && !latch && c_off >= off) {
                act = 0;
                if (set_bool(active, i, 0) < 0)
                    goto fail;
            }
        }
        PyObject *s = PyTuple_GET_ITEM(states, act ? 2 : (c_on > 0 ? 1 : 0));
        Py_INCREF(s);
        PyList_SET_ITEM(out, i, s);
    }
    return out;
fail:
    Py_DECREF(out);
    return NULL;
}

static long long floor_div(long long a, long long b)
{
    long long q = a / b;
    if ((a % b != 0) && ((a < 0) != (b < 0)))
        q -= 1;
    return q;
}

static PyObject *sequential(PyObject *self, PyObject *args)
{
    (void)self;
    long long tick;
    PyObject *values, *valid, *block_ticks, *block, *total, *count, *bad, *close;
    if (!PyArg_ParseTuple(args, "LOOOOOOOO", &tick, &values, &valid, &block_ticks, &block,
                          &total, &count, &bad, &close))
        return NULL;
    Py_ssize_t n = PyList_Check(block_ticks) ? PyList_GET_SIZE(block_ticks) : -1;
    PyObject *lists[5] = {block_ticks, block, total, count, bad};
    if (n < 0 || check_lists(n, lists, 5) < 0) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "sequential: block_ticks must be a list");
        return NULL;
    }
    if (PySequence_Length(values) < n || PySequence_Length(valid) < n) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "sequential: too few values or valid flags");
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        long long bt;
        if (item_ll(block_ticks, i, &bt) < 0)
            return NULL;
        if (bt <= 0)
            continue;
        long long blk = floor_div(tick, bt);
        PyObject *cur = PyList_GET_ITEM(block, i);
        int same = 0;
        if (cur != Py_None) {
            long long c;
            if (item_ll(block, i, &c) < 0)
                return NULL;
            same = c == blk;
        }
        if (!same) {
            if (cur != Py_None) {
                PyObject *r = PyObject_CallFunction(close, "n", i);
                if (!r)
                    return NULL;
                Py_DECREF(r);
            }
            PyObject *z = PyFloat_FromDouble(0.0);
            if (set_ll(block, i, blk) < 0 || !z || PyList_SetItem(total, i, z) < 0 ||
                set_ll(count, i, 0) < 0 || set_bool(bad, i, 0) < 0)
                return NULL;
        }
        int ok = truth(valid, i);
        if (ok < 0)
            return NULL;
        if (ok) {
            double v;
            if (item_double(values, i, &v) < 0)
                return NULL;
            if (isfinite(v)) {
                double s;
                long long c;
                s = PyFloat_AsDouble(PyList_GET_ITEM(total, i));
                if ((s == -1.0 && PyErr_Occurred()) || item_ll(count, i, &c) < 0)
                    return NULL;
                PyObject *f = PyFloat_FromDouble(s + v);
                if (!f || PyList_SetItem(total, i, f) < 0 || set_ll(count, i, c + 1) < 0)
                    return NULL;
                continue;
            }
        }
        if (set_bool(bad, i, 1) < 0)
            return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"persistence", persistence, METH_VARARGS,
     "persistence(values, thresholds, stale, invalid, on_count, off_count, active, on, off, "
     "latch, states) -> list of states (Persistence.step_python)"},
    {"sequential", sequential, METH_VARARGS,
     "sequential(tick, values, valid, block_ticks, block, total, count, bad, close) -> None "
     "(the accumulation loop of SequentialTest.step)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_detectc",
    "Native per-tick steps of the residual tests (see persistence.py, sequential.py).", -1,
    methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__detectc(void) { return PyModule_Create(&module); }
