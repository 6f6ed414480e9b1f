#include "sim/camera.hpp"

#include <doctest/doctest.h>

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
  CHECK(cv::mean(field)[0] < 10);
}
