/* One sample's physics sub-steps in C: the physical arm's servo, the edge contact law and
 * pybullet's step, without coming back to Python between steps (bullet_scene.native_loop).
 *
 * run_substeps(n, servo, substep, contact, step, cid) -> (tau, last)
 *
 * Per physics step, in the order of Scene._run_substeps: the servo (servo_law.h, or the
 * Python callable `substep` when `servo` is None), the contact (bullet_scene.contact:
 * BulletContact.apply over EdgeContact.forces, or nothing when `contact` is None), then
 * step(physicsClientId=cid). The pybullet functions are the callables passed in (the module's,
 * or a proxy's), called with the same arguments as the Python path, so a recording proxy logs
 * the same calls. Every floating-point operation is the Python path's, in its order (built
 * with -ffp-contract=off); the features' geometry is edge_geometry.h's (hypot Python's own
 * math.hypot, passed in: CPython's is not the C library's; atan2 and the float remainder
 * CPython's, py_math.h).
 *
 * servo: (get_states, set_torques, body, joints, torque_mode, ref_rows, i0, kv, kpos, ki, ie,
 *         grav, tmax, dt, friction); ie (a list of 6) is updated in place; ref_rows a list of
 *         rows of 6 or a float64 array of them (the compiled set-point path's).
 * contact: (get_link_state, apply_force, body, centre_link, roller_link, world_frame,
 *           uses_velocity, k, c, mu, slip_speed, radius, cos_merge, margin, ref, cand,
 *           reselect, (SegmentFloats, ArcFloats, Corner), hypot);
 *           ref is None or (x, y), cand the candidate features (other types answer through
 *           their own interior(x, y)); reselect(x, y) re-selects them and returns the list.
 * Returns tau: the torques of the last step (a list) or None; last: the last step's contacts
 * [(fx, fy, d, nx, ny), ...] or None.
 *
 * substeps_plan(servo, contact, step, cid) -> plan, then run_plan(plan, n, substep, i0,
 * ref_rows, ie, grav, contact_on, ref, cand) -> (tau, last) sample after sample: the same loop
 * with the tuples' constants parsed once (a run's pybullet functions, ids, gains and contact
 * parameters) and only the state that changes from sample to sample passed in.
 *
 * The re-selection test |(x, y) - ref| > margin only compares the hypot: py_hypot_gt decides
 * it with the C library's hypot where that is clear by far more than either's rounding.
 */
#include "servo_law.h"
#include "py_math.h"
#include "edge_geometry.h"

#define MAXC 8 /* contacts kept per step; more raise (the law merges to one or two) */

typedef struct { double d, nx, ny; } Raw;

typedef struct {
    PyObject *get_link_state, *apply_force, *body, *centre_link, *roller_link, *world_frame;
    PyObject *reselect, *seg_t, *arc_t, *corner_t, *hypot, *cand; /* cand: owned */
    int uses_velocity, has_ref;
    double k, c, mu, slip, r, cos_merge, margin, ref_x, ref_y;
    Raw raw[MAXC];
    double f[MAXC][5];
    int nf;
} Contact;

static PyObject *S_pcid, *S_forces_pcid; /* kwnames */
static PyObject *S_zero, *S_one; /* the ints 0 and 1 */

static int tuple_floats(PyObject *t, int n, double *out)
{
    if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) < n) {
        PyErr_SetString(PyExc_TypeError, "a contact feature must be a tuple of floats");
        return -1;
    }
    for (int i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(t, i));
        if (out[i] == -1.0 && PyErr_Occurred()) return -1;
    }
    return 0;
}

/* feature f's interior(x, y): 1 with (delta, nx, ny), 0 for None, -1 on error */
static int interior(Contact *C, PyObject *f, double x, double y, double *h)
{
    PyTypeObject *t = Py_TYPE(f);
    double v[6];
    if (t == (PyTypeObject *)C->seg_t) { /* SegmentFloats.interior */
        if (tuple_floats(f, 6, v) < 0) return -1;
        return seg_interior(v, x, y, h);
    }
    if (t == (PyTypeObject *)C->arc_t) { /* ArcFloats.interior */
        if (tuple_floats(f, 6, v) < 0) return -1;
        return arc_interior(C->hypot, v, x, y, h);
    }
    if (t == (PyTypeObject *)C->corner_t) { /* Corner.interior */
        if (tuple_floats(f, 6, v) < 0) return -1;
        return corner_interior(C->hypot, v, x, y, h);
    }
    PyObject *res = PyObject_CallMethod(f, "interior", "dd", x, y); /* any other feature */
    if (!res) return -1;
    if (res == Py_None) { Py_DECREF(res); return 0; }
    int rc = tuple_floats(res, 3, h);
    Py_DECREF(res);
    return rc < 0 ? -1 : 1;
}

static int tuple_lt(const Raw *a, const Raw *b) /* Python's (d, nx, ny) < (d, nx, ny) */
{
    if (a->d != b->d) return a->d < b->d;
    if (a->nx != b->nx) return a->nx < b->nx;
    return a->ny < b->ny;
}

/* EdgeContact._raw: the active contacts at (x, y), deepest first, merged; count or -1 */
static int contact_raw(Contact *C, double x, double y)
{
    int reselect = !C->has_ref;
    if (!reselect && py_hypot_gt(C->hypot, x - C->ref_x, y - C->ref_y, C->margin, &reselect) < 0)
        return -1;
    if (reselect) {
        PyObject *cand = PyObject_CallFunction(C->reselect, "dd", x, y);
        if (!cand) return -1;
        if (!PyList_Check(cand)) {
            Py_DECREF(cand);
            PyErr_SetString(PyExc_TypeError, "reselect must return a list of features");
            return -1;
        }
        Py_XSETREF(C->cand, cand);
        C->ref_x = x; C->ref_y = y; C->has_ref = 1;
    }
    double r = C->r, h[3];
    int n = 0;
    Py_ssize_t nc = PyList_GET_SIZE(C->cand);
    for (Py_ssize_t i = 0; i < nc; i++) {
        int rc = interior(C, PyList_GET_ITEM(C->cand, i), x, y, h);
        if (rc < 0) return -1;
        if (rc == 0) continue;
        double d = r - h[0];
        if (0.0 < d && d < 2.0 * r) {
            if (n == MAXC) {
                PyErr_SetString(PyExc_RuntimeError, "more than 8 simultaneous contacts");
                return -1;
            }
            C->raw[n].d = d; C->raw[n].nx = h[1]; C->raw[n].ny = h[2];
            n++;
        }
    }
    if (n > 1) {
        for (int i = 1; i < n; i++) { /* stable descending sort (sort(reverse=True)) */
            Raw c = C->raw[i];
            int j = i;
            while (j > 0 && tuple_lt(&C->raw[j - 1], &c)) { C->raw[j] = C->raw[j - 1]; j--; }
            C->raw[j] = c;
        }
        int kept = 0;
        for (int i = 0; i < n; i++) {
            Raw c = C->raw[i];
            int ok = 1;
            for (int m = 0; m < kept; m++)
                if (!(c.nx * C->raw[m].nx + c.ny * C->raw[m].ny < C->cos_merge)) { ok = 0; break; }
            if (ok) C->raw[kept++] = c;
        }
        n = kept;
    }
    return n;
}

/* EdgeContact.forces into C->f; 0 or -1 */
static int contact_forces(Contact *C, double x, double y, double vx, double vy)
{
    int n = contact_raw(C, x, y);
    if (n < 0) return -1;
    double k = C->k, c = C->c, mu = C->mu;
    C->nf = 0;
    for (int i = 0; i < n; i++) {
        double d = C->raw[i].d, nx = C->raw[i].nx, ny = C->raw[i].ny, fx, fy;
        if (c == 0.0 && mu == 0.0) {
            fx = k * d * nx; fy = k * d * ny;
        } else {
            double vn = vx * nx + vy * ny;
            double fn = k * d - c * vn;
            if (fn <= 0.0) continue;
            fx = fn * nx; fy = fn * ny;
            if (mu > 0.0) {
                double tx = vx - vn * nx, ty = vy - vn * ny, ht;
                if (py_hypot(C->hypot, tx, ty, &ht) < 0) return -1;
                double den = C->slip > ht ? C->slip : ht; /* Python's max(ht, slip) */
                double scale = mu * fn / den;
                fx -= scale * tx;
                fy -= scale * ty;
            }
        }
        double *o = C->f[C->nf++];
        o[0] = fx; o[1] = fy; o[2] = d; o[3] = nx; o[4] = ny;
    }
    return 0;
}

/* a tuple of n floats (what Py_BuildValue("(d...)") builds, without parsing a format) */
static PyObject *float_tuple(const double *v, int n)
{
    PyObject *t = PyTuple_New(n);
    for (int i = 0; t && i < n; i++) {
        PyObject *x = PyFloat_FromDouble(v[i]);
        if (!x) Py_CLEAR(t);
        else PyTuple_SET_ITEM(t, i, x);
    }
    return t;
}

static PyObject *tuple3(double a, double b, double c)
{
    const double v[3] = {a, b, c};
    return float_tuple(v, 3);
}

/* BulletContact.apply: read the roller centre, evaluate, apply the forces; 0 or -1 */
static int contact_apply(Contact *C, PyObject *cid)
{
    /* positional (body, link, computeLinkVelocity, computeForwardKinematics, client) as the
     * Python path passes them (the ints 1 / 0: small ints, never freed) */
    PyObject *args[5] = {C->body, C->centre_link, C->uses_velocity ? S_one : S_zero, S_one, cid};
    PyObject *st = PyObject_Vectorcall(C->get_link_state, args, 5, NULL);
    if (!st) return -1;
    double p[3], vx = 0.0, vy = 0.0;
    PyObject *pos = PySequence_GetItem(st, 4);
    int bad = !pos;
    if (pos) {
        PyObject *fast = PySequence_Fast(pos, "position");
        Py_DECREF(pos);
        bad = !fast || PySequence_Fast_GET_SIZE(fast) != 3;
        if (!bad) for (int i = 0; i < 3; i++) p[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        Py_XDECREF(fast);
    }
    if (!bad && C->uses_velocity) {
        PyObject *vel = PySequence_GetItem(st, 6);
        bad = !vel;
        if (vel) {
            PyObject *a = PySequence_GetItem(vel, 0), *b = a ? PySequence_GetItem(vel, 1) : NULL;
            bad = !a || !b;
            if (!bad) { vx = PyFloat_AsDouble(a); vy = PyFloat_AsDouble(b); }
            Py_XDECREF(a); Py_XDECREF(b);
            Py_DECREF(vel);
        }
    }
    Py_DECREF(st);
    if (bad || PyErr_Occurred()) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "bad getLinkState answer");
        return -1;
    }
    if (contact_forces(C, p[0], p[1], vx, vy) < 0) return -1;
    double r = C->r;
    for (int i = 0; i < C->nf; i++) {
        double *o = C->f[i];
        PyObject *fv = tuple3(o[0], o[1], 0.0);
        PyObject *pv = tuple3(p[0] - r * o[3], p[1] - r * o[4], p[2]);
        PyObject *res = NULL;
        if (fv && pv) {
            PyObject *a[6] = {C->body, C->roller_link, fv, pv, C->world_frame, cid};
            res = PyObject_Vectorcall(C->apply_force, a, 5, S_pcid);
        }
        Py_XDECREF(fv); Py_XDECREF(pv);
        if (!res) return -1;
        Py_DECREF(res);
    }
    return 0;
}

static PyObject *contact_last(Contact *C)
{
    PyObject *l = PyList_New(C->nf);
    if (!l) return NULL;
    for (int i = 0; i < C->nf; i++) {
        double *o = C->f[i];
        PyObject *t = float_tuple(o, 5);
        if (!t) { Py_DECREF(l); return NULL; }
        PyList_SET_ITEM(l, i, t);
    }
    return l;
}

typedef struct {
    PyObject *get_states, *set_torques, *body, *joints, *mode, *rows, *ie_o;
    Py_ssize_t i0, nrows;
    double kv[NJ], kpos, ki, ie[NJ], grav[NJ], tmax[NJ], dt, tau[NJ];
    int friction, have_rows_view;
    Friction fr;
    Py_buffer rows_view; /* ref_rows as a float64 array of rows of 6 (the compiled set-point) */
} Servo;

static void servo_close(Servo *S)
{
    if (S->friction) friction_close(&S->fr);
    S->friction = 0;
}

/* ref_rows: a non-empty list of rows, or a C-contiguous float64 array of rows of 6 */
static int servo_rows(Servo *S)
{
    if (PyList_Check(S->rows)) {
        S->nrows = PyList_GET_SIZE(S->rows);
        if (S->nrows >= 1) return 0;
    } else if (PyObject_CheckBuffer(S->rows)
               && PyObject_GetBuffer(S->rows, &S->rows_view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) == 0) {
        S->have_rows_view = 1;
        Py_buffer *v = &S->rows_view;
        S->nrows = v->len / (Py_ssize_t)(NJ * sizeof(double));
        if (v->itemsize == (Py_ssize_t)sizeof(double) && v->format && !strcmp(v->format, "d")
            && S->nrows >= 1 && v->len == S->nrows * (Py_ssize_t)(NJ * sizeof(double)))
            return 0;
    }
    PyErr_Clear();
    PyErr_SetString(PyExc_TypeError,
                    "ref_rows must be a non-empty list or a float64 array of rows of 6");
    return -1;
}

/* the sample's state: ref_rows, the step index i0, the integral ie (a list of 6, updated in
 * place) and the gravity feed-forward; 0 or -1 (nothing held then) */
static int servo_sample(Servo *S, PyObject *rows, Py_ssize_t i0, PyObject *ie_o, PyObject *grav_o)
{
    if (!PyList_Check(ie_o) || PyList_GET_SIZE(ie_o) != NJ) {
        PyErr_SetString(PyExc_TypeError, "ie must be a list of 6 floats");
        return -1;
    }
    if (read6(ie_o, S->ie, "ie") || read6(grav_o, S->grav, "grav")) return -1;
    S->rows = rows;
    S->i0 = i0;
    S->ie_o = ie_o;
    S->have_rows_view = 0;
    return servo_rows(S);
}

/* the servo's constants from its tuple (the state in it is read by servo_sample) */
static int servo_open(PyObject *t, Servo *S, PyObject **rows, Py_ssize_t *i0, PyObject **ie_o,
                      PyObject **grav_o)
{
    PyObject *kv_o, *tmax_o, *fric;
    S->friction = S->have_rows_view = 0;
    if (!PyArg_ParseTuple(t, "OOOOOOnOddOOOdO", &S->get_states, &S->set_torques, &S->body,
                          &S->joints, &S->mode, rows, i0, &kv_o, &S->kpos, &S->ki,
                          ie_o, grav_o, &tmax_o, &S->dt, &fric))
        return -1;
    if (read6(kv_o, S->kv, "kv") || read6(tmax_o, S->tmax, "tmax")) return -1;
    if (fric != Py_None) {
        if (friction_open(fric, &S->fr) < 0) return -1;
        S->friction = 1;
    }
    return 0;
}

/* the end of a sample: the rows' view released */
static void servo_done(Servo *S)
{
    if (S->have_rows_view) PyBuffer_Release(&S->rows_view);
    S->have_rows_view = 0;
}

/* PhysicalArmController.substep number i of the sample; 0 or -1 */
static int servo_step(Servo *S, Py_ssize_t i, PyObject *cid)
{
    double ref[NJ], q[NJ], qd[NJ];
    Py_ssize_t row = i < S->nrows ? i : S->nrows - 1;
    if (S->have_rows_view)
        memcpy(ref, (const double *)S->rows_view.buf + row * NJ, sizeof ref);
    else if (read6(PyList_GET_ITEM(S->rows, row), ref, "ref") < 0)
        return -1;
    PyObject *a[5] = {S->body, S->joints, cid};
    PyObject *states = PyObject_Vectorcall(S->get_states, a, 2, S_pcid);
    if (!states) return -1;
    int rc = read_states(states, q, qd);
    Py_DECREF(states);
    if (rc < 0) return -1;
    torque_law(q, qd, ref, S->kv, S->kpos, S->ki, S->ie, S->grav, S->tmax, S->dt, S->tau);
    if (S->friction && friction_add(&S->fr, qd, S->tau) < 0) return -1;
    PyObject *tau = list6(S->tau);
    if (!tau) return -1;
    PyObject *b[5] = {S->body, S->joints, S->mode, tau, cid};
    PyObject *res = PyObject_Vectorcall(S->set_torques, b, 3, S_forces_pcid);
    Py_DECREF(tau);
    if (!res) return -1;
    Py_DECREF(res);
    return 0;
}

/* the sample's state: the reference point ref (None or (x, y)) and the candidates cand (a
 * list, held in C->cand); 0 or -1 (nothing held then) */
static int contact_sample(Contact *C, PyObject *ref, PyObject *cand)
{
    C->nf = 0;
    if (!PyList_Check(cand)) {
        PyErr_SetString(PyExc_TypeError, "cand must be a list of features");
        return -1;
    }
    C->has_ref = ref != Py_None;
    if (C->has_ref && !PyArg_ParseTuple(ref, "dd", &C->ref_x, &C->ref_y)) return -1;
    Py_INCREF(cand);
    C->cand = cand;
    return 0;
}

/* the contact's constants and its state (contact_sample) from its tuple; 0 or -1 */
static int contact_open(PyObject *t, Contact *C)
{
    PyObject *ref, *cand, *types;
    C->cand = NULL;
    C->nf = 0;
    if (!PyArg_ParseTuple(t, "OOOOOOpdddddddOOOOO", &C->get_link_state, &C->apply_force,
                          &C->body, &C->centre_link, &C->roller_link, &C->world_frame,
                          &C->uses_velocity, &C->k, &C->c, &C->mu, &C->slip, &C->r,
                          &C->cos_merge, &C->margin, &ref, &cand, &C->reselect, &types,
                          &C->hypot))
        return -1;
    if (!PyArg_ParseTuple(types, "OOO", &C->seg_t, &C->arc_t, &C->corner_t)) return -1;
    return contact_sample(C, ref, cand);
}

/* contact_force(contact, x, y, vx, vy) -> (fx, fy): EdgeContact.force at the roller centre
 * (x, y) moving with (vx, vy): the contact law of the loop (the same candidate features, the
 * same re-selection through ``reselect``), the forces totalled in contact order from 0.0 as
 * sum(..., 0.0) does. ``contact`` is the loop's contact tuple (its pybullet functions unused). */
static PyObject *contact_force(PyObject *self, PyObject *args)
{
    PyObject *contact_t;
    double x, y, vx, vy;
    Contact C;
    (void)self;
    if (!PyArg_ParseTuple(args, "Odddd", &contact_t, &x, &y, &vx, &vy)) return NULL;
    if (contact_open(contact_t, &C) < 0) return NULL;
    PyObject *out = NULL;
    if (contact_forces(&C, x, y, vx, vy) == 0) {
        double fx = 0.0, fy = 0.0;
        for (int i = 0; i < C.nf; i++) fx += C.f[i][0];
        for (int i = 0; i < C.nf; i++) fy += C.f[i][1];
        out = Py_BuildValue("(dd)", fx, fy);
    }
    Py_XDECREF(C.cand);
    return out;
}

/* n physics steps with the servo S (or the callable substep) and the contact C (or none),
 * both opened for this sample; closes the sample (the integral stored back, the rows' view
 * and the candidates released) -> (tau, last) or NULL */
static PyObject *loop(Py_ssize_t n, Servo *S, PyObject *substep, Contact *C, PyObject *step,
                      PyObject *cid)
{
    int ok = 0;
    for (Py_ssize_t s = 0; s < n; s++) {
        if (S) {
            if (servo_step(S, S->i0 + s, cid) < 0) goto done;
        } else {
            PyObject *res = PyObject_CallNoArgs(substep);
            if (!res) goto done;
            Py_DECREF(res);
        }
        if (C && contact_apply(C, cid) < 0) goto done;
        PyObject *a[1] = {cid};
        PyObject *res = PyObject_Vectorcall(step, a, 0, S_pcid);
        if (!res) goto done;
        Py_DECREF(res);
    }
    ok = 1;
done:;
    PyObject *out = NULL;
    if (S) { /* the integral as far as it got, as the Python path leaves it */
        PyObject *et, *ev, *tb;
        PyErr_Fetch(&et, &ev, &tb);
        if (store6(S->ie_o, S->ie) < 0) ok = 0;
        if (et) PyErr_Restore(et, ev, tb);
    }
    if (ok) {
        PyObject *tau = S && n > 0 ? list6(S->tau) : Py_NewRef(Py_None);
        PyObject *last = C && n > 0 ? contact_last(C) : Py_NewRef(Py_None);
        if (tau && last) out = PyTuple_Pack(2, tau, last);
        Py_XDECREF(tau);
        Py_XDECREF(last);
    }
    if (S) servo_done(S);
    if (C) Py_CLEAR(C->cand);
    return out;
}

static PyObject *run_substeps(PyObject *self, PyObject *args)
{
    Py_ssize_t n, i0;
    PyObject *servo_t, *substep, *contact_t, *step, *cid, *rows, *ie_o, *grav_o;
    Servo S;
    Contact C;
    int have_servo = 0;
    (void)self;
    if (!PyArg_ParseTuple(args, "nOOOOO", &n, &servo_t, &substep, &contact_t, &step, &cid))
        return NULL;
    if (servo_t != Py_None) {
        if (servo_open(servo_t, &S, &rows, &i0, &ie_o, &grav_o) < 0) return NULL;
        have_servo = 1;
        if (servo_sample(&S, rows, i0, ie_o, grav_o) < 0) {
            servo_close(&S);
            return NULL;
        }
    } else if (!PyCallable_Check(substep)) {
        PyErr_SetString(PyExc_TypeError, "substep must be callable when servo is None");
        return NULL;
    }
    PyObject *out = NULL;
    if (contact_t != Py_None && contact_open(contact_t, &C) < 0) {
        if (have_servo) servo_done(&S);
    } else {
        out = loop(n, have_servo ? &S : NULL, substep, contact_t != Py_None ? &C : NULL, step,
                   cid);
    }
    if (have_servo) servo_close(&S);
    return out;
}

/* A plan: the loop's constants parsed once (a run's servo and contact tuples, held), for
 * run_plan to step sample after sample with only the state that changes passed in. */
typedef struct {
    PyObject *servo_t, *contact_t, *step, *cid; /* owned; servo_t, contact_t may be None */
    Servo S;
    Contact C;
} Plan;

static const char *PLAN = "bullet_scene._native.substeps.Plan";

static void plan_free(PyObject *capsule)
{
    Plan *p = PyCapsule_GetPointer(capsule, PLAN);
    if (!p) return;
    if (p->servo_t != Py_None) servo_close(&p->S);
    Py_XDECREF(p->servo_t);
    Py_XDECREF(p->contact_t);
    Py_XDECREF(p->step);
    Py_XDECREF(p->cid);
    PyMem_Free(p);
}

/* substeps_plan(servo, contact, step, cid) -> plan: the tuples of run_substeps (their state
 * items checked now, then taken from run_plan's arguments) */
static PyObject *substeps_plan(PyObject *self, PyObject *args)
{
    PyObject *servo_t, *contact_t, *step, *cid, *rows, *ie_o, *grav_o;
    Py_ssize_t i0;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOO", &servo_t, &contact_t, &step, &cid)) return NULL;
    Plan *p = PyMem_Calloc(1, sizeof(Plan));
    if (!p) return PyErr_NoMemory();
    if (servo_t != Py_None) {
        if (servo_open(servo_t, &p->S, &rows, &i0, &ie_o, &grav_o) < 0) goto fail;
        if (servo_sample(&p->S, rows, i0, ie_o, grav_o) < 0) {
            servo_close(&p->S);
            goto fail;
        }
        servo_done(&p->S);
    }
    if (contact_t != Py_None) {
        if (contact_open(contact_t, &p->C) < 0) {
            if (servo_t != Py_None) servo_close(&p->S);
            goto fail;
        }
        Py_CLEAR(p->C.cand);
    }
    p->servo_t = Py_NewRef(servo_t);
    p->contact_t = Py_NewRef(contact_t);
    p->step = Py_NewRef(step);
    p->cid = Py_NewRef(cid);
    PyObject *cap = PyCapsule_New(p, PLAN, plan_free);
    if (!cap) {
        if (servo_t != Py_None) servo_close(&p->S);
        Py_DECREF(servo_t); Py_DECREF(contact_t); Py_DECREF(step); Py_DECREF(cid);
        PyMem_Free(p);
    }
    return cap;
fail:
    PyMem_Free(p);
    return NULL;
}

/* run_plan(plan, n, substep, i0, ref_rows, ie, grav, contact_on, ref, cand) -> (tau, last):
 * run_substeps with the plan's constants and this sample's state (servo items unused where
 * the plan has no servo, the contact's where contact_on is false or the plan has none) */
static PyObject *run_plan(PyObject *self, PyObject *const *a, Py_ssize_t na)
{
    (void)self;
    if (na != 10) {
        PyErr_SetString(PyExc_TypeError, "run_plan takes 10 arguments");
        return NULL;
    }
    Plan *p = PyCapsule_GetPointer(a[0], PLAN);
    if (!p) return NULL;
    Py_ssize_t n = PyLong_AsSsize_t(a[1]);
    if (n == -1 && PyErr_Occurred()) return NULL;
    Servo *S = p->servo_t != Py_None ? &p->S : NULL;
    Contact *C = p->contact_t != Py_None && PyObject_IsTrue(a[7]) == 1 ? &p->C : NULL;
    if (PyErr_Occurred()) return NULL;
    if (S) {
        Py_ssize_t i0 = PyLong_AsSsize_t(a[3]);
        if ((i0 == -1 && PyErr_Occurred()) || servo_sample(S, a[4], i0, a[5], a[6]) < 0)
            return NULL;
    } else if (!PyCallable_Check(a[2])) {
        PyErr_SetString(PyExc_TypeError, "substep must be callable when servo is None");
        return NULL;
    }
    if (C && contact_sample(C, a[8], a[9]) < 0) {
        if (S) servo_done(S);
        return NULL;
    }
    return loop(n, S, a[2], C, p->step, p->cid);
}

static PyMethodDef methods[] = {
    {"contact_force", contact_force, METH_VARARGS,
     "contact_force(contact, x, y, vx, vy) -> (fx, fy): the contact law's total force at one "
     "roller centre (bit-identical to EdgeContact.force)."},
    {"substeps_plan", substeps_plan, METH_VARARGS,
     "substeps_plan(servo, contact, step, cid) -> plan: run_substeps' constants, parsed once."},
    {"run_plan", (PyCFunction)(void (*)(void))run_plan, METH_FASTCALL,
     "run_plan(plan, n, substep, i0, ref_rows, ie, grav, contact_on, ref, cand) -> (tau, last): "
     "run_substeps with a plan's constants and one sample's state."},
    {"run_substeps", run_substeps, METH_VARARGS,
     "run_substeps(n, servo, substep, contact, step, cid) -> (tau, last): n physics steps of "
     "servo, contact and stepSimulation (see bullet_scene.native_loop)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.substeps",
    "A sample's physics sub-steps in C (see bullet_scene.native_loop).", -1, methods,
};

PyMODINIT_FUNC PyInit_substeps(void)
{
    S_pcid = Py_BuildValue("(s)", "physicsClientId");
    S_forces_pcid = Py_BuildValue("(ss)", "forces", "physicsClientId");
    S_zero = PyLong_FromLong(0);
    S_one = PyLong_FromLong(1);
    if (!S_pcid || !S_forces_pcid || !S_zero || !S_one) return NULL;
    return PyModule_Create(&module);
}
