// Part of the one translation unit stepper.cpp (included by stepper_loop.hpp, never elsewhere).
#pragma once

#include <Eigen/Cholesky>

namespace {

// Eigen::LLT<MatrixXd> (lower) on a matrix the caller owns, factored in place: its blocked factorisation and, in
// cholesky_solve_in_place, its solve's two triangular solves on the same views (Eigen/src/Cholesky/LLT.h: LLT_Traits,
// _solve_impl_transposed), without LLT::compute's copy of the matrix and its L1 norm (kept for rcond(), never asked here).
// Only the lower triangle is read and written.
void cholesky_in_place(Eigen::MatrixXd& m) { Eigen::internal::llt_inplace<double, Eigen::Lower>::blocked(m); }

// x = (L L^T)^-1 x for the factor L in the lower triangle of factor (LLT::solve: L, then L^T as the adjoint's upper view).
template <typename Dst>
void cholesky_solve_in_place(const Eigen::MatrixXd& factor, Dst& x) {
  factor.triangularView<Eigen::Lower>().solveInPlace(x);
  factor.adjoint().triangularView<Eigen::Upper>().solveInPlace(x);
}

}  // namespace
