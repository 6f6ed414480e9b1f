// nodes/algorithms.hpp: the juggler's computations, free of processes and channels:
// the observer and predictor (§2.3.2, §4.2), the mirror law (19)-(21) and the
// inverse-dynamics law (22). The processes in nodes/processes.hpp wrap these.
#pragma once

#include <optional>

#include "nodes/messages.hpp"
#include "sim/dynamics.hpp"
#include "sim/kinematics.hpp"
#include "sim/types.hpp"

namespace nodes {

inline sim::Vec3 to_vec(const Vec3a& a) { return {a[0], a[1], a[2]}; }
inline Vec3a to_array(const sim::Vec3& v) { return {v.x(), v.y(), v.z()}; }

/// (1) integrated exactly: the ball's state `dt` later under gravity `g`.
BallEstimate advance(const BallEstimate& e, double dt, const sim::Vec3& g);

/// A linear observer of the ball's position and velocity from 60 Hz positions (an α-β
/// filter with gravity as a known input). A residual larger than `reacquire_m` means the
/// ball was struck (or first seen): the state restarts from the last two measurements.
class BallObserver {
 public:
  struct Params {
    double alpha = 0.5;
    double beta = 0.2;
    double reacquire_m = 0.03;
  };
  BallObserver(Params p, const sim::Vec3& gravity) : p_(p), g_(gravity) {}

  /// Takes a measurement; returns the estimate at its exposure time once two are in.
  std::optional<BallEstimate> update(const BallMeasurement& m);

 private:
  Params p_;
  sim::Vec3 g_;
  std::optional<BallMeasurement> last_;
  std::optional<BallEstimate> x_;
};

/// The mirror law's gains and set point (§3.2). See docs/juggler.md for the values.
struct MirrorParams {
  double kappa0;    // vertical mirror gain; (1-α)/(1+α) restores the apex
  double kappa1;    // energy feedback: the gain changes by κ1 (η - η̄)
  double kappa00;   // radial position -> pitch
  double kappa01;   // radial velocity -> pitch
  double kappa10;   // lateral (azimuth) position -> roll
  double kappa11;   // azimuth rate -> roll
  sim::Vec3 target_apex_m;
  double ball_radius_m;
  double gamma;
  sim::Vec3 down{0, 0, -1};  // the direction of gravity as the juggler believes it (calibrated)
};

/// The set point of (21) for a target apex: η̄, ρ̄ and φ̄.
struct MirrorSetpoint {
  double eta_bar, rho_bar, phi_bar;
};
/// Empty if the target is out of the arm's reach.
std::optional<MirrorSetpoint> mirror_setpoint(const sim::ArmGeometry& geo, const MirrorParams& p);

/// (19)-(21) evaluated on the ball's flight as Jets: q_d and its exact derivatives
/// q̇_d = Dm F, q̈_d. Empty if the ball is out of the arm's reach.
std::optional<Reference> mirror_law(const sim::ArmGeometry& geo, const MirrorParams& p, const MirrorSetpoint& set,
                                    const BallEstimate& ball);
/// The same, working the set point out first.
std::optional<Reference> mirror_law(const sim::ArmGeometry& geo, const MirrorParams& p, const BallEstimate& ball);

/// An actuator node's estimate of its joint's velocity from the encoder's counts (the
/// arm has no tachometers): the difference of successive readings over their time,
/// through a first-order low-pass filter of corner `cutoff_hz`. A reading at the time of
/// the last one changes nothing.
class VelocityEstimator {
 public:
  explicit VelocityEstimator(double cutoff_hz) : cutoff_hz_(cutoff_hz) {}
  /// Takes a reading (angle, time); returns the velocity estimate.
  double update(double q, double t_s);
  double value() const { return v_; }

 private:
  double cutoff_hz_;
  std::optional<std::pair<double, double>> last_;  // (q, t)
  double v_ = 0;
};

/// The gains of (22)'s feedback part, per joint.
struct FeedbackGains {
  sim::Vec3 kp, kd;
};
/// Gains that give each joint, at the home configuration, natural frequency ω and damping ζ.
FeedbackGains feedback_gains(const sim::ArmDynamics& model, const sim::Joints& home, double omega, double zeta);

}  // namespace nodes
