/* Steps 7c and 7d of fmu/CONTROLLER.md: the legs' weight and inertia with the top held still (see feedforward.h). */
#include "feedforward.h"

#define N CONTROLLER_LEGS

static double ff_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void ff_cross(const double a[3], const double b[3], double out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The part of x across the unit vector n. */
static void across(const double x[3], const double n[3], double out[3]) {
    const double along = ff_dot(x, n);
    int k;
    for (k = 0; k < 3; k++) out[k] = x[k] - along * n[k];
}

/* Velocity and acceleration of the base anchor B_i (world): v + w x r, a + alpha x r + w x (w x r), r = R_B B_i. */
static void anchor_motion(const DeckMotion *deck, const double r[3], double vb[3], double ab[3]) {
    double wr[3], wwr[3], alr[3];
    int k;
    ff_cross(deck->w, r, wr);
    ff_cross(deck->w, wr, wwr);
    ff_cross(deck->alpha, r, alr);
    for (k = 0; k < 3; k++) {
        vb[k] = deck->v[k] + wr[k];
        ab[k] = deck->a[k] + alr[k] + wwr[k];
    }
}

void feedforward_add_gravity_wrench(const ControllerParams *p, double m_c, double m_p, const double n[N][3], const double length[N],
                                    const double a_T[N][3], double W[N]) {
    const double g[3] = {0.0, 0.0, -p->g};
    int i, k;
    for (i = 0; i < N; i++) {
        const double *u = n[i];
        const double l = length[i], gn = ff_dot(g, u);
        const double moment = m_c * p->ff_cylinder_com_from_base[i] + m_p * (l - p->ff_piston_com_from_top[i]);
        const double swing = moment / l; /* (m_c d_c,i + m_p d_p,i) / l_i */
        double F[3], m[3];
        for (k = 0; k < 3; k++) F[k] = m_p * gn * u[k] + swing * (g[k] - gn * u[k]);
        ff_cross(a_T[i], F, m);
        for (k = 0; k < 3; k++) {
            W[k] += F[k];
            W[3 + k] += m[k];
        }
    }
}

void feedforward_add_inertia_wrench(const ControllerParams *p, double m_c, double m_p, double J, const double n[N][3], const double length[N],
                                    const double a_T[N][3], const double a_B[N][3], const DeckMotion *deck, double W[N]) {
    int i, k;
    for (i = 0; i < N; i++) {
        const double *u = n[i];
        const double l = length[i];
        const double d_c = p->ff_cylinder_com_from_base[i], d_p = l - p->ff_piston_com_from_top[i];
        double vb[3], ab[3], ndot[3], nddot[3], a_c[3], a_p[3], c_perp[3], p_perp[3], n_perp[3], F[3], m[3];
        double ldot, lddot, ndot2, a_p_along;
        anchor_motion(deck, a_B[i], vb, ab);
        /* The top anchor is still: Ldot = -vb, Lddot = -ab; L = l n differentiated twice. */
        ldot = -ff_dot(u, vb);
        for (k = 0; k < 3; k++) ndot[k] = (-vb[k] - ldot * u[k]) / l;
        ndot2 = ff_dot(ndot, ndot);
        lddot = -ff_dot(u, ab) + l * ndot2;
        for (k = 0; k < 3; k++) {
            nddot[k] = (-ab[k] - lddot * u[k] - 2.0 * ldot * ndot[k]) / l;
            a_c[k] = ab[k] + d_c * nddot[k];
            a_p[k] = ab[k] + d_p * nddot[k] + 2.0 * ldot * ndot[k] + lddot * u[k];
        }
        across(a_c, u, c_perp);
        across(a_p, u, p_perp);
        across(nddot, u, n_perp);
        a_p_along = ff_dot(a_p, u);
        for (k = 0; k < 3; k++)
            F[k] = -m_p * a_p_along * u[k] - (m_c * d_c * c_perp[k] + m_p * d_p * p_perp[k] + J * n_perp[k]) / l;
        ff_cross(a_T[i], F, m);
        for (k = 0; k < 3; k++) {
            W[k] += F[k];
            W[3 + k] += m[k];
        }
    }
}
