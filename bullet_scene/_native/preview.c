/* The preview estimator's envelope gaps in C (cosim.preview_estimator, eq. 3).
 *
 * preview_errors(poly, out, centres, tcp_x, tcp_y, t_x, t_y, spacing, ext, radius, Kt,
 *                min_behind, min_ahead, hypot, fused) -> bool
 *
 * What previewed_force_errors does once the edge points are sorted along the tangent
 * (``poly``: a C-contiguous float64 array (M, 2), M >= 1): the straight extensions of both ends
 * (_end_direction's first chord, _unit_or), the roller centres (``centres``: an (Np + 1, 2)
 * float64 array, or None for tcp + i spacing t), the distance of each centre to the polyline
 * (_distance_c) and p(k + i) = Kt (g_0 - g_i), written to ``out`` (a float64 array of Np).
 *
 * Every floating-point operation is the Python path's, in its order, so the results are the
 * same bit for bit (built with -ffp-contract=off):
 *   - numpy's complex multiply is, on a CPU with fused multiply-add, (fma(ar, br, -(ai bi)),
 *     fma(ar, bi, ai br)) and otherwise the plain (ar br - ai bi, ar bi + ai br); ``fused``
 *     says which (the Python side probes numpy once at import, see cmul);
 *   - Python's complex arithmetic (CPython 3.11: a float promoted to x + 0j, _Py_c_prod and
 *     _Py_c_quot) is plain;
 *   - hypot is Python's own math.hypot (``hypot``, called: CPython's is not the C library's);
 *   - numpy's minimum/maximum propagate NaN; sqrt is IEEE's.
 * Returns False without touching ``out`` when an end's first chord is shorter than its minimum
 * (_end_direction's numpy fallback, whose np.abs is numpy's own complex absolute): the caller
 * then runs the numpy path.
 *
 * preview_errors_unsorted(..., hypot, fused, mode) -> bool: the same from the unsorted points,
 * also the sort before it: keys (edge - tcp) @ t as numpy's BLAS matrix-vector product forms
 * them (``mode``, found by the Python side's import-time probe, see along_key), the order of
 * numpy's stable argsort (a stable insertion sort); and a short first chord searched as the
 * numpy fallback does (end_search: the C library's hypot decides where it cannot differ from
 * np.abs in the comparison). False: a NaN key or an undecided chord, the numpy path then runs.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include "f64_buffer.h"
#include "py_math.h"
#include "ray_fan.h"

/* numpy's hypot (its loop calls the C library's) */
static inline double hypot_c(double a, double b) { return hypot(a, b); }

/* numpy's complex multiply (fused: the fma form numpy's SIMD loops compute) */
static inline void cmul(int fused, double ar, double ai, double br, double bi, double *r,
                        double *i)
{
    if (fused) {
        *r = fma(ar, br, -(ai * bi));
        *i = fma(ar, bi, ai * br);
    } else {
        *r = ar * br - ai * bi;
        *i = ar * bi + ai * br;
    }
}

/* _end_direction's first chord from (x0, y0) to (x1, y1): 1 and the unit vector (or the
 * fallback) when the chord is at least min_chord long, 0 when not (numpy's fallback), -1 on
 * error. The unit vector is Python's complex / float: (cr + ci 0.0) / n, (ci - cr 0.0) / n. */
static int end_direction(PyObject *hypot, double x0, double y0, double x1, double y1,
                         double min_chord, double fx, double fy, double *ux, double *uy)
{
    double cr = x1 - x0, ci = y1 - y0, n;
    if (py_hypot(hypot, cr, ci, &n) < 0) return -1;
    if (!(n >= min_chord)) return 0;
    if (n > 1e-12) {
        *ux = (cr + ci * 0.0) / n;
        *uy = (ci - cr * 0.0) / n;
    } else {
        *ux = fx;
        *uy = fy;
    }
    return 1;
}

/* the distance of (cx, cy) to the polyline px/py (m points, m >= 2), as _distance_c */
static double distance(int fused, const double *px, const double *py, const double *abr,
                       const double *abi, const double *L2, Py_ssize_t m, double cx, double cy)
{
    double best = 0.0;
    for (Py_ssize_t j = 0; j < m - 1; j++) {
        double apr = cx - px[j], api = cy - py[j], s, si, sr, dr, di, dd, ddi;
        cmul(fused, apr, api, abr[j], -abi[j], &s, &si); /* (ap * conj(ab)).real */
        s = s / L2[j];
        s = (s >= 0.0 || isnan(s)) ? s : 0.0; /* np.maximum(s, 0.0) */
        s = (s <= 1.0 || isnan(s)) ? s : 1.0; /* np.minimum(s, 1.0) */
        cmul(fused, s, 0.0, abr[j], abi[j], &sr, &si); /* s * ab, s promoted to s + 0j */
        dr = apr - sr;
        di = api - si;
        cmul(fused, dr, di, dr, -di, &dd, &ddi); /* (d * conj(d)).real */
        if (j == 0 || isnan(dd)) best = dd;
        else if (!isnan(best) && dd < best) best = dd;
        if (isnan(best)) break;
    }
    return sqrt(best);
}

/* the end direction of _end_direction when the first chord is short: its numpy fallback, the
 * first point whose chord from (x0, y0) is at least min_chord long by numpy's complex absolute
 * (np.abs, not reproduced here: the C library's hypot stands in, within a few ulp of it, and a
 * chord within a relative 1e-12 of min_chord is left to numpy, return 0). Points
 * p[2 j], p[2 j + 1] for j = first, first + step, ... (count of them). 1: *ux, *uy set (the
 * unit chord, or the fallback when none is long enough), 0: undecided, -1: error. */
static int end_search(PyObject *hypot, const double *p, Py_ssize_t first, Py_ssize_t step,
                      Py_ssize_t count, double min_chord, double fx, double fy, double *ux,
                      double *uy)
{
    double x0 = p[2 * first], y0 = p[2 * first + 1];
    for (Py_ssize_t k = 1; k < count; k++) {
        Py_ssize_t j = first + k * step;
        double h = hypot_c(p[2 * j] - x0, p[2 * j + 1] - y0);
        if (fabs(h - min_chord) <= 1e-12 * min_chord || isnan(h)) return 0;
        if (h >= min_chord) {
            int r = end_direction(hypot, x0, y0, p[2 * j], p[2 * j + 1], 0.0, fx, fy, ux, uy);
            return r;
        }
    }
    *ux = fx;
    *uy = fy;
    return 1;
}

/* previewed_force_errors from the sorted points p (M rows) into out (Np): 1 done, 0 not
 * handled (a short first chord without ``search``, an undecided one with it: the numpy path
 * then runs), -1 error. c: the centres (Np + 1 rows) or NULL for tcp + i spacing t. */
static int errors_core(int fused, int search, PyObject *hypot, const double *p, Py_ssize_t M,
                       double *out, Py_ssize_t Np, const double *c, double tcpx, double tcpy,
                       double tx, double ty, double spacing, double ext, double radius,
                       double Kt, double min0, double min1)
{
    double d0x = tx, d0y = ty, d1x = tx, d1y = ty; /* one point: both ends along t */
    if (M > 1) {
        double ux, uy;
        int r = end_direction(hypot, p[0], p[1], p[2], p[3], min0, tx, ty, &d0x, &d0y);
        if (r == 0 && search) r = end_search(hypot, p, 0, 1, M, min0, tx, ty, &d0x, &d0y);
        if (r <= 0) return r;
        r = end_direction(hypot, p[2 * M - 2], p[2 * M - 1], p[2 * M - 4], p[2 * M - 3], min1,
                          -tx, -ty, &ux, &uy);
        if (r == 0 && search) r = end_search(hypot, p, M - 1, -1, M, min1, -tx, -ty, &ux, &uy);
        if (r <= 0) return r;
        d1x = -ux;
        d1y = -uy;
    }
    Py_ssize_t m = M + 2, nc = Np + 1;
    double *buf = PyMem_Malloc(sizeof(double) * (size_t)(5 * m + 2 * nc + nc));
    if (!buf) {
        PyErr_NoMemory();
        return -1;
    }
    double *px = buf, *py = px + m, *abr = py + m, *abi = abr + m, *L2 = abi + m;
    double *cx = L2 + m, *cy = cx + nc, *gap = cy + nc;
    /* poly[0] - ext d0 and poly[-1] + ext d1 (Python's float * complex, numpy's add) */
    px[0] = p[0] - (ext * d0x - 0.0 * d0y);
    py[0] = p[1] - (ext * d0y + 0.0 * d0x);
    for (Py_ssize_t j = 0; j < M; j++) {
        px[j + 1] = p[2 * j];
        py[j + 1] = p[2 * j + 1];
    }
    px[m - 1] = p[2 * M - 2] + (ext * d1x - 0.0 * d1y);
    py[m - 1] = p[2 * M - 1] + (ext * d1y + 0.0 * d1x);
    for (Py_ssize_t j = 0; j < m - 1; j++) {
        double li;
        abr[j] = px[j + 1] - px[j];
        abi[j] = py[j + 1] - py[j];
        cmul(fused, abr[j], abi[j], abr[j], -abi[j], &L2[j], &li);
        if (!(L2[j] > 0)) L2[j] = 1.0; /* np.where(L2 > 0, L2, 1.0) */
    }
    if (c) {
        for (Py_ssize_t i = 0; i < nc; i++) {
            cx[i] = c[2 * i];
            cy[i] = c[2 * i + 1];
        }
    } else { /* complex(tcp) + (arange(Np + 1) * spacing) * t */
        for (Py_ssize_t i = 0; i < nc; i++) {
            double re, im;
            cmul(fused, (double)i * spacing, 0.0, tx, ty, &re, &im);
            cx[i] = tcpx + re;
            cy[i] = tcpy + im;
        }
    }
    for (Py_ssize_t i = 0; i < nc; i++)
        gap[i] = distance(fused, px, py, abr, abi, L2, m, cx[i], cy[i]) - radius;
    for (Py_ssize_t i = 1; i < nc; i++) out[i - 1] = Kt * (gap[0] - gap[i]);
    PyMem_Free(buf);
    return 1;
}

/* (edge - tcp) @ t for one row, as numpy's matrix-vector product computes it (``mode``: the
 * form the import-time probe found: 0 fma(dx, tx, dy ty), 1 fma(dy, ty, dx tx), 2 plain) */
static inline double along_key(int mode, double ex, double ey, double tcpx, double tcpy,
                               double tx, double ty)
{
    double dx = ex - tcpx, dy = ey - tcpy;
    if (mode == 0) return fma(dx, tx, dy * ty);
    if (mode == 1) return fma(dy, ty, dx * tx);
    return dx * tx + dy * ty;
}

static int parse_errors(PyObject *args, int sorting, PyObject **hypot, Py_buffer *pv,
                        Py_buffer *ov, Py_buffer *cv, int *have_c, double *d, int *fused,
                        int *mode)
{
    PyObject *poly_o, *out_o, *centres_o;
    int ok = sorting
        ? PyArg_ParseTuple(args, "OOOddddddddddOpi", &poly_o, &out_o, &centres_o, &d[0], &d[1],
                           &d[2], &d[3], &d[4], &d[5], &d[6], &d[7], &d[8], &d[9], hypot, fused,
                           mode)
        : PyArg_ParseTuple(args, "OOOddddddddddOp", &poly_o, &out_o, &centres_o, &d[0], &d[1],
                           &d[2], &d[3], &d[4], &d[5], &d[6], &d[7], &d[8], &d[9], hypot, fused);
    if (!ok) return -1;
    if (!PyCallable_Check(*hypot)) {
        PyErr_SetString(PyExc_TypeError, "hypot must be callable");
        return -1;
    }
    if (sorting && (*mode < 0 || *mode > 2)) {
        PyErr_SetString(PyExc_ValueError, "mode must be 0, 1 or 2");
        return -1;
    }
    *have_c = centres_o != Py_None;
    if (f64_buffer(poly_o, pv, -1, 2, 0, "poly") < 0) return -1;
    if (f64_buffer(out_o, ov, -1, 0, 1, "out") < 0) {
        PyBuffer_Release(pv);
        return -1;
    }
    if (*have_c && f64_buffer(centres_o, cv, ov->len / 8 + 1, 2, 0, "centres") < 0) {
        PyBuffer_Release(pv);
        PyBuffer_Release(ov);
        return -1;
    }
    if (pv->shape[0] < 1 || ov->len / 8 < 1) {
        PyErr_SetString(PyExc_ValueError, "poly needs at least one point and out one element");
        PyBuffer_Release(pv);
        PyBuffer_Release(ov);
        if (*have_c) PyBuffer_Release(cv);
        return -1;
    }
    return 0;
}

/* errors_core of the unsorted points p (M rows), sorted first in the order of numpy's stable
 * argsort of the keys of form ``mode`` (a stable insertion sort: the points come nearly in
 * order, the trail, then the look-ahead), a short first chord searched: 1 done, 0 left to the
 * numpy path (a NaN key, which numpy sorts last, or an undecided chord), -1 error */
static int sorted_errors(int fused, int mode, PyObject *hypot, const double *p, Py_ssize_t M,
                         double *out, Py_ssize_t Np, const double *c, const double *d)
{
    double *sorted = NULL;
    int r = 0;
    if (M > 1) {
        sorted = PyMem_Malloc(sizeof(double) * 3 * (size_t)M);
        if (!sorted) {
            PyErr_NoMemory();
            return -1;
        }
        double *key = sorted + 2 * M;
        for (Py_ssize_t j = 0; j < M; j++) {
            double k = along_key(mode, p[2 * j], p[2 * j + 1], d[0], d[1], d[2], d[3]);
            if (isnan(k)) goto done;
            Py_ssize_t i = j;
            while (i > 0 && key[i - 1] > k) {
                key[i] = key[i - 1];
                sorted[2 * i] = sorted[2 * i - 2];
                sorted[2 * i + 1] = sorted[2 * i - 1];
                i--;
            }
            key[i] = k;
            sorted[2 * i] = p[2 * j];
            sorted[2 * i + 1] = p[2 * j + 1];
        }
        p = sorted;
    }
    r = errors_core(fused, 1, hypot, p, M, out, Np, c, d[0], d[1], d[2], d[3], d[4], d[5], d[6],
                    d[7], d[8], d[9]);
done:
    PyMem_Free(sorted);
    return r;
}

static PyObject *errors_entry(PyObject *args, int sorting)
{
    PyObject *hypot;
    Py_buffer pv, ov, cv;
    int have_c, fused, mode = 0, r;
    double d[10]; /* tcp_x, tcp_y, t_x, t_y, spacing, ext, radius, Kt, min_behind, min_ahead */
    if (parse_errors(args, sorting, &hypot, &pv, &ov, &cv, &have_c, d, &fused, &mode) < 0)
        return NULL;
    Py_ssize_t M = pv.shape[0], Np = ov.len / 8;
    const double *p = (const double *)pv.buf, *c = have_c ? (const double *)cv.buf : NULL;
    if (sorting)
        r = sorted_errors(fused, mode, hypot, p, M, (double *)ov.buf, Np, c, d);
    else
        r = errors_core(fused, 0, hypot, p, M, (double *)ov.buf, Np, c, d[0], d[1], d[2], d[3],
                        d[4], d[5], d[6], d[7], d[8], d[9]);
    PyBuffer_Release(&pv);
    PyBuffer_Release(&ov);
    if (have_c) PyBuffer_Release(&cv);
    if (r < 0) return PyErr_Occurred() ? NULL : (Py_INCREF(Py_False), Py_False);
    return PyBool_FromLong(r);
}

static PyObject *preview_errors(PyObject *self, PyObject *args)
{
    (void)self;
    return errors_entry(args, 0);
}

static PyObject *preview_errors_unsorted(PyObject *self, PyObject *args)
{
    (void)self;
    return errors_entry(args, 1);
}

/* along_keys(edge, tcp_x, tcp_y, t_x, t_y, mode, out): the sort keys of preview_errors_unsorted
 * into out, for the import-time probe of numpy's matrix-vector product */
static PyObject *along_keys(PyObject *self, PyObject *args)
{
    PyObject *edge_o, *out_o;
    double tcpx, tcpy, tx, ty;
    int mode;
    (void)self;
    if (!PyArg_ParseTuple(args, "OddddiO", &edge_o, &tcpx, &tcpy, &tx, &ty, &mode, &out_o))
        return NULL;
    Py_buffer ev, ov;
    if (f64_buffer(edge_o, &ev, -1, 2, 0, "edge") < 0) return NULL;
    if (f64_buffer(out_o, &ov, ev.shape[0], 0, 1, "out") < 0) {
        PyBuffer_Release(&ev);
        return NULL;
    }
    const double *e = (const double *)ev.buf;
    double *o = (double *)ov.buf;
    for (Py_ssize_t j = 0; j < ev.shape[0]; j++)
        o[j] = along_key(mode, e[2 * j], e[2 * j + 1], tcpx, tcpy, tx, ty);
    PyBuffer_Release(&ev);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

/* preview_edge's work (see there) on the trail buffer b (nb rows, its points b[*lo:*hi]) and
 * the hits h (nh rows) into o, *n rows; 0, or -1 with an exception set */
static int edge_points(PyObject *hypot, double *b, Py_ssize_t nb, Py_ssize_t *lo_p,
                       Py_ssize_t *hi_p, Py_ssize_t max_trail, const double *h, Py_ssize_t nh,
                       double fx, double fy, double tcpx, double tcpy, double reach, double *o,
                       Py_ssize_t *n_p)
{
    Py_ssize_t lo = *lo_p, hi = *hi_p;
    int f0 = isfinite(h[0]) && isfinite(h[1]);
    double ux = f0 ? h[0] : fx, uy = f0 ? h[1] : fy;
    int add = hi == lo;
    if (!add) {
        double d;
        if (py_hypot(hypot, ux - b[2 * (hi - 1)], uy - b[2 * (hi - 1) + 1], &d) < 0) return -1;
        add = d > 1e-7;
    }
    if (add) { /* _append */
        if (hi == nb) {
            Py_ssize_t n = hi - lo;
            memmove(b, b + 2 * lo, sizeof(double) * 2 * (size_t)n);
            lo = 0;
            hi = n;
        }
        b[2 * hi] = ux;
        b[2 * hi + 1] = uy;
        hi += 1;
        if (hi - lo > max_trail) lo += 1;
    }
    Py_ssize_t n = 0;
    /* a point farther than the reach along x or y is farther in hypot too (which is never
     * below the larger leg: the margin covers any libm within 1e-12 of the exact value), so
     * most of the trail, behind the roller, is dropped without its hypot */
    double far = reach * (1.0 + 1e-12);
    for (Py_ssize_t i = lo; i < hi; i++) {
        double dx = b[2 * i] - tcpx, dy = b[2 * i + 1] - tcpy;
        if (fabs(dx) > far || fabs(dy) > far) continue;
        if (hypot_c(dx, dy) <= reach) {
            o[2 * n] = b[2 * i];
            o[2 * n + 1] = b[2 * i + 1];
            n++;
        }
    }
    if (n == 0) { /* keep.any() is False: the point under the tool */
        o[0] = ux;
        o[1] = uy;
        n = 1;
    }
    for (Py_ssize_t i = 1; i < nh; i++) {
        if (isfinite(h[2 * i]) && isfinite(h[2 * i + 1])) {
            o[2 * n] = h[2 * i];
            o[2 * n + 1] = h[2 * i + 1];
            n++;
        }
    }
    *lo_p = lo;
    *hi_p = hi;
    *n_p = n;
    return 0;
}

/* preview_edge(buf, lo, hi, max_trail, hits, fallback_x, fallback_y, tcp_x, tcp_y, reach,
 *              hypot, out) -> (lo, hi, n): PreviewEstimator.update before the gaps, in C.
 *
 * buf: the trail buffer (2 max_trail, 2), its points buf[lo:hi] (updated in place, as
 * _append does); hits: the sensor's (Np + 1, 2) points; out: (at least max_trail + Np + 1, 2),
 * where the edge handed to previewed_force_errors is written, n rows: the trail points within
 * ``reach`` of the tcp (np.hypot, which is the C library's hypot) or else the point under
 * the tool, then the finite look-ahead points. The move test is Python's math.hypot
 * (``hypot``, called), as in update.
 */
static PyObject *preview_edge(PyObject *self, PyObject *args)
{
    PyObject *buf_o, *hits_o, *out_o, *hypot;
    Py_ssize_t lo, hi, max_trail;
    double fx, fy, tcpx, tcpy, reach;
    (void)self;
    if (!PyArg_ParseTuple(args, "OnnnOdddddOO", &buf_o, &lo, &hi, &max_trail, &hits_o, &fx, &fy,
                          &tcpx, &tcpy, &reach, &hypot, &out_o))
        return NULL;
    if (!PyCallable_Check(hypot)) {
        PyErr_SetString(PyExc_TypeError, "hypot must be callable");
        return NULL;
    }
    Py_buffer bv, hv, ov;
    if (f64_buffer(buf_o, &bv, -1, 2, 1, "buf") < 0) return NULL;
    if (f64_buffer(hits_o, &hv, -1, 2, 0, "hits") < 0) {
        PyBuffer_Release(&bv);
        return NULL;
    }
    if (f64_buffer(out_o, &ov, -1, 2, 1, "out") < 0) {
        PyBuffer_Release(&bv);
        PyBuffer_Release(&hv);
        return NULL;
    }
    PyObject *result = NULL;
    double *b = (double *)bv.buf, *o = (double *)ov.buf;
    const double *h = (const double *)hv.buf;
    Py_ssize_t nb = bv.shape[0], nh = hv.shape[0], no = ov.shape[0];
    if (max_trail < 1 || nb != 2 * max_trail || lo < 0 || hi < lo || hi > nb || nh < 1
        || no < max_trail + nh) {
        PyErr_SetString(PyExc_ValueError, "preview_edge: inconsistent trail buffer, bounds or "
                        "sizes (buf (2 max_trail, 2), 0 <= lo <= hi <= 2 max_trail, hits "
                        "(Np + 1, 2), out (max_trail + Np + 1, 2))");
        goto done;
    }
    Py_ssize_t n;
    if (edge_points(hypot, b, nb, &lo, &hi, max_trail, h, nh, fx, fy, tcpx, tcpy, reach, o,
                    &n) < 0)
        goto done;
    result = Py_BuildValue("(nnn)", lo, hi, n);
done:
    PyBuffer_Release(&bv);
    PyBuffer_Release(&hv);
    PyBuffer_Release(&ov);
    return result;
}

/* sense_preview(fan, state, lo, hi, px, py, nx, ny, spacing, Np, fallback_x, fallback_y, reach,
 *               ext) -> (lo, hi, n, foreign, preview)
 *
 * One sample of the preview path of RobotSide.sense in one call: PreviewSensor.measure's
 * check, noise draw and ray fan (ray_fan.h, the same rayTestBatch call), then
 * PreviewEstimator.update on its hits (edge_points, then sorted_errors), with the tangent
 * t = (-ny, nx), the trail kept within ``reach`` of the roller centre and the ends extended by
 * ``ext`` (the estimator's _reach and _extension, m). fan: (ray_test, h, z, mask, client, body, normal, noise_std), ``normal`` the
 * sensor's rng.normal (called as normal(0.0, noise_std, Np + 1)) or None for no noise;
 * state: (buf, max_trail, out, radius, Kt, min_behind, min_ahead, hypot, fused, mode,
 * max_rows), the estimator's trail buffer and edge array (as preview_edge's) and the
 * constants of _native_errors. preview: the list p(k+1) .. p(k+Np), or None when the compiled
 * gaps declined (more than max_rows edge points, a NaN key, an undecided chord): the edge is
 * then in out[:n], for the numpy path. foreign: the rays that hit another body.
 */
static PyObject *sense_preview(PyObject *self, PyObject *args)
{
    PyObject *ray_test, *normal, *buf_o, *out_o, *hypot;
    double h, z, std, radius, Kt, d[10], px, py, nx, ny, spacing, fx, fy, reach;
    long mask, client, body;
    Py_ssize_t max_trail, max_rows, lo, hi, Np;
    int fused, mode;
    (void)self;
    if (!PyArg_ParseTuple(args, "(OddlllOd)(OnOddddOpin)nndddddndddd", &ray_test, &h, &z, &mask,
                          &client, &body, &normal, &std, &buf_o, &max_trail, &out_o, &radius,
                          &Kt, &d[8], &d[9], &hypot, &fused, &mode, &max_rows, &lo, &hi, &px,
                          &py, &nx, &ny, &spacing, &Np, &fx, &fy, &reach, &d[5]))
        return NULL;
    if (!PyCallable_Check(hypot) || (mode < 0 || mode > 2) || Np < 1) {
        PyErr_SetString(PyExc_ValueError, "sense_preview: hypot must be callable, mode 0, 1 or 2 "
                        "and Np >= 1");
        return NULL;
    }
    double tx = -ny, ty = nx;
    if (check_fan(hypot, nx, ny, tx, ty, spacing, Np) < 0) return NULL;
    Py_ssize_t nh = Np + 1;
    Py_buffer bv, ov, zv;
    int have_z = 0;
    PyObject *result = NULL, *noise = NULL, *preview = NULL;
    double *w = NULL;
    if (f64_buffer(buf_o, &bv, 2 * max_trail, 2, 1, "buf") < 0) return NULL;
    if (f64_buffer(out_o, &ov, -1, 2, 1, "out") < 0) {
        PyBuffer_Release(&bv);
        return NULL;
    }
    if (max_trail < 1 || lo < 0 || hi < lo || hi > 2 * max_trail
        || ov.shape[0] < max_trail + nh) {
        PyErr_SetString(PyExc_ValueError, "sense_preview: inconsistent trail bounds or sizes "
                        "(0 <= lo <= hi <= 2 max_trail, out (max_trail + Np + 1, 2))");
        goto done;
    }
    if (normal != Py_None) { /* measure's noise, drawn before the rays */
        noise = PyObject_CallFunction(normal, "ddn", 0.0, std, nh);
        if (!noise) goto done;
        if (f64_buffer(noise, &zv, nh, 0, 0, "noise") < 0) goto done;
        have_z = 1;
    }
    w = PyMem_Malloc(sizeof(double) * (size_t)(3 * nh + Np));
    if (!w) {
        PyErr_NoMemory();
        goto done;
    }
    double *hits = w, *e = hits + 2 * nh, *p = e + nh;
    Py_ssize_t foreign = 0, n;
    if (cast_fan(ray_test, px, py, nx, ny, tx, ty, spacing, nh, h, z, mask, client, body,
                 have_z ? (const double *)zv.buf : NULL, hits, e, &foreign) < 0)
        goto done;
    double *o = (double *)ov.buf;
    if (edge_points(hypot, (double *)bv.buf, 2 * max_trail, &lo, &hi, max_trail, hits, nh, fx, fy,
                    px, py, reach, o, &n) < 0)
        goto done;
    int r = 0;
    if (n <= max_rows) {
        /* _native_errors' arguments: tcp, t, spacing, radius, Kt (ext, d[8], d[9] parsed) */
        d[0] = px; d[1] = py; d[2] = tx; d[3] = ty; d[4] = spacing; d[6] = radius; d[7] = Kt;
        r = sorted_errors(fused, mode, hypot, o, n, p, Np, NULL, d);
        if (r < 0) {
            if (!PyErr_Occurred()) PyErr_NoMemory();
            goto done;
        }
    }
    if (r) {
        preview = PyList_New(Np);
        if (!preview) goto done;
        for (Py_ssize_t i = 0; i < Np; i++) {
            PyObject *v = PyFloat_FromDouble(p[i]);
            if (!v) goto done;
            PyList_SET_ITEM(preview, i, v);
        }
    } else {
        preview = Py_NewRef(Py_None);
    }
    result = Py_BuildValue("(nnnnO)", lo, hi, n, foreign, preview);
done:
    PyMem_Free(w);
    Py_XDECREF(preview);
    if (have_z) PyBuffer_Release(&zv);
    Py_XDECREF(noise);
    PyBuffer_Release(&bv);
    PyBuffer_Release(&ov);
    return result;
}

static PyObject *complex_mul(PyObject *self, PyObject *args)
{
    double ar, ai, br, bi, r, i;
    int fused;
    (void)self;
    if (!PyArg_ParseTuple(args, "pdddd", &fused, &ar, &ai, &br, &bi)) return NULL;
    cmul(fused, ar, ai, br, bi, &r, &i);
    return Py_BuildValue("(dd)", r, i);
}

static PyMethodDef methods[] = {
    {"sense_preview", sense_preview, METH_VARARGS,
     "sense_preview(fan, state, lo, hi, px, py, nx, ny, spacing, Np, fallback_x, fallback_y, "
     "reach, ext) -> "
     "(lo, hi, n, foreign, preview): the preview sensor's fan and the estimator's update in one "
     "call (the same rayTestBatch call and numbers; preview None: the numpy path decides)."},
    {"preview_edge", preview_edge, METH_VARARGS,
     "preview_edge(buf, lo, hi, max_trail, hits, fallback_x, fallback_y, tcp_x, tcp_y, reach, "
     "hypot, out) -> (lo, hi, n): the trail updated and the edge points written to out "
     "(PreviewEstimator.update's numpy steps, the same points)."},
    {"preview_errors", preview_errors, METH_VARARGS,
     "preview_errors(poly, out, centres, tcp_x, tcp_y, t_x, t_y, spacing, ext, radius, Kt, "
     "min_behind, min_ahead, hypot, fused) -> bool: p(k+1..k+Np) into out from the sorted edge "
     "points (bit-identical to cosim.preview_estimator's numpy path; False: a short end chord, "
     "run the numpy path)."},
    {"preview_errors_unsorted", preview_errors_unsorted, METH_VARARGS,
     "preview_errors_unsorted(poly, out, centres, tcp_x, tcp_y, t_x, t_y, spacing, ext, radius, "
     "Kt, min_behind, min_ahead, hypot, fused, mode) -> bool: preview_errors of the points "
     "sorted along t (keys as numpy's (edge - tcp) @ t in form ``mode``, a stable sort), an end "
     "whose first chord is short searched as the numpy fallback does (False: undecided, run "
     "the numpy path)."},
    {"along_keys", along_keys, METH_VARARGS,
     "along_keys(edge, tcp_x, tcp_y, t_x, t_y, mode, out): the sort keys of "
     "preview_errors_unsorted, for the import-time probe of numpy's matrix-vector product."},
    {"complex_mul", complex_mul, METH_VARARGS,
     "complex_mul(fused, ar, ai, br, bi) -> (re, im): the complex product as preview_errors "
     "computes it (fused: numpy's fma form), for the import-time probe of numpy."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "bullet_scene._native.preview",
    "The preview estimator's envelope gaps in C (see cosim.preview_estimator).", -1, methods,
};

PyMODINIT_FUNC PyInit_preview(void) { return PyModule_Create(&module); }
