// sim/calibration.cpp: Appendix A's calibration: observations, the two costs, the fit.
#include "sim/calibration.hpp"

#include <fmt/format.h>

// Eigen's Levenberg-Marquardt (unsupported/, shipped with libeigen3-dev).
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <random>

#include "sim/plant.hpp"

namespace sim {

namespace {

constexpr int kParams = 16;           // per camera: rotation (3), position (3), focal scale (1); d2, dg
constexpr double kNotSeen_px = 1e3;   // the residual of a point a guess puts behind a camera
constexpr double kFits_px = 1.0;      // a fit leaves the centroids' own error, a tenth of a pixel or so

// The calibration the parameter vector x stands for, from `base` (x = 0 is `base`).
Calibration at(const Calibration& base, const Eigen::VectorXd& x) {
  Calibration k = base;
  for (int i = 0; i < 2; ++i) {
    CameraParams& c = k.cameras[static_cast<std::size_t>(i)];
    const int o = 7 * i;
    c = rotated(c, Vec3(x[o], x[o + 1], x[o + 2]));
    const Vec3 shift(x[o + 3], x[o + 4], x[o + 5]);
    c.position_m += shift;
    c.look_at_m += shift;
    c.fx_px *= 1 + x[o + 6];
    c.fy_px *= 1 + x[o + 6];
  }
  k.arm.d2_m += x[14];
  k.arm.dg_m += x[15];
  return k;
}

// The residuals of one cost at x (Eigen's functor shape for NumericalDiff).
struct Residuals {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };

  const Calibration* base;
  const std::vector<Observation>* obs;
  Cost cost;

  int inputs() const { return kParams; }
  int values() const { return static_cast<int>(obs->size()) * (cost == Cost::image ? 4 : 3); }

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    const Calibration k = at(*base, x);
    const Camera left(k.cameras[0]), right(k.cameras[1]);
    for (std::size_t l = 0; l < obs->size(); ++l) {
      const Observation& o = (*obs)[l];
      const Vec3 w = marker_point(k.arm, o.q);
      if (cost == Cost::image) {  // c_l − p_k₀(g_k(q_l))
        const auto pl = left.project(w), pr = right.project(w);
        const Pixel dl = pl ? Pixel(*pl - o.left) : Pixel(kNotSeen_px, kNotSeen_px);
        const Pixel dr = pr ? Pixel(*pr - o.right) : Pixel(kNotSeen_px, kNotSeen_px);
        r.segment<4>(static_cast<Eigen::Index>(4 * l)) << dl, dr;
      } else {  // p†_k₀(c_l) − g_k(q_l), in mm so that the two costs read alike
        const auto p = triangulate(right, o.right, left, o.left);
        r.segment<3>(static_cast<Eigen::Index>(3 * l)) = p ? Vec3((*p - w) * 1e3) : Vec3::Constant(kNotSeen_px);
      }
    }
    return 0;
  }
};

double image_rms(const Calibration& k, const std::vector<Observation>& obs) {
  Residuals f{&k, &obs, Cost::image};
  Eigen::VectorXd r(f.values());
  f(Eigen::VectorXd::Zero(kParams), r);
  return obs.empty() ? 0 : std::sqrt(r.squaredNorm() / static_cast<double>(2 * obs.size()));
}

const char* status_text(Eigen::LevenbergMarquardtSpace::Status s) {
  using namespace Eigen::LevenbergMarquardtSpace;
  switch (s) {
    case RelativeReductionTooSmall: return "the cost stopped falling";
    case RelativeErrorTooSmall: return "the parameters stopped changing";
    case RelativeErrorAndReductionTooSmall: return "the cost and the parameters stopped changing";
    case CosinusTooSmall: return "the residual is orthogonal to the Jacobian";
    case TooManyFunctionEvaluation: return "too many evaluations";
    case FtolTooSmall: case XtolTooSmall: case GtolTooSmall: return "no further progress possible at machine precision";
    case ImproperInputParameters: return "improper input";
    default: return "still running";
  }
}

}  // namespace

Vec3 marker_point(const ArmGeometry& arm, const Joints& q) {
  return paddle_point(arm, q, kMarkerS) + kMarkerRadius * paddle_normal(q);
}

CameraParams rotated(const CameraParams& c, const Vec3& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle == 0) return c;
  const Camera cam(c);
  const Mat3 r = Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix() * cam.rotation();
  CameraParams out = c;
  out.look_at_m = c.position_m + r.col(2);  // the optical axis
  out.up = -r.col(1);                       // image y points down
  return out;
}

Calibration perturbed(const Calibration& nominal, const CalibrationErrors& e, std::uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x63616c6962726174ull);  // its own stream
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd x(kParams);
  for (int i = 0; i < 2; ++i) {
    const int o = 7 * i;
    for (int j = 0; j < 3; ++j) x[o + j] = e.camera_angle_rad * u(rng);
    for (int j = 3; j < 6; ++j) x[o + j] = e.camera_position_m * u(rng);
    x[o + 6] = e.camera_focal * u(rng);
  }
  x[14] = e.arm_offset_m * u(rng);
  x[15] = e.arm_offset_m * u(rng);
  Calibration k = at(nominal, x);
  k.arm.d2_m = std::max(0.0, k.arm.d2_m);
  k.arm.dg_m = std::max(0.0, k.arm.dg_m);
  return k;
}

std::vector<Observation> observe(const Calibration& truth, const Calibration& guess, const Joints& home, int poses,
                                 std::uint64_t seed, double encoder_counts_per_rev) {
  const Camera true_left(truth.cameras[0]), true_right(truth.cameras[1]);
  const Camera guess_left(guess.cameras[0]), guess_right(guess.cameras[1]);
  std::mt19937_64 rng(seed ^ 0x706f736573ull);
  // Around home: the base ±0.5 rad, the shoulder from 0.6 rad below to 0.9 above (the
  // paddle from below the juggle's impacts to its upper part), the roll ±0.6 rad.
  std::uniform_real_distribution<double> q1(-0.5, 0.5), q2(-0.6, 0.9), q3(-0.6, 0.6);
  std::vector<Observation> out;
  for (int tries = 0; static_cast<int>(out.size()) < poses && tries < 100 * poses; ++tries) {
    const Joints q = home + Joints(q1(rng), q2(rng), q3(rng));
    // Where the guess expects the marker: inside both fields, 20 pixels from the edges.
    const Vec3 expected = marker_point(guess.arm, q);
    const auto el = guess_left.project(expected), er = guess_right.project(expected);
    if (!el || !er || !guess_left.in_field(*el, 20) || !guess_right.in_field(*er, 20)) continue;
    const Vec3 w = marker_point(truth.arm, q);
    Observation o{q, {}, {}};
    for (int j = 0; j < 3; ++j) o.q[j] = encoder_reading(q[j], encoder_counts_per_rev);
    bool seen = true;
    for (int cam = 0; cam < 2 && seen; ++cam) {
      const Camera& c = cam == 0 ? true_left : true_right;
      const cv::Mat field = c.render_field(w, kMarkerRadius, seed * 7919 + out.size() * 2 + static_cast<std::uint64_t>(cam));
      const auto centroid = windowed_centroid(field, {0, 0}, c.threshold());
      if (!centroid || centroid->area_px < 4) {
        seen = false;
      } else {
        (cam == 0 ? o.left : o.right) = centroid->px;
      }
    }
    if (seen) out.push_back(o);
  }
  return out;
}

std::optional<Vec3> plumb_bob(const std::vector<CameraParams>& truth, const std::vector<CameraParams>& k,
                              const Vec3& gravity, const std::vector<Vec3>& knots, double length_m, int fields,
                              std::uint64_t seed) {
  const Camera tl(truth[0]), tr(truth[1]), kl(k[0]), kr(k[1]);
  Vec3 sum = Vec3::Zero();
  int hung = 0;
  for (std::size_t h = 0; h < knots.size(); ++h) {
    const Vec3 beads[2] = {knots[h], knots[h] + length_m * gravity.normalized()};
    Vec3 mean[2] = {Vec3::Zero(), Vec3::Zero()};
    // Both beads, both cameras, every field: a knot whose bob a camera does not see
    // (its field's edge 30 px away) is left out.
    auto see = [&]() -> bool {
      for (int b = 0; b < 2; ++b) {
        for (int f = 0; f < fields; ++f) {
          Pixel px[2];
          for (int cam = 0; cam < 2; ++cam) {
            const Camera& c = cam == 0 ? tl : tr;
            const auto at = c.project(beads[b]);
            if (!at || !c.in_field(*at, 30)) return false;
            // A window about the bead, as a pixel processor reads it.
            const cv::Rect w(static_cast<int>(at->x()) - 24, static_cast<int>(at->y()) - 24, 48, 48);
            const std::uint64_t noise =
                (seed ^ 0x706c756d62ull) * 7919 + static_cast<std::uint64_t>(((h * fields + f) * 2 + b) * 2 + cam);
            const cv::Mat img = c.render_window(beads[b], kPlumbBeadRadius, noise, w);
            const auto centroid = windowed_centroid(img, w.tl(), c.threshold());
            if (!centroid || centroid->area_px < 4) return false;
            px[cam] = centroid->px;
          }
          const auto x = triangulate(kr, px[1], kl, px[0]);
          if (!x) return false;
          mean[b] += *x / fields;
        }
      }
      return true;
    };
    if (!see()) continue;
    sum += (mean[1] - mean[0]).normalized();
    ++hung;
  }
  if (hung == 0) return std::nullopt;
  return sum.normalized();
}

Fit fit(const Calibration& guess, const std::vector<Observation>& obs, Cost cost, int max_iterations) {
  Fit result;
  result.k = guess;
  if (obs.size() < 8) {
    result.why = fmt::format("{} poses seen: too few for 16 parameters (at least 8)", obs.size());
    return result;
  }
  Residuals f{&guess, &obs, cost};
  Eigen::NumericalDiff<Residuals> diff(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Residuals>> lm(diff);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(kParams);
  lm.parameters.maxfev = max_iterations * (kParams + 1) * 2;
  lm.parameters.xtol = 1e-10;
  lm.parameters.ftol = 1e-12;
  Eigen::LevenbergMarquardtSpace::Status status = lm.minimizeInit(x);
  auto cost_now = [&] {
    Eigen::VectorXd r(f.values());
    f(x, r);
    return r.squaredNorm();
  };
  result.cost.push_back(cost_now());
  for (int i = 0; i < max_iterations && status != Eigen::LevenbergMarquardtSpace::ImproperInputParameters; ++i) {
    status = lm.minimizeOneStep(x);
    result.cost.push_back(cost_now());
    if (status != Eigen::LevenbergMarquardtSpace::Running) break;
  }
  result.k = at(guess, x);
  result.rms_px = image_rms(result.k, obs);
  // Conditioning: the Jacobian's singular values, each parameter scaled by the size of
  // its error (0.05 rad, 0.05 m, 10 %, 1 cm), so that a step of one in each is alike.
  Eigen::MatrixXd jac(f.values(), kParams);
  diff.df(x, jac);
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 3; ++j) jac.col(7 * i + j) *= 0.05;
    for (int j = 3; j < 6; ++j) jac.col(7 * i + j) *= 0.05;
    jac.col(7 * i + 6) *= 0.10;
  }
  jac.col(14) *= 0.01;
  jac.col(15) *= 0.01;
  const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(jac).singularValues();
  result.condition = sv[sv.size() - 1] > 0 ? sv[0] / sv[sv.size() - 1] : INFINITY;
  result.why = status_text(status);
  using namespace Eigen::LevenbergMarquardtSpace;
  result.converged = status == RelativeReductionTooSmall || status == RelativeErrorTooSmall ||
                     status == RelativeErrorAndReductionTooSmall || status == CosinusTooSmall;
  // A minimum that leaves the centroids pixels away is not the world: the model does not fit.
  if (result.converged && result.rms_px > kFits_px) {
    result.converged = false;
    result.why = fmt::format("the image residual stays at {:.2f} px rms, above {} px: the model does not fit the observations",
                             result.rms_px, kFits_px);
  }
  return result;
}

Accuracy accuracy(const Calibration& truth, const Calibration& k, const Vec3& target, const std::vector<Observation>& obs) {
  const Camera tl(truth.cameras[0]), tr(truth.cameras[1]), kl(k.cameras[0]), kr(k.cameras[1]);
  Accuracy a{};
  double sum = 0;
  int n = 0;
  // The juggle's volume: ±15 cm about the target horizontally, from the paddle to the apex.
  for (double x = -0.15; x <= 0.15 + 1e-9; x += 0.05) {
    for (double y = -0.15; y <= 0.15 + 1e-9; y += 0.05) {
      for (double z = truth.arm.dg_m; z <= target.z() + 1e-9; z += 0.05) {
        const Vec3 p(target.x() + x, target.y() + y, z);
        const auto ul = tl.project(p), ur = tr.project(p);
        if (!ul || !ur) continue;
        const auto est = triangulate(kr, *ur, kl, *ul);
        const double e = est ? (*est - p).norm() * 1e3 : 1e6;
        sum += e * e;
        a.triangulation_max_mm = std::max(a.triangulation_max_mm, e);
        ++n;
      }
    }
  }
  a.triangulation_rms_mm = n ? std::sqrt(sum / n) : 0;
  sum = 0;
  for (const Observation& o : obs) {
    const double e = (marker_point(k.arm, o.q) - marker_point(truth.arm, o.q)).norm() * 1e3;
    sum += e * e;
    a.kinematics_max_mm = std::max(a.kinematics_max_mm, e);
  }
  a.kinematics_rms_mm = obs.empty() ? 0 : std::sqrt(sum / static_cast<double>(obs.size()));
  return a;
}

}  // namespace sim
