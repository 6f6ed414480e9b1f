// sim/dynamics.hpp: the arm's rigid-body dynamics M(q) q̈ + C(q, q̇) q̇ + G(q) = τ - F q̇.
//
// Three bodies: the base rotor (about the base axis), the upper arm (frame Rz(q1) Ry(q2)
// at the shoulder) and the paddle assembly (the gripper frame). M is assembled from the
// bodies' Jacobians; C from M's Christoffel symbols, whose derivatives are taken by
// central differences of M (M is smooth and cheap, and this keeps one source of truth).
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

  const ArmGeometry& geometry() const { return geometry_; }
  const ArmParams& params() const { return arm_; }

 private:
  ArmParams arm_;
  ArmGeometry geometry_;
  Vec3 gravity_;
};

}  // namespace sim
