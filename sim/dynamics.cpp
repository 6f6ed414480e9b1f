// sim/dynamics.cpp: M, C and G of the Bühgler arm.
#include "sim/dynamics.hpp"

#include <cmath>

namespace sim {

namespace {
// M x = b for the symmetric positive definite 3 × 3 M, by its adjugate: about 30
// flops and one division, where a general factorisation loops and pivots. It runs
// four times per plant step.
Joints solve_spd(const Mat3& m, const Joints& b) {
  const double a00 = m(1, 1) * m(2, 2) - m(1, 2) * m(1, 2);
  const double a01 = m(0, 2) * m(1, 2) - m(0, 1) * m(2, 2);
  const double a02 = m(0, 1) * m(1, 2) - m(0, 2) * m(1, 1);
  const double a11 = m(0, 0) * m(2, 2) - m(0, 2) * m(0, 2);
  const double a12 = m(0, 1) * m(0, 2) - m(0, 0) * m(1, 2);
  const double a22 = m(0, 0) * m(1, 1) - m(0, 1) * m(0, 1);
  const double inv_det = 1.0 / (m(0, 0) * a00 + m(0, 1) * a01 + m(0, 2) * a02);
  return inv_det * Joints(a00 * b[0] + a01 * b[1] + a02 * b[2], a01 * b[0] + a11 * b[1] + a12 * b[2],
                          a02 * b[0] + a12 * b[1] + a22 * b[2]);
}

// Rᵀ v, written out: Eigen leaves this small product as an out-of-line call at -O2.
inline Vec3 transpose_times(const Mat3& r, const Vec3& v) { return {r.col(0).dot(v), r.col(1).dot(v), r.col(2).dot(v)}; }
}  // namespace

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
  //
  // Worked in the base rotor's frame, Rz(q1): joint torques and M are the same in any
  // frame, and in this one a1 = e_z, a2 = e_y and o2 = d2 e_y are constant, the bodies'
  // rotations are Ry(q2) and Ry(q2) Rz(q3), and q1 enters only through gravity's
  // horizontal part (zero unless the scenario tilts it). This runs four times per plant
  // step, so what is constant or zero here is written out rather than multiplied.
  const double c2 = std::cos(q[1]), s2 = std::sin(q[1]);
  const double c3 = std::cos(q[2]), s3 = std::sin(q[2]);
  Vec3 g = gravity_;
  if (gravity_.x() != 0 || gravity_.y() != 0) {
    const double c1 = std::cos(q[0]), s1 = std::sin(q[0]);
    g = Vec3(c1 * gravity_.x() + s1 * gravity_.y(), c1 * gravity_.y() - s1 * gravity_.x(), gravity_.z());
  }
  const double d2 = arm_.d2_m;
  const Vec3 a3(s2, 0, c2);  // a1 = e_z and a2 = e_y need no vectors
  const Vec3 w2(0, qd[1], qd[0]);                            // ω1 + q̇2 a2
  const Vec3 w3(qd[2] * s2, qd[1], qd[0] + qd[2] * c2);      // + q̇3 a3
  const Vec3 dw2(-qd[0] * qd[1], 0, 0);                      // ȧ2 q̇2 = q̇2 ω1 × a2
  const Vec3 dw3 = dw2 + qd[2] * Vec3(qd[1] * c2, qd[0] * s2, -qd[1] * s2);  // + q̇3 ω2 × a3
  const Vec3 acc_o2(0, -qd[0] * qd[0] * d2, 0);             // ω1 × (ω1 × o2)
  // The bodies' axes in this frame: Ry(q2), and Ry(q2) Rz(q3).
  Mat3 r2, r3;
  r2 << c2, 0, s2, 0, 1, 0, -s2, 0, c2;
  r3 << c2 * c3, -c2 * s3, s2, s3, c3, 0, -s2 * c3, s2 * s3, c2;
  // Jω's columns (the axes) in each body's frame, Rᵀ a_k, written out.
  const Vec3 jw2[3] = {Vec3(-s2, 0, c2), Vec3::UnitY(), Vec3::UnitZ()};
  const Vec3 jw3[3] = {Vec3(-s2 * c3, s2 * s3, c2), Vec3(s3, c3, 0), Vec3::UnitZ()};
  m.setZero();
  m(0, 0) = arm_.rotor_inertia_kg_m2;
  bias.setZero();
  const struct {
    const Mat3* r;
    const BodyParams* p;
    const Vec3* jw;
    int joints;
    Vec3 w, dw;
  } parts[] = {{&r2, &arm_.upper, jw2, 2, w2, dw2}, {&r3, &arm_.paddle, jw3, 3, w3, dw3}};
  for (const auto& part : parts) {
    const Mat3& rot = *part.r;
    const Vec3 r = rot * part.p->com_m;  // from the shoulder o2 to the centre of mass
    // Jv's columns: a1 × (o2 + r), a2 × r, a3 × r, with a1 = e_z and a2 = e_y.
    const Vec3 jv[3] = {Vec3(-(d2 + r.y()), r.x(), 0), Vec3(r.z(), 0, -r.x()), a3.cross(r)};
    // In the body's frame the inertia is diagonal: work there (ω_b = Rᵀ ω) rather than
    // forming R I Rᵀ; Jωᵀ R I Rᵀ Jω = (Rᵀ Jω)ᵀ I (Rᵀ Jω).
    const Vec3& inertia = part.p->inertia_kg_m2;
    const Vec3* jw = part.jw;
    const Vec3 acc = acc_o2 + part.dw.cross(r) + part.w.cross(part.w.cross(r)) - g;
    const Vec3 w_body = transpose_times(rot, part.w), dw_body = transpose_times(rot, part.dw);
    const Vec3 spin = inertia.cwiseProduct(dw_body) + w_body.cross(inertia.cwiseProduct(w_body));
    const double mass = part.p->mass_kg;
    for (int i = 0; i < part.joints; ++i) {
      const Vec3 ijw = inertia.cwiseProduct(jw[i]);
      for (int j = 0; j <= i; ++j) m(i, j) += mass * jv[i].dot(jv[j]) + ijw.dot(jw[j]);
      bias[i] += mass * jv[i].dot(acc) + jw[i].dot(spin);
    }
  }
  m(0, 1) = m(1, 0);
  m(0, 2) = m(2, 0);
  m(1, 2) = m(2, 1);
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
  return solve_spd(m, rhs);
}

}  // namespace sim
