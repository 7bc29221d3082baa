/* Workspace management, the reference governor; see workspace.h, fmu/CONTROLLER.md (step 0) and its twin fmu/workspace.py. */
#include "workspace.h"

#include <math.h>

#include "controller.h"

#define N WORKSPACE_LEGS

/* The governor's trigonometry, in one place (a portable implementation can replace libm here). */
static double ws_sin(double x) { return sin(x); }
static double ws_cos(double x) { return cos(x); }
static double ws_atan2(double y, double x) { return atan2(y, x); }

static void cross3(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* R v for a row-major 3 x 3 R (flat, so that const and non-const matrices pass alike in C99). */
static void rotate(const double *R, const double v[3], double out[3]) {
    int i;
    for (i = 0; i < 3; i++) out[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

/* log of the unit quaternion q (its non-negative scalar form) as a rotation vector. */
static void rotation_vector(const double q[4], double phi[3]) {
    const double sign = q[0] >= 0.0 ? 1.0 : -1.0;
    const double w = sign * q[0];
    const double v[3] = {sign * q[1], sign * q[2], sign * q[3]};
    const double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    const double factor = n < 1e-12 ? 2.0 / w : 2.0 * ws_atan2(n, w) / n;
    int k;
    for (k = 0; k < 3; k++) phi[k] = factor * v[k];
}

/* exp(s phi / 2): the attitude a fraction s of the way from level to the rotation vector phi. */
static void fraction_of_rotation(const double phi[3], double s, double q[4]) {
    const double theta = s * sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    int k;
    if (theta < 1e-12) {
        q[0] = 1.0;
        for (k = 0; k < 3; k++) q[1 + k] = 0.5 * s * phi[k];
        return;
    }
    q[0] = ws_cos(0.5 * theta);
    for (k = 0; k < 3; k++) q[1 + k] = ws_sin(0.5 * theta) / theta * s * phi[k];
}

typedef struct {
    const WorkspaceParams *ws;
    const double (*anchor_top)[3];
    const double (*anchor_base)[3];
    const WorkspaceDeck *deck;
    double phi[3];     /* log q_B */
    double ride_p[3];  /* p_B + R_B r */
    double a_B[N][3];  /* R_B B_i */
} Governor;

/* Lengths, unit vectors and top anchors a_T = R T_i of the legs with the top at (p, R) (eq. 5; R row-major, flat). */
static void legs_at(const Governor *g, const double p[3], const double *R, double length[N], double n[N][3], double a_T[N][3]) {
    int i, k;
    for (i = 0; i < N; i++) {
        double L[3];
        rotate(R, g->anchor_top[i], a_T[i]);
        for (k = 0; k < 3; k++) L[k] = a_T[i][k] + p[k] - g->a_B[i][k] - g->deck->p[k];
        length[i] = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
        for (k = 0; k < 3; k++) n[i][k] = L[k] / length[i];
    }
}

/* x = (N^T N)^-1 N^T b for the six rows n_i (Cramer's rule on the 3 x 3 normal equations; 0 if they are singular). */
static int least_squares(const double n[N][3], const double b[N], double x[3]) {
    double A[3][3] = {{0.0}}, y[3] = {0.0}, det;
    int i, j, k;
    for (i = 0; i < N; i++) {
        for (j = 0; j < 3; j++) {
            y[j] += n[i][j] * b[i];
            for (k = 0; k < 3; k++) A[j][k] += n[i][j] * n[i][k];
        }
    }
    det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
          A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(fabs(det) > 0.0) || !isfinite(det)) return 0;
    for (k = 0; k < 3; k++) {
        double M[3][3];
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) M[i][j] = j == k ? y[i] : A[i][j];
        }
        x[k] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) /
               det;
    }
    return 1;
}

/* The position nearest mid-range (least squares) with the top at attitude R turning at w_top, and the velocity that cancels
 * the legs' rates in the same sense (fmu/workspace.py, best_position). 0 if the normal equations are singular. */
static int best_position(const Governor *g, const double *R, const double w_top[3], double p[3], double v[3]) {
    const WorkspaceParams *ws = g->ws;
    double length[N], n[N][3], a_T[N][3], b[N], dp[3];
    int i, k, step;
    for (k = 0; k < 3; k++) p[k] = g->ride_p[k];
    for (step = 0; step < WORKSPACE_GAUSS_NEWTON_STEPS; step++) {
        legs_at(g, p, R, length, n, a_T);
        for (i = 0; i < N; i++) b[i] = length[i] - 0.5 * (ws->length_min[i] + ws->length_max[i]);
        if (!least_squares((const double(*)[3])n, b, dp)) return 0;
        for (k = 0; k < 3; k++) p[k] -= dp[k];
    }
    legs_at(g, p, R, length, n, a_T);
    for (i = 0; i < N; i++) {
        double wa_B[3], wa_T[3];
        cross3(g->deck->w, g->a_B[i], wa_B);
        cross3(w_top, a_T[i], wa_T);
        b[i] = 0.0;
        for (k = 0; k < 3; k++) b[i] += n[i][k] * (g->deck->v[k] + wa_B[k] - wa_T[k]);
    }
    return least_squares((const double(*)[3])n, b, v);
}

/* The reference pose at the fractions s and the twist it moves with while s is held: q = exp(s_r log q_B),
 * p = r + s_t (p*(q) - r); exactly the set reference at 0. 0 if p* cannot be computed. */
static int candidate(const Governor *g, const double s[2], double p[3], double q[4], double v_top[3], double w_top[3]) {
    double R[3][3], p_best[3], v_best[3];
    int k;
    if (s[1] == 0.0) {
        q[0] = 1.0;
        q[1] = q[2] = q[3] = 0.0;
    } else {
        fraction_of_rotation(g->phi, s[1], q);
    }
    for (k = 0; k < 3; k++) w_top[k] = s[1] * g->deck->w[k];
    if (s[0] == 0.0) {
        for (k = 0; k < 3; k++) {
            p[k] = g->deck->r[k];
            v_top[k] = 0.0;
        }
        return 1;
    }
    controller_quat_to_rot(q, R);
    if (!best_position(g, &R[0][0], w_top, p_best, v_best)) return 0;
    for (k = 0; k < 3; k++) {
        p[k] = g->deck->r[k] + s[0] * (p_best[k] - g->deck->r[k]);
        v_top[k] = s[0] * v_best[k];
    }
    return 1;
}

/* Every leg in range now and look_ahead on, below the velocity limit, cond_1(J_T) below cond_limit (fmu/workspace.py). */
static int admissible(const Governor *g, const double s[2]) {
    const WorkspaceParams *ws = g->ws;
    const WorkspaceDeck *d = g->deck;
    double p[3], q[4], R[3][3], J[N][N], v_top[3], w_top[3], length[N], n[N][3], a_T[N][3];
    int i, k;
    if (!candidate(g, s, p, q, v_top, w_top)) return 0;
    controller_quat_to_rot(q, R);
    legs_at(g, p, &R[0][0], length, n, a_T);
    for (i = 0; i < N; i++) {
        double m[3], wa_T[3], wa_B[3], rate, ahead;
        const double lo = ws->length_min[i] + ws->margin, hi = ws->length_max[i] - ws->margin;
        cross3(w_top, a_T[i], wa_T);
        cross3(d->w, g->a_B[i], wa_B);
        rate = n[i][0] * (v_top[0] - d->v[0]) + n[i][1] * (v_top[1] - d->v[1]) + n[i][2] * (v_top[2] - d->v[2]);
        rate += n[i][0] * (wa_T[0] - wa_B[0]) + n[i][1] * (wa_T[1] - wa_B[1]) + n[i][2] * (wa_T[2] - wa_B[2]);
        ahead = length[i] + ws->look_ahead * rate;
        if (!(length[i] >= lo && length[i] <= hi && ahead >= lo && ahead <= hi)) return 0;
        if (ws->velocity_limit > 0.0 && fabs(rate) > ws->velocity_limit) return 0;
        cross3(a_T[i], n[i], m);
        for (k = 0; k < 3; k++) {
            J[i][k] = n[i][k];
            J[i][3 + k] = m[k];
        }
    }
    {
        const double cond = controller_condition_1(J);
        return isfinite(cond) && cond <= ws->cond_limit;
    }
}

/* The pair (first-priority fraction, other fraction) in (translation, rotation) order. */
static void pair(int priority, double first, double second, double s[2]) {
    s[priority == 1 ? 1 : 0] = first;
    s[priority == 1 ? 0 : 1] = second;
}

/* Admissible at x: the first-priority fraction x with the other at 0 (which_first), or the other x with the first at 1. */
static int admissible_at(const Governor *g, int which_first, double x) {
    double s[2];
    if (which_first)
        pair(g->ws->priority, x, 0.0, s);
    else
        pair(g->ws->priority, 1.0, x, s);
    return admissible(g, s);
}

/* The smallest admissible fraction in (0, 1], given that 0 is not: the first of WORKSPACE_SCAN_STEPS equal steps that is,
 * refined by bisection against the step before it; 1 if none is (fmu/workspace.py, _first_admissible). */
static double first_admissible(const Governor *g, int which_first) {
    double lo = 0.0, hi = 1.0;
    int k;
    for (k = 1; k <= WORKSPACE_SCAN_STEPS; k++) {
        hi = (double)k / WORKSPACE_SCAN_STEPS;
        if (admissible_at(g, which_first, hi)) break;
        lo = hi;
    }
    if (k > WORKSPACE_SCAN_STEPS) return 1.0;
    for (k = 0; k < WORKSPACE_BISECTION_STEPS; k++) {
        const double mid = 0.5 * (lo + hi);
        if (admissible_at(g, which_first, mid))
            hi = mid;
        else
            lo = mid;
    }
    return hi;
}

static void search_target(const Governor *g, double target[2]) {
    const double zero[2] = {0.0, 0.0};
    double s[2];
    target[0] = target[1] = 0.0;
    if (admissible(g, zero)) return;
    pair(g->ws->priority, 1.0, 0.0, s);
    if (admissible(g, s))
        pair(g->ws->priority, first_admissible(g, 1), 0.0, target);
    else
        pair(g->ws->priority, 1.0, first_admissible(g, 0), target);
}

/* One sample of the second-order limiter (fmu/workspace.py, limit_step): the rate that can still stop at the target in whole
 * samples under the acceleration limit, at most the rate limit and the whole distance in one step. */
static void limit_step(const WorkspaceParams *ws, double T, double s, double rate, double target, double *s_out, double *rate_out) {
    const double d = target - s, a_T = ws->acceleration * T, dist = fabs(d);
    double stopping, wanted, change, next;
    if (dist <= a_T * T && fabs(rate) <= a_T) {
        *s_out = target;
        *rate_out = 0.0;
        return;
    }
    stopping = a_T * (sqrt(0.25 + 2.0 * dist / (a_T * T)) - 0.5);
    wanted = ws->rate < stopping ? ws->rate : stopping;
    if (dist / T < wanted) wanted = dist / T;
    wanted = copysign(wanted, d);
    change = wanted - rate;
    if (change > a_T) change = a_T;
    if (change < -a_T) change = -a_T;
    next = s + (rate + change) * T;
    if (next < 0.0) next = 0.0;
    if (next > 1.0) next = 1.0;
    *s_out = next;
    *rate_out = (next - s) / T;
}

void workspace_govern(const WorkspaceParams *ws, const double anchor_top[N][3], const double anchor_base[N][3], double T,
                      const WorkspaceDeck *deck, const WorkspaceState *state, WorkspaceResult *out) {
    Governor g;
    double Rr[3], v_unused[3], w_unused[3];
    int i, k;
    if (!ws->enabled) {
        for (k = 0; k < 2; k++) out->next.s[k] = out->next.rate[k] = out->target[k] = 0.0;
        for (k = 0; k < 3; k++) out->ref_p[k] = deck->r[k];
        out->ref_q[0] = 1.0;
        out->ref_q[1] = out->ref_q[2] = out->ref_q[3] = 0.0;
        return;
    }
    g.ws = ws;
    g.anchor_top = anchor_top;
    g.anchor_base = anchor_base;
    g.deck = deck;
    rotation_vector(deck->q, g.phi);
    rotate(&deck->R[0][0], deck->r, Rr);
    for (k = 0; k < 3; k++) g.ride_p[k] = deck->p[k] + Rr[k];
    for (i = 0; i < N; i++) rotate(&deck->R[0][0], anchor_base[i], g.a_B[i]);
    search_target(&g, out->target);
    for (k = 0; k < 2; k++) limit_step(ws, T, state->s[k], state->rate[k], out->target[k], &out->next.s[k], &out->next.rate[k]);
    if (!candidate(&g, out->next.s, out->ref_p, out->ref_q, v_unused, w_unused)) { /* p* undefined: keep the set position */
        for (k = 0; k < 3; k++) out->ref_p[k] = deck->r[k];
    }
}

double workspace_used(const WorkspaceParams *ws, const double length[N]) {
    double worst = 0.0;
    int i;
    for (i = 0; i < N; i++) {
        const double mid = 0.5 * (ws->length_min[i] + ws->length_max[i]), half = 0.5 * (ws->length_max[i] - ws->length_min[i]);
        const double used = fabs(length[i] - mid) / half;
        if (used > worst) worst = used;
    }
    return worst;
}

int workspace_range_usable(const WorkspaceParams *ws, int *bad) {
    int i;
    for (i = 0; i < N; i++) {
        if (!(ws->length_min[i] + ws->margin < ws->length_max[i] - ws->margin)) {
            *bad = i;
            return 0;
        }
    }
    return 1;
}
