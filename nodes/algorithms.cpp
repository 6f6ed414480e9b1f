// nodes/algorithms.cpp: observer, predictor, mirror law and control-law pieces.
#include "nodes/algorithms.hpp"

#include <cmath>

#include "nodes/jet.hpp"

namespace nodes {

using sim::Vec3;

BallEstimate advance(const BallEstimate& e, double dt, const Vec3& g) {
  const Vec3 p = to_vec(e.p), v = to_vec(e.v);
  return {e.t_s + dt, to_array(p + v * dt + 0.5 * g * dt * dt), to_array(v + g * dt)};
}

std::optional<BallEstimate> BallObserver::update(const BallMeasurement& m) {
  const Vec3 z = to_vec(m.p);
  if (x_) {
    const double dt = m.exposure_s - x_->t_s;
    const BallEstimate pred = advance(*x_, dt, g_);  // the model (1) between fields
    const Vec3 e = z - to_vec(pred.p);
    if (e.norm() <= p_.reacquire_m && dt > 0) {
      x_ = BallEstimate{m.exposure_s, to_array(to_vec(pred.p) + p_.alpha * e),
                        to_array(to_vec(pred.v) + (p_.beta / dt) * e)};
      last_ = m;
      return x_;
    }
  }
  // First sight, or struck since the last field: restart from two measurements.
  std::optional<BallEstimate> out;
  if (last_ && m.exposure_s > last_->exposure_s && m.field == last_->field + 1) {
    const double dt = m.exposure_s - last_->exposure_s;
    const Vec3 v = (z - to_vec(last_->p)) / dt + 0.5 * g_ * dt;  // the velocity at this field
    x_ = BallEstimate{m.exposure_s, m.p, to_array(v)};
    out = x_;
  } else {
    x_.reset();
  }
  last_ = m;
  return out;
}

namespace {

// p⁻¹(b) of (19) with ψ_b = q3 = 0, on any scalar type (double or Jet): see
// sim::inverse_kinematics for the derivation.
template <class S>
struct JointImage {
  S phi, theta, s;
  S radial;  // the ball's signed distance from the base axis in the arm's plane (x' < 0)
};
template <class S>
std::optional<JointImage<S>> joint_image(const sim::ArmGeometry& g, S bx, S by, S bz) {
  using std::atan2;
  using std::sqrt;
  const double lateral = g.d2_m;  // d2 + dg sin(0)
  const S rho2 = bx * bx + by * by;
  if (rho2.v < lateral * lateral + 1e-9) return std::nullopt;
  const S x_local = -sqrt(rho2 - S::constant(lateral * lateral));
  const double a = g.dg_m;
  const S r2 = x_local * x_local + bz * bz;
  if (r2.v < a * a + 1e-9) return std::nullopt;
  JointImage<S> out;
  out.s = sqrt(r2 - S::constant(a * a));
  out.phi = atan2(by, bx) - atan2(S::constant(lateral), x_local);
  // atan2(bz, x') with x' < 0, written so that it stays continuous as bz changes sign
  // (the ball passing the paddle's level): π - atan2(bz, -x').
  out.theta = atan2(out.s, S::constant(a)) + atan2(bz, -x_local) - S::constant(sim::kPi);
  out.radial = x_local;
  return out;
}

// Unwraps the angle `a` to lie within π of `near`.
double unwrap(double a, double near) { return near + std::remainder(a - near, 2 * sim::kPi); }

}  // namespace

std::optional<MirrorSetpoint> mirror_setpoint(const sim::ArmGeometry& geo, const MirrorParams& p) {
  const Vec3& t = p.target_apex_m;
  const auto img = joint_image<Jet>(geo, Jet::constant(t.x()), Jet::constant(t.y()),
                                    Jet::constant(t.z() - p.ball_radius_m));
  if (!img) return std::nullopt;
  return MirrorSetpoint{p.gamma * -p.down.dot(t), img->radial.v, img->phi.v};
}

std::optional<Reference> mirror_law(const sim::ArmGeometry& geo, const MirrorParams& p, const BallEstimate& ball) {
  const auto set = mirror_setpoint(geo, p);
  if (!set) return std::nullopt;
  return mirror_law(geo, p, *set, ball);
}

std::optional<Reference> mirror_law(const sim::ArmGeometry& geo, const MirrorParams& p, const MirrorSetpoint& set,
                                    const BallEstimate& ball) {
  // The flight field F: ḃ = v, v̇ = ã (the controller's gravity: γ along its belief of
  // down, the base axis -z until calibrated).
  const Vec3 a = p.gamma * p.down;
  const Jet bx{ball.p[0], ball.v[0], a.x(), 0}, by{ball.p[1], ball.v[1], a.y(), 0};
  const Jet bz{ball.p[2], ball.v[2], a.z(), 0};
  // The paddle meets the ball one radius below its centre.
  const auto img = joint_image<Jet>(geo, bx, by, bz - Jet::constant(p.ball_radius_m));
  if (!img) return std::nullopt;
  // (20): the energy of the ball's motion along gravity (its height and speed up the
  // plumb line; b_z and ḃ_z when gravity is along the base axis).
  const Jet up = -p.down.x() * bx - p.down.y() * by - p.down.z() * bz;
  const Jet vup = up.rate();
  const Jet eta = p.gamma * up + 0.5 * (vup * vup);
  // (20) defines ρ_b = sin(θ_b) s_b, which is the ball's (negated) radial distance when
  // dg = 0; with the paddle offset dg it also changes with the ball's height, and that
  // tilts the paddle during every fall. We use the radial distance itself, -x'.
  const Jet rho = img->radial;
  const Jet rho_dot = rho.rate();
  Jet phi = img->phi;
  phi.v = unwrap(phi.v, set.phi_bar);
  const Jet phi_dot = phi.rate();
  const double half_pi = sim::kPi / 2;
  // (21), items (i)-(iv).
  const Jet q1 = phi;                                                             // (i)
  const Jet q2 = -half_pi + (-(p.kappa0 + p.kappa1 * (eta - Jet::constant(set.eta_bar)))) *
                               (img->theta + Jet::constant(half_pi))               // (ii)
                 + p.kappa00 * (rho - Jet::constant(set.rho_bar)) + p.kappa01 * rho_dot;  // (iii)
  const Jet q3 = p.kappa10 * (phi - Jet::constant(set.phi_bar)) + p.kappa11 * phi_dot;     // (iv)
  Reference r;
  r.t_s = ball.t_s;
  r.active = true;
  r.q = {q1.v, q2.v, q3.v};
  r.qd = {q1.d, q2.d, q3.d};
  r.qdd = {q1.dd, q2.dd, q3.dd};
  return r;
}

FeedbackGains feedback_gains(const sim::ArmDynamics& model, const sim::Joints& home, double omega, double zeta) {
  const sim::Mat3 m = model.mass_matrix(home);
  FeedbackGains g;
  for (int i = 0; i < 3; ++i) {
    g.kp[i] = m(i, i) * omega * omega;
    g.kd[i] = 2 * zeta * omega * m(i, i);
  }
  return g;
}

double VelocityEstimator::update(double q, double t_s) {
  if (last_ && t_s > last_->second) {
    const double dt = t_s - last_->second;
    const double raw = (q - last_->first) / dt;
    const double a = 1 - std::exp(-2 * sim::kPi * cutoff_hz_ * dt);  // the filter's step, exact for this dt
    v_ += a * (raw - v_);
  }
  if (!last_ || t_s > last_->second) last_ = {q, t_s};
  return v_;
}

}  // namespace nodes
