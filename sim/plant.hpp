// sim/plant.hpp: the physical world: ball flight (1), impacts (2)-(4), (9), the arm's
// dynamics, integrated together with impacts located at their exact time.
//
// The state (q, q̇, b, ḃ) advances by fixed RK4 steps of at most max_step_s, with the
// commanded torque held over each call (a zero-order hold, as a DAC gives). Within a
// step the ball's signed distance to the paddle's plane is watched; when it crosses
// zero the crossing time is found by bisection and the impact applied there, if the
// contact point lies on the paddle's finite surface. A ball beside it passes by.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "sim/dynamics.hpp"
#include "sim/params.hpp"
#include "sim/types.hpp"

namespace sim {

/// One impact of the ball on the paddle.
struct Impact {
  double t_s;
  Vec3 ball_m;           // the ball's centre at contact
  Vec3 v_before_m_s;
  Vec3 v_after_m_s;
  Vec3 paddle_v_m_s;     // the paddle's velocity at the contact point
  Vec3 normal;           // the normal used, imperfection included
  double s_m;            // contact point along the paddle
  double lateral_m;      // and across it
};

/// (4): the ball's velocity after an impact with a paddle moving at v at the contact.
Vec3 impact_velocity(const Vec3& ball_v, const Vec3& paddle_v, const Vec3& n, double restitution);

/// A joint's encoder: the angle it reports, a whole number of counts (rounded down) of
/// 2π / counts_per_rev each; with 0 counts, the true angle.
inline double encoder_reading(double q, double counts_per_rev) {
  if (counts_per_rev <= 0) return q;
  const double count = 2 * kPi / counts_per_rev;
  return std::floor(q / count) * count;
}

class Plant {
 public:
  /// Validates the parameters (std::invalid_argument on a bad one).
  explicit Plant(const PlantParams& p);

  /// Puts the world in a state at time t. The paddle's random stream (seeded once, by
  /// the parameters' seed, when the plant is made) goes on where it was.
  void reset(const ArmState& arm, const BallState& ball, double t_s = 0);
  /// Advances to t_end with `torque` commanded (clamped to the motors' limits). With an
  /// actuator bandwidth f the applied torque u follows the command c as u̇ = (c - u) / T,
  /// T = 1 / (2π f), exactly over each step (the step is integrated with u's mean over it).
  void advance_to(double t_end_s, const Joints& torque);
  /// Applies an impulse Δv to the ball at time t (an external push during flight).
  void schedule_impulse(double t_s, const Vec3& dv_m_s);

  double time() const { return t_; }
  const ArmState& arm() const { return arm_; }
  const BallState& ball() const { return ball_; }
  /// The ball has fallen below floor_z_m.
  bool dropped() const { return dropped_; }
  /// Every impact since reset, in order.
  const std::vector<Impact>& impacts() const { return impacts_; }
  /// The ball's signed distance from the paddle's surface (its centre minus its radius).
  double gap(const ArmState& arm, const BallState& ball) const;

  const PlantParams& params() const { return p_; }
  const ArmDynamics& dynamics() const { return dyn_; }
  const Vec3& gravity() const { return g_; }
  /// The torque the motors apply now, after saturation and the actuators' lag.
  const Joints& applied_torque() const { return applied_; }

 private:
  struct State {
    ArmState arm;
    BallState ball;
  };
  State derivative(const State& x, const Joints& torque) const;
  State rk4(const State& x, double h, const Joints& torque) const;
  void step(double h, const Joints& torque);
  bool try_impact(State& x, double t);

  PlantParams p_;
  Vec3 g_;
  ArmDynamics dyn_;
  std::mt19937_64 rng_;
  double t_ = 0;
  ArmState arm_;
  BallState ball_;
  Joints applied_ = Joints::Zero();
  bool dropped_ = false;
  double gap_ = 0;          // gap() of the current state, when gap_valid_
  bool gap_valid_ = false;
  std::vector<Impact> impacts_;
  std::vector<std::pair<double, Vec3>> impulses_;  // sorted by time
};

}  // namespace sim
