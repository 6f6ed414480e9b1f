// sim/kinematics.cpp: forward and inverse kinematics of the Bühgler arm.
#include "sim/kinematics.hpp"

#include <cmath>

namespace sim {

namespace {
double wrap(double a) { return std::remainder(a, 2 * kPi); }
}  // namespace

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

Mat3 gripper_rotation(const Joints& q) { return rot_z(q[0]) * rot_y(q[1]) * rot_z(q[2]); }

Vec3 shoulder(const ArmGeometry& g, const Joints& q) {
  return g.d2_m * Vec3(-std::sin(q[0]), std::cos(q[0]), 0);
}

Vec3 paddle_normal(const Joints& q) {
  // (10): n = (c1 c2 c3 - s1 s3, c2 c3 s1 + c1 s3, -c3 s2), the gripper frame's x axis.
  const double c1 = std::cos(q[0]), s1 = std::sin(q[0]), c2 = std::cos(q[1]), s2 = std::sin(q[1]);
  const double c3 = std::cos(q[2]), s3 = std::sin(q[2]);
  return {c1 * c2 * c3 - s1 * s3, c2 * c3 * s1 + c1 * s3, -c3 * s2};
}

Vec3 paddle_point(const ArmGeometry& g, const Joints& q, double s) {
  return paddle_surface_point(g, q, 0.0, s);
}

Vec3 paddle_surface_point(const ArmGeometry& g, const Joints& q, double lateral, double s) {
  // (6), (10): p = H(q) N(s), N(s) = [dg, s1, s2] in the gripper frame at the shoulder.
  return shoulder(g, q) + gripper_rotation(q) * Vec3(g.dg_m, lateral, s);
}

JointAxes joint_axes(const ArmGeometry& g, const Joints& q) {
  JointAxes j;
  const Mat3 r = gripper_rotation(q);
  j.axis.col(0) = Vec3::UnitZ();
  j.axis.col(1) = Vec3(-std::sin(q[0]), std::cos(q[0]), 0);
  j.axis.col(2) = r.col(2);
  j.origin[0] = Vec3::Zero();
  j.origin[1] = j.origin[2] = shoulder(g, q);
  return j;
}

Mat3 point_jacobian(const ArmGeometry& g, const Joints& q, const Vec3& x) {
  const JointAxes j = joint_axes(g, q);
  Mat3 d;
  for (int i = 0; i < 3; ++i) d.col(i) = j.axis.col(i).cross(x - j.origin[i]);
  return d;
}

Vec3 point_velocity(const ArmGeometry& g, const Joints& q, const Joints& qd, const Vec3& x) {
  return point_jacobian(g, q, x) * qd;  // (7): v = D_q p q̇
}

Mat34 jacobian(const ArmGeometry& g, const Joints& q, double s) {
  Mat34 dp;
  dp.leftCols<3>() = point_jacobian(g, q, paddle_point(g, q, s));
  dp.col(3) = gripper_rotation(q).col(2);  // ∂p/∂s = z_g
  return dp;
}

Mat43 right_inverse(const Mat34& dp) { return dp.transpose() * (dp * dp.transpose()).inverse(); }

double delta_p(const Joints& q, double s) {
  const double c2 = std::cos(q[1]), s2 = std::sin(q[1]), c3 = std::cos(q[2]);
  return (s * s + c2 * c2 * c3 * c3) * (s2 * s2 + c3 * c3);
}

// The inverse of (10) as printed. (11) as printed does not invert (10) when d2 != 0:
// in the frame turned by q1 the paddle point is (dg c2 c3 + s s2, d2 + dg s3,
// -dg c3 s2 + s c2), so the lateral offset is L = d2 + dg sin(q3), where (11) has
// sin(q3) d2. The structure of (11) is kept: q1 from the bearing of b and the
// offset L, q2 from the pitch of b and the paddle offset dg cos(q3); the juggling
// branch has the paddle on the far side of the shoulder from b's bearing.
std::optional<InverseKinematics> inverse_kinematics(const ArmGeometry& g, const Vec3& b, double q3) {
  const double lateral = g.d2_m + g.dg_m * std::sin(q3);
  const double rho2 = b.x() * b.x() + b.y() * b.y();
  if (rho2 < lateral * lateral) return std::nullopt;
  const double x_local = -std::sqrt(rho2 - lateral * lateral);  // b in the frame turned by q1
  const double a = g.dg_m * std::cos(q3);
  const double r2 = x_local * x_local + b.z() * b.z();
  if (r2 < a * a) return std::nullopt;
  InverseKinematics ik;
  ik.s = std::sqrt(r2 - a * a);
  ik.q[0] = wrap(std::atan2(b.y(), b.x()) - std::atan2(lateral, x_local));
  ik.q[1] = wrap(std::atan2(ik.s, a) - std::atan2(b.z(), x_local));
  ik.q[2] = wrap(q3);
  return ik;
}

std::optional<double> contact_map(const ArmGeometry& g, const Vec3& b, const Joints& q) {
  const auto ik = inverse_kinematics(g, b, q[2]);
  if (!ik) return std::nullopt;
  return ik->s;
}

bool in_fixable_set(const Joints& q, double tol) {
  return std::abs(std::cos(q[2]) * std::sin(q[1]) + 1.0) <= tol;
}

std::optional<FixedPointInput> fixed_point_input(const ArmGeometry& g, const Vec3& b_star, double ball_radius_m,
                                                 double apex_height_m, double restitution, double gamma) {
  // In Q* with q3 = 0 and q2 = -π/2 the paddle is horizontal and faces up; its surface
  // point under the ball's centre is b* - r n.
  const Vec3 contact = b_star - ball_radius_m * Vec3::UnitZ();
  auto ik = inverse_kinematics(g, contact, 0.0);
  if (!ik || !in_fixable_set(ik->q, 1e-9)) return std::nullopt;
  FixedPointInput u;
  u.q = ik->q;
  u.s = ik->s;
  u.rebound_speed_m_s = std::sqrt(2 * gamma * apex_height_m);  // ν
  u.flight_time_s = 2 * u.rebound_speed_m_s / gamma;             // u*'s first component
  // (3) with ḃ = -ν ẑ and ḃ' = +ν ẑ gives the paddle velocity v = ν (1-α)/(1+α) ẑ.
  const Vec3 v = u.rebound_speed_m_s * (1 - restitution) / (1 + restitution) * Vec3::UnitZ();
  // u*'s second component, Dp† applied to it, with the contact point held (ṡ = 0).
  const Mat3 dq = point_jacobian(g, u.q, contact);
  u.qd = dq.colPivHouseholderQr().solve(v);
  return u;
}

}  // namespace sim
