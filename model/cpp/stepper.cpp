// The multibody plant's integration loop in C++: the same Runge-Kutta (Munthe-Kaas on the top
// free-flyer) stages, prescribed base and Baumgarte closures as model/multibody.py, around the
// same pinocchio::constraintDynamics, without Python's per-call cost between the solves.
//
// Python (model/compiled_stepper.py) builds the Pinocchio model, serialises it to text and
// passes it here with the constraint definitions; nothing of the mechanism is rebuilt on this
// side. The base's motion is evaluated in Python and passed as one row per Runge-Kutta node:
//   p[3], q[4] (scalar first), v[3], omega[3], a[3], alpha[3] (world), payload share k   (20 numbers)
// Every function returns 0 on success, or -1 (-2: the state became non-finite) with a message in err; no exception
// crosses the C API.
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/SVD>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Eigen::VectorXd;

namespace {

constexpr int kNodeSize = 20;
using ConstraintModels = std::vector<pin::RigidConstraintModel>;
using ConstraintDatas = std::vector<pin::RigidConstraintData>;

struct Stepper {
  pin::Model model;
  pin::Data data;
  ConstraintModels constraint_models;
  ConstraintDatas constraint_datas;
  pin::ProximalSettings settings;  // defaults: mu = 0, one iteration = the exact KKT solve
  int base_q = 0, base_v = 0, top_q = 0, top_v = 0, top_joint = 0;
  Eigen::Matrix<double, 10, 1> payload_bare, payload_share;
  Eigen::Matrix<double, 3, 6> base_anchors, top_anchors;  // b_i in the base frame, a_i in the top frame (columns)
  // explicit Runge-Kutta tableau (s stages, A strictly lower triangular, row-major), or semi-implicit Euler
  int stages = 0;
  bool euler = false;
  std::vector<double> A, b;
  // the last evaluate(): its factorisation serves the next step's first stage when that starts from the same state
  bool last_valid = false;
  VectorXd last_q, last_v, last_tau, last_a;
  std::vector<double> last_node;
  explicit Stepper(const pin::Model& m) : model(m), data(m) {}
};

void set_error(char* err, int len, const std::string& msg) {
  if (err != nullptr && len > 0) std::snprintf(err, static_cast<size_t>(len), "%s", msg.c_str());
}

// The prescribed base at one node, in the base free-flyer's terms (mirrors _BaseState in model/multibody.py):
// configuration [p, x y z w], body twist (R^T v, R^T omega), and the 6D LOCAL constraint's spatial acceleration
// (R^T (a - omega x v), R^T alpha).
void apply_node(Stepper& s, const double* node, VectorXd& q, VectorXd& v) {
  const Eigen::Map<const Eigen::Vector3d> p(node), lin(node + 7), omega(node + 10), acc(node + 13), alpha(node + 16);
  const Eigen::Quaterniond quat(node[3], node[4], node[5], node[6]);
  const Eigen::Matrix3d Rt = quat.toRotationMatrix().transpose();
  q.segment<3>(s.base_q) = p;
  q.segment<4>(s.base_q + 3) << node[4], node[5], node[6], node[3];
  v.segment<3>(s.base_v) = Rt * lin;
  v.segment<3>(s.base_v + 3) = Rt * omega;
  const Eigen::Vector3d spatial = acc - omega.cross(lin);
  s.constraint_datas[0].contact_acceleration_desired = pin::Motion(Rt * spatial, Rt * alpha);
  s.model.inertias[s.top_joint] = pin::Inertia::FromDynamicParameters(s.payload_bare + node[19] * s.payload_share);
}

// Joint accelerations at (node, q, v) with joint forces embedded - damping .* v; writes the base into q and v.
// Plain VectorXd arguments: the types libpinocchio_default instantiates (an Eigen::Ref would compile a slower local copy).
const VectorXd& derivative(Stepper& s, const double* node, VectorXd& q, VectorXd& v,
                           const VectorXd& embedded, const VectorXd& damping, VectorXd& tau) {
  apply_node(s, node, q, v);
  tau = embedded - damping.cwiseProduct(v);
  return pin::constraintDynamics(s.model, s.data, q, v, tau, s.constraint_models, s.constraint_datas, s.settings);
}

bool same_start(const Stepper& s, const VectorXd& q, const VectorXd& v, const double* node) {
  return s.last_valid && q == s.last_q && v == s.last_v && std::equal(s.last_node.begin(), s.last_node.end(), node);
}

// One explicit Runge-Kutta (Munthe-Kaas on the top free-flyer) or semi-implicit Euler step from (q, v);
// nodes: the stages' base rows then the end row. a0, when given, is the derivative at the start.
void substep(Stepper& s, VectorXd& q, VectorXd& v, double h, const double* nodes, const VectorXd& embedded,
             const VectorXd& damping, const VectorXd* a0) {
  const int nv = s.model.nv, st = s.stages;
  VectorXd tau(nv);
  std::vector<VectorXd> du(st, VectorXd(nv)), dv(st, VectorXd(nv));
  du[0] = v;
  dv[0] = a0 != nullptr ? *a0 : derivative(s, nodes, q, du[0], embedded, damping, tau);
  const double* end = nodes + (s.euler ? 1 : st) * kNodeSize;
  if (s.euler) {
    v += h * dv[0];
    VectorXd q1(s.model.nq);
    pin::integrate(s.model, q, h * v, q1);
    q = q1;
    apply_node(s, end, q, v);
    return;
  }
  VectorXd u(nv), qi(s.model.nq);
  for (int i = 1; i < st; ++i) {
    u.setZero();
    VectorXd vi = v;
    for (int k = 0; k < i; ++k) {
      const double w = s.A[i * st + k];
      if (w != 0.0) {
        u += (h * w) * du[k];
        vi += (h * w) * dv[k];
      }
    }
    pin::integrate(s.model, q, u, qi);
    dv[i] = derivative(s, nodes + i * kNodeSize, qi, vi, embedded, damping, tau);
    // Munthe-Kaas: the top's body velocity is v = Jexp6(u) u'
    const Eigen::Matrix<double, 6, 6> J = pin::Jexp6(pin::Motion(u.segment<6>(s.top_v)));
    vi.segment<6>(s.top_v) = J.partialPivLu().solve(vi.segment<6>(s.top_v).eval());
    du[i] = vi;
  }
  VectorXd dq = VectorXd::Zero(nv), dvel = VectorXd::Zero(nv);
  for (int i = 0; i < st; ++i) {
    dq += (h * s.b[i]) * du[i];
    dvel += (h * s.b[i]) * dv[i];
  }
  pin::integrate(s.model, q, dq, qi);
  q = qi;
  v += dvel;
  apply_node(s, end, q, v);
}

}  // namespace

extern "C" {

__attribute__((visibility("default"))) void* stepper_create(const char* model_text, int n_closures, const long* joints,
                                                            const double* placements, double kp, double kd, long base_joint,
                                                            long top_joint, const double* payload, const double* anchors,
                                                            char* err, int errlen) {
  try {
    pin::Model model;
    model.loadFromString(std::string(model_text));
    auto s = std::make_unique<Stepper>(model);  // freed if anything below throws
    s->top_joint = static_cast<int>(top_joint);
    s->base_q = model.idx_qs[base_joint];
    s->base_v = model.idx_vs[base_joint];
    s->top_q = model.idx_qs[top_joint];
    s->top_v = model.idx_vs[top_joint];
    for (int i = 0; i < 10; ++i) {
      s->payload_bare[i] = payload[i];
      s->payload_share[i] = payload[10 + i];
    }
    s->base_anchors = Eigen::Map<const Eigen::Matrix<double, 3, 6>>(anchors);
    s->top_anchors = Eigen::Map<const Eigen::Matrix<double, 3, 6>>(anchors + 18);
    s->constraint_models.push_back(pin::RigidConstraintModel(pin::CONTACT_6D, s->model, static_cast<pin::JointIndex>(base_joint),
                                                             pin::SE3::Identity(), 0, pin::SE3::Identity(), pin::LOCAL));
    const pin::RigidConstraintModel::BaumgarteCorrectorParameters corrector(kp, kd);
    for (int i = 0; i < n_closures; ++i) {
      const double* m = placements + 14 * i;  // two placements: xyz, quaternion x y z w
      const pin::SE3 M1(Eigen::Quaterniond(m[6], m[3], m[4], m[5]).toRotationMatrix(), Eigen::Vector3d(m[0], m[1], m[2]));
      const pin::SE3 M2(Eigen::Quaterniond(m[13], m[10], m[11], m[12]).toRotationMatrix(), Eigen::Vector3d(m[7], m[8], m[9]));
      pin::RigidConstraintModel cm(pin::CONTACT_3D, s->model, static_cast<pin::JointIndex>(joints[2 * i]), M1,
                                   static_cast<pin::JointIndex>(joints[2 * i + 1]), M2, pin::LOCAL);
      cm.setBaumgarteCorrectorParameters(corrector);
      s->constraint_models.push_back(cm);
    }
    for (const auto& cm : s->constraint_models) s->constraint_datas.push_back(pin::RigidConstraintData(cm));
    pin::initConstraintDynamics(s->model, s->data, s->constraint_models, s->constraint_datas);
    return s.release();
  } catch (const std::exception& e) {
    set_error(err, errlen, std::string("building the compiled stepper failed: ") + e.what());
    return nullptr;
  }
}

__attribute__((visibility("default"))) void stepper_destroy(void* handle) { delete static_cast<Stepper*>(handle); }

__attribute__((visibility("default"))) int stepper_set_method(void* handle, int stages, const double* A, const double* b, int euler) {
  auto* s = static_cast<Stepper*>(handle);
  s->euler = euler != 0;
  s->stages = s->euler ? 1 : stages;
  s->A.assign(A, A + stages * stages);
  s->b.assign(b, b + stages);
  return 0;
}

__attribute__((visibility("default"))) int stepper_dimensions(void* handle, int* nq, int* nv, int* n_rows) {
  auto* s = static_cast<Stepper*>(handle);
  *nq = s->model.nq;
  *nv = s->model.nv;
  *n_rows = 6 + 3 * static_cast<int>(s->constraint_models.size() - 1);  // the base's 6D row block, then 3D closures
  return 0;
}

// 2-norm condition number of J_T (rows [n_i, (R_T a_i) x n_i], world angular columns: model.kinematics.top_jacobian).
double jacobian_cond(const Stepper& s, const double* node, const VectorXd& q) {
  const Eigen::Quaterniond qb(node[3], node[4], node[5], node[6]);
  const Eigen::Quaterniond qt(q[s.top_q + 6], q[s.top_q + 3], q[s.top_q + 4], q[s.top_q + 5]);
  const Eigen::Vector3d pb(node[0], node[1], node[2]), pt = q.segment<3>(s.top_q);
  const Eigen::Matrix3d Rb = qb.toRotationMatrix(), Rt = qt.normalized().toRotationMatrix();
  Eigen::Matrix<double, 6, 6> J;
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d w = Rt * s.top_anchors.col(i);
    const Eigen::Vector3d n = (pt + w - pb - Rb * s.base_anchors.col(i)).normalized();
    J.row(i) << n.transpose(), w.cross(n).transpose();
  }
  const Eigen::Matrix<double, 6, 1> sv = Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>>(J).singularValues();
  return sv[5] > 0.0 ? sv[0] / sv[5] : std::numeric_limits<double>::infinity();
}

// Accelerations at (node, q, v) and what outputs() needs from the same solve: out = [deck wrench (6: force, torque about
// the base origin, world), largest closure gap, mechanical energy, cond(J_T), world velocity of the top centre (3)].
// The deck wrench is minus the base's 6D constraint force (the base body is massless: model/multibody.py).
// The factorisation is kept for the next step's first stage.
__attribute__((visibility("default"))) int stepper_evaluate(void* handle, const double* q_in, const double* v_in, const double* embedded_in,
                                                            const double* damping_in, const double* node, double* a_out, double* out,
                                                            char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  try {
    const int nq = s->model.nq, nv = s->model.nv;
    VectorXd q = Eigen::Map<const VectorXd>(q_in, nq), v = Eigen::Map<const VectorXd>(v_in, nv);
    const VectorXd embedded = Eigen::Map<const VectorXd>(embedded_in, nv), damping = Eigen::Map<const VectorXd>(damping_in, nv);
    s->last_q = q;
    s->last_v = v;
    s->last_node.assign(node, node + kNodeSize);
    s->last_a = derivative(*s, node, q, v, embedded, damping, s->last_tau);
    s->last_valid = s->last_a.allFinite();
    Eigen::Map<VectorXd>(a_out, nv) = s->last_a;
    const Eigen::Matrix3d Rb = Eigen::Quaterniond(node[3], node[4], node[5], node[6]).toRotationMatrix();
    Eigen::Map<Eigen::Vector3d> deck_force(out), deck_torque(out + 3), top_velocity(out + 9);
    deck_force = -(Rb * s->data.lambda_c.segment<3>(0));
    deck_torque = -(Rb * s->data.lambda_c.segment<3>(3));
    double gap = 0.0;
    for (size_t k = 1; k < s->constraint_datas.size(); ++k) gap = std::max(gap, s->constraint_datas[k].c1Mc2.translation().norm());
    out[6] = gap;
    out[7] = pin::computeMechanicalEnergy(s->model, s->data, q, v);
    out[8] = jacobian_cond(*s, node, q);
    const Eigen::Quaterniond qt(q[s->top_q + 6], q[s->top_q + 3], q[s->top_q + 4], q[s->top_q + 5]);
    top_velocity = qt.normalized().toRotationMatrix() * v.segment<3>(s->top_v);
    return 0;
  } catch (const std::exception& e) {
    s->last_valid = false;
    set_error(err, errlen, std::string("constrained dynamics failed: ") + e.what());
    return -1;
  }
}

// One substep of length h from (q, v), in place. nodes: the base rows of its stages, then the end row. The first
// stage reuses the last evaluate() when that started from this state and node.
__attribute__((visibility("default"))) int stepper_step(void* handle, double* q_io, double* v_io, const double* embedded_in,
                                                        const double* damping_in, double h, const double* nodes, char* err,
                                                        int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  try {
    const int nq = s->model.nq, nv = s->model.nv;
    Eigen::Map<VectorXd> q_map(q_io, nq), v_map(v_io, nv);
    VectorXd q = q_map, v = v_map;
    const VectorXd embedded = Eigen::Map<const VectorXd>(embedded_in, nv), damping = Eigen::Map<const VectorXd>(damping_in, nv);
    VectorXd a0;
    const bool reuse = same_start(*s, q, v, nodes);
    s->last_valid = false;  // the stages below overwrite the factorisation
    if (reuse) {
      // the dynamics are affine in tau: [0; dtau] through the kept KKT factorisation gives [-dlambda; da] exactly
      const VectorXd tau = embedded - damping.cwiseProduct(v);
      const int rows = static_cast<int>(s->data.lambda_c.size());
      VectorXd rhs = VectorXd::Zero(rows + nv);
      rhs.tail(nv) = tau - s->last_tau;
      a0 = s->last_a;
      if (!rhs.isZero(0.0)) {
        s->data.constraint_chol.solveInPlace(rhs);
        a0 += rhs.tail(nv);
      }
    }
    substep(*s, q, v, h, nodes, embedded, damping, reuse ? &a0 : nullptr);
    if (!q.allFinite() || !v.allFinite()) {
      set_error(err, errlen, "the integration produced a non-finite state (leg forces or substep too large?)");
      return -2;
    }
    q_map = q;
    v_map = v;
    return 0;
  } catch (const std::exception& e) {
    set_error(err, errlen, std::string("constrained dynamics failed: ") + e.what());
    return -1;
  }
}

}  // extern "C"
