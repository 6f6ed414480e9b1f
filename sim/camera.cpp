// sim/camera.cpp: projection, rendering, centroids and triangulation.
#include "sim/camera.hpp"


#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <random>
#include <string>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace sim {

namespace {
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A filled ellipse centred at (u, v) with semi-axes (ax, ay), anti-aliased by area: pixel
// (i, j) covers [i - ½, i + ½] × [j - ½, j + ½] and takes grey × the fraction of it that
// the ellipse covers, exact across each of 8 sub-rows (the ellipse's chord there,
// clipped to the pixel). Only the ellipse's bounding box is visited: a ball's image is
// a few dozen pixels of a 2880-pixel window.
void draw_ellipse(cv::Mat& img, double u, double v, double ax, double ay, double grey, double background) {
  if (!(ax > 0 && ay > 0)) return;
  constexpr int kSub = 8;
  const int x0 = std::max(0, static_cast<int>(std::floor(u - ax + 0.5)));
  const int x1 = std::min(img.cols - 1, static_cast<int>(std::ceil(u + ax - 0.5)));
  const int y0 = std::max(0, static_cast<int>(std::floor(v - ay + 0.5)));
  const int y1 = std::min(img.rows - 1, static_cast<int>(std::ceil(v + ay - 0.5)));
  for (int y = y0; y <= y1; ++y) {
    double lo[kSub], hi[kSub];  // the chord [lo, hi] of each sub-row
    for (int k = 0; k < kSub; ++k) {
      const double d = (y - 0.5 + (k + 0.5) / kSub - v) / ay;
      const double half = d * d < 1 ? ax * std::sqrt(1 - d * d) : -1;
      lo[k] = u - half;
      hi[k] = u + half;
    }
    // Pixels inside every chord are wholly covered; only the edges need the sum.
    const double inner_lo = *std::max_element(lo, lo + kSub), inner_hi = *std::min_element(hi, hi + kSub);
    // Pixels outside every chord stay as they are: visit only those the chords reach.
    const double outer_lo = *std::min_element(lo, lo + kSub), outer_hi = *std::max_element(hi, hi + kSub);
    if (!(outer_hi > outer_lo)) continue;  // the ellipse misses this row
    const int from = std::max(x0, static_cast<int>(std::floor(outer_lo + 0.5)));
    const int to = std::min(x1, static_cast<int>(std::ceil(outer_hi - 0.5)));
    std::uint8_t* row = img.ptr<std::uint8_t>(y);
    for (int x = from; x <= to; ++x) {
      int value = static_cast<int>(grey + 0.5);
      if (x - 0.5 < inner_lo || x + 0.5 > inner_hi) {
        double covered = 0;
        for (int k = 0; k < kSub; ++k) covered += std::max(0.0, std::min(hi[k], x + 0.5) - std::max(lo[k], x - 0.5));
        value = static_cast<int>(background + (grey - background) * covered / kSub + 0.5);
      }
      row[x] = static_cast<std::uint8_t>(std::max<int>(row[x], value));
    }
  }
}
}  // namespace

Camera::Camera(const CameraParams& p) : p_(p) {
  // OpenCV would hand these small images to its thread pool, which costs more than the
  // work and would put threads under a deterministic simulation: keep it on this thread.
  cv::setNumThreads(0);
  const Vec3 z = (p.look_at_m - p.position_m).normalized();
  const Vec3 x = z.cross(p.up).normalized();
  const Vec3 y = z.cross(x);
  r_.col(0) = x;
  r_.col(1) = y;
  r_.col(2) = z;
  cx_ = (p.width_px - 1) / 2.0;
  cy_ = (p.height_px - 1) / 2.0;
}

std::optional<Pixel> Camera::project(const Vec3& x) const {
  const Vec3 c = r_.transpose() * (x - p_.position_m);  // ᶜH₀ ⁰p
  if (c.z() <= 1e-9) return std::nullopt;
  return Pixel(cx_ + p_.fx_px * c.x() / c.z(), cy_ + p_.fy_px * c.y() / c.z());  // (12)
}

Vec3 Camera::ray(const Pixel& px) const {
  const Vec3 c((px.x() - cx_) / p_.fx_px, (px.y() - cy_) / p_.fy_px, 1.0);
  return (r_ * c).normalized();
}

bool Camera::in_field(const Pixel& px, double margin) const {
  return px.x() >= margin && px.y() >= margin && px.x() <= p_.width_px - 1 - margin &&
         px.y() <= p_.height_px - 1 - margin;
}

// Sensor noise: one Gaussian image of the field's size per camera, drawn once (on first
// use, and shared by every Camera made from the same parameters); each field reads it
// as a torus, shifted by an offset given by its seed. A pixel's noise thus depends only
// on (seed, pixel), so a window has exactly the pixels of the whole field, and adding
// it costs a vectorised add rather than a random draw per pixel. Kept in 8 bits (σ is
// a few grey levels), the images of both cameras stay in the processor's cache.
std::shared_ptr<const cv::Mat> Camera::noise() const {
  if (p_.pixel_noise <= 0) return nullptr;
  if (noise_) return noise_;
  static std::mutex mutex;
  static std::map<std::tuple<std::string, double, int, int>, std::shared_ptr<const cv::Mat>> cache;
  std::lock_guard lock(mutex);
  auto& slot = cache[{p_.name, p_.pixel_noise, p_.width_px, p_.height_px}];
  if (!slot) {
    auto m = std::make_shared<cv::Mat>(p_.height_px, p_.width_px, CV_8SC1);
    std::mt19937_64 rng(mix(std::hash<std::string>{}(p_.name)));
    std::normal_distribution<float> n(0.0f, static_cast<float>(p_.pixel_noise));
    for (int y = 0; y < m->rows; ++y) {
      auto* row = m->ptr<std::int8_t>(y);
      for (int x = 0; x < m->cols; ++x) row[x] = static_cast<std::int8_t>(std::clamp(std::lround(n(rng)), -127l, 127l));
    }
    slot = m;
  }
  noise_ = slot;
  return noise_;
}

namespace {
// row[i] = saturate(row[i] + noise[i]) for n pixels. With SSE2, 16 pixels at a time
// by one signed saturating add: row - 128 (the top bit flipped) as a signed byte, plus
// the noise, saturated to [-128, 127], is exactly the clamp to [0, 255] shifted by 128.
void add_noise(std::uint8_t* __restrict row, const std::int8_t* __restrict noise, int n) {
  int x = 0;
#if defined(__SSE2__)
  const __m128i bias = _mm_set1_epi8(static_cast<char>(0x80));
  for (; x + 16 <= n; x += 16) {
    const __m128i r = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x)), bias);
    const __m128i v = _mm_adds_epi8(r, _mm_loadu_si128(reinterpret_cast<const __m128i*>(noise + x)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(row + x), _mm_xor_si128(v, bias));
  }
#endif
  for (; x < n; ++x) {
    const std::int16_t v = static_cast<std::int16_t>(row[x] + noise[x]);
    row[x] = static_cast<std::uint8_t>(std::clamp<std::int16_t>(v, 0, 255));
  }
}
}  // namespace

void Camera::draw(cv::Mat& img, const Vec3& ball, double radius, std::uint64_t seed, cv::Point offset,
                  const Vec3& velocity) const {
  const Vec3 c = r_.transpose() * (ball - p_.position_m);
  if (c.z() > 1e-9) {
    const double u = cx_ + p_.fx_px * c.x() / c.z() - offset.x;
    const double v = cy_ + p_.fy_px * c.y() / c.z() - offset.y;
    // A sphere's image, to first order: an ellipse of semi-axes f r / z (fields: fy = fx/2).
    double ax = p_.fx_px * radius / c.z(), ay = p_.fy_px * radius / c.z();
    double grey = p_.ball_grey;
    if (p_.shutter_s > 0 && velocity != Vec3::Zero()) {
      // The shutter's blur: the image moves by (du, dv) while it is open.
      const Vec3 w = r_.transpose() * velocity * p_.shutter_s;
      const double du = p_.fx_px * (w.x() * c.z() - c.x() * w.z()) / (c.z() * c.z());
      const double dv = p_.fy_px * (w.y() * c.z() - c.y() * w.z()) / (c.z() * c.z());
      const double bx = ax + std::abs(du) / 2, by = ay + std::abs(dv) / 2;
      grey = p_.background_grey + (grey - p_.background_grey) * (ax * ay) / (bx * by);
      ax = bx;
      ay = by;
    }
    draw_ellipse(img, u, v, ax, ay, grey, p_.background_grey);
  }
  const auto noise_image = noise();
  if (!noise_image) return;
  const std::uint64_t h = mix(seed);
  const int w = p_.width_px, hgt = p_.height_px;
  const int dx = static_cast<int>((h % static_cast<std::uint64_t>(w) + static_cast<std::uint64_t>(offset.x)) % static_cast<std::uint64_t>(w));
  const int dy = static_cast<int>(((h >> 32) % static_cast<std::uint64_t>(hgt) + static_cast<std::uint64_t>(offset.y)) % static_cast<std::uint64_t>(hgt));
  const int rows = img.rows, cols = img.cols;
  for (int y = 0, ny = dy; y < rows; ++y, ny = ny + 1 == hgt ? 0 : ny + 1) {
    // The image's row wraps at most once around the torus.
    std::uint8_t* row = img.ptr<std::uint8_t>(y);
    const std::int8_t* noise = noise_image->ptr<std::int8_t>(ny);
    const int first = std::min(cols, w - dx);
    add_noise(row, noise + dx, first);
    if (first < cols) add_noise(row + first, noise, cols - first);
  }
}

cv::Mat Camera::render_field(const Vec3& ball, double radius, std::uint64_t noise_seed, const Vec3& velocity) const {
  cv::Mat img(p_.height_px, p_.width_px, CV_8UC1, cv::Scalar(background()));
  draw(img, ball, radius, noise_seed, {0, 0}, velocity);
  return img;
}

cv::Mat Camera::render_window(const Vec3& ball, double radius, std::uint64_t noise_seed, cv::Rect window,
                              const Vec3& velocity) const {
  cv::Mat img;
  render_window(ball, radius, noise_seed, window, img, velocity);
  return img;
}

void Camera::render_window(const Vec3& ball, double radius, std::uint64_t noise_seed, cv::Rect window, cv::Mat& img,
                           const Vec3& velocity) const {
  window &= cv::Rect(0, 0, p_.width_px, p_.height_px);
  img.create(window.height, window.width, CV_8UC1);  // keeps the buffer if it has the size
  for (int y = 0; y < img.rows; ++y) std::memset(img.ptr(y), background(), static_cast<std::size_t>(img.cols));
  draw(img, ball, radius, noise_seed, window.tl(), velocity);
}

std::optional<Centroid> windowed_centroid(const cv::Mat& window, cv::Point origin, double threshold) {
  // Threshold and first moments in one pass, as the pixel processors' boards did: the
  // area is the count of pixels above the threshold, the centroid their mean position.
  CV_Assert(window.type() == CV_8UC1);
  const int t = static_cast<int>(std::floor(threshold));  // v > threshold  <=>  v > floor(threshold)
  std::int64_t m00 = 0, m10 = 0, m01 = 0;
  for (int y = 0; y < window.rows; ++y) {
    const std::uint8_t* row = window.ptr<std::uint8_t>(y);
    // Most of a window is dark: a row's brightest pixel (a vectorised max) tells
    // whether the row needs counting at all.
    if (t >= 0) {
      std::uint8_t peak = 0;
      for (int x = 0; x < window.cols; ++x) peak = std::max(peak, row[x]);
      if (peak <= t) continue;
    }
    std::int32_t count = 0, sum_x = 0;
    for (int x = 0; x < window.cols; ++x) {
      const std::int32_t on = row[x] > t;
      count += on;
      sum_x += on * x;
    }
    m00 += count;
    m10 += sum_x;
    m01 += static_cast<std::int64_t>(count) * y;
  }
  if (m00 == 0) return std::nullopt;
  const double area = static_cast<double>(m00);
  return Centroid{Pixel(origin.x + static_cast<double>(m10) / area, origin.y + static_cast<double>(m01) / area), area};
}

std::optional<Vec3> triangulate(const Camera& right, const Pixel& ur, const Camera& left, const Pixel& ul) {
  // (13): the points o_r + t_r d_r and o_l + t_l d_l closest to each other, by least
  // squares on [d_r | -d_l] [t_r t_l]ᵀ = o_l - o_r; then their midpoint.
  const Vec3 dr = right.ray(ur), dl = left.ray(ul);
  Eigen::Matrix<double, 3, 2> c;
  c.col(0) = dr;
  c.col(1) = -dl;
  const Eigen::Matrix2d ctc = c.transpose() * c;
  if (std::abs(ctc.determinant()) < 1e-12) return std::nullopt;
  const Eigen::Vector2d t = ctc.inverse() * c.transpose() * (left.position() - right.position());
  return 0.5 * ((right.position() + t[0] * dr) + (left.position() + t[1] * dl));
}

}  // namespace sim
