// sim/kinematics.hpp: the Bühgler arm's kinematics, paper §2.2, eqs. (5)-(11), and §3.1.
//
// Frames: the base frame has z along the base motor's axis; joint 1 turns about it,
// joint 2 pitches the arm about the horizontal axis a2 = Rz(q1) e_y through the
// shoulder o2 = d2 a2, joint 3 rolls the paddle about the arm's axis z_g. The gripper
// frame is R(q) = Rz(q1) Ry(q2) Rz(q3) at o2: its x axis is the paddle's normal n, its z
// axis the paddle's major axis. This reproduces n(q, s) and p(q, s) of (10) exactly.
#pragma once

#include <optional>

#include "sim/types.hpp"

namespace sim {

/// The two lengths of (10).
struct ArmGeometry {
  double d2_m;
  double dg_m;
};

/// Rotations about the z and y axes by `a` radians.
Mat3 rot_z(double a);
Mat3 rot_y(double a);

/// The gripper frame's rotation R(q) = Rz(q1) Ry(q2) Rz(q3); columns n, y_g, z_g.
Mat3 gripper_rotation(const Joints& q);
/// The shoulder o2 = d2 Rz(q1) e_y, where joints 2 and 3 meet.
Vec3 shoulder(const ArmGeometry& g, const Joints& q);
/// n(q, s) of (10): the paddle's unit normal (it does not depend on s).
Vec3 paddle_normal(const Joints& q);
/// p(q, s) of (10) with s1 = 0: the paddle point s along its major axis.
Vec3 paddle_point(const ArmGeometry& g, const Joints& q, double s);
/// A point of the paddle's surface at (lateral, s) in paddle coordinates.
Vec3 paddle_surface_point(const ArmGeometry& g, const Joints& q, double lateral, double s);

/// The world joint axes a1, a2, a3 (columns) and the points they pass through.
struct JointAxes {
  Mat3 axis;
  Vec3 origin[3];
};
JointAxes joint_axes(const ArmGeometry& g, const Joints& q);

/// Velocity of a point x rigidly attached to the paddle, for joint rates qd: (7).
Vec3 point_velocity(const ArmGeometry& g, const Joints& q, const Joints& qd, const Vec3& x);
/// The 3×3 Jacobian D_q of a point x fixed on the paddle.
Mat3 point_jacobian(const ArmGeometry& g, const Joints& q, const Vec3& x);

/// Dp: the 3×4 Jacobian of p(q, s) with respect to (q1, q2, q3, s).
Mat34 jacobian(const ArmGeometry& g, const Joints& q, double s);
/// Dp†: the right inverse Dpᵀ (Dp Dpᵀ)⁻¹ (valid away from δ_p = 0).
Mat43 right_inverse(const Mat34& dp);
/// δ_p(q, s) of §2.2; Dp loses rank where it is zero.
double delta_p(const Joints& q, double s);

/// p⁻¹(b): the configuration whose paddle point s touches b, for a chosen q3 (11).
struct InverseKinematics {
  Joints q;
  double s;
};
/// Empty if b is out of reach for this q3 (too close to the base axis).
std::optional<InverseKinematics> inverse_kinematics(const ArmGeometry& g, const Vec3& b, double q3);
/// s_c(b, q): the contact map, read off the inverse kinematics (with s1 = 0).
std::optional<double> contact_map(const ArmGeometry& g, const Vec3& b, const Joints& q);

/// Whether q lies in Q* = {cos(q3) sin(q2) = -1} (paddle horizontal, facing up) to `tol`.
bool in_fixable_set(const Joints& q, double tol = 1e-9);

/// The fixed-point input u* of §3.1 for a vertical one-juggle with impacts at b*
/// (the ball's centre) rising to `apex_height_m` above it.
struct FixedPointInput {
  double flight_time_s;     // 2 ν / γ
  Joints q;                 // a configuration in Q* whose paddle is under b*
  double s;
  Joints qd;                // joint rates giving the paddle velocity ((1-α)/(1+α)) ν at the hit point
  double rebound_speed_m_s; // ν
};
std::optional<FixedPointInput> fixed_point_input(const ArmGeometry& g, const Vec3& b_star, double ball_radius_m,
                                                 double apex_height_m, double restitution, double gamma);

}  // namespace sim
