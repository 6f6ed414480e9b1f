// sim/dynamics.hpp: the arm's rigid-body dynamics M(q) q̈ + C(q, q̇) q̇ + G(q) = τ - F q̇.
//
// Three bodies: the base rotor (about the base axis), the upper arm (frame Rz(q1) Ry(q2)
// at the shoulder) and the paddle assembly (the gripper frame). M is assembled from the
// bodies' Jacobians. The integrator uses C q̇ in closed form, from each body's velocity-
// product accelerations (J̇ q̇) and gyroscopic torque ω × Iω; the matrix C(q, q̇) that
// the controller's (22) needs comes from M's Christoffel symbols, with M's derivatives
// taken by central differences. The tests check that the two agree.
#pragma once

#include "sim/kinematics.hpp"
#include "sim/params.hpp"

namespace sim {

class ArmDynamics {
 public:
  ArmDynamics(const ArmParams& arm, const Vec3& gravity);

  /// M(q), symmetric positive definite.
  Mat3 mass_matrix(const Joints& q) const;
  /// C(q, q̇), with C q̇ the Coriolis and centrifugal torques; Ṁ - 2C is skew.
  Mat3 coriolis(const Joints& q, const Joints& qd) const;
  /// C(q, q̇) q̇ in closed form (what the integrator uses).
  Joints coriolis_torque(const Joints& q, const Joints& qd) const;
  /// G(q): the torques gravity exerts, as ∂V/∂q.
  Joints gravity_torque(const Joints& q) const;
  /// Potential energy V(q) relative to the base, J.
  double potential_energy(const Joints& q) const;
  /// Kinetic energy ½ q̇ᵀ M q̇, J.
  double kinetic_energy(const Joints& q, const Joints& qd) const;
  /// q̈ for an applied torque, after the motors' limits and with viscous friction.
  Joints acceleration(const Joints& q, const Joints& qd, const Joints& torque) const;
  /// The torque actually applied for a command: clamped to ±torque_limit_Nm.
  Joints saturate(const Joints& torque) const;

  /// M(q) and C(q, q̇) q̇ + G(q) together, sharing one evaluation of the kinematics.
  void terms(const Joints& q, const Joints& qd, Mat3& m, Joints& bias) const;

  const ArmGeometry& geometry() const { return geometry_; }
  const ArmParams& params() const { return arm_; }

 private:
  ArmParams arm_;
  ArmGeometry geometry_;
  Vec3 gravity_;
};

}  // namespace sim
