// nodes/scenario.cpp: reading a topology file's [scenario] table.
#include "nodes/scenario.hpp"

#include <fmt/format.h>

#include "sim/kinematics.hpp"

namespace nodes {

using sim::Vec3;

namespace {
sim::Vec3 vec3(const toml::table& t, const char* key, sim::Vec3 fallback, const topology::Topology& topo) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  const toml::array* a = n->as_array();
  if (!a || a->size() != 3 || !(*a)[0].value<double>() || !(*a)[1].value<double>() || !(*a)[2].value<double>()) {
    throw topology::Error({topo.file, static_cast<int>(n->source().begin.line), static_cast<int>(n->source().begin.column)},
                          fmt::format("scenario '{}' must be three numbers, like [0.5, 0.0, 0.68]", key));
  }
  return {*(*a)[0].value<double>(), *(*a)[1].value<double>(), *(*a)[2].value<double>()};
}
double number(const toml::table& t, const char* key, double fallback, const topology::Topology& topo) {
  const toml::node* n = t.get(key);
  if (!n) return fallback;
  const auto v = n->value<double>();
  if (!v) {
    throw topology::Error({topo.file, static_cast<int>(n->source().begin.line), static_cast<int>(n->source().begin.column)},
                          fmt::format("scenario '{}' must be a number", key));
  }
  return *v;
}
}  // namespace

Scenario scenario_from(const topology::Topology& t, std::uint64_t seed) {
  Scenario s;
  const toml::table& sc = t.scenario;
  sim::PlantParams& p = s.plant;
  p.seed = seed;
  p.target_apex_m = vec3(sc, "target_apex_m", p.target_apex_m, t);
  p.paddle.normal_noise_rad = number(sc, "paddle_noise_rad", p.paddle.normal_noise_rad, t);
  p.gravity.tilt_rad = number(sc, "gravity_tilt_rad", p.gravity.tilt_rad, t);
  for (auto& c : p.cameras) c.pixel_noise = number(sc, "pixel_noise", c.pixel_noise, t);
  s.ball_start_m = vec3(sc, "ball_start_m", p.target_apex_m, t);
  s.ball_velocity_m_s = vec3(sc, "ball_velocity_m_s", sim::Vec3::Zero(), t);
  s.reserve_after_s = number(sc, "reserve_after_s", s.reserve_after_s, t);
  if (const toml::array* a = sc["perturbations"].as_array()) {
    for (const toml::node& n : *a) {
      const toml::table* e = n.as_table();
      if (!e) continue;
      s.perturbations.push_back({number(*e, "t_s", 0, t), vec3(*e, "dv_m_s", sim::Vec3::Zero(), t)});
    }
  }
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw topology::Error(t.scenario_where, e.what());
  }
  // Home: the paddle horizontal under the target, where the ball is first met.
  const sim::ArmGeometry geo{p.arm.d2_m, p.arm.dg_m};
  const Vec3 under(p.target_apex_m.x(), p.target_apex_m.y(), p.arm.dg_m);
  const auto ik = sim::inverse_kinematics(geo, under, 0.0);
  if (!ik) throw topology::Error(t.scenario_where, "scenario target_apex_m is out of the arm's reach");
  s.home_q = vec3(sc, "home_q", ik->q, t);
  return s;
}

}  // namespace nodes
