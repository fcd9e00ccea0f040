/* CPython's math functions as the compiled paths that must give the Python form's bits need
 * them (substeps.c, preview.c, setpoint.c, edges.c; through edge_geometry.h, ray_fan.h).
 *
 * math.hypot is not the C library's hypot (CPython has its own correctly rounded algorithm), so
 * it is called through Python; math.atan2 is the C library's after CPython's own special cases,
 * which are reproduced here, as is the float remainder (x % y).
 */
#ifndef PY_MATH_H
#define PY_MATH_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* *out = fn(a, b) for fn = math.hypot; -1 with an exception set on failure */
static int py_hypot(PyObject *fn, double a, double b, double *out)
{
    PyObject *args[2] = {PyFloat_FromDouble(a), PyFloat_FromDouble(b)};
    PyObject *res = NULL;
    if (args[0] && args[1]) res = PyObject_Vectorcall(fn, args, 2, NULL);
    Py_XDECREF(args[0]);
    Py_XDECREF(args[1]);
    if (!res) return -1;
    *out = PyFloat_AsDouble(res);
    Py_DECREF(res);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* *gt = (math.hypot(a, b) > bound) where only the comparison is wanted: the C library's hypot
 * and CPython's are both within one ulp of the exact value, so where the C one is more than
 * 1e-12 (relative) away from the bound both compare the same; only nearer (or NaN) is CPython's
 * called. 0, or -1 with an exception set. */
static int py_hypot_gt(PyObject *fn, double a, double b, double bound, int *gt)
{
    double h = hypot(a, b), tol = fabs(bound) * 1e-12;
    if (h > bound + tol) { *gt = 1; return 0; }
    if (h < bound - tol) { *gt = 0; return 0; }
    if (py_hypot(fn, a, b, &h) < 0) return -1;
    *gt = h > bound;
    return 0;
}

/* CPython's math.atan2 (Modules/mathmodule.c m_atan2): its special cases, then the C library */
static inline double py_atan2(double y, double x)
{
    if (isnan(x) || isnan(y)) return NAN;
    if (isinf(y)) {
        if (isinf(x)) return copysign((copysign(1., x) == 1. ? 0.25 : 0.75) * M_PI, y);
        return copysign(0.5 * M_PI, y);
    }
    if (isinf(x) || y == 0.) return copysign(copysign(1., x) == 1. ? 0. : M_PI, y);
    return atan2(y, x);
}

/* CPython's float remainder vx % wx (Objects/floatobject.c float_rem; wx != 0): the sign of
 * the divisor */
static inline double py_fmod(double vx, double wx)
{
    double mod = fmod(vx, wx);
    if (mod) {
        if ((wx < 0) != (mod < 0)) mod += wx;
    } else {
        mod = copysign(0.0, wx);
    }
    return mod;
}

#endif
