/*
 * Workspace management (fmu/CONTROLLER.md, step 0): the reference governor that keeps every leg off its end stops.
 *
 * From the measured deck (pose and twist) and the set reference, two riding fractions s = (s_t, s_r) move the reference
 * pose from the set one (s = 0) toward riding with the deck (s = 1): q = exp(s_r log q_B), p = r + s_t (p*(q) - r), p*(q)
 * the position that keeps the legs nearest mid-range (least squares) at attitude q.
 * The target fractions are the smallest that keep every leg in its usable range less the margin (now and over the look-ahead,
 * the deck predicted from its twist and, times 1 - max(s), its acceleration),
 * below the velocity limit and cond_1(J_T) below cond_limit, searched in the priority's order by a scan and a bisection; the fractions
 * follow them through a rate- and acceleration-limited filter. The Python twin is fmu/workspace.py.
 */
#ifndef STEWART_WORKSPACE_H
#define STEWART_WORKSPACE_H

#include <float.h>

#include "state_fields.h"

#define WORKSPACE_LEGS 6
#define WORKSPACE_SCAN_STEPS 32
#define WORKSPACE_BISECTION_STEPS 14
#define WORKSPACE_GAUSS_NEWTON_STEPS 4
#define WORKSPACE_HORIZON_POINTS 2 /* the deck's prediction checked at look_ahead k / 2, k = 1, 2 */
#define WORKSPACE_RATE_STEP 1e-3 /* [s] the deck's extrapolation for the legs' rates under the velocity limit */

typedef struct {
    int enabled;                          /* nonzero: the governor is on */
    int priority;                         /* 0: translation rides first, 1: rotation first */
    double length_min[WORKSPACE_LEGS];    /* [m] usable leg range, lower end */
    double length_max[WORKSPACE_LEGS];    /* [m] usable leg range, upper end */
    double margin;                        /* [m] kept from each end */
    double look_ahead;                    /* [s] horizon of the leg-length prediction */
    double rate;                          /* [1/s] largest rate of a fraction while it rises */
    double release_rate;                  /* [1/s] largest rate of a fraction while it falls */
    double acceleration;                  /* [1/s^2] largest acceleration of a fraction */
    double cond_limit;                    /* largest cond_1(J_T) at the governed pose */
    double velocity_limit;                /* [m/s] largest leg rate (0 = none) */
} WorkspaceParams;

/* The governor's state: the fractions (translation, rotation) and their rates after the last committed sample. Declared
 * from its field list (state_fields.h): each field with the range a restored state must respect. */
#define WORKSPACE_STATE_FIELDS(X)                  \
    X(double, s, [2], FIELD_REAL, 0.0, 1.0)        \
    X(double, rate, [2], FIELD_REAL, -DBL_MAX, DBL_MAX)
typedef struct {
    WORKSPACE_STATE_FIELDS(STATE_MEMBER)
} WorkspaceState;

/* The measured deck and the set reference at a sample. */
typedef struct {
    double p[3];    /* [m] base.p */
    double q[4];    /* base.q, unit */
    double R[3][3]; /* R_B */
    double v[3];    /* [m/s] base.v, world */
    double w[3];    /* [rad/s] R_B base.omega, world */
    double a[3];    /* [m/s^2] base.a, world */
    double alpha[3]; /* [rad/s^2] R_B base.omega_dot, world */
    double r[3];    /* [m] ref.p, the set reference */
} WorkspaceDeck;

/* One sample: the fractions and rates to commit (next, a WorkspaceState), the target fractions, the reference pose used
 * and its twist: ref_v [m/s] world, ref_w [rad/s] in the reference's frame (0 while the set reference is used). The
 * fields after `next` from their list, with their ranges. */
#define WORKSPACE_RESULT_FIELDS(X)                          \
    X(double, target, [2], FIELD_REAL, 0.0, 1.0)            \
    X(double, ref_p, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)    \
    X(double, ref_q, [4], FIELD_REAL, -1.0, 1.0)            \
    X(double, ref_v, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)    \
    X(double, ref_w, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)
typedef struct {
    WorkspaceState next;
    WORKSPACE_RESULT_FIELDS(STATE_MEMBER)
} WorkspaceResult;

/* One sample of the governor from its state; off, the set reference passes through and the state stays zero. */
void workspace_govern(const WorkspaceParams *ws, const double anchor_top[WORKSPACE_LEGS][3], const double anchor_base[WORKSPACE_LEGS][3],
                      double T, const WorkspaceDeck *deck, const WorkspaceState *state, WorkspaceResult *out);

/* The attitude of the top relative to the reference used, q_ref^* q_T (q_T itself while the rotation is not governed). */
void workspace_relative_attitude(const WorkspaceResult *ws, const double q_T[4], double q_e[4]);

/* max_i |l_i - mid_i| / half_i over the usable range: 1 at an end stop. */
double workspace_used(const WorkspaceParams *ws, const double length[WORKSPACE_LEGS]);

/* 1 if every leg keeps a usable range, length_min + margin < length_max - margin; *bad = the 0-based leg otherwise. */
int workspace_range_usable(const WorkspaceParams *ws, int *bad);

#endif
