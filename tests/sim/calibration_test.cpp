// Appendix A's calibration: from eyeball guesses to the world as built.
#include "sim/calibration.hpp"

#include <doctest/doctest.h>

#include "sim/kinematics.hpp"

using sim::Vec3;

namespace {
struct World {
  sim::PlantParams p = sim::default_params();
  sim::Calibration nominal{p.cameras, {p.arm.d2_m, p.arm.dg_m}};
  sim::Joints home = sim::inverse_kinematics(nominal.arm, Vec3(p.target_apex_m.x(), p.target_apex_m.y(), p.arm.dg_m), 0)->q;
  // The guesses: off by up to 5 cm, 5° and 10 % of focal length; the arm's offsets by 1 cm.
  sim::CalibrationErrors errors{0.05, 5 * sim::kPi / 180, 0.10, 0.01};
};
}  // namespace

TEST_CASE("a rotated camera turns about its focal point, and a zero rotation changes nothing") {
  World w;
  const sim::CameraParams& c = w.nominal.cameras[0];
  const sim::CameraParams same = sim::rotated(c, Vec3::Zero());
  CHECK(same.look_at_m == c.look_at_m);
  const Vec3 axis = Vec3(0.3, -0.2, 0.9).normalized();
  const sim::CameraParams r = sim::rotated(sim::rotated(c, 0.1 * axis), -0.1 * axis);
  CHECK((sim::Camera(r).rotation() - sim::Camera(c).rotation()).norm() < 1e-12);
  CHECK(r.position_m == c.position_m);
}

TEST_CASE("the image-space fit recovers the cameras and the arm from eyeball guesses to a millimetre") {
  World w;
  for (std::uint64_t seed : {1, 2, 3}) {
    CAPTURE(seed);
    const sim::Calibration truth = sim::perturbed(w.nominal, w.errors, seed);
    const auto obs = sim::observe(truth, w.nominal, w.home, 40, seed);
    REQUIRE(obs.size() == 40);
    const sim::Accuracy before = sim::accuracy(truth, w.nominal, w.p.target_apex_m, obs);
    const sim::Fit f = sim::fit(w.nominal, obs, sim::Cost::image);
    const sim::Accuracy after = sim::accuracy(truth, f.k, w.p.target_apex_m, obs);
    MESSAGE("before: ", before.triangulation_rms_mm, " mm rms; after: ", after.triangulation_rms_mm, " mm rms, max ",
            after.triangulation_max_mm, "; kinematics ", after.kinematics_rms_mm, " mm; ", f.cost.size() - 1,
            " iterations, ", f.rms_px, " px: ", f.why);
    CHECK(f.converged);
    CHECK(before.triangulation_rms_mm > 20);  // the guesses are far off
    CHECK(after.triangulation_rms_mm <= 1.0);
    CHECK(after.kinematics_rms_mm <= 1.0);
    CHECK(f.rms_px < 0.3);  // the centroids' own error
    CHECK(f.cost.back() < f.cost.front());
  }
}

TEST_CASE("from the truth itself the fit stays where it is: the cost there is the centroids' noise alone") {
  World w;
  const sim::Calibration truth = sim::perturbed(w.nominal, w.errors, 4);
  const auto obs = sim::observe(truth, truth, w.home, 40, 4);
  const sim::Fit f = sim::fit(truth, obs, sim::Cost::image);
  CHECK(sim::accuracy(truth, f.k, w.p.target_apex_m, obs).triangulation_rms_mm < 1.0);
  CHECK(f.rms_px < 0.3);
}

TEST_CASE("too few poses seen is said, not fitted") {
  World w;
  const sim::Calibration truth = sim::perturbed(w.nominal, w.errors, 1);
  const auto obs = sim::observe(truth, w.nominal, w.home, 5, 1);
  const sim::Fit f = sim::fit(w.nominal, obs, sim::Cost::image);
  CHECK_FALSE(f.converged);
  CHECK(f.why == "5 poses seen: too few for 16 parameters (at least 8)");
}

TEST_CASE("the workspace cost, from the same guesses, ends less accurate than the image-space cost (as the paper found)") {
  World w;
  for (std::uint64_t seed : {1, 2, 3}) {
    CAPTURE(seed);
    const sim::Calibration truth = sim::perturbed(w.nominal, w.errors, seed);
    const auto obs = sim::observe(truth, w.nominal, w.home, 40, seed);
    const sim::Fit ws = sim::fit(w.nominal, obs, sim::Cost::workspace);
    const sim::Fit im = sim::fit(w.nominal, obs, sim::Cost::image);
    const sim::Accuracy a = sim::accuracy(truth, ws.k, w.p.target_apex_m, obs);
    const sim::Accuracy b = sim::accuracy(truth, im.k, w.p.target_apex_m, obs);
    MESSAGE("workspace cost: ", a.triangulation_rms_mm, " mm rms, max ", a.triangulation_max_mm, ", ", ws.cost.size() - 1,
            " iterations, ", ws.rms_px, " px; image cost: ", b.triangulation_rms_mm, " mm, ", im.cost.size() - 1, " iterations");
    CHECK(ws.cost.back() < ws.cost.front());
    CHECK(b.triangulation_rms_mm < a.triangulation_rms_mm);
    CHECK(im.rms_px < ws.rms_px);
  }
}

TEST_CASE("the plumb bob finds gravity's direction, tilted any way, to the centroids' precision") {
  World w;
  std::vector<Vec3> knots;  // as nodes::calibrate hangs it: a 3 x 3 grid 10 cm apart, 5 cm under the target
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) knots.push_back(w.p.target_apex_m + Vec3(0.1 * i, 0.1 * j, -0.05));
  }
  sim::GravityParams g = w.p.gravity;
  g.tilt_rad = 0.02;
  for (double azimuth : {0.0, 2.0, 4.0}) {
    CAPTURE(azimuth);
    g.tilt_azimuth_rad = azimuth;
    const Vec3 down = sim::gravity_vector(g).normalized();
    // Through the true cameras: what is left is the thresholded centroids' own error (a
    // tenth of a field row, a milliradian or two), far under the tilt.
    const auto found = sim::plumb_bob(w.nominal.cameras, w.nominal.cameras, down, knots, 0.25, 4, 1);
    REQUIRE(found);
    const double error = std::atan2(found->cross(down).norm(), found->dot(down));
    const double from_axis = std::atan2(found->cross(Vec3(0, 0, -1)).norm(), -found->z());
    MESSAGE("error ", error * 1e3, " mrad; ", from_axis * 1e3, " mrad from the base axis");
    CHECK(error < 3e-3);
    CHECK(std::abs(from_axis - 0.02) < 3e-3);
  }
  // A bead outside a camera's field: not seen, said.
  CHECK_FALSE(sim::plumb_bob(w.nominal.cameras, w.nominal.cameras, Vec3(0, 0, -1), {Vec3(5, 5, 0.7)}, 0.3, 4, 1));
}
