/* Step 7a for the deck's attitude (see deck_attitude.h). */
#include "deck_attitude.h"

#include <math.h>

#include "quaternion.h"

void deck_attitude_blend(const ControllerParams *p, const ControllerState *state, double q_B[4]) {
    const double *a = state->deck_q;
    double error[4], phi[3];
    int k;
    if (!(p->base_twist_source == 2 && p->deck_velocity_blend > 0.0 && state->deck_v_valid)) return;
    /* the prediction's error in its own frame, conj(q_pred) q_B, taken back by the fraction k T of its rotation vector */
    error[0] = a[0] * q_B[0] + a[1] * q_B[1] + a[2] * q_B[2] + a[3] * q_B[3];
    error[1] = a[0] * q_B[1] - a[1] * q_B[0] - a[2] * q_B[3] + a[3] * q_B[2];
    error[2] = a[0] * q_B[2] + a[1] * q_B[3] - a[2] * q_B[0] - a[3] * q_B[1];
    error[3] = a[0] * q_B[3] - a[1] * q_B[2] + a[2] * q_B[1] - a[3] * q_B[0];
    controller_quat_log(error, phi);
    for (k = 0; k < 3; k++) phi[k] *= p->deck_velocity_blend * p->T;
    quat_turned(a, phi, q_B);
}

void deck_attitude_predict(const ControllerParams *p, const double q[4], const double w[3], const double w_dot[3], double next[4]) {
    const double T = p->T;
    const double phi[3] = {T * w[0] + 0.5 * T * T * w_dot[0], T * w[1] + 0.5 * T * T * w_dot[1], T * w[2] + 0.5 * T * T * w_dot[2]};
    quat_turned(q, phi, next);
}

/* 1 for a unit quaternion (within the inputs' renormalisation tolerance), 0 for all zeros, -1 otherwise. */
static int attitude_kind(const double q[4]) {
    const double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (norm == 0.0) return 0;
    return fabs(norm - 1.0) <= CONTROLLER_QUAT_TOL ? 1 : -1;
}

int deck_attitude_state_valid(const ControllerParams *p, const ControllerState *state, const double next[4]) {
    const int blends = p->base_twist_source == 2 && p->deck_velocity_blend > 0.0 && state->deck_v_valid;
    const int kind = attitude_kind(state->deck_q);
    if (attitude_kind(next) < 0 || kind < 0) return 0;
    return !blends || kind == 1;
}
