// Part of the one translation unit stepper.cpp (included by stepper_loop.hpp, never elsewhere).
//
// The reduced system's mass matrix by blocks. The fixed model hangs every branch (each leg, the top's free-flyer) off
// the base frame, its universe, so M = crba(q) has no entry coupling two branches: it is block diagonal with one block
// per subtree of the universe (each subtree's velocities contiguous, as Pinocchio numbers a branch added whole). A
// closure's rows of J touch only the blocks of its two joints' subtrees. The Schur complement of the reduced system is
// then the sum over the blocks of Y_b^T Y_b with Y_b = L_b^-1 J_b^T on the closures' rows that touch block b, and M^-1 x
// is solved block by block: the same system as one dense Cholesky factor of M (an exact solve), without the products
// with the zeros between the branches.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "stepper_cholesky.hpp"

namespace {

// One diagonal block of M: its velocities [start, start + size), the rows of J that touch it, its Cholesky factor L,
// Y = L^-1 J(rows, block)^T (the factorisation's work buffer).
struct MassBlock {
  Eigen::Index start = 0, size = 0;
  std::vector<Eigen::Index> rows;
  Eigen::MatrixXd L, Y;
};

// The blocks of a model's mass matrix: one per subtree of the universe when each subtree's velocities are contiguous,
// else (or with one_block: a model whose mimic joints couple its branches) one block of all of them. closure_joints: per
// closure its two joints (0: the universe) and rows_per_closure rows.
std::vector<MassBlock> mass_blocks(const std::vector<int>& parents, const std::vector<int>& idx_v, const std::vector<int>& nv_joint,
                                   const std::vector<std::pair<int, int>>& closure_joints, int rows_per_closure, bool one_block = false) {
  const int n_joints = static_cast<int>(parents.size());
  std::vector<int> root(static_cast<size_t>(n_joints), 0);
  for (int j = 1; j < n_joints; ++j) root[j] = parents[j] == 0 ? j : root[parents[j]];  // parents come first
  std::vector<int> lo(n_joints, -1), hi(n_joints, 0), total(n_joints, 0);
  int nv = 0;
  for (int j = 1; j < n_joints; ++j) {
    const int r = root[j];
    lo[r] = lo[r] < 0 ? idx_v[j] : std::min(lo[r], idx_v[j]);
    hi[r] = std::max(hi[r], idx_v[j] + nv_joint[j]);
    total[r] += nv_joint[j];
    nv += nv_joint[j];
  }
  std::vector<int> roots;
  bool contiguous = true;
  for (int j = 1; j < n_joints; ++j) {
    if (parents[j] != 0 || total[j] == 0) continue;
    roots.push_back(j);
    contiguous = contiguous && hi[j] - lo[j] == total[j];
  }
  if (one_block || !contiguous || roots.empty()) {  // one dense block: the whole of M
    roots.assign(1, 0);
    std::fill(root.begin(), root.end(), 0);
    lo[0] = 0, total[0] = nv;
  }
  std::sort(roots.begin(), roots.end(), [&](int a, int b) { return lo[a] < lo[b]; });
  std::vector<MassBlock> blocks;
  for (const int r : roots) {
    MassBlock b;
    b.start = lo[r], b.size = total[r];
    for (size_t k = 0; k < closure_joints.size(); ++k) {
      const auto [j1, j2] = closure_joints[k];
      const bool touches = (j1 != 0 && root[j1] == r) || (j2 != 0 && root[j2] == r) || r == 0;
      for (int i = 0; touches && i < rows_per_closure; ++i) b.rows.push_back(static_cast<Eigen::Index>(k) * rows_per_closure + i);
    }
    const auto n_rows = static_cast<Eigen::Index>(b.rows.size());
    b.L.setZero(b.size, b.size);
    b.Y.setZero(b.size, n_rows);
    blocks.push_back(std::move(b));
  }
  return blocks;
}

// The blocks' Cholesky factors of M (read from its upper triangle, as pinocchio::crba fills it) and the Schur
// complement S = J M^-1 J^T (its lower triangle), factored in place. The blocks are a few velocities each: plain loops
// (Eigen's dynamic-size kernels cost more in their set-up than in their arithmetic here). A block that is not positive
// definite gives NaN (a square root of a negative number), which the state's finiteness check reports.
void factor_blocks(std::vector<MassBlock>& blocks, const Eigen::MatrixXd& M_upper, const Eigen::MatrixXd& J, Eigen::MatrixXd& S) {
  S.setZero();
  for (MassBlock& b : blocks) {
    const Eigen::Index n = b.size, m = static_cast<Eigen::Index>(b.rows.size());
    Eigen::MatrixXd& L = b.L;
    for (Eigen::Index j = 0; j < n; ++j) {  // Cholesky, column by column
      double d = M_upper(b.start + j, b.start + j);
      for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
      d = std::sqrt(d);
      L(j, j) = d;
      for (Eigen::Index i = j + 1; i < n; ++i) {
        double x = M_upper(b.start + j, b.start + i);
        for (Eigen::Index k = 0; k < j; ++k) x -= L(i, k) * L(j, k);
        L(i, j) = x / d;
      }
    }
    for (Eigen::Index i = 0; i < n; ++i) {  // Y = L^-1 J(rows, block)^T, forward substitution, a row of Y at a time: the
      const double d = L(i, i);             // columns' independent chains (a division each) overlap in the pipeline
      for (Eigen::Index c = 0; c < m; ++c) {
        double x = J(b.rows[c], b.start + i);
        for (Eigen::Index k = 0; k < i; ++k) x -= L(i, k) * b.Y(k, c);
        b.Y(i, c) = x / d;
      }
    }
    for (Eigen::Index c2 = 0; c2 < m; ++c2) {  // S(rows, rows) += Y^T Y, lower triangle
      for (Eigen::Index c1 = c2; c1 < m; ++c1) S(b.rows[c1], b.rows[c2]) += b.Y.col(c1).dot(b.Y.col(c2));
    }
  }
  cholesky_in_place(S);
}

// x = M^-1 x through the blocks' factors (forward, then backward substitution).
void solve_blocks(const std::vector<MassBlock>& blocks, Eigen::VectorXd& x) {
  for (const MassBlock& b : blocks) {
    const Eigen::Index n = b.size;
    double* y = x.data() + b.start;
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index k = 0; k < i; ++k) y[i] -= b.L(i, k) * y[k];
      y[i] /= b.L(i, i);
    }
    for (Eigen::Index i = n - 1; i >= 0; --i) {
      for (Eigen::Index k = i + 1; k < n; ++k) y[i] -= b.L(k, i) * y[k];
      y[i] /= b.L(i, i);
    }
  }
}

}  // namespace
