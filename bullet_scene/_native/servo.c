/* The physical arm's per-physics-step torque law in C (bullet_scene.joint_servo).
 *
 * servo_torques(states, ref, kv, kpos, ki, ie, grav, tmax, dt, friction) -> tau
 *
 * Per joint j, the same IEEE operations in the same order as the Python form
 * (PhysicalArmController.substep), so the results are bit-identical (built with
 * -ffp-contract=off: no fused multiply-add):
 *
 *     e = ref[j] - q;  t = kv[j] * (kpos * e + ki * ie[j] - qd);  t += grav[j];
 *     |t| >= tmax[j]: t = +-tmax[j], ie[j] += 0.0;  else ie[j] += dt * e
 *
 * states: pybullet.getJointStates' answer (a sequence of (q, qd, ...) per joint); ref, kv,
 * grav, tmax: sequences of 6 floats; ie: a list of 6 floats, updated in place.
 *
 * friction: None, or (G, B, Tc_pos, Tc_neg, w_s, tanh, buf): the drives' friction torque added
 * as the Python form does it,
 *
 *     w = G qd;  th = tanh(w / w_s);  tau += -G (B w + (Tc_pos if w >= 0 else Tc_neg) th)
 *
 * with th from numpy's own tanh (called on buf, a float64 array of 6, in place: numpy's
 * SIMD tanh may differ from the C library's in the last bit). Returns the torques as a list.
 */
#include "servo_law.h"

static PyObject *servo_torques(PyObject *self, PyObject *args)
{
    PyObject *states, *ref_o, *kv_o, *ie_o, *grav_o, *tmax_o, *fric;
    double kpos, ki, dt;
    double ref[NJ], kv[NJ], ie[NJ], grav[NJ], tmax[NJ], q[NJ], qd[NJ], tau[NJ];
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOddOOOdO", &states, &ref_o, &kv_o, &kpos, &ki, &ie_o,
                          &grav_o, &tmax_o, &dt, &fric))
        return NULL;
    if (!PyList_Check(ie_o) || PyList_GET_SIZE(ie_o) != NJ) {
        PyErr_SetString(PyExc_TypeError, "ie must be a list of 6 floats");
        return NULL;
    }
    if (read6(ref_o, ref, "ref") || read6(kv_o, kv, "kv") || read6(ie_o, ie, "ie")
        || read6(grav_o, grav, "grav") || read6(tmax_o, tmax, "tmax"))
        return NULL;
    if (read_states(states, q, qd) < 0) return NULL;
    torque_law(q, qd, ref, kv, kpos, ki, ie, grav, tmax, dt, tau);
    if (store6(ie_o, ie) < 0) return NULL;
    if (fric != Py_None) {
        Friction f;
        if (friction_open(fric, &f) < 0) return NULL;
        int rc = friction_add(&f, qd, tau);
        friction_close(&f);
        if (rc < 0) return NULL;
    }
    return list6(tau);
}

/* servo_refs(rows, t0, n, zi, b0, a1) -> (refs, zf): the joint references of one sample's n
 * physics steps (PhysicalArmController.set_setpoint). Step i (t = t0 + i) interpolates
 * linearly from set-point j - 1 to set-point j, j = floor(t / n), at frac = (t - j n) / n, and
 * the result goes through the first-order smoothing filter as scipy.signal.lfilter([b0],
 * [1, a1]) runs it (direct form II transposed, b padded with a zero):
 *
 *     lin = a + frac (b - a);  y = z + b0 lin;  z = lin 0.0 - y a1
 *
 * rows: the set-points j0 - 1 .. j1 (lists of 6), j0 = floor(t0 / n); zi: the filter state, 6
 * floats. refs: n lists of 6; zf: the final state, a list of 6. */
static PyObject *servo_refs(PyObject *self, PyObject *args)
{
    PyObject *rows_o, *zi_o;
    Py_ssize_t t0, n;
    double b0, a1, z[NJ];
    (void)self;
    if (!PyArg_ParseTuple(args, "OnnOdd", &rows_o, &t0, &n, &zi_o, &b0, &a1)) return NULL;
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "n must be >= 1");
        return NULL;
    }
    if (!PyList_Check(rows_o)) {
        PyErr_SetString(PyExc_TypeError, "rows must be a list of set-points");
        return NULL;
    }
    if (read6(zi_o, z, "zi")) return NULL;
    Py_ssize_t nrows = PyList_GET_SIZE(rows_o);
    Py_ssize_t j0 = floordiv(t0, n), j1 = floordiv(t0 + n - 1, n);
    if (nrows != j1 - j0 + 2) {
        PyErr_Format(PyExc_ValueError, "rows must hold the %zd set-points %zd..%zd",
                     j1 - j0 + 2, j0 - 1, j1);
        return NULL;
    }
    double (*rows)[NJ] = PyMem_Malloc(sizeof(double[NJ]) * (size_t)nrows);
    if (!rows) return PyErr_NoMemory();
    PyObject *refs = NULL, *zf = NULL;
    for (Py_ssize_t r = 0; r < nrows; r++)
        if (read6(PyList_GET_ITEM(rows_o, r), rows[r], "set-point")) goto fail;
    refs = shape_refs((const double (*)[NJ])rows, t0, n, z, b0, a1);
    if (!refs) goto fail;
    zf = list6(z);
    if (!zf) goto fail;
    PyMem_Free(rows);
    PyObject *out = PyTuple_Pack(2, refs, zf);
    Py_DECREF(refs);
    Py_DECREF(zf);
    return out;
fail:
    PyMem_Free(rows);
    Py_XDECREF(refs);
    return NULL;
}

static PyMethodDef methods[] = {
    {"servo_refs", servo_refs, METH_VARARGS,
     "servo_refs(rows, t0, n, zi, b0, a1) -> (refs, zf): one sample's joint references, "
     "interpolated and smoothed (bit-identical to the numpy and lfilter form)."},
    {"servo_torques", servo_torques, METH_VARARGS,
     "servo_torques(states, ref, kv, kpos, ki, ie, grav, tmax, dt, friction) -> tau: the "
     "physical arm's torques for one physics step (bit-identical to the Python form; ie "
     "updated in place)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.servo",
    "The physical arm's per-step torque law in C (see bullet_scene.joint_servo).", -1, methods,
};

PyMODINIT_FUNC PyInit_servo(void) { return PyModule_Create(&module); }
