// sim/calibration.hpp: the coordinated camera-arm calibration of the paper's Appendix A.
//
// A marked point on the paddle is seen by both cameras at N joint-space poses; the two
// cameras' poses and focal lengths (k₀) and the arm's geometry (k₁…: d2, dg) are fitted
// by Levenberg-Marquardt (Eigen) on either cost of Appendix A:
//   image space     Σ ‖c_l − p_k₀ ∘ g_k(q_l)‖²       (the paper's, which converges)
//   workspace       Σ ‖p†_k₀(c_l) − g_k(q_l)‖²      (Hollerbach's, "extremely sensitive")
// p_k₀ projects a point into both fields (12); p† is the triangulation (13); g_k is the
// marker's forward kinematics. The marker's place along the paddle (kMarkerS) is known:
// it fixes the scale, which images alone cannot.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/camera.hpp"
#include "sim/kinematics.hpp"
#include "sim/params.hpp"

namespace sim {

/// What calibration estimates: both cameras (pose and focal lengths), the arm's offsets,
/// and the direction of gravity in the base frame (the drawings: along -z, the base axis).
struct Calibration {
  std::vector<CameraParams> cameras;  // left, right
  ArmGeometry arm;
  Vec3 gravity_direction{0, 0, -1};   // a unit vector
};

/// How far the world as built is from its drawings (each a bound of a uniform error).
struct CalibrationErrors {
  double camera_position_m = 0;  // each coordinate of each camera's focal point
  double camera_angle_rad = 0;   // each component of a rotation of each camera
  double camera_focal = 0;       // each camera's focal length, as a fraction
  double arm_offset_m = 0;       // the arm's d2 and dg
};

/// The marker's distance along the paddle from the shoulder (its middle), m.
constexpr double kMarkerS = 0.5;
/// The marker's radius (a reflective ball on the paddle's surface), m.
constexpr double kMarkerRadius = 0.01;

/// The marker's centre at joint angles q: on the paddle's surface at kMarkerS, one
/// marker radius above it.
Vec3 marker_point(const ArmGeometry& arm, const Joints& q);

/// The world as built: `nominal` with each parameter off by a seeded uniform error.
Calibration perturbed(const Calibration& nominal, const CalibrationErrors& e, std::uint64_t seed);

/// The camera `c` turned by a rotation vector (base frame) about its focal point.
CameraParams rotated(const CameraParams& c, const Vec3& rotation_vector);

/// One pose of the arm and where both cameras saw the marker (centroids, pixels).
struct Observation {
  Joints q;
  Pixel left, right;
};

/// The arm visits `poses` seeded joint-space poses near `home`, each kept if the guessed
/// cameras expect the marker inside both fields; the true cameras render it (noise and
/// all) and each field's centroid is found as the pixel processors find the ball. A pose
/// whose marker a camera does not see is skipped. The joint angles recorded are what the
/// encoders read (`encoder_counts_per_rev`, 0: the true angles).
std::vector<Observation> observe(const Calibration& truth, const Calibration& guess, const Joints& home, int poses,
                                 std::uint64_t seed, double encoder_counts_per_rev = 0);

/// The plumb bob's beads: a ping-pong ball at each end of the line, m.
constexpr double kPlumbBeadRadius = 0.02;

/// The paper's plumb bob (§3.2: "trivial workspace cues (a plumb bob) to allow the
/// direction of the gravitational force to be calibrated"): a line hung from each of
/// `knots` in turn, a bead (kPlumbBeadRadius) at the knot and one `length_m` below it
/// along the true `gravity`. Both true cameras render each bead over `fields` fields
/// (their noise differs), the centroids are found as the pixel processors find the ball,
/// and the believed cameras `k` triangulate them (13). The direction from knot to bob of
/// the beads' mean positions, averaged over the knots (a field's rows are 4.4 mm apart
/// at the target: one bead's centroid is off by up to 0.15 of a row, 2.6 mrad over 25 cm
/// of line; hanging the bob in several places averages that down). A knot where a camera
/// does not see a bead is left out; empty if none is left.
std::optional<Vec3> plumb_bob(const std::vector<CameraParams>& truth, const std::vector<CameraParams>& k,
                              const Vec3& gravity, const std::vector<Vec3>& knots, double length_m, int fields,
                              std::uint64_t seed);

enum class Cost { image, workspace };

struct Fit {
  Calibration k;
  std::vector<double> cost;  // after each iteration, the first the guess's
  double rms_px = 0;         // the image-space residual at the end, pixels
  double condition = 0;      // of the cost's Jacobian at the end, each parameter in units of its error's size
  bool converged = false;
  std::string why;           // what the solver said at the end
};

/// Minimises the chosen cost from `guess` over both cameras' poses and focal lengths
/// and the arm's d2 and dg (16 parameters). Converged: the solver stopped at a minimum
/// and the image residual there is under 1 px rms.
Fit fit(const Calibration& guess, const std::vector<Observation>& obs, Cost cost, int max_iterations = 200);

/// Workspace accuracy: points of the volume the ball flies through (around `target`,
/// from the paddle up to the apex), projected by the true cameras and triangulated with
/// `k`'s, against where they are; and the marker's place by `k`'s kinematics against the
/// truth's, at `obs`'s poses. RMS and max, mm.
struct Accuracy {
  double triangulation_rms_mm, triangulation_max_mm;
  double kinematics_rms_mm, kinematics_max_mm;
};
Accuracy accuracy(const Calibration& truth, const Calibration& k, const Vec3& target, const std::vector<Observation>& obs);

}  // namespace sim
