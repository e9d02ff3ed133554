// Scalar helpers that let the physics templates run on double, ceres::Jet and
// Eigen::AutoDiffScalar alike without this header depending on Ceres.
#pragma once

#include <concepts>

namespace bumpless {

/// The plain value of a scalar: the scalar itself, or the value part of a dual number.
inline double ValueOf(double x) {
  return x;
}

template <typename T>
requires requires(const T& t) {
  t.a;
}  // ceres::Jet
double ValueOf(const T& x) {
  return ValueOf(x.a);
}

template <typename T>
requires requires(const T& t) {
  t.value();
}  // Eigen::AutoDiffScalar
double ValueOf(const T& x) {
  return ValueOf(x.value());
}

}  // namespace bumpless
