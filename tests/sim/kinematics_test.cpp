#include "sim/kinematics.hpp"

#include <doctest/doctest.h>

#include <random>

#include "sim/params.hpp"

using sim::Joints;
using sim::Vec3;

namespace {
const sim::ArmGeometry kGeo{0.05, 0.06};

// Random configurations on the juggling branch (paddle beyond the shoulder), away
// from δ_p = 0, as the inverse kinematics (11) returns them.
struct Sample {
  Joints q;
  double s;
};
std::vector<Sample> samples(int n) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> q1(-3.0, 3.0), q2(-2.6, -0.5), q3(-1.2, 1.2), s(0.25, 0.75);
  std::vector<Sample> out;
  while (static_cast<int>(out.size()) < n) {
    Sample x{Joints(q1(rng), q2(rng), q3(rng)), s(rng)};
    const Joints& q = x.q;
    const double local_x = kGeo.dg_m * std::cos(q[1]) * std::cos(q[2]) + x.s * std::sin(q[1]);
    if (local_x < -0.05 && sim::delta_p(q, x.s) > 0.05) out.push_back(x);
  }
  return out;
}
}  // namespace

TEST_CASE("forward then inverse kinematics returns the configuration") {
  for (const Sample& x : samples(500)) {
    const Vec3 b = sim::paddle_point(kGeo, x.q, x.s);
    const auto ik = sim::inverse_kinematics(kGeo, b, x.q[2]);
    REQUIRE(ik.has_value());
    CHECK(std::abs(ik->q[0] - x.q[0]) < 1e-9);
    CHECK(std::abs(ik->q[1] - x.q[1]) < 1e-9);
    CHECK(std::abs(ik->s - x.s) < 1e-9);
    const auto sc = sim::contact_map(kGeo, b, x.q);
    REQUIRE(sc.has_value());
    CHECK(std::abs(*sc - x.s) < 1e-9);
  }
}

TEST_CASE("n(q, s) and p(q, s) are those printed in (10)") {
  for (const Sample& x : samples(50)) {
    const double c1 = std::cos(x.q[0]), s1 = std::sin(x.q[0]), c2 = std::cos(x.q[1]), s2 = std::sin(x.q[1]),
                 c3 = std::cos(x.q[2]), s3 = std::sin(x.q[2]), d2 = kGeo.d2_m, dg = kGeo.dg_m, s = x.s;
    const Vec3 n(c1 * c2 * c3 - s1 * s3, c2 * c3 * s1 + c1 * s3, -c3 * s2);
    const Vec3 p(-(s1 * d2) + (c1 * c2 * c3 - s1 * s3) * dg + c1 * s2 * s,
                 c1 * d2 + (c2 * c3 * s1 + c1 * s3) * dg + s1 * s2 * s, -(c3 * s2 * dg) + c2 * s);
    CHECK((sim::paddle_normal(x.q) - n).norm() < 1e-12);
    CHECK((sim::paddle_point(kGeo, x.q, x.s) - p).norm() < 1e-12);
  }
}

TEST_CASE("the Jacobian matches finite differences, and its right inverse inverts it") {
  constexpr double h = 1e-6;
  for (const Sample& x : samples(200)) {
    const sim::Mat34 dp = sim::jacobian(kGeo, x.q, x.s);
    for (int i = 0; i < 4; ++i) {
      Joints qp = x.q, qm = x.q;
      double sp = x.s, sm = x.s;
      if (i < 3) {
        qp[i] += h;
        qm[i] -= h;
      } else {
        sp += h;
        sm -= h;
      }
      const Vec3 fd = (sim::paddle_point(kGeo, qp, sp) - sim::paddle_point(kGeo, qm, sm)) / (2 * h);
      CHECK((dp.col(i) - fd).norm() < 1e-8);
    }
    CHECK((dp * sim::right_inverse(dp) - sim::Mat3::Identity()).norm() < 1e-9);
  }
}

TEST_CASE("Dp loses rank on δ_p = 0 and keeps it elsewhere") {
  auto smallest_singular = [](const Joints& q, double s) {
    Eigen::JacobiSVD<sim::Mat34> svd(sim::jacobian(kGeo, q, s));
    return svd.singularValues().minCoeff();
  };
  // sin(q2) = cos(q3) = 0 makes δ_p vanish, whatever s.
  const Joints singular(0.3, 0.0, sim::kPi / 2);
  CHECK(sim::delta_p(singular, 0.5) == doctest::Approx(0).epsilon(1e-12));
  CHECK(smallest_singular(singular, 0.5) < 1e-12);
  for (const Sample& x : samples(200)) CHECK(smallest_singular(x.q, x.s) > 1e-3);
}

TEST_CASE("on Q* the paddle's normal is exactly against gravity") {
  const Vec3 g = sim::gravity_vector({9.81, 0, 0});
  for (double q1 : {-2.0, 0.0, 1.0, 3.0}) {
    for (const auto& [q2, q3] : {std::pair{-sim::kPi / 2, 0.0}, std::pair{sim::kPi / 2, sim::kPi}}) {
      const Joints q(q1, q2, q3);
      CHECK(sim::in_fixable_set(q));
      CHECK((sim::paddle_normal(q) + g.normalized()).norm() < 1e-12);
    }
  }
  CHECK_FALSE(sim::in_fixable_set(Joints(0, -1.4, 0.1), 1e-6));
}

TEST_CASE("u* at the fixed point reproduces the vertical one-juggle") {
  const double alpha = 0.7, gamma = 9.81, radius = 0.02, apex = 0.6;
  const Vec3 b_star(0.5, 0.0, kGeo.dg_m + radius);
  const auto u = sim::fixed_point_input(kGeo, b_star, radius, apex, alpha, gamma);
  REQUIRE(u.has_value());
  CHECK(sim::in_fixable_set(u->q));
  // The paddle's surface point under the ball is where the ball touches it.
  CHECK((sim::paddle_point(kGeo, u->q, u->s) + radius * Vec3::UnitZ() - b_star).norm() < 1e-12);
  // Falling at -ν onto the paddle moving as u* says, the ball leaves straight up at +ν...
  const double nu = u->rebound_speed_m_s;
  const Vec3 contact = b_star - radius * Vec3::UnitZ();
  const Vec3 v_paddle = sim::point_velocity(kGeo, u->q, u->qd, contact);
  const Vec3 n = sim::paddle_normal(u->q);
  const Vec3 after = -nu * Vec3::UnitZ() + (1 + alpha) * n * n.dot(v_paddle + nu * Vec3::UnitZ());  // (4)
  CHECK((after - nu * Vec3::UnitZ()).norm() < 1e-12);
  // ...rises exactly `apex` and is back at b* with -ν after the flight time of u*.
  const double t = u->flight_time_s;
  const Vec3 back = b_star + after * t + 0.5 * Vec3(0, 0, -gamma) * t * t;
  CHECK((back - b_star).norm() < 1e-12);
  CHECK(nu * nu / (2 * gamma) == doctest::Approx(apex));
}
