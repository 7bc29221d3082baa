/* Step 14 of fmu/CONTROLLER.md: the feed-forward's leg estimates adapted online (see adaptation.h). */
#include "adaptation.h"
#include <math.h>

#define N CONTROLLER_LEGS
#define K CONTROLLER_ADAPTED

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

int adaptation_correction(const ControllerState *state, const double phi[K][N], double lever, double W[N]) {
    int k, j, any = 0;
    for (k = 0; k < K; k++) any |= state->adapt_dr[k] != 0.0;
    if (!any || !state->adapt_primed) return 0;
    for (j = 0; j < N; j++) {
        W[j] = 0.0;
        for (k = 0; k < K; k++) W[j] += state->adapt_dr[k] * (phi[k][j] - state->adapt_phi0[k][j]);
        if (j >= 3) W[j] *= lever;
    }
    return 1;
}

void adaptation_regressor(const ControllerParams *p, const double legs_wrench[N], const double J[N][N], const double ldot_B[N],
                          double lever, double phi[K][N]) {
    int i, j, k;
    for (k = 0; k < K; k++) {
        for (j = 0; j < N; j++) phi[k][j] = 0.0;
    }
    for (j = 0; j < N; j++) {
        for (i = 0; i < N; i++) phi[0][j] += J[i][j] * p->ff_damping * ldot_B[i];
    }
    if (legs_wrench != NULL) {
        for (j = 0; j < N; j++) phi[1][j] = legs_wrench[j];
    }
    for (k = 0; k < K; k++) {
        for (j = 0; j < N; j++) {
            if (k > 0) phi[k][j] = -phi[k][j];
            if (j >= 3) phi[k][j] /= lever;
        }
    }
}

/* x through two first-order high-passes in cascade (each x - its low-pass, the low-pass advanced by forward Euler at the
 * cut-off): a ramp (a payload's weight or a sag coming in) leaves nothing behind. */
static double high_pass(double lp[2], double x, double a) {
    const double h1 = x - lp[0];
    double h2;
    lp[0] += a * h1;
    h2 = h1 - lp[1];
    lp[1] += a * h2;
    return h2;
}

void adaptation_advance(const ControllerParams *p, ControllerState *state, const ControllerSample *sample) {
    const double a = p->adapt_cutoff * p->T;
    const double floor = p->adapt_min_excitation * p->adapt_min_excitation;
    double Z[N], E[N], psi[K][N], rho[K], bound = 0.0;
    int k, j;
    if (!p->adapt) return;
    /* Z = W_fb + sum_k (Phi_k + dr_k (Phi_k - Phi_k,0)), the wrench the legs were asked for: the plant's legs need about
     * sum_k rho_k* Phi_k of it, besides constants (the high-pass removes them) */
    for (k = 0; k < K; k++) rho[k] = 1.0 + state->adapt_dr[k];
    for (j = 0; j < N; j++) {
        Z[j] = sample->adapt_fb[j];
        for (k = 0; k < K; k++) Z[j] += sample->adapt_phi[k][j] + state->adapt_dr[k] * (sample->adapt_phi[k][j] - state->adapt_phi0[k][j]);
    }
    if (!state->adapt_primed) { /* the filters start from the first sample's values, as if it had always been so */
        for (j = 0; j < N; j++) {
            state->adapt_lp[K][j][0] = Z[j];
            for (k = 0; k < K; k++) state->adapt_lp[k][j][0] = state->adapt_phi0[k][j] = sample->adapt_phi[k][j];
        }
        state->adapt_primed = 1;
        return;
    }
    for (j = 0; j < N; j++) E[j] = high_pass(state->adapt_lp[K][j], Z[j], a);
    for (k = 0; k < K; k++) {
        double power = 0.0;
        for (j = 0; j < N; j++) {
            psi[k][j] = high_pass(state->adapt_lp[k][j], sample->adapt_phi[k][j], a);
            power += psi[k][j] * psi[k][j];
        }
        state->adapt_power[k] += a * (power - state->adapt_power[k]);
        bound += state->adapt_power[k];
    }
    /* the prediction error, each element bounded by what the legs at the largest estimates could explain (and the floor): a
     * larger error is not the legs' (a load coming in) and would only drag the estimates */
    bound = p->adapt_max_ratio * sqrt(bound) + p->adapt_min_excitation;
    for (j = 0; j < N; j++) {
        double eps = E[j];
        for (k = 0; k < K; k++) eps -= rho[k] * psi[k][j];
        E[j] = clamp(eps, -bound, bound);
    }
    /* no step (the filters ran) at a saturated sample, whose forces were not the ones asked for, nor while the governor
     * rides: the top then moves with the deck and its own inertia is in Z */
    if (sample->saturated || sample->ws.next.s[0] != 0.0 || sample->ws.next.s[1] != 0.0) return;
    for (k = 0; k < K; k++) {
        double corr = 0.0;
        for (j = 0; j < N; j++) corr += psi[k][j] * E[j];
        state->adapt_dr[k] = clamp(state->adapt_dr[k] + p->adapt_gain * p->T * corr / (state->adapt_power[k] + floor),
                                   p->adapt_min_ratio - 1.0, p->adapt_max_ratio - 1.0);
    }
}

int adaptation_state_valid(const ControllerParams *p, const ControllerState *state) {
    int k; /* finiteness: the state's field list */
    for (k = 0; k < K; k++) {
        if (!(state->adapt_dr[k] >= p->adapt_min_ratio - 1.0 && state->adapt_dr[k] <= p->adapt_max_ratio - 1.0)) return 0;
    }
    return 1;
}
