// sim/camera.hpp: the stereo cameras, paper §2.3: the pinhole model (12), RS-170
// fields rendered into OpenCV images, first-moment centroids and the triangulation (13).
//
// Camera frame: origin at the focal point, z along the optical axis into the scene,
// x to the right of the image and y down it. Pixel (i, j) has its centre at (i, j),
// OpenCV's convention. A field has every other line of a frame, so its pixels are
// twice as tall as they are wide: fy = fx / 2.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "sim/params.hpp"
#include "sim/types.hpp"

namespace sim {

using Pixel = Eigen::Vector2d;

class Camera {
 public:
  explicit Camera(const CameraParams& p);

  /// (12): where a base-frame point appears in the field; empty if behind the camera.
  std::optional<Pixel> project(const Vec3& x) const;
  /// The unit direction, in the base frame, of the ray through a pixel.
  Vec3 ray(const Pixel& px) const;
  /// Whether a pixel lies inside the field.
  bool in_field(const Pixel& px, double margin = 0) const;

  /// The whole field with the ball (centre, radius) in it: an anti-aliased white
  /// ellipse on the background's grey, plus seeded noise that depends only on
  /// (noise_seed, pixel). A ball moving at `velocity` is blurred by the shutter (open
  /// for shutter_s about the exposure): to first order, its ellipse stretched along each
  /// image axis by half the image motion over the shutter each way, and dimmed so that it
  /// sends as much light.
  cv::Mat render_field(const Vec3& ball, double radius, std::uint64_t noise_seed, const Vec3& velocity = Vec3::Zero()) const;
  /// The same pixels as render_field, for `window` only (cheap: what a pixel processor reads).
  cv::Mat render_window(const Vec3& ball, double radius, std::uint64_t noise_seed, cv::Rect window,
                        const Vec3& velocity = Vec3::Zero()) const;
  /// The same into `img`, reusing its memory when it is large enough (a pixel board
  /// renders a window per field).
  void render_window(const Vec3& ball, double radius, std::uint64_t noise_seed, cv::Rect window, cv::Mat& img,
                     const Vec3& velocity = Vec3::Zero()) const;

  /// Makes the sensor-noise image now rather than at the first render (which then
  /// costs tens of milliseconds): call it before a run on the wall clock starts.
  void prepare() const { (void)noise(); }

  const CameraParams& params() const { return p_; }
  /// The background's grey level, as a pixel (rounded).
  std::uint8_t background() const { return static_cast<std::uint8_t>(std::lround(p_.background_grey)); }
  /// The threshold that follows from the scene: midway between the background and the
  /// ball, as far from either as the picture allows.
  double threshold() const { return (p_.background_grey + p_.ball_grey) / 2; }
  const Vec3& position() const { return p_.position_m; }
  /// Columns: the camera's x, y, z axes in the base frame (⁰R_c).
  const Mat3& rotation() const { return r_; }

 private:
  void draw(cv::Mat& img, const Vec3& ball, double radius, std::uint64_t seed, cv::Point offset, const Vec3& velocity) const;
  CameraParams p_;
  Mat3 r_;
  double cx_, cy_;
  std::shared_ptr<const cv::Mat> noise() const;
  mutable std::shared_ptr<const cv::Mat> noise_;  // CV_8S, one field's size (a torus), σ = pixel_noise
};

/// A first-moment centroid of the pixels above a threshold.
struct Centroid {
  Pixel px;        // in field coordinates
  double area_px;  // how many pixels were above the threshold
};
/// Thresholds `window` (whose top-left is `origin` in the field) and takes its first
/// moments (Andersson's method, §2.3). Empty if no pixel exceeds the threshold.
std::optional<Centroid> windowed_centroid(const cv::Mat& window, cv::Point origin, double threshold);

/// (13): the midpoint of the common perpendicular of the two pixels' rays.
/// Empty when the rays are parallel.
std::optional<Vec3> triangulate(const Camera& right, const Pixel& ur, const Camera& left, const Pixel& ul);

}  // namespace sim
