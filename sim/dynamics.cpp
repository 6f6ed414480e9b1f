// sim/dynamics.cpp: M, C and G of the Bühgler arm.
#include "sim/dynamics.hpp"

#include <cmath>

namespace sim {

namespace {
Mat3 rot_z(double a) {
  Mat3 r;
  r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return r;
}
Mat3 rot_y(double a) {
  Mat3 r;
  r << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  return r;
}

// One moving body: its rotation, centre of mass, and how many joints move it.
struct Body {
  Mat3 rotation;
  Vec3 com;
  int joints;
};

// The upper arm and the paddle assembly in configuration q.
void bodies(const ArmParams& arm, const Joints& q, Body& upper, Body& paddle) {
  const Vec3 o2 = arm.d2_m * Vec3(-std::sin(q[0]), std::cos(q[0]), 0);
  upper.rotation = rot_z(q[0]) * rot_y(q[1]);
  upper.com = o2 + upper.rotation * arm.upper.com_m;
  upper.joints = 2;
  paddle.rotation = upper.rotation * rot_z(q[2]);
  paddle.com = o2 + paddle.rotation * arm.paddle.com_m;
  paddle.joints = 3;
}

// Linear and angular velocity Jacobians of a body.
void body_jacobians(const ArmParams& arm, const Joints& q, const Body& b, Mat3& jv, Mat3& jw) {
  const JointAxes j = joint_axes({arm.d2_m, arm.dg_m}, q);
  jv.setZero();
  jw.setZero();
  for (int i = 0; i < b.joints; ++i) {
    jw.col(i) = j.axis.col(i);
    jv.col(i) = j.axis.col(i).cross(b.com - j.origin[i]);
  }
}
}  // namespace

ArmDynamics::ArmDynamics(const ArmParams& arm, const Vec3& gravity)
    : arm_(arm), geometry_{arm.d2_m, arm.dg_m}, gravity_(gravity) {}

Mat3 ArmDynamics::mass_matrix(const Joints& q) const {
  Mat3 m = Mat3::Zero();
  m(0, 0) = arm_.rotor_inertia_kg_m2;
  Body upper, paddle;
  bodies(arm_, q, upper, paddle);
  for (const auto& [b, p] : {std::pair{&upper, &arm_.upper}, std::pair{&paddle, &arm_.paddle}}) {
    Mat3 jv, jw;
    body_jacobians(arm_, q, *b, jv, jw);
    const Mat3 inertia = b->rotation * p->inertia_kg_m2.asDiagonal() * b->rotation.transpose();
    m += p->mass_kg * jv.transpose() * jv + jw.transpose() * inertia * jw;
  }
  return m;
}

Mat3 ArmDynamics::coriolis(const Joints& q, const Joints& qd) const {
  // Christoffel symbols of the first kind: C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j - ∂M_jk/∂q_i) q̇_k.
  constexpr double h = 1e-6;
  Mat3 dm[3];
  for (int k = 0; k < 3; ++k) {
    Joints up = q, down = q;
    up[k] += h;
    down[k] -= h;
    dm[k] = (mass_matrix(up) - mass_matrix(down)) / (2 * h);
  }
  Mat3 c = Mat3::Zero();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) c(i, j) += 0.5 * (dm[k](i, j) + dm[j](i, k) - dm[i](j, k)) * qd[k];
    }
  }
  return c;
}

double ArmDynamics::potential_energy(const Joints& q) const {
  Body upper, paddle;
  bodies(arm_, q, upper, paddle);
  return -(arm_.upper.mass_kg * gravity_.dot(upper.com) + arm_.paddle.mass_kg * gravity_.dot(paddle.com));
}

Joints ArmDynamics::gravity_torque(const Joints& q) const {
  Body upper, paddle;
  bodies(arm_, q, upper, paddle);
  Joints g = Joints::Zero();
  for (const auto& [b, p] : {std::pair{&upper, &arm_.upper}, std::pair{&paddle, &arm_.paddle}}) {
    Mat3 jv, jw;
    body_jacobians(arm_, q, *b, jv, jw);
    g -= p->mass_kg * jv.transpose() * gravity_;  // ∂V/∂q with V = -Σ m g·x
  }
  return g;
}

double ArmDynamics::kinetic_energy(const Joints& q, const Joints& qd) const {
  return 0.5 * qd.dot(mass_matrix(q) * qd);
}

Joints ArmDynamics::saturate(const Joints& torque) const {
  return torque.cwiseMax(-arm_.torque_limit_Nm).cwiseMin(arm_.torque_limit_Nm);
}

Joints ArmDynamics::acceleration(const Joints& q, const Joints& qd, const Joints& torque) const {
  const Joints rhs = saturate(torque) - coriolis(q, qd) * qd - gravity_torque(q) -
                     arm_.viscous_friction_Nm_s.cwiseProduct(qd);
  return mass_matrix(q).ldlt().solve(rhs);
}

}  // namespace sim
