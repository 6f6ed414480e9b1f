#include "sim/dynamics.hpp"

#include <doctest/doctest.h>

#include <random>
#include <tuple>
#include <utility>

#include "sim/kinematics.hpp"
#include "sim/plant.hpp"

using sim::Joints;
using sim::Mat3;

namespace {
sim::PlantParams frictionless() {
  sim::PlantParams p = sim::default_params();
  p.arm.viscous_friction_Nm_s.setZero();
  return p;
}
}  // namespace

TEST_CASE("M(q) is symmetric positive definite, and Ṁ - 2C is skew-symmetric") {
  const sim::PlantParams p = sim::default_params();
  const sim::ArmDynamics dyn(p.arm, sim::gravity_vector(p.gravity));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 100; ++i) {
    const Joints q(u(rng), u(rng), u(rng)), qd(u(rng), u(rng), u(rng));
    const Mat3 m = dyn.mass_matrix(q);
    CHECK((m - m.transpose()).norm() < 1e-12);
    CHECK(m.ldlt().isPositive());
    CHECK(Eigen::SelfAdjointEigenSolver<Mat3>(m).eigenvalues().minCoeff() > 0);
    constexpr double h = 1e-5;
    const Mat3 mdot = (dyn.mass_matrix(q + h * qd) - dyn.mass_matrix(q - h * qd)) / (2 * h);
    const Mat3 n = mdot - 2 * dyn.coriolis(q, qd);
    CHECK((n + n.transpose()).norm() < 1e-6);
    // The closed-form C q̇ the integrator uses is the Christoffel one.
    CHECK((dyn.coriolis_torque(q, qd) - dyn.coriolis(q, qd) * qd).norm() < 1e-6 * (1 + qd.squaredNorm()));
  }
}

TEST_CASE("M(q) gives the bodies' kinetic energy, found from their motion alone") {
  // ½ q̇ᵀ M q̇ against ½ Σ (m |v|² + ωᵀ R I Rᵀ ω) + ½ I_rotor q̇1², with each body's
  // frame from the kinematics and v, ω by central differences along q̇: an independent
  // check of the Jacobians that M is built from.
  const sim::PlantParams p = sim::default_params();
  const sim::ArmDynamics dyn(p.arm, sim::gravity_vector(p.gravity));
  const sim::ArmGeometry geo{p.arm.d2_m, p.arm.dg_m};
  auto frames = [&](const Joints& q) {
    const Mat3 r2 = sim::rot_z(q[0]) * sim::rot_y(q[1]);
    return std::pair{r2, Mat3(r2 * sim::rot_z(q[2]))};
  };
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 50; ++i) {
    const Joints q(u(rng), u(rng), u(rng)), qd(u(rng), u(rng), u(rng));
    constexpr double h = 1e-6;
    const auto [r2a, r3a] = frames(q + h * qd);
    const auto [r2b, r3b] = frames(q - h * qd);
    const auto [r2, r3] = frames(q);
    double kinetic = 0.5 * p.arm.rotor_inertia_kg_m2 * qd[0] * qd[0];
    for (const auto& [body, ra, rb, r] : {std::tuple{&p.arm.upper, r2a, r2b, r2}, std::tuple{&p.arm.paddle, r3a, r3b, r3}}) {
      const sim::Vec3 xa = sim::shoulder(geo, q + h * qd) + ra * body->com_m;
      const sim::Vec3 xb = sim::shoulder(geo, q - h * qd) + rb * body->com_m;
      const sim::Vec3 v = (xa - xb) / (2 * h);
      const Mat3 w_hat = (ra - rb) / (2 * h) * r.transpose();  // [ω]×
      const sim::Vec3 w(w_hat(2, 1), w_hat(0, 2), w_hat(1, 0));
      const sim::Vec3 w_body = r.transpose() * w;
      kinetic += 0.5 * (body->mass_kg * v.squaredNorm() + w_body.dot(body->inertia_kg_m2.cwiseProduct(w_body)));
    }
    CHECK(dyn.kinetic_energy(q, qd) == doctest::Approx(kinetic).epsilon(1e-6));
  }
}

TEST_CASE("the gravity torque is the gradient of the potential energy, upright or tilted") {
  // A tilted gravity has a horizontal part, the only way q1 enters the torques.
  for (const double tilt : {0.0, 0.15}) {
    CAPTURE(tilt);
    sim::PlantParams p = sim::default_params();
    p.gravity.tilt_rad = tilt;
    p.gravity.tilt_azimuth_rad = 0.7;
    const sim::ArmDynamics dyn(p.arm, sim::gravity_vector(p.gravity));
    for (const Joints& q : {Joints(0, -1.57, 0), Joints(0.4, -0.9, 0.3), Joints(-2, -2.5, -1)}) {
      constexpr double h = 1e-6;
      for (int i = 0; i < 3; ++i) {
        Joints up = q, down = q;
        up[i] += h;
        down[i] -= h;
        CHECK(dyn.gravity_torque(q)[i] ==
              doctest::Approx((dyn.potential_energy(up) - dyn.potential_energy(down)) / (2 * h)).epsilon(1e-6));
      }
    }
  }
}

TEST_CASE("the free, frictionless arm conserves energy to 1e-6 of its swing") {
  const sim::PlantParams p = frictionless();
  sim::Plant plant(p);
  sim::ArmState arm{Joints(0.2, -1.2, 0.4), Joints(2.0, -1.5, 3.0)};
  sim::BallState ball{sim::Vec3(3, 3, 5), sim::Vec3::Zero()};  // far away: no impacts
  plant.reset(arm, ball);
  const auto& dyn = plant.dynamics();
  auto energy = [&] { return dyn.kinetic_energy(plant.arm().q, plant.arm().qd) + dyn.potential_energy(plant.arm().q); };
  const double e0 = energy();
  const double scale = dyn.kinetic_energy(arm.q, arm.qd);  // the energy that sloshes about
  double worst = 0;
  for (int i = 1; i <= 200; ++i) {
    plant.advance_to(0.01 * i, Joints::Zero());
    worst = std::max(worst, std::abs(energy() - e0));
  }
  CHECK(plant.arm().qd.norm() > 0.1);  // it really moved, for 2 s
  CHECK(worst / scale < 1e-6);
  CHECK(plant.impacts().empty());
}

TEST_CASE("commanded torques are clamped to the motors' limits") {
  const sim::PlantParams p = sim::default_params();
  const sim::ArmDynamics dyn(p.arm, sim::gravity_vector(p.gravity));
  const Joints applied = dyn.saturate(Joints(1e3, -1e3, 5));
  CHECK(applied[0] == p.arm.torque_limit_Nm[0]);
  CHECK(applied[1] == -p.arm.torque_limit_Nm[1]);
  CHECK(applied[2] == 5);
}
