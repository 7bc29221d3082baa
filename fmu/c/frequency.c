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

void frequency_rotation_gains(const ControllerParams *p, const ControllerState *state, double K[3][CONTROLLER_ROT_STATES]) {
    const int n = p->rot_schedule_nodes;
    const double x = 1.0 + state->freq_dk; /* not sigma_hat / sigma_r: at dk = 0 exactly 1, a node's own ratio */
    const double *r = p->rot_schedule_ratio;
    double t;
    int i = 0, j, c;
    if (!p->freq_track || n <= 0) {
        for (j = 0; j < 3; j++) {
            for (c = 0; c < CONTROLLER_ROT_STATES; c++) K[j][c] = p->rot_K[j][c];
        }
        return;
    }
    while (i < n - 2 && x > r[i + 1]) i++;
    t = n < 2 ? 0.0 : clamp((x - r[i]) / (r[i + 1] - r[i]), 0.0, 1.0);
    /* (1 - t) a + t b: a node's gains to the bit at t = 0 and at t = 1 */
    for (j = 0; j < 3; j++) {
        for (c = 0; c < CONTROLLER_ROT_STATES; c++) {
            K[j][c] = n < 2 ? p->rot_schedule_K[0][j][c] : (1.0 - t) * p->rot_schedule_K[i][j][c] + t * p->rot_schedule_K[i + 1][j][c];
        }
    }
}

int frequency_schedule_ascending(const ControllerParams *p, int *bad) {
    int i;
    for (i = 1; i < p->rot_schedule_nodes; i++) {
        if (!(p->rot_schedule_ratio[i] > p->rot_schedule_ratio[i - 1])) {
            *bad = i;
            return 0;
        }
    }
    return 1;
}

int frequency_state_valid(const ControllerParams *p, const ControllerState *state) {
    const double lo = p->freq_min_ratio - 1.0, hi = p->freq_max_ratio - 1.0;
    if (!controller_all_finite(&state->freq_sogi[0][0], 2 * N)) return 0;
    if (!(state->freq_dk_fll >= lo && state->freq_dk_fll <= hi)) return 0;
    return state->freq_dk >= lo && state->freq_dk <= hi;
}
