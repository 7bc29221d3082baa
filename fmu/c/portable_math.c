/*
 * sin, cos and atan2 from IEEE 754 double operations only; see portable_math.h.
 *
 * Same bits everywhere needs: the same source (this file), round-to-nearest double arithmetic without extended
 * precision (FLT_EVAL_METHOD 0: SSE2, no x87, checked below) and without fused multiply-add contraction (the build's
 * -ffp-contract=off), and no reassociation (no -ffast-math). Error-free transformations (two_sum, two_prod by
 * Veltkamp's split) carry about 106 bits where a result needs them.
 *
 * sin, cos: x = n pi/2 + r, |r| <= pi/4, by multiplying x's 53-bit integer significand by a window of 224 bits of
 * 2/pi at x's exponent (integer arithmetic, exact for every finite x: the bits above the window only add multiples of
 * 4 to n, those below less than 2^-138 to the fraction), then Taylor polynomials of sin and cos on r (truncation
 * below 2^-63 relative for |r| <= pi/4). atan2: |y| / |x| or its inverse as a double-double t in [0, 1], then
 * atan(t) = atan(c) + atan((t - c) / (1 + t c)) with c = k / 8 nearest t, and a Taylor polynomial for |u| <= 1/16.
 */
#include "portable_math.h"

#include <float.h>
#include <stdint.h>
#include <string.h>

#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0
#error "portable_math.c needs double operations evaluated in double precision (FLT_EVAL_METHOD 0: SSE2, not x87)"
#endif

typedef struct {
    double hi, lo; /* hi + lo, |lo| <= ulp(hi) / 2 */
} DoubleDouble;

static uint64_t bits_of(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static double from_bits(uint64_t b) {
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}

/* 2^k for -1022 <= k <= 1023 (a normal number: built from its bits, exact). */
static double pow2(int k) { return from_bits((uint64_t)(k + 1023) << 52); }

static double magnitude(double x) { return from_bits(bits_of(x) & 0x7FFFFFFFFFFFFFFFULL); }
static int is_negative(double x) { return (int)(bits_of(x) >> 63); }
static double with_sign_of(double x, double sign) { return is_negative(sign) ? -magnitude(x) : magnitude(x); }
static int is_nan(double x) { return x != x; }

/* s + e = a + b exactly, for |a| >= |b| (or a = 0). */
static DoubleDouble fast_two_sum(double a, double b) {
    DoubleDouble r;
    r.hi = a + b;
    r.lo = b - (r.hi - a);
    return r;
}

/* s + e = a + b exactly, any order (Knuth). */
static DoubleDouble two_sum(double a, double b) {
    DoubleDouble r;
    double bb;
    r.hi = a + b;
    bb = r.hi - a;
    r.lo = (a - (r.hi - bb)) + (b - bb);
    return r;
}

/* x = hi + lo with 26-bit hi (Veltkamp), for |x| < 2^995. */
static void split(double x, double *hi, double *lo) {
    const double c = 134217729.0 * x; /* 2^27 + 1 */
    *hi = c - (c - x);
    *lo = x - *hi;
}

/* p + e = a b exactly (Dekker), while no partial product underflows or overflows. */
static DoubleDouble two_prod(double a, double b) {
    DoubleDouble r;
    double ah, al, bh, bl;
    split(a, &ah, &al);
    split(b, &bh, &bl);
    r.hi = a * b;
    r.lo = ((ah * bh - r.hi) + ah * bl + al * bh) + al * bl;
    return r;
}

static const double PIO2_HI = 0x1.921fb54442d18p+0; /* pi/2 = PIO2_HI + PIO2_LO to 107 bits */
static const double PIO2_LO = 0x1.1a62633145c07p-54;
static const double PIO4 = 0x1.921fb54442d18p-1;  /* pi/4 rounded to nearest */
static const double PI3O4 = 0x1.2d97c7f3321d2p+1; /* 3 pi/4 rounded to nearest */

/* 2/pi = sum_j TWO_OVER_PI[j] 2^(-32 (j + 1)): the first 1216 bits, enough for x up to DBL_MAX. */
static const uint32_t TWO_OVER_PI[38] = {
    0xA2F9836E, 0x4E441529, 0xFC2757D1, 0xF534DDC0, 0xDB629599, 0x3C439041, 0xFE5163AB, 0xDEBBC561, 0xB7246E3A, 0x424DD2E0,
    0x06492EEA, 0x09D1921C, 0xFE1DEB1C, 0xB129A73E, 0xE88235F5, 0x2EBB4484, 0xE99C7026, 0xB45F7E41, 0x3991D639, 0x835339F4,
    0x9C845F8B, 0xBDF9283B, 0x1FF897FF, 0xDE05980F, 0xEF2F118B, 0x5A0A6D1F, 0x6D367ECF, 0x27CB09B7, 0x4F463F66, 0x9E5FEA2D,
    0x7527BAC7, 0xEBE5F17B, 0x3D0739F7, 0x8A5292EA, 0x6BFB5FB1, 0x1F8D5D08, 0x56033046, 0xFC7B6BAB};

#define WINDOW_WORDS 7                  /* 224 bits of 2/pi */
#define PRODUCT_LIMBS (WINDOW_WORDS + 2) /* 53-bit significand times the window: 277 bits in 32-bit limbs */

/* Bits low .. low + 63 of the product (limbs of 32 bits, least significant first); bits outside it are 0. */
static uint64_t product_bits(const uint64_t limb[PRODUCT_LIMBS], int low) {
    uint64_t out = 0;
    int k;
    for (k = 63; k >= 0; k--) {
        const int p = low + k;
        const uint64_t bit = (p >= 0 && p < 32 * PRODUCT_LIMBS) ? (limb[p >> 5] >> (p & 31)) & 1U : 0U;
        out = out << 1 | bit;
    }
    return out;
}

/* limb = m W, W = TWO_OVER_PI[j0 .. j0 + WINDOW_WORDS - 1] as one integer (the first word most significant). */
static void multiply_window(uint64_t m, int j0, uint64_t limb[PRODUCT_LIMBS]) {
    const uint64_t m0 = m & 0xFFFFFFFFU, m1 = m >> 32, mask = 0xFFFFFFFFU;
    int i;
    for (i = 0; i < PRODUCT_LIMBS; i++) limb[i] = 0;
    for (i = 0; i < WINDOW_WORDS; i++) {
        const uint64_t w = TWO_OVER_PI[j0 + WINDOW_WORDS - 1 - i];
        const uint64_t low = w * m0, high = w * m1; /* < 2^64, < 2^53 */
        limb[i] += low & mask;
        limb[i + 1] += (low >> 32) + (high & mask);
        limb[i + 2] += high >> 32;
    }
    for (i = 0; i + 1 < PRODUCT_LIMBS; i++) {
        limb[i + 1] += limb[i] >> 32;
        limb[i] &= mask;
    }
}

/* The fraction f in [-1/2, 1/2] of x 2/pi given as the 192-bit fixed-point magnitude (w0 most significant, bit 63 of w0
 * worth 2^-1) and its sign: f pi/2 as a double-double. */
static DoubleDouble fraction_times_pio2(uint64_t w0, uint64_t w1, uint64_t w2, int negative) {
    DoubleDouble p, r;
    double hi, lo;
    int lz = 0;
    while (lz < 192 && !(w0 >> 63)) { /* normalise: the leading 1 to bit 63 of w0 */
        w0 = w0 << 1 | w1 >> 63;
        w1 = w1 << 1 | w2 >> 63;
        w2 <<= 1;
        lz++;
    }
    if (lz == 192) {
        r.hi = r.lo = 0.0;
        return r;
    }
    hi = (double)(int64_t)(w0 >> 11) * pow2(-53 - lz);                                /* 53 bits: exact */
    lo = (double)(int64_t)(((w0 & 0x7FFU) << 52) | (w1 >> 12)) * pow2(-116 - lz); /* the next 63 bits, rounded */
    p = two_prod(hi, PIO2_HI);
    r = fast_two_sum(p.hi, p.lo + (hi * PIO2_LO + lo * PIO2_HI));
    if (negative) {
        r.hi = -r.hi;
        r.lo = -r.lo;
    }
    return r;
}

/* x = n pi/2 + r for finite x >= 1/2: returns n mod 4 and r (|r| <= pi/4) as a double-double. */
static int reduce(double x, DoubleDouble *r) {
    const uint64_t b = bits_of(x);
    const uint64_t m = (b & 0xFFFFFFFFFFFFFULL) | 0x10000000000000ULL; /* x = m 2^e */
    const int e = (int)(b >> 52) - 1075;
    /* bit i of 2/pi (worth 2^-i) times m 2^e is a multiple of 4 for i <= e - 2: the window starts at bit e - 1 or before */
    const int first = e - 1 > 1 ? e - 1 : 1;
    const int j0 = (first - 1) / 32;
    const int point = 32 * (j0 + WINDOW_WORDS) - e; /* bit of the product worth 2^0 in x 2/pi */
    uint64_t limb[PRODUCT_LIMBS], w0, w1, w2;
    int n, negative = 0;
    multiply_window(m, j0, limb);
    n = (int)(product_bits(limb, point) & 3U);
    w0 = product_bits(limb, point - 64);
    w1 = product_bits(limb, point - 128);
    w2 = product_bits(limb, point - 192);
    if (w0 >> 63) { /* fraction >= 1/2: round n up, f = fraction - 1 */
        n = (n + 1) & 3;
        negative = 1;
        w2 = ~w2 + 1U;
        w1 = ~w1 + (w2 == 0U);
        w0 = ~w0 + (w2 == 0U && w1 == 0U);
    }
    *r = fraction_times_pio2(w0, w1, w2, negative);
    return n;
}

/* sin(r.hi + r.lo), |r| <= pi/4: r + r^3 P(r^2) (Taylor to r^17) + r.lo cos(r). */
static double sin_kernel(DoubleDouble r) {
    const double x = r.hi, z = x * x;
    const double p = -0x1.5555555555555p-3 +
                     z * (0x1.1111111111111p-7 +
                          z * (-0x1.a01a01a01a01ap-13 +
                               z * (0x1.71de3a556c734p-19 +
                                    z * (-0x1.ae64567f544e4p-26 +
                                         z * (0x1.6124613a86d09p-33 + z * (-0x1.ae7f3e733b81fp-41 + z * 0x1.952c77030ad4ap-49))))));
    return x + (x * z * p + r.lo * (1.0 - 0.5 * z));
}

/* cos(r.hi + r.lo), |r| <= pi/4: 1 - r^2/2 (r^2 exact, the subtraction's error kept) + r^4 Q(r^2) (Taylor to r^18) - r.lo r. */
static double cos_kernel(DoubleDouble r) {
    const double x = r.hi;
    const DoubleDouble z = two_prod(x, x);
    const double half = 0.5 * z.hi, w = 1.0 - half;
    const double zz = z.hi;
    const double q = 0x1.5555555555555p-5 +
                     zz * (-0x1.6c16c16c16c17p-10 +
                           zz * (0x1.a01a01a01a01ap-16 +
                                 zz * (-0x1.27e4fb7789f5cp-22 +
                                       zz * (0x1.1eed8eff8d898p-29 +
                                             zz * (-0x1.93974a8c07c9dp-37 + zz * (0x1.ae7f3e733b81fp-45 + zz * -0x1.6827863b97d97p-53))))));
    return w + ((((1.0 - w) - half) - 0.5 * z.lo) + (zz * zz * q - x * r.lo));
}

/* sin (want_sin) or cos of x: the kernel for quadrant n. */
static double sin_or_cos(double x, int want_sin) {
    const double a = magnitude(x);
    DoubleDouble r;
    int n;
    double y;
    if (!(a <= DBL_MAX)) return x - x; /* NaN for NaN and infinities */
    if (want_sin && a < 0x1p-26) return x;   /* |sin x - x| < x^3 / 6 < ulp(x) / 4 */
    if (!want_sin && a < 0x1p-27) return 1.0; /* 1 - cos x < x^2 / 2 < ulp(1) / 4 */
    if (a <= PIO4) {
        r.hi = a;
        r.lo = 0.0;
        n = 0;
    } else {
        n = reduce(a, &r);
    }
    if (!want_sin) n = (n + 1) & 3; /* cos x = sin(x + pi/2) */
    y = (n & 1) ? cos_kernel(r) : sin_kernel(r);
    if (n & 2) y = -y;
    return (want_sin && is_negative(x)) ? -y : y; /* sin is odd, cos even */
}

double portable_sin(double x) { return sin_or_cos(x, 1); }

double portable_cos(double x) { return sin_or_cos(x, 0); }

static const double ATAN_HI[9] = {0.0,
                                  0x1.fd5ba9aac2f6ep-4,
                                  0x1.f5b75f92c80ddp-3,
                                  0x1.6f61941e4def1p-2,
                                  0x1.dac670561bb4fp-2,
                                  0x1.1e00babdefeb4p-1,
                                  0x1.4978fa3269ee1p-1,
                                  0x1.700a7c5784634p-1,
                                  0x1.921fb54442d18p-1}; /* atan(k / 8) = ATAN_HI[k] + ATAN_LO[k] */
static const double ATAN_LO[9] = {0.0,
                                  -0x1.cd37686760c17p-59,
                                  0x1.8ab6e3cf7afbdp-57,
                                  -0x1.c63aae6f6e918p-56,
                                  0x1.a2b7f222f65e2p-56,
                                  -0x1.928df287a668fp-58,
                                  0x1.2419a87f2a458p-56,
                                  -0x1.8c34d25aadef6p-56,
                                  0x1.1a62633145c07p-55};

/* n / d for double-doubles, to about 104 bits. */
static DoubleDouble divide(DoubleDouble n, DoubleDouble d) {
    const double q1 = n.hi / d.hi;
    const DoubleDouble p = two_prod(q1, d.hi);
    const double remainder = (((n.hi - p.hi) - p.lo) + n.lo) - q1 * d.lo;
    return fast_two_sum(q1, remainder / d.hi);
}

/* atan(t) for a double-double t in [0, 1] (t.hi >= 2^-500), as a double-double. */
static DoubleDouble atan_unit(DoubleDouble t) {
    const int k = (int)(t.hi * 8.0 + 0.5);
    const double c = 0.125 * k;
    DoubleDouble u = t, s;
    double z, p;
    if (k > 0) { /* u = (t - c) / (1 + t c): t.hi - c is exact (t.hi within a factor 2 of c) */
        const DoubleDouble tc = two_prod(t.hi, c);
        DoubleDouble d = fast_two_sum(1.0, tc.hi);
        d = fast_two_sum(d.hi, d.lo + (tc.lo + t.lo * c));
        u = divide(two_sum(t.hi - c, t.lo), d);
    }
    z = u.hi * u.hi;
    p = -0x1.5555555555555p-2 +
        z * (0x1.999999999999ap-3 +
             z * (-0x1.2492492492492p-3 +
                  z * (0x1.c71c71c71c71cp-4 +
                       z * (-0x1.745d1745d1746p-4 + z * (0x1.3b13b13b13b14p-4 + z * (-0x1.1111111111111p-4 + z * 0x1.e1e1e1e1e1e1ep-5))))));
    s = two_sum(ATAN_HI[k], u.hi);
    return fast_two_sum(s.hi, s.lo + (ATAN_LO[k] + u.lo + u.hi * z * p));
}

/* c_hi + c_lo - a for a double-double a smaller than c. */
static DoubleDouble minus_from(double c_hi, double c_lo, DoubleDouble a) {
    const DoubleDouble s = two_sum(c_hi, -a.hi);
    return fast_two_sum(s.hi, s.lo + (c_lo - a.lo));
}

/* atan2 of finite nonzero ay = |y|, ax = |x|, in [0, pi/2]. */
static DoubleDouble atan2_first_quadrant(double ay, double ax) {
    double num = ay <= ax ? ay : ax, den = ay <= ax ? ax : ay;
    const int e = (int)(bits_of(den) >> 52) - 1023; /* den in [2^e, 2^(e+1)) (e = -1023 for subnormals) */
    DoubleDouble n, d, t, a;
    if (e > 0 || e < -1) { /* den into [1/2, 4): no partial product of two_prod can overflow or underflow */
        const double s1 = pow2(e > 0 ? -e / 2 : (-e) / 2), s2 = pow2(e > 0 ? -(e - e / 2) : (-e) - (-e) / 2);
        num = num * s1 * s2;
        den = den * s1 * s2;
    }
    if (num < 0x1p-500 * den) { /* atan t = t (1 - t^2 / 3 ...): t rounded is within 1/2 ulp */
        t.hi = num / den;
        t.lo = 0.0;
        return ay <= ax ? t : minus_from(PIO2_HI, PIO2_LO, t);
    }
    n.hi = num;
    n.lo = 0.0;
    d.hi = den;
    d.lo = 0.0;
    t = divide(n, d);
    a = atan_unit(t);
    return ay <= ax ? a : minus_from(PIO2_HI, PIO2_LO, a);
}

double portable_atan2(double y, double x) {
    const double ay = magnitude(y), ax = magnitude(x);
    DoubleDouble a;
    if (is_nan(x) || is_nan(y)) return x + y;
    if (ay > DBL_MAX) return with_sign_of(ax > DBL_MAX ? (is_negative(x) ? PI3O4 : PIO4) : PIO2_HI, y);
    if (ax > DBL_MAX) return with_sign_of(is_negative(x) ? 2.0 * PIO2_HI : 0.0, y);
    if (ay == 0.0) return with_sign_of(is_negative(x) ? 2.0 * PIO2_HI : 0.0, y);
    if (ax == 0.0) return with_sign_of(PIO2_HI, y);
    a = atan2_first_quadrant(ay, ax);
    if (is_negative(x)) a = minus_from(2.0 * PIO2_HI, 2.0 * PIO2_LO, a);
    return with_sign_of(a.hi, y);
}
