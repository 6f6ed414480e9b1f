#include "nodes/algorithms.hpp"

#include <doctest/doctest.h>

#include <random>

#include "nodes/jet.hpp"
#include "nodes/scenario.hpp"
#include "sim/plant.hpp"
#include "sim/params.hpp"

using nodes::BallEstimate;
using sim::Vec3;

namespace {
const sim::PlantParams kP = sim::default_params();
const sim::ArmGeometry kGeo{kP.arm.d2_m, kP.arm.dg_m};
const Vec3 kG(0, 0, -9.81);

nodes::MirrorParams mirror_params() {
  const double a = kP.ball.restitution;
  return {(1 - a) / (1 + a), -0.04, -0.1, -0.07, 0.05, 0.035, kP.target_apex_m, kP.ball.radius_m, 9.81};
}
}  // namespace

TEST_CASE("Jets carry exact first and second derivatives through the chain rule") {
  // f(t) = atan2(sin t, 2 + t²) * sqrt(1 + t) at t = 0.3, against finite differences.
  auto f = [](double t) { return std::atan2(std::sin(t), 2 + t * t) * std::sqrt(1 + t); };
  const nodes::Jet t{0.3, 1, 0, 0};
  const nodes::Jet j = atan2(sin(t), nodes::Jet::constant(2) + t * t) * sqrt(nodes::Jet::constant(1) + t);
  const double h = 1e-4;
  CHECK(j.v == doctest::Approx(f(0.3)));
  CHECK(j.d == doctest::Approx((f(0.3 + h) - f(0.3 - h)) / (2 * h)).epsilon(1e-7));
  CHECK(j.dd == doctest::Approx((f(0.3 + h) - 2 * f(0.3) + f(0.3 - h)) / (h * h)).epsilon(1e-5));
}

TEST_CASE("the mirror law's q̇_d and q̈_d are the derivatives of q_d along the flight") {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> x(0.4, 0.6), y(-0.1, 0.1), z(0.15, 0.65), v(-0.3, 0.3), vz(-3, 3);
  const auto p = mirror_params();
  for (int i = 0; i < 50; ++i) {
    const BallEstimate b{0, {x(rng), y(rng), z(rng)}, {v(rng), v(rng), vz(rng)}};
    const double h = 1e-4;
    const auto r0 = nodes::mirror_law(kGeo, p, b);
    const auto rp = nodes::mirror_law(kGeo, p, nodes::advance(b, h, kG));
    const auto rm = nodes::mirror_law(kGeo, p, nodes::advance(b, -h, kG));
    REQUIRE(r0.has_value());
    for (int k = 0; k < 3; ++k) {
      CHECK(r0->qd[k] == doctest::Approx((rp->q[k] - rm->q[k]) / (2 * h)).epsilon(1e-5).scale(1));
      CHECK(r0->qdd[k] == doctest::Approx((rp->q[k] - 2 * r0->q[k] + rm->q[k]) / (h * h)).epsilon(1e-4).scale(1));
    }
  }
}

TEST_CASE("at the set point the mirror law puts the paddle in Q*, under the ball") {
  const auto p = mirror_params();
  // The ball one radius above the paddle at the target's foot, falling at the fixed point's speed.
  const double nu = std::sqrt(2 * 9.81 * 0.6);
  const BallEstimate b{0, {0.5, 0.0, kP.arm.dg_m + kP.ball.radius_m}, {0, 0, -nu}};
  const auto r = nodes::mirror_law(kGeo, p, b);
  REQUIRE(r.has_value());
  const sim::Joints q(r->q[0], r->q[1], r->q[2]);
  CHECK(sim::in_fixable_set(q, 1e-6));
  CHECK((sim::paddle_point(kGeo, q, 0.5) - Vec3(0.5, 0.0, kP.arm.dg_m)).norm() < 0.02);
  // Mirroring: the paddle rises at κ0 times the ball's fall, ν (1-α)/(1+α) (§3.1's u*).
  const sim::Joints qd(r->qd[0], r->qd[1], r->qd[2]);
  const Vec3 contact = Vec3(0.5, 0.0, kP.arm.dg_m);
  const double rise = sim::point_velocity(kGeo, q, qd, contact).z();
  CHECK(rise == doctest::Approx(nu * p.kappa0).epsilon(0.02));
}

TEST_CASE("the observer converges on a ball in flight and restarts after an impact") {
  nodes::BallObserver obs({0.5, 0.2, 0.03}, kG);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0, 0.002);
  BallEstimate truth{0, {0.5, 0, 0.1}, {0.05, -0.02, 3.0}};
  std::optional<BallEstimate> e;
  for (int k = 0; k < 40; ++k) {
    const double t = k / 60.0;
    BallEstimate now = nodes::advance(truth, t, kG);
    if (k == 20) truth = BallEstimate{t, now.p, {now.v[0], now.v[1], -now.v[2]}};  // struck
    if (k >= 20) now = nodes::advance(truth, t - truth.t_s, kG);
    nodes::BallMeasurement m{static_cast<std::uint64_t>(k), t, {now.p[0] + noise(rng), now.p[1] + noise(rng), now.p[2] + noise(rng)}};
    e = obs.update(m);
    if (k == 19 || k == 39) {
      REQUIRE(e.has_value());
      CHECK(std::abs(e->p[2] - now.p[2]) < 0.005);
      CHECK(std::abs(e->v[2] - now.v[2]) < 0.15);
    }
  }
}

TEST_CASE("an actuator's velocity from encoder counts converges on the joint's, within a count per period") {
  const double counts = 65536, count = 2 * sim::kPi / counts, dt = 1e-3;
  for (double v : {0.0, 0.37, -2.5, 11.0}) {
    nodes::VelocityEstimator e(100);
    double worst = 0;
    for (int k = 0; k <= 400; ++k) {
      const double t = k * dt;
      const double est = e.update(sim::encoder_reading(0.3 + v * t, counts), t);
      if (t >= 0.1) worst = std::max(worst, std::abs(est - v));  // after ten time constants
    }
    CHECK(worst < count / dt);
  }
  // A reading at the time of the last changes nothing; a later one is differenced over its gap.
  nodes::VelocityEstimator e(1e6);  // a corner far above the rate: the raw difference
  e.update(1.0, 0.0);
  CHECK(e.update(5.0, 0.0) == 0);
  CHECK(e.update(1.002, 0.002) == doctest::Approx(1.0).epsilon(1e-6));
}

TEST_CASE("the controller's arm model is off by at most the stated fraction, the same on every host") {
  const sim::ArmParams arm = sim::default_params().arm;
  const sim::ArmParams a = nodes::believed_arm(arm, 0.1, 7), b = nodes::believed_arm(arm, 0.1, 7);
  CHECK(a.upper.mass_kg == b.upper.mass_kg);
  CHECK(a.paddle.inertia_kg_m2 == b.paddle.inertia_kg_m2);
  CHECK(nodes::believed_arm(arm, 0.1, 8).upper.mass_kg != a.upper.mass_kg);
  auto within = [](double believed, double truth, double e) {
    return std::abs(believed / truth - 1) <= e + 1e-12;
  };
  bool any_off = false;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const sim::ArmParams m = nodes::believed_arm(arm, 0.1, seed);
    CHECK(within(m.rotor_inertia_kg_m2, arm.rotor_inertia_kg_m2, 0.1));
    CHECK(within(m.upper.mass_kg, arm.upper.mass_kg, 0.1));
    CHECK(within(m.paddle.mass_kg, arm.paddle.mass_kg, 0.1));
    for (int i = 0; i < 3; ++i) {
      CHECK(within(m.upper.inertia_kg_m2[i], arm.upper.inertia_kg_m2[i], 0.1));
      CHECK(within(m.viscous_friction_Nm_s[i], arm.viscous_friction_Nm_s[i], 0.1));
    }
    any_off = any_off || std::abs(m.paddle.mass_kg / arm.paddle.mass_kg - 1) > 0.05;
  }
  CHECK(any_off);
  const sim::ArmParams exact = nodes::believed_arm(arm, 0, 7);
  CHECK(exact.upper.mass_kg == arm.upper.mass_kg);
  CHECK(exact.paddle.inertia_kg_m2 == arm.paddle.inertia_kg_m2);
}
