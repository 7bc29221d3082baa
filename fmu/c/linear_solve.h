/*
 * The 6x6 linear algebra of fmu/CONTROLLER.md steps 6-7: an LU with partial pivoting of A = J_T^T, the solve of
 * J_T^T f = w through it, and the 1-norm condition number of J_T (dimensionless, for the conditioning check; as it is, for the workspace governor)
 * (numpy.linalg.solve and numpy.linalg.cond(J, 1) in the Python reference). No FMI here.
 */
#ifndef STEWART_LINEAR_SOLVE_H
#define STEWART_LINEAR_SOLVE_H

#define LINEAR_SOLVE_N 6

/* In-place LU with partial pivoting of A (row swaps in piv); 0 if a pivot vanishes or is not finite. */
int linear_solve_factor(double A[LINEAR_SOLVE_N][LINEAR_SOLVE_N], int piv[LINEAR_SOLVE_N]);

/* b <- A^-1 b for the LU and pivots of linear_solve_factor. */
void linear_solve_lu(double LU[LINEAR_SOLVE_N][LINEAR_SOLVE_N], const int piv[LINEAR_SOLVE_N], double b[LINEAR_SOLVE_N]);

/* cond_1(J D) = ||D A||_inf ||A^-1 D^-1||_inf for A = J^T, D = diag(1, 1, 1, 1/lever, 1/lever, 1/lever) (J_T's rotation
 * columns over the anchors' lever [m]: dimensionless; lever 1 gives cond_1(J) exactly); INFINITY if A is singular. A is
 * left as its LU (pivots in piv), so the caller solves with the same factors; Ainv is scratch. */
double linear_solve_condition_of_transpose(double A[LINEAR_SOLVE_N][LINEAR_SOLVE_N], int piv[LINEAR_SOLVE_N],
                                           double Ainv[LINEAR_SOLVE_N][LINEAR_SOLVE_N], double lever);

/* ||J||_1 ||J^-1||_1 (INFINITY if J is singular); J is left unchanged. */
double linear_solve_condition_1(double J[LINEAR_SOLVE_N][LINEAR_SOLVE_N]);

#endif
