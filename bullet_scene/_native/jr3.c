/* The JR3 sensor model's per-sample step in C (bullet_scene.force_noise.Jr3Sensor, issue 16).
 *
 * jr3_step(x, Ad, drive, Lq, w, fx, fy, count, quantise, mode, y)
 *
 * What Jr3Sensor.step and _out do once the noise w is drawn (numpy, the same Generator and
 * order): x <- (x @ Ad.T + f[:, None] * drive) + w @ Lq.T, then y = x[:, -1], rounded to
 * counts (np.round(y / count) * count) when ``quantise``. x (2, s) is updated in place; Ad and
 * Lq are C-contiguous (s, s), drive (s,), w (2, s), y (2,), all float64.
 *
 * The two products are numpy's matmuls, which OpenBLAS computes with fused multiply-adds in
 * its own order: ``mode`` is the form the Python side's import-time probe found to reproduce
 * them bit for bit (0: acc = +0, then acc = fma(a_k, b_k, acc) for k = 0..s-1; 1: acc =
 * a_0 b_0, then the fma chain; 2: the plain sum from k = 0), so that the step gives the same
 * bits (built with -ffp-contract=off). np.round is rint (half to even, the sign of zero kept).
 *
 * jr3_plan(x, Ad, drive, Lq, w, count, quantise, mode) -> plan, then jr3_run(plan, fx, fy, y)
 * sample after sample: the same step with the operands' buffers checked and held once.
 *
 * small_matmul(a, B, mode, out): out = a @ B.T in form ``mode`` (a (2, s), B (s, s)), for the
 * probe.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "f64_buffer.h"

#define MAX_STAGES 8

/* sum_k a[k] b[k] in form mode */
static inline double dot(int mode, const double *a, const double *b, Py_ssize_t s)
{
    double acc;
    Py_ssize_t k = 0;
    if (mode == 0) acc = 0.0;
    else acc = a[k] * b[k], k = 1;
    for (; k < s; k++) acc = mode == 2 ? acc + a[k] * b[k] : fma(a[k], b[k], acc);
    return acc;
}

/* the step once every operand is a float64 C array (x (2, s) updated, y (2,) written) */
static void step_core(double *x, const double *ad, const double *dr, const double *lq,
                      const double *w, Py_ssize_t s, double fx, double fy, double count,
                      int quantise, int mode, double *y)
{
    double nx[2 * MAX_STAGES];
    const double f[2] = {fx, fy};
    for (int i = 0; i < 2; i++)
        for (Py_ssize_t j = 0; j < s; j++) {
            double a = dot(mode, x + i * s, ad + j * s, s) + f[i] * dr[j];
            nx[i * s + j] = a + dot(mode, w + i * s, lq + j * s, s);
        }
    memcpy(x, nx, sizeof(double) * 2 * (size_t)s);
    for (int i = 0; i < 2; i++) {
        double v = x[i * s + s - 1];
        y[i] = quantise ? rint(v / count) * count : v;
    }
}

static int check_mode(int mode)
{
    if (mode < 0 || mode > 2) {
        PyErr_SetString(PyExc_ValueError, "mode must be 0, 1 or 2");
        return -1;
    }
    return 0;
}

static PyObject *jr3_step(PyObject *self, PyObject *args)
{
    PyObject *x_o, *ad_o, *dr_o, *lq_o, *w_o, *y_o;
    double fx, fy, count;
    int quantise, mode;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOOOdddpiO", &x_o, &ad_o, &dr_o, &lq_o, &w_o, &fx, &fy, &count,
                          &quantise, &mode, &y_o))
        return NULL;
    if (check_mode(mode) < 0) return NULL;
    Py_buffer xv, av, dv, lv, wv, yv;
    /* the stage count s from x's shape (2, s); its layout is checked next */
    if (PyObject_GetBuffer(x_o, &xv, PyBUF_STRIDES) < 0) return NULL;
    Py_ssize_t s = xv.ndim == 2 && xv.shape[0] == 2 ? xv.shape[1] : 0;
    PyBuffer_Release(&xv);
    if (s < 1 || s > MAX_STAGES) {
        PyErr_Format(PyExc_ValueError, "x must be (2, s) with 1 <= s <= %d", MAX_STAGES);
        return NULL;
    }
    if (f64_buffer(x_o, &xv, 2, s, 1, "x") < 0) return NULL;
    PyObject *result = NULL;
    int have_a = 0, have_d = 0, have_l = 0, have_w = 0, have_y = 0;
    if (f64_buffer(ad_o, &av, s, s, 0, "Ad") < 0) goto done;
    have_a = 1;
    if (f64_buffer(dr_o, &dv, s, 0, 0, "drive") < 0) goto done;
    have_d = 1;
    if (f64_buffer(lq_o, &lv, s, s, 0, "Lq") < 0) goto done;
    have_l = 1;
    if (f64_buffer(w_o, &wv, 2, s, 0, "w") < 0) goto done;
    have_w = 1;
    if (f64_buffer(y_o, &yv, 2, 0, 1, "y") < 0) goto done;
    have_y = 1;
    step_core(xv.buf, av.buf, dv.buf, lv.buf, wv.buf, s, fx, fy, count, quantise, mode, yv.buf);
    result = Py_None;
    Py_INCREF(result);
done:
    PyBuffer_Release(&xv);
    if (have_a) PyBuffer_Release(&av);
    if (have_d) PyBuffer_Release(&dv);
    if (have_l) PyBuffer_Release(&lv);
    if (have_w) PyBuffer_Release(&wv);
    if (have_y) PyBuffer_Release(&yv);
    return result;
}

static PyObject *small_matmul(PyObject *self, PyObject *args)
{
    PyObject *a_o, *b_o, *o_o;
    int mode;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOiO", &a_o, &b_o, &mode, &o_o)) return NULL;
    if (check_mode(mode) < 0) return NULL;
    Py_buffer bv, av, ov;
    if (PyObject_GetBuffer(b_o, &bv, PyBUF_STRIDES) < 0) return NULL;
    Py_ssize_t s = bv.ndim == 2 && bv.shape[0] == bv.shape[1] ? bv.shape[0] : 0;
    PyBuffer_Release(&bv);
    if (s < 1 || s > MAX_STAGES) {
        PyErr_Format(PyExc_ValueError, "B must be (s, s) with 1 <= s <= %d", MAX_STAGES);
        return NULL;
    }
    if (f64_buffer(b_o, &bv, s, s, 0, "B") < 0) return NULL;
    if (f64_buffer(a_o, &av, 2, s, 0, "a") < 0) {
        PyBuffer_Release(&bv);
        return NULL;
    }
    if (f64_buffer(o_o, &ov, 2, s, 1, "out") < 0) {
        PyBuffer_Release(&bv);
        PyBuffer_Release(&av);
        return NULL;
    }
    const double *a = av.buf, *b = bv.buf;
    double *o = ov.buf;
    for (int i = 0; i < 2; i++)
        for (Py_ssize_t j = 0; j < s; j++) o[i * s + j] = dot(mode, a + i * s, b + j * s, s);
    PyBuffer_Release(&bv);
    PyBuffer_Release(&av);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

/* A plan: jr3_step's operands but the force and the reading, their views held (the arrays
 * kept alive and unresized) for jr3_run to step sample after sample */
enum { P_X, P_AD, P_DR, P_LQ, P_W, NOPS };

typedef struct {
    Py_buffer v[NOPS];
    int held;
    Py_ssize_t s;
    double count;
    int quantise, mode;
} Plan;

static const char *PLAN = "bullet_scene._native.jr3.Plan";

static void plan_free(PyObject *capsule)
{
    Plan *p = PyCapsule_GetPointer(capsule, PLAN);
    if (!p) return;
    for (int k = 0; k < p->held; k++) PyBuffer_Release(&p->v[k]);
    PyMem_Free(p);
}

/* jr3_plan(x, Ad, drive, Lq, w, count, quantise, mode) -> plan (the checks of jr3_step) */
static PyObject *jr3_plan(PyObject *self, PyObject *args)
{
    PyObject *o[NOPS];
    double count;
    int quantise, mode;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOOOdpi", &o[P_X], &o[P_AD], &o[P_DR], &o[P_LQ], &o[P_W],
                          &count, &quantise, &mode))
        return NULL;
    if (check_mode(mode) < 0) return NULL;
    Py_buffer xv;
    if (PyObject_GetBuffer(o[P_X], &xv, PyBUF_STRIDES) < 0) return NULL;
    Py_ssize_t s = xv.ndim == 2 && xv.shape[0] == 2 ? xv.shape[1] : 0;
    PyBuffer_Release(&xv);
    if (s < 1 || s > MAX_STAGES) {
        PyErr_Format(PyExc_ValueError, "x must be (2, s) with 1 <= s <= %d", MAX_STAGES);
        return NULL;
    }
    Plan *p = PyMem_Calloc(1, sizeof(Plan));
    if (!p) return PyErr_NoMemory();
    p->s = s; p->count = count; p->quantise = quantise; p->mode = mode;
    const Py_ssize_t rows[NOPS] = {2, s, s, s, 2}, cols[NOPS] = {s, s, 0, s, s};
    const int writable[NOPS] = {1, 0, 0, 0, 0};
    const char *names[NOPS] = {"x", "Ad", "drive", "Lq", "w"};
    for (; p->held < NOPS; p->held++)
        if (f64_buffer(o[p->held], &p->v[p->held], rows[p->held], cols[p->held],
                       writable[p->held], names[p->held]) < 0)
            break;
    PyObject *cap = p->held == NOPS ? PyCapsule_New(p, PLAN, plan_free) : NULL;
    if (!cap) {
        for (int k = 0; k < p->held; k++) PyBuffer_Release(&p->v[k]);
        PyMem_Free(p);
    }
    return cap;
}

/* jr3_run(plan, fx, fy, y): jr3_step with the plan's operands (w drawn into beforehand) */
static PyObject *jr3_run(PyObject *self, PyObject *const *a, Py_ssize_t na)
{
    (void)self;
    if (na != 4) {
        PyErr_SetString(PyExc_TypeError, "jr3_run(plan, fx, fy, y) takes 4 arguments");
        return NULL;
    }
    Plan *p = PyCapsule_GetPointer(a[0], PLAN);
    if (!p) return NULL;
    double fx = PyFloat_AsDouble(a[1]), fy = PyFloat_AsDouble(a[2]);
    if (PyErr_Occurred()) return NULL;
    Py_buffer yv;
    if (f64_buffer(a[3], &yv, 2, 0, 1, "y") < 0) return NULL;
    step_core(p->v[P_X].buf, p->v[P_AD].buf, p->v[P_DR].buf, p->v[P_LQ].buf, p->v[P_W].buf,
              p->s, fx, fy, p->count, p->quantise, p->mode, yv.buf);
    PyBuffer_Release(&yv);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"jr3_plan", jr3_plan, METH_VARARGS,
     "jr3_plan(x, Ad, drive, Lq, w, count, quantise, mode) -> plan: jr3_step's operands but "
     "the force and the reading, checked once and held."},
    {"jr3_run", (PyCFunction)(void (*)(void))jr3_run, METH_FASTCALL,
     "jr3_run(plan, fx, fy, y): jr3_step with a plan's operands (bit-identical)."},
    {"jr3_step", jr3_step, METH_VARARGS,
     "jr3_step(x, Ad, drive, Lq, w, fx, fy, count, quantise, mode, y): Jr3Sensor.step after "
     "the noise draw w, x updated in place, the reading written to y (bit-identical to numpy's "
     "form where ``mode`` reproduces its matmuls)."},
    {"small_matmul", small_matmul, METH_VARARGS,
     "small_matmul(a, B, mode, out): out = a @ B.T (a (2, s)) in form ``mode``, for the "
     "import-time probe of numpy's matmul."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.jr3",
    "The JR3 sensor model's per-sample step in C (see bullet_scene.force_noise).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_jr3(void) { return PyModule_Create(&module); }
