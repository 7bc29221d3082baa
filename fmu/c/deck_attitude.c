/* Step 7a for the deck's attitude (see deck_attitude.h). */
#include "deck_attitude.h"

#include <math.h>

#include "portable_math.h"

static void quat_mul(const double a[4], const double b[4], double out[4]) {
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* q exp(phi / 2) renormalised: q turned by the body rotation vector phi (sin and cos portable: the same bits everywhere). */
static void turned(const double q[4], const double phi[3], double out[4]) {
    const double angle = sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    const double s = angle < 1e-12 ? 0.5 : portable_sin(0.5 * angle) / angle;
    const double dq[4] = {angle < 1e-12 ? 1.0 : portable_cos(0.5 * angle), s * phi[0], s * phi[1], s * phi[2]};
    double norm;
    int k;
    quat_mul(q, dq, out);
    norm = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
    for (k = 0; k < 4; k++) out[k] /= norm;
}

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
    turned(a, phi, q_B);
}

void deck_attitude_predict(const ControllerParams *p, const double q[4], const double w[3], const double w_dot[3], double next[4]) {
    const double T = p->T;
    const double phi[3] = {T * w[0] + 0.5 * T * T * w_dot[0], T * w[1] + 0.5 * T * T * w_dot[1], T * w[2] + 0.5 * T * T * w_dot[2]};
    turned(q, phi, next);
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
