/*
 * Step 7a for the deck's attitude (fmu/CONTROLLER.md; Python twin fmu/deck_blend.py): base.q blended with the attitude
 * predicted from the last sample's blend and the deck's measured rates (base.omega, base.omega_dot), at step 7a's corner
 * ff.velocity_blend, so that the motion reference unit's attitude noise reaches J_T and the feed-forwards' geometry
 * low-passed while the gyro carries the deck's motion without lag. No FMI here.
 */
#ifndef STEWART_DECK_ATTITUDE_H
#define STEWART_DECK_ATTITUDE_H

#include "controller.h"

/* q_B (this sample's unit base.q) replaced by its blend with the prediction state->deck_q when step 7a blends (twist
 * source 2, ff.velocity_blend > 0) and the state holds one; unchanged otherwise. */
void deck_attitude_blend(const ControllerParams *p, const ControllerState *state, double q_B[4]);

/* next = q advanced over T by the body rates w and w_dot (the rotation vector T w + T^2 w_dot / 2), renormalised. */
void deck_attitude_predict(const ControllerParams *p, const double q[4], const double w[3], const double w_dot[3], double next[4]);

/* A restored state's attitudes usable: state->deck_q and next (the sample's prediction) each all zero (none yet) or a unit
 * quaternion within CONTROLLER_QUAT_TOL, and state->deck_q a unit one where step 7a blends with it. */
int deck_attitude_state_valid(const ControllerParams *p, const ControllerState *state, const double next[4]);

#endif
