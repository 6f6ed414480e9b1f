// nodes/messages.hpp: every message the juggler's processes exchange, with its encoding.
//
// Times are seconds of the sender's processor clock at the event the message describes
// (exposure, sample, command). Vectors are std::array so that the codec (csp/codec.hpp)
// encodes them without knowing Eigen.
#pragma once

#include <array>
#include <cstdint>

namespace nodes {

using Vec3a = std::array<double, 3>;

/// A camera field as the digitiser deposits it in a CYCLOPS memory board: which field,
/// when it was exposed, and the scene (the ball's centre, for rendering the window).
struct FieldScene {
  std::uint32_t camera = 0;   // 0 left, 1 right
  std::uint64_t field = 0;
  double exposure_s = 0;
  Vec3a ball{};
  Vec3a ball_v{};  // its velocity, for the shutter's blur
  bool ball_visible = true;
};

/// Where a pixel processor found the ball in one field (§4.1, Figure 5).
struct ImageCentroid {
  std::uint32_t camera = 0;
  std::uint64_t field = 0;
  double exposure_s = 0;
  double u = 0, v = 0;         // pixels
  double du = 0, dv = 0;       // motion since the previous field, pixels per field
  bool found = false;
  std::uint32_t pixels = 0;    // window size used
};

/// The ball's position in space from one stereo pair (13).
struct BallMeasurement {
  std::uint64_t field = 0;
  double exposure_s = 0;
  Vec3a p{};
};

/// The ball's state (position, velocity), valid at time t_s.
struct BallEstimate {
  double t_s = 0;
  Vec3a p{}, v{};
};

/// The mirror law's output: q_d, q̇_d, q̈_d at time t_s (§3.2, §4.3).
struct Reference {
  double t_s = 0;
  Vec3a q{}, qd{}, qdd{};
  bool active = false;         // false: hold the home configuration
};

/// The model-based torque M q̈_d + C q̇ + G from processor 11 (§4.4).
struct Feedforward {
  double t_s = 0;
  Vec3a tau{};
};

/// The arm's measured state, as processor 10 gathers it from the actuators.
struct ArmSample {
  double t_s = 0;
  Vec3a q{}, qd{};
};

/// One joint's encoder reading, from the motor's interface to its actuator node.
struct JointSample {
  double t_s = 0;
  double q = 0, qd = 0;  // from an encoder that counts (docs/plant.md), qd is NaN: the actuator estimates it
};

/// A torque command to one actuator, or from an actuator to its motor.
struct TorqueCommand {
  double t_s = 0;
  double tau = 0;
};

/// What processor 10 sends towards the user interface each control period.
struct ControlLog {
  double t_s = 0;
  Vec3a q{}, qd{}, q_ref{}, tau{};
};

template <class Ar>
void serialize(Ar& ar, FieldScene& m) { ar(m.camera, m.field, m.exposure_s, m.ball, m.ball_v, m.ball_visible); }
template <class Ar>
void serialize(Ar& ar, ImageCentroid& m) { ar(m.camera, m.field, m.exposure_s, m.u, m.v, m.du, m.dv, m.found, m.pixels); }
template <class Ar>
void serialize(Ar& ar, BallMeasurement& m) { ar(m.field, m.exposure_s, m.p); }
template <class Ar>
void serialize(Ar& ar, BallEstimate& m) { ar(m.t_s, m.p, m.v); }
template <class Ar>
void serialize(Ar& ar, Reference& m) { ar(m.t_s, m.q, m.qd, m.qdd, m.active); }
template <class Ar>
void serialize(Ar& ar, Feedforward& m) { ar(m.t_s, m.tau); }
template <class Ar>
void serialize(Ar& ar, ArmSample& m) { ar(m.t_s, m.q, m.qd); }
template <class Ar>
void serialize(Ar& ar, JointSample& m) { ar(m.t_s, m.q, m.qd); }
template <class Ar>
void serialize(Ar& ar, TorqueCommand& m) { ar(m.t_s, m.tau); }
template <class Ar>
void serialize(Ar& ar, ControlLog& m) { ar(m.t_s, m.q, m.qd, m.q_ref, m.tau); }

}  // namespace nodes
