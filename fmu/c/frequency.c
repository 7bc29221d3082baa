/* Step 12 of fmu/CONTROLLER.md: the deck's frequency from its measured motion (see frequency.h). */
#include "frequency.h"

#include <math.h>

#define N CONTROLLER_LEGS

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

double frequency_current(const ControllerParams *p, const ControllerState *state) {
    if (!p->freq_track) return p->sigma_r;
    return p->sigma_r * (1.0 + state->freq_dk);
}

void frequency_advance(const ControllerParams *p, ControllerState *state, const double ldot_B[N]) {
    const double T = p->T;
    const double w = p->sigma_r * (1.0 + state->freq_dk_fll);
    const double floor = N * p->freq_min_amplitude * p->freq_min_amplitude;
    double norm = floor, error = 0.0, step;
    int i;
    if (!p->freq_track) return;
    for (i = 0; i < N; i++) {
        double *x = state->freq_sogi[i]; /* (v, qv): the band-passed rate and its quadrature */
        const double e = ldot_B[i] - x[0];
        norm += x[0] * x[0] + x[1] * x[1];
        error += e * x[1];
        x[0] += T * (p->freq_bandwidth * w * e - w * x[1]); /* symplectic Euler: qv takes the new v */
        x[1] += T * w * x[0];
    }
    /* FLL: a frequency above the deck's leaves e in phase with qv; normalised by the band-passed power (with its floor) */
    step = -p->freq_gain * (w / p->sigma_r) * T * error / norm;
    state->freq_dk_fll = clamp(state->freq_dk_fll + step, p->freq_min_ratio - 1.0, p->freq_max_ratio - 1.0);
    state->freq_dk += clamp(state->freq_dk_fll - state->freq_dk, -p->freq_max_rate * T, p->freq_max_rate * T);
}

int frequency_state_valid(const ControllerParams *p, const ControllerState *state) {
    const double lo = p->freq_min_ratio - 1.0, hi = p->freq_max_ratio - 1.0;
    if (!controller_all_finite(&state->freq_sogi[0][0], 2 * N)) return 0;
    if (!(state->freq_dk_fll >= lo && state->freq_dk_fll <= hi)) return 0;
    return state->freq_dk >= lo && state->freq_dk <= hi;
}
