/* Native MCAP chunk record scan of the bag reader (spacecraft_fdi.bag.reader).
 *
 * Twin of reader.py's _chunk_messages_python, the loop over a decompressed chunk's records
 * (opcode u8, length u64 little-endian, body): for each Message record on a wanted channel it
 * appends the same row (log_time an int, then the wanted entry's topic, type name and schema
 * objects themselves, and the data as the slice recs[start + 22:end of record], empty when
 * the record is shorter than its 22-byte header), in the same order, to the same list; a
 * channel in neither wanted nor bad that known (a set) lacks returns False; Schema and
 * Channel records go to registry.add(op, body) when a registry is given, at the same point
 * of the scan (it fills wanted and bad, which are looked up afresh at every message); the
 * result is whether the last record ends exactly at the end of the buffer.
 *
 * What the scan does not do itself it leaves to the Python loop at the record where it
 * happens: a header cut short (the Python loop raises struct.error, with the struct
 * module's own message), a message on a bad channel (the Python loop calls _check, which
 * raises BagError), a wanted entry that is not a tuple of at least 3 items. It then returns
 * that record's offset, with every row and registry call before it already done, and
 * reader.py runs the Python loop from there: together they do what the Python loop alone
 * does (test_bag_mcap_native.py compares the two on real bags and on thousands of damaged
 * chunks). An argument of another type than the ones below gets 0 (the Python loop does it
 * all).
 *
 * chunk_messages(recs, wanted, bad, known, rows, registry) -> True | False | int
 *   recs: bytes, bytearray or a 1-D C-contiguous memoryview of format "B" (the data slices
 *   are then the object's own slices: bytearray, memoryview); wanted, bad: dicts; known:
 *   None or a set/frozenset; rows: a list; registry: None or an object with add(op, body).
 *   A bytearray or memoryview is held exported during the scan (a registry that resizes it
 *   gets BufferError where the Python loop would go on; ours never touches it).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

typedef uint64_t u64;

enum { OP_SCHEMA = 0x03, OP_CHANNEL = 0x04, OP_MESSAGE = 0x05 };
enum { RECORD_HEAD = 9, MESSAGE_HEAD = 22 };   /* opcode + length; channel, seq, 2 times */

static PyObject *str_add;   /* "add" */

static inline u64 u64_at(const unsigned char *p)
{
    u64 v = 0;
    for (int i = 7; i >= 0; i--)
        v = v << 8 | p[i];
    return v;
}

static inline unsigned u16_at(const unsigned char *p)
{
    return (unsigned)p[0] | (unsigned)p[1] << 8;
}

typedef struct {
    PyObject *obj;        /* recs (borrowed) */
    const unsigned char *p;
    Py_ssize_t size;
    int is_bytes;         /* slices with PyBytes_FromStringAndSize, else obj[a:b] */
    Py_buffer view;
    int release;
} Recs;

/* 1: r holds the records, 0: not a type the scan takes (no error set), -1: error set */
static int recs_get(PyObject *obj, Recs *r)
{
    r->obj = obj;
    r->release = 0;
    r->is_bytes = 0;
    if (PyBytes_CheckExact(obj)) {
        r->p = (const unsigned char *)PyBytes_AS_STRING(obj);
        r->size = PyBytes_GET_SIZE(obj);
        r->is_bytes = 1;
        return 1;
    }
    if (!PyByteArray_CheckExact(obj) && !PyMemoryView_Check(obj))
        return 0;
    if (PyObject_GetBuffer(obj, &r->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        PyErr_Clear();   /* released, not contiguous...: the Python loop says what it says */
        return 0;
    }
    r->release = 1;
    /* indexing must give the byte as an int and len() the byte count, as on bytes */
    if (r->view.ndim != 1 || r->view.itemsize != 1
            || (r->view.format != NULL && strcmp(r->view.format, "B") != 0)) {
        PyBuffer_Release(&r->view);
        r->release = 0;
        return 0;
    }
    r->p = (const unsigned char *)r->view.buf;
    r->size = r->view.len;
    return 1;
}

/* recs[a:b] (0 <= a, b <= size; a > b: empty), a new reference or NULL */
static PyObject *recs_slice(const Recs *r, Py_ssize_t a, Py_ssize_t b)
{
    if (r->is_bytes)
        return PyBytes_FromStringAndSize((const char *)r->p + a, b > a ? b - a : 0);
    return PySequence_GetSlice(r->obj, a, b);
}

/* rows.append((log_time, item[0], item[1], recs[a:b], item[2])); 0 or -1 (error set) */
static int append_row(PyObject *rows, PyObject *item, u64 log_time, const Recs *r,
                      Py_ssize_t a, Py_ssize_t b)
{
    PyObject *t = PyTuple_New(5);
    if (t == NULL)
        return -1;
    PyObject *lt = PyLong_FromUnsignedLongLong(log_time);
    if (lt == NULL) {
        Py_DECREF(t);
        return -1;
    }
    PyTuple_SET_ITEM(t, 0, lt);
    PyObject *data = recs_slice(r, a, b);
    if (data == NULL) {
        Py_DECREF(t);
        return -1;
    }
    PyTuple_SET_ITEM(t, 3, data);
    PyTuple_SET_ITEM(t, 1, Py_NewRef(PyTuple_GET_ITEM(item, 0)));
    PyTuple_SET_ITEM(t, 2, Py_NewRef(PyTuple_GET_ITEM(item, 1)));
    PyTuple_SET_ITEM(t, 4, Py_NewRef(PyTuple_GET_ITEM(item, 2)));
    int rc = PyList_Append(rows, t);
    Py_DECREF(t);
    return rc;
}

/* registry.add(op, recs[a:b]); 0 or -1 (error set) */
static int registry_add(PyObject *registry, int op, const Recs *r, Py_ssize_t a, Py_ssize_t b)
{
    PyObject *opobj = PyLong_FromLong(op);
    if (opobj == NULL)
        return -1;
    PyObject *body = recs_slice(r, a, b);
    if (body == NULL) {
        Py_DECREF(opobj);
        return -1;
    }
    PyObject *res = PyObject_CallMethodObjArgs(registry, str_add, opobj, body, NULL);
    Py_DECREF(opobj);
    Py_DECREF(body);
    if (res == NULL)
        return -1;
    Py_DECREF(res);
    return 0;
}

/* d.get(key) of a dict as a new reference in *item (NULL: absent); 0 or -1 (error set) */
static int dict_get(PyObject *d, PyObject *key, PyObject **item)
{
#if PY_VERSION_HEX >= 0x030D0000
    return PyDict_GetItemRef(d, key, item) < 0 ? -1 : 0;
#else
    *item = PyDict_GetItemWithError(d, key);
    if (*item == NULL)
        return PyErr_Occurred() ? -1 : 0;
    Py_INCREF(*item);
    return 0;
#endif
}

enum { DONE_TRUE, DONE_FALSE, RESUME, FAILED };

/* the scan; RESUME sets *resume to the record the Python loop takes over at */
static int scan(const Recs *r, PyObject *wanted, PyObject *bad, PyObject *known,
                PyObject *rows, PyObject *registry, Py_ssize_t *resume)
{
    const unsigned char *p = r->p;
    const Py_ssize_t end = r->size;
    Py_ssize_t pos = 0;
    while (pos < end) {
        if (end - pos < RECORD_HEAD) {   /* unpack_from of the length raises */
            *resume = pos;
            return RESUME;
        }
        const int op = p[pos];
        const u64 length = u64_at(p + pos + 1);
        const Py_ssize_t start = pos + RECORD_HEAD;
        /* the record's end, clamped as a slice clamps it; past: it lies beyond the buffer
         * (the Python loop's pos then exceeds end, the loop stops, the result is False) */
        const int past = length > (u64)(end - start);
        const Py_ssize_t stop = past ? end : start + (Py_ssize_t)length;
        if (op == OP_MESSAGE) {
            if (end - start < MESSAGE_HEAD) {   /* unpack_from of the header raises */
                *resume = pos;
                return RESUME;
            }
            PyObject *cid = PyLong_FromLong((long)u16_at(p + start));
            if (cid == NULL)
                return FAILED;
            PyObject *item;   /* wanted.get(cid), a new reference */
            if (dict_get(wanted, cid, &item) < 0) {
                Py_DECREF(cid);
                return FAILED;
            }
            if (item == Py_None)
                Py_CLEAR(item);
            if (item != NULL) {
                if (!PyTuple_CheckExact(item) || PyTuple_GET_SIZE(item) < 3) {
                    Py_DECREF(item);
                    Py_DECREF(cid);
                    *resume = pos;
                    return RESUME;
                }
                Py_DECREF(cid);
                int rc = append_row(rows, item, u64_at(p + start + 6), r,
                                    start + MESSAGE_HEAD, stop);
                Py_DECREF(item);
                if (rc < 0)
                    return FAILED;
            } else {
                int in_bad = PyDict_Contains(bad, cid);
                int unknown = 0;
                if (in_bad == 0 && known != Py_None) {
                    int in_known = PySet_Contains(known, cid);
                    unknown = in_known == 0;
                    if (in_known < 0)
                        in_bad = -1;
                }
                Py_DECREF(cid);
                if (in_bad < 0)
                    return FAILED;
                if (in_bad) {   /* _check(path, *bad[cid]): the Python loop calls it */
                    *resume = pos;
                    return RESUME;
                }
                if (unknown)
                    return DONE_FALSE;
            }
        } else if (registry != Py_None && (op == OP_SCHEMA || op == OP_CHANNEL)) {
            if (registry_add(registry, op, r, start, stop) < 0)
                return FAILED;
        }
        if (past)
            return DONE_FALSE;
        pos = stop;
    }
    return DONE_TRUE;   /* pos == end: the loop stops at end exactly unless past */
}

static PyObject *chunk_messages(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *recs, *wanted, *bad, *known, *rows, *registry;
    if (!PyArg_ParseTuple(args, "OOOOOO:chunk_messages", &recs, &wanted, &bad, &known, &rows,
                          &registry))
        return NULL;
    if (!PyDict_CheckExact(wanted) || !PyDict_CheckExact(bad) || !PyList_CheckExact(rows)
            || (known != Py_None && !PyAnySet_CheckExact(known)))
        return PyLong_FromLong(0);
    Recs r;
    int got = recs_get(recs, &r);
    if (got <= 0)
        return got < 0 ? NULL : PyLong_FromLong(0);
    Py_ssize_t resume = 0;
    int rc = scan(&r, wanted, bad, known, rows, registry, &resume);
    if (r.release)
        PyBuffer_Release(&r.view);
    switch (rc) {
    case DONE_TRUE:
        Py_RETURN_TRUE;
    case DONE_FALSE:
        Py_RETURN_FALSE;
    case RESUME:
        return PyLong_FromSsize_t(resume);
    default:
        return NULL;
    }
}

static PyMethodDef methods[] = {
    {"chunk_messages", chunk_messages, METH_VARARGS,
     "chunk_messages(recs, wanted, bad, known, rows, registry) -> True | False | offset: "
     "the rows of one chunk's records (reader._chunk_messages_python's twin); an int: the "
     "record the Python loop goes on from"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_mcapc", "Native MCAP chunk record scan (see reader.py).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__mcapc(void)
{
    if (str_add == NULL) {
        str_add = PyUnicode_InternFromString("add");
        if (str_add == NULL)
            return NULL;
    }
    return PyModule_Create(&module);
}
