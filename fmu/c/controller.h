/*
 * The decoupled Stewart-platform controller at the sample period T (fmu/CONTROLLER.md).
 *
 * Pure math, no FMI: translation state feedback with resonant and integral states
 * (eq. 14-16, 20), per-axis quaternion PD rotation law (eq. 22) with optional resonators
 * (internal model of the deck's rotation frequencies), leg forces through the top
 * Jacobian (eq. 10, world-frame angular columns, base signs corrected), an optional
 * feed-forward of the actuators' damping of the deck's motion, an optional feed-forward of
 * the legs' own weight, and direction-preserving saturation. SI units throughout (m, kg, s, rad, N, N m).
 */
#ifndef STEWART_CONTROLLER_H
#define STEWART_CONTROLLER_H

#include <float.h>

#include "state_fields.h"
#include "workspace.h"

#define CONTROLLER_LEGS 6
#define CONTROLLER_AUGMENTED 21 /* eq. (16): x1 (6), resonant (12), integrators (3) */
#define CONTROLLER_STATES 15    /* the controller's own states: resonant (12), integrators (3) */
#define CONTROLLER_QUAT_TOL 1e-3 /* | |q| - 1 | above this is an error, below it q is renormalised */
#define CONTROLLER_RESONATORS 4  /* rotation resonators per axis (rot.ratio[1..4]) */
#define CONTROLLER_ROT_STATES (2 * CONTROLLER_RESONATORS) /* per axis: (x, x') per ratio */
#define CONTROLLER_SCHEDULE 8    /* nodes of the rotation resonators' gains over the deck frequency (rot.schedule_*) */
#define CONTROLLER_ADAPTED 2     /* adapted leg estimates (step 14): the damping; the legs' masses and inertias together */

typedef struct {
    double T;                 /* [s] sample period */
    double K[3][CONTROLLER_AUGMENTED]; /* translation gain, eq. (20) */
    double sigma_r;           /* [rad/s] resonant frequency; modes at sigma_r and 2 sigma_r */
    double k1[3];             /* [N m] per-axis quaternion gain, eq. (22) */
    double k2[3];             /* [N m s] per-axis angular-rate gain, eq. (22) */
    int internal_model;       /* nonzero: rotation resonators on */
    double rot_ratio[CONTROLLER_RESONATORS];        /* resonator frequencies, multiples of sigma_r */
    double rot_K[3][CONTROLLER_ROT_STATES];         /* resonator gains, columns (x, x') per ratio */
    int rot_schedule_nodes;   /* nodes used of the gains' schedule over the tracked frequency (step 12; 0: rot_K throughout) */
    double rot_schedule_ratio[CONTROLLER_SCHEDULE]; /* the nodes' frequencies in multiples of sigma_r, strictly ascending */
    double rot_schedule_K[CONTROLLER_SCHEDULE][3][CONTROLLER_ROT_STATES]; /* the resonator gains designed at each node */
    double ff_damping;        /* [N s/m] damping feed-forward gain (0 = off) */
    int base_twist_source;    /* 0 off, 1 consecutive base poses, 2 inputs base.v, base.omega */
    double deck_velocity_blend; /* [rad/s] source 2: corner of the blends of base.v with the integrated base.a, base.q with base.omega (0 = off) */
    double ff_cylinder_mass;  /* [kg] estimate of each leg's cylinder mass m_c (step 7c; 0 with ff_piston_mass 0 = off) */
    double ff_piston_mass;    /* [kg] estimate of each leg's piston mass m_p (step 7c) */
    double ff_cylinder_com_from_base[CONTROLLER_LEGS]; /* [m] d_c,i: the cylinder's CoM from B_i along the leg */
    double ff_piston_com_from_top[CONTROLLER_LEGS];   /* [m] e_p,i: the piston's CoM from T_i along the leg (d_p,i = l_i - e_p,i) */
    int ff_leg_inertia;       /* nonzero (with a leg mass > 0): the legs' inertia under the deck's motion fed forward too (step 7d) */
    double ff_cylinder_inertia; /* [kg m^2] estimate of the cylinder's inertia across the leg, about its CoM (step 7d) */
    double ff_piston_inertia;   /* [kg m^2] estimate of the piston's inertia across the leg, about its CoM (step 7d) */
    int freq_track;           /* nonzero: the resonators follow the estimated deck frequency (step 12); 0: sigma_r, fixed */
    double freq_min_ratio;    /* lower bound of the estimate, in multiples of sigma_r */
    double freq_max_ratio;    /* upper bound of the estimate, in multiples of sigma_r */
    double freq_gain;         /* frequency-locked loop's adaptation gain [-] */
    double freq_bandwidth;    /* band-pass damping of each leg's generalised integrator [-] */
    double freq_max_rate;     /* [1/s] largest rate of change of sigma_hat / sigma_r */
    double freq_min_amplitude; /* [m/s] leg-rate amplitude below which the loop stops adapting (its normalisation floor) */
    int adapt;                /* nonzero: the feed-forward's leg estimates adapt online (step 14); 0: the design values */
    double adapt_gain;        /* [1/s] the adaptation's rate for a well-excited estimate */
    double adapt_cutoff;      /* [rad/s] corner of the high-pass on the regressor and the asked wrench (and of the power's low-pass) */
    double adapt_min_ratio;   /* lower bound of each estimate, in multiples of its design value */
    double adapt_max_ratio;   /* upper bound of each estimate, in multiples of its design value */
    double adapt_min_excitation; /* [N] regressor amplitude below which the estimates stop adapting (normalisation floor) */
    double m_design;          /* [kg] design mass for the gravity feedforward */
    double g;                 /* [m/s^2] gravity */
    int gravity_feedforward;  /* nonzero: add m_design g e_z to u_F */
    double f_max;             /* [N] actuator force limit */
    double cond_max;          /* largest accepted 1-norm condition number of the dimensionless J_T (controller.c, step 6) */
    double jacobian_lead;     /* samples: step 6's pose, the measured one advanced along the measured twist (hold_pose.h) */
    double anchor_top[CONTROLLER_LEGS][3];  /* [m] T_i in the top frame */
    double anchor_base[CONTROLLER_LEGS][3]; /* [m] B_i in the base frame */
    WorkspaceParams ws;       /* the workspace governor (step 0) */
} ControllerParams;

typedef struct {
    double top_p[3];     /* [m] world */
    double top_q[4];     /* scalar first */
    double top_v[3];     /* [m/s] world */
    double top_omega[3]; /* [rad/s] body */
    double base_p[3];    /* [m] world */
    double base_q[4];    /* scalar first */
    double base_v[3];    /* [m/s] world */
    double base_omega[3]; /* [rad/s] base body frame */
    double base_a[3];    /* [m/s^2] base (deck) acceleration, world */
    double base_omega_dot[3]; /* [rad/s^2] base angular acceleration, base body frame */
    double ref_p[3];     /* [m] world */
} ControllerInputs;

typedef struct {
    double f[CONTROLLER_LEGS]; /* [N] leg forces, positive extends the leg */
    double u_F[3];             /* [N] world force */
    double u_tau[3];           /* [N m] body torque */
    double ref_used_p[3];      /* [m] reference position used (step 0) */
    double ref_used_q[4];      /* reference attitude used */
    double ride[2];            /* the governor's riding fractions (translation, rotation) */
    double workspace[1];       /* max_i |l_i - mid_i| / half_i at the measured pose */
} ControllerOutputs;

/* x, order of eq. (16): per axis x, y, z the resonant pair at sigma_r then the pair at 2 sigma_r
 * (indices 4j .. 4j+3), then the three integrators (12 .. 14). x_rot[j]: the rotation
 * resonators of axis j, (x, x') per ratio. prev_base_*: the last sample's base pose (source 1). freq_sogi: per leg
 * the band-passed deck leg rate and its quadrature (step 12); freq_dk_fll: the loop's frequency offset (its frequency
 * is sigma_r (1 + freq_dk_fll)); freq_dk: the resonators' offset, rate-limited towards freq_dk_fll (sigma_hat =
 * sigma_r (1 + freq_dk)); the field list bounds them by the schema's widest ratios, model_check_state by the FMU's own.
 * Declared from its field list (state_fields.h): each field with the range a restored state must respect. */
#define CONTROLLER_STATE_FIELDS(X)                                                 \
    X(double, x, [CONTROLLER_STATES], FIELD_REAL, -DBL_MAX, DBL_MAX)               \
    X(double, x_rot, [3][CONTROLLER_ROT_STATES], FIELD_REAL, -DBL_MAX, DBL_MAX)    \
    X(double, prev_base_p, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                     \
    X(double, prev_base_q, [4], FIELD_REAL, -1.0, 1.0) /* unit (0 before source 1 ran) */ \
    X(int, prev_base_valid, , FIELD_INT, 0, 1)                                     \
    X(double, deck_v, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                          \
    X(int, deck_v_valid, , FIELD_INT, 0, 1)                                        \
    X(double, deck_q, [4], FIELD_REAL, -1.0, 1.0) /* step 7a's predicted deck attitude (unit; 0 before) */ \
    X(double, freq_sogi, [CONTROLLER_LEGS][2], FIELD_REAL, -DBL_MAX, DBL_MAX)      \
    X(double, freq_dk_fll, , FIELD_REAL, -1.0, 100.0)                              \
    X(double, freq_dk, , FIELD_REAL, -1.0, 100.0)                              \
    X(double, adapt_dr, [CONTROLLER_ADAPTED], FIELD_REAL, -1.0, 100.0)         \
    X(double, adapt_lp, [CONTROLLER_ADAPTED + 1][CONTROLLER_LEGS][2], FIELD_REAL, -DBL_MAX, DBL_MAX) \
    X(double, adapt_power, [CONTROLLER_ADAPTED], FIELD_REAL, 0.0, DBL_MAX)                         \
    X(double, adapt_phi0, [CONTROLLER_ADAPTED][CONTROLLER_LEGS], FIELD_REAL, -DBL_MAX, DBL_MAX)     \
    X(int, adapt_primed, , FIELD_INT, 0, 1)
typedef struct {
    CONTROLLER_STATE_FIELDS(STATE_MEMBER)
    WorkspaceState ws; /* the governor's fractions and rates, from their own list (workspace.h); last (stewart_model.c) */
} ControllerState;

/* What one sample leaves for the state update and for diagnostics (all 0 before the first sample):
 * e [m] translation error r - p held over the next period; e_rot rotation error -sgn(eta) eps held over the
 * next period; base_p [m], base_q this sample's base pose (base_q renormalised); ldot_B [m/s] leg rates the
 * deck causes (step 7b; 0 when off); saturated: forces were scaled down to f_max; scale s = max |f_i| / f_max
 * before scaling; worst_leg the 0-based leg with the largest |f_i|; cond the 1-norm condition number of J_T
 * (at most cond_max in a sample that succeeded); norm_top_q, norm_base_q |top.q|, |base.q| as given. */
#define CONTROLLER_SAMPLE_FIELDS(X)                                                        \
    X(double, e, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                                       \
    X(double, e_rot, [3], FIELD_REAL, -1.0, 1.0)                                           \
    X(double, base_p, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                                  \
    X(double, base_q, [4], FIELD_REAL, -1.0, 1.0)                                          \
    X(double, ldot_B, [CONTROLLER_LEGS], FIELD_REAL, -DBL_MAX, DBL_MAX)                    \
    X(double, deck_v, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                                  \
    X(double, base_a, [3], FIELD_REAL, -DBL_MAX, DBL_MAX)                                  \
    X(double, deck_q_next, [4], FIELD_REAL, -1.0, 1.0)                                     \
    X(int, saturated, , FIELD_INT, 0, 1)                                                   \
    X(double, scale, , FIELD_REAL, 0.0, DBL_MAX)                                           \
    X(int, worst_leg, , FIELD_INT, 0, CONTROLLER_LEGS - 1)                                 \
    X(double, cond, , FIELD_REAL, 0.0, DBL_MAX)                                            \
    X(double, norm_top_q, , FIELD_REAL, 0.0, 1.0 + 2.0 * CONTROLLER_QUAT_TOL)              \
    X(double, norm_base_q, , FIELD_REAL, 0.0, 1.0 + 2.0 * CONTROLLER_QUAT_TOL)              \
    X(double, adapt_phi, [CONTROLLER_ADAPTED][CONTROLLER_LEGS], FIELD_REAL, -DBL_MAX, DBL_MAX) \
    X(double, adapt_fb, [CONTROLLER_LEGS], FIELD_REAL, -DBL_MAX, DBL_MAX)
typedef struct {
    CONTROLLER_SAMPLE_FIELDS(STATE_MEMBER)
    WorkspaceResult ws; /* the governor's sample (its state to commit), from its own lists (workspace.h); last */
} ControllerSample;

typedef enum {
    CONTROLLER_OK = 0,
    CONTROLLER_NONFINITE_INPUT,
    CONTROLLER_BAD_TOP_QUATERNION,
    CONTROLLER_BAD_BASE_QUATERNION,
    CONTROLLER_SINGULAR_JACOBIAN,
    CONTROLLER_ILL_CONDITIONED_JACOBIAN,
    CONTROLLER_NONFINITE_OUTPUT /* an output overflowed (inputs or states too large for the gains) */
} ControllerResult;

/* Outputs at a sample instant from the inputs there and the current state (steps 1-8, and the
 * check that every output is finite). out and sample are scratch on any result but CONTROLLER_OK. */
ControllerResult controller_sample(const ControllerParams *p, const ControllerState *state, const ControllerInputs *in,
                                   ControllerOutputs *out, ControllerSample *sample);

/* One period T of the resonant and integral states with e and e_rot held (exact discretisation
 * of eq. 14-15); at a saturated sample the input terms are dropped (anti-windup). Keeps the
 * sample's base pose for the next pose difference (source 1). */
void controller_advance(const ControllerParams *p, ControllerState *state, const ControllerSample *sample);

/* R of eq. (6) for a unit scalar-first quaternion. */
void controller_quat_to_rot(const double q[4], double R[3][3]);

/* The rotation vector of the unit quaternion q (the one with a non-negative scalar part): 2 atan2(|v|, w) v / |v|. */
void controller_quat_log(const double q[4], double phi[3]);

/* [m] the mean distance of the twelve anchors (top and base, in their platform's frame) from their platform's centre:
 * J_T's rotation columns over it are dimensionless (model/scale.py, anchor_lever). */
double controller_anchor_lever(const double anchor_top[CONTROLLER_LEGS][3], const double anchor_base[CONTROLLER_LEGS][3]);

/* 1 if every element of x[0..n-1] is finite. */
int controller_all_finite(const double *x, int n);

/* 0 if rot.ratio[h] sigma_r is at or above pi / T (Nyquist); *bad = the 0-based ratio. */
int controller_resonators_below_nyquist(const ControllerParams *p, int *bad);

/* The same at the top of the deck-frequency estimate's range, rot.ratio[h] freq.max_ratio sigma_r < pi / T. */
int controller_tracked_resonators_below_nyquist(const ControllerParams *p, int *bad);

#endif
