// sim/plant.cpp: integration of the arm and the ball, and impact location.
#include "sim/plant.hpp"

#include <algorithm>
#include <cmath>

#include "sim/kinematics.hpp"

namespace sim {

Vec3 impact_velocity(const Vec3& ball_v, const Vec3& paddle_v, const Vec3& n, double restitution) {
  // (4): ḃ' = ḃ + (1 + α) n nᵀ (v - ḃ). Tangential velocity is kept; the normal
  // velocity relative to the paddle is reversed and scaled by α (2).
  return ball_v + (1 + restitution) * n * n.dot(paddle_v - ball_v);
}

Plant::Plant(const PlantParams& p)
    : p_((p.validate(), p)), g_(gravity_vector(p.gravity)), dyn_(p.arm, g_), rng_(p.seed) {}

void Plant::reset(const ArmState& arm, const BallState& ball, double t_s) {
  arm_ = arm;
  ball_ = ball;
  t_ = t_s;
  gap_valid_ = false;
  dropped_ = false;
  impacts_.clear();
  impulses_.clear();
  // The paddle's random stream goes on: a ball served again meets new imperfections.
}

void Plant::schedule_impulse(double t_s, const Vec3& dv_m_s) {
  impulses_.emplace_back(t_s, dv_m_s);
  std::stable_sort(impulses_.begin(), impulses_.end(), [](auto& a, auto& b) { return a.first < b.first; });
}

double Plant::gap(const ArmState& arm, const BallState& ball) const {
  // Runs after every step: the normal by (10) directly, not through the whole rotation.
  const Vec3 n = paddle_normal(arm.q);
  const Vec3 on_plane = shoulder(dyn_.geometry(), arm.q) + dyn_.geometry().dg_m * n;  // p(q, 0)
  return (ball.p - on_plane).dot(n) - p_.ball.radius_m;
}

Plant::State Plant::derivative(const State& x, const Joints& torque) const {
  State d;
  d.arm.q = x.arm.qd;
  d.arm.qd = dyn_.acceleration(x.arm.q, x.arm.qd, torque);
  d.ball.p = x.ball.v;
  d.ball.v = g_;  // (1): b̈ = ã
  if (p_.ball.drag_on) {
    const double area = kPi * p_.ball.radius_m * p_.ball.radius_m;
    const double k = 0.5 * p_.ball.air_density_kg_m3 * p_.ball.drag_coefficient * area / p_.ball.mass_kg;
    d.ball.v -= k * x.ball.v.norm() * x.ball.v;
  }
  return d;
}

Plant::State Plant::rk4(const State& x, double h, const Joints& torque) const {
  auto add = [](const State& a, const State& d, double s) {
    State r;
    r.arm.q = a.arm.q + s * d.arm.q;
    r.arm.qd = a.arm.qd + s * d.arm.qd;
    r.ball.p = a.ball.p + s * d.ball.p;
    r.ball.v = a.ball.v + s * d.ball.v;
    return r;
  };
  const State k1 = derivative(x, torque);
  const State k2 = derivative(add(x, k1, h / 2), torque);
  const State k3 = derivative(add(x, k2, h / 2), torque);
  const State k4 = derivative(add(x, k3, h), torque);
  State r = x;
  r.arm.q += h / 6 * (k1.arm.q + 2 * k2.arm.q + 2 * k3.arm.q + k4.arm.q);
  r.arm.qd += h / 6 * (k1.arm.qd + 2 * k2.arm.qd + 2 * k3.arm.qd + k4.arm.qd);
  r.ball.p += h / 6 * (k1.ball.p + 2 * k2.ball.p + 2 * k3.ball.p + k4.ball.p);
  r.ball.v += h / 6 * (k1.ball.v + 2 * k2.ball.v + 2 * k3.ball.v + k4.ball.v);
  return r;
}

bool Plant::try_impact(State& x, double t) {
  const ArmGeometry& geo = dyn_.geometry();
  const Vec3 n = paddle_normal(x.arm.q);
  const double gap_m = (x.ball.p - paddle_point(geo, x.arm.q, 0.0)).dot(n) - p_.ball.radius_m;
  const Vec3 contact = x.ball.p - (gap_m + p_.ball.radius_m) * n;
  // Where the contact point lies on the paddle: along its axis (s) and across it.
  const Mat3 r = gripper_rotation(x.arm.q);
  const Vec3 local = r.transpose() * (contact - shoulder(geo, x.arm.q));
  if (local.z() < p_.paddle.s_min_m || local.z() > p_.paddle.s_max_m || std::abs(local.y()) > p_.paddle.half_width_m) {
    return false;  // beside the paddle: the ball passes by
  }
  const Vec3 v = point_velocity(geo, x.arm.q, x.arm.qd, contact);
  if ((x.ball.v - v).dot(n) >= 0) return false;  // already separating
  // The paddle's imperfection: its normal at this impact, tilted by a seeded random angle.
  Vec3 used = n;
  if (p_.paddle.normal_noise_rad > 0) {
    std::normal_distribution<double> tilt(0.0, p_.paddle.normal_noise_rad);
    used = (n + tilt(rng_) * r.col(1) + tilt(rng_) * r.col(2)).normalized();
    if ((x.ball.v - v).dot(used) >= 0) used = n;
  }
  Impact imp{t, x.ball.p, x.ball.v, {}, v, used, local.z(), local.y()};
  x.ball.v = impact_velocity(x.ball.v, v, used, p_.ball.restitution);
  x.ball.p += (1e-9 - gap_m) * n;  // leave it just clear of the surface
  imp.v_after_m_s = x.ball.v;
  impacts_.push_back(imp);
  return true;
}

void Plant::step(double h, const Joints& torque) {
  const State x0{arm_, ball_};
  State x1 = rk4(x0, h, torque);
  const double g0 = gap_valid_ ? gap_ : gap(x0.arm, x0.ball);
  const double g1 = gap(x1.arm, x1.ball);
  gap_ = g1;
  gap_valid_ = true;  // until something other than a plain step changes the state
  if (g0 > 0 && g1 <= 0) {
    gap_valid_ = false;
    // Locate the crossing: the largest time with the ball still clear, to 1 ns.
    double lo = 0, hi = h;
    while (hi - lo > 1e-9) {
      const double mid = 0.5 * (lo + hi);
      const State xm = rk4(x0, mid, torque);
      (gap(xm.arm, xm.ball) > 0 ? lo : hi) = mid;
    }
    State xc = rk4(x0, hi, torque);
    if (try_impact(xc, t_ + hi)) x1 = h - hi > 0 ? rk4(xc, h - hi, torque) : xc;
  }
  arm_ = x1.arm;
  ball_ = x1.ball;
}

void Plant::advance_to(double t_end_s, const Joints& torque) {
  const Joints command = dyn_.saturate(torque);
  const double bandwidth = p_.arm.actuator_bandwidth_hz;
  if (bandwidth <= 0) applied_ = command;
  while (t_ < t_end_s - 1e-12) {
    double t_next = std::min(t_end_s, t_ + p_.max_step_s);
    if (!impulses_.empty()) t_next = std::min(t_next, std::max(t_, impulses_.front().first));
    if (t_next > t_) {
      const double h = t_next - t_;
      if (bandwidth > 0) {
        // u(t) = c + (u0 - c) e^(-t/T): its mean over the step, and its value at the end.
        const double time_constant = 1 / (2 * kPi * bandwidth);
        const double decay = std::exp(-h / time_constant);
        const Joints mean = command + (applied_ - command) * (time_constant / h * (1 - decay));
        applied_ = command + (applied_ - command) * decay;
        step(h, mean);
      } else {
        step(h, command);
      }
    }
    t_ = t_next;
    while (!impulses_.empty() && impulses_.front().first <= t_ + 1e-12) {
      gap_valid_ = false;
      ball_.v += impulses_.front().second;
      impulses_.erase(impulses_.begin());
    }
    if (ball_.p.z() < p_.floor_z_m) dropped_ = true;
  }
}

}  // namespace sim
