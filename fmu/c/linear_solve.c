/* The 6x6 linear algebra of step 6-7 (J_T's LU and condition number); see linear_solve.h. */
#include "linear_solve.h"

#include <math.h>
#include <string.h>

#define N LINEAR_SOLVE_N

/* In-place LU with partial pivoting of A (N x N); 0 if a pivot vanishes. */
int linear_solve_factor(double A[N][N], int piv[N]) {
    int i, j, k;
    for (k = 0; k < N; k++) {
        int best = k;
        for (i = k + 1; i < N; i++) {
            if (fabs(A[i][k]) > fabs(A[best][k])) best = i;
        }
        piv[k] = best;
        if (!(A[best][k] != 0.0) || !isfinite(A[best][k])) return 0;
        if (best != k) {
            for (j = 0; j < N; j++) {
                double t = A[k][j];
                A[k][j] = A[best][j];
                A[best][j] = t;
            }
        }
        for (i = k + 1; i < N; i++) {
            double l = A[i][k] / A[k][k];
            A[i][k] = l;
            for (j = k + 1; j < N; j++) A[i][j] -= l * A[k][j];
        }
    }
    return 1;
}

void linear_solve_lu(double LU[N][N], const int piv[N], double b[N]) {
    int i, j;
    for (i = 0; i < N; i++) {
        double t = b[i];
        b[i] = b[piv[i]];
        b[piv[i]] = t;
    }
    for (i = 1; i < N; i++) {
        for (j = 0; j < i; j++) b[i] -= LU[i][j] * b[j];
    }
    for (i = N - 1; i >= 0; i--) {
        for (j = i + 1; j < N; j++) b[i] -= LU[i][j] * b[j];
        b[i] /= LU[i][i];
    }
}

/* X <- A^-1 from the LU and pivots of linear_solve_factor: linear_solve_lu on the six unit vectors at once, column c of X
 * the solve of e_c (each column's operations those of linear_solve_lu, in its order: the same bits, with the loop over the
 * columns innermost). */
static void inverse(double LU[N][N], const int piv[N], double X[N][N]) {
    int i, k, c;
    for (i = 0; i < N; i++) {
        for (c = 0; c < N; c++) X[i][c] = (i == c) ? 1.0 : 0.0;
    }
    for (i = 0; i < N; i++) {
        for (c = 0; c < N; c++) {
            double t = X[i][c];
            X[i][c] = X[piv[i]][c];
            X[piv[i]][c] = t;
        }
    }
    for (i = 1; i < N; i++) { /* row i in a local copy: the compiler need not reload it after each store to X */
        double x[N];
        memcpy(x, X[i], sizeof x);
        for (k = 0; k < i; k++) {
            const double l = LU[i][k];
            for (c = 0; c < N; c++) x[c] -= l * X[k][c];
        }
        memcpy(X[i], x, sizeof x);
    }
    for (i = N - 1; i >= 0; i--) {
        const double d = LU[i][i];
        double x[N];
        memcpy(x, X[i], sizeof x);
        for (k = i + 1; k < N; k++) {
            const double u = LU[i][k];
            for (c = 0; c < N; c++) x[c] -= u * X[k][c];
        }
        for (c = 0; c < N; c++) X[i][c] = x[c] / d;
    }
}

/* ||A||_inf = max row sum of |A|. With A = J_T^T: ||J_T||_1 = ||A||_inf, ||J_T^-1||_1 = ||A^-1||_inf. */
static double norm_inf(double A[N][N]) {
    double best = 0.0;
    int i, j;
    for (i = 0; i < N; i++) {
        double s = 0.0;
        for (j = 0; j < N; j++) s += fabs(A[i][j]);
        if (s > best) best = s;
    }
    return best;
}

/* The 1-norm condition number of J D through an LU of A = J^T, D = diag(1, 1, 1, 1/lever, 1/lever, 1/lever):
 * ||J D||_1 = ||D A||_inf, ||(J D)^-1||_1 = ||A^-1 D^-1||_inf (rows 3-5 of A are J_T's rotation columns). */
double linear_solve_condition_of_transpose(double A[N][N], int piv[N], double Ainv[N][N], double lever) {
    double norm_A;
    int i, j;
    for (i = 0; i < N; i++) {
        for (j = 0; j < N; j++) Ainv[i][j] = i < 3 ? A[i][j] : A[i][j] / lever; /* D A, for its norm */
    }
    norm_A = norm_inf(Ainv);
    if (!linear_solve_factor(A, piv)) return INFINITY;
    inverse(A, piv, Ainv);
    for (i = 0; i < N; i++) {
        for (j = 3; j < N; j++) Ainv[i][j] *= lever; /* A^-1 D^-1 */
    }
    return norm_A * norm_inf(Ainv);
}

double linear_solve_condition_1(double J[N][N]) {
    double A[N][N], Ainv[N][N];
    int piv[N], i, j;
    for (i = 0; i < N; i++) {
        for (j = 0; j < N; j++) A[i][j] = J[j][i];
    }
    return linear_solve_condition_of_transpose(A, piv, Ainv, 1.0);
}
