// nodes/jet.hpp: third-order forward-mode automatic differentiation in time.
//
// A Jet carries a quantity and its first three time derivatives. Feeding the ball's
// flight w(t) (position, velocity and gravity as its derivatives: the field F of §3.2)
// through the mirror law on Jets gives q_d, q̇_d = Dm F and q̈_d exactly, without
// differencing noisy samples. The third order is there because (21) uses ρ̇_b and φ̇_b,
// whose second derivatives q̈_d needs.
#pragma once

#include <cmath>

namespace nodes {

struct Jet {
  double v = 0, d = 0, dd = 0, ddd = 0;  // value and d/dt, d²/dt², d³/dt³

  static Jet constant(double c) { return {c, 0, 0, 0}; }
  /// The time derivative, as a Jet (its own third derivative is not known: zero).
  Jet rate() const { return {d, dd, ddd, 0}; }

  friend Jet operator+(Jet a, Jet b) { return {a.v + b.v, a.d + b.d, a.dd + b.dd, a.ddd + b.ddd}; }
  friend Jet operator-(Jet a, Jet b) { return {a.v - b.v, a.d - b.d, a.dd - b.dd, a.ddd - b.ddd}; }
  friend Jet operator-(Jet a) { return {-a.v, -a.d, -a.dd, -a.ddd}; }
  friend Jet operator*(Jet a, Jet b) {
    return {a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2 * a.d * b.d + a.v * b.dd,
            a.ddd * b.v + 3 * a.dd * b.d + 3 * a.d * b.dd + a.v * b.ddd};
  }
  friend Jet operator*(double c, Jet a) { return {c * a.v, c * a.d, c * a.dd, c * a.ddd}; }
  friend Jet operator+(double c, Jet a) { return {c + a.v, a.d, a.dd, a.ddd}; }
  friend Jet operator/(Jet a, Jet b) { return a * reciprocal(b); }

  /// f(a), given f and its first three derivatives at a.v (Faà di Bruno to third order).
  static Jet apply(Jet a, double f, double f1, double f2, double f3) {
    return {f, f1 * a.d, f2 * a.d * a.d + f1 * a.dd, f3 * a.d * a.d * a.d + 3 * f2 * a.d * a.dd + f1 * a.ddd};
  }
  friend Jet reciprocal(Jet a) {
    const double r = 1 / a.v;
    return apply(a, r, -r * r, 2 * r * r * r, -6 * r * r * r * r);
  }
  friend Jet sin(Jet a) {
    const double s = std::sin(a.v), c = std::cos(a.v);
    return apply(a, s, c, -s, -c);
  }
  friend Jet cos(Jet a) {
    const double s = std::sin(a.v), c = std::cos(a.v);
    return apply(a, c, -s, -c, s);
  }
  friend Jet sqrt(Jet a) {
    const double s = std::sqrt(a.v);
    return apply(a, s, 0.5 / s, -0.25 / (s * a.v), 0.375 / (s * a.v * a.v));
  }
  /// atan2(y, x): its rate is (x ẏ - y ẋ) / (x² + y²), carried as a Jet one order down.
  friend Jet atan2(Jet y, Jet x) {
    const Jet rate = (x * y.rate() - y * x.rate()) / (x * x + y * y);
    return {std::atan2(y.v, x.v), rate.v, rate.d, rate.dd};
  }
};

}  // namespace nodes
