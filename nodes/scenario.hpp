// nodes/scenario.hpp: the world a run of the juggler starts in, read from a topology
// file's [scenario] table (docs/juggler.md).
#pragma once

#include <cstdint>
#include <vector>

#include "sim/calibration.hpp"
#include "sim/params.hpp"
#include "sim/types.hpp"
#include "topology/topology.hpp"

namespace nodes {

/// An impulse on the ball in flight.
struct Perturbation {
  double t_s;
  sim::Vec3 dv_m_s;
};

/// The scenario: the world's parameters and where the ball starts (docs/juggler.md).
struct Scenario {
  sim::PlantParams plant = sim::default_params();
  sim::Vec3 ball_start_m{0.5, 0.0, 0.68};
  sim::Vec3 ball_velocity_m_s{0, 0, 0};
  sim::Joints home_q{0, 0, 0};            // filled from the target by default
  double reserve_after_s = 1.0;           // a dropped ball is served again after this
  double hit_tolerance = 0.25;            // a hit rises to the target within this fraction of the rise
  double model_error = 0.10;              // the controller's arm model is off by up to this fraction
  sim::ArmParams model_arm = plant.arm;   // the arm as the controller believes it (model_error, believed.arm)
  // The cameras and the arm as built differ from their drawings by these (seeded); the
  // plant is the world as built, the juggler knows `believed`: the drawings, until a
  // calibration replaces them (calibrate(), or a file of `patchpanel calibrate`).
  sim::CalibrationErrors errors{0.05, 0.035, 0.10, 0.01};
  sim::Calibration believed{plant.cameras, {plant.arm.d2_m, plant.arm.dg_m}};
  bool calibrated = false;
  std::vector<Perturbation> perturbations;
};

/// Gravity's tilt from the base axis in the world as built, by default (its azimuth is
/// drawn from the seed). The paper finds the tilt ("spurious acceleration of the ball in
/// both the x and y directions", §3.2) but gives no size: 0.01 rad drifts the ball about
/// a centimetre sideways in one flight, which Figure 2 would show.
constexpr double kGravityTilt_rad = 0.01;

/// Gravity as the juggler believes it: its magnitude along the believed direction (the
/// base axis until calibrated).
inline sim::Vec3 believed_gravity(const Scenario& s) {
  return s.plant.gravity.magnitude_m_s2 * s.believed.gravity_direction;
}

/// The arm as a controller believes it: each mass, inertia and friction coefficient of
/// `arm` off by a factor 1 + error·u, u uniform in [-1, 1], drawn from `seed`.
sim::ArmParams believed_arm(const sim::ArmParams& arm, double error, std::uint64_t seed);

/// Reads a topology file's [scenario] table (plus the seed) into a Scenario.
Scenario scenario_from(const topology::Topology& t, std::uint64_t seed);

/// The juggler's knowledge of cameras and arm made `k` (and the controller's model with it).
void believe(Scenario& s, const sim::Calibration& k);

/// Whether the world as built differs from the drawings (any calibration error above 0).
bool needs_calibration(const Scenario& s);

/// Appendix A's calibration of `s`'s world from the drawings (sim/calibration.hpp):
/// `poses` poses, the image-space cost; then the plumb bob, hung at nine places 5 cm
/// under the target apex (20 or 35 cm if the cameras see none there), seen through the
/// fitted cameras, gives gravity's direction. The result is believed if
/// the fit converged (and the plumb bob was seen: else `fit.converged` is false and
/// `fit.why` says so).
struct CalibrationRun {
  sim::Fit fit;
  sim::Accuracy before, after;
  double gravity_before_rad = 0, gravity_after_rad = 0;  // angle between believed and true gravity
  std::size_t poses_seen = 0;
  double seconds = 0;
};
CalibrationRun calibrate(Scenario& s, int poses = 40, std::uint64_t seed = 1, sim::Cost cost = sim::Cost::image);

}  // namespace nodes
