/* The preview sensor's fan of rays cast through pybullet (rays.c, preview.c).
 *
 * cast_fan(ray_test, px, py, nx, ny, tx, ty, spacing, n, h, z, mask, client, body, noise, hits,
 *          e, &foreign): what PreviewSensor.measure does around its rayTestBatch call, in the
 * same floating-point operations and order (built with -ffp-contract=off): the fan of
 * ray_fan_floats (q_i = p + (i spacing) t, starts q_i + h n, ends start - 2h n, at height z,
 * i = 0..n-1), the call ``ray_test(starts, ends, numThreads=1, collisionFilterMask=mask,
 * physicsClientId=client)`` (ray_test: the pybullet function or a proxy's, called as measure
 * calls it), each ray's range e_i = h - 2h fraction where it hit ``body`` (else NaN; a hit on
 * another body counts in *foreign), plus noise[i] (``noise``: NULL or n doubles, drawn by the
 * caller), and the hit points q_i + e_i n into ``hits`` (2 n doubles). 0, or -1 with an
 * exception set.
 *
 * check_fan(hypot, nx, ny, tx, ty, spacing, n_points): bullet_scene.ray_fan.check_frame (its
 * tests and messages; hypot: Python's math.hypot, called). 0, or -1 with a ValueError set.
 */
#ifndef RAY_FAN_H
#define RAY_FAN_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "py_math.h"

static PyObject *fan_point3(double x, double y, double z)
{
    PyObject *l = PyList_New(3);
    if (!l) return NULL;
    PyObject *v[3] = {PyFloat_FromDouble(x), PyFloat_FromDouble(y), PyFloat_FromDouble(z)};
    for (int k = 0; k < 3; k++) {
        if (!v[k]) {
            for (int j = k; j < 3; j++) Py_XDECREF(v[j]);
            Py_DECREF(l);
            return NULL;
        }
        PyList_SET_ITEM(l, k, v[k]);
    }
    return l;
}

/* the ray's range from one rayTestBatch result (objectUniqueId, linkIndex, hitFraction, ...) */
static int fan_range(PyObject *r, long body, double h, double h2, double *e, Py_ssize_t *foreign)
{
    PyObject *seq = PySequence_Fast(r, "rayTestBatch's results must be sequences");
    if (!seq) return -1;
    if (PySequence_Fast_GET_SIZE(seq) < 3) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "a rayTestBatch result has fewer than 3 fields");
        return -1;
    }
    long id = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, 0));
    double frac = id == body ? PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, 2)) : 0.0;
    Py_DECREF(seq);
    if (PyErr_Occurred()) return -1;
    if (id == body) {
        *e = h - h2 * frac;
    } else {
        if (id >= 0) *foreign += 1;
        *e = NAN;
    }
    return 0;
}

static int cast_fan(PyObject *ray_test, double px, double py, double nx, double ny, double tx,
                    double ty, double spacing, Py_ssize_t n, double h, double z, long mask,
                    long client, long body, const double *noise, double *hits, double *e,
                    Py_ssize_t *foreign)
{
    int rc = -1;
    PyObject *starts = PyList_New(n), *ends = PyList_New(n), *kw = NULL, *call_args = NULL;
    PyObject *res = NULL, *resf = NULL;
    if (!starts || !ends) goto done;
    double h2 = 2.0 * h;
    for (Py_ssize_t i = 0; i < n; i++) { /* ray_fan_floats, then measure's two lists */
        double d = (double)i * spacing;
        double qx = px + d * tx, qy = py + d * ty;
        double sx = qx + h * nx, sy = qy + h * ny;
        hits[2 * i] = qx; /* q_i, until the range is known */
        hits[2 * i + 1] = qy;
        PyObject *s = fan_point3(sx, sy, z);
        if (!s) goto done;
        PyList_SET_ITEM(starts, i, s);
        PyObject *en = fan_point3(sx - h2 * nx, sy - h2 * ny, z);
        if (!en) goto done;
        PyList_SET_ITEM(ends, i, en);
    }
    kw = Py_BuildValue("{s:i,s:l,s:l}", "numThreads", 1, "collisionFilterMask", mask,
                       "physicsClientId", client);
    call_args = PyTuple_Pack(2, starts, ends);
    if (!kw || !call_args) goto done;
    res = PyObject_Call(ray_test, call_args, kw);
    if (!res) goto done;
    resf = PySequence_Fast(res, "rayTestBatch must return a sequence");
    if (!resf) goto done;
    if (PySequence_Fast_GET_SIZE(resf) != n) {
        PyErr_Format(PyExc_ValueError, "rayTestBatch returned %zd results for %zd rays",
                     PySequence_Fast_GET_SIZE(resf), n);
        goto done;
    }
    for (Py_ssize_t i = 0; i < n; i++)
        if (fan_range(PySequence_Fast_GET_ITEM(resf, i), body, h, h2, &e[i], foreign) < 0)
            goto done;
    if (noise)
        for (Py_ssize_t i = 0; i < n; i++) e[i] = e[i] + noise[i];
    for (Py_ssize_t i = 0; i < n; i++) {
        hits[2 * i] = hits[2 * i] + e[i] * nx;
        hits[2 * i + 1] = hits[2 * i + 1] + e[i] * ny;
    }
    rc = 0;
done:
    Py_XDECREF(starts);
    Py_XDECREF(ends);
    Py_XDECREF(kw);
    Py_XDECREF(call_args);
    Py_XDECREF(res);
    Py_XDECREF(resf);
    return rc;
}

static inline int check_fan(PyObject *hypot, double nx, double ny, double tx, double ty,
                            double spacing, Py_ssize_t n_points)
{
    double hn, ht;
    if (py_hypot(hypot, nx, ny, &hn) < 0 || py_hypot(hypot, tx, ty, &ht) < 0) return -1;
    if (fabs(hn - 1) > 1e-6 || fabs(ht - 1) > 1e-6) {
        PyErr_SetString(PyExc_ValueError, "normal and tangent must be unit vectors");
        return -1;
    }
    if (fabs(nx * tx + ny * ty) > 1e-6) {
        PyErr_SetString(PyExc_ValueError, "normal and tangent must be perpendicular");
        return -1;
    }
    if (!(spacing >= 0) || n_points < 0) {
        PyErr_SetString(PyExc_ValueError, "spacing >= 0 and n_points >= 0 required");
        return -1;
    }
    return 0;
}

#endif
