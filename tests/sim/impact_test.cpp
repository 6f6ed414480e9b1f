#include "sim/plant.hpp"

#include <doctest/doctest.h>

#include <random>

#include "sim/kinematics.hpp"

using sim::Joints;
using sim::Vec3;

namespace {
// A plant whose arm holds still: the paddle horizontal under the target, gravity
// compensated, and no imperfection unless asked.
struct Still {
  sim::PlantParams p;
  sim::Plant plant;
  Joints q;
  Joints hold;
  explicit Still(sim::PlantParams params) : p(params), plant(p) {
    const Vec3 under(p.target_apex_m.x(), p.target_apex_m.y(), p.arm.dg_m);
    q = sim::inverse_kinematics({p.arm.d2_m, p.arm.dg_m}, under, 0.0)->q;
    hold = plant.dynamics().gravity_torque(q);
  }
  static sim::PlantParams perfect() {
    sim::PlantParams p = sim::default_params();
    p.paddle.normal_noise_rad = 0;
    p.arm.actuator_bandwidth_hz = 0;  // the holding torque from the start: a paddle that does not sag
    return p;
  }
};
}  // namespace

TEST_CASE("an impact keeps the tangential velocity and reverses the relative normal one times α") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> u(0, 2);
  for (int i = 0; i < 100; ++i) {
    const Vec3 n = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 ball(u(rng), u(rng), u(rng)), paddle(u(rng), u(rng), u(rng));
    const double alpha = std::uniform_real_distribution<double>(0, 1)(rng);
    const Vec3 after = sim::impact_velocity(ball, paddle, n, alpha);
    const Vec3 rel_before = ball - paddle, rel_after = after - paddle;
    CHECK((rel_after - rel_after.dot(n) * n - (rel_before - rel_before.dot(n) * n)).norm() < 1e-12);
    CHECK(rel_after.dot(n) == doctest::Approx(-alpha * rel_before.dot(n)).epsilon(1e-12));
  }
}

TEST_CASE("a ball dropped on a still horizontal paddle bounces back to α² of its height") {
  Still w(Still::perfect());
  const double drop_m = 0.5;
  const Vec3 contact_centre = sim::paddle_point({w.p.arm.d2_m, w.p.arm.dg_m}, w.q, 0.5) + w.p.ball.radius_m * Vec3::UnitZ();
  w.plant.reset({w.q, Joints::Zero()}, {contact_centre + drop_m * Vec3::UnitZ(), Vec3::Zero()});
  double apex = -1;
  bool rising = false;
  for (int i = 1; i <= 1200 && apex < 0; ++i) {
    w.plant.advance_to(0.001 * i, w.hold);
    if (!w.plant.impacts().empty() && w.plant.ball().v.z() > 0) rising = true;
    if (rising && w.plant.ball().v.z() <= 0) apex = w.plant.ball().p.z() - contact_centre.z();
  }
  REQUIRE(w.plant.impacts().size() == 1);
  const sim::Impact& imp = w.plant.impacts().front();
  // Found at its exact time and place: the ball's centre one radius above the paddle.
  CHECK(imp.t_s == doctest::Approx(std::sqrt(2 * drop_m / 9.81)).epsilon(1e-7));
  CHECK(imp.ball_m.z() == doctest::Approx(contact_centre.z()).epsilon(1e-7));
  CHECK(imp.s_m == doctest::Approx(0.5).epsilon(1e-6));
  const double alpha = w.p.ball.restitution;
  CHECK(apex == doctest::Approx(alpha * alpha * drop_m).epsilon(2e-3));  // to the 1 ms sampling of the apex
}

TEST_CASE("a ball that falls beside the paddle misses it") {
  Still w(Still::perfect());
  const sim::ArmGeometry geo{w.p.arm.d2_m, w.p.arm.dg_m};
  for (const auto& [lateral, s] : {std::pair{0.0, w.p.paddle.s_max_m + 0.03}, std::pair{w.p.paddle.half_width_m + 0.03, 0.5}}) {
    const Vec3 beside = sim::paddle_surface_point(geo, w.q, lateral, s) + 0.3 * Vec3::UnitZ();
    w.plant.reset({w.q, Joints::Zero()}, {beside, Vec3::Zero()});
    w.plant.advance_to(0.5, w.hold);
    CHECK(w.plant.impacts().empty());
    CHECK(w.plant.ball().p.z() < w.p.arm.dg_m - 0.5);
  }
}

TEST_CASE("the paddle's imperfection tilts each impact's normal, seeded") {
  sim::PlantParams p = Still::perfect();
  p.paddle.normal_noise_rad = 0.01;
  auto first_normal = [&](std::uint64_t seed) {
    p.seed = seed;
    Still w(p);
    const Vec3 c = sim::paddle_point({p.arm.d2_m, p.arm.dg_m}, w.q, 0.5) + p.ball.radius_m * Vec3::UnitZ();
    w.plant.reset({w.q, Joints::Zero()}, {c + 0.2 * Vec3::UnitZ(), Vec3::Zero()});
    w.plant.advance_to(0.3, w.hold);
    REQUIRE(w.plant.impacts().size() == 1);
    return w.plant.impacts().front().normal;
  };
  const Vec3 a = first_normal(1);
  CHECK(a == first_normal(1));
  CHECK(a != first_normal(2));
  // The stream goes on across a reset (a ball served again): the same serve meets another
  // imperfection.
  p.seed = 1;
  Still w(p);
  const Vec3 c = sim::paddle_point({p.arm.d2_m, p.arm.dg_m}, w.q, 0.5) + p.ball.radius_m * Vec3::UnitZ();
  w.plant.reset({w.q, Joints::Zero()}, {c + 0.2 * Vec3::UnitZ(), Vec3::Zero()});
  w.plant.advance_to(0.3, w.hold);
  w.plant.reset({w.q, Joints::Zero()}, {c + 0.2 * Vec3::UnitZ(), Vec3::Zero()});
  w.plant.advance_to(0.3, w.hold);
  REQUIRE(w.plant.impacts().size() == 1);
  CHECK(w.plant.impacts().front().normal != a);
  const double tilt = std::acos(a.dot(Vec3::UnitZ()));
  CHECK(tilt > 0);
  CHECK(tilt < 0.05);
}

TEST_CASE("an impulse changes the ball's velocity at its scheduled time") {
  Still w(Still::perfect());
  w.plant.reset({w.q, Joints::Zero()}, {Vec3(2, 2, 3), Vec3::Zero()});
  w.plant.schedule_impulse(0.1234, Vec3(0.5, 0, 1));
  w.plant.advance_to(0.2, w.hold);
  const double g = 9.81;
  CHECK(w.plant.ball().v.x() == doctest::Approx(0.5));
  CHECK(w.plant.ball().v.z() == doctest::Approx(1 - g * 0.2));
  CHECK(w.plant.ball().p.x() == doctest::Approx(2 + 0.5 * (0.2 - 0.1234)));
}

TEST_CASE("a ball below the floor is dropped") {
  Still w(Still::perfect());
  w.plant.reset({w.q, Joints::Zero()}, {Vec3(2, 2, 0), Vec3::Zero()});
  w.plant.advance_to(0.1, w.hold);
  CHECK_FALSE(w.plant.dropped());
  w.plant.advance_to(0.4, w.hold);
  CHECK(w.plant.dropped());
}

TEST_CASE("through the plant, u* sends the ball straight back up to the target apex") {
  const sim::PlantParams p = Still::perfect();
  sim::Plant plant(p);
  const sim::ArmGeometry geo{p.arm.d2_m, p.arm.dg_m};
  const Vec3 b_star(p.target_apex_m.x(), p.target_apex_m.y(), p.arm.dg_m + p.ball.radius_m);
  const double apex = p.target_apex_m.z() - b_star.z();
  const auto u = sim::fixed_point_input(geo, b_star, p.ball.radius_m, apex, p.ball.restitution, 9.81);
  REQUIRE(u.has_value());
  // Start 2 ms before the impact, the arm moving at q̇* (held by computed torque, q̈ = 0)
  // and the ball falling so as to arrive at b* with -ν.
  const double lead = 0.002, nu = u->rebound_speed_m_s;
  const sim::ArmState arm{u->q - lead * u->qd, u->qd};
  const sim::BallState ball{b_star + Vec3(0, 0, nu * lead + 0.5 * 9.81 * lead * lead), Vec3(0, 0, -nu - 9.81 * lead)};
  plant.reset(arm, ball);
  const auto& dyn = plant.dynamics();
  for (int i = 1; i <= 8; ++i) {
    const sim::ArmState& a = plant.arm();
    plant.advance_to(0.0005 * i, dyn.coriolis(a.q, a.qd) * a.qd + dyn.gravity_torque(a.q) +
                                     p.arm.viscous_friction_Nm_s.cwiseProduct(a.qd));
  }
  REQUIRE(plant.impacts().size() == 1);
  const sim::Impact& imp = plant.impacts().front();
  CHECK(imp.t_s == doctest::Approx(lead).epsilon(1e-3));
  CHECK((imp.ball_m - b_star).norm() < 1e-4);
  CHECK((imp.v_after_m_s - nu * Vec3::UnitZ()).norm() < 0.01 * nu);
}
