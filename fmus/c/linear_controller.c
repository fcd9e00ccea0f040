/*
 * linear_controller.c -- the conventional force controller u = D(z) (f_d - f_n), v_n = u / Kt
 * (paper eq. 21 by default), D(z) = (b_0 z^N + ... + b_N) / (a_0 z^N + ... + a_N) of any order N,
 * coefficients in descending powers of z (D_num shorter than D_den is padded with leading zeros).
 *
 * Realised in transposed direct form II with the normalised coefficients b_i/a_0, a_i/a_0:
 *   eps(k) = f_d - f_n(k),  u(k) = b_0 eps(k) + w_1(k)
 *   w_i(k+1) = w_{i+1}(k) + b_i eps(k) - a_i u(k),  i = 1..N,  w_{N+1} = 0
 *
 * aux[0..N] holds b_0..b_N / a_0, aux[N+1..2N+1] holds a_0..a_N / a_0.
 */
#include <math.h>

#include "controller.h"

#if !defined(CONTROLLER_LINEAR)
#error "linear_controller.c needs a config.h generated for the LinearForceController"
#endif

#define ORDER (N_D_DEN - 1)

void ctrl_reset_state(ModelData *m)
{
    for (size_t i = 0; i < NSTATE_ALLOC; i++) m->x[i] = 0.0;
    m->aux_valid = 0;
}

const char *ctrl_check_value(size_t offset, double value)
{
    if (offset == OFF_D_DEN && value == 0.0)
        return "D_den[1] (the leading denominator coefficient) must not be zero";
    return NULL;
}

static int prepare(ModelData *m)
{
    const double *r = m->r;
    const double a0 = r[OFF_D_DEN];
    const size_t pad = (size_t)N_D_DEN - (size_t)N_D_NUM;
    int finite = 1;
    for (size_t i = 0; i < (size_t)N_D_DEN; i++) {
        const double b = i < pad ? 0.0 : r[OFF_D_NUM + i - pad];
        m->aux[i] = b / a0;
        m->aux[N_D_DEN + i] = r[OFF_D_DEN + i] / a0;
        finite = finite && isfinite(m->aux[i]) && isfinite(m->aux[N_D_DEN + i]);
    }
    m->aux_valid = finite;
    return finite ? 0 : -1;
}

int ctrl_outputs(ModelData *m)
{
    double *r = m->r;
    if (!m->aux_valid && prepare(m) != 0) return -1;
    const double eps = r[OFF_F_D] - r[OFF_F_N];
#if ORDER > 0
    const double u = m->aux[0] * eps + m->x[0];
#else
    const double u = m->aux[0] * eps;
#endif
    const double v = u / r[OFF_KT];
    r[OFF_E] = -eps;
    r[OFF_U] = u;
    r[OFF_V_N] = v;
    return (isfinite(eps) && isfinite(u) && isfinite(v)) ? 0 : -1;
}

int ctrl_commit(ModelData *m)
{
#if ORDER > 0
    const double u = m->r[OFF_U];
    const double eps = -m->r[OFF_E];
    const double *b = m->aux;
    const double *a = m->aux + N_D_DEN;
    int finite = 1;
    for (size_t i = 0; i < (size_t)ORDER; i++) {
        const double next = (i + 1 < (size_t)ORDER) ? m->x[i + 1] : 0.0;
        m->x[i] = next + b[i + 1] * eps - a[i + 1] * u;
        finite = finite && isfinite(m->x[i]);
    }
    return finite ? 0 : -1;
#else
    (void)m;
    return 0;
#endif
}
