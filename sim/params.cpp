// sim/params.cpp: the default parameter set (docs/plant.md) and its validation.
#include "sim/params.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "sim/camera.hpp"

namespace sim {

PlantParams default_params() {
  PlantParams p;
  p.ball = {.radius_m = 0.020,
            .mass_kg = 0.0027,
            .restitution = 0.7,
            .drag_coefficient = 0.5,
            .drag_on = false,
            .air_density_kg_m3 = 1.2};
  p.gravity = {.magnitude_m_s2 = 9.81, .tilt_rad = 0.0, .tilt_azimuth_rad = 0.0};
  p.paddle = {.s_min_m = 0.30, .s_max_m = 0.70, .half_width_m = 0.10, .normal_noise_rad = 0.005};
  p.arm.d2_m = 0.05;
  p.arm.dg_m = 0.06;
  p.arm.rotor_inertia_kg_m2 = 0.30;
  p.arm.upper = {.mass_kg = 4.0, .com_m = Vec3(0, 0, 0.15), .inertia_kg_m2 = Vec3(0.040, 0.040, 0.004)};
  p.arm.paddle = {.mass_kg = 1.0, .com_m = Vec3(0.03, 0, 0.45), .inertia_kg_m2 = Vec3(0.017, 0.013, 0.0035)};
  p.arm.torque_limit_Nm = Vec3(40, 60, 10);
  p.arm.viscous_friction_Nm_s = Vec3(0.2, 0.2, 0.05);
  p.arm.joint_min_rad = Vec3(-2 * kPi, -kPi, -kPi / 2);
  p.arm.joint_max_rad = Vec3(2 * kPi, 0.3, kPi / 2);
  p.arm.velocity_limit_rad_s = Vec3(20, 20, 20);
  p.arm.encoder_counts_per_rev = 65536;
  p.arm.actuator_bandwidth_hz = 200;
  const Vec3 aim(0.5, 0.0, 0.35);
  CameraParams cam{.name = "left",
                   .position_m = Vec3(0.0, -2.2, 0.6),
                   .look_at_m = aim,
                   .up = Vec3::UnitZ(),
                   .fx_px = 1024,
                   .fy_px = 512,
                   .width_px = 512,
                   .height_px = 256,
                   .shutter_s = 1.0 / 2000,
                   .pixel_noise = 8,
                   .ball_grey = 230,
                   .background_grey = 20};
  p.cameras.push_back(cam);
  cam.name = "right";
  cam.position_m = Vec3(1.0, -2.2, 0.6);
  p.cameras.push_back(cam);
  p.field_rate_hz = 60;
  p.floor_z_m = -0.30;
  p.max_step_s = 0.001;
  p.target_apex_m = Vec3(0.5, 0.0, p.arm.dg_m + p.ball.radius_m + 0.60);
  p.seed = 1;
  return p;
}

Vec3 gravity_vector(const GravityParams& g) {
  const double st = std::sin(g.tilt_rad);
  return g.magnitude_m_s2 *
         Vec3(st * std::cos(g.tilt_azimuth_rad), st * std::sin(g.tilt_azimuth_rad), -std::cos(g.tilt_rad));
}

namespace {
[[noreturn]] void bad(const std::string& name, const std::string& value, const std::string& valid) {
  throw std::invalid_argument(fmt::format("plant parameter {} = {} is out of range; valid: {}", name, value, valid));
}
void check(bool ok, const std::string& name, double value, const std::string& valid) {
  if (!ok || std::isnan(value)) bad(name, fmt::format("{}", value), valid);
}
void check_vec(const Vec3& v, const std::string& name, double lo, const std::string& valid, bool strict) {
  for (int i = 0; i < 3; ++i) {
    check(strict ? v[i] > lo : v[i] >= lo, fmt::format("{}[{}]", name, i), v[i], valid);
  }
}
void check_body(const BodyParams& b, const std::string& name) {
  check(b.mass_kg > 0, name + ".mass_kg", b.mass_kg, "> 0");
  check_vec(b.inertia_kg_m2, name + ".inertia_kg_m2", 0, ">= 0", false);
}
}  // namespace

void PlantParams::validate() const {
  check(ball.radius_m > 0 && ball.radius_m <= 0.1, "ball.radius_m", ball.radius_m, "0 to 0.1 (exclusive of 0)");
  check(ball.mass_kg > 0, "ball.mass_kg", ball.mass_kg, "> 0");
  check(ball.restitution >= 0 && ball.restitution <= 1, "ball.restitution", ball.restitution, "0 to 1");
  check(ball.drag_coefficient >= 0, "ball.drag_coefficient", ball.drag_coefficient, ">= 0");
  check(ball.air_density_kg_m3 >= 0, "ball.air_density_kg_m3", ball.air_density_kg_m3, ">= 0");
  check(gravity.magnitude_m_s2 > 0, "gravity.magnitude_m_s2", gravity.magnitude_m_s2, "> 0");
  check(gravity.tilt_rad >= 0 && gravity.tilt_rad <= 0.2, "gravity.tilt_rad", gravity.tilt_rad, "0 to 0.2");
  check(paddle.s_min_m >= 0, "paddle.s_min_m", paddle.s_min_m, ">= 0");
  check(paddle.s_max_m > paddle.s_min_m, "paddle.s_max_m", paddle.s_max_m, fmt::format("> paddle.s_min_m ({})", paddle.s_min_m));
  check(paddle.half_width_m > 0, "paddle.half_width_m", paddle.half_width_m, "> 0");
  check(paddle.normal_noise_rad >= 0 && paddle.normal_noise_rad <= 0.2, "paddle.normal_noise_rad",
        paddle.normal_noise_rad, "0 to 0.2");
  check(arm.d2_m >= 0, "arm.d2_m", arm.d2_m, ">= 0");
  check(arm.dg_m >= 0, "arm.dg_m", arm.dg_m, ">= 0");
  check(arm.rotor_inertia_kg_m2 > 0, "arm.rotor_inertia_kg_m2", arm.rotor_inertia_kg_m2, "> 0");
  check_body(arm.upper, "arm.upper");
  check_body(arm.paddle, "arm.paddle");
  check_vec(arm.torque_limit_Nm, "arm.torque_limit_Nm", 0, "> 0", true);
  check_vec(arm.viscous_friction_Nm_s, "arm.viscous_friction_Nm_s", 0, ">= 0", false);
  check_vec(arm.velocity_limit_rad_s, "arm.velocity_limit_rad_s", 0, "> 0", true);
  check(arm.encoder_counts_per_rev == 0 || (arm.encoder_counts_per_rev >= 16 && arm.encoder_counts_per_rev <= 1e9),
        "arm.encoder_counts_per_rev", arm.encoder_counts_per_rev, "0 (ideal) or 16 to 1e9");
  check(arm.actuator_bandwidth_hz == 0 || (arm.actuator_bandwidth_hz >= 1 && arm.actuator_bandwidth_hz <= 1e6),
        "arm.actuator_bandwidth_hz", arm.actuator_bandwidth_hz, "0 (ideal) or 1 to 1e6");
  for (int i = 0; i < 3; ++i) {
    check(arm.joint_max_rad[i] > arm.joint_min_rad[i], fmt::format("arm.joint_max_rad[{}]", i), arm.joint_max_rad[i],
          fmt::format("> arm.joint_min_rad[{}] ({})", i, arm.joint_min_rad[i]));
  }
  check(field_rate_hz > 0 && field_rate_hz <= 1000, "field_rate_hz", field_rate_hz, "0 to 1000 (exclusive of 0)");
  check(max_step_s > 0 && max_step_s <= 0.01, "max_step_s", max_step_s, "0 to 0.01 (exclusive of 0)");
  if (cameras.size() != 2) bad("cameras", fmt::format("{} cameras", cameras.size()), "exactly 2 (left, right)");
  // Both cameras must see the whole vertical juggle: its apex and its impact point.
  const Vec3 impact(target_apex_m.x(), target_apex_m.y(), arm.dg_m + ball.radius_m);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const CameraParams& c = cameras[i];
    const std::string n = fmt::format("cameras[{}]", i);
    check(c.fx_px > 0, n + ".fx_px", c.fx_px, "> 0");
    check(c.fy_px > 0, n + ".fy_px", c.fy_px, "> 0");
    check(c.width_px > 0 && c.width_px <= 4096, n + ".width_px", c.width_px, "1 to 4096");
    check(c.height_px > 0 && c.height_px <= 4096, n + ".height_px", c.height_px, "1 to 4096");
    check(c.shutter_s >= 0 && c.shutter_s < 1 / field_rate_hz, n + ".shutter_s", c.shutter_s,
          fmt::format("0 (an instant: no blur) to 1/field_rate_hz ({:.4f} s)", 1 / field_rate_hz));
    check(c.pixel_noise >= 0, n + ".pixel_noise", c.pixel_noise, ">= 0");
    check(c.ball_grey > 0 && c.ball_grey <= 255, n + ".ball_grey", c.ball_grey, "0 to 255 (exclusive of 0)");
    check(c.background_grey >= 0 && c.background_grey < c.ball_grey, n + ".background_grey", c.background_grey,
          fmt::format("0 to the ball's grey ({}), exclusive", c.ball_grey));
    const Vec3 axis = c.look_at_m - c.position_m;
    if (axis.norm() < 1e-6 || axis.normalized().cross(c.up).norm() < 1e-6) {
      throw std::invalid_argument("plant parameter " + n + ".look_at_m: the camera looks straight along its up vector "
                                  "or at itself; valid: a point away from the camera, off its up vector");
    }
    const Camera cam(c);
    for (const auto& [what, x] : {std::pair{"target apex", target_apex_m}, std::pair{"impact point", impact}}) {
      const auto px = cam.project(x);
      if (!px || !cam.in_field(*px, 10)) {
        throw std::invalid_argument(fmt::format(
            "plant parameter {} ({}): the camera cannot see the {} ({:.3f}, {:.3f}, {:.3f}), which {}; valid: a pose "
            "that puts it inside the {}x{} field, 10 pixels from its edges",
            n, c.name, what, x.x(), x.y(), x.z(),
            px ? fmt::format("falls at pixel ({:.1f}, {:.1f})", px->x(), px->y()) : std::string("is behind it"),
            c.width_px, c.height_px));
      }
    }
  }
}

}  // namespace sim
