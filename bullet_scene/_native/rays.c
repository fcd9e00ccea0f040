/* The preview sensor's ray fan and hit processing in C (bullet_scene.sensors.PreviewSensor.measure,
 * issue 16).
 *
 * preview_rays(ray_test, px, py, nx, ny, tx, ty, spacing, n_points, h, z, mask, client, body,
 *              noise, hits, offsets) -> (e0, foreign)
 *
 * What measure does around its rayTestBatch call (ray_fan.h's cast_fan, the same fan, call and
 * arithmetic; ``noise``: None or a sequence of n_points + 1 floats, drawn by the caller): the
 * hit points q_i + e_i n into ``hits`` ((n_points + 1, 2)) and e_i - e_0 into ``offsets``
 * ((n_points,)), both float64.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "f64_buffer.h"
#include "ray_fan.h"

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
    PyObject *result = NULL, *noisef = NULL;
    double *off = ov.buf, *e = PyMem_Malloc(sizeof(double) * 2 * (size_t)n), *nz = NULL;
    Py_ssize_t foreign = 0;
    if (!e) {
        PyErr_NoMemory();
        goto done;
    }
    if (noise != Py_None) { /* read before the call: a bad noise argument casts no ray */
        noisef = PySequence_Fast(noise, "noise must be None or a sequence of floats");
        if (!noisef) goto done;
        if (PySequence_Fast_GET_SIZE(noisef) != n) {
            PyErr_SetString(PyExc_ValueError, "noise must hold n_points + 1 floats");
            goto done;
        }
        nz = e + n;
        for (Py_ssize_t i = 0; i < n; i++) {
            nz[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(noisef, i));
            if (nz[i] == -1.0 && PyErr_Occurred()) goto done;
        }
    }
    if (cast_fan(ray_test, px, py, nx, ny, tx, ty, spacing, n, h, z, mask, client, body, nz,
                 hv.buf, e, &foreign) < 0)
        goto done;
    for (Py_ssize_t i = 1; i < n; i++) off[i - 1] = e[i] - e[0];
    result = Py_BuildValue("(dn)", e[0], foreign);
done:
    PyMem_Free(e);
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
