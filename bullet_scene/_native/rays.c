/* The preview sensor's ray fan and hit processing in C (bullet_scene.sensors.PreviewSensor.measure,
 * issue 16).
 *
 * preview_rays(ray_test, px, py, nx, ny, tx, ty, spacing, n_points, h, z, mask, client, body,
 *              noise, hits, offsets) -> (e0, foreign)
 *
 * What measure does around its rayTestBatch call, in the same floating-point operations and
 * order (built with -ffp-contract=off): the fan of ray_fan_floats (q_i = p + (i spacing) t,
 * starts q_i + h n, ends start - 2h n, at height z), the call ``ray_test(starts, ends,
 * numThreads=1, collisionFilterMask=mask, physicsClientId=client)`` (ray_test: the pybullet
 * function or a proxy's, called as measure calls it), each ray's range e_i = h - 2h fraction
 * where it hit ``body`` (else NaN; a hit on another body counts as foreign), plus noise[i]
 * (``noise``: None or a sequence of n_points + 1 floats, drawn by the caller), and writes the
 * hit points q_i + e_i n to ``hits`` ((n_points + 1, 2)) and e_i - e_0 to ``offsets``
 * ((n_points,)), both float64.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "f64_buffer.h"

static PyObject *point3(double x, double y, double z)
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
static int ray_range(PyObject *r, long body, double h, double h2, double *e, Py_ssize_t *foreign)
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

static PyObject *preview_rays(PyObject *self, PyObject *args)
{
    PyObject *ray_test, *noise, *hits_o, *off_o;
    double px, py, nx, ny, tx, ty, spacing, h, z;
    Py_ssize_t np_;
    long mask, client, body;
    (void)self;
    if (!PyArg_ParseTuple(args, "OdddddddnddlllOOO", &ray_test, &px, &py, &nx, &ny, &tx, &ty,
                          &spacing, &np_, &h, &z, &mask, &client, &body, &noise, &hits_o,
                          &off_o))
        return NULL;
    if (np_ < 0) {
        PyErr_SetString(PyExc_ValueError, "n_points must be >= 0");
        return NULL;
    }
    Py_ssize_t n = np_ + 1;
    Py_buffer hv, ov;
    if (f64_buffer(hits_o, &hv, n, 2, 1, "hits") < 0) return NULL;
    if (f64_buffer(off_o, &ov, np_, 0, 1, "offsets") < 0) {
        PyBuffer_Release(&hv);
        return NULL;
    }
    PyObject *result = NULL, *starts = PyList_New(n), *ends = PyList_New(n), *kw = NULL;
    PyObject *res = NULL, *resf = NULL, *noisef = NULL, *call_args = NULL;
    double *hits = hv.buf, *off = ov.buf, *e = NULL;
    Py_ssize_t foreign = 0;
    if (!starts || !ends) goto done;
    double h2 = 2.0 * h;
    for (Py_ssize_t i = 0; i < n; i++) { /* ray_fan_floats, then measure's two lists */
        double d = (double)i * spacing;
        double qx = px + d * tx, qy = py + d * ty;
        double sx = qx + h * nx, sy = qy + h * ny;
        hits[2 * i] = qx; /* q_i, until the range is known */
        hits[2 * i + 1] = qy;
        PyObject *s = point3(sx, sy, z);
        if (!s) goto done;
        PyList_SET_ITEM(starts, i, s);
        PyObject *en = point3(sx - h2 * nx, sy - h2 * ny, z);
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
    e = PyMem_Malloc(sizeof(double) * (size_t)n);
    if (!e) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t i = 0; i < n; i++)
        if (ray_range(PySequence_Fast_GET_ITEM(resf, i), body, h, h2, &e[i], &foreign) < 0)
            goto done;
    if (noise != Py_None) {
        noisef = PySequence_Fast(noise, "noise must be None or a sequence of floats");
        if (!noisef) goto done;
        if (PySequence_Fast_GET_SIZE(noisef) != n) {
            PyErr_SetString(PyExc_ValueError, "noise must hold n_points + 1 floats");
            goto done;
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            double v = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(noisef, i));
            if (v == -1.0 && PyErr_Occurred()) goto done;
            e[i] = e[i] + v;
        }
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        hits[2 * i] = hits[2 * i] + e[i] * nx;
        hits[2 * i + 1] = hits[2 * i + 1] + e[i] * ny;
    }
    for (Py_ssize_t i = 1; i < n; i++) off[i - 1] = e[i] - e[0];
    result = Py_BuildValue("(dn)", e[0], foreign);
done:
    PyMem_Free(e);
    Py_XDECREF(starts);
    Py_XDECREF(ends);
    Py_XDECREF(kw);
    Py_XDECREF(call_args);
    Py_XDECREF(res);
    Py_XDECREF(resf);
    Py_XDECREF(noisef);
    PyBuffer_Release(&hv);
    PyBuffer_Release(&ov);
    return result;
}

static PyMethodDef methods[] = {
    {"preview_rays", preview_rays, METH_VARARGS,
     "preview_rays(ray_test, px, py, nx, ny, tx, ty, spacing, n_points, h, z, mask, client, body, "
     "noise, hits, offsets) -> (e0, foreign): PreviewSensor.measure's fan, ray test and hit "
     "processing (the same numbers bit for bit)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.rays",
    "The preview sensor's ray fan and hit processing in C (see bullet_scene.sensors).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_rays(void) { return PyModule_Create(&module); }
