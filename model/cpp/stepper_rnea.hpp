// Part of the one translation unit stepper.cpp (included by stepper_loop.hpp, never elsewhere).
#pragma once

#include <pinocchio/algorithm/rnea.hpp>

namespace {

using RneaAcceleration = Eigen::Ref<const Eigen::VectorXd>;  // how pinocchio::rnea passes a (make_const_ref)

// RneaForwardStep of pinocchio::rnea (src/algorithm/rnea.hxx) without its lines that depend on q and v alone (the
// joint's calc, liMi, v, h): those are left in data by the last rnea at the same (q, v), so only a's lines remain.
struct RneaAccelerationStep : pinocchio::fusion::JointUnaryVisitorBase<RneaAccelerationStep> {
  typedef boost::fusion::vector<const pinocchio::Model&, pinocchio::Data&, const RneaAcceleration&> ArgsType;

  template <typename JointModel>
  static void algo(const pinocchio::JointModelBase<JointModel>& jmodel, pinocchio::JointDataBase<typename JointModel::JointDataDerived>& jdata,
                   const pinocchio::Model& model, pinocchio::Data& data, const Eigen::MatrixBase<RneaAcceleration>& a) {
    const pinocchio::JointIndex i = jmodel.id();
    const pinocchio::JointIndex parent = model.parents[i];
    data.a_gf[i] = jdata.c() + (data.v[i] ^ jdata.v());
    data.a_gf[i] += jdata.S() * jmodel.JointMappedVelocitySelector(a);
    data.a_gf[i] += data.liMi[i].actInv(data.a_gf[parent]);
    model.inertias[i].__mult__(data.a_gf[i], data.f[i]);
    data.f[i] += data.v[i].cross(data.h[i]);
  }
};

// pinocchio::rnea(model, data, q, v, a) where the last pinocchio::rnea on data was at the same q and v (and model): the
// same operations on what that pass left, its joints' kinematics not computed again (the evaluation's deck wrench is the
// rnea of the derivative's state with the solved accelerations). Returns data.tau.
const Eigen::VectorXd& rnea_new_acceleration(const pinocchio::Model& model, pinocchio::Data& data, const Eigen::VectorXd& a_in) {
  const RneaAcceleration a(a_in);
  data.tau.setZero();
  data.v[0].setZero();
  data.a_gf[0] = -model.gravity;
  const RneaAccelerationStep::ArgsType forward(model, data, a);
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i) {
    RneaAccelerationStep::run(model.joints[i], data.joints[i], forward);
  }
  using Backward = pinocchio::impl::RneaBackwardStep<double, 0, pinocchio::JointCollectionDefaultTpl>;
  const Backward::ArgsType backward(model, data);
  for (auto i = static_cast<pinocchio::JointIndex>(model.njoints - 1); i > 0; --i) Backward::run(model.joints[i], data.joints[i], backward);
  data.tau.array() += model.armature.array() * a.array();
  return data.tau;
}

}  // namespace
