/*
 * The internal model that follows the sea (fmu/CONTROLLER.md, step 12; Python twin fmu/frequency.py).
 *
 * A frequency-locked loop on the leg rates the deck causes (step 7b's ldot_B,i): one second-order generalised integrator
 * per leg, all sharing one frequency w = sigma_r (1 + dk_fll), which the loop adapts until the legs' band-passed rates
 * have no quadrature error; dk_fll is bounded to the design range and the frequency the resonators use,
 * sigma_hat = sigma_r (1 + dk), follows dk_fll at a bounded rate. No FMI here.
 */
#ifndef STEWART_FREQUENCY_H
#define STEWART_FREQUENCY_H

#include "controller.h"

/* [rad/s] the frequency the resonators use at this sample: sigma_r when tracking is off (bit for bit), else sigma_r (1 + dk). */
double frequency_current(const ControllerParams *p, const ControllerState *state);

/* One period T of the frequency-locked loop driven by this sample's deck leg rates ldot_B (state->freq_*). */
void frequency_advance(const ControllerParams *p, ControllerState *state, const double ldot_B[CONTROLLER_LEGS]);

/* The rotation resonators' gains at this sample into K: rot_K unless the resonators follow the deck with a schedule, else
 * the schedule's nodes interpolated linearly at 1 + dk (held at the end nodes), exactly a node's gains where 1 + dk is one. */
void frequency_rotation_gains(const ControllerParams *p, const ControllerState *state, double K[3][CONTROLLER_ROT_STATES]);

/* 0 if the schedule's used node ratios rot.schedule_ratio[1..nodes] do not ascend strictly; *bad = the 0-based node after the step. */
int frequency_schedule_ascending(const ControllerParams *p, int *bad);

/* 0 if the state's frequency offsets lie outside the design range [min_ratio - 1, max_ratio - 1] or a state is not finite. */
int frequency_state_valid(const ControllerParams *p, const ControllerState *state);

#endif
