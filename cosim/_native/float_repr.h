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
 * Zero, inf and nan are written as CPython spells them ("0.0", "-0.0", "inf", "-inf", "nan").
 * fast_float_repr returns 0 (the caller then asks CPython) for what it does not handle:
 * subnormals, |x| outside [1e-15, 1e16), and an exact tie between two nearest candidates. tests/test_native_rows.py pins it to repr() on millions of doubles.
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

/* 10^i as doubles, i = -20..20 (index i + 20) */
static const double FR_POW10_D[41] = {
    1e-20, 1e-19, 1e-18, 1e-17, 1e-16, 1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10,
    1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1e0, 1e1,
    1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12,
    1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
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

/* The multiples of 10^p in the interval [lo, hi] (open when !closed), p = 0, 1, 2, ...: f and g
 * are floor(bound / 10^p), and a bound is itself a multiple when its fraction is zero and the p
 * digits dropped were all zeros. A step to p + 1 divides by the constant 10 (a multiply, where
 * a division by a variable 10^p is a slow instruction). */
typedef struct {
    uint64_t f, g;
    int lo_exact, hi_exact;
} fr_scan;

/* whether a multiple of 10^p lies in the interval; its range of multipliers */
static int fr_range(const fr_scan *sc, int closed, uint64_t *c_lo, uint64_t *c_hi)
{
    uint64_t g = sc->g;
    *c_lo = sc->lo_exact && closed ? sc->f : sc->f + 1;
    if (sc->hi_exact && !closed) {
        if (g == 0) return 0;
        g -= 1;
    }
    *c_hi = g;
    return *c_lo <= *c_hi;
}

static void fr_next(fr_scan *sc)
{
    sc->lo_exact = sc->lo_exact && sc->f % 10 == 0;
    sc->f /= 10;
    sc->hi_exact = sc->hi_exact && sc->g % 10 == 0;
    sc->g /= 10;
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
    /* floor(log10 x) is d or d + 1, d = floor((be - 1023) log10 2) (1233 / 4096 just above
     * log10 2: exact for these exponents); the power of ten picks one, and where its double
     * is a rounding off the loop below moves k by one */
    int d = ((be - 1023) * 1233) >> 12;
    if (x >= FR_POW10_D[d + 1 + 20]) d++;
    int k = 16 - d;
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
    fr_scan sc = {fl.q, fh.q, fl.r == 0, fh.r == 0};
    if (!fr_range(&sc, closed, &c_lo, &c_hi)) return 0;
    int p = 0;
    while (p < 17) {
        fr_scan up = sc;
        fr_next(&up);
        if (!fr_range(&up, closed, &lo_p, &hi_p)) break;
        sc = up;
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

/* "00" "01" ... "99" */
static const char FR_DIGITS2[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* repr(x) into buf (>= 32 bytes), NUL-terminated; the length, or 0 where not handled */
static int fast_float_repr(double x, char *buf)
{
    int neg = signbit(x) != 0;
    uint64_t c;
    int q10;
    const char *word = NULL; /* CPython's spellings; a nan has no sign in its repr */
    if (x == 0.0) word = neg ? "-0.0" : "0.0";
    else if (isnan(x)) word = "nan";
    else if (isinf(x)) word = neg ? "-inf" : "inf";
    if (word) {
        size_t len = strlen(word);
        memcpy(buf, word, len + 1);
        return (int)len;
    }
    if (!fr_shortest(neg ? -x : x, &c, &q10)) return 0;
    /* the digits of c (at most 17), two at a time from the right */
    char tmp[24], *dig = tmp + sizeof tmp;
    while (c >= 100) {
        dig -= 2;
        memcpy(dig, FR_DIGITS2 + 2 * (c % 100), 2);
        c /= 100;
    }
    if (c >= 10) {
        dig -= 2;
        memcpy(dig, FR_DIGITS2 + 2 * c, 2);
    } else {
        *--dig = (char)('0' + (int)c);
    }
    int n = (int)(tmp + sizeof tmp - dig);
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
