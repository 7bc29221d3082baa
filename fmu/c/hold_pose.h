/*
 * Step 6's poses (fmu/CONTROLLER.md; Python twin fmu/hold_pose.py): the top and deck poses the leg geometry and J_T of
 * steps 6-7d are evaluated at, the measured ones advanced along their measured twists by jacobian_lead samples. The
 * forces are held over the next T while both bodies move on; the wrench they make is J_T^T f at the poses of the moment,
 * so the weight held through J_T at the sampled pose acts, through the held load's geometric stiffness, on the top's
 * drift since the sample (fmu/DESIGN_NOTES.md, "The held load's geometric stiffness and step 6's hold pose"). No FMI here.
 */
#ifndef STEWART_HOLD_POSE_H
#define STEWART_HOLD_POSE_H

#include "controller.h"

/* A pose (p, q) advanced along its twist by jacobian_lead samples: p_s = p + tau v (world velocity), q_s = q exp(tau w / 2)
 * (body rates), tau = jacobian_lead T; the pose itself (the same bits) when jacobian_lead is 0. Step 6 takes the top's
 * (top.v, top.omega) and the deck's (step 7a's velocity, base.omega). */
void hold_pose(const ControllerParams *p, const double pos[3], const double q[4], const double v[3], const double w[3], double p_s[3],
               double q_s[4]);

#endif
