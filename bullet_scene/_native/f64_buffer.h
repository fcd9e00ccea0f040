/* A numpy array's memory as the compiled paths read and write it (jr3.c, rays.c, preview.c).
 *
 * f64_buffer(o, view, rows, cols, writable, name): view of o as a C-contiguous float64 array
 * of shape (rows, cols) when cols > 0, (rows,) when cols == 0 (rows < 0: any number of rows),
 * writable when asked; 0, or -1 with a ValueError naming the array and the shape it must have
 * (not a buffer, not contiguous, read-only and a wrong shape or type read alike).
 */
#ifndef F64_BUFFER_H
#define F64_BUFFER_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

static inline int f64_buffer(PyObject *o, Py_buffer *view, Py_ssize_t rows, Py_ssize_t cols,
                             int writable, const char *name)
{
    int ok = PyObject_GetBuffer(o, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT
                                | (writable ? PyBUF_WRITABLE : 0)) == 0;
    if (!ok) {
        PyErr_Clear();
        view->obj = NULL;
    }
    ok = ok && view->itemsize == 8 && view->format && strcmp(view->format, "d") == 0;
    if (ok && cols > 0) ok = view->ndim == 2 && view->shape[1] == cols
                             && (rows < 0 || view->shape[0] == rows);
    else if (ok) ok = view->ndim == 1 && (rows < 0 || view->shape[0] == rows);
    if (ok) return 0;
    if (view->obj) PyBuffer_Release(view);
    const char *w = writable ? " writable" : "";
    if (cols > 0 && rows < 0)
        PyErr_Format(PyExc_ValueError, "%s must be a%s C-contiguous float64 array (M, %zd)",
                     name, w, cols);
    else if (cols > 0)
        PyErr_Format(PyExc_ValueError, "%s must be a%s C-contiguous float64 array (%zd, %zd)",
                     name, w, rows, cols);
    else if (rows < 0)
        PyErr_Format(PyExc_ValueError, "%s must be a%s C-contiguous float64 array (N,)", name, w);
    else
        PyErr_Format(PyExc_ValueError, "%s must be a%s C-contiguous float64 array (%zd,)", name,
                     w, rows);
    return -1;
}

#endif
