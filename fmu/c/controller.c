/* The decoupled controller at T; see controller.h and fmu/CONTROLLER.md. */
#include "controller.h"

#include "adaptation.h"
#include "deck_attitude.h"
#include "feedforward.h"
#include "frequency.h"
#include "hold_pose.h"
#include "linear_solve.h"

#include <math.h>
#include <string.h>

#include "portable_math.h"

#define N CONTROLLER_LEGS

/* J_T is square: the six legs' forces against the top's six-axis wrench (a negative array size if they differ). */
typedef char legs_match_linear_solve[N == LINEAR_SOLVE_N ? 1 : -1];

int controller_all_finite(const double *x, int n) {
    int i;
    for (i = 0; i < n; i++) {
        if (!isfinite(x[i])) return 0;
    }
    return 1;
}
#define all_finite controller_all_finite

static int inputs_finite(const ControllerInputs *in) {
    return all_finite(in->top_p, 3) && all_finite(in->top_q, 4) && all_finite(in->top_v, 3) && all_finite(in->top_omega, 3) &&
           all_finite(in->base_p, 3) && all_finite(in->base_q, 4) && all_finite(in->base_v, 3) && all_finite(in->base_omega, 3) &&
           all_finite(in->base_a, 3) && all_finite(in->base_omega_dot, 3) && all_finite(in->ref_p, 3);
}

/* Unit quaternion from q, or 0 when | |q| - 1 | > CONTROLLER_QUAT_TOL. */
static int normalised_quaternion(const double q[4], double unit[4], double *norm) {
    int i;
    *norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(fabs(*norm - 1.0) <= CONTROLLER_QUAT_TOL)) return 0;
    for (i = 0; i < 4; i++) unit[i] = q[i] / *norm;
    return 1;
}

/* Eq. (6): R = I + 2 eta S(eps) + 2 S(eps)^2 for a unit scalar-first quaternion. */
static void quat_to_rot(const double q[4], double R[3][3]) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0][0] = 1.0 - 2.0 * (y * y + z * z);
    R[0][1] = 2.0 * (x * y - w * z);
    R[0][2] = 2.0 * (x * z + w * y);
    R[1][0] = 2.0 * (x * y + w * z);
    R[1][1] = 1.0 - 2.0 * (x * x + z * z);
    R[1][2] = 2.0 * (y * z - w * x);
    R[2][0] = 2.0 * (x * z - w * y);
    R[2][1] = 2.0 * (y * z + w * x);
    R[2][2] = 1.0 - 2.0 * (x * x + y * y);
}

static void mat_vec(double R[3][3], const double v[3], double out[3]) {
    int i;
    for (i = 0; i < 3; i++) out[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
}

static void cross(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* The leg geometry at the sample pose: L_i = R_T T_i + p - R_B B_i - p_B (eq. 5), its length l_i and unit
 * vector n_i, and the anchors a_T,i = R_T T_i, a_B,i = R_B B_i about the top and base centres (world). */
typedef struct {
    double n[N][3];
    double length[N];
    double a_T[N][3];
    double a_B[N][3];
} LegGeometry;

/* Rows [n_i^T, ((R_T T_i) x n_i)^T] (eq. 9-10, world angular columns) and the legs' geometry.
 * Returns 0 if a leg has zero length. */
static int top_jacobian(const ControllerParams *p, double R_T[3][3], double R_B[3][3], const double top_p[3],
                        const double base_p[3], double J[N][N], LegGeometry *legs) {
    int i, k;
    for (i = 0; i < N; i++) {
        double L[3], m[3], len;
        double *n = legs->n[i], *a_T = legs->a_T[i], *a_B = legs->a_B[i];
        mat_vec(R_T, p->anchor_top[i], a_T);
        mat_vec(R_B, p->anchor_base[i], a_B);
        for (k = 0; k < 3; k++) L[k] = a_T[k] + top_p[k] - a_B[k] - base_p[k];
        len = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
        legs->length[i] = len;
        if (!(len > 0.0)) return 0;
        for (k = 0; k < 3; k++) n[k] = L[k] / len;
        cross(a_T, n, m);
        for (k = 0; k < 3; k++) {
            J[i][k] = n[k];
            J[i][3 + k] = m[k];
        }
    }
    return 1;
}

/* Rotation vector of the unit quaternion dq (the one with a non-negative scalar part). */
void controller_quat_log(const double dq[4], double phi[3]) {
    const double sign = dq[0] >= 0.0 ? 1.0 : -1.0;
    const double w = sign * dq[0];
    const double v[3] = {sign * dq[1], sign * dq[2], sign * dq[3]};
    const double nv = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const double factor = nv < 1e-12 ? 2.0 / w : 2.0 * portable_atan2(nv, w) / nv;
    int k;
    for (k = 0; k < 3; k++) phi[k] = factor * v[k];
}

/* Step 7b: the deck's twist (world) from source 0 (none) or 1 (differenced poses); source 2's, the measured one, is step 7a's
 * velocity and R_B base.omega, computed once a sample in controller_sample. */
static void base_twist(const ControllerParams *p, const ControllerState *state, const ControllerInputs *in, const double q_B[4],
                       double v_B[3], double w_B[3]) {
    int k;
    for (k = 0; k < 3; k++) v_B[k] = w_B[k] = 0.0;
    if (p->base_twist_source == 1 && state->prev_base_valid) {
        const double *a = q_B, *b = state->prev_base_q; /* dq = q_B,k q_B,k-1^*, R(dq) = R_B,k R_B,k-1^T */
        double dq[4], phi[3];
        dq[0] = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
        dq[1] = -a[0] * b[1] + a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
        dq[2] = -a[0] * b[2] + a[1] * b[3] + a[2] * b[0] - a[3] * b[1];
        dq[3] = -a[0] * b[3] - a[1] * b[2] + a[2] * b[1] + a[3] * b[0];
        controller_quat_log(dq, phi);
        for (k = 0; k < 3; k++) {
            v_B[k] = (in->base_p[k] - state->prev_base_p[k]) / p->T;
            w_B[k] = phi[k] / p->T;
        }
    }
}

void controller_quat_to_rot(const double q[4], double R[3][3]) { quat_to_rot(q, R); }

/* Step 7a: base.v blended with the prediction from base.a (a complementary filter: no lag on the deck's motion); base.v
 * itself where the blend is off or has no prediction yet. */
static void deck_velocity(const ControllerParams *p, const ControllerState *state, const ControllerInputs *in, double v[3]) {
    int j;
    const int blend = p->base_twist_source == 2 && p->deck_velocity_blend > 0.0 && state->deck_v_valid;
    for (j = 0; j < 3; j++) v[j] = blend ? state->deck_v[j] + p->deck_velocity_blend * p->T * (in->base_v[j] - state->deck_v[j]) : in->base_v[j];
}

/* Step 0: the workspace governor's reference pose (fmu/c/workspace.c), from the deck (R_B, its velocity v_B and rate w_B
 * [world], as step 7 uses them) and the set reference; the deck's velocity is step 7a's, so that the look-ahead does not
 * extrapolate the velocity's measurement noise. */
static void governed_reference(const ControllerParams *p, const ControllerState *state, const ControllerInputs *in, const double q_B[4],
                               double R_B[3][3], const double v_B[3], const double w_B[3], ControllerSample *sample) {
    WorkspaceDeck deck;
    memcpy(deck.p, in->base_p, sizeof deck.p);
    memcpy(deck.v, v_B, sizeof deck.v);
    memcpy(deck.r, in->ref_p, sizeof deck.r);
    memcpy(deck.q, q_B, sizeof deck.q);
    memcpy(deck.R, R_B, sizeof deck.R);
    memcpy(deck.w, w_B, sizeof deck.w);
    memcpy(deck.a, in->base_a, sizeof deck.a);
    mat_vec(deck.R, in->base_omega_dot, deck.alpha);
    workspace_govern(&p->ws, p->anchor_top, p->anchor_base, p->T, &deck, &state->ws, &sample->ws);
}

/* J_T's rotation columns over the anchors' lever are dimensionless, so the condition number is the same for a platform of
 * any size. */
double controller_anchor_lever(const double anchor_top[N][3], const double anchor_base[N][3]) {
    double s = 0.0;
    int i;
    for (i = 0; i < N; i++) s += sqrt(dot(anchor_top[i], anchor_top[i])) + sqrt(dot(anchor_base[i], anchor_base[i]));
    return s / (2.0 * N);
}

ControllerResult controller_sample(const ControllerParams *p, const ControllerState *state, const ControllerInputs *in,
                                   ControllerOutputs *out, ControllerSample *sample) {
    double q_T[4], q_B[4], q_e[4], R_T[3][3], R_B[3][3], J[N][N], A[N][N], Ainv[N][N], x_a[CONTROLLER_AUGMENTED], w[N];
    double v_B[3], w_B[3], W_legs[N], p_s[3], q_s[4], p_Bs[3], q_Bs[4], R_Bs[3][3];
    LegGeometry legs;
    DeckMotion deck;
    int piv[N], i, j, c, legs_wrench = 0;
    double sign_eta, cond, fmax_abs, lever, rot_K[3][CONTROLLER_ROT_STATES];
    const double *ref_p;

    if (!inputs_finite(in)) return CONTROLLER_NONFINITE_INPUT;
    /* step 1: quaternions renormalised within tolerance */
    if (!normalised_quaternion(in->top_q, q_T, &sample->norm_top_q)) return CONTROLLER_BAD_TOP_QUATERNION;
    if (!normalised_quaternion(in->base_q, q_B, &sample->norm_base_q)) return CONTROLLER_BAD_BASE_QUATERNION;
    deck_attitude_blend(p, state, q_B); /* step 7a on the deck's attitude: every later step takes the blend */

    /* step 0: the reference actually used, from the deck's rotation, step 7a's velocity and the deck's rate (world) */
    quat_to_rot(q_B, R_B);
    deck_velocity(p, state, in, v_B);
    mat_vec(R_B, in->base_omega, w_B);
    governed_reference(p, state, in, q_B, R_B, v_B, w_B, sample);
    ref_p = sample->ws.ref_p;
    workspace_relative_attitude(&sample->ws, q_T, q_e);

    /* steps 2-4: u_F = K x_a (+ gravity feedforward), x_a in eq. (16) order */
    for (j = 0; j < 3; j++) {
        sample->e[j] = ref_p[j] - in->top_p[j];
        x_a[j] = in->top_p[j] - ref_p[j];
        x_a[3 + j] = in->top_v[j] - sample->ws.ref_v[j]; /* the reference's velocity: 0 unless governed */
    }
    for (j = 0; j < CONTROLLER_STATES; j++) x_a[6 + j] = state->x[j];
    for (i = 0; i < 3; i++) {
        double s = 0.0;
        for (j = 0; j < CONTROLLER_AUGMENTED; j++) s += p->K[i][j] * x_a[j];
        out->u_F[i] = s;
    }
    if (p->gravity_feedforward) out->u_F[2] += p->m_design * p->g;

    /* step 5: eq. (22) per axis plus the resonators, body torque, sgn(0) = +1 */
    sign_eta = q_e[0] >= 0.0 ? 1.0 : -1.0;
    if (p->internal_model) frequency_rotation_gains(p, state, rot_K); /* rot_K itself unless scheduled over the frequency (step 12) */
    for (j = 0; j < 3; j++) {
        double u = -p->k1[j] * sign_eta * q_e[1 + j] - p->k2[j] * (in->top_omega[j] - sample->ws.ref_w[j]);
        sample->e_rot[j] = -sign_eta * q_e[1 + j];
        if (p->internal_model) {
            for (c = 0; c < CONTROLLER_ROT_STATES; c++) u += rot_K[j][c] * state->x_rot[j][c];
        }
        out->u_tau[j] = u;
    }
    for (j = 0; j < 3; j++) sample->base_p[j] = in->base_p[j];
    for (j = 0; j < 4; j++) sample->base_q[j] = q_B[j];

    /* step 6, at the hold poses (hold_pose.h): J_T and the 1-norm condition number of J_T D, D = diag(1, 1, 1, 1/lever,
     * 1/lever, 1/lever), through an LU of A = J_T^T: (D A)^-1 = A^-1 D^-1 */
    hold_pose(p, in->top_p, q_T, in->top_v, in->top_omega, p_s, q_s);
    hold_pose(p, in->base_p, q_B, v_B, in->base_omega, p_Bs, q_Bs);
    quat_to_rot(q_s, R_T);
    quat_to_rot(q_Bs, R_Bs);
    if (!top_jacobian(p, R_T, R_Bs, p_s, p_Bs, J, &legs)) {
        sample->cond = INFINITY;
        return CONTROLLER_SINGULAR_JACOBIAN;
    }
    for (i = 0; i < N; i++) {
        for (j = 0; j < N; j++) A[i][j] = J[j][i];
    }
    lever = controller_anchor_lever(p->anchor_top, p->anchor_base);
    cond = linear_solve_condition_of_transpose(A, piv, Ainv, lever);
    sample->cond = cond;
    if (!isfinite(cond)) return CONTROLLER_SINGULAR_JACOBIAN;
    if (cond > p->cond_max) return CONTROLLER_ILL_CONDITIONED_JACOBIAN;

    /* step 7: f = J_T^{-T} [u_F; R_T u_tau] */
    for (j = 0; j < 3; j++) w[j] = out->u_F[j];
    mat_vec(R_T, out->u_tau, w + 3);
    for (j = 0; j < N; j++) sample->adapt_fb[j] = j < 3 ? w[j] : w[j] / lever; /* step 14: the feedback's wrench, in forces */
    linear_solve_lu(A, piv, w);

    /* step 7b: f_i += c_ff ldot_B,i, ldot_B,i = -n_i . v_B - ((R_B B_i) x n_i) . w_B */
    for (i = 0; i < N; i++) sample->ldot_B[i] = 0.0;
    if (p->base_twist_source == 2) { /* the measured twist, the velocity step 7a's (step 0's) */
        memcpy(deck.v, v_B, sizeof deck.v);
        memcpy(deck.w, w_B, sizeof deck.w);
    } else
        base_twist(p, state, in, q_B, deck.v, deck.w);
    for (j = 0; j < 3; j++) {
        sample->deck_v[j] = deck.v[j];
        sample->base_a[j] = in->base_a[j];
    }
    if (p->base_twist_source == 2) deck_attitude_predict(p, q_B, in->base_omega, in->base_omega_dot, sample->deck_q_next);
    if (p->base_twist_source != 0 && (p->ff_damping > 0.0 || p->freq_track)) { /* the rates also drive step 12 */
        for (i = 0; i < N; i++) {
            double m[3];
            cross(legs.a_B[i], legs.n[i], m);
            sample->ldot_B[i] = -dot(legs.n[i], deck.v) - dot(m, deck.w);
            if (p->ff_damping > 0.0) w[i] += p->ff_damping * sample->ldot_B[i];
        }
    }

    /* steps 7c, 7d: f -= J_T^{-T} W_legs, the leg forces that carry the legs' own weight (and inertia) at the top */
    for (j = 0; j < 3; j++) deck.a[j] = in->base_a[j];
    mat_vec(R_B, in->base_omega_dot, deck.alpha);
    if (p->ff_cylinder_mass > 0.0 || p->ff_piston_mass > 0.0) {
        double W[N];
        for (j = 0; j < N; j++) W[j] = 0.0;
        feedforward_add_gravity_wrench(p, p->ff_cylinder_mass, p->ff_piston_mass, (const double(*)[3])legs.n, legs.length,
                                       (const double(*)[3])legs.a_T, W);
        if (p->ff_leg_inertia)
            feedforward_add_inertia_wrench(p, p->ff_cylinder_mass, p->ff_piston_mass, p->ff_cylinder_inertia + p->ff_piston_inertia, (const double(*)[3])legs.n,
                                           legs.length, (const double(*)[3])legs.a_T, (const double(*)[3])legs.a_B, &deck, W);
        memcpy(W_legs, W, sizeof W_legs); /* step 14's regressor is this wrench */
        legs_wrench = 1;
        linear_solve_lu(A, piv, W);
        for (i = 0; i < N; i++) w[i] -= W[i];
    }
    /* step 14: each estimate's share of steps 7b-7d as a wrench, and the adapted estimates' correction of them */
    if (p->adapt) {
        double W[N];
        adaptation_regressor(p, legs_wrench ? W_legs : NULL, (const double(*)[N])J, sample->ldot_B, lever, sample->adapt_phi);
        if (adaptation_correction(state, (const double(*)[N])sample->adapt_phi, lever, W)) {
            linear_solve_lu(A, piv, W);
            for (i = 0; i < N; i++) w[i] += W[i];
        }
    } else
        memset(sample->adapt_phi, 0, sizeof sample->adapt_phi);

    /* step 8: direction-preserving saturation (of f with 7b and 7c) */
    fmax_abs = 0.0;
    sample->worst_leg = 0;
    for (i = 0; i < N; i++) {
        if (fabs(w[i]) > fmax_abs) {
            fmax_abs = fabs(w[i]);
            sample->worst_leg = i;
        }
    }
    sample->scale = fmax_abs / p->f_max;
    sample->saturated = sample->scale > 1.0;
    if (sample->saturated) {
        for (i = 0; i < N; i++) w[i] /= sample->scale;
        for (j = 0; j < 3; j++) {
            out->u_F[j] /= sample->scale;
            out->u_tau[j] /= sample->scale;
        }
    }
    for (i = 0; i < N; i++) out->f[i] = w[i];
    for (j = 0; j < 3; j++) out->ref_used_p[j] = ref_p[j];
    for (j = 0; j < 4; j++) out->ref_used_q[j] = sample->ws.ref_q[j];
    for (j = 0; j < 2; j++) out->ride[j] = sample->ws.next.s[j];
    out->workspace[0] = workspace_used(&p->ws, legs.length);
    if (!all_finite(out->f, N) || !all_finite(out->u_F, 3) || !all_finite(out->u_tau, 3)) return CONTROLLER_NONFINITE_OUTPUT;
    return CONTROLLER_OK;
}

/* The exact update of one resonator pair x'' = -w^2 x + e with e held over T (eq. 14-15); c, s: cos and sin of wr T
 * (resonator_trig: the three axes of a harmonic share them, so they are computed once a sample per harmonic). */
typedef struct {
    double wr, c, s;
} ResonatorTrig;

static ResonatorTrig resonator_trig(double wr, double T) {
    ResonatorTrig r;
    r.wr = wr;
    r.c = portable_cos(wr * T);
    r.s = portable_sin(wr * T);
    return r;
}

static void resonator_step(double x[2], const ResonatorTrig *r, double e) {
    const double wr = r->wr, c = r->c, s = r->s;
    const double x1 = c * x[0] + (s / wr) * x[1] + ((1.0 - c) / (wr * wr)) * e;
    const double x2 = -wr * s * x[0] + c * x[1] + (s / wr) * e;
    x[0] = x1;
    x[1] = x2;
}

void controller_advance(const ControllerParams *p, ControllerState *state, const ControllerSample *sample) {
    const double gain = sample->saturated ? 0.0 : 1.0; /* anti-windup: drop the input terms */
    const double sigma = frequency_current(p, state); /* p->sigma_r unless the resonators follow the deck (step 12) */
    int axis, h;
    for (h = 1; h <= 2; h++) {
        const ResonatorTrig r = resonator_trig(h * sigma, p->T);
        for (axis = 0; axis < 3; axis++) resonator_step(state->x + 4 * axis + 2 * (h - 1), &r, gain * sample->e[axis]);
    }
    for (axis = 0; axis < 3; axis++) state->x[12 + axis] += gain * p->T * sample->e[axis];
    if (p->internal_model) {
        ResonatorTrig r[CONTROLLER_RESONATORS];
        for (h = 0; h < CONTROLLER_RESONATORS; h++) r[h] = resonator_trig(p->rot_ratio[h] * sigma, p->T);
        for (axis = 0; axis < 3; axis++) {
            for (h = 0; h < CONTROLLER_RESONATORS; h++) resonator_step(state->x_rot[axis] + 2 * h, &r[h], gain * sample->e_rot[axis]);
        }
    }
    if (p->base_twist_source == 2 && p->deck_velocity_blend > 0.0) { /* step 7a's prediction for the next sample */
        for (axis = 0; axis < 3; axis++) state->deck_v[axis] = sample->deck_v[axis] + p->T * sample->base_a[axis];
        for (h = 0; h < 4; h++) state->deck_q[h] = sample->deck_q_next[h];
        state->deck_v_valid = 1;
    }
    frequency_advance(p, state, sample->ldot_B);
    adaptation_advance(p, state, sample);
    if (p->base_twist_source == 1) {
        for (axis = 0; axis < 3; axis++) state->prev_base_p[axis] = sample->base_p[axis];
        for (h = 0; h < 4; h++) state->prev_base_q[h] = sample->base_q[h];
        state->prev_base_valid = 1;
    }
    state->ws = sample->ws.next; /* step 13 */
}

int controller_tracked_resonators_below_nyquist(const ControllerParams *p, int *bad) {
    const double pi = 3.14159265358979323846;
    int h;
    for (h = 0; h < CONTROLLER_RESONATORS; h++) {
        if (!(p->rot_ratio[h] * p->freq_max_ratio * p->sigma_r < pi / p->T)) {
            *bad = h;
            return 0;
        }
    }
    return 1;
}

int controller_resonators_below_nyquist(const ControllerParams *p, int *bad) {
    const double pi = 3.14159265358979323846;
    int h;
    for (h = 0; h < CONTROLLER_RESONATORS; h++) {
        if (!(p->rot_ratio[h] * p->sigma_r < pi / p->T)) {
            *bad = h;
            return 0;
        }
    }
    return 1;
}
