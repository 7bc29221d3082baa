/*
 * The feed-forward's leg estimates adapted online (fmu/CONTROLLER.md, step 14; Python twin fmu/adaptation.py, whose
 * docstring derives the law).
 *
 * Steps 7b-7d are linear in the legs' estimates: Phi_0, the wrench of step 7b at the design damping, and Phi_1, that of
 * steps 7c-7d at the design masses and inertias (together: the deck's motion cannot tell the cylinder's from the piston's).
 * The wrench the legs were asked for, Z = W_fb + sum_k (Phi_k + dr_k (Phi_k - Phi_k,0)), measures what the plant's legs
 * need, sum_k rho_k* Phi_k besides constants; a normalised gradient on the high-passed prediction error,
 * dr_k' = gamma Psi_k . (HP(Z) - sum_k rho_k Psi_k) / (P_k + F^2), Psi_k = HP(Phi_k), estimates rho_k = 1 + dr_k within
 * [adapt.min_ratio, adapt.max_ratio], and the controller adds sum_k dr_k (Phi_k - Phi_k,0). No FMI here.
 */
#ifndef STEWART_ADAPTATION_H
#define STEWART_ADAPTATION_H

#include "controller.h"
#include "feedforward.h"

/* W (world, about the top centre): the correction sum_k dr_k (phi_k - phi_k,0) of steps 7b-7d's wrench for the adapted
 * estimates, phi_k,0 the regressor at the first sample (the legs' weight at the start pose stays the design's: its constant
 * part is the integrators' like any load's, so an estimate on the move does not shift the top); torque rows times lever.
 * Returns 0 (W untouched) while every dr_k is 0 or before the first sample: the design feed-forward, bit for bit. */
int adaptation_correction(const ControllerState *state, const double phi[CONTROLLER_ADAPTED][CONTROLLER_LEGS], double lever,
                          double W[CONTROLLER_LEGS]);

/* phi[k] (world, about the top centre, torques over lever [m]): the wrench of steps 7b-7d with estimate k alone at its
 * design value, phi[0] = J_T^T (c ldot_B), phi[1] = -W_legs, legs_wrench: steps 7c-7d's wrench of the legs' masses and
 * inertias at their design values (feedforward.h, as the controller computed it this sample; NULL without leg masses: 0).
 * J: J_T's rows [n_i, a_T,i x n_i]; ldot_B: step 7b's deck leg rates. */
void adaptation_regressor(const ControllerParams *p, const double legs_wrench[CONTROLLER_LEGS], const double J[CONTROLLER_LEGS][CONTROLLER_LEGS],
                          const double ldot_B[CONTROLLER_LEGS], double lever, double phi[CONTROLLER_ADAPTED][CONTROLLER_LEGS]);

/* One period T of the adaptation from this sample's regressor and feedback wrench (sample->adapt_phi, adapt_fb). */
void adaptation_advance(const ControllerParams *p, ControllerState *state, const ControllerSample *sample);

/* 0 if a ratio offset lies outside [adapt.min_ratio - 1, adapt.max_ratio - 1] (the field list bounds the rest). */
int adaptation_state_valid(const ControllerParams *p, const ControllerState *state);

#endif
