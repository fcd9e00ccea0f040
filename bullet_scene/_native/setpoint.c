/* The physical arm's per-sample set-point path in one C call (bullet_scene.joint_servo).
 *
 * arm_setpoint(ctrl, xyz, z) -> bool
 *
 * What PhysicalArmController.set_setpoint does for a set-point on the held IK branch, in the
 * same IEEE operations in the same order (built with -ffp-contract=off -fno-builtin: no fused
 * multiply-add, no sin/cos pair merged into sincos), so that the controller's state after it is
 * the Python path's bit for bit:
 *
 * 1. the wrist pose t06 = t0tcp T_tcp6 (kinematics.wrist_from_tcp; see "the wrist pose"),
 * 2. the closed-form IK of the held branch (kinematics.ik_config: CPython's math.atan2, acos,
 *    sqrt, cos, sin, i.e. the C library's, math.hypot called through Python; each joint shifted
 *    by the 2 pi multiple nearest the previous set-point, Python's round-half-even round()),
 * 3. the joint-limit check (kinematics.ik_within_limits),
 * 4. the set-point bookkeeping (ctrl._setpoints, ctrl._k, the old set-points dropped),
 * 5. the reference shaping (servo_law.h's shape_into), written into the plan's float64 array of
 *    n rows of 6 (ctrl._refs, which becomes ctrl._ref_rows: the compiled sub-step loop and
 *    PhysicalArmController.substep read either form) and ctrl._zi,
 * 6. the joint read (getJointStates) and the gravity feed-forward (calculateInverseDynamics
 *    at the joint angles read: ctrl._gravity), both through the robot's pybullet object with the
 *    Python path's arguments, and ctrl._i = 0.
 *
 * It answers False, having changed nothing, wherever the Python path must speak or decide:
 * no plan (ctrl._native_plan None: no compiled IK for this controller), ctrl.native None (the
 * Python form asked for), before reset() or before the sub-steps are done (RuntimeError), a
 * point that is not 2 (with z) or 3 finite floats (CosimError), out of reach or beyond a joint
 * limit (IKError), a missing set-point (KeyError), a wrist position coordinate whose zero's
 * sign numpy's product could give otherwise (see below). The caller then runs the Python path, which raises its own errors with its own
 * messages. An exception from pybullet, or a failed allocation, propagates (NULL).
 *
 * The wrist pose. numpy's 4x4 product t0tcp @ T_tcp6 goes to BLAS (fused multiply-adds, an
 * order of its own). The plan exists only where the tcp rotation is exactly the identity (+0.0
 * off the diagonal) and T_tcp6's last row exactly (0, 0, 0, 1) (joint_servo's
 * _make_native_plan checks it). Then every product in the translation column t06[i][3] =
 * sum_k t0tcp[i][k] T_tcp6[k][3] is exact (1 x a, 0 x a, p x 1), so a fused multiply-add
 * rounds as the plain sum does and the value, T_tcp6[i][3] + p[i] rounded once, is the same
 * in any order of summation. So is the sign of a zero sum, +0.0, unless every term is -0.0
 * (then a BLAS accumulator started at +0.0 gives +0.0, this left-to-right sum -0.0): that one
 * point is left to the Python path. The rotation block is T_tcp6's up to the signs of zeros
 * (p[i] x 0), which ik_config's sums (each started from 0.0) do not see.
 */
#include "py_math.h"
#include "servo_law.h"

#define NKEEP 16 /* old set-points dropped per scan of the dict (it holds a handful) */

typedef struct {
    PyObject *config, *get_states, *inv_dyn, *body, *joints, *cid, *zeros, *hypot, *refs;
    PyObject *kwnames;
    double base[3], rot[3][3], off[3], lo[NJ], hi[NJ];
    double d1, d3, a2, l3, beta, b0, a1;
    int right, elbow_up, wrist_pos;
    Py_ssize_t n, delay;
} Plan;

static const char *PLAN = "bullet_scene._native.setpoint.Plan";

static void plan_free(PyObject *capsule)
{
    Plan *p = PyCapsule_GetPointer(capsule, PLAN);
    if (!p) return;
    Py_XDECREF(p->config);
    Py_XDECREF(p->get_states);
    Py_XDECREF(p->inv_dyn);
    Py_XDECREF(p->body);
    Py_XDECREF(p->joints);
    Py_XDECREF(p->cid);
    Py_XDECREF(p->zeros);
    Py_XDECREF(p->hypot);
    Py_XDECREF(p->refs);
    Py_XDECREF(p->kwnames);
    PyMem_Free(p);
}

/* the references' array: 1 and view held if it is a writable C-contiguous float64 array of n
 * rows of 6, else 0 (no exception left) */
static int refs_view(PyObject *refs, Py_ssize_t n, Py_buffer *view)
{
    if (PyObject_GetBuffer(refs, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) {
        PyErr_Clear();
        return 0;
    }
    if (view->itemsize == (Py_ssize_t)sizeof(double) && view->format && !strcmp(view->format, "d")
        && view->len == n * NJ * (Py_ssize_t)sizeof(double))
        return 1;
    PyBuffer_Release(view);
    return 0;
}

/* setpoint_plan(config, right, elbow_up, wrist_pos, get_states, inv_dyn, body, joints, cid,
 *               zeros, hypot, refs, base, rot, off, dh, lo, hi, n, delay, b0, a1) -> capsule */
static PyObject *setpoint_plan(PyObject *self, PyObject *args)
{
    PyObject *config, *get_states, *inv_dyn, *body, *joints, *cid, *zeros, *hypot, *refs;
    PyObject *base_o, *rot_o, *off_o, *dh_o, *lo_o, *hi_o;
    int right, elbow_up, wrist_pos;
    Py_ssize_t n, delay;
    double b0, a1, rot[9], dh[5];
    (void)self;
    if (!PyArg_ParseTuple(args, "OpppOOOOOOOOOOOOOOnndd", &config, &right, &elbow_up, &wrist_pos,
                          &get_states, &inv_dyn, &body, &joints, &cid, &zeros, &hypot, &refs, &base_o,
                          &rot_o, &off_o, &dh_o, &lo_o, &hi_o, &n, &delay, &b0, &a1))
        return NULL;
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "n must be >= 1");
        return NULL;
    }
    if (!PyCallable_Check(get_states) || !PyCallable_Check(hypot)
        || (inv_dyn != Py_None && !PyCallable_Check(inv_dyn))) {
        PyErr_SetString(PyExc_TypeError, "get_states, hypot and inv_dyn (or None) must be callable");
        return NULL;
    }
    Py_buffer view;
    if (!refs_view(refs, n, &view)) {
        PyErr_SetString(PyExc_TypeError, "refs must be a writable float64 array of n rows of 6");
        return NULL;
    }
    PyBuffer_Release(&view);
    Plan *p = PyMem_Calloc(1, sizeof(Plan));
    if (!p) return PyErr_NoMemory();
    if (readn(base_o, p->base, 3, "base") || readn(rot_o, rot, 9, "rot")
        || readn(off_o, p->off, 3, "off") || readn(dh_o, dh, 5, "dh")
        || readn(lo_o, p->lo, NJ, "lo") || readn(hi_o, p->hi, NJ, "hi")) {
        PyMem_Free(p);
        return NULL;
    }
    p->kwnames = Py_BuildValue("(s)", "physicsClientId");
    if (!p->kwnames) { PyMem_Free(p); return NULL; }
    memcpy(p->rot, rot, sizeof rot);
    p->d1 = dh[0]; p->d3 = dh[1]; p->a2 = dh[2]; p->l3 = dh[3]; p->beta = dh[4];
    p->right = right; p->elbow_up = elbow_up; p->wrist_pos = wrist_pos;
    p->n = n; p->delay = delay; p->b0 = b0; p->a1 = a1;
    PyObject *own[] = {config, get_states, inv_dyn, body, joints, cid, zeros, hypot, refs};
    PyObject **dst[] = {&p->config, &p->get_states, &p->inv_dyn, &p->body, &p->joints, &p->cid,
                        &p->zeros, &p->hypot, &p->refs};
    for (int i = 0; i < 9; i++) { Py_INCREF(own[i]); *dst[i] = own[i]; }
    PyObject *cap = PyCapsule_New(p, PLAN, plan_free);
    if (!cap) {
        for (int i = 0; i < 9; i++) Py_DECREF(own[i]);
        Py_DECREF(p->kwnames);
        PyMem_Free(p);
    }
    return cap;
}

/* Python's round(x) of a float (float.__round__ without ndigits: round half to even) as the
 * int it returns, converted back to a float (an int has no sign: zero is +0.0) */
static double py_round(double x)
{
    double r = round(x);
    if (fabs(x - r) == 0.5) r = 2.0 * round(x / 2.0);
    return r == 0.0 ? 0.0 : r;
}

/* The point (3 floats, or 2 and z): 1 if read and finite, 0 if not (no exception left) */
static int read_point(PyObject *o, PyObject *z, double *out)
{
    Py_ssize_t m = z == Py_None ? 3 : 2;
    if (z != Py_None) {
        if (!PyFloat_Check(z)) return 0;
        out[2] = PyFloat_AS_DOUBLE(z);
    }
    if (PyList_Check(o) || PyTuple_Check(o)) {
        if (PySequence_Fast_GET_SIZE(o) != m) return 0;
        for (Py_ssize_t i = 0; i < m; i++) {
            PyObject *v = PySequence_Fast_GET_ITEM(o, i);
            if (!PyFloat_Check(v)) return 0;
            out[i] = PyFloat_AS_DOUBLE(v);
        }
    } else {
        Py_buffer view;
        if (!PyObject_CheckBuffer(o)) return 0;
        if (PyObject_GetBuffer(o, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
            PyErr_Clear();
            return 0;
        }
        int ok = view.itemsize == (Py_ssize_t)sizeof(double) && view.format
                 && !strcmp(view.format, "d") && view.len == m * (Py_ssize_t)sizeof(double);
        if (ok) memcpy(out, view.buf, (size_t)m * sizeof(double));
        PyBuffer_Release(&view);
        if (!ok) return 0;
    }
    for (int i = 0; i < 3; i++)
        if (!isfinite(out[i])) return 0;
    return 1;
}

/* kinematics.ik_config of the plan's branch at wrist position px, py, pz, each angle shifted
 * nearest ref: 1 on success, 0 out of reach (the Python path says why), -1 on error */
static int ik_branch(const Plan *p, double px, double py, double pz, const double *ref, double *q)
{
    double rho2 = px * px + py * py - p->d3 * p->d3;
    if (rho2 < 0.0) return 0;
    double x1 = p->right ? sqrt(rho2) : -sqrt(rho2);
    double q1 = py_atan2(py, px) - py_atan2(-p->d3, x1);
    double y1 = pz - p->d1;
    double c = (x1 * x1 + y1 * y1 - p->a2 * p->a2 - p->l3 * p->l3) / (2.0 * p->a2 * p->l3);
    if (fabs(c) > 1.0) return 0;
    int up = p->right ? p->elbow_up : !p->elbow_up;
    double phi = up ? -acos(c) : acos(c);
    double q3 = phi - p->beta;
    double q2 = py_atan2(y1, x1) - py_atan2(p->l3 * sin(phi), p->a2 + p->l3 * cos(phi));
    /* R03 (kinematics._rot_cols_03), row-major */
    double c1 = cos(q1), s1 = sin(q1), c23 = cos(q2 + q3), s23 = sin(q2 + q3);
    double r03[3][3] = {{c1 * c23, -s1, -c1 * s23}, {s1 * c23, c1, -s1 * s23}, {s23, 0.0, c23}};
    /* R03^T R06, each entry summed as ik_config does: 0.0 + a + b + c */
    double r[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[i][j] = 0.0 + r03[0][i] * p->rot[0][j] + r03[1][i] * p->rot[1][j]
                      + r03[2][i] * p->rot[2][j];
    double s5;
    if (py_hypot(p->hypot, r[0][2], r[1][2], &s5) < 0) return -1;
    if (!p->wrist_pos) s5 = -s5;
    double q4, q5 = py_atan2(s5, r[2][2]), q6;
    if (fabs(s5) < 1e-12) {
        q4 = 0.0;
        q6 = py_atan2(r[1][0], r[0][0]);
    } else {
        double g = s5 > 0 ? 1.0 : -1.0;
        q4 = py_atan2(-r[1][2] * g, -r[0][2] * g);
        q6 = py_atan2(-r[2][1] * g, r[2][0] * g);
    }
    double raw[NJ] = {q1, q2, q3, q4, q5, q6};
    const double two_pi = 2.0 * M_PI;
    for (int j = 0; j < NJ; j++) q[j] = raw[j] + two_pi * py_round((ref[j] - raw[j]) / two_pi);
    return 1;
}

/* the six floats of set-point key, or 0 if it is missing (no exception left) */
static int setpoint_row(PyObject *setpoints, Py_ssize_t key, double *out)
{
    PyObject *k = PyLong_FromSsize_t(key);
    if (!k) return -1;
    PyObject *v = PyDict_GetItemWithError(setpoints, k);
    Py_DECREF(k);
    if (!v) return PyErr_Occurred() ? -1 : 0;
    if (read6(v, out, "set-point")) return -1;
    return 1;
}

/* the controller's attributes read and written, their names interned once (PyInit_setpoint) */
enum { A_NATIVE_PLAN, A_NATIVE, A_CONFIG, A_I, A_K, A_SETPOINTS, A_ZI, A_REF_ROWS, A_GRAVITY, NATTR };
static const char *ATTR_NAMES[NATTR] = {"_native_plan", "native", "_config", "_i", "_k", "_setpoints", "_zi", "_ref_rows", "_gravity"};
static PyObject *ATTR[NATTR];

static int set_attr(PyObject *o, int name, PyObject *v)
{
    if (!v) return -1;
    int rc = PyObject_SetAttr(o, ATTR[name], v);
    Py_DECREF(v);
    return rc;
}

/* getattr(o, name) as a new reference */
#define GET(var, name) do { (var) = PyObject_GetAttr(ctrl, ATTR[name]); if (!(var)) goto fail; } while (0)

static PyObject *arm_setpoint(PyObject *self, PyObject *args)
{
    PyObject *ctrl, *xyz, *z;
    PyObject *plan_o = NULL, *native = NULL, *config = NULL, *i_o = NULL, *k_o = NULL;
    PyObject *sps = NULL, *zi_o = NULL, *states = NULL, *qlist = NULL, *grav = NULL;
    PyObject *res = Py_False;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOO", &ctrl, &xyz, &z)) return NULL;
    GET(plan_o, A_NATIVE_PLAN);
    if (plan_o == Py_None) goto done;
    const Plan *p = PyCapsule_GetPointer(plan_o, PLAN);
    if (!p) goto fail;
    GET(native, A_NATIVE);
    GET(config, A_CONFIG);
    if (native == Py_None || config != p->config) goto done; /* Python form, or not reset */
    GET(i_o, A_I);
    Py_ssize_t n = p->n, i = PyLong_AsSsize_t(i_o);
    if (i == -1 && PyErr_Occurred()) goto fail;
    if (i < n) goto done; /* the Python path raises */
    double sp[3];
    if (!read_point(xyz, z, sp)) goto done;
    GET(k_o, A_K);
    Py_ssize_t k = PyLong_AsSsize_t(k_o);
    if (k == -1 && PyErr_Occurred()) goto fail;
    GET(sps, A_SETPOINTS);
    if (!PyDict_CheckExact(sps)) goto done;
    double prev[NJ], q[NJ], t[3];
    int rc = setpoint_row(sps, k - 1, prev);
    if (rc <= 0) { if (rc < 0) goto fail; goto done; }
    for (int c = 0; c < 3; c++) { /* t06[c][3] (see "the wrist pose") */
        double term[4];
        for (int r = 0; r < 3; r++) term[r] = (r == c ? 1.0 : 0.0) * p->off[r];
        term[3] = (sp[c] - p->base[c]) * 1.0;
        t[c] = ((term[0] + term[1]) + term[2]) + term[3];
        if (t[c] == 0.0 && signbit(term[0]) && signbit(term[1]) && signbit(term[2])
            && signbit(term[3]))
            goto done; /* -0.0 in this order, +0.0 from an accumulator started at +0.0 */
    }
    rc = ik_branch(p, t[0], t[1], t[2], prev, q);
    if (rc <= 0) { if (rc < 0) goto fail; goto done; }
    for (int j = 0; j < NJ; j++)
        if (q[j] < p->lo[j] || q[j] > p->hi[j]) goto done; /* the IKError's message */
    /* this sample's steps span the set-points j0 - 1 .. j1 (see set_setpoint) */
    Py_ssize_t t0 = k * n - p->delay, j0 = floordiv(t0, n), j1 = floordiv(t0 + n - 1, n);
    Py_ssize_t nrows = j1 - j0 + 2;
    if (nrows > 8) goto done;
    double rows[8][NJ], zs[NJ];
    for (Py_ssize_t r = 0; r < nrows; r++) {
        Py_ssize_t key = j0 - 1 + r < -1 ? -1 : j0 - 1 + r;
        if (key == k) {
            memcpy(rows[r], q, sizeof q);
            continue;
        }
        rc = setpoint_row(sps, key, rows[r]);
        if (rc <= 0) { if (rc < 0) goto fail; goto done; } /* the KeyError */
    }
    GET(zi_o, A_ZI);
    if (read6(zi_o, zs, "zi")) goto fail;
    Py_buffer view;
    if (!refs_view(p->refs, n, &view)) goto done; /* held elsewhere, resized: Python's turn */
    /* from here on, the state changes in the Python path's order */
    PyObject *key = PyLong_FromSsize_t(k), *row = list6(q);
    rc = key && row ? PyDict_SetItem(sps, key, row) : -1;
    Py_XDECREF(key);
    Py_XDECREF(row);
    if (rc == 0) rc = set_attr(ctrl, A_K, PyLong_FromSsize_t(k + 1));
    if (rc == 0) shape_into((const double (*)[NJ])rows, t0, n, zs, p->b0, p->a1, view.buf);
    PyBuffer_Release(&view);
    if (rc < 0 || PyObject_SetAttr(ctrl, ATTR[A_REF_ROWS], p->refs) < 0
        || set_attr(ctrl, A_ZI, list6(zs)) < 0)
        goto fail;
    /* drop the set-points -1 < i < k - 2 - delay // n (in rounds of NKEEP: a handful) */
    Py_ssize_t cut = k - 2 - floordiv(p->delay, n), old[NKEEP], nold;
    do {
        Py_ssize_t pos = 0;
        PyObject *kk, *vv;
        nold = 0;
        while (nold < NKEEP && PyDict_Next(sps, &pos, &kk, &vv)) {
            Py_ssize_t v = PyLong_AsSsize_t(kk);
            if (v == -1 && PyErr_Occurred()) goto fail;
            if (-1 < v && v < cut) old[nold++] = v;
        }
        for (Py_ssize_t o = 0; o < nold; o++) {
            PyObject *ko = PyLong_FromSsize_t(old[o]);
            rc = ko ? PyDict_DelItem(sps, ko) : -1;
            Py_XDECREF(ko);
            if (rc < 0) goto fail;
        }
    } while (nold == NKEEP);
    PyObject *a[3] = {p->body, p->joints, p->cid};
    states = PyObject_Vectorcall(p->get_states, a, 2, p->kwnames);
    if (!states) goto fail;
    if (p->inv_dyn != Py_None) {
        PyObject *fast = PySequence_Fast(states, "getJointStates' answer");
        if (!fast) goto fail;
        Py_ssize_t m = PySequence_Fast_GET_SIZE(fast);
        qlist = PyList_New(m);
        for (Py_ssize_t j = 0; qlist && j < m; j++) {
            PyObject *s0 = PySequence_GetItem(PySequence_Fast_GET_ITEM(fast, j), 0);
            PyObject *f = s0 ? PyNumber_Float(s0) : NULL;
            Py_XDECREF(s0);
            if (!f) Py_CLEAR(qlist);
            else PyList_SET_ITEM(qlist, j, f);
        }
        Py_DECREF(fast);
        if (!qlist) goto fail;
        PyObject *b[5] = {p->body, qlist, p->zeros, p->zeros, p->cid};
        PyObject *g = PyObject_Vectorcall(p->inv_dyn, b, 4, p->kwnames);
        if (!g) goto fail;
        PyObject *gf = PySequence_Fast(g, "calculateInverseDynamics' answer");
        Py_DECREF(g);
        if (!gf) goto fail;
        m = PySequence_Fast_GET_SIZE(gf);
        grav = PyList_New(m);
        for (Py_ssize_t j = 0; grav && j < m; j++) {
            PyObject *f = PyNumber_Float(PySequence_Fast_GET_ITEM(gf, j));
            if (!f) Py_CLEAR(grav);
            else PyList_SET_ITEM(grav, j, f);
        }
        Py_DECREF(gf);
        if (!grav) goto fail;
        rc = PyObject_SetAttr(ctrl, ATTR[A_GRAVITY], grav);
        if (rc < 0) goto fail;
    }
    if (set_attr(ctrl, A_I, PyLong_FromLong(0)) < 0) goto fail;
    res = Py_True;
done:
    Py_INCREF(res);
    goto out;
fail:
    res = NULL;
out:
    Py_XDECREF(plan_o);
    Py_XDECREF(native);
    Py_XDECREF(config);
    Py_XDECREF(i_o);
    Py_XDECREF(k_o);
    Py_XDECREF(sps);
    Py_XDECREF(zi_o);
    Py_XDECREF(states);
    Py_XDECREF(qlist);
    Py_XDECREF(grav);
    return res;
}
#undef GET

static PyMethodDef methods[] = {
    {"setpoint_plan", setpoint_plan, METH_VARARGS,
     "setpoint_plan(config, right, elbow_up, wrist_pos, get_states, inv_dyn, body, joints, cid, "
     "zeros, hypot, refs, base, rot, off, dh, lo, hi, n, delay, b0, a1) -> plan: the constants of "
     "arm_setpoint for one controller after its reset (see bullet_scene.joint_servo)."},
    {"arm_setpoint", arm_setpoint, METH_VARARGS,
     "arm_setpoint(ctrl, xyz, z) -> bool: PhysicalArmController.set_setpoint in one call "
     "(bit-identical); False, nothing changed, where the Python path must run instead."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.setpoint",
    "The physical arm's per-sample set-point path in C (see bullet_scene.joint_servo).", -1,
    methods,
};

PyMODINIT_FUNC PyInit_setpoint(void)
{
    for (int a = 0; a < NATTR; a++)
        if (!(ATTR[a] = PyUnicode_InternFromString(ATTR_NAMES[a]))) return NULL;
    return PyModule_Create(&module);
}
