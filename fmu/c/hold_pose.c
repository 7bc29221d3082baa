/* Step 6's poses (see hold_pose.h). */
#include "hold_pose.h"

#include <string.h>

#include "quaternion.h"

void hold_pose(const ControllerParams *p, const double pos[3], const double q[4], const double v[3], const double w[3], double p_s[3],
               double q_s[4]) {
    const double tau = p->jacobian_lead * p->T;
    double phi[3];
    int k;
    if (tau == 0.0) {
        memcpy(p_s, pos, 3 * sizeof(double));
        memcpy(q_s, q, 4 * sizeof(double));
        return;
    }
    for (k = 0; k < 3; k++) {
        p_s[k] = pos[k] + tau * v[k];
        phi[k] = tau * w[k];
    }
    quat_turned(q, phi, q_s);
}
