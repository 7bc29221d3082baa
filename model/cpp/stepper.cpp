// The compiled multibody stepper's C API (model/compiled_stepper.py loads it through ctypes): one translation unit made of
// the integration loop (stepper_loop.hpp: the Stepper, its dynamics, substeps and end-of-step evaluation), the functions
// below, and the timing harness (stepper_timing.hpp, python -m model.bench's costs inside the C++).
// Every function returns 0 on success, or -1 (-2: the state became non-finite) with a message in err; no exception
// crosses the C API.
#include "stepper_loop.hpp"

extern "C" int stepper_advance(void* handle, const double* q_in, const double* v_in, const double* forces, double h, int n,
                               const double* nodes, double* q_out, double* v_out, double* lengths_out, double* out, int* flags_out,
                               char* err, int errlen);

namespace {

// One step of stepper_run or stepper_run_at: its node rows, its end's time and the base's twist and acceleration there.
int run_step(Stepper* s, const double* nodes, double t_end, const double* base) {
  const int nq = s->model.nq, nv = s->model.nv, n_out = kOutSize + 2 * static_cast<int>(s->act_q.size());
  std::copy(s->in_q, s->in_q + nq, s->run_q_start);
  std::copy(s->in_v, s->in_v + nv, s->run_v_start);
  const int status = stepper_advance(s, s->in_q, s->in_v, s->in_forces, s->run_h, s->run_n, nodes, s->out_q, s->out_v, s->out_lengths,
                                     s->out_eval, s->out_flags, s->run_err, s->run_errlen);
  if (status != 0) return status;
  double* y = s->run_y;
  y[0] = t_end;
  std::copy(s->out_eval, s->out_eval + 20, y + s->y_pose_at);  // top p, q, v, omega, base p, q
  std::copy(base, base + 12, y + s->y_base_at);
  std::copy(s->out_eval + 20, s->out_eval + n_out, y + s->y_rest_at);
  return *s->out_flags;
}

}  // namespace

extern "C" {

// fixed_text, full_text: the two models (Pinocchio's text serialisation); the full model's joints after its first (the
// base) are the fixed model's, in the same order. Closures: n_closures pairs of joints of the fixed model and their
// placements (xyz, quaternion x y z w each). top_joint: the top's joint in the fixed model (the full one's is top_joint + 1).
__attribute__((visibility("default"))) void* stepper_create(const char* fixed_text, const char* full_text, int n_closures, const long* joints,
                                                            const double* placements, double kp, double kd, long top_joint, double gravity,
                                                            const double* payload, const double* anchors, char* err, int errlen) {
  try {
    pin::Model fixed, full;
    fixed.loadFromString(std::string(fixed_text));
    full.loadFromString(std::string(full_text));
    if (full.nv != fixed.nv + 6 || full.nq != fixed.nq + 7) throw std::runtime_error("the full model is not the fixed one below a free-flyer");
    auto s = std::make_unique<Stepper>(fixed, full);  // freed if anything below throws
    s->top_joint = static_cast<int>(top_joint);
    s->full_top_joint = static_cast<int>(top_joint) + 1;
    s->top_q = fixed.idx_qs[top_joint];
    s->top_v = fixed.idx_vs[top_joint];
    s->gravity = gravity;
    for (int i = 0; i < 10; ++i) {
      s->payload_bare[i] = payload[i];
      s->payload_share[i] = payload[10 + i];
    }
    s->base_anchors = Eigen::Map<const Eigen::Matrix<double, 3, 6>>(anchors);
    s->top_anchors = Eigen::Map<const Eigen::Matrix<double, 3, 6>>(anchors + 18);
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
    s->kp = kp;
    s->kd = kd;
    const int rows = 3 * n_closures, nv = fixed.nv;
    std::vector<std::pair<int, int>> closure_joints;
    for (const auto& cm : s->constraint_models) closure_joints.emplace_back(static_cast<int>(cm.joint1_id), static_cast<int>(cm.joint2_id));
    s->blocks = mass_blocks(std::vector<int>(fixed.parents.begin(), fixed.parents.end()), fixed.idx_vs, fixed.nvs, closure_joints, 3,
                            !fixed.mimicking_joints.empty());  // a mimic joint may couple two branches (as mass_matrix, crba itself)
    s->J.setZero(rows, nv);
    s->S.setZero(rows, rows);
    s->closure_jacobians.assign(2 * static_cast<size_t>(n_closures), Eigen::MatrixXd::Zero(6, nv));
    s->rhs_c.setZero(rows);
    s->lambda.setZero(rows);
    s->zero_v.setZero(nv);
    s->acc.setZero(nv);
    s->solve_rhs.setZero(nv);
    for (VectorXd* x : {&s->change_tau, &s->change_a, &s->change_rhs}) x->setZero(nv);
    s->change_lambda.setZero(rows);
    s->qf = pin::neutral(s->full);
    s->vf.setZero(full.nv);
    s->af.setZero(full.nv);
    return s.release();
  } catch (const std::exception& e) {
    set_error(err, errlen, std::string("building the compiled stepper failed: ") + e.what());
    return nullptr;
  }
}

__attribute__((visibility("default"))) void stepper_destroy(void* handle) { delete static_cast<Stepper*>(handle); }

// The explicit Runge-Kutta tableau (model/integrators.py: Tableau): A (stages x stages, row-major, strictly lower
// triangular) and b; the nodes c are the caller's (they place the base rows).
__attribute__((visibility("default"))) int stepper_set_method(void* handle, int stages, const double* A, const double* b) {
  auto* s = static_cast<Stepper*>(handle);
  s->stages = stages;
  s->A.assign(A, A + stages * stages);
  s->b.assign(b, b + stages);
  const int nv = s->model.nv, nq = s->model.nq;
  s->du.assign(stages, VectorXd::Zero(nv));
  s->dv.assign(stages, VectorXd::Zero(nv));
  for (VectorXd* x : {&s->tau, &s->tau_frame, &s->u, &s->vi, &s->vel, &s->dq, &s->dvel}) x->setZero(nv);
  s->qi.setZero(nq);
  s->last_valid = false;
  return 0;
}

// The actuated joints: configuration and velocity indices, length offsets and viscous damping, n of each.
__attribute__((visibility("default"))) int stepper_set_actuators(void* handle, int n, const long* q_idx, const long* v_idx,
                                                                 const double* offset, const double* damping) {
  auto* s = static_cast<Stepper*>(handle);
  s->act_q.assign(q_idx, q_idx + n);
  s->act_v.assign(v_idx, v_idx + n);
  s->act_offset.assign(offset, offset + n);
  s->act_damping.assign(damping, damping + n);
  s->forces.setZero(n);
  s->last_valid = false;
  return 0;
}

__attribute__((visibility("default"))) int stepper_dimensions(void* handle, int* nq, int* nv, int* n_rows, int* n_out) {
  auto* s = static_cast<Stepper*>(handle);
  *nq = s->model.nq;
  *nv = s->model.nv;
  *n_rows = 3 * static_cast<int>(s->constraint_models.size());  // the 3D closures
  *n_out = kOutSize + 2 * static_cast<int>(s->act_q.size());
  return 0;
}

// evaluate() at (node, q, v) with the actuator forces (one per actuator).
__attribute__((visibility("default"))) int stepper_evaluate(void* handle, const double* q_in, const double* v_in, const double* forces,
                                                            const double* node, double* out, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  try {
    const int nq = s->model.nq, nv = s->model.nv;
    s->forces = Eigen::Map<const VectorXd>(forces, s->forces.size());
    evaluate(*s, Eigen::Map<const VectorXd>(q_in, nq), Eigen::Map<const VectorXd>(v_in, nv), node, out);
    return 0;
  } catch (const std::exception& e) {
    s->last_valid = false;
    set_error(err, errlen, std::string("constrained dynamics failed: ") + e.what());
    return -1;
  }
}

// One communication step with the actuator forces held: n substeps of length h from (q, v), then evaluate() at the
// end (the next outputs(), whose solve the next step's first stage reuses). nodes: per substep, the base rows of its
// stages then its end row. q_out, v_out: the end state; lengths_out: the actuator lengths after each substep (n x
// actuators, for the end stops); flags_out (if not null): 1 when an actuator passed its stop after some substep, 2 when
// one came within the tolerance of it (stepper_set_stops). On -2 (a non-finite state) nothing is written and the caller
// keeps its state.
__attribute__((visibility("default"))) int stepper_advance(void* handle, const double* q_in, const double* v_in, const double* forces,
                                                           double h, int n, const double* nodes, double* q_out, double* v_out,
                                                           double* lengths_out, double* out, int* flags_out, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  try {
    const int nq = s->model.nq, nv = s->model.nv, rows = (s->stages + 1) * kNodeSize;
    const size_t n_act = s->act_q.size();
    VectorXd &q = s->adv_q, &v = s->adv_v, &a0 = s->adv_a0;  // copies of the inputs (q_in may be q_out)
    q = Eigen::Map<const VectorXd>(q_in, nq);
    v = Eigen::Map<const VectorXd>(v_in, nv);
    s->forces = Eigen::Map<const VectorXd>(forces, static_cast<Eigen::Index>(n_act));
    std::vector<double>& lengths = s->adv_lengths;
    lengths.resize(n * n_act);  // every entry written below
    int flags = 0;  // 1: an actuator past its stop after some substep; 2: one within stop_tol of it
    for (int k = 0; k < n; ++k) {
      const double* block = nodes + k * rows;
      const bool reuse = k == 0 && reused_start(*s, q, v, block, a0);
      s->last_valid = false;  // the stages below overwrite the factorisation
      substep(*s, q, v, h, block, reuse ? &a0 : nullptr);
      if (!q.allFinite() || !v.allFinite()) {
        set_error(err, errlen, "the integration produced a non-finite state (leg forces or substep too large?)");
        return -2;
      }
      for (size_t i = 0; i < n_act; ++i) {
        const double length = s->act_offset[i] + q[s->act_q[i]];
        lengths[k * n_act + i] = length;
        if (i < s->stop_home.size()) {
          const double dl = std::abs(length - s->stop_home[i]);
          if (dl > s->stop_stroke) flags |= 1;
          if (dl >= s->stop_stroke - s->stop_tol) flags |= 2;
        }
      }
    }
    if (flags_out != nullptr) *flags_out = flags;
    Eigen::Map<VectorXd>(q_out, nq) = q;
    Eigen::Map<VectorXd>(v_out, nv) = v;
    std::copy(lengths.begin(), lengths.end(), lengths_out);
    evaluate(*s, q, v, nodes + n * rows - kNodeSize, out);
    return 0;
  } catch (const std::exception& e) {
    s->last_valid = false;
    set_error(err, errlen, std::string("constrained dynamics failed: ") + e.what());
    return -1;
  }
}

// The actuators' stops for stepper_advance's flags: actuator i is past its stop when |length - home[i]| > stroke, on it
// when |length - home[i]| >= stroke - tol (model/end_stops.py, model/plant.py: EndStopMonitor).
__attribute__((visibility("default"))) int stepper_set_stops(void* handle, int n, const double* home, double stroke, double tol) {
  auto* s = static_cast<Stepper*>(handle);
  s->stop_home.assign(home, home + n);
  s->stop_stroke = stroke;
  s->stop_tol = tol;
  return 0;
}

// The caller's buffers for stepper_step and stepper_eval (their sizes: stepper_dimensions; nodes: n substeps' rows).
__attribute__((visibility("default"))) int stepper_bind(void* handle, const double* q_in, const double* v_in, const double* forces,
                                                        const double* nodes, double* q_out, double* v_out, double* lengths_out,
                                                        double* out, int* flags) {
  auto* s = static_cast<Stepper*>(handle);
  s->in_q = q_in, s->in_v = v_in, s->in_forces = forces, s->in_nodes = nodes;
  s->out_q = q_out, s->out_v = v_out, s->out_lengths = lengths_out, s->out_eval = out, s->out_flags = flags;
  return 0;
}

// stepper_advance on the bound buffers (one call with three arguments: ctypes converts each argument of every call).
__attribute__((visibility("default"))) int stepper_step(void* handle, double h, int n, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  return stepper_advance(handle, s->in_q, s->in_v, s->in_forces, h, n, s->in_nodes, s->out_q, s->out_v, s->out_lengths, s->out_eval,
                         s->out_flags, err, errlen);
}

// stepper_evaluate on the bound buffers (the node: the first row of the bound nodes).
__attribute__((visibility("default"))) int stepper_eval(void* handle, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  return stepper_evaluate(handle, s->in_q, s->in_v, s->in_forces, s->in_nodes, s->out_eval, err, errlen);
}

// stepper_run's buffers, bound once: the start state's copy (q, v: what a step started from, for a caller that redoes it),
// the plant's outputs vector y and where the evaluation's poses, the base's twist and acceleration and the evaluation's
// rest (wrench to the actuators' rates) go in it (model/signals.py: PLANT_FIELDS), the forces' staging buffer of
// stepper_run_at, the error message's buffer.
__attribute__((visibility("default"))) int stepper_bind_run(void* handle, double* q_start, double* v_start, double* y, int pose_at,
                                                            int base_at, int rest_at, const double* forces_in, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  s->run_q_start = q_start, s->run_v_start = v_start, s->run_y = y, s->run_forces_in = forces_in;
  s->y_pose_at = pose_at, s->y_base_at = base_at, s->y_rest_at = rest_at;
  s->run_err = err, s->run_errlen = errlen;
  return 0;
}

// A batch of steps for stepper_run: per step, its node rows (n substeps of length h, as stepper_advance reads them), its
// end's time and the base's twist and acceleration there (12 numbers, model/base_nodes.py: base_part), the caller's.
__attribute__((visibility("default"))) int stepper_bind_batch(void* handle, const double* nodes, const double* times, const double* bases,
                                                              double h, int n) {
  auto* s = static_cast<Stepper*>(handle);
  s->batch_nodes = nodes, s->batch_times = times, s->batch_bases = bases;
  s->run_h = h, s->run_n = n;
  return 0;
}

// Step i of the bound batch with the state kept in place (the bound q and v buffers are its input and its output, the
// state it started from copied aside first) and the plant's outputs vector filled at its end (its time, the end
// evaluation's parts and the base's; the end stops' part is the caller's). Returns the stop flags (>= 0) or
// stepper_advance's error status (< 0: the bound state then holds the start state or, on -1, possibly the end's).
__attribute__((visibility("default"))) int stepper_run(void* handle, int i) {
  auto* s = static_cast<Stepper*>(handle);
  const double* nodes = s->batch_nodes + static_cast<size_t>(i) * s->run_n * (s->stages + 1) * kNodeSize;
  return run_step(s, nodes, s->batch_times[i], s->batch_bases + 12 * static_cast<size_t>(i));
}

// The paper's waves for stepper_run_at, evaluated here (stepper_base.hpp): waves, size numbers as
// model/base_motion.py: PaperWaves.compiled_parameters lays them out; the payload's share (payload 0: none, 1: all of it,
// 2: ramped over payload_ramp); the grid t0 + (k + f) H with the fractions f of its node rows (model/base_nodes.py:
// NodeGrid.fractions, n substeps of h = H / n). size 0 unbinds them.
__attribute__((visibility("default"))) int stepper_bind_waves(void* handle, const double* waves, int size, int payload, double payload_ramp,
                                                              double t0, double H, int n, const double* fractions, int n_fractions,
                                                              char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  BaseWaves& w = s->waves;
  w = BaseWaves();
  if (size == 0) return 0;
  if (size < 21 || (size - 21) % 4 != 0 || n_fractions != n * (s->stages + 1) || payload < 0 || payload > 2) {
    set_error(err, errlen, "stepper_bind_waves: the waves' parameters or the grid's fractions have the wrong size");
    return -1;
  }
  w.start = waves[0], w.ramp = waves[1], w.ramp_sq = waves[2], w.k0 = waves[3], w.rate = waves[4], w.half_rate = waves[5];
  std::copy(waves + 6, waves + 9, w.offset);
  std::copy(waves + 9, waves + 15, w.amp);
  std::copy(waves + 15, waves + 21, w.omega);
  for (int i = 21; i < size; i += 4) {
    w.tone_axis.push_back(static_cast<int>(waves[i]));
    w.tone_amp.push_back(waves[i + 1]);
    w.tone_omega.push_back(waves[i + 2]);
    w.tone_omega_rate.push_back(waves[i + 3]);
  }
  w.payload = payload, w.payload_ramp = payload_ramp;
  w.t0 = t0, w.H = H;
  w.fractions.assign(fractions, fractions + n_fractions);
  s->wave_rows.assign(static_cast<size_t>(n_fractions) * kNodeSize, 0.0);
  s->run_h = H / n, s->run_n = n;
  w.bound = true;
  return 0;
}

// The node rows of step k of the bound waves' grid and its end time (for a check against the Python evaluation).
__attribute__((visibility("default"))) double stepper_wave_rows(void* handle, long k, double* rows, double* base) {
  auto* s = static_cast<Stepper*>(handle);
  const double t_end = wave_step_rows(s->waves, k, rows);
  base_part(rows + s->waves.fractions.size() * kNodeSize - kNodeSize, base);
  return t_end;
}

// Step k of the bound waves' grid, as stepper_run with the base evaluated here, the held forces first taken from the
// staging buffer (stepper_bind_run) when all are finite: else -3, and nothing changed.
__attribute__((visibility("default"))) int stepper_run_at(void* handle, long k) {
  auto* s = static_cast<Stepper*>(handle);
  if (!s->waves.bound) {
    set_error(s->run_err, s->run_errlen, "stepper_run_at: no waves bound (stepper_bind_waves)");
    return -1;
  }
  const size_t n_act = s->act_q.size();
  for (size_t i = 0; i < n_act; ++i) {
    if (!std::isfinite(s->run_forces_in[i])) {
      set_error(s->run_err, s->run_errlen, "non-finite leg force(s)");
      return -3;
    }
  }
  std::copy(s->run_forces_in, s->run_forces_in + n_act, const_cast<double*>(s->in_forces));  // the caller's writable buffer
  double* rows = s->wave_rows.data();
  const double t_end = wave_step_rows(s->waves, k, rows);
  double base[12];
  base_part(rows + s->wave_rows.size() - kNodeSize, base);
  return run_step(s, rows, t_end, base);
}

// The blocks of M that the stepper of a tree solves by (stepper_blocks.hpp: mass_blocks), for a check of their layout:
// n_joints joints' parents, first velocity indices and velocity counts (joint 0 the universe), n_closures pairs of
// joints. Writes per block its start, size, number of rows and those rows into out (at most max_out numbers); returns
// the numbers written, or -1 when out is too short.
__attribute__((visibility("default"))) int stepper_mass_blocks(int n_joints, const long* parents, const long* idx_v, const long* nv,
                                                               int n_closures, const long* joints, long* out, int max_out) {
  std::vector<std::pair<int, int>> closure_joints;
  for (int k = 0; k < n_closures; ++k) closure_joints.emplace_back(static_cast<int>(joints[2 * k]), static_cast<int>(joints[2 * k + 1]));
  const auto blocks = mass_blocks(std::vector<int>(parents, parents + n_joints), std::vector<int>(idx_v, idx_v + n_joints),
                                  std::vector<int>(nv, nv + n_joints), closure_joints, 3);
  int at = 0;
  for (const MassBlock& b : blocks) {
    if (at + 3 + static_cast<int>(b.rows.size()) > max_out) return -1;
    out[at++] = static_cast<long>(b.start), out[at++] = static_cast<long>(b.size), out[at++] = static_cast<long>(b.rows.size());
    for (const Eigen::Index r : b.rows) out[at++] = static_cast<long>(r);
  }
  return at;
}

}  // extern "C"

#include "stepper_timing.hpp"
