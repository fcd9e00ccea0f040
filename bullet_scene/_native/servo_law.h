/* The physical arm's per-physics-step torque law, shared by servo.c and substeps.c.
 *
 * Per joint j, the same IEEE operations in the same order as the Python form
 * (bullet_scene.joint_servo._torque_law and PhysicalArmController.substep), so the results are
 * bit-identical (both modules are built with -ffp-contract=off: no fused multiply-add):
 *
 *     e = ref[j] - q;  t = kv[j] * (kpos * e + ki * ie[j] - qd);  t += grav[j];
 *     |t| >= tmax[j]: t = +-tmax[j], ie[j] += 0.0;  else ie[j] += dt * e
 *
 * and the drives' friction torque,
 *
 *     w = G qd;  th = tanh(w / w_s);  tau += -G (B w + (Tc_pos if w >= 0 else Tc_neg) th)
 *
 * with th from numpy's own tanh (called on a float64 array of 6, in place: numpy's SIMD tanh
 * may differ from the C library's in the last bit); and a sample's reference shaping
 * (shape_refs), shared by servo.c's servo_refs and setpoint.c's arm_setpoint.
 */
#ifndef SERVO_LAW_H
#define SERVO_LAW_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define NJ 6

/* m floats from a sequence; -1 with an exception set if it is not one */
static int readn(PyObject *seq, double *out, Py_ssize_t m, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (!fast) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != m) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd items", what, m);
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t j = 0; j < m; j++) {
        out[j] = PyFloat_AsDouble(items[j]);
        if (out[j] == -1.0 && PyErr_Occurred()) { Py_DECREF(fast); return -1; }
    }
    Py_DECREF(fast);
    return 0;
}

/* six floats from a sequence (a joint vector) */
static int read6(PyObject *seq, double *out, const char *what)
{
    return readn(seq, out, NJ, what);
}

/* q and qd of six joints from pybullet.getJointStates' answer */
static int read_states(PyObject *states, double *q, double *qd)
{
    PyObject *fast = PySequence_Fast(states, "states");
    if (!fast) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != NJ) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "states must have 6 items");
        return -1;
    }
    for (int j = 0; j < NJ; j++) {
        PyObject *st = PySequence_Fast_GET_ITEM(fast, j);
        if (PyTuple_CheckExact(st) && PyTuple_GET_SIZE(st) >= 2) { /* pybullet's answer */
            q[j] = PyFloat_AsDouble(PyTuple_GET_ITEM(st, 0));
            qd[j] = PyFloat_AsDouble(PyTuple_GET_ITEM(st, 1));
            if (PyErr_Occurred()) { Py_DECREF(fast); return -1; }
            continue;
        }
        PyObject *a = PySequence_GetItem(st, 0), *b = a ? PySequence_GetItem(st, 1) : NULL;
        if (!a || !b) { Py_XDECREF(a); Py_DECREF(fast); return -1; }
        q[j] = PyFloat_AsDouble(a);
        qd[j] = PyFloat_AsDouble(b);
        Py_DECREF(a);
        Py_DECREF(b);
        if (PyErr_Occurred()) { Py_DECREF(fast); return -1; }
    }
    Py_DECREF(fast);
    return 0;
}

static void torque_law(const double *q, const double *qd, const double *ref, const double *kv,
                       double kpos, double ki, double *ie, const double *grav,
                       const double *tmax, double dt, double *tau)
{
    for (int j = 0; j < NJ; j++) {
        double e = ref[j] - q[j];
        double t = kv[j] * (kpos * e + ki * ie[j] - qd[j]);
        t += grav[j];
        double m = tmax[j];
        if (fabs(t) >= m) {
            t = t > 0.0 ? m : -m;
            ie[j] += 0.0;
        } else {
            ie[j] += dt * e;
        }
        tau[j] = t;
    }
}

/* numpy's own float64 loop of a one-input, one-output ufunc: the function numpy's call of the
 * ufunc on a float64 array runs (numpy wraps a ufunc's legacy loops, functions[k], and calls
 * them with the array's pointer, length and stride), found through the head of numpy's public
 * PyUFuncObject (numpy/ufuncobject.h). Used only once a probe has found it to give numpy's
 * call's bits (cached per ufunc); else the ufunc is called. */
typedef void (*UFuncLoop)(char **args, const Py_ssize_t *dims, const Py_ssize_t *steps,
                          void *data);
typedef struct {
    PyObject_HEAD
    int nin, nout, nargs, identity;
    UFuncLoop *functions;
    void *const *data;
    int ntypes, reserved1;
    const char *name, *types;
} UFuncHead;

#define NPY_DOUBLE_NUM 12 /* numpy's type number of float64 */

static PyObject *loop_ufunc; /* the ufunc the cache is for (owned) */
static UFuncLoop loop_fn;    /* NULL: call the ufunc */
static void *loop_data;

/* fn(buf) in place over n float64 at p, as numpy's call fn(buf, buf) does it */
static inline void ufunc_loop_inplace(double *p, Py_ssize_t n)
{
    char *args[2] = {(char *)p, (char *)p};
    const Py_ssize_t steps[2] = {sizeof(double), sizeof(double)};
    loop_fn(args, &n, steps, loop_data);
}

/* the cache for ufunc fn over the float64 array buf (at p, n items): the loop if the probe
 * finds it equal to calling fn(buf, buf) bit for bit; 0, or -1 with an exception set */
static int ufunc_loop_resolve(PyObject *fn, PyObject *buf, double *p, Py_ssize_t n)
{
    if (fn == loop_ufunc) return 0;
    Py_XSETREF(loop_ufunc, Py_NewRef(fn));
    loop_fn = NULL;
    if (strcmp(Py_TYPE(fn)->tp_name, "numpy.ufunc") != 0) return 0;
    const UFuncHead *u = (const UFuncHead *)fn;
    UFuncLoop cand = NULL;
    void *cand_data = NULL;
    /* the head's fields must read as a one-input, one-output ufunc's (nargs = nin + nout, a
     * sane count of loops) before its tables are touched: a numpy whose struct differs from
     * this head falls back to the ufunc call rather than reading past it */
    if (u->nin != 1 || u->nout != 1 || u->nargs != 2 || u->ntypes <= 0 || u->ntypes > 256
        || !u->types || !u->functions) return 0;
    for (int k = 0; k < u->ntypes; k++)
        if (u->types[2 * k] == NPY_DOUBLE_NUM && u->types[2 * k + 1] == NPY_DOUBLE_NUM) {
            cand = u->functions[k];
            cand_data = u->data ? u->data[k] : NULL;
            break;
        }
    if (!cand) return 0;
    /* the probe: signed zeros, subnormals, infinities, NaN and 600 spread values, each through
     * both, in the same memory */
    const double fixed[12] = {0.0, -0.0, 5e-324, -5e-324, 1e-310, -1e-8, INFINITY, -INFINITY,
                              NAN, 0.5, -19.0, 710.0};
    double saved[NJ], mine[NJ];
    memcpy(saved, p, sizeof(double) * (size_t)n);
    unsigned long long r = 88172645463325252ULL;
    int same = 1;
    for (int round = 0; same && round < 102; round++) {
        double v[NJ];
        for (Py_ssize_t j = 0; j < n; j++) {
            if (round < 2) { v[j] = fixed[(round * n + j) % 12]; continue; }
            r ^= r << 13; r ^= r >> 7; r ^= r << 17; /* xorshift64 */
            v[j] = ((double)(r >> 11) / 9007199254740992.0 - 0.5) * ldexp(1.0, (int)(r % 12) - 6);
        }
        memcpy(p, v, sizeof v);
        PyObject *args[2] = {buf, buf};
        PyObject *res = PyObject_Vectorcall(fn, args, 2, NULL);
        if (!res) return -1;
        Py_DECREF(res);
        memcpy(mine, p, sizeof mine);
        memcpy(p, v, sizeof v);
        loop_fn = cand; loop_data = cand_data;
        ufunc_loop_inplace(p, n);
        loop_fn = NULL;
        same = memcmp(mine, p, sizeof mine) == 0;
    }
    memcpy(p, saved, sizeof(double) * (size_t)n);
    if (same) { loop_fn = cand; loop_data = cand_data; }
    return 0;
}

/* the friction's constants, parsed once: (G, B, Tc_pos, Tc_neg, w_s, tanh, buf) */
typedef struct {
    double g[NJ], b[NJ], tp[NJ], tn[NJ], ws;
    PyObject *tanh, *buf; /* borrowed from the tuple */
    Py_buffer view;
    int have_view;
} Friction;

static int friction_open(PyObject *fric, Friction *f)
{
    PyObject *g_o, *b_o, *tp_o, *tn_o;
    f->have_view = 0;
    if (!PyTuple_Check(fric)) {
        PyErr_SetString(PyExc_TypeError, "friction must be None or a tuple");
        return -1;
    }
    if (!PyArg_ParseTuple(fric, "OOOOdOO", &g_o, &b_o, &tp_o, &tn_o, &f->ws, &f->tanh, &f->buf))
        return -1;
    if (read6(g_o, f->g, "G") || read6(b_o, f->b, "B") || read6(tp_o, f->tp, "Tc_pos")
        || read6(tn_o, f->tn, "Tc_neg"))
        return -1;
    if (PyObject_GetBuffer(f->buf, &f->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0)
        return -1;
    f->have_view = 1;
    if (f->view.len != (Py_ssize_t)(NJ * sizeof(double)) || !f->view.format
        || strcmp(f->view.format, "d")) {
        PyBuffer_Release(&f->view);
        f->have_view = 0;
        PyErr_SetString(PyExc_TypeError, "buf must be a float64 array of 6");
        return -1;
    }
    if (ufunc_loop_resolve(f->tanh, f->buf, (double *)f->view.buf, NJ) < 0) {
        PyBuffer_Release(&f->view);
        f->have_view = 0;
        return -1;
    }
    return 0;
}

static void friction_close(Friction *f)
{
    if (f->have_view) PyBuffer_Release(&f->view);
    f->have_view = 0;
}

/* tau += the drives' friction torque at joint velocities qd */
static int friction_add(Friction *f, const double *qd, double *tau)
{
    double w[NJ];
    double *th = (double *)f->view.buf;
    for (int j = 0; j < NJ; j++) {
        w[j] = f->g[j] * qd[j];
        th[j] = w[j] / f->ws;
    }
    if (loop_fn && f->tanh == loop_ufunc) {
        ufunc_loop_inplace(th, NJ); /* numpy's own loop, as its call runs it */
    } else {
        PyObject *args[2] = {f->buf, f->buf};
        PyObject *res = PyObject_Vectorcall(f->tanh, args, 2, NULL); /* in place */
        if (!res) return -1;
        Py_DECREF(res);
    }
    for (int j = 0; j < NJ; j++) {
        double tc = (w[j] >= 0.0 ? f->tp[j] : f->tn[j]) * th[j];
        tau[j] += -f->g[j] * (f->b[j] * w[j] + tc);
    }
    return 0;
}

static PyObject *list6(const double *v)
{
    PyObject *l = PyList_New(NJ);
    if (!l) return NULL;
    for (int j = 0; j < NJ; j++) {
        PyObject *x = PyFloat_FromDouble(v[j]);
        if (!x) { Py_DECREF(l); return NULL; }
        PyList_SET_ITEM(l, j, x);
    }
    return l;
}

/* Python's floor division of t by n > 0 */
static inline Py_ssize_t floordiv(Py_ssize_t t, Py_ssize_t n)
{
    return t >= 0 ? t / n : -((-t + n - 1) / n);
}

/* One sample's joint references (servo.servo_refs, PhysicalArmController._shaped) into out
 * (n rows of 6): step i (t = t0 + i) interpolates linearly from set-point j - 1 to j,
 * j = floor(t / n), at frac = (t - j n) / n, smoothed as scipy.signal.lfilter([b0], [1, a1])
 * runs it (direct form II transposed, b padded with a zero):
 *
 *     lin = a + frac (b - a);  y = z + b0 lin;  z = lin 0.0 - y a1
 *
 * rows: the set-points j0 - 1 .. j1, j0 = floor(t0 / n); z: the filter state, updated in
 * place. */
static inline void shape_into(const double (*rows)[NJ], Py_ssize_t t0, Py_ssize_t n, double *z,
                              double b0, double a1, double (*out)[NJ])
{
    Py_ssize_t j0 = floordiv(t0, n);
    for (Py_ssize_t i = 0; i < n; i++) {
        Py_ssize_t t = t0 + i, j = floordiv(t, n);
        double frac = (double)(t - j * n) / (double)n, *y = out[i];
        const double *a = rows[j - j0], *b = rows[j - j0 + 1];
        for (int c = 0; c < NJ; c++) {
            double lin = a[c] + frac * (b[c] - a[c]);
            y[c] = z[c] + b0 * lin;
            z[c] = lin * 0.0 - y[c] * a1;
        }
    }
}

/* the same as n lists of 6 (NULL with an exception set on failure) */
static inline PyObject *shape_refs(const double (*rows)[NJ], Py_ssize_t t0, Py_ssize_t n,
                                   double *z, double b0, double a1)
{
    double (*y)[NJ] = PyMem_Malloc(sizeof(double[NJ]) * (size_t)n);
    if (!y) return PyErr_NoMemory();
    shape_into(rows, t0, n, z, b0, a1, y);
    PyObject *refs = PyList_New(n);
    for (Py_ssize_t i = 0; refs && i < n; i++) {
        PyObject *row = list6(y[i]);
        if (!row) Py_CLEAR(refs);
        else PyList_SET_ITEM(refs, i, row);
    }
    PyMem_Free(y);
    return refs;
}

/* write six floats into an existing list of 6 */
static int store6(PyObject *list, const double *v)
{
    for (int j = 0; j < NJ; j++) {
        PyObject *x = PyFloat_FromDouble(v[j]);
        if (!x) return -1;
        PyList_SetItem(list, j, x); /* steals x, releases the old item */
    }
    return 0;
}

#endif
