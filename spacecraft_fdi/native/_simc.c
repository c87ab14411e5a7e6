/* Native closed loop of the probe simulator for a run without faults
 * (spacecraft_fdi.sim.simulator.Simulator.events, its fast path: no fault on any stream, no
 * friction, no wheel gyroscopic coupling, no quantisation, no truth streams).
 *
 * The same loop as the Python generator, the same floating-point operations in the same order
 * (built with -ffp-contract=off: no multiply-add contraction), so the samples are the same
 * bits (test/test_campaign_throughput.py compares every value of whole runs):
 *
 *   at each instant (the smallest next stamp of the four streams), the plant is propagated by
 *   RK4 (_rk4_uncoupled: steps of at most integration_step) with the wheel torques held, then
 *   the streams due at that instant in the order gyro, uv_sensor, wheels, torque_cmd: a
 *   sensor sample = true value + bias + sigma * its next standard normal draw (drawn in
 *   Python, in the blocks _Normals draws); the command = the estimator, integrator and PID of
 *   the flight software on the latest gyro and UV samples, clipped to the torque limit, and
 *   the wheel torques = clip(-u + 0.0).
 *
 * closed_loop(params, periods, end_ns, start_ns, noise_g, noise_uv, noise_w,
 *             st_g, v_g, st_uv, v_uv, st_w, v_w, st_u, v_u) -> None
 *   params: a tuple of floats (layout in simulator._native_params);
 *   periods: (gyro, uv_sensor, wheels, control) periods, ns;
 *   noise_*: C-contiguous float64 buffers of (count, width) draws;
 *   st_* (int64) and v_* (float64, (count, width)): writable output buffers of exactly the
 *   stream's sample count (Simulator.message_counts).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>


enum { P_IX, P_IY, P_IZ, P_W0, P_J1, P_J2, P_J3, P_KP, P_KI = P_KP + 3, P_KD = P_KI + 3,
       P_KPHI = P_KD + 3, P_KTHETA, P_KPSI, P_LIMIT, P_DX, P_DY, P_DZ, P_STEP, P_DTC,
       P_SG, P_SUV, P_SW, P_BG, P_BUV = P_BG + 3, P_BW = P_BUV + 2, P_X0 = P_BW + 3,
       P_HAT0 = P_X0 + 9, P_ETA0 = P_HAT0 + 3, P_END = P_ETA0 + 3 };

static double clip(double v, double limit)
{
    /* Python's min(limit, max(-limit, v)) */
    double w = (v > -limit) ? v : -limit;
    return (w < limit) ? w : limit;
}

static void rk4(double *x, long n, double h, double h2, double h6, const double *p,
                double t1, double t2, double t3)
{
    double ix = p[P_IX], iy = p[P_IY], iz = p[P_IZ], w0 = p[P_W0];
    double dx = p[P_DX], dy = p[P_DY], dz = p[P_DZ];
    double wx = x[0], wy = x[1], wz = x[2], phi = x[3], th = x[4], psi = x[5];
    double hx = x[6], hy = x[7], hz = x[8];
    double cx = -(iz - iy), cy = -(ix - iz), cz = -(iy - ix);
    for (long k = 0; k < n; k++) {
        double a10 = (cx * wy * wz - t1 + dx) / ix;
        double a11 = (cy * wz * wx - t2 + dy) / iy;
        double a12 = (cz * wx * wy - t3 + dz) / iz;
        double a13 = wx + w0 * psi, a14 = wy + w0, a15 = wz - w0 * phi;
        double bx = wx + h2 * a10, by = wy + h2 * a11, bz = wz + h2 * a12;
        double bphi = phi + h2 * a13, bpsi = psi + h2 * a15;
        double a20 = (cx * by * bz - t1 + dx) / ix;
        double a21 = (cy * bz * bx - t2 + dy) / iy;
        double a22 = (cz * bx * by - t3 + dz) / iz;
        double a23 = bx + w0 * bpsi, a24 = by + w0, a25 = bz - w0 * bphi;
        bx = wx + h2 * a20; by = wy + h2 * a21; bz = wz + h2 * a22;
        bphi = phi + h2 * a23; bpsi = psi + h2 * a25;
        double a30 = (cx * by * bz - t1 + dx) / ix;
        double a31 = (cy * bz * bx - t2 + dy) / iy;
        double a32 = (cz * bx * by - t3 + dz) / iz;
        double a33 = bx + w0 * bpsi, a34 = by + w0, a35 = bz - w0 * bphi;
        bx = wx + h * a30; by = wy + h * a31; bz = wz + h * a32;
        bphi = phi + h * a33; bpsi = psi + h * a35;
        double a40 = (cx * by * bz - t1 + dx) / ix;
        double a41 = (cy * bz * bx - t2 + dy) / iy;
        double a42 = (cz * bx * by - t3 + dz) / iz;
        double a43 = bx + w0 * bpsi, a44 = by + w0, a45 = bz - w0 * bphi;
        wx += h6 * (a10 + 2.0 * (a20 + a30) + a40);
        wy += h6 * (a11 + 2.0 * (a21 + a31) + a41);
        wz += h6 * (a12 + 2.0 * (a22 + a32) + a42);
        phi += h6 * (a13 + 2.0 * (a23 + a33) + a43);
        th += h6 * (a14 + 2.0 * (a24 + a34) + a44);
        psi += h6 * (a15 + 2.0 * (a25 + a35) + a45);
        hx += h * t1;
        hy += h * t2;
        hz += h * t3;
    }
    x[0] = wx; x[1] = wy; x[2] = wz; x[3] = phi; x[4] = th; x[5] = psi;
    x[6] = hx; x[7] = hy; x[8] = hz;
}

static void propagate(double *x, const double *p, const double *tau, double dt)
{
    double q = dt / p[P_STEP] - 1e-9;
    double c = ceil(q);
    long n = c < 1.0 ? 1 : (long)c;
    double h = dt / (double)n;
    rk4(x, n, h, 0.5 * h, h / 6.0, p, tau[0], tau[1], tau[2]);
}

static int get(PyObject *o, Py_buffer *b, int writable, Py_ssize_t itemsize, Py_ssize_t n,
               const char *what)
{
    if (PyObject_GetBuffer(o, b, PyBUF_C_CONTIGUOUS | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    if (b->itemsize != itemsize || b->len != n * itemsize) {
        PyErr_Format(PyExc_ValueError, "closed_loop: %s: %zd bytes of %zd-byte items, "
                     "expected %zd items", what, b->len, b->itemsize, n);
        PyBuffer_Release(b);
        return -1;
    }
    return 0;
}

static PyObject *closed_loop(PyObject *self, PyObject *args)
{
    PyObject *params, *periods, *objs[11];
    long long end_ns, start_ns;
    (void)self;
    if (!PyArg_ParseTuple(args, "O!O!LLOOOOOOOOOOO", &PyTuple_Type, &params, &PyTuple_Type,
                          &periods, &end_ns, &start_ns, &objs[0], &objs[1], &objs[2],
                          &objs[3], &objs[4], &objs[5], &objs[6], &objs[7], &objs[8],
                          &objs[9], &objs[10]))
        return NULL;
    if (PyTuple_GET_SIZE(params) != P_END || PyTuple_GET_SIZE(periods) != 4) {
        PyErr_SetString(PyExc_ValueError, "closed_loop: params or periods of the wrong size");
        return NULL;
    }
    double p[P_END];
    for (int i = 0; i < P_END; i++) {
        p[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(params, i));
        if (p[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    long long period[4], count[4], next[4], total[4];
    const int width[4] = {3, 2, 3, 3};
    for (int s = 0; s < 4; s++) {
        period[s] = PyLong_AsLongLong(PyTuple_GET_ITEM(periods, s));
        if (period[s] == -1 && PyErr_Occurred())
            return NULL;
        if (period[s] <= 0) {
            PyErr_SetString(PyExc_ValueError, "closed_loop: a period <= 0");
            return NULL;
        }
        total[s] = end_ns <= 0 ? 0 : (end_ns + period[s] - 1) / period[s];
        count[s] = 0;
        next[s] = 0;
    }
    Py_buffer nb[3], sb[4], vb[4];
    int got = 0, ok = 0;
    const char *names[4] = {"gyro", "uv_sensor", "wheels", "torque_cmd"};
    for (int s = 0; s < 3; s++, got++)
        if (get(objs[s], &nb[s], 0, sizeof(double), total[s] * width[s], names[s]) < 0)
            goto done;
    for (int s = 0; s < 4; s++) {
        if (get(objs[3 + 2 * s], &sb[s], 1, sizeof(int64_t), total[s], names[s]) < 0)
            goto done;
        got++;
        if (get(objs[4 + 2 * s], &vb[s], 1, sizeof(double), total[s] * width[s], names[s]) < 0)
            goto done;
        got++;
    }
    {
        const double *noise[3] = {nb[0].buf, nb[1].buf, nb[2].buf};
        const double sig[3] = {p[P_SG], p[P_SUV], p[P_SW]};
        const double *bias[3] = {p + P_BG, p + P_BUV, p + P_BW};
        double x[9], hat[3], eta[3], g[3], uv[2], u[3] = {0.0, 0.0, 0.0};
        double tau[3] = {0.0, 0.0, 0.0};
        for (int i = 0; i < 9; i++)
            x[i] = p[P_X0 + i];
        for (int i = 0; i < 3; i++) {
            hat[i] = p[P_HAT0 + i];
            eta[i] = p[P_ETA0 + i];
            /* latest gyro = the trim rate + bias, latest UV = the initial attitude */
            g[i] = p[P_X0 + i] + p[P_BG + i];
        }
        uv[0] = p[P_X0 + 3];
        uv[1] = p[P_X0 + 4];
        int first_control = 1;
        long long t_cur = 0;
        double w0 = p[P_W0], dtc = p[P_DTC], limit = p[P_LIMIT];
        const double jw[3] = {p[P_J1], p[P_J2], p[P_J3]};
        for (;;) {
            long long t_ns = next[0];
            for (int s = 1; s < 4; s++)
                if (next[s] < t_ns)
                    t_ns = next[s];
            if (t_ns >= end_ns)
                break;
            if (t_ns > t_cur) {
                propagate(x, p, tau, (double)(t_ns - t_cur) * 1e-9);
                t_cur = t_ns;
            }
            long long stamp = start_ns + t_ns;
            for (int s = 0; s < 4; s++) {
                if (next[s] != t_ns)
                    continue;
                long long k = count[s]++;
                next[s] = count[s] * period[s];
                ((int64_t *)sb[s].buf)[k] = stamp;
                double *out = (double *)vb[s].buf + k * width[s];
                if (s < 3) {
                    const double *z = noise[s] + k * width[s];
                    double tv[3];
                    if (s == 0) {
                        tv[0] = x[0]; tv[1] = x[1]; tv[2] = x[2];
                    } else if (s == 1) {
                        tv[0] = x[3]; tv[1] = x[4];
                    } else {
                        tv[0] = x[6] / jw[0]; tv[1] = x[7] / jw[1]; tv[2] = x[8] / jw[2];
                    }
                    for (int a = 0; a < width[s]; a++)
                        out[a] = tv[a] + bias[s][a] + sig[s] * z[a];
                    if (s == 0) {
                        g[0] = out[0]; g[1] = out[1]; g[2] = out[2];
                    } else if (s == 1) {
                        uv[0] = out[0]; uv[1] = out[1];
                    }
                } else {
                    if (!first_control) {
                        double ph = hat[0], th = hat[1], ps = hat[2];
                        hat[0] = ph + dtc * (w0 * ps + g[0] + p[P_KPHI] * (uv[0] - ph));
                        hat[1] = th + dtc * (w0 + g[1] + p[P_KTHETA] * (uv[1] - th));
                        hat[2] = ps + dtc * (-w0 * ph + g[2] + p[P_KPSI] * (uv[0] - ph));
                    }
                    first_control = 0;
                    for (int i = 0; i < 3; i++) {
                        double kp = p[P_KP + i], ki = p[P_KI + i], kd = p[P_KD + i];
                        double e_try = eta[i] + (t_ns > 0 ? dtc * hat[i] : 0.0);
                        double raw = kp * hat[i] + ki * e_try + kd * g[i];
                        if (fabs(raw) > limit)
                            raw = kp * hat[i] + ki * eta[i] + kd * g[i];
                        else
                            eta[i] = e_try;
                        u[i] = clip(raw, limit);
                    }
                    for (int i = 0; i < 3; i++)
                        tau[i] = clip(-u[i] + 0.0, limit);
                    out[0] = u[0]; out[1] = u[1]; out[2] = u[2];
                }
            }
        }
        for (int s = 0; s < 4; s++)
            if (count[s] != total[s]) {
                PyErr_Format(PyExc_RuntimeError, "closed_loop: %s: %lld samples, expected "
                             "%lld", names[s], count[s], total[s]);
                goto done;
            }
        ok = 1;
    }
done:
    for (int i = 0; i < got; i++) {
        if (i < 3)
            PyBuffer_Release(&nb[i]);
        else if ((i - 3) % 2 == 0)
            PyBuffer_Release(&sb[(i - 3) / 2]);
        else
            PyBuffer_Release(&vb[(i - 3) / 2]);
    }
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"closed_loop", closed_loop, METH_VARARGS,
     "The simulator's closed loop for a run without faults (module comment)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_simc", NULL, -1, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__simc(void)
{
    return PyModule_Create(&module);
}
