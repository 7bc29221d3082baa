/* Workspace management, the reference governor; see workspace.h, fmu/CONTROLLER.md (step 0) and its twin fmu/workspace.py. */
#include "workspace.h"

#include <math.h>

#include "controller.h"
#include "linear_solve.h"
#include "portable_math.h"
#include "quaternion.h"
#include "workspace_limiter.h"

#define N WORKSPACE_LEGS

static const double still[3] = {0.0, 0.0, 0.0}; /* no acceleration: the deck extrapolated at its twist alone */

/* The governor's trigonometry: the FMU's own (portable_math.c), the same bits on every platform. */
static double ws_sin(double x) { return portable_sin(x); }
static double ws_cos(double x) { return portable_cos(x); }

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

/* The deck (or its extrapolation) a pose is evaluated on: pose, twist, log q_B and the base anchors R_B B_i. */
typedef struct {
    double p[3], q[4], R[3][3], v[3], w[3], phi[3], a_B[N][3];
} DeckPose;

typedef struct {
    const WorkspaceParams *ws;
    const double (*anchor_top)[3];
    const double (*anchor_base)[3];
    const double *r; /* the set reference */
    double lever;    /* [m] the anchors' lever: J_T's rotation columns over it are dimensionless */
    const WorkspaceDeck *deck; /* the measured deck */
    DeckPose now, soon;        /* the deck now and RATE_STEP on */
    int steady;                /* the set reference's legs inside the range less the margin over the whole look-ahead */
} Governor;

/* The deck extrapolated tau on from its present twist and acceleration (a, alpha world; zero for the twist alone):
 * p_B + tau v_B + tau^2 a_B / 2, exp(tau w_B + tau^2 alpha_B / 2) q_B (fmu/workspace.py, deck_ahead). */
static void deck_pose(const Governor *g, const double p[3], const double q[4], const double v[3], const double w[3], const double a[3],
                      const double alpha[3], double tau, DeckPose *out) {
    double dq[4], theta[3];
    int i, k;
    for (k = 0; k < 3; k++) theta[k] = tau * w[k] + 0.5 * tau * tau * alpha[k];
    fraction_of_rotation(theta, 1.0, dq);
    quat_mul(dq, q, out->q);
    for (k = 0; k < 3; k++) {
        out->p[k] = p[k] + tau * v[k] + 0.5 * tau * tau * a[k];
        out->v[k] = v[k];
        out->w[k] = w[k];
    }
    controller_quat_to_rot(out->q, out->R);
    controller_quat_log(out->q, out->phi);
    for (i = 0; i < N; i++) rotate(&out->R[0][0], g->anchor_base[i], out->a_B[i]);
}

/* Lengths, unit vectors and top anchors a_T = R T_i of the legs with the top at (p, R) on the deck d (eq. 5; R flat). */
static void legs_at(const Governor *g, const DeckPose *d, const double p[3], const double *R, double length[N], double n[N][3],
                    double a_T[N][3]) {
    int i, k;
    for (i = 0; i < N; i++) {
        double L[3];
        rotate(R, g->anchor_top[i], a_T[i]);
        for (k = 0; k < 3; k++) L[k] = a_T[i][k] + p[k] - d->a_B[i][k] - d->p[k];
        length[i] = sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2]);
        for (k = 0; k < 3; k++) n[i][k] = L[k] / length[i];
    }
}

/* x = (N^T N)^-1 N^T b for the six rows n_i (Cramer's rule on the 3 x 3 normal equations; 0 if they are singular). */
static double det3(double M[3][3]) {
    return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
           M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
}

static int least_squares(double n[N][3], const double b[N], double x[3]) {
    double A[3][3] = {{0.0}}, y[3] = {0.0}, det;
    int i, j, k;
    for (i = 0; i < N; i++) {
        for (j = 0; j < 3; j++) {
            y[j] += n[i][j] * b[i];
            for (k = 0; k < 3; k++) A[j][k] += n[i][j] * n[i][k];
        }
    }
    det = det3(A);
    if (!(fabs(det) > 0.0) || !isfinite(det)) return 0;
    for (k = 0; k < 3; k++) {
        double M[3][3];
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) M[i][j] = j == k ? y[i] : A[i][j];
        }
        x[k] = det3(M) / det;
    }
    return 1;
}

/* The reference pose at the fractions s on the deck d: q = exp(s_r log q_B); at s_t = 0 the set position, else the
 * least-squares fit of the leg lengths l_set + s_t (mid - l_set) (fmu/workspace.py, governed_pose). 0 if undefined. */
static int governed_pose(const Governor *g, const DeckPose *d, const double s[2], double p[3], double q[4], double R[3][3]) {
    double length[N], n[N][3], a_T[N][3], target[N], b[N], dp[3];
    int i, k, step;
    if (s[1] == 0.0) {
        q[0] = 1.0;
        q[1] = q[2] = q[3] = 0.0;
    } else {
        fraction_of_rotation(d->phi, s[1], q);
    }
    controller_quat_to_rot(q, R);
    for (k = 0; k < 3; k++) p[k] = g->r[k];
    if (s[0] == 0.0) return 1;
    legs_at(g, d, g->r, &R[0][0], length, n, a_T);
    for (i = 0; i < N; i++) target[i] = length[i] + s[0] * (0.5 * (g->ws->length_min[i] + g->ws->length_max[i]) - length[i]);
    for (step = 0; step < WORKSPACE_GAUSS_NEWTON_STEPS; step++) {
        legs_at(g, d, p, &R[0][0], length, n, a_T);
        for (i = 0; i < N; i++) b[i] = length[i] - target[i];
        if (!least_squares(n, b, dp)) return 0;
        for (k = 0; k < 3; k++) p[k] -= dp[k];
    }
    return 1;
}

static int lengths_in_range(const WorkspaceParams *ws, const double length[N]) {
    int i;
    for (i = 0; i < N; i++) {
        if (!(length[i] >= ws->length_min[i] + ws->margin && length[i] <= ws->length_max[i] - ws->margin)) return 0;
    }
    return 1;
}

/* Every leg in range less the margin now and on the deck look_ahead on, cond_1 of the dimensionless J_T below cond_limit, the
 * legs' rates below the velocity limit (fmu/workspace.py, admissible). */
static int admissible(const Governor *g, const double s[2]) {
    const WorkspaceParams *ws = g->ws;
    double p[3], q[4], R[3][3], J[N][N], length[N], n[N][3], a_T[N][3], later[N];
    int i, k;
    if (!governed_pose(g, &g->now, s, p, q, R)) return 0;
    legs_at(g, &g->now, p, &R[0][0], length, n, a_T);
    if (!lengths_in_range(ws, length)) return 0;
    for (i = 0; i < N; i++) {
        double m[3];
        cross3(a_T[i], n[i], m);
        for (k = 0; k < 3; k++) {
            J[i][k] = n[i][k];
            J[i][3 + k] = m[k] / g->lever; /* the FMU's own dimensionless J_T (step 6) */
        }
    }
    {
        const double cond = linear_solve_condition_1(J);
        if (!(isfinite(cond) && cond <= ws->cond_limit)) return 0;
    }
    if (ws->look_ahead > 0.0 && !(g->steady && s[0] == 0.0 && s[1] == 0.0)) {
        const double keep = 1.0 - (s[0] > s[1] ? s[0] : s[1]);
        double a[3], alpha[3];
        DeckPose ahead;
        int j;
        for (k = 0; k < 3; k++) {
            a[k] = keep * g->deck->a[k];
            alpha[k] = keep * g->deck->alpha[k];
        }
        for (j = 0; j < WORKSPACE_HORIZON_POINTS; j++) {
            deck_pose(g, g->deck->p, g->deck->q, g->deck->v, g->deck->w, a, alpha, ws->look_ahead * (j + 1) / WORKSPACE_HORIZON_POINTS, &ahead);
            if (!governed_pose(g, &ahead, s, p, q, R)) return 0;
            legs_at(g, &ahead, p, &R[0][0], later, n, a_T);
            if (!lengths_in_range(ws, later)) return 0;
        }
    }
    if (ws->velocity_limit > 0.0) {
        if (!governed_pose(g, &g->soon, s, p, q, R)) return 0;
        legs_at(g, &g->soon, p, &R[0][0], later, n, a_T);
        for (i = 0; i < N; i++) {
            if (!(fabs((later[i] - length[i]) / WORKSPACE_RATE_STEP) <= ws->velocity_limit)) return 0;
        }
    }
    return 1;
}

static double norm3(const double v[3]) { return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/* Whether the legs at the set reference stay inside the range less the margin (and a micrometre for round-off) on every
 * deck of the look-ahead, by a bound that needs no prediction (fmu/workspace.py, steady): within t <= tau the predicted deck
 * moves its anchor B_i by at most |t v + t^2 a / 2| + |t w + t^2 alpha / 2| |B_i| <= tau |v| + tau^2 |a| / 2 + (tau |w| +
 * tau^2 |alpha| / 2) |B_i| (a chord is no longer than its arc), and a leg's length changes by at most as much as its anchor
 * moves; the set reference's pose does not depend on the deck. Then admissible() needs no prediction at s = 0. */
static int set_reference_steady(const Governor *g) {
    const WorkspaceParams *ws = g->ws;
    const double tau = ws->look_ahead, slack = 1e-6, zero[2] = {0.0, 0.0};
    const double move = tau * norm3(g->deck->v) + 0.5 * tau * tau * norm3(g->deck->a);
    const double turn = tau * norm3(g->deck->w) + 0.5 * tau * tau * norm3(g->deck->alpha);
    double p[3], q[4], R[3][3], length[N], n[N][3], a_T[N][3];
    int i;
    if (!governed_pose(g, &g->now, zero, p, q, R)) return 0;
    legs_at(g, &g->now, p, &R[0][0], length, n, a_T);
    for (i = 0; i < N; i++) {
        const double reach = move + turn * norm3(g->anchor_base[i]) + slack;
        if (!(length[i] - reach >= ws->length_min[i] + ws->margin && length[i] + reach <= ws->length_max[i] - ws->margin)) return 0;
    }
    return 1;
}

/* The pair (first-priority fraction, other fraction) in (translation, rotation) order. */
static void pair(int priority, double first, double second, double s[2]) {
    s[priority == 1 ? 1 : 0] = first;
    s[priority == 1 ? 0 : 1] = second;
}

/* Admissible at x: the first-priority fraction x with the other at 0 (alone), or the other x with the first at 1. */
static int admissible_at(const Governor *g, int alone, double x) {
    double s[2];
    if (alone)
        pair(g->ws->priority, x, 0.0, s);
    else
        pair(g->ws->priority, 1.0, x, s);
    return admissible(g, s);
}

static double refine(const Governor *g, int alone, double bad, double good) {
    int k;
    for (k = 0; k < WORKSPACE_BISECTION_STEPS; k++) {
        const double mid = 0.5 * (bad + good);
        if (admissible_at(g, alone, mid))
            good = mid;
        else
            bad = mid;
    }
    return good;
}

/* From start (admissible) down in steps of 1 / WORKSPACE_SCAN_STEPS: the lowest fraction reached without leaving the
 * admissible set. */
static double walk_down(const Governor *g, int alone, double start) {
    double good = start;
    while (good > 0.0) {
        double x = good - 1.0 / WORKSPACE_SCAN_STEPS;
        if (x < 0.0) x = 0.0;
        if (!admissible_at(g, alone, x)) return refine(g, alone, x, good);
        good = x;
    }
    return 0.0;
}

/* From start (not admissible) up in steps of 1 / WORKSPACE_SCAN_STEPS: the first admissible fraction, or -1 if none. */
static double walk_up(const Governor *g, int alone, double start) {
    double bad = start;
    while (bad < 1.0) {
        double x = bad + 1.0 / WORKSPACE_SCAN_STEPS;
        if (x > 1.0) x = 1.0;
        if (admissible_at(g, alone, x)) return refine(g, alone, bad, x);
        bad = x;
    }
    return -1.0;
}

/* The target fractions from the current ones (fmu/workspace.py, search_target). */
static void search_target(const Governor *g, const double current[2], double target[2]) {
    const int priority = g->ws->priority;
    const double c_first = current[priority == 1 ? 1 : 0], c_second = current[priority == 1 ? 0 : 1];
    double x, y;
    if (c_second == 0.0) {
        if (admissible_at(g, 1, c_first)) {
            pair(priority, walk_down(g, 1, c_first), 0.0, target);
            return;
        }
        x = walk_up(g, 1, c_first);
        if (x >= 0.0) {
            pair(priority, x, 0.0, target);
            return;
        }
        y = walk_up(g, 0, 0.0);
        pair(priority, 1.0, y >= 0.0 ? y : 1.0, target);
        return;
    }
    if (admissible_at(g, 0, c_second)) {
        y = walk_down(g, 0, c_second);
        if (y > 0.0)
            pair(priority, 1.0, y, target);
        else
            pair(priority, walk_down(g, 1, 1.0), 0.0, target);
        return;
    }
    y = walk_up(g, 0, c_second);
    pair(priority, 1.0, y >= 0.0 ? y : 1.0, target);
}

/* The governed reference's twist: a difference over WORKSPACE_RATE_STEP of the pose on the deck extrapolated at its twist with
 * the fractions moving at their rates (fmu/workspace.py, reference_twist); zero at s = 0 at rest, and where undefined. */
static void reference_twist(const Governor *g, const WorkspaceState *st, WorkspaceResult *out) {
    const double h = WORKSPACE_RATE_STEP, *a = out->ref_q;
    double later[2], p2[3], b[4], R[3][3];
    int k;
    if (st->s[0] == 0.0 && st->s[1] == 0.0 && st->rate[0] == 0.0 && st->rate[1] == 0.0) return;
    for (k = 0; k < 2; k++) {
        later[k] = st->s[k] + h * st->rate[k];
        if (later[k] < 0.0) later[k] = 0.0;
        if (later[k] > 1.0) later[k] = 1.0;
    }
    if (!governed_pose(g, &g->soon, later, p2, b, R)) return;
    for (k = 0; k < 3; k++) out->ref_v[k] = (p2[k] - out->ref_p[k]) / h;
    /* 2 vec(q^* q2) / h */
    out->ref_w[0] = 2.0 * (a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2]) / h;
    out->ref_w[1] = 2.0 * (a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1]) / h;
    out->ref_w[2] = 2.0 * (a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0]) / h;
}

void workspace_govern(const WorkspaceParams *ws, const double anchor_top[N][3], const double anchor_base[N][3], double T,
                      const WorkspaceDeck *deck, const WorkspaceState *state, WorkspaceResult *out) {
    Governor g;
    double R[3][3];
    int k;
    for (k = 0; k < 3; k++) out->ref_v[k] = out->ref_w[k] = 0.0;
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
    g.r = deck->r;
    g.lever = controller_anchor_lever(anchor_top, anchor_base);
    deck_pose(&g, deck->p, deck->q, deck->v, deck->w, still, still, 0.0, &g.now);
    g.deck = deck;
    /* the deck RATE_STEP on: for the velocity limit, and for the reference's twist where it rides or moves */
    if (ws->velocity_limit > 0.0) deck_pose(&g, deck->p, deck->q, deck->v, deck->w, still, still, WORKSPACE_RATE_STEP, &g.soon);
    g.steady = ws->look_ahead > 0.0 && state->s[0] == 0.0 && state->s[1] == 0.0 && set_reference_steady(&g);
    search_target(&g, state->s, out->target);
    for (k = 0; k < 2; k++) workspace_limit_step(ws, T, state->s[k], state->rate[k], out->target[k], &out->next.s[k], &out->next.rate[k]);
    if (!governed_pose(&g, &g.now, out->next.s, out->ref_p, out->ref_q, R)) { /* the legs' directions do not span space */
        for (k = 0; k < 3; k++) out->ref_p[k] = deck->r[k];
        return;
    }
    if (!(ws->velocity_limit > 0.0) && !(out->next.s[0] == 0.0 && out->next.s[1] == 0.0 && out->next.rate[0] == 0.0 && out->next.rate[1] == 0.0))
        deck_pose(&g, deck->p, deck->q, deck->v, deck->w, still, still, WORKSPACE_RATE_STEP, &g.soon);
    reference_twist(&g, &out->next, out);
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

void workspace_relative_attitude(const WorkspaceResult *ws, const double q_T[4], double q_e[4]) {
    const double *a = ws->ref_q, *b = q_T;
    int k;
    if (ws->next.s[1] == 0.0) { /* the set attitude (level): q_T itself, bit for bit */
        for (k = 0; k < 4; k++) q_e[k] = q_T[k];
        return;
    }
    q_e[0] = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    q_e[1] = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    q_e[2] = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1];
    q_e[3] = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0];
}
