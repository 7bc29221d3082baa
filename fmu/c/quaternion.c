/* Unit-quaternion arithmetic (see quaternion.h). */
#include "quaternion.h"

#include <math.h>

#include "portable_math.h"

void quat_mul(const double a[4], const double b[4], double out[4]) {
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

void quat_turned(const double q[4], const double phi[3], double out[4]) {
    const double angle = sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    const double s = angle < 1e-12 ? 0.5 : portable_sin(0.5 * angle) / angle;
    const double dq[4] = {angle < 1e-12 ? 1.0 : portable_cos(0.5 * angle), s * phi[0], s * phi[1], s * phi[2]};
    double norm;
    int k;
    quat_mul(q, dq, out);
    norm = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
    for (k = 0; k < 4; k++) out[k] /= norm;
}
