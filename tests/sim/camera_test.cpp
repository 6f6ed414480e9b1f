#include "sim/camera.hpp"

#include <doctest/doctest.h>

#include <cmath>

#include <random>

using sim::Pixel;
using sim::Vec3;

namespace {
struct Rig {
  sim::PlantParams p = sim::default_params();
  sim::Camera left{p.cameras[0]};
  sim::Camera right{p.cameras[1]};
};
std::vector<Vec3> workspace_points(int n) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> x(0.3, 0.7), y(-0.2, 0.2), z(0.05, 0.7);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) out.emplace_back(x(rng), y(rng), z(rng));
  return out;
}
}  // namespace

TEST_CASE("triangulation recovers a point exactly without noise") {
  Rig r;
  for (const Vec3& x : workspace_points(200)) {
    const auto ul = r.left.project(x), ur = r.right.project(x);
    REQUIRE(ul.has_value());
    REQUIRE(ur.has_value());
    CHECK(r.left.in_field(*ul));
    const auto back = sim::triangulate(r.right, *ur, r.left, *ul);
    REQUIRE(back.has_value());
    CHECK((*back - x).norm() < 1e-9);
  }
}

TEST_CASE("with half a pixel of noise triangulation is within 5 mm RMS") {
  // Depth is the weak direction: σ_z ≈ Z² σ / (B fx) = 2.3² × 0.5 / (1.0 × 1024) ≈ 2.6 mm,
  // and a field's rows are twice as coarse as its columns.
  Rig r;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0, 0.5);
  double sum2 = 0;
  const auto pts = workspace_points(2000);
  for (const Vec3& x : pts) {
    const Pixel ul = *r.left.project(x) + Pixel(noise(rng), noise(rng));
    const Pixel ur = *r.right.project(x) + Pixel(noise(rng), noise(rng));
    sum2 += (*sim::triangulate(r.right, ur, r.left, ul) - x).squaredNorm();
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(pts.size()));
  MESSAGE("triangulation RMS error with 0.5 px noise: ", rms * 1000, " mm");
  CHECK(rms < 0.005);
}

TEST_CASE("the rendered ball's thresholded first-moment centroid is sub-pixel accurate") {
  Rig r;
  double worst = 0;
  int k = 0;
  for (const Vec3& x : workspace_points(100)) {
    const Pixel truth = *r.left.project(x);
    const cv::Rect window(static_cast<int>(truth.x()) - 30, static_cast<int>(truth.y()) - 15, 60, 30);  // 1800 px
    const cv::Mat w = r.left.render_window(x, r.p.ball.radius_m, 1000 + k++, window);
    const auto c = sim::windowed_centroid(w, window.tl(), 128);
    REQUIRE(c.has_value());
    CHECK(c->area_px > 30);
    worst = std::max(worst, (c->px - truth).norm());
  }
  MESSAGE("worst centroid error: ", worst, " px");
  CHECK(worst < 0.5);
}

TEST_CASE("a window renders exactly the pixels of the whole field") {
  Rig r;
  const Vec3 x(0.45, 0.05, 0.4);
  const cv::Mat field = r.left.render_field(x, r.p.ball.radius_m, 77);
  CHECK(field.rows == 256);
  CHECK(field.cols == 512);
  const Pixel c = *r.left.project(x);
  const cv::Rect window(static_cast<int>(c.x()) - 25, static_cast<int>(c.y()) - 12, 50, 24);
  const cv::Mat w = r.left.render_window(x, r.p.ball.radius_m, 77, window);
  CHECK(cv::countNonZero(w != field(window)) == 0);
  CHECK(cv::countNonZero(field > 200) > 30);  // the ball is there, white on black
  CHECK(std::abs(cv::mean(field)[0] - r.p.cameras[0].background_grey) < 1);  // the black cloth's grey, and noise
}

TEST_CASE("the shutter blurs a moving ball along its motion, dimmer and longer, its centroid where it was") {
  Rig r;
  const Vec3 x(0.45, 0.05, 0.4);
  const cv::Rect window(200, 100, 120, 120);
  const double t = r.left.threshold();
  CHECK(t == doctest::Approx((r.p.cameras[0].background_grey + r.p.cameras[0].ball_grey) / 2));
  const cv::Mat still = r.left.render_window(x, r.p.ball.radius_m, 5, window & cv::Rect(0, 0, 512, 256));
  // 4 m/s down (the ball's speed at an impact): 2 mm in the 1/2000 s shutter, half a line.
  const cv::Mat moving = r.left.render_window(x, r.p.ball.radius_m, 5, window & cv::Rect(0, 0, 512, 256), Vec3(0, 0, -4));
  auto rows_lit = [&](const cv::Mat& m) {
    int n = 0;
    for (int y = 0; y < m.rows; ++y) n += cv::countNonZero(m.row(y) > t) > 0;
    return n;
  };
  double peak_still, peak_moving;
  cv::minMaxLoc(still, nullptr, &peak_still);
  cv::minMaxLoc(moving, nullptr, &peak_moving);
  CHECK(peak_moving < peak_still - 5);                // dimmer
  // 16 m/s: 8 mm over the shutter, near two lines: longer along the motion.
  const cv::Mat fast = r.left.render_window(x, r.p.ball.radius_m, 5, window & cv::Rect(0, 0, 512, 256), Vec3(0, 0, -16));
  CHECK(rows_lit(fast) > rows_lit(still));
  CHECK(cv::sum(moving)[0] == doctest::Approx(cv::sum(still)[0]).epsilon(0.01));  // as much light
  const auto a = sim::windowed_centroid(still, window.tl(), t), b = sim::windowed_centroid(moving, window.tl(), t);
  REQUIRE(a);
  REQUIRE(b);
  CHECK((a->px - b->px).norm() < 0.15);  // the blur is about the exposure's middle
  // Sideways (x in the image), the blur stretches the blob across the line instead.
  const cv::Mat across = r.left.render_window(x, r.p.ball.radius_m, 5, window & cv::Rect(0, 0, 512, 256), Vec3(8, 0, 0));
  CHECK(cv::countNonZero(across > t) > cv::countNonZero(still > t));
}
