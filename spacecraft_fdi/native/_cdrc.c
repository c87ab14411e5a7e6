/* Native raw-CDR decoders of the replay's hot message types (spacecraft_fdi.bag.cdr).
 *
 * Twins of cdr.py's decode_header, decode_vector3_stamped, decode_imu_angular_velocity and
 * decode_joint_state (kept there as decode_*_python): the same checks in the same order on
 * little-endian CDR (XCDR1, body offsets counted from byte 4), the same values and Python
 * types (sec an int32, nanosec a uint32, strings strict UTF-8 without NUL, float64 as the
 * struct module reads them, tuples), and None in the same cases (other encapsulation, a
 * string of length 0, past the end, without its NUL terminator, with a NUL inside or not
 * UTF-8, a joint name repeated, a sequence past the end, bytes left over);
 * test_bag_cdr_native.py fuzzes both.
 * cdr.py's joint-names memo is a speed trick of the Python decoder only (its results equal a
 * decode without it): the names are decoded here every time and the memo is not touched.
 *
 * decode_header(data) -> (sec, nanosec, frame_id, end offset) | None
 * decode_vector3_stamped(data) -> (sec, nanosec, x, y, z) | None
 * decode_imu_angular_velocity(data) -> (sec, nanosec, wx, wy, wz) | None
 * decode_joint_state(data) -> (sec, nanosec, names, position, velocity, effort) | None
 *   data: bytes or any C-contiguous buffer (bytearray, memoryview...), read as its bytes.
 *   An object without the buffer protocol gets what the Python code gives it: None when it
 *   has a length below 17 or its [:4] is not the encapsulation header (str, list...), the
 *   error of len() (TypeError for None, int...), else TypeError.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

typedef uint64_t u64;

static const unsigned char ENCAPSULATION[4] = {0x00, 0x01, 0x00, 0x00};
static PyObject *encapsulation;   /* the bytes b"\x00\x01\x00\x00" (non-buffer objects) */

static inline uint32_t u32_at(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static inline double f64_at(const unsigned char *p)
{
    u64 u = (u64)u32_at(p) | (u64)u32_at(p + 4) << 32;
    double d;
    memcpy(&d, &u, sizeof d);   /* IEEE 754 binary64, as struct "<d" on every CPython host */
    return d;
}

/* pos + (-(pos - 4) % align) (Python's modulo; pos >= 4, align a power of two) */
static inline u64 align_to(u64 pos, u64 align)
{
    return pos + ((align - ((pos - 4) & (align - 1))) & (align - 1));
}

typedef struct {
    Py_buffer view;
    const unsigned char *p;
    u64 size;
    int release;
} Buf;

/* Python's answer for an object without a (C-contiguous) buffer: 0 None, -1 error set. */
static int not_bytes(PyObject *obj)
{
    Py_ssize_t n = PyObject_Length(obj);
    if (n < 0)
        return -1;
    if (n < 17)
        return 0;
    PyObject *stop = PyLong_FromLong(4), *sl, *head;
    if (stop == NULL)
        return -1;
    sl = PySlice_New(NULL, stop, NULL);
    Py_DECREF(stop);
    if (sl == NULL)
        return -1;
    head = PyObject_GetItem(obj, sl);
    Py_DECREF(sl);
    if (head == NULL)
        return -1;
    int ne = PyObject_RichCompareBool(head, encapsulation, Py_NE);
    Py_DECREF(head);
    if (ne < 0)
        return -1;
    if (ne)
        return 0;
    PyErr_Format(PyExc_TypeError, "a C-contiguous bytes-like object is required, not '%.200s'",
                 Py_TYPE(obj)->tp_name);
    return -1;
}

/* 1: b holds the bytes (release with buf_release), 0: the result is None, -1: error set */
static int buf_get(PyObject *obj, Buf *b)
{
    b->release = 0;
    if (PyBytes_CheckExact(obj)) {
        b->p = (const unsigned char *)PyBytes_AS_STRING(obj);
        b->size = (u64)PyBytes_GET_SIZE(obj);
        return 1;
    }
    if (PyObject_CheckBuffer(obj)) {
        if (PyObject_GetBuffer(obj, &b->view, PyBUF_SIMPLE) == 0) {
            b->p = (const unsigned char *)b->view.buf;
            b->size = (u64)b->view.len;
            b->release = 1;
            return 1;
        }
        if (!PyErr_ExceptionMatches(PyExc_BufferError))
            return -1;
        PyErr_Clear();   /* not C-contiguous: as an object without a buffer */
    }
    return not_bytes(obj);
}

static inline void buf_release(Buf *b)
{
    if (b->release)
        PyBuffer_Release(&b->view);
}

/* cdr.py's _string_at: the string at pos (aligned already) -> *text (new reference), *end.
 * 1 found, 0 none (None), -1 error set. */
static int string_at(const unsigned char *p, u64 size, u64 pos, PyObject **text, u64 *end)
{
    if (pos + 4 > size)
        return 0;
    u64 n = u32_at(p + pos), e = pos + 4 + n;
    if (n == 0 || e > size || p[e - 1] != 0)
        return 0;
    const char *raw = (const char *)p + pos + 4;
    if (n > 1 && memchr(raw, 0, (size_t)(n - 1)) != NULL)
        return 0;
    PyObject *s = PyUnicode_DecodeUTF8(raw, (Py_ssize_t)(n - 1), "strict");
    if (s == NULL) {
        if (!PyErr_ExceptionMatches(PyExc_UnicodeDecodeError))
            return -1;
        PyErr_Clear();
        return 0;
    }
    *text = s;
    *end = e;
    return 1;
}

typedef struct {
    long sec;
    unsigned long nsec;
    PyObject *frame;   /* new reference */
    u64 end;
} Header;

/* cdr.py's decode_header on the bytes: 1 found (h->frame owned), 0 None, -1 error set */
static int header(const unsigned char *p, u64 size, Header *h)
{
    if (size < 17 || memcmp(p, ENCAPSULATION, 4) != 0)
        return 0;
    int r = string_at(p, size, 12, &h->frame, &h->end);
    if (r == 1) {
        h->sec = (long)(int32_t)u32_at(p + 4);
        h->nsec = (unsigned long)u32_at(p + 8);
    }
    return r;
}

/* (sec, nanosec, then the k objects of items, stolen) or NULL; items are released on error */
static PyObject *stamped(const Header *h, PyObject **items, int k)
{
    PyObject *t = PyTuple_New(2 + k), *sec = NULL, *nsec = NULL;
    if (t != NULL) {
        sec = PyLong_FromLong(h->sec);
        nsec = PyLong_FromUnsignedLong(h->nsec);
    }
    int ok = t != NULL && sec != NULL && nsec != NULL;
    for (int i = 0; i < k; i++)
        ok = ok && items[i] != NULL;
    if (!ok) {
        Py_XDECREF(t);
        Py_XDECREF(sec);
        Py_XDECREF(nsec);
        for (int i = 0; i < k; i++)
            Py_XDECREF(items[i]);
        return NULL;
    }
    PyTuple_SET_ITEM(t, 0, sec);
    PyTuple_SET_ITEM(t, 1, nsec);
    for (int i = 0; i < k; i++)
        PyTuple_SET_ITEM(t, 2 + i, items[i]);
    return t;
}

/* buf_get, then header: 1 found (b held, h->frame owned), 0 None, -1 error set (nothing held
 * unless 1) */
static int open_header(PyObject *obj, Buf *b, Header *h)
{
    int r = buf_get(obj, b);
    if (r <= 0)
        return r;
    r = header(b->p, b->size, h);
    if (r <= 0)
        buf_release(b);
    return r;
}

static PyObject *decode_header(PyObject *self, PyObject *obj)
{
    (void)self;
    Buf b;
    Header h;
    int r = open_header(obj, &b, &h);
    if (r <= 0)
        return r < 0 ? NULL : Py_NewRef(Py_None);
    buf_release(&b);
    PyObject *items[2] = {h.frame, PyLong_FromUnsignedLongLong(h.end)};
    return stamped(&h, items, 2);
}

/* (sec, nanosec, x, y, z) of the 3 doubles at offset off of the 8-aligned body after the
 * header, when that body is exactly body bytes long */
static PyObject *header_then_doubles(PyObject *obj, u64 body, u64 off)
{
    Buf b;
    Header h;
    int r = open_header(obj, &b, &h);
    if (r <= 0)
        return r < 0 ? NULL : Py_NewRef(Py_None);
    Py_DECREF(h.frame);
    u64 pos = align_to(h.end, 8);
    if (pos + body != b.size) {
        buf_release(&b);
        Py_RETURN_NONE;
    }
    const unsigned char *q = b.p + pos + off;
    double x = f64_at(q), y = f64_at(q + 8), z = f64_at(q + 16);
    buf_release(&b);
    PyObject *items[3] = {PyFloat_FromDouble(x), PyFloat_FromDouble(y), PyFloat_FromDouble(z)};
    return stamped(&h, items, 3);
}

static PyObject *decode_vector3_stamped(PyObject *self, PyObject *obj)
{
    (void)self;
    return header_then_doubles(obj, 24, 0);
}

static PyObject *decode_imu_angular_velocity(PyObject *self, PyObject *obj)
{
    (void)self;
    /* Quaternion (4) and its covariance (9) before angular_velocity; 37 doubles in all */
    return header_then_doubles(obj, 296, 104);
}

/* The joint state after the header: 1 done (out[0..3] new references), 0 None, -1 error.
 * out[] entries are NULL on entry; the caller releases whatever is set. */
static int joint_body(const unsigned char *p, u64 size, u64 pos, PyObject **out)
{
    pos = align_to(pos, 4);
    if (pos + 4 > size)
        return 0;
    u64 count = u32_at(p + pos);
    pos += 4;
    /* every name takes at least 5 bytes (length and NUL): more names than that cannot fit
     * and the Python loop returns None at one of them */
    if (count > (size - pos) / 5)
        return 0;
    PyObject *names = PyTuple_New((Py_ssize_t)count);
    if (names == NULL)
        return -1;
    out[0] = names;
    for (u64 i = 0; i < count; i++) {
        PyObject *s;
        pos = align_to(pos, 4);
        int r = string_at(p, size, pos, &s, &pos);
        if (r <= 0)
            return r;
        PyTuple_SET_ITEM(names, (Py_ssize_t)i, s);
    }
    if (count > 1) {   /* a name repeated: None (cdr.py: len(set(names)) != count) */
        PyObject *set = PySet_New(names);
        if (set == NULL)
            return -1;
        Py_ssize_t distinct = PySet_GET_SIZE(set);
        Py_DECREF(set);
        if ((u64)distinct != count)
            return 0;
    }
    for (int k = 1; k <= 3; k++) {
        pos = align_to(pos, 4);
        if (pos + 4 > size)
            return 0;
        u64 n = u32_at(p + pos);
        pos += 4;
        if (n) {
            pos = align_to(pos, 8);
            if (pos + 8 * n > size)
                return 0;
        }
        PyObject *seq = PyTuple_New((Py_ssize_t)n);
        if (seq == NULL)
            return -1;
        out[k] = seq;
        for (u64 i = 0; i < n; i++, pos += 8) {
            PyObject *v = PyFloat_FromDouble(f64_at(p + pos));
            if (v == NULL)
                return -1;
            PyTuple_SET_ITEM(seq, (Py_ssize_t)i, v);
        }
    }
    return pos == size;
}

static PyObject *decode_joint_state(PyObject *self, PyObject *obj)
{
    (void)self;
    Buf b;
    Header h;
    int r = open_header(obj, &b, &h);
    if (r <= 0)
        return r < 0 ? NULL : Py_NewRef(Py_None);
    Py_DECREF(h.frame);
    PyObject *items[4] = {NULL, NULL, NULL, NULL};
    r = joint_body(b.p, b.size, h.end, items);
    buf_release(&b);
    if (r <= 0) {
        for (int i = 0; i < 4; i++)
            Py_XDECREF(items[i]);
        return r < 0 ? NULL : Py_NewRef(Py_None);
    }
    return stamped(&h, items, 4);
}

static PyMethodDef methods[] = {
    {"decode_header", decode_header, METH_O,
     "decode_header(data) -> (sec, nanosec, frame_id, end offset) of the leading "
     "std_msgs/Header, or None (cdr.decode_header_python's twin)"},
    {"decode_vector3_stamped", decode_vector3_stamped, METH_O,
     "decode_vector3_stamped(data) -> (sec, nanosec, x, y, z) of an exact Vector3Stamped "
     "buffer, or None (cdr.decode_vector3_stamped_python's twin)"},
    {"decode_imu_angular_velocity", decode_imu_angular_velocity, METH_O,
     "decode_imu_angular_velocity(data) -> (sec, nanosec, wx, wy, wz) (rad/s) of an exact Imu "
     "buffer, or None (cdr.decode_imu_angular_velocity_python's twin)"},
    {"decode_joint_state", decode_joint_state, METH_O,
     "decode_joint_state(data) -> (sec, nanosec, names, position, velocity, effort) of an "
     "exact JointState buffer, or None (cdr.decode_joint_state_python's twin)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_cdrc", "Native raw-CDR decoders (see cdr.py).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cdrc(void)
{
    if (encapsulation == NULL) {
        encapsulation = PyBytes_FromStringAndSize((const char *)ENCAPSULATION, 4);
        if (encapsulation == NULL)
            return NULL;
    }
    return PyModule_Create(&module);
}
