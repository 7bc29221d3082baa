/* Rows of doubles as CSV text, each number as Python's "%.10g" % x writes it, the same bytes (cosim/report/csv_stream.py
 * drives it; tests/test_number_format.py holds it to Python's formatting).
 *
 * Why not snprintf alone: it costs about as much as Python's formatting, and a run's timeseries.csv has some 80 numbers a
 * step. The fast path scales |x| by an exact power of ten (or two: at most two roundings) to s in [1e9, 1e10), so that
 * the 10 significant digits are s rounded to an integer. s is within 2.3e-6 of the exact product (at most two
 * roundings, each of relative error 2^-53, of a number below 1e10), so where s's fraction is further than 1e-5 from one
 * half its rounding is the exact value's rounding. Elsewhere (a near tie, an exact tie: round half to even) and outside
 * the powers' range, the number goes to snprintf, whose digits are exact (glibc, macOS), like Python's. NaN is "nan"
 * whatever its sign, as in Python (snprintf would write "-nan"). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define DIGITS 10
#define TIE_MARGIN 1e-5

static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* a 10^k for k in [-22, 44] (each power exact), or -1 where k is outside */
static double scaled(double a, int k) {
  if (k >= 0 && k <= 22) return a * POW10[k];
  if (k > 22 && k <= 44) return (a * POW10[22]) * POW10[k - 22];
  if (k < 0 && k >= -22) return a / POW10[-k];
  return -1.0;
}

/* The 10 significant digits of a > 0 (finite) as m in [1e9, 1e10) with its decimal exponent, when the fast path is
 * sure of them (1), else 0. */
static int ten_digits(double a, uint64_t *m, int *exponent) {
  int e2;
  frexp(a, &e2);
  int x = (int)floor((e2 - 1) * 0.30102999566398120); /* floor(log10 a) or one below it */
  double s = scaled(a, DIGITS - 1 - x);
  if (s >= 1e10) s = scaled(a, DIGITS - 1 - ++x);
  if (s < 0.0) return 0;
  const double whole = floor(s);
  const double fraction = s - whole; /* exact: whole and s share their binade or whole is 0 */
  if (fabs(fraction - 0.5) < TIE_MARGIN) return 0;
  uint64_t r = (uint64_t)whole + (fraction > 0.5);
  if (r == 10000000000ULL) r = 1000000000ULL, ++x;
  if (r < 1000000000ULL || r >= 10000000000ULL) return 0;
  *m = r, *exponent = x;
  return 1;
}

static char *put_exponent(char *p, int x) {
  *p++ = 'e';
  *p++ = x < 0 ? '-' : '+';
  unsigned u = (unsigned)(x < 0 ? -x : x);
  char tmp[4];
  int n = 0;
  do tmp[n++] = (char)('0' + u % 10), u /= 10;
  while (u);
  if (n < 2) tmp[n++] = '0';
  while (n) *p++ = tmp[--n];
  return p;
}

/* %g's layout of the digits: fixed for -4 <= x < 10, else d.ddde+XX; trailing zeros and a bare point left out */
static char *put_digits(char *p, uint64_t m, int x) {
  char d[DIGITS];
  for (int i = DIGITS - 1; i >= 0; --i) d[i] = (char)('0' + m % 10), m /= 10;
  int n = DIGITS;
  while (n > 1 && d[n - 1] == '0') --n;
  if (x < -4 || x >= DIGITS) {
    *p++ = d[0];
    if (n > 1) *p++ = '.', memcpy(p, d + 1, (size_t)(n - 1)), p += n - 1;
    return put_exponent(p, x);
  }
  if (x < 0) {
    *p++ = '0', *p++ = '.';
    for (int i = 0; i < -x - 1; ++i) *p++ = '0';
    memcpy(p, d, (size_t)n);
    return p + n;
  }
  memcpy(p, d, (size_t)(x + 1)), p += x + 1;
  if (n > x + 1) *p++ = '.', memcpy(p, d + x + 1, (size_t)(n - x - 1)), p += n - x - 1;
  return p;
}

static char *put_number(char *p, double v) {
  if (isnan(v)) return memcpy(p, "nan", 3), p + 3;
  if (signbit(v)) *p++ = '-', v = -v;
  if (isinf(v)) return memcpy(p, "inf", 3), p + 3;
  if (v == 0.0) return *p++ = '0', p;
  uint64_t m;
  int x;
  if (ten_digits(v, &m, &x)) return put_digits(p, m, x);
  char buf[32];
  const int n = snprintf(buf, sizeof buf, "%.10g", v);
  memcpy(p, buf, (size_t)n);
  return p + n;
}

/* rows x cols doubles (row-major) as CSV lines into out (room for max_chars() a number, counting its separator): the
 * bytes written */
__attribute__((visibility("default"))) size_t format_rows(const double *data, long rows, long cols, char *out) {
  char *p = out;
  for (long r = 0; r < rows; ++r) {
    const double *row = data + r * cols;
    for (long c = 0; c < cols; ++c) {
      p = put_number(p, row[c]);
      *p++ = c + 1 < cols ? ',' : '\n';
    }
  }
  return (size_t)(p - out);
}

/* a bound on one number's text with its separator (17 and 1: "-1.234567891e-300,") */
__attribute__((visibility("default"))) int max_chars(void) { return 24; }
