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
    double ride_v[3];  /* v_B + w_B x (R_B r) */
    double a_B[N][3];  /* R_B B_i */
} Governor;

/* The reference pose at the fractions s; exactly the set reference at 0. */
static void governed_pose(const Governor *g, const double s[2], double p[3], double q[4]) {
    int k;
    for (k = 0; k < 3; k++) p[k] = s[0] == 0.0 ? g->deck->r[k] : g->deck->r[k] + s[0] * (g->ride_p[k] - g->deck->r[k]);
    if (s[1] == 0.0) {
        q[0] = 1.0;
        q[1] = q[2] = q[3] = 0.0;
    } else {
        fraction_of_rotation(g->phi, s[1], q);
    }
}

/* Every leg in range now and look_ahead on, below the velocity limit, cond_1(J_T) below cond_limit (fmu/workspace.py). */
static int admissible(const Governor *g, const double s[2]) {
    const WorkspaceParams *ws = g->ws;
    const WorkspaceDeck *d = g->deck;
    double p[3], q[4], R[3][3], J[N][N], v_top[3], w_top[3];
    int i, k;
    governed_pose(g, s, p, q);
    controller_quat_to_rot(q, R);
    for (k = 0; k < 3; k++) {
        v_top[k] = s[0] * g->ride_v[k];
        w_top[k] = s[1] * d->w[k];
    }
    for (i = 0; i < N; i++) {
        double a_T[3], L[3], n[3], m[3], wa_T[3], wa_B[3], length, rate = 0.0, ahead;
        const double lo = ws->length_min[i] + ws->margin, hi = ws->length_max[i] - ws->margin;
        rotate(&R[0][0], g->anchor_top[i], a_T);
        for (k = 0; k < 3; k++) L[k] = a_T[k] + p[k] - g->a_B[i][k] - d->p[k];
        length = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
        for (k = 0; k < 3; k++) n[k] = L[k] / length;
        cross3(w_top, a_T, wa_T);
        cross3(d->w, g->a_B[i], wa_B);
        rate = n[0] * (v_top[0] - d->v[0]) + n[1] * (v_top[1] - d->v[1]) + n[2] * (v_top[2] - d->v[2]);
        rate += n[0] * (wa_T[0] - wa_B[0]) + n[1] * (wa_T[1] - wa_B[1]) + n[2] * (wa_T[2] - wa_B[2]);
        ahead = length + ws->look_ahead * rate;
        if (!(length >= lo && length <= hi && ahead >= lo && ahead <= hi)) return 0;
        if (ws->velocity_limit > 0.0 && fabs(rate) > ws->velocity_limit) return 0;
        cross3(a_T, n, m);
        for (k = 0; k < 3; k++) {
            J[i][k] = n[k];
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

/* The smallest fraction in (0, 1] that is admissible, to 2^-steps, given that 0 is not: the first-priority fraction with
 * the other at 0 (which_first) or the other with the first at 1. */
static double bisect(const Governor *g, int which_first) {
    double lo = 0.0, hi = 1.0, s[2];
    int k;
    for (k = 0; k < WORKSPACE_BISECTION_STEPS; k++) {
        const double mid = 0.5 * (lo + hi);
        if (which_first)
            pair(g->ws->priority, mid, 0.0, s);
        else
            pair(g->ws->priority, 1.0, mid, s);
        if (admissible(g, s))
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
        pair(g->ws->priority, bisect(g, 1), 0.0, target);
    else
        pair(g->ws->priority, 1.0, bisect(g, 0), target);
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
    double Rr[3], wRr[3];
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
    cross3(deck->w, Rr, wRr);
    for (k = 0; k < 3; k++) {
        g.ride_p[k] = deck->p[k] + Rr[k];
        g.ride_v[k] = deck->v[k] + wRr[k];
    }
    for (i = 0; i < N; i++) rotate(&deck->R[0][0], anchor_base[i], g.a_B[i]);
    search_target(&g, out->target);
    for (k = 0; k < 2; k++) limit_step(ws, T, state->s[k], state->rate[k], out->target[k], &out->next.s[k], &out->next.rate[k]);
    governed_pose(&g, out->next.s, out->ref_p, out->ref_q);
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
