/* repr(float) by exact 128-bit integer arithmetic, for the run table's cells (issue 16).
 *
 * CPython's repr of a double is the shortest decimal string that reads back as the same
 * double, the one nearest the double among the shortest (David Gay's dtoa, mode 0), laid out
 * by format_float_short ('r' mode, Py_DTSF_ADD_DOT_0). dtoa finds it with arbitrary-precision
 * integers (about 0.45 us a cell); for the magnitudes of a run table the same search fits in
 * 128 bits:
 *
 *   x = m 2^e (m < 2^53); its rounding interval, scaled by 4, is [4m - 2, 4m + 2] 2^(e-2)
 *   (4m - 1 below a power of two), closed when m is even (round-half-even reads a boundary
 *   back as x), open when odd. Scaled by 10^k (k = 16 - floor(log10 x), so that x 10^k has
 *   17 integer digits), each bound is A / 2^s with A = N 5^k < 2^127 an exact integer. The
 *   largest power u = 10^p with a multiple of u in the interval gives the shortest digits;
 *   among its multiples in the interval the one nearest x 10^k is dtoa's.
 *
 * fast_float_repr returns 0 (the caller then asks CPython) for what it does not handle: zero,
 * subnormals, inf, nan, |x| outside [1e-15, 1e16), and an exact tie between two nearest
 * candidates. tests/test_native_rows.py pins it to repr() on millions of doubles.
 */
#ifndef COSIM_FLOAT_REPR_H
#define COSIM_FLOAT_REPR_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#ifdef __SIZEOF_INT128__
typedef unsigned __int128 fr_u128;

static const uint64_t FR_POW10[20] = {
    1ULL, 10ULL, 100ULL, 1000ULL, 10000ULL, 100000ULL, 1000000ULL, 10000000ULL,
    100000000ULL, 1000000000ULL, 10000000000ULL, 100000000000ULL, 1000000000000ULL,
    10000000000000ULL, 100000000000000ULL, 1000000000000000ULL, 10000000000000000ULL,
    100000000000000000ULL, 1000000000000000000ULL, 10000000000000000000ULL,
};

/* bound = A / 2^s as (q, r): q = floor, r = the remainder's numerator (0 <= r < 2^s) */
typedef struct {
    uint64_t q;
    fr_u128 r;
} fr_frac;

static int fr_split(fr_u128 a, int s, fr_frac *out)
{
    fr_u128 q = s ? a >> s : a;
    if (q >> 64) return 0;
    out->q = (uint64_t)q;
    out->r = s ? a & ((((fr_u128)1) << s) - 1) : 0;
    return 1;
}

/* 5^k, k = 0..31 (filled on first use) */
static fr_u128 FR_POW5[32];

/* whether a multiple of u lies in the interval [lo, hi] (open when !closed); its range */
static int fr_multiples(const fr_frac *lo, const fr_frac *hi, uint64_t u, int closed,
                        uint64_t *c_lo, uint64_t *c_hi)
{
    uint64_t f = lo->q / u, g = hi->q / u;
    int lo_exact = lo->r == 0 && lo->q - f * u == 0;
    int hi_exact = hi->r == 0 && hi->q - g * u == 0;
    *c_lo = lo_exact && closed ? f : f + 1;
    if (hi_exact && !closed) {
        if (g == 0) return 0;
        g -= 1;
    }
    *c_hi = g;
    return *c_lo <= *c_hi;
}

/* the shortest digits of positive normal x as an integer c and a power: x ~ c 10^exp10;
 * 0 where not handled */
static int fr_shortest(double x, uint64_t *c_out, int *exp10_out)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int be = (int)((bits >> 52) & 0x7ff);
    if (be == 0 || be == 0x7ff) return 0; /* zero, subnormal, inf, nan */
    if (!(x >= 1e-15 && x < 1e16)) return 0;
    if (FR_POW5[0] == 0) {
        fr_u128 v = 1;
        for (int i = 0; i < 32; i++, v *= 5) FR_POW5[i] = v;
    }
    uint64_t m = (bits & ((1ULL << 52) - 1)) | (1ULL << 52);
    int e = be - 1075;
    int closed = (m & 1) == 0; /* round-half-even reads a boundary back as x */
    uint64_t nx = 4 * m, nl = 4 * m - ((m == (1ULL << 52) && be > 1) ? 1 : 2), nh = 4 * m + 2;
    int k = 16 - (int)floor(log10(x));
    fr_frac fx, fl, fh;
    for (int tries = 0;; tries++) {
        if (tries == 3 || k < 1 || k > 31) return 0;
        int s = 2 - e - k; /* x 10^k = N 5^k / 2^s */
        if (s < 0 || s > 120) return 0;
        fr_u128 p5 = FR_POW5[k];
        if (!fr_split((fr_u128)nx * p5, s, &fx) || !fr_split((fr_u128)nl * p5, s, &fl)
            || !fr_split((fr_u128)nh * p5, s, &fh))
            return 0;
        if (fx.q < FR_POW10[16]) k++;
        else if (fx.q >= FR_POW10[17]) k--;
        else break;
    }
    /* the largest p with a multiple of 10^p in the interval (if 10^p has one, 10^(p-1) has) */
    uint64_t c_lo, c_hi, lo_p, hi_p;
    if (!fr_multiples(&fl, &fh, 1, closed, &c_lo, &c_hi)) return 0;
    int p = 0;
    while (p < 17 && fr_multiples(&fl, &fh, FR_POW10[p + 1], closed, &lo_p, &hi_p)) {
        p++;
        c_lo = lo_p;
        c_hi = hi_p;
    }
    uint64_t u = FR_POW10[p];
    /* the multiple of u nearest x 10^k: c0 or c0 + 1, by the fraction against 1/2 */
    uint64_t c0 = fx.q / u, a = fx.q - c0 * u, c;
    int cmp;
    if (u == 1) {
        int s = 2 - e - k;
        fr_u128 half = s ? ((fr_u128)1) << (s - 1) : 0;
        cmp = s == 0 ? -1 : (fx.r < half ? -1 : fx.r > half ? 1 : 0);
    } else { /* u even: 2a < u means 2a + 2 <= u */
        cmp = 2 * a < u ? -1 : 2 * a > u ? 1 : (fx.r ? 1 : 0);
    }
    if (cmp == 0) return 0; /* a tie: dtoa breaks it by the digit's parity; leave it to dtoa */
    c = cmp < 0 ? c0 : c0 + 1;
    if (c < c_lo) c = c_lo;
    if (c > c_hi) c = c_hi;
    if (c == 0) return 0;
    int q10 = p - k;
    while (c % 10 == 0) {
        c /= 10;
        q10++;
    }
    *c_out = c;
    *exp10_out = q10;
    return 1;
}

/* repr(x) into buf (>= 32 bytes), NUL-terminated; the length, or 0 where not handled */
static int fast_float_repr(double x, char *buf)
{
    int neg = signbit(x) != 0;
    uint64_t c;
    int q10;
    if (!fr_shortest(neg ? -x : x, &c, &q10)) return 0;
    char dig[24];
    int n = 0;
    char tmp[24];
    while (c) {
        tmp[n++] = (char)('0' + (int)(c % 10));
        c /= 10;
    }
    for (int i = 0; i < n; i++) dig[i] = tmp[n - 1 - i];
    int decpt = n + q10; /* dtoa's: x = 0.d1d2... 10^decpt */
    char *o = buf;
    if (neg) *o++ = '-';
    if (decpt <= -4 || decpt > 16) {
        *o++ = dig[0];
        if (n > 1) {
            *o++ = '.';
            memcpy(o, dig + 1, (size_t)(n - 1));
            o += n - 1;
        }
        int ex = decpt - 1;
        *o++ = 'e';
        *o++ = ex < 0 ? '-' : '+';
        if (ex < 0) ex = -ex;
        if (ex >= 100) *o++ = (char)('0' + ex / 100);
        *o++ = (char)('0' + (ex / 10) % 10);
        *o++ = (char)('0' + ex % 10);
    } else if (decpt <= 0) {
        *o++ = '0';
        *o++ = '.';
        for (int i = 0; i < -decpt; i++) *o++ = '0';
        memcpy(o, dig, (size_t)n);
        o += n;
    } else if (decpt >= n) {
        memcpy(o, dig, (size_t)n);
        o += n;
        for (int i = n; i < decpt; i++) *o++ = '0';
        *o++ = '.';
        *o++ = '0';
    } else {
        memcpy(o, dig, (size_t)decpt);
        o += decpt;
        *o++ = '.';
        memcpy(o, dig + decpt, (size_t)(n - decpt));
        o += n - decpt;
    }
    *o = '\0';
    return (int)(o - buf);
}

#else /* no 128-bit integers: CPython's repr throughout */
static int fast_float_repr(double x, char *buf)
{
    (void)x;
    (void)buf;
    return 0;
}
#endif

#endif
