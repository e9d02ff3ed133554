// Fixed-step explicit Runge-Kutta 4 for a right-hand side held constant in its input over the
// step (the zero-order-hold plant). Generic over the vector and scalar types.
#pragma once

namespace bumpless {

/// One classical RK4 step of dx/dt = f(x) with step h. `f` maps a vector to its derivative.
template <typename Vec, typename F, typename H>
Vec Rk4Step(const F& f, const Vec& x, const H& h) {
  const Vec k1 = f(x);
  const Vec k2 = f(Vec(x + (h / 2) * k1));
  const Vec k3 = f(Vec(x + (h / 2) * k2));
  const Vec k4 = f(Vec(x + h * k3));
  return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
}

}  // namespace bumpless
