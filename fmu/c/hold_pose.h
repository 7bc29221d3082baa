/*
 * Step 6's pose (fmu/CONTROLLER.md; Python twin fmu/hold_pose.py): the top pose the leg geometry and J_T of steps 6-7d
 * are evaluated at, the measured one advanced along the measured twist by jacobian_lead samples. The forces are held
 * over the next T while the top moves on; the wrench they make is J_T^T f at the pose of the moment, so the weight held
 * through J_T at the sampled pose acts, through the held load's geometric stiffness, on the top's drift since the
 * sample (fmu/DESIGN_NOTES.md, "The held load's geometric stiffness"). No FMI here.
 */
#ifndef STEWART_HOLD_POSE_H
#define STEWART_HOLD_POSE_H

#include "controller.h"

/* p_s = top.p + tau top.v, q_s = q_T exp(tau top.omega / 2) (body rates), tau = jacobian_lead T; the measured pose itself
 * (the same bits) when jacobian_lead is 0. q_T: the sample's unit top.q. */
void hold_pose(const ControllerParams *p, const ControllerInputs *in, const double q_T[4], double p_s[3], double q_s[4]);

#endif
