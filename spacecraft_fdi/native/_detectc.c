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
#include <limits.h>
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

/* list[i] as a new reference, IndexError as list[i] (Python code run by the loop -- __float__,
 * __getitem__, __bool__, close() -- may have resized the list since it was checked) */
static PyObject *list_item(PyObject *list, Py_ssize_t i)
{
    PyObject *o = PyList_GetItem(list, i);
    Py_XINCREF(o);
    return o;
}

static int item_ll(PyObject *list, Py_ssize_t i, long long *out)
{
    PyObject *o = list_item(list, i);
    if (!o)
        return -1;
    *out = PyLong_AsLongLong(o);
    Py_DECREF(o);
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

/* abs(values[i]) > thresholds[i] as Python evaluates it (abs first, then the threshold, then
 * the comparison of the objects: ints beyond 2**53, float32, complex...); doubles only for
 * two exact floats. 1, 0, -1 (error set) */
static int exceeds(PyObject *values, PyObject *thresholds, Py_ssize_t i)
{
    PyObject *v = PySequence_GetItem(values, i);
    if (!v)
        return -1;
    PyObject *thr0 = PyFloat_CheckExact(v) ? PySequence_GetItem(thresholds, i) : NULL;
    if (thr0 != NULL && PyFloat_CheckExact(thr0)) {   /* the core's case: two exact floats */
        int hit = fabs(PyFloat_AS_DOUBLE(v)) > PyFloat_AS_DOUBLE(thr0);
        Py_DECREF(v);
        Py_DECREF(thr0);
        return hit;
    }
    Py_XDECREF(thr0);
    if (PyErr_Occurred()) {
        Py_DECREF(v);
        return -1;
    }
    PyObject *a = PyNumber_Absolute(v);
    Py_DECREF(v);
    if (!a)
        return -1;
    PyObject *thr = PySequence_GetItem(thresholds, i);
    if (!thr) {
        Py_DECREF(a);
        return -1;
    }
    int r = PyFloat_CheckExact(a) && PyFloat_CheckExact(thr)
                ? PyFloat_AS_DOUBLE(a) > PyFloat_AS_DOUBLE(thr)
                : PyObject_RichCompareBool(a, thr, Py_GT);
    Py_DECREF(a);
    Py_DECREF(thr);
    return r;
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
        long long c_on, c_off;
        int hit = exceeds(values, thresholds, i);
        if (hit < 0 || item_ll(on_count, i, &c_on) < 0)
            goto fail;
        PyObject *a = list_item(active, i);
        if (!a)
            goto fail;
        int act = PyObject_IsTrue(a);
        Py_DECREF(a);
        if (act < 0)
            goto fail;
        if (hit) {
            if (c_on == LLONG_MAX) {
                PyErr_SetString(PyExc_OverflowError, "persistence: counter overflow");
                goto fail;
            }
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
            if (item_ll(off_count, i, &c_off) < 0)
                goto fail;
            if (c_off == LLONG_MAX) {
                PyErr_SetString(PyExc_OverflowError, "persistence: counter overflow");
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
        PyObject *cur = PyList_GetItem(block, i);   /* borrowed; only compared with None */
        if (!cur)
            return NULL;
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
            if (set_ll(block, i, blk) < 0)
                return NULL;
            PyObject *z = PyFloat_FromDouble(0.0);
            if (!z || PyList_SetItem(total, i, z) < 0 ||     /* SetItem steals z, even failing */
                set_ll(count, i, 0) < 0 || set_bool(bad, i, 0) < 0)
                return NULL;
        }
        int ok = truth(valid, i);
        if (ok < 0)
            return NULL;
        if (ok) {
            PyObject *vo = PySequence_GetItem(values, i);
            if (!vo)
                return NULL;
            double v = PyFloat_AsDouble(vo);            /* math.isfinite(v) converts so */
            if (v == -1.0 && PyErr_Occurred()) {
                Py_DECREF(vo);
                return NULL;
            }
            if (isfinite(v)) {
                long long c;
                PyObject *t = list_item(total, i), *f = NULL;
                if (t && PyFloat_CheckExact(t) && PyFloat_CheckExact(vo))
                    f = PyFloat_FromDouble(PyFloat_AS_DOUBLE(t) + v);
                else if (t)                             /* total[i] += v, Python's types */
                    f = PyNumber_InPlaceAdd(t, vo);
                Py_XDECREF(t);
                Py_DECREF(vo);
                if (!f || PyList_SetItem(total, i, f) < 0 || item_ll(count, i, &c) < 0)
                    return NULL;
                if (c == LLONG_MAX) {
                    PyErr_SetString(PyExc_OverflowError, "sequential: counter overflow");
                    return NULL;
                }
                if (set_ll(count, i, c + 1) < 0)
                    return NULL;
                continue;
            }
            Py_DECREF(vo);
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
