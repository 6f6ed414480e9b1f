// nodes/scenario.cpp: reading a topology file's [scenario] table.
#include "nodes/scenario.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <random>

#include "sim/kinematics.hpp"
#include "topology/reading.hpp"

namespace nodes {

using sim::Vec3;

namespace {

// The value's place in the file, or the `--set` that gave it.
topology::Where place(const topology::Topology& topo, const toml::node& n) { return topology::where(topo.file, n.source()); }

// Every number of the scenario is finite and in its range, or the file is refused.
double checked(const toml::node& n, const std::string& what, double lo, double hi, const topology::Topology& topo) {
  if (!n.is_number()) throw topology::Error(place(topo, n), fmt::format("scenario {} must be a number", what));
  const double v = topology::number_of(n);
  if (!(v >= lo && v <= hi)) {  // NaN fails both
    throw topology::Error(place(topo, n), fmt::format("scenario {} = {} is out of range; valid: {} to {}", what, topology::number_text(n), lo, hi));
  }
  return v;
}

// `in` names the table inside [scenario] the key is in ("perturbation "), if any.
double number(const toml::table& t, const char* key, double fallback, double lo, double hi, const topology::Topology& topo,
              const char* in = "") {
  const toml::node* n = t.get(key);
  return n ? checked(*n, fmt::format("{}'{}'", in, key), lo, hi, topo) : fallback;
}

// Three numbers, the i-th in [lo[i], hi[i]].
sim::Vec3 vec3(const toml::table& t, const char* key, sim::Vec3 fallback, const Vec3& lo, const Vec3& hi,
               const topology::Topology& topo, const char* in = "") {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a || a->size() != 3) {
    throw topology::Error(place(topo, *n), fmt::format("scenario {}'{}' must be three numbers, like [0.5, 0.0, 0.68]", in, key));
  }
  sim::Vec3 v;
  for (int i = 0; i < 3; ++i) {
    v[i] = checked((*a)[static_cast<std::size_t>(i)], fmt::format("{}'{}'[{}]", in, key, i), lo[i], hi[i], topo);
  }
  return v;
}

// 0 (ideal) or a number in [lo, hi].
double ideal_or(const toml::table& t, const char* key, double fallback, double lo, double hi, const topology::Topology& topo) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  if (!n->is_number()) throw topology::Error(place(topo, *n), fmt::format("scenario '{}' must be a number", key));
  const double v = topology::number_of(*n);
  if (!(v == 0 || (v >= lo && v <= hi))) {
    throw topology::Error(place(topo, *n),
                          fmt::format("scenario '{}' = {} is out of range; valid: 0 (ideal) or {} to {}", key, topology::number_text(*n), lo, hi));
  }
  return v;
}

Vec3 all(double x) { return {x, x, x}; }

// The longest run, s (patchpanel run --duration): an impulse later than that never comes.
constexpr double kLongestRun_s = 1e7;

}  // namespace

sim::ArmParams believed_arm(const sim::ArmParams& arm, double error, std::uint64_t seed) {
  // Its own stream: the same seed gives the same model on every host.
  std::mt19937_64 rng(seed ^ 0x6d6f64656c5f6172ull);
  std::uniform_real_distribution<double> u(-1, 1);
  auto off = [&](double& x) { x *= 1 + error * u(rng); };
  sim::ArmParams m = arm;
  off(m.rotor_inertia_kg_m2);
  for (sim::BodyParams* b : {&m.upper, &m.paddle}) {
    off(b->mass_kg);
    for (int i = 0; i < 3; ++i) off(b->inertia_kg_m2[i]);
  }
  for (int i = 0; i < 3; ++i) off(m.viscous_friction_Nm_s[i]);
  return m;
}

Scenario scenario_from(const topology::Topology& t, std::uint64_t seed) {
  Scenario s;
  const toml::table& sc = t.scenario;
  topology::check_keys(sc,
                       {"target_apex_m", "ball_start_m", "ball_velocity_m_s", "paddle_noise_rad", "gravity_tilt_rad",
                        "pixel_noise", "background_grey", "shutter_s", "reserve_after_s", "hit_tolerance", "encoder_counts_per_rev",
                        "actuator_bandwidth_hz", "model_error", "camera_position_error_m", "camera_angle_error_rad",
                        "camera_focal_error", "arm_offset_error_m", "perturbations", "home_q"},
                       t.file, "[scenario]");
  sim::PlantParams& p = s.plant;
  p.seed = seed;
  // Positions within 10 m of the base, speeds under 100 m/s: the arm reaches about 1 m.
  p.target_apex_m = vec3(sc, "target_apex_m", p.target_apex_m, all(-10), all(10), t);
  p.paddle.normal_noise_rad = number(sc, "paddle_noise_rad", p.paddle.normal_noise_rad, 0, 0.2, t);
  p.gravity.tilt_rad = number(sc, "gravity_tilt_rad", kGravityTilt_rad, 0, 0.2, t);
  std::mt19937_64 tilt_rng(seed ^ 0x67726176697479ull);  // its own stream
  p.gravity.tilt_azimuth_rad = std::uniform_real_distribution<double>(0, 2 * sim::kPi)(tilt_rng);
  for (auto& c : p.cameras) {
    c.pixel_noise = number(sc, "pixel_noise", c.pixel_noise, 0, 255, t);
    c.background_grey = number(sc, "background_grey", c.background_grey, 0, c.ball_grey - 1, t);
    c.shutter_s = number(sc, "shutter_s", c.shutter_s, 0, 0.01, t);
  }
  s.ball_start_m = vec3(sc, "ball_start_m", p.target_apex_m, all(-10), all(10), t);
  s.ball_velocity_m_s = vec3(sc, "ball_velocity_m_s", sim::Vec3::Zero(), all(-100), all(100), t);
  s.reserve_after_s = number(sc, "reserve_after_s", s.reserve_after_s, 0, 1e6, t);
  s.hit_tolerance = number(sc, "hit_tolerance", s.hit_tolerance, 0.01, 1, t);
  p.arm.encoder_counts_per_rev = ideal_or(sc, "encoder_counts_per_rev", p.arm.encoder_counts_per_rev, 16, 1e9, t);
  p.arm.actuator_bandwidth_hz = ideal_or(sc, "actuator_bandwidth_hz", p.arm.actuator_bandwidth_hz, 1, 1e6, t);
  s.model_error = number(sc, "model_error", s.model_error, 0, 0.5, t);
  s.errors.camera_position_m = number(sc, "camera_position_error_m", s.errors.camera_position_m, 0, 0.2, t);
  s.errors.camera_angle_rad = number(sc, "camera_angle_error_rad", s.errors.camera_angle_rad, 0, 0.1, t);
  s.errors.camera_focal = number(sc, "camera_focal_error", s.errors.camera_focal, 0, 0.3, t);
  s.errors.arm_offset_m = number(sc, "arm_offset_error_m", s.errors.arm_offset_m, 0, 0.03, t);
  // The world as built; the juggler knows the drawings.
  s.believed = {p.cameras, {p.arm.d2_m, p.arm.dg_m}};
  if (const toml::node* n = sc.get("perturbations")) {
    const toml::array* a = n->as_array();
    if (!a) {
      throw topology::Error(place(t, *n), "scenario 'perturbations' must be an array of tables, like [{ t_s = 10, dv_m_s = [0.3, 0, 0] }]");
    }
    for (const toml::node& e : *a) {
      const toml::table* x = e.as_table();
      if (!x || !x->get("t_s") || !x->get("dv_m_s")) {
        throw topology::Error(place(t, e), "each scenario perturbation must be a table with t_s and dv_m_s, like { t_s = 10, dv_m_s = [0.3, 0, 0] }");
      }
      topology::check_keys(*x, {"t_s", "dv_m_s"}, t.file, "a scenario perturbation");
      s.perturbations.push_back({number(*x, "t_s", 0, 0, kLongestRun_s, t, "perturbation "),
                                 vec3(*x, "dv_m_s", Vec3::Zero(), all(-100), all(100), t, "perturbation ")});
    }
  }
  // What the plant's own check finds wrong here comes from the target (where the cameras
  // must see it): point there.
  const toml::node* target = sc.get("target_apex_m");
  const topology::Where target_where = target ? place(t, *target) : t.scenario_where;
  try {
    p.validate();  // the world as drawn
  } catch (const std::invalid_argument& e) {
    throw topology::Error(target_where, e.what());
  }
  const sim::Calibration built = sim::perturbed(s.believed, s.errors, seed);
  p.cameras = built.cameras;
  p.arm.d2_m = built.arm.d2_m;
  p.arm.dg_m = built.arm.dg_m;
  try {
    p.validate();  // and as built
  } catch (const std::invalid_argument& e) {
    throw topology::Error(target_where, fmt::format("as built (the calibration errors of seed {}): {}", seed, e.what()));
  }
  // Home: the paddle horizontal under the target, where the ball is first met.
  const sim::ArmGeometry geo = s.believed.arm;  // where the juggler thinks it is
  const Vec3 under(p.target_apex_m.x(), p.target_apex_m.y(), geo.dg_m);
  const auto ik = sim::inverse_kinematics(geo, under, 0.0);
  if (!ik) throw topology::Error(target_where, "scenario target_apex_m is out of the arm's reach");
  s.home_q = vec3(sc, "home_q", ik->q, p.arm.joint_min_rad, p.arm.joint_max_rad, t);
  s.model_arm = believed_arm(p.arm, s.model_error, seed);
  believe(s, s.believed);
  return s;
}

void believe(Scenario& s, const sim::Calibration& k) {
  s.believed = k;
  s.model_arm.d2_m = k.arm.d2_m;
  s.model_arm.dg_m = k.arm.dg_m;
}

bool needs_calibration(const Scenario& s) {
  const sim::CalibrationErrors& e = s.errors;
  return e.camera_position_m > 0 || e.camera_angle_rad > 0 || e.camera_focal > 0 || e.arm_offset_m > 0 ||
         s.plant.gravity.tilt_rad > 0;
}

CalibrationRun calibrate(Scenario& s, int poses, std::uint64_t seed, sim::Cost cost) {
  const auto start = std::chrono::steady_clock::now();
  CalibrationRun r;
  const sim::Calibration truth{s.plant.cameras, {s.plant.arm.d2_m, s.plant.arm.dg_m}};
  const auto obs = sim::observe(truth, s.believed, s.home_q, poses, seed, s.plant.arm.encoder_counts_per_rev);
  r.poses_seen = obs.size();
  r.before = sim::accuracy(truth, s.believed, s.plant.target_apex_m, obs);
  r.fit = sim::fit(s.believed, obs, cost);
  r.after = sim::accuracy(truth, r.fit.k, s.plant.target_apex_m, obs);
  const sim::Vec3 down = sim::gravity_vector(s.plant.gravity).normalized();
  auto angle = [&](const sim::Vec3& v) { return std::atan2(v.cross(down).norm(), v.dot(down)); };
  r.gravity_before_rad = angle(s.believed.gravity_direction);
  if (r.fit.converged) {
    // The plumb bob, 25 cm of line, its knot 5 cm under the target apex (the middle of
    // what the cameras see) and 10 cm about it on a 3 × 3 grid, 4 fields each. Where the
    // cameras see none of those (a target near a field's top), it is hung lower.
    std::optional<sim::Vec3> g;
    for (const double below : {0.05, 0.20, 0.35}) {
      std::vector<sim::Vec3> knots;
      for (int i = -1; i <= 1; ++i) {
        for (int j = -1; j <= 1; ++j) knots.push_back(s.plant.target_apex_m + sim::Vec3(0.1 * i, 0.1 * j, -below));
      }
      g = sim::plumb_bob(s.plant.cameras, r.fit.k.cameras, down, knots, 0.25, 4, seed);
      if (g) break;
    }
    if (g) {
      r.fit.k.gravity_direction = *g;
      r.gravity_after_rad = angle(*g);
    } else {
      r.fit.converged = false;
      r.fit.why = "the plumb bob, hung under the target apex, is not seen by both cameras";
    }
  }
  if (r.fit.converged) {
    believe(s, r.fit.k);
    s.calibrated = true;
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace nodes
