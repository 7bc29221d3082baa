/* Step 6's pose (see hold_pose.h). */
#include "hold_pose.h"

#include <string.h>

#include "quaternion.h"

void hold_pose(const ControllerParams *p, const ControllerInputs *in, const double q_T[4], double p_s[3], double q_s[4]) {
    const double tau = p->jacobian_lead * p->T;
    double phi[3];
    int k;
    if (tau == 0.0) {
        memcpy(p_s, in->top_p, 3 * sizeof(double));
        memcpy(q_s, q_T, 4 * sizeof(double));
        return;
    }
    for (k = 0; k < 3; k++) {
        p_s[k] = in->top_p[k] + tau * in->top_v[k];
        phi[k] = tau * in->top_omega[k];
    }
    quat_turned(q_T, phi, q_s);
}
