/*
 * Unit-quaternion arithmetic the controller's steps share (Hamilton convention, scalar first). No FMI here.
 */
#ifndef STEWART_QUATERNION_H
#define STEWART_QUATERNION_H

/* out = a b */
void quat_mul(const double a[4], const double b[4], double out[4]);

/* out = q exp(phi / 2) renormalised: q turned by the body rotation vector phi (sin and cos portable: the same bits
 * everywhere). */
void quat_turned(const double q[4], const double phi[3], double out[4]);

#endif
