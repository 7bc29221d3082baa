// The timing harness of the compiled stepper (stepper_time_parts, read by python -m model.bench): the cost of the pieces
// of a dynamics evaluation, the Python reference's route to it among them. Part of the translation unit stepper.cpp
// (included at its end: it times the loop's internal functions, which stay internal).
#pragma once

#include <time.h>  // clock_gettime: the thread's CPU time (POSIX)

namespace {

// The moving base frame's generalised force on the fixed model: rnea_full([q_B; q], [v_B; v], [a_B; 0])_r - rnea_fixed(q, v, 0).
void frame_force(Stepper& s, const VectorXd& q, const VectorXd& v) {
  full_state(s, q, v);
  s.af.setZero();
  s.af.head<6>() = s.a_base.toVector();
  const int nv = s.model.nv;
  s.tau_frame = pin::rnea(s.full, s.full_data, s.qf, s.vf, s.af).tail(nv);
  s.tau_frame -= pin::nonLinearEffects(s.model, s.data, q, v);
}

// The Python reference's route for the same accelerations (model/mechanism.py: rnea_fixed and constraintDynamics), timed
// by stepper_time_parts only.
const VectorXd& reference_derivative(Stepper& s, const double* node, const VectorXd& q, const VectorXd& v, VectorXd& tau) {
  apply_node(s, node);
  joint_forces(s, v, tau);
  frame_force(s, q, v);
  s.vi = tau - s.tau_frame;
  return pin::constraintDynamics(s.model, s.data, q, v, s.vi, s.constraint_models, s.constraint_datas, s.settings);
}

}  // namespace

extern "C" {

// The cost of the pieces of one dynamics evaluation at the bound (q, v, forces, first node), in nanoseconds of CPU time
// per call, best of 5 runs of `repeat` calls: [0] pinocchio::constraintDynamics alone, [1] rnea_full and rnea_fixed (the moving frame's
// force), [2] the Python reference's route for one derivative (both, with the node and the joint forces), [3] the
// derivative this loop uses (rnea_full and the reduced system by hand), [4] evaluate(), [5] one substep of the tableau.
__attribute__((visibility("default"))) int stepper_time_parts(void* handle, int repeat, double* ns, char* err, int errlen) {
  auto* s = static_cast<Stepper*>(handle);
  try {
    // CPU time of this thread, as python -m model.bench times the C++ call (process time): on a shared machine the other
    // jobs' turns on the core then count much less than in wall time
    auto cpu_ns = []() {
      timespec ts{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
      return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
    };
    const int nq = s->model.nq, nv = s->model.nv;
    const VectorXd q = Eigen::Map<const VectorXd>(s->in_q, nq), v = Eigen::Map<const VectorXd>(s->in_v, nv);
    s->forces = Eigen::Map<const VectorXd>(s->in_forces, static_cast<Eigen::Index>(s->act_q.size()));
    const double* node = s->in_nodes;
    std::vector<double> out(kOutSize + 2 * s->act_q.size());
    apply_node(*s, node);
    joint_forces(*s, v, s->tau);
    frame_force(*s, q, v);
    const VectorXd tau_prime = s->tau - s->tau_frame;
    VectorXd qq = q, vv = v;
    auto best_of = [&](auto&& f) {
      double best = std::numeric_limits<double>::infinity();
      for (int r = 0; r < 5; ++r) {
        const double t0 = cpu_ns();
        for (int i = 0; i < repeat; ++i) f();
        best = std::min(best, (cpu_ns() - t0) / repeat);
      }
      return best;
    };
    ns[0] = best_of([&]() { pin::constraintDynamics(s->model, s->data, q, v, tau_prime, s->constraint_models, s->constraint_datas, s->settings); });
    ns[1] = best_of([&]() { frame_force(*s, q, v); });
    ns[2] = best_of([&]() { reference_derivative(*s, node, q, v, s->tau); });
    ns[3] = best_of([&]() { derivative(*s, node, q, v, s->tau); });
    ns[4] = best_of([&]() { evaluate(*s, q, v, node, out.data()); });
    ns[5] = best_of([&]() {
      qq = q;
      vv = v;
      substep(*s, qq, vv, 0.01, node, nullptr);
    });
    s->last_valid = false;
    return 0;
  } catch (const std::exception& e) {
    set_error(err, errlen, std::string("timing failed: ") + e.what());
    return -1;
  }
}

}  // extern "C"
