/* A controller FMU's per-sample FMI calls in C (cosim.fmu_slave.ControllerSlave).
 *
 * FmiCalls(version, set_fn, get_fn, step_fn, component, in_vr, n_in_vr, inputs, n_in,
 *          out_vr, slots, outputs, error, names)
 *
 *   version        2 or 3 (FMI 2.0 fmi2SetReal/GetReal/DoStep, or FMI 3.0 fmi3SetFloat64/...)
 *   set_fn, get_fn, step_fn   the addresses of the FMU's own functions (the symbols fmpy loaded
 *                  from the same shared library and calls)
 *   component      the instance pointer (fmpy's ``component``)
 *   in_vr, inputs, out_vr, outputs   the slave's ctypes arrays (c_uint / c_double), held
 *   n_in_vr, n_in  how many input value references and input values (they differ in FMI 3:
 *                  one reference for the preview array)
 *   slots          (i_v_n, i_e, i_u): each output's index in ``outputs``, -1 for one the FMU
 *                  lacks (it reads NaN); the count of the others is the number read
 *   error          the exception class raised on a status above warning (fmpy's
 *                  FMICallException), called as error(function_name, status), as fmpy does
 *   names          (set, get, step): the FMI function names the error names
 *
 * .exchange(f_n, preview) -> (v_n, e, u): inputs[0] = f_n, inputs[1:1+Np] = preview[:Np] (Np =
 *     n_in - 1; preview is ignored when Np = 0), the set call, then the get call, each checked
 *     as fmpy's _call checks (status > warning raises, nothing else is looked at).
 * .step(t, h): the doStep call (noSetFMUStatePriorToCurrentPoint true), checked alike.
 *
 * The same calls with the same arguments as the fmpy path, one Python call instead of fmpy's
 * wrapper, its _call and ctypes' argument conversion each. No arithmetic: the numbers are the
 * FMU's. The function pointer types are the FMI standard's signatures, declared here.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>

typedef int (*fmi2_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*fmi2_get_real)(void *, const unsigned int *, size_t, double *);
typedef int (*fmi2_do_step)(void *, double, double, int);
typedef int (*fmi3_set_f64)(void *, const unsigned int *, size_t, const double *, size_t);
typedef int (*fmi3_get_f64)(void *, const unsigned int *, size_t, double *, size_t);
typedef int (*fmi3_do_step)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* fmpy's check (fmpy.fmi1._FMU._call): a status above fmi2Warning / fmi3Warning raises */
#define FMI_WARNING 1

typedef struct {
    PyObject_HEAD
    int version;
    void *set_fn, *get_fn, *step_fn, *component;
    Py_buffer in_vr, inputs, out_vr, outputs;
    int held; /* how many of the four buffers are held (released in dealloc) */
    size_t n_in_vr, n_in, n_out;
    int slot[3];
    PyObject *error, *names[3];
} FmiCalls;

static int fail(FmiCalls *self, int which, int status)
{
    PyObject *exc = PyObject_CallFunction(self->error, "Oi", self->names[which], status);
    if (exc) {
        PyErr_SetObject((PyObject *)Py_TYPE(exc), exc);
        Py_DECREF(exc);
    }
    return -1;
}

static PyObject *exchange(FmiCalls *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "exchange(f_n, preview) takes 2 arguments");
        return NULL;
    }
    double *in = (double *)self->inputs.buf;
    double f_n = PyFloat_AsDouble(args[0]);
    if (f_n == -1.0 && PyErr_Occurred()) return NULL;
    in[0] = f_n;
    size_t np = self->n_in - 1;
    if (np) {
        PyObject *seq = PySequence_Fast(args[1], "the preview must be a sequence of floats");
        if (!seq) return NULL;
        if ((size_t)PySequence_Fast_GET_SIZE(seq) < np) {
            Py_DECREF(seq);
            PyErr_Format(PyExc_ValueError, "the preview has fewer than the FMU's %zu values", np);
            return NULL;
        }
        PyObject **items = PySequence_Fast_ITEMS(seq);
        for (size_t i = 0; i < np; i++) {
            double x = PyFloat_AsDouble(items[i]);
            if (x == -1.0 && PyErr_Occurred()) { Py_DECREF(seq); return NULL; }
            in[1 + i] = x;
        }
        Py_DECREF(seq);
    }
    const unsigned int *ivr = (const unsigned int *)self->in_vr.buf;
    const unsigned int *ovr = (const unsigned int *)self->out_vr.buf;
    double *out = (double *)self->outputs.buf;
    int st;
    if (self->version == 2) {
        st = ((fmi2_set_real)self->set_fn)(self->component, ivr, self->n_in_vr, in);
        if (st > FMI_WARNING) { fail(self, 0, st); return NULL; }
        st = ((fmi2_get_real)self->get_fn)(self->component, ovr, self->n_out, out);
    } else {
        st = ((fmi3_set_f64)self->set_fn)(self->component, ivr, self->n_in_vr, in, self->n_in);
        if (st > FMI_WARNING) { fail(self, 0, st); return NULL; }
        st = ((fmi3_get_f64)self->get_fn)(self->component, ovr, self->n_out, out, self->n_out);
    }
    if (st > FMI_WARNING) { fail(self, 1, st); return NULL; }
    double v[3];
    for (int j = 0; j < 3; j++) v[j] = self->slot[j] < 0 ? Py_NAN : out[self->slot[j]];
    return Py_BuildValue("(ddd)", v[0], v[1], v[2]);
}

static PyObject *step(FmiCalls *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "step(t, h) takes 2 arguments");
        return NULL;
    }
    double t = PyFloat_AsDouble(args[0]);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    double h = PyFloat_AsDouble(args[1]);
    if (h == -1.0 && PyErr_Occurred()) return NULL;
    int st;
    if (self->version == 2) {
        st = ((fmi2_do_step)self->step_fn)(self->component, t, h, 1);
    } else {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        st = ((fmi3_do_step)self->step_fn)(self->component, t, h, true, &event, &terminate,
                                          &early, &last);
    }
    if (st > FMI_WARNING) { fail(self, 2, st); return NULL; }
    Py_RETURN_NONE;
}

static void *address(PyObject *o, const char *what)
{
    void *p = PyLong_AsVoidPtr(o);
    if (!p && !PyErr_Occurred())
        PyErr_Format(PyExc_ValueError, "FmiCalls: a null %s", what);
    return p;
}

/* hold a writable C-contiguous buffer of at least n items of itemsize bytes */
static int hold(FmiCalls *self, PyObject *o, Py_buffer *b, size_t n, size_t itemsize,
                const char *what)
{
    if (PyObject_GetBuffer(o, b, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) return -1;
    self->held++;
    if ((size_t)b->len < n * itemsize) {
        PyErr_Format(PyExc_ValueError, "FmiCalls: %s holds %zd bytes, %zu needed", what, b->len,
                     n * itemsize);
        return -1;
    }
    return 0;
}

static int init(FmiCalls *self, PyObject *args, PyObject *kw)
{
    PyObject *set_fn, *get_fn, *step_fn, *comp, *in_vr, *inputs, *out_vr, *outputs, *error, *names;
    Py_ssize_t n_in_vr, n_in;
    int s[3];
    (void)kw;
    if (self->held) {
        PyErr_SetString(PyExc_TypeError, "FmiCalls is initialised once");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "iOOOOOnOnO(iii)OOO!", &self->version, &set_fn, &get_fn, &step_fn,
                          &comp, &in_vr, &n_in_vr, &inputs, &n_in, &out_vr, &s[0], &s[1], &s[2],
                          &outputs, &error, &PyTuple_Type, &names))
        return -1;
    if (self->version != 2 && self->version != 3) {
        PyErr_SetString(PyExc_ValueError, "FmiCalls: version must be 2 or 3");
        return -1;
    }
    if (n_in_vr < 1 || n_in < n_in_vr || PyTuple_GET_SIZE(names) != 3) {
        PyErr_SetString(PyExc_ValueError, "FmiCalls: 1 <= n_in_vr <= n_in and 3 names");
        return -1;
    }
    self->n_out = 0;
    for (int j = 0; j < 3; j++) {
        if (s[j] >= 3) {
            PyErr_SetString(PyExc_ValueError, "FmiCalls: an output slot is -1, 0, 1 or 2");
            return -1;
        }
        self->slot[j] = s[j];
        if (s[j] >= 0) self->n_out++;
    }
    for (int j = 0; j < 3; j++)
        if (self->slot[j] >= (int)self->n_out) {
            PyErr_SetString(PyExc_ValueError, "FmiCalls: the output slots are not 0..n-1");
            return -1;
        }
    if (!(self->set_fn = address(set_fn, "set function"))) return -1;
    if (!(self->get_fn = address(get_fn, "get function"))) return -1;
    if (!(self->step_fn = address(step_fn, "doStep function"))) return -1;
    if (!(self->component = address(comp, "component"))) return -1;
    self->n_in_vr = (size_t)n_in_vr;
    self->n_in = (size_t)n_in;
    if (hold(self, in_vr, &self->in_vr, self->n_in_vr, sizeof(unsigned int), "in_vr") < 0 ||
        hold(self, inputs, &self->inputs, self->n_in, sizeof(double), "inputs") < 0 ||
        hold(self, out_vr, &self->out_vr, self->n_out, sizeof(unsigned int), "out_vr") < 0 ||
        hold(self, outputs, &self->outputs, self->n_out, sizeof(double), "outputs") < 0)
        return -1;
    Py_INCREF(error);
    self->error = error;
    for (int j = 0; j < 3; j++) {
        self->names[j] = PyTuple_GET_ITEM(names, j);
        Py_INCREF(self->names[j]);
    }
    return 0;
}

static void dealloc(FmiCalls *self)
{
    Py_buffer *b[4] = {&self->in_vr, &self->inputs, &self->out_vr, &self->outputs};
    for (int i = 0; i < self->held; i++) PyBuffer_Release(b[i]);
    Py_XDECREF(self->error);
    for (int j = 0; j < 3; j++) Py_XDECREF(self->names[j]);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyMethodDef calls_methods[] = {
    {"exchange", (PyCFunction)(void (*)(void))exchange, METH_FASTCALL,
     "exchange(f_n, preview) -> (v_n, e, u): set the inputs, get the outputs"},
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "step(t, h): doStep from t over h"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject FmiCallsType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "cosim._native.fmi_calls.FmiCalls",
    .tp_basicsize = sizeof(FmiCalls),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A controller FMU's per-sample FMI calls (see the module's source comment).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)init,
    .tp_dealloc = (destructor)dealloc,
    .tp_methods = calls_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "cosim._native.fmi_calls",
    "A controller FMU's per-sample FMI calls in one C call each (see cosim.fmu_slave).", -1, NULL,
    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit_fmi_calls(void)
{
    if (PyType_Ready(&FmiCallsType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&FmiCallsType);
    if (PyModule_AddObject(m, "FmiCalls", (PyObject *)&FmiCallsType) < 0) {
        Py_DECREF(&FmiCallsType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
