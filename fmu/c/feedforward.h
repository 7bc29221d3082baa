/*
 * The legs' inertia seen by the held top (fmu/CONTROLLER.md, step 7d; Python twin fmu/feedforward.py).
 *
 * With the top held still and the deck moving, each U-P-S leg swings and slides with the deck: its cylinder (mass m_c, CoM
 * d_c,i from B_i) and piston (m_p, CoM d_p,i = l_i - e_p,i from B_i) accelerate, and the forces their inertia needs pass
 * through the spherical joint into the top. This module gives that part of the wrench the legs put on the held top, from the
 * deck's twist and acceleration and the controller's estimates, and the weight's part (step 7c); the damping part is step 7b.
 * No FMI here.
 */
#ifndef STEWART_FEEDFORWARD_H
#define STEWART_FEEDFORWARD_H

#include "controller.h"

/* The deck's motion, world frame: velocity v and acceleration a of the base origin, angular velocity w and acceleration alpha. */
typedef struct {
    double v[3];
    double w[3];
    double a[3];
    double alpha[3];
} DeckMotion;

/* Step 7c: adds to W (world, about the top centre: [force; torque]) the wrench the legs' own weight puts on the held top for
 * the mass estimates m_c, m_p [kg]: F_i = m_p (g . n_i) n_i + ((m_c d_c,i + m_p d_p,i) / l_i) (g - (g . n_i) n_i),
 * d_p,i = l_i - e_p,i, g = (0, 0, -g): the part across the leg from the moments about B_i (the universal joint carries no
 * moment in statics), the part along it from the piston's balance (fmu/leg_gravity.py). n[i], length[i]: the leg unit
 * vectors and lengths; a_T[i]: R_T T_i (world). */
void feedforward_add_gravity_wrench(const ControllerParams *p, double m_c, double m_p, const double n[CONTROLLER_LEGS][3],
                                    const double length[CONTROLLER_LEGS], const double a_T[CONTROLLER_LEGS][3], double W[CONTROLLER_LEGS]);

/* Step 7d: adds to W the wrench the legs' inertia puts on the held top for the mass estimates m_c, m_p [kg] and the sum J
 * [kg m^2] of the cylinder's and the piston's inertia across the leg (each about its CoM): per leg
 * F_i = -m_p (a_p,i . n_i) n_i - (m_c d_c,i a_c,i,perp + m_p d_p,i a_p,i,perp + (J_c + J_p) nddot_i,perp) / l_i.
 * a_B[i]: R_B B_i (world). */
void feedforward_add_inertia_wrench(const ControllerParams *p, double m_c, double m_p, double J, const double n[CONTROLLER_LEGS][3], const double length[CONTROLLER_LEGS],
                                    const double a_T[CONTROLLER_LEGS][3], const double a_B[CONTROLLER_LEGS][3], const DeckMotion *deck,
                                    double W[CONTROLLER_LEGS]);

#endif
