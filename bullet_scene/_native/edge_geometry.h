/* The edge pieces' geometry in plain doubles, as bullet_scene.edges computes it in plain floats
 * (substeps.c's contact law, edges.c's one-point query).
 *
 * A piece's parameters are its plain-float tuple's fields, in order:
 *   segment (SegmentFloats): ax, ay, ux, uy, lo, hi
 *   arc (ArcFloats): ox, oy, rad, phi0, sigma, sweep, pax, pay, pbx, pby
 *   corner (Corner): vx, vy, nax, nay, nbx, nby
 * *_interior(..., x, y, h): the feature's ``interior(x, y)``: 1 with h = (delta, nx, ny), 0 for
 * None, -1 with an exception set. *_closest(..., x, y, c): the piece's ``closest(x, y)``:
 * 0 with c = (where, cx, cy, ds, nx, ny), -1 with an exception set.
 *
 * Every floating-point operation is the Python form's, in its order (built with
 * -ffp-contract=off): hypot is Python's own math.hypot (``hypot``, called: CPython's is not the
 * C library's), atan2 and the float remainder CPython's (py_math.h), cos and sin the C
 * library's, as math.cos and math.sin call them.
 */
#ifndef EDGE_GEOMETRY_H
#define EDGE_GEOMETRY_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "py_math.h"

/* SegmentFloats.interior */
static inline int seg_interior(const double *v, double x, double y, double *h)
{
    double wx = x - v[0], wy = y - v[1];
    double tt = wx * v[2] + wy * v[3];
    if (!(v[4] <= tt && tt < v[5])) return 0;
    double nx = v[3], ny = -v[2];
    h[0] = wx * nx + wy * ny; h[1] = nx; h[2] = ny;
    return 1;
}

/* ArcFloats.interior */
static inline int arc_interior(PyObject *hypot, const double *v, double x, double y, double *h)
{
    double ox = v[0], oy = v[1], rad = v[2], phi0 = v[3], sigma = v[4], sweep = v[5];
    double wx = x - ox, wy = y - oy, rho;
    if (py_hypot(hypot, wx, wy, &rho) < 0) return -1;
    if (rho == 0.0) return 0;
    double dphi = py_fmod(sigma * (py_atan2(wy, wx) - phi0), 2.0 * M_PI);
    if (!(dphi < sweep)) return 0;
    h[0] = sigma * (rho - rad); h[1] = sigma * wx / rho; h[2] = sigma * wy / rho;
    return 1;
}

/* Corner.interior */
static inline int corner_interior(PyObject *hypot, const double *v, double x, double y,
                                  double *h)
{
    double nax = v[2], nay = v[3], nbx = v[4], nby = v[5];
    double wx = x - v[0], wy = y - v[1], delta;
    if (!(nax * wy - nay * wx >= 0.0 && wx * nby - wy * nbx > 0.0)) return 0;
    if (wx * (nax + nbx) + wy * (nay + nby) <= 0.0) return 0;
    if (py_hypot(hypot, wx, wy, &delta) < 0) return -1;
    h[0] = delta; h[1] = wx / delta; h[2] = wy / delta;
    return 1;
}

/* SegmentFloats.closest: the foot clipped to [lo, hi] (Python's max(t, lo), then min(., hi)) */
static inline int seg_closest(const double *v, double x, double y, double *c)
{
    double ax = v[0], ay = v[1], ux = v[2], uy = v[3], lo = v[4], hi = v[5];
    double t = (x - ax) * ux + (y - ay) * uy;
    double tc = lo > t ? lo : t;
    tc = hi < tc ? hi : tc;
    c[0] = t < lo ? -1.0 : t > hi ? 1.0 : 0.0;
    c[1] = ax + tc * ux; c[2] = ay + tc * uy; c[3] = tc; c[4] = uy; c[5] = -ux;
    return 0;
}

/* ArcFloats.closest */
static inline int arc_closest(PyObject *hypot, const double *v, double x, double y, double *c)
{
    double ox = v[0], oy = v[1], rad = v[2], phi0 = v[3], sigma = v[4], sweep = v[5];
    double phi = py_atan2(y - oy, x - ox);
    double delta = py_fmod(sigma * (phi - phi0), 2.0 * M_PI);
    if (delta <= sweep) {
        double cx = ox + rad * cos(phi), cy = oy + rad * sin(phi);
        c[0] = 0.0; c[1] = cx; c[2] = cy; c[3] = rad * delta;
        c[4] = sigma * (cx - ox) / rad; c[5] = sigma * (cy - oy) / rad;
        return 0;
    }
    double da, db;
    if (py_hypot(hypot, x - v[6], y - v[7], &da) < 0) return -1;
    if (py_hypot(hypot, x - v[8], y - v[9], &db) < 0) return -1;
    if (da > db) {
        c[0] = 1.0; c[1] = v[8]; c[2] = v[9]; c[3] = rad * sweep;
    } else {
        c[0] = -1.0; c[1] = v[6]; c[2] = v[7]; c[3] = 0.0;
    }
    c[4] = c[5] = 0.0;
    return 0;
}

#endif
