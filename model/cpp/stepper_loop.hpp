// Part of the one translation unit stepper.cpp (included there first, never elsewhere: its definitions are internal, and
// one unit keeps the compiler's inlining, and so the loop's rounding, what it is with everything in one file).
//
// The multibody plant's integration loop in C++: the same explicit Runge-Kutta tableau (Munthe-Kaas on the top
// free-flyer), prescribed base and Baumgarte closures as the Python reference loop (model/integrators.py with
// model/mechanism.py), around the same pinocchio::constraintDynamics, without Python's per-call cost between the
// solves. One call (stepper_advance) runs a communication step and evaluates its end for the plant's outputs.
//
// Two Pinocchio models of one mechanism, both serialised from Python (nothing is rebuilt here):
//   fixed: the legs and the top's free-flyer hung off the base, the base frame as the universe (nv = 24 with free legs),
//          the model the state (q, v) lives in and constraintDynamics solves on, with the 18 loop-closure rows;
//   full:  the same tree below a free-flyer base (its first joint, massless), configuration [q_B; q], velocity [v_B; v].
// The moving base frame enters as a generalised force (model/mechanism.py, prescribed base):
//   tau' = tau - rnea_full([q_B; q], [v_B; v], [a_B; 0])_r + rnea_fixed(q, v, 0),
// with the fixed model's gravity rotated into the base frame; the deck wrench is the base rows of
// rnea_full(..., [a_B; a]) (the closure forces are internal to the tree below the base).
// Here the reduced system is built by hand (it measures faster than the Python reference's route, rnea_fixed and
// pinocchio::constraintDynamics: stepper_time_parts): M a + b = tau + J^T lambda with M = crba_fixed(q),
// b = rnea_full([q_B; q], [v_B; v], [a_B; 0])_r (so rnea_fixed cancels) and the closures' rows J a = rhs exactly as
// constraintDynamics builds them for CONTACT_3D LOCAL constraints with Baumgarte terms, solved through the Schur
// complement of M's Cholesky factors, block by block (stepper_blocks.hpp: an exact solve, as the reference's mu = 0 KKT).
// The base's motion comes as one row per Runge-Kutta node, evaluated in Python (a batch of steps at a time) or, for the
// paper's waves, here (stepper_base.hpp):
//   p[3], q[4] (scalar first), v[3], omega[3], a[3], alpha[3] (world), payload share k   (20 numbers)
#pragma once

#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/Eigenvalues>


#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "stepper_base.hpp"
#include "stepper_blocks.hpp"
#include "stepper_cholesky.hpp"
#include "stepper_rnea.hpp"

namespace pin = pinocchio;
using Eigen::VectorXd;

namespace {

constexpr int kNodeSize = 20;
constexpr int kOutSize = 29;  // evaluate()'s outputs before the actuators' (model/compiled_stepper.py: OUTPUT_SIZE)
using ConstraintModels = std::vector<pin::RigidConstraintModel>;
using ConstraintDatas = std::vector<pin::RigidConstraintData>;

struct Stepper {
  pin::Model model, full;  // fixed (base frame as universe) and full (free-flyer base first, massless)
  pin::Data data, full_data;
  ConstraintModels constraint_models;
  ConstraintDatas constraint_datas;
  pin::ProximalSettings settings;  // defaults: mu = 0, one iteration = the exact KKT solve
  int top_q = 0, top_v = 0, top_joint = 0, full_top_joint = 0;
  double gravity = 9.81;
  Eigen::Matrix<double, 10, 1> payload_bare, payload_share;
  Eigen::Matrix<double, 3, 6> base_anchors, top_anchors;  // b_i in the base frame, a_i in the top frame (columns)
  // explicit Runge-Kutta tableau: s stages, A strictly lower triangular (row-major), weights b
  int stages = 0;
  std::vector<double> A, b;
  // the node applied last: base rotation, body twist and spatial acceleration (base frame)
  Eigen::Matrix3d Rb;
  pin::SE3 oMb;
  pin::Motion v_base, a_base;
  // the last evaluate(): its factorisation serves the next step's first stage when that starts from the same state
  bool last_valid = false;
  VectorXd last_q, last_v, last_tau, last_a;
  std::vector<double> last_node;
  // actuated joints (the legs' prismatic joints; none while the legs are locked): joint force f_i - c_i qdot on
  // velocity act_v[i]; actuator length offset + q[act_q[i]]. forces: the f_i held over the current step
  std::vector<int> act_q, act_v;
  std::vector<double> act_offset, act_damping;
  VectorXd forces;
  // the actuators' stops (stepper_set_stops): length l past home l0 by more than stroke, or within tol of it
  std::vector<double> stop_home;
  double stop_stroke = std::numeric_limits<double>::infinity(), stop_tol = 0.0;
  // buffers bound by stepper_bind (model/compiled_stepper.py owns them)
  const double *in_q = nullptr, *in_v = nullptr, *in_forces = nullptr, *in_nodes = nullptr;
  double *out_q = nullptr, *out_v = nullptr, *out_lengths = nullptr, *out_eval = nullptr;
  int* out_flags = nullptr;
  // stepper_run's buffers (stepper_bind_run, stepper_bind_batch): the start state's copy, the plant's outputs vector and
  // where its parts go, the current batch of steps' node rows, end times and end base twists, the step's h and n
  double *run_q_start = nullptr, *run_v_start = nullptr, *run_y = nullptr;
  int y_pose_at = 0, y_base_at = 0, y_rest_at = 0, run_n = 0, run_errlen = 0;
  char* run_err = nullptr;
  const double *batch_nodes = nullptr, *batch_times = nullptr, *batch_bases = nullptr;
  double run_h = 0.0;
  // stepper_run_at: the waves and the grid evaluated here, the step's rows, the forces' staging buffer (checked, then held)
  BaseWaves waves;
  std::vector<double> wave_rows;
  const double* run_forces_in = nullptr;
  // stepper_advance's work buffers (no allocation per step)
  VectorXd adv_q, adv_v, adv_a0;
  std::vector<double> adv_lengths;
  // the reduced system of the last solve (solve()): M's blocks with their Cholesky factors (stepper_blocks.hpp), J, the
  // Schur complement's Cholesky factor, the largest gap
  double kp = 0.0, kd = 0.0;
  std::vector<MassBlock> blocks;
  Eigen::MatrixXd J, S;  // S holds its Cholesky factor after solve() (factor_blocks)
  // the closures' frame Jacobians (two per closure, 6 x nv): getFrameJacobian writes a frame's supporting joints' columns
  // only, the same ones at every call, so the others stay the zeros they were made with (no zeroing per solve)
  std::vector<Eigen::MatrixXd> closure_jacobians;
  VectorXd rhs_c, lambda, zero_v, acc, solve_rhs;
  VectorXd change_tau, change_a, change_lambda, change_rhs;  // add_acceleration_change's work vectors (no allocation a step)
  double gap = 0.0;
  // work vectors, sized by stepper_set_method (no allocation per step)
  std::vector<VectorXd> du, dv;
  VectorXd tau, tau_frame, u, vi, vel, qi, dq, dvel, qf, vf, af;
  Stepper(const pin::Model& fixed, const pin::Model& full_model) : model(fixed), full(full_model), data(fixed), full_data(full_model) {}
};

void set_error(char* err, int len, const std::string& msg) {
  if (err != nullptr && len > 0) std::snprintf(err, static_cast<size_t>(len), "%s", msg.c_str());
}

// The prescribed base at one node (mirrors model/base_nodes.py): the full model's base coordinates [p, x y z w], its
// body twist (R^T v, R^T omega) and spatial acceleration (R^T (a - omega x v), R^T alpha); the fixed model's gravity
// R^T g; the payload share's top inertia in both models.
void apply_node(Stepper& s, const double* node) {
  const Eigen::Map<const Eigen::Vector3d> p(node), lin(node + 7), omega(node + 10), acc(node + 13), alpha(node + 16);
  const Eigen::Quaterniond quat(node[3], node[4], node[5], node[6]);
  s.Rb = quat.toRotationMatrix();
  s.oMb = pin::SE3(s.Rb, p);
  const Eigen::Matrix3d Rt = s.Rb.transpose();
  s.v_base = pin::Motion(Rt * lin, Rt * omega);
  s.a_base = pin::Motion(Rt * (acc - omega.cross(lin)), Rt * alpha);
  s.qf.head<3>() = p;
  s.qf.segment<4>(3) << node[4], node[5], node[6], node[3];
  s.vf.head<6>() = s.v_base.toVector();
  s.model.gravity = pin::Motion(Rt * Eigen::Vector3d(0.0, 0.0, -s.gravity), Eigen::Vector3d::Zero());
  const pin::Inertia top = pin::Inertia::FromDynamicParameters(s.payload_bare + node[19] * s.payload_share);
  s.model.inertias[s.top_joint] = top;
  s.full.inertias[s.full_top_joint] = top;
}

// The full model's configuration and velocity at the applied node and the fixed model's (q, v).
void full_state(Stepper& s, const VectorXd& q, const VectorXd& v) {
  s.qf.tail(s.model.nq) = q;
  s.vf.tail(s.model.nv) = v;
}

// The joint forces at velocity v: the held actuator forces minus their viscous damping, zero elsewhere.
void joint_forces(const Stepper& s, const VectorXd& v, VectorXd& tau) {
  tau.setZero(s.model.nv);
  for (size_t i = 0; i < s.act_v.size(); ++i) tau[s.act_v[i]] = s.forces[static_cast<Eigen::Index>(i)] - s.act_damping[i] * v[s.act_v[i]];
}

// The closures' rows at (q, v) as pinocchio::constraintDynamics builds them for CONTACT_3D constraints in the LOCAL frame
// of their first frame (src/algorithm/constrained-dynamics.hxx): J = R_c1^T (J_c1 - J_c2) (point Jacobians, base axes)
// and J a = rhs with rhs = -acc_1 + acc_2 - Kp e_p - Kd e_v, e_p = -c1Mc2.translation, e_v = v_c1 - c1Rc2 v_c2,
// acc_k the frames' drift accelerations (zero joint accelerations) as that function forms them.
void closure_rows(Stepper& s, const VectorXd& q, const VectorXd& v) {
  pin::forwardKinematics(s.model, s.data, q, v, s.zero_v);
  pin::computeJointJacobians(s.model, s.data);
  s.gap = 0.0;
  for (size_t k = 0; k < s.constraint_models.size(); ++k) {
    const auto& cm = s.constraint_models[k];
    const pin::JointIndex j1 = cm.joint1_id, j2 = cm.joint2_id;
    const pin::SE3 oMc1 = s.data.oMi[j1] * cm.joint1_placement, oMc2 = s.data.oMi[j2] * cm.joint2_placement;
    const pin::SE3 c1Mc2 = oMc1.actInv(oMc2);
    const pin::Motion ov1 = s.data.oMi[j1].act(s.data.v[j1]), ov2 = s.data.oMi[j2].act(s.data.v[j2]);
    const pin::Motion oa1 = s.data.oMi[j1].act(s.data.a[j1]), oa2 = s.data.oMi[j2].act(s.data.a[j2]);
    const pin::Motion vc1 = oMc1.actInv(ov1), vc2 = oMc2.actInv(ov2);
    const Eigen::Vector3d e_p = -c1Mc2.translation();
    const Eigen::Vector3d e_v = vc1.linear() - c1Mc2.rotation() * vc2.linear();
    const Eigen::Vector3d acc1 = oMc1.actInv(oa1).linear() + vc1.angular().cross(vc1.linear());
    const Eigen::Vector3d p2 = oMc2.translation();
    const Eigen::Vector3d acc2 =
        oMc1.rotation().transpose() * (oa2.linear() + oa2.angular().cross(p2) + ov2.angular().cross(ov2.linear() + ov2.angular().cross(p2)));
    s.rhs_c.segment<3>(3 * static_cast<Eigen::Index>(k)) = -acc1 + acc2 - s.kp * e_p - s.kd * e_v;
    Eigen::MatrixXd &Jc1 = s.closure_jacobians[2 * k], &Jc2 = s.closure_jacobians[2 * k + 1];
    pin::getFrameJacobian(s.model, s.data, j1, cm.joint1_placement, pin::LOCAL_WORLD_ALIGNED, Jc1);
    pin::getFrameJacobian(s.model, s.data, j2, cm.joint2_placement, pin::LOCAL_WORLD_ALIGNED, Jc2);
    s.J.middleRows<3>(3 * static_cast<Eigen::Index>(k)).noalias() = oMc1.rotation().transpose() * (Jc1.topRows<3>() - Jc2.topRows<3>());
    s.gap = std::max(s.gap, c1Mc2.translation().norm());
  }
}

// pinocchio::crba (its default, local convention: src/algorithm/crba.hxx) at the q of closure_rows' forwardKinematics,
// without crba's first pass: that pass calls each joint's calc(q) and forms liMi = jointPlacements * M, which the
// kinematics pass has just done with the same calc at the same q (its calc(q, v) calls calc(q)), so the placements in
// data are already those bits; what is left is the pass's Ycrb = inertias and crba's backward pass and armature, as
// there. Mimic joints (none in this mechanism) take pinocchio::crba itself.
void mass_matrix(Stepper& s, const VectorXd& q) {
  if (!s.model.mimicking_joints.empty()) {
    pin::crba(s.model, s.data, q);
    return;
  }
  using Backward = pin::impl::CrbaLocalConventionBackwardStep<double, 0, pin::JointCollectionDefaultTpl>;
  const auto n = static_cast<pin::JointIndex>(s.model.njoints);
  for (pin::JointIndex i = 1; i < n; ++i) s.data.Ycrb[i] = s.model.inertias[i];
  for (pin::JointIndex i = n - 1; i > 0; --i) Backward::run(s.model.joints[i], s.data.joints[i], Backward::ArgsType(s.model, s.data));
  s.data.M.diagonal() += s.model.armature;
}

// Joint accelerations of M a + b = tau + J^T lambda, J a = rhs (tau_minus_b = tau - b); factors kept for acceleration_change.
const VectorXd& solve(Stepper& s, const VectorXd& q, const VectorXd& v, const VectorXd& tau_minus_b) {
  closure_rows(s, q, v);
  mass_matrix(s, q);  // the armature in (as pinocchio::crba): the Python reference's M = crba(q) has it once too
  factor_blocks(s.blocks, s.data.M, s.J, s.S);
  s.acc = tau_minus_b;
  solve_blocks(s.blocks, s.acc);
  s.lambda = s.rhs_c - s.J * s.acc;
  cholesky_solve_in_place(s.S, s.lambda);
  s.solve_rhs = s.J.transpose() * s.lambda;
  solve_blocks(s.blocks, s.solve_rhs);
  s.acc += s.solve_rhs;
  return s.acc;
}

// a0 plus the change of the accelerations of the last solve() for a change dtau (s.change_tau) of the joint forces (the
// system is affine in tau): a + M^-1 J^T dlambda with a = M^-1 dtau, dlambda = S^-1 (-J a), through solve()'s factors.
void add_acceleration_change(Stepper& s, VectorXd& a0) {
  s.change_a = s.change_tau;
  solve_blocks(s.blocks, s.change_a);
  s.change_lambda = -(s.J * s.change_a);
  cholesky_solve_in_place(s.S, s.change_lambda);
  s.change_rhs.noalias() = s.J.transpose() * s.change_lambda;
  solve_blocks(s.blocks, s.change_rhs);
  s.change_a += s.change_rhs;
  a0 += s.change_a;
}

// Joint accelerations at (node, q, v) with the held forces (joint forces left in tau).
const VectorXd& derivative(Stepper& s, const double* node, const VectorXd& q, const VectorXd& v, VectorXd& tau) {
  apply_node(s, node);
  joint_forces(s, v, tau);
  full_state(s, q, v);
  s.af.setZero();
  s.af.head<6>() = s.a_base.toVector();
  s.vi = tau - pin::rnea(s.full, s.full_data, s.qf, s.vf, s.af).tail(s.model.nv);  // tau - b
  return solve(s, q, v, s.vi);
}

// One explicit Runge-Kutta step (Munthe-Kaas on the top free-flyer) from (q, v), in place; nodes: the stages' base
// rows then the end row. a0, when given, is the derivative at the start.
void substep(Stepper& s, VectorXd& q, VectorXd& v, double h, const double* nodes, const VectorXd* a0) {
  const int st = s.stages;
  auto &du = s.du, &dv = s.dv;
  for (int i = 0; i < st; ++i) {
    s.u.setZero();
    VectorXd& vel = s.vel;
    vel = v;
    for (int k = 0; k < i; ++k) {
      const double w = s.A[i * st + k];
      if (w != 0.0) {
        s.u += (h * w) * du[k];
        vel += (h * w) * dv[k];
      }
    }
    if (i == 0 && a0 != nullptr) {
      dv[0] = *a0;
    } else {
      pin::integrate(s.model, q, s.u, s.qi);
      dv[i] = derivative(s, nodes + i * kNodeSize, s.qi, vel, s.tau);
    }
    // Munthe-Kaas: the top's body velocity is v = Jexp6(u) u'
    const Eigen::Matrix<double, 6, 6> J = pin::Jexp6(pin::Motion(s.u.segment<6>(s.top_v)));
    vel.segment<6>(s.top_v) = J.partialPivLu().solve(vel.segment<6>(s.top_v).eval());
    du[i] = vel;
  }
  s.dq.setZero();
  s.dvel.setZero();
  for (int i = 0; i < st; ++i) {
    s.dq += (h * s.b[i]) * du[i];
    s.dvel += (h * s.b[i]) * dv[i];
  }
  pin::integrate(s.model, q, s.dq, s.qi);
  q = s.qi;
  v += s.dvel;
}

// The top's world pose and world body twist from the applied node and the relative state (q, v).
void top_world(const Stepper& s, const VectorXd& q, const VectorXd& v, pin::SE3& oMt, pin::Motion& twist) {
  const Eigen::Quaterniond qr(q[s.top_q + 6], q[s.top_q + 3], q[s.top_q + 4], q[s.top_q + 5]);
  const pin::SE3 bMt(qr.normalized().toRotationMatrix(), q.segment<3>(s.top_q));
  oMt = s.oMb * bMt;
  twist = pin::Motion(v.segment<6>(s.top_v)) + bMt.actInv(s.v_base);
}

// Kinetic + gravity potential energy of the full model from the body velocities and joint placements its last rnea()
// left in full_data (what computeMechanicalEnergy computes, without its own kinematics pass). rnea() works in local
// frames: the world placements are chained here from its liMi.
double mechanical_energy(Stepper& s) {
  double kinetic = 0.0, potential = 0.0;
  const Eigen::Vector3d g(0.0, 0.0, -s.gravity);
  pin::Data& d = s.full_data;
  d.oMi[0].setIdentity();
  for (pin::JointIndex i = 1; i < static_cast<pin::JointIndex>(s.full.njoints); ++i) {
    d.oMi[i] = d.oMi[s.full.parents[i]] * d.liMi[i];
    const pin::Inertia& I = s.full.inertias[i];
    kinetic += 0.5 * I.vtiv(d.v[i]);
    potential -= I.mass() * g.dot(d.oMi[i].act(I.lever()));
  }
  return kinetic + potential;
}

// 2-norm condition number of the dimensionless J_T (rows [n_i, (R_T a_i) x n_i / lever], world angular columns:
// model.kinematics.top_jacobian; lever the anchors' mean distance from their frame's origin, model.scale: the same
// figure for a platform and its scaled copy), from the eigenvalues of J^T J (a fraction of a 6 x 6 SVD's cost;
// relative error ~ eps cond^2, 1e-14 here).
double jacobian_cond(const Stepper& s, const pin::SE3& oMt) {
  const double lever = (s.top_anchors.colwise().norm().sum() + s.base_anchors.colwise().norm().sum()) / 12.0;
  Eigen::Matrix<double, 6, 6> J;
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d w = oMt.rotation() * s.top_anchors.col(i);
    const Eigen::Vector3d n = (oMt.translation() + w - s.oMb.act(Eigen::Vector3d(s.base_anchors.col(i)))).normalized();
    J.row(i) << n.transpose(), w.cross(n).transpose() / lever;
  }
  const Eigen::Matrix<double, 6, 6> JtJ = J.transpose() * J;
  const Eigen::Matrix<double, 6, 1> ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(JtJ, Eigen::EigenvaluesOnly).eigenvalues();
  return ev[0] > 0.0 ? std::sqrt(ev[5] / ev[0]) : std::numeric_limits<double>::infinity();
}

// The solve at (node, q, v), and what outputs() needs from it into out (kOutSize numbers, world frame unless stated):
// top centre p (3), top q (4, scalar first), top centre velocity (3), top omega (3, body), base p (3), base q (4, scalar
// first), deck wrench (6: force, torque about the base origin), largest closure gap, mechanical energy, cond(J_T); then
// the actuators' lengths and rates. The factorisation is kept for the next step's first stage.
void evaluate(Stepper& s, const VectorXd& q, const VectorXd& v, const double* node, double* out) {
  s.last_q = q;
  s.last_v = v;
  s.last_node.assign(node, node + kNodeSize);
  s.last_a = derivative(s, node, q, v, s.last_tau);
  s.last_valid = s.last_a.allFinite();
  pin::SE3 oMt;
  pin::Motion twist;
  top_world(s, q, v, oMt, twist);
  const Eigen::Quaterniond qt(oMt.rotation());
  Eigen::Map<Eigen::Vector3d> top_p(out), top_v(out + 7), top_omega(out + 10), deck_force(out + 20), deck_torque(out + 23);
  top_p = oMt.translation();
  out[3] = qt.w(), out[4] = qt.x(), out[5] = qt.y(), out[6] = qt.z();
  top_v = oMt.rotation() * twist.linear();
  top_omega = twist.angular();
  std::copy(node, node + 7, out + 13);
  // the base's joint force in the full model with the solved accelerations: the world's wrench on the (massless) base
  full_state(s, q, v);
  s.af.head<6>() = s.a_base.toVector();
  s.af.tail(s.model.nv) = s.last_a;
  const VectorXd& tau_full = rnea_new_acceleration(s.full, s.full_data, s.af);  // derivative()'s rnea was at (qf, vf)
  deck_force = -(s.Rb * tau_full.segment<3>(0));
  deck_torque = -(s.Rb * tau_full.segment<3>(3));
  out[26] = s.gap;
  out[27] = mechanical_energy(s);
  out[28] = jacobian_cond(s, oMt);
  const size_t n_act = s.act_q.size();
  for (size_t i = 0; i < n_act; ++i) {
    out[kOutSize + i] = s.act_offset[i] + q[s.act_q[i]];
    out[kOutSize + n_act + i] = v[s.act_v[i]];
  }
}

// The derivative at the start of a step from (q, v, node): the last evaluate()'s when it started there (the dynamics are
// affine in tau: [0; dtau] through its kept KKT factorisation gives [-dlambda; da] exactly), else false.
bool reused_start(Stepper& s, const VectorXd& q, const VectorXd& v, const double* node, VectorXd& a0) {
  if (!(s.last_valid && q == s.last_q && v == s.last_v && std::equal(s.last_node.begin(), s.last_node.end(), node))) return false;
  joint_forces(s, v, s.tau);
  a0 = s.last_a;
  s.change_tau = s.tau - s.last_tau;
  if (!s.change_tau.isZero(0.0)) add_acceleration_change(s, a0);
  return true;
}

}  // namespace
