/* The run table's cells in C: its CSV line (cosim.sample.format_row) and the truth probe's
 * normal error (cosim.observers.TruthProbe).
 *
 * format_row(values, preview, floating) -> str
 *
 * Each of ``values`` (a tuple) and then of ``preview`` (a list), joined by ",": a float, or an
 * instance of ``floating`` (numpy.floating), as repr(float(v)) (CPython's float repr,
 * PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0): the round-trip shortest form), anything
 * else as str(v). The same text as the Python form, character for character.
 *
 * A float's repr is float_repr.h's exact-integer form where it answers (a run table's
 * magnitudes: about 0.07 us a cell against dtoa's 0.45), else CPython's; a row of floats and
 * ASCII str cells only (the usual row) is written into one buffer, without an object a cell.
 *
 * normal_error(nx, ny, hx, hy, mode) -> float
 *
 * math.atan2(nx*hy - ny*hx, float(n @ h)) of two 2-vectors n = (nx, ny), h = (hx, hy) as the
 * probe computes it on numpy arrays, with numpy's dot in the form ``mode`` (which form numpy's
 * BLAS uses is probed at run time: cosim.observers._dot_mode). Built without FMA contraction,
 * so each product and sum is rounded as numpy's scalars round it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "float_repr.h"
#include "../../bullet_scene/_native/py_math.h"

/* repr(x) of a double into buf (at least 32 bytes): the exact-integer fast form of
 * float_repr.h where it answers, else CPython's own (PyOS_double_to_string). Returns the
 * length, or -1 with an exception set. */
static int repr_into(double x, char *buf)
{
    int n = fast_float_repr(x, buf);
    if (n > 0) return n;
    char *s = PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0, NULL);
    if (!s) return -1;
    n = (int)strlen(s);
    if (n > 31) { /* cannot happen: repr of a double is at most 24 characters */
        PyMem_Free(s);
        PyErr_SetString(PyExc_RuntimeError, "float repr longer than expected");
        return -1;
    }
    memcpy(buf, s, (size_t)n + 1);
    PyMem_Free(s);
    return n;
}

static PyObject *cell(PyObject *v, PyObject *floating)
{
    double x;
    if (PyFloat_Check(v)) {
        x = PyFloat_AS_DOUBLE(v);
    } else {
        int is = PyObject_IsInstance(v, floating);
        if (is < 0) return NULL;
        if (!is) return PyObject_Str(v);
        x = PyFloat_AsDouble(v); /* float(v): numpy's __float__ */
        if (x == -1.0 && PyErr_Occurred()) return NULL;
    }
    char buf[32];
    int n = repr_into(x, buf);
    if (n < 0) return NULL;
    return PyUnicode_FromStringAndSize(buf, n);
}

static PyObject *py_float_repr(PyObject *self, PyObject *arg)
{
    (void)self;
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    char buf[32];
    int n = repr_into(x, buf);
    if (n < 0) return NULL;
    return PyUnicode_FromStringAndSize(buf, n);
}

static PyObject *py_fast_float_repr(PyObject *self, PyObject *arg)
{
    (void)self;
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    char buf[32];
    int n = fast_float_repr(x, buf);
    if (n <= 0) Py_RETURN_NONE;
    return PyUnicode_FromStringAndSize(buf, n);
}

/* The usual row, floats (numpy.float64 is one) and exact ASCII str cells only, written
 * straight into one buffer: no object per cell. NULL without an exception when a cell is of
 * another kind (the general path then makes the row). No Python code runs in it, so the
 * preview list cannot change under it. */
static PyObject *row_direct(PyObject *const *values, Py_ssize_t nv, PyObject *preview)
{
    Py_ssize_t n = nv + PyList_GET_SIZE(preview);
    size_t size = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *v = i < nv ? values[i] : PyList_GET_ITEM(preview, i - nv);
        if (PyFloat_Check(v)) size += 32;
        else if (PyUnicode_CheckExact(v) && PyUnicode_IS_ASCII(v))
            size += (size_t)PyUnicode_GET_LENGTH(v) + 1;
        else return NULL;
    }
    char stack[4096], *buf = size <= sizeof stack ? stack : PyMem_Malloc(size);
    if (!buf) return PyErr_NoMemory();
    char *o = buf;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *v = i < nv ? values[i] : PyList_GET_ITEM(preview, i - nv);
        if (i) *o++ = ',';
        if (PyFloat_Check(v)) {
            int len = repr_into(PyFloat_AS_DOUBLE(v), o);
            if (len < 0) {
                if (buf != stack) PyMem_Free(buf);
                return NULL;
            }
            o += len;
        } else {
            Py_ssize_t len = PyUnicode_GET_LENGTH(v);
            memcpy(o, PyUnicode_DATA(v), (size_t)len);
            o += len;
        }
    }
    PyObject *out = PyUnicode_FromStringAndSize(buf, o - buf);
    if (buf != stack) PyMem_Free(buf);
    return out;
}

/* the line of values (a tuple) and preview (a list): the direct buffer where it can, else one
 * str a cell, joined */
static PyObject *row_of(PyObject *values, PyObject *preview, PyObject *floating)
{
    PyObject *direct = row_direct(((PyTupleObject *)values)->ob_item, PyTuple_GET_SIZE(values),
                                  preview);
    if (direct || PyErr_Occurred()) return direct;
    Py_ssize_t nv = PyTuple_GET_SIZE(values), np_ = PyList_GET_SIZE(preview);
    PyObject *cells = PyList_New(nv + np_);
    if (!cells) return NULL;
    for (Py_ssize_t i = 0; i < nv + np_; i++) {
        /* the preview list is read as it is now (a size change while converting is caught) */
        if (i >= nv && PyList_GET_SIZE(preview) != np_) {
            PyErr_SetString(PyExc_RuntimeError, "the preview list changed size");
            Py_DECREF(cells);
            return NULL;
        }
        PyObject *v = i < nv ? PyTuple_GET_ITEM(values, i) : PyList_GET_ITEM(preview, i - nv);
        Py_INCREF(v);
        PyObject *c = cell(v, floating);
        Py_DECREF(v);
        if (!c) {
            Py_DECREF(cells);
            return NULL;
        }
        PyList_SET_ITEM(cells, i, c);
    }
    PyObject *sep = PyUnicode_FromString(",");
    PyObject *out = sep ? PyUnicode_Join(sep, cells) : NULL;
    Py_XDECREF(sep);
    Py_DECREF(cells);
    return out;
}

static PyObject *format_row(PyObject *self, PyObject *args)
{
    PyObject *values, *preview, *floating;
    (void)self;
    if (!PyArg_ParseTuple(args, "O!O!O", &PyTuple_Type, &values, &PyList_Type, &preview,
                          &floating))
        return NULL;
    return row_of(values, preview, floating);
}

/* the value in obj's slot of member descriptor d (borrowed; NULL with AttributeError when
 * unset), or NULL with TypeError when d is not an object slot of obj's type */
static PyObject *slot_value(PyObject *obj, PyObject *d)
{
    if (Py_TYPE(d) != &PyMemberDescr_Type) {
        PyErr_SetString(PyExc_TypeError, "format_slots: not a member descriptor");
        return NULL;
    }
    PyMemberDescrObject *md = (PyMemberDescrObject *)d;
    if (md->d_member->type != T_OBJECT_EX || !PyObject_TypeCheck(obj, PyDescr_TYPE(md))) {
        PyErr_SetString(PyExc_TypeError, "format_slots: not an object slot of this type");
        return NULL;
    }
    PyObject *v = *(PyObject **)((char *)obj + md->d_member->offset);
    if (!v) PyErr_Format(PyExc_AttributeError, "%s", md->d_member->name);
    return v;
}

#define MAX_SLOTS 64

/* format_row of the record obj read straight from its slots: the fixed cells of the member
 * descriptors ``fixed`` (a tuple), then the items of the list in slot ``preview``; None when
 * that is not a list (the caller then formats the record its own way) */
static PyObject *format_slots(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    if (nargs != 4 || !PyTuple_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "format_slots(record, fixed, preview, floating): fixed "
                        "must be a tuple of member descriptors");
        return NULL;
    }
    PyObject *obj = args[0], *fixed = args[1], *floating = args[3];
    Py_ssize_t nv = PyTuple_GET_SIZE(fixed);
    if (nv > MAX_SLOTS) {
        PyErr_SetString(PyExc_ValueError, "format_slots: too many fields");
        return NULL;
    }
    PyObject *preview = slot_value(obj, args[2]);
    if (!preview) return NULL;
    if (!PyList_CheckExact(preview)) Py_RETURN_NONE;
    PyObject *vals[MAX_SLOTS];
    for (Py_ssize_t i = 0; i < nv; i++) {
        vals[i] = slot_value(obj, PyTuple_GET_ITEM(fixed, i));
        if (!vals[i]) return NULL;
    }
    /* the usual row runs no Python code, so the borrowed values stay valid; the general path
     * may (str of a cell), so it gets a tuple of its own */
    PyObject *direct = row_direct(vals, nv, preview);
    if (direct || PyErr_Occurred()) return direct;
    PyObject *values = PyTuple_New(nv);
    if (!values) return NULL;
    for (Py_ssize_t i = 0; i < nv; i++) {
        Py_INCREF(vals[i]);
        PyTuple_SET_ITEM(values, i, vals[i]);
    }
    Py_INCREF(preview);
    PyObject *out = row_of(values, preview, floating);
    Py_DECREF(preview);
    Py_DECREF(values);
    return out;
}

/* numpy's 0.0 + ddot(2, n, h): mode 0 sums the products in order (a BLAS, or numpy's own loop,
 * without fused multiply-adds), mode 1 accumulates them by fused multiply-adds from zero
 * (OpenBLAS's ddot tail on a CPU with FMA) */
static double dot2(double nx, double ny, double hx, double hy, int mode)
{
    double d = 0.0;
    if (mode == 1) {
        d = fma(hx, nx, d);
        d = fma(hy, ny, d);
    } else {
        d += hx * nx;
        d += hy * ny;
    }
    return 0.0 + d;
}

/* the four doubles and the mode of dot2 / normal_error; 0, or -1 with an exception set */
static int vec_args(PyObject *const *args, Py_ssize_t nargs, const char *name, double v[4],
                    int *mode)
{
    if (nargs != 5) {
        PyErr_Format(PyExc_TypeError, "%s takes 5 arguments (nx, ny, hx, hy, mode)", name);
        return -1;
    }
    for (int i = 0; i < 4; i++) {
        v[i] = PyFloat_AsDouble(args[i]);
        if (v[i] == -1.0 && PyErr_Occurred()) return -1;
    }
    long m = PyLong_AsLong(args[4]);
    if (m == -1 && PyErr_Occurred()) return -1;
    if (m != 0 && m != 1) {
        PyErr_Format(PyExc_ValueError, "%s: mode must be 0 or 1, not %ld", name, m);
        return -1;
    }
    *mode = (int)m;
    return 0;
}

static PyObject *py_dot2(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    double v[4];
    int mode;
    if (vec_args(args, nargs, "dot2", v, &mode) < 0) return NULL;
    return PyFloat_FromDouble(dot2(v[0], v[1], v[2], v[3], mode));
}

static PyObject *normal_error(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    double v[4];
    int mode;
    if (vec_args(args, nargs, "normal_error", v, &mode) < 0) return NULL;
    double cross = v[0] * v[3] - v[1] * v[2];
    return PyFloat_FromDouble(py_atan2(cross, dot2(v[0], v[1], v[2], v[3], mode)));
}

static PyMethodDef methods[] = {
    {"float_repr", py_float_repr, METH_O,
     "float_repr(x) -> str: repr(float(x)) as format_row writes it."},
    {"fast_float_repr", py_fast_float_repr, METH_O,
     "fast_float_repr(x) -> str | None: repr(float(x)) by the exact-integer form, or None "
     "where it leaves x to CPython's (subnormals, |x| outside [1e-15, 1e16), ties)."},
    {"format_row", format_row, METH_VARARGS,
     "format_row(values, preview, floating) -> str: the cells joined by ',', floats (and "
     "instances of floating) as repr(float(v)), the rest as str(v)."},
    {"format_slots", (PyCFunction)(void (*)(void))format_slots, METH_FASTCALL,
     "format_slots(record, fixed, preview, floating) -> str | None: format_row of the values "
     "in record's slots of the member descriptors fixed (a tuple) and of the list in slot "
     "preview; None when that is not a list."},
    {"dot2", (PyCFunction)(void (*)(void))py_dot2, METH_FASTCALL,
     "dot2(nx, ny, hx, hy, mode) -> float: numpy's n @ h of two 2-vectors in the form mode "
     "(0: products summed in order, 1: fused multiply-adds from zero)."},
    {"normal_error", (PyCFunction)(void (*)(void))normal_error, METH_FASTCALL,
     "normal_error(nx, ny, hx, hy, mode) -> float: math.atan2(nx*hy - ny*hx, n @ h), the dot "
     "as dot2's mode."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "cosim._native.rows",
    "The run table's cells in C (see cosim.sample.format_row, cosim.observers.TruthProbe).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_rows(void) { return PyModule_Create(&module); }
