// Shared hydraulic maths: signed square root, orifice roots, valve flows and their inversion.
//
// DESIGN.md section 1 (valve) and sections 2-3 (the inversion G used by both control laws).
// Written once here and used by the plant, the controllers and the identification residuals.
//
//   ssqrt(z) = sign(z) sqrt(|z|), linear for |z| < p_reg:  z / sqrt(p_reg)   (Lipschitz at 0)
//
//   spool direction d = sign(u) (u >= 0: d = +1)
//   d = +1:  psi1 = ssqrt(pP - p1),  psi2 = ssqrt(p2 - pT)      (P -> A, B -> T)
//   d = -1:  psi1 = ssqrt(p1 - pT),  psi2 = ssqrt(pP - p2)      (A -> T, P -> B)
//   Q1 =  ra u psi1,   Q2 = -ra u psi2                            [m^3/s]
//
//   dP/dt = G(d) u - beta S (1/V1 + 1/V2) v,   G(d) = beta ra (psi1/V1 + psi2/V2)
//
// Controllers invert G(d) with the radicands floored at p_reg (psi >= sqrt(p_reg)), so the
// inversion never divides by zero; inside the physical domain both forms coincide.
#pragma once

#include <cmath>

#include "bumpless/core/params.h"
#include "bumpless/core/scalar.h"

namespace bumpless {

/// Signed square root with a linear region |z| < z_reg (z_reg > 0) [sqrt of the unit of z].
template <typename T>
T SignedSqrt(const T& z, double z_reg) {
  using std::sqrt;
  if (z > T(z_reg)) return sqrt(z);
  if (z < T(-z_reg)) return -sqrt(-z);
  return z / std::sqrt(z_reg);
}

/// Chamber volumes V1 = V0 + S y, V2 = V0 - S y [m^3].
template <typename T>
struct ChamberVolumes {
  T V1;
  T V2;
};

template <typename T>
ChamberVolumes<T> Volumes(const PlantParamsT<T>& p, const T& y) {
  return {p.V0 + p.S * y, p.V0 - p.S * y};
}

/// Orifice roots (psi1, psi2) for spool direction `positive` (u >= 0) [Pa^1/2].
template <typename T>
struct OrificeRoots {
  T psi1;
  T psi2;
};

template <typename T>
OrificeRoots<T> ValveOrificeRoots(const PlantParamsT<T>& p, const T& p1, const T& p2,
                                  bool positive) {
  const double reg = ValueOf(p.p_reg);
  if (positive) return {SignedSqrt(T(p.pP - p1), reg), SignedSqrt(T(p2 - p.pT), reg)};
  return {SignedSqrt(T(p1 - p.pT), reg), SignedSqrt(T(p.pP - p2), reg)};
}

/// Valve flows into chamber 1 and chamber 2 for input u [V] -> [m^3/s].
template <typename T>
struct ValveFlows {
  T Q1;
  T Q2;
};

template <typename T>
ValveFlows<T> ValveFlow(const PlantParamsT<T>& p, const T& u, const T& p1, const T& p2) {
  const OrificeRoots<T> r = ValveOrificeRoots(p, p1, p2, u >= T(0));
  return {p.ra * u * r.psi1, -p.ra * u * r.psi2};
}

/// Hydraulic stiffness factor beta S (1/V1 + 1/V2): dP/dt per unit piston velocity [Pa/m].
template <typename T>
T VelocityPressureGain(const PlantParamsT<T>& p, const T& y) {
  const ChamberVolumes<T> V = Volumes(p, y);
  return p.beta * p.S * (T(1) / V.V1 + T(1) / V.V2);
}

/// G(d) of the control laws with floored radicands: dP/dt per volt [Pa s^-1 V^-1], > 0.
template <typename T>
T ValveInputGain(const PlantParamsT<T>& p, const T& y, const T& p1, const T& p2, bool positive) {
  using std::max;
  const OrificeRoots<T> r = ValveOrificeRoots(p, p1, p2, positive);
  const T floor = T(std::sqrt(ValueOf(p.p_reg)));
  const ChamberVolumes<T> V = Volumes(p, y);
  const T psi1 = r.psi1 > floor ? r.psi1 : floor;
  const T psi2 = r.psi2 > floor ? r.psi2 : floor;
  return p.beta * p.ra * (psi1 / V.V1 + psi2 / V.V2);
}

}  // namespace bumpless
