// nodes/jet.hpp: second-order forward-mode automatic differentiation in time.
//
// A Jet carries a quantity and its first and second time derivatives. Feeding the
// ball's flight w(t) (position, velocity and gravity as its derivatives, the field F of
// §3.2) through the mirror law on Jets gives q_d, q̇_d = Dm F and q̈_d exactly,
// without differencing noisy samples.
#pragma once

#include <cmath>

namespace nodes {

struct Jet {
  double v = 0, d = 0, dd = 0;  // value, d/dt, d²/dt²

  static Jet constant(double c) { return {c, 0, 0}; }
  friend Jet operator+(Jet a, Jet b) { return {a.v + b.v, a.d + b.d, a.dd + b.dd}; }
  friend Jet operator-(Jet a, Jet b) { return {a.v - b.v, a.d - b.d, a.dd - b.dd}; }
  friend Jet operator-(Jet a) { return {-a.v, -a.d, -a.dd}; }
  friend Jet operator*(Jet a, Jet b) { return {a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2 * a.d * b.d + a.v * b.dd}; }
  friend Jet operator*(double c, Jet a) { return {c * a.v, c * a.d, c * a.dd}; }
  friend Jet operator+(double c, Jet a) { return {c + a.v, a.d, a.dd}; }
  friend Jet operator/(Jet a, Jet b) { return a * reciprocal(b); }

  /// f(a) for f with f' and f'' given at a.v: chain rule to second order.
  static Jet apply(Jet a, double f, double f1, double f2) { return {f, f1 * a.d, f2 * a.d * a.d + f1 * a.dd}; }
  friend Jet reciprocal(Jet a) {
    const double r = 1 / a.v;
    return apply(a, r, -r * r, 2 * r * r * r);
  }
  friend Jet sin(Jet a) { return apply(a, std::sin(a.v), std::cos(a.v), -std::sin(a.v)); }
  friend Jet cos(Jet a) { return apply(a, std::cos(a.v), -std::sin(a.v), -std::cos(a.v)); }
  friend Jet sqrt(Jet a) {
    const double s = std::sqrt(a.v);
    return apply(a, s, 0.5 / s, -0.25 / (s * a.v));
  }
  friend Jet asin(Jet a) {
    const double k = 1 / std::sqrt(1 - a.v * a.v);
    return apply(a, std::asin(a.v), k, a.v * k * k * k);
  }
  /// atan2(y, x) with its derivatives: d = (x ẏ - y ẋ) / (x² + y²).
  friend Jet atan2(Jet y, Jet x) {
    const Jet r2 = x * x + y * y;
    const Jet num = x * y.d_jet() - y * x.d_jet();  // x ẏ - y ẋ as a Jet (first order enough)
    const Jet rate = num / r2;
    return {std::atan2(y.v, x.v), rate.v, rate.d};
  }

 private:
  // The derivative as a Jet of one order less (its own derivative in .d).
  Jet d_jet() const { return {d, dd, 0}; }
};

}  // namespace nodes
