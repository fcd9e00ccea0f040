/*
 * preview_controller.c -- the preview force controller with its current estimator, once per sample
 * (paper eqs. 13-16):
 *
 *   e(k)      = f_n(k) - f_d
 *   x_hat(k)  = x_bar(k) + L (e(k) - H x_bar(k))          (14)
 *   u(k)      = -K x_hat(k) - Kpr p_bar(k)                (16), p_bar = [p(k+1) ... p(k+Np)]
 *   x_bar(k+1)= Phi x_hat(k) + Gamma u(k)                 (15)
 *   v_n(k)    = u(k) / Kt
 *
 * Phi is stored row-major: Phi[i][j] at OFF_PHI + i*N_X + j.
 */
#include <math.h>

#include "controller.h"

#if !defined(CONTROLLER_PREVIEW)
#error "preview_controller.c needs a config.h generated for the PreviewForceController"
#endif

void ctrl_reset_state(ModelData *m)
{
    for (size_t i = 0; i < NSTATE_ALLOC; i++) m->x[i] = 0.0;
}

const char *ctrl_check_value(size_t offset, double value)
{
    (void)offset;
    (void)value;
    return NULL; /* every finite value of K, Kpr, L, Phi, Gamma, H is admissible */
}

int ctrl_outputs(ModelData *m)
{
    double *r = m->r;
    const double *xb = m->x;
    const double e = r[OFF_F_N] - r[OFF_F_D];
    double hx = 0.0;
    for (size_t i = 0; i < N_X; i++) hx += r[OFF_H + i] * xb[i];
    const double innov = e - hx;
    double u = 0.0;
    int finite = isfinite(e) && isfinite(innov);
    for (size_t i = 0; i < N_X; i++) {
        const double xh = xb[i] + r[OFF_L + i] * innov;
        r[OFF_X_HAT + i] = xh;
        u -= r[OFF_K + i] * xh;
        finite = finite && isfinite(xh);
    }
    for (size_t j = 0; j < N_P; j++) u -= r[OFF_KPR + j] * r[OFF_PREVIEW + j];
    const double v = u / r[OFF_KT];
    r[OFF_E] = e;
    r[OFF_U] = u;
    r[OFF_V_N] = v;
    return (finite && isfinite(u) && isfinite(v)) ? 0 : -1;
}

int ctrl_commit(ModelData *m)
{
    const double *r = m->r;
    const double u = r[OFF_U];
    int finite = 1;
    for (size_t i = 0; i < N_X; i++) {
        double s = r[OFF_GAMMA + i] * u;
        for (size_t j = 0; j < N_X; j++) s += r[OFF_PHI + i * N_X + j] * r[OFF_X_HAT + j];
        m->x[i] = s;
        finite = finite && isfinite(s);
    }
    return finite ? 0 : -1;
}
