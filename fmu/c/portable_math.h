/*
 * The controller's transcendental functions, computed by this project's own code from IEEE 754 double operations
 * only (+, -, *, / and integer arithmetic), so that every platform's build of the FMU gives the same bits: the C
 * library's sin, cos and atan2 differ between platforms (glibc, mingw-w64's msvcrt) in the last place. Each result
 * is within 1 ulp of the correctly rounded one for every finite argument (sin and cos with an exact argument
 * reduction however large |x| is). Exact functions (sqrt, fabs, floor) stay the C library's: IEEE 754 fixes their
 * result.
 */
#ifndef PORTABLE_MATH_H
#define PORTABLE_MATH_H

double portable_sin(double x);
double portable_cos(double x);
double portable_atan2(double y, double x); /* C99 Annex F's special cases (signed zeros, infinities, NaN) */

#endif
