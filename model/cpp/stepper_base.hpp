// Part of the one translation unit stepper.cpp (included by stepper_loop.hpp before the Stepper, never elsewhere).
//
// The prescribed base of the paper's waves (model/base_motion.py: PaperWaves, eq. 25 with its ramp, frequency drift,
// extra tones and offset) and the payload's ramp (model/payload.py: payload_fraction) at the nodes of the plant's time
// grid (model/base_nodes.py: NodeGrid), evaluated inside the step call instead of in numpy a batch at a time.
// Every number is the numpy path's bit for bit (tests/test_compiled_base.py): the same IEEE operations in the same order,
// each written as numpy evaluates its expression (left to right, one rounding each), the constants as Python computes
// them (passed in, never recomputed here), sin and cos from the C library as numpy's float64 ones. The compiler must
// not contract a multiply and an add into one fused operation here (one rounding fewer): contraction is off for these
// functions, whatever the flags.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#if defined(__clang__)
#define STEPPER_NO_CONTRACT _Pragma("clang fp contract(off)")
#else
#define STEPPER_NO_CONTRACT
#pragma GCC push_options
#pragma GCC optimize("fp-contract=off")
#endif

namespace {

// The waves' constants as model/base_motion.py: PaperWaves.compiled_parameters() lays them out, and the payload's ramp.
struct BaseWaves {
  bool bound = false;  // the grid's motion is evaluated here (else the caller binds batches of rows)
  double start = 0.0, ramp = 0.0, ramp_sq = 0.0, k0 = 1.0, rate = 0.0, half_rate = 0.0;
  double offset[3] = {0.0, 0.0, 0.0};
  double amp[6] = {}, omega[6] = {};  // A_k, w_k = sigma_p c_k (x y z alpha beta gamma)
  std::vector<int> tone_axis;
  std::vector<double> tone_amp, tone_omega, tone_omega_rate;  // A, w and w * rate of each extra tone
  int payload = 0;  // 0: no payload (share 0), 1: attached at once (share 1), 2: ramped over payload_ramp
  double payload_ramp = 0.0;
  // the grid t0 + (k + f) H: its fractions of a step per node row (n substeps of stages + 1 rows)
  double t0 = 0.0, H = 0.0;
  std::vector<double> fractions;
  // the last row evaluated and its instant (a step's end row is the next step's first, the same float)
  double cached_t = std::numeric_limits<double>::quiet_NaN();
  double cached_row[20] = {};
};

// np.clip(x, 0, 1) on float64 as numpy computes it: max(x, 0) then min(., 1), each a comparison that picks its second
// operand on a tie, so -0.0 becomes +0.0 (a NaN is kept).
double clip01(double x) {
  if (std::isnan(x)) return x;
  const double lo = x > 0.0 ? x : 0.0;
  return lo < 1.0 ? lo : 1.0;
}

// The six components (x y z alpha beta gamma) and their two time derivatives at tau = t - start: the vectorised sample()
// (numpy arrays), not the scalar __call__, whose branches (tau <= 0) it does not take.
void wave_signals(const BaseWaves& w, double tau, double* x, double* dx, double* ddx) {
  STEPPER_NO_CONTRACT
  double e, de, dde;
  if (w.ramp > 0.0) {
    const double r = clip01(tau / w.ramp);
    const double om = 1.0 - r;
    e = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r);  // model/base_motion.py: smoothstep
    de = 30.0 * r * r * (om * om) / w.ramp;
    dde = 60.0 * r * om * (1.0 - 2.0 * r) / w.ramp_sq;
  } else {
    e = tau > 0.0 ? 1.0 : 0.0, de = 0.0, dde = 0.0;
  }
  const double scale = w.k0 * tau + w.half_rate * tau * tau, dscale = w.k0 + w.rate * tau;
  for (int k = 0; k < 6; ++k) {
    const double A = w.amp[k], wt = w.omega[k] * scale, wd = w.omega[k] * dscale, wdd = w.omega[k] * w.rate;
    const double s = std::sin(wt), c = std::cos(wt);
    x[k] = A * e * s;
    dx[k] = A * (de * s + e * wd * c);
    ddx[k] = A * (dde * s + 2.0 * de * wd * c + e * (wdd * c - wd * wd * s));
  }
  for (size_t i = 0; i < w.tone_axis.size(); ++i) {
    const int k = w.tone_axis[i];
    const double a = w.tone_amp[i], wt = w.tone_omega[i] * scale, wd = w.tone_omega[i] * dscale;
    const double s = std::sin(wt), c = std::cos(wt);
    x[k] = x[k] + a * e * s;
    dx[k] = dx[k] + a * (de * s + e * wd * c);
    ddx[k] = ddx[k] + a * (dde * s + 2.0 * de * wd * c + e * (w.tone_omega_rate[i] * c - wd * wd * s));
  }
}

// One node row at time t (model/base_nodes.py: NODE_SIZE numbers): p, q (scalar first, eta >= 0), v, omega, a, alpha
// (world) from the Euler angles R = Rz(g) Ry(b) Rx(a) (model/base_motion.py: _euler_kinematics), the payload's share.
void wave_row(const BaseWaves& w, double t, double* row) {
  STEPPER_NO_CONTRACT
  double x[6], dx[6], ddx[6];
  wave_signals(w, t - w.start, x, dx, ddx);
  const double a = x[3], b = x[4], g = x[5], da = dx[3], db = dx[4], dg = dx[5], dda = ddx[3], ddb = ddx[4], ddg = ddx[5];
  const double cg = std::cos(g), sg = std::sin(g), cb = std::cos(b), sb = std::sin(b);
  const double ch = std::cos(0.5 * a), sh = std::sin(0.5 * a);
  const double cbh = std::cos(0.5 * b), sbh = std::sin(0.5 * b), cgh = std::cos(0.5 * g), sgh = std::sin(0.5 * g);
  const double q0 = ch * cbh * cgh + sh * sbh * sgh, q1 = sh * cbh * cgh - ch * sbh * sgh;
  const double q2 = ch * sbh * cgh + sh * cbh * sgh, q3 = ch * cbh * sgh - sh * sbh * cgh;
  const double sign = std::copysign(1.0, q0);
  const double e1x = -sg, e1y = cg, e2x = cg * cb, e2y = sg * cb, e2z = -sb;
  const double wx = db * e1x, wy = db * e1y, wz = dg;
  for (int i = 0; i < 3; ++i) row[i] = x[i] + w.offset[i];
  row[3] = sign * q0, row[4] = sign * q1, row[5] = sign * q2, row[6] = sign * q3;
  row[7] = dx[0], row[8] = dx[1], row[9] = dx[2];
  row[10] = wx + da * e2x, row[11] = wy + da * e2y, row[12] = wz + da * e2z;
  row[13] = ddx[0], row[14] = ddx[1], row[15] = ddx[2];
  row[16] = ddb * e1x - db * dg * e1y + dda * e2x + da * (wy * e2z - wz * e2y);
  row[17] = ddb * e1y + db * dg * e1x + dda * e2y + da * (wz * e2x - wx * e2z);
  row[18] = ddg + dda * e2z + da * (wx * e2y - wy * e2x);
  if (w.payload == 0) {
    row[19] = 0.0;
  } else if (w.payload == 1) {
    row[19] = 1.0;
  } else {
    row[19] = clip01(t / w.payload_ramp);
  }
}

// The rows of step k of the grid (per substep its stages' then its end's, at t0 + (k + f) H), each distinct instant
// evaluated once (the same bits wherever it sits); returns the step's end time t0 + (k + 1) H.
double wave_step_rows(BaseWaves& w, long k, double* rows) {
  STEPPER_NO_CONTRACT
  const double kf = static_cast<double>(k);
  const size_t m = w.fractions.size();
  for (size_t j = 0; j < m; ++j) {
    const double t = w.t0 + (kf + w.fractions[j]) * w.H;
    double* row = rows + 20 * j;
    if (!(t == w.cached_t)) {  // (a NaN never matches)
      wave_row(w, t, w.cached_row);
      w.cached_t = t;
    }
    std::copy(w.cached_row, w.cached_row + 20, row);
  }
  return w.t0 + static_cast<double>(k + 1) * w.H;
}

// x as the body sees it, R(quat)^T x (model/base_nodes.py: body_vector, the same operations in the same order).
void body_vector(const double* quat, const double* x, double* out) {
  STEPPER_NO_CONTRACT
  const double w = quat[0], u0 = -quat[1], u1 = -quat[2], u2 = -quat[3];
  const double t0 = 2.0 * (u1 * x[2] - u2 * x[1]), t1 = 2.0 * (u2 * x[0] - u0 * x[2]), t2 = 2.0 * (u0 * x[1] - u1 * x[0]);
  out[0] = x[0] + w * t0 + u1 * t2 - u2 * t1;
  out[1] = x[1] + w * t1 + u2 * t0 - u0 * t2;
  out[2] = x[2] + w * t2 + u0 * t1 - u1 * t0;
}

// The base's twist and acceleration of a row as the plant reports them (model/base_nodes.py: base_part, 12 numbers).
void base_part(const double* row, double* out) {
  std::copy(row + 7, row + 10, out);
  body_vector(row + 3, row + 10, out + 3);
  std::copy(row + 13, row + 16, out + 6);
  body_vector(row + 3, row + 16, out + 9);
}

}  // namespace

#if !defined(__clang__)
#pragma GCC pop_options
#endif
