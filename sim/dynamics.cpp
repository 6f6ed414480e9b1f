// sim/dynamics.cpp: M, C and G of the Bühgler arm.
#include "sim/dynamics.hpp"

#include <cmath>

namespace sim {

ArmDynamics::ArmDynamics(const ArmParams& arm, const Vec3& gravity)
    : arm_(arm), geometry_{arm.d2_m, arm.dg_m}, gravity_(gravity) {}

// M and G are terms() at rest: with q̇ = 0 the velocity products vanish and the bias is G.
Mat3 ArmDynamics::mass_matrix(const Joints& q) const {
  Mat3 m;
  Joints bias;
  terms(q, Joints::Zero(), m, bias);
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
  // V = -Σ m g·x over the bodies' centres of mass (written apart from terms(), so that
  // the tests can check G = ∂V/∂q against it).
  const Mat3 r2 = rot_z(q[0]) * rot_y(q[1]);
  const Mat3 r3 = r2 * rot_z(q[2]);
  const Vec3 o2 = shoulder(geometry_, q);
  return -(arm_.upper.mass_kg * gravity_.dot(o2 + r2 * arm_.upper.com_m) +
           arm_.paddle.mass_kg * gravity_.dot(o2 + r3 * arm_.paddle.com_m));
}

Joints ArmDynamics::gravity_torque(const Joints& q) const {
  Mat3 m;
  Joints bias;
  terms(q, Joints::Zero(), m, bias);
  return bias;
}

double ArmDynamics::kinetic_energy(const Joints& q, const Joints& qd) const {
  return 0.5 * qd.dot(mass_matrix(q) * qd);
}

Joints ArmDynamics::saturate(const Joints& torque) const {
  return torque.cwiseMax(-arm_.torque_limit_Nm).cwiseMin(arm_.torque_limit_Nm);
}

void ArmDynamics::terms(const Joints& q, const Joints& qd, Mat3& m, Joints& bias) const {
  // τ = Σ_k m Jvᵀ (Jv q̈ + J̇v q̇) + Jωᵀ (I (Jω q̈ + J̇ω q̇) + ω × Iω) - m Jvᵀ g: with q̈ = 0
  // the accelerations are the velocity products. Axis a1 is fixed; a2 turns with
  // ω1 = q̇1 a1; a3 turns with ω2. The shoulder o2 turns with ω1.
  const double c1 = std::cos(q[0]), s1 = std::sin(q[0]);
  const Mat3 r2 = rot_z(q[0]) * rot_y(q[1]);
  const Mat3 r3 = r2 * rot_z(q[2]);
  const Vec3 a1 = Vec3::UnitZ(), a2(-s1, c1, 0), a3 = r3.col(2);
  const Vec3 o2 = arm_.d2_m * a2;
  const Vec3 w1 = qd[0] * a1;
  const Vec3 w2 = w1 + qd[1] * a2;
  const Vec3 w3 = w2 + qd[2] * a3;
  const Vec3 dw2 = qd[1] * w1.cross(a2);        // ȧ2 q̇2
  const Vec3 dw3 = dw2 + qd[2] * w2.cross(a3);  // + ȧ3 q̇3
  const Vec3 acc_o2 = w1.cross(w1.cross(o2));
  m.setZero();
  m(0, 0) = arm_.rotor_inertia_kg_m2;
  bias.setZero();
  const struct {
    const Mat3* r;
    const BodyParams* p;
    int joints;
    Vec3 w, dw;
  } parts[] = {{&r2, &arm_.upper, 2, w2, dw2}, {&r3, &arm_.paddle, 3, w3, dw3}};
  for (const auto& part : parts) {
    const Vec3 com = o2 + *part.r * part.p->com_m;
    Mat3 jv = Mat3::Zero(), jw = Mat3::Zero();
    jw.col(0) = a1;
    jv.col(0) = a1.cross(com);
    jw.col(1) = a2;
    jv.col(1) = a2.cross(com - o2);
    if (part.joints == 3) {
      jw.col(2) = a3;
      jv.col(2) = a3.cross(com - o2);
    }
    const Vec3 r = com - o2;
    const Vec3 acc = acc_o2 + part.dw.cross(r) + part.w.cross(part.w.cross(r)) - gravity_;
    // In the body's frame the inertia is diagonal: work there (ω_b = Rᵀ ω) rather than
    // forming R I Rᵀ; Jωᵀ R I Rᵀ Jω = (Rᵀ Jω)ᵀ I (Rᵀ Jω).
    const Vec3& inertia = part.p->inertia_kg_m2;
    Mat3 jw_body;
    jw_body.noalias() = part.r->transpose() * jw;
    const Vec3 w_body = part.r->transpose() * part.w, dw_body = part.r->transpose() * part.dw;
    m.noalias() += part.p->mass_kg * (jv.transpose() * jv);
    m.noalias() += jw_body.transpose() * inertia.asDiagonal() * jw_body;
    const Vec3 iw = inertia.cwiseProduct(w_body);
    bias.noalias() += part.p->mass_kg * (jv.transpose() * acc);
    bias.noalias() += jw_body.transpose() * (inertia.cwiseProduct(dw_body) + w_body.cross(iw));
  }
}

Joints ArmDynamics::coriolis_torque(const Joints& q, const Joints& qd) const {
  Mat3 m;
  Joints bias;
  terms(q, qd, m, bias);
  return bias - gravity_torque(q);
}

Joints ArmDynamics::acceleration(const Joints& q, const Joints& qd, const Joints& torque) const {
  Mat3 m;
  Joints bias;
  terms(q, qd, m, bias);
  const Joints rhs = saturate(torque) - bias - arm_.viscous_friction_Nm_s.cwiseProduct(qd);
  return m.ldlt().solve(rhs);
}

}  // namespace sim
