// The arm as built: encoders that count, and motors whose torque lags the command.
#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "sim/plant.hpp"

using sim::Joints;
using sim::Vec3;

namespace {
// The arm in free fall, far from the ball: only its torque matters here.
sim::Plant lagging(double bandwidth_hz) {
  sim::PlantParams p = sim::default_params();
  p.arm.actuator_bandwidth_hz = bandwidth_hz;
  sim::Plant plant(p);
  plant.reset({Joints(0, -0.5, 0), Joints::Zero()}, {Vec3(5, 5, 5), Vec3::Zero()});
  return plant;
}
}  // namespace

TEST_CASE("the applied torque follows a step command as a first-order lag, whatever the steps") {
  const Joints step(10, -20, 3);
  const double bandwidth = 200, time_constant = 1 / (2 * sim::kPi * bandwidth);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> dt(1e-5, 2e-3);
  sim::Plant plant = lagging(bandwidth);
  for (double t = 0; t < 0.01;) {
    t += dt(rng);  // calls of any length, as the network's events fall
    plant.advance_to(t, step);
    const Joints expect = step * (1 - std::exp(-t / time_constant));
    CHECK((plant.applied_torque() - expect).norm() < 1e-9 * step.norm());
  }
  // With no bandwidth given, the torque is the command at once.
  sim::Plant ideal = lagging(0);
  ideal.advance_to(1e-4, step);
  CHECK(ideal.applied_torque() == step);
  // Past the motors' limit it saturates, lag or not.
  sim::Plant big = lagging(bandwidth);
  big.advance_to(0.1, Joints(1000, 1000, 1000));
  CHECK((big.applied_torque() - sim::default_params().arm.torque_limit_Nm).norm() < 1e-6);
}

TEST_CASE("a lagging motor gives the arm the impulse of its torque: the momentum a step command leaves is c (t - T)") {
  // Joint 1 (the base) alone, gravity has no moment about it and the arm is still: its
  // momentum M11 q̇1 after time t is the integral of the applied torque, c (t - T (1 - e^(-t/T))),
  // less friction's share (small over 20 ms).
  for (double bandwidth : {50.0, 200.0}) {
    sim::PlantParams p = sim::default_params();
    p.arm.actuator_bandwidth_hz = bandwidth;
    p.arm.viscous_friction_Nm_s = Vec3::Zero();
    sim::Plant plant(p);
    const Joints q(0, -0.5, 0);
    plant.reset({q, Joints::Zero()}, {Vec3(5, 5, 5), Vec3::Zero()});
    const double c = 2, t = 0.02, time_constant = 1 / (2 * sim::kPi * bandwidth);
    const Joints hold = plant.dynamics().gravity_torque(q);
    for (int i = 1; i <= 20; ++i) plant.advance_to(i * 1e-3, Joints(c, hold[1], hold[2]));
    const double momentum = plant.dynamics().mass_matrix(plant.arm().q).row(0).dot(plant.arm().qd);
    const double impulse = c * (t - time_constant * (1 - std::exp(-t / time_constant)));
    CHECK(momentum == doctest::Approx(impulse).epsilon(2e-3));
  }
}

TEST_CASE("an encoder reports whole counts, at most one count below the true angle") {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> angle(-7, 7);
  for (double counts : {16.0, 4096.0, 65536.0}) {
    const double count = 2 * sim::kPi / counts;
    for (int i = 0; i < 1000; ++i) {
      const double q = angle(rng), r = sim::encoder_reading(q, counts);
      CHECK(r <= q);
      CHECK(q - r < count);
      CHECK(std::abs(r / count - std::round(r / count)) < 1e-6);
    }
  }
  CHECK(sim::encoder_reading(1.2345, 0) == 1.2345);  // ideal
}
