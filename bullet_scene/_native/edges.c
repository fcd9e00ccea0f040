/* The workpiece's one-point query in C (bullet_scene.workpiece.Workpiece._query_one, issue 16).
 *
 * query_one(table, x, y, hypot) -> (distance, cx, cy, nx, ny, s)
 *
 * table: a C-contiguous float64 array (K, 16), K >= 1, one row per piece in edge order: the
 * kind (0 segment, 1 arc), its plain-float parameters (edge_geometry.h's order, padded with
 * zeros to 10), its start arc length s0, the normals (x, y) that stand at its start and at
 * its end (a junction's pseudo-normal). The closest piece (the first of the least distance),
 * its signed distance, closest point, outward unit normal and arc length, as _query_one
 * computes them: every floating-point operation its own, in its order (built with
 * -ffp-contract=off and -fno-builtin: cos and sin stay the C library's two calls, as
 * math.cos and math.sin make them); hypot is Python's own math.hypot (``hypot``, called).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "edge_geometry.h"
#include "f64_buffer.h"

#define COLS 16

static PyObject *query_one(PyObject *self, PyObject *args)
{
    PyObject *table_o, *hypot;
    double x, y;
    (void)self;
    if (!PyArg_ParseTuple(args, "OddO", &table_o, &x, &y, &hypot)) return NULL;
    if (!PyCallable_Check(hypot)) {
        PyErr_SetString(PyExc_TypeError, "hypot must be callable");
        return NULL;
    }
    Py_buffer tv;
    if (f64_buffer(table_o, &tv, -1, COLS, 0, "table") < 0) return NULL;
    PyObject *result = NULL;
    const double *t = (const double *)tv.buf;
    Py_ssize_t K = tv.shape[0];
    if (K < 1) {
        PyErr_SetString(PyExc_ValueError, "table needs at least one piece");
        goto done;
    }
    double bd = 0.0, bcx = 0.0, bcy = 0.0, bnx = 0.0, bny = 0.0, bs = 0.0;
    for (Py_ssize_t k = 0; k < K; k++) {
        const double *r = t + COLS * k;
        double c[6], d;
        int rc;
        if (r[0] == 0.0) rc = seg_closest(r + 1, x, y, c);
        else if (r[0] == 1.0) rc = arc_closest(hypot, r + 1, x, y, c);
        else {
            PyErr_Format(PyExc_ValueError, "table row %zd: kind must be 0 (segment) or 1 (arc)", k);
            goto done;
        }
        if (rc < 0) goto done;
        double nnx = c[4], nny = c[5];
        if (c[0] != 0.0) { /* at an end: the junction's normal */
            nnx = c[0] < 0.0 ? r[12] : r[14];
            nny = c[0] < 0.0 ? r[13] : r[15];
        }
        if (py_hypot(hypot, x - c[1], y - c[2], &d) < 0) goto done;
        if (k == 0 || d < bd) {
            bd = d; bcx = c[1]; bcy = c[2]; bnx = nnx; bny = nny; bs = r[11] + c[3];
        }
    }
    double sd = (x - bcx) * bnx + (y - bcy) * bny >= 0.0 ? bd : -bd, nx, ny, norm;
    if (fabs(sd) > 1e-12) {
        nx = (x - bcx) / sd;
        ny = (y - bcy) / sd;
    } else {
        nx = bnx;
        ny = bny;
    }
    if (py_hypot(hypot, nx, ny, &norm) < 0) goto done;
    result = Py_BuildValue("(dddddd)", sd, bcx, bcy, nx / norm, ny / norm, bs);
done:
    PyBuffer_Release(&tv);
    return result;
}

static PyMethodDef methods[] = {
    {"query_one", query_one, METH_VARARGS,
     "query_one(table, x, y, hypot) -> (distance, cx, cy, nx, ny, s): Workpiece._query_one "
     "over the pieces' table (the same numbers bit for bit)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.edges",
    "The workpiece's one-point query in C (see bullet_scene.workpiece).", -1, methods,
};

PyMODINIT_FUNC PyInit_edges(void) { return PyModule_Create(&module); }
