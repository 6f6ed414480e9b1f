// sim/params.hpp: every physical parameter of the plant, in one place.
//
// The values and the reason for each are tabled in docs/plant.md; default_params()
// is the one source of them. validate() rejects a bad set with a message naming the
// parameter, its value and the valid range.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/types.hpp"

namespace sim {

struct BallParams {
  double radius_m;
  double mass_kg;
  double restitution;        // α of (2)
  double drag_coefficient;   // C_d of quadratic air drag; used only if drag_on
  bool drag_on;
  double air_density_kg_m3;
};

struct GravityParams {
  double magnitude_m_s2;     // γ
  double tilt_rad;           // angle between true gravity and the base axis (§3.2's plumb-bob error)
  double tilt_azimuth_rad;   // direction of the tilt in the base x-y plane
};

struct PaddleParams {
  double s_min_m;            // the paddle's extent along the arm axis, from the shoulder
  double s_max_m;
  double half_width_m;       // half its extent across
  double normal_noise_rad;   // σ of the seeded random tilt of the normal at each impact
};

/// One rigid body of the arm: mass, centre of mass and principal inertias in its frame.
struct BodyParams {
  double mass_kg;
  Vec3 com_m;                // in the body frame
  Vec3 inertia_kg_m2;        // principal moments about the centre of mass, body axes
};

struct ArmParams {
  double d2_m;               // lateral offset of the shoulder from the base axis (10)
  double dg_m;               // offset of the paddle's surface from the roll axis (10)
  double rotor_inertia_kg_m2;  // joint 1's rotating base, about the base axis
  BodyParams upper;          // rotates with q1, q2 (frame Rz(q1) Ry(q2), origin at the shoulder)
  BodyParams paddle;         // rotates with q1, q2, q3 (the gripper frame)
  Vec3 torque_limit_Nm;
  Vec3 viscous_friction_Nm_s;
  Vec3 joint_min_rad;
  Vec3 joint_max_rad;
  Vec3 velocity_limit_rad_s;
  // The arm as built (docs/plant.md): 0 makes each ideal, for an ablation.
  double encoder_counts_per_rev;  // each joint's encoder; 0: the true q and q̇ are read
  double actuator_bandwidth_hz;   // the torque follows the command as a first-order lag; 0: at once
};

/// A camera: pose in the base frame and intrinsics of one RS-170 field.
struct CameraParams {
  std::string name;
  Vec3 position_m;           // focal point in the base frame
  Vec3 look_at_m;            // the point on the optical axis it is aimed at
  Vec3 up;                   // roughly "up" in the image
  double fx_px;              // focal length in pixels, across a line
  double fy_px;              // focal length in pixels, down the field (half fx: a field has every other line)
  int width_px;
  int height_px;
  double shutter_s;
  double pixel_noise;        // σ of additive Gaussian noise, grey levels
  double ball_grey;          // the ball's brightness, 0-255
  double background_grey;    // the black cloth's, 0-255 (below ball_grey)
};

struct PlantParams {
  BallParams ball;
  GravityParams gravity;
  PaddleParams paddle;
  ArmParams arm;
  std::vector<CameraParams> cameras;  // left, right
  double field_rate_hz;
  double floor_z_m;          // a ball below this has been dropped
  double max_step_s;         // the integrator's largest step
  Vec3 target_apex_m;        // the vertical one-juggle the cameras must see
  std::uint64_t seed;

  /// Throws std::invalid_argument naming the first bad parameter and its valid range.
  void validate() const;
};

/// The parameter set of docs/plant.md.
PlantParams default_params();

/// Gravity's acceleration vector ã in the base frame, tilt included.
Vec3 gravity_vector(const GravityParams& g);

}  // namespace sim
