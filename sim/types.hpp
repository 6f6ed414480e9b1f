// sim/types.hpp: the plant's vector types (Eigen) and the paper's constants.
#pragma once

#include <Eigen/Dense>

namespace sim {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;
using Mat34 = Eigen::Matrix<double, 3, 4>;
using Mat43 = Eigen::Matrix<double, 4, 3>;

/// Joint angles q = (q1, q2, q3) of the Bühgler arm, radians.
using Joints = Eigen::Vector3d;

inline constexpr double kPi = 3.14159265358979323846;

/// The ball's phase (b, ḃ): position and velocity in the base frame, m and m/s.
struct BallState {
  Vec3 p = Vec3::Zero();
  Vec3 v = Vec3::Zero();
};

/// The arm's phase (q, q̇).
struct ArmState {
  Joints q = Joints::Zero();
  Joints qd = Joints::Zero();
};

}  // namespace sim
